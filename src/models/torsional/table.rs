//! GearPairTorsional's variables table, a public contract: rows are only appended.

use crate::core::units::symbol::*;
pub use crate::core::variables::vr;
use crate::core::variables::{Start, VarType, Variability::*, Variable};

crate::rows! {
    I1, I2, RB1, RB2, Z1, KM, EPS, CH, BACKLASH, EA, PHI_E, STEP_SIZE, LOCATE_CONTACTS, T1, T2,
    THETA1, OMEGA1, THETA2, OMEGA2, MESH_FORCE, DTE, MESH_DEFLECTION, CONTACT,
    DISSIPATED_ENERGY, INPUT_WORK, KINETIC_ENERGY, ELASTIC_ENERGY, DTE_RATE, DER_THETA1,
    DER_OMEGA1, DER_DTE, DER_DTE_RATE, DER_DISSIPATED_ENERGY, DER_INPUT_WORK, GAP_DRIVE,
    GAP_BACK,
}

/// The states and inputs the mesh quantities depend on.
const MESH_KNOWNS: &[u32] = &[vr(THETA1), vr(OMEGA1), vr(DTE), vr(DTE_RATE)];
const ACCELERATION: &[u32] = &[
    vr(T1),
    vr(T2),
    vr(THETA1),
    vr(OMEGA1),
    vr(DTE),
    vr(DTE_RATE),
];

/// Default: a pinion of 20 teeth driving a wheel of twice its base radius; m_e = 1.11 kg,
/// natural frequency sqrt(km/m_e) = 13.4 krad/s, damping ratio 0.05, half backlash 5 µm.
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("I1", vr(I1), Fixed, Start::Real(2e-3), (Some(1e-12), Some(1e30)), KG_M2,
        "pinion moment of inertia"),
    Variable::parameter("I2", vr(I2), Fixed, Start::Real(8e-3), (Some(1e-12), Some(1e30)), KG_M2,
        "wheel moment of inertia"),
    Variable::parameter("rb1", vr(RB1), Fixed, Start::Real(0.03), (Some(1e-6), Some(100.0)), M,
        "pinion base radius"),
    Variable::parameter("rb2", vr(RB2), Fixed, Start::Real(0.06), (Some(1e-6), Some(100.0)), M,
        "wheel base radius (gear ratio rb2/rb1)"),
    Variable::parameter("z1", vr(Z1), Fixed, Start::Integer(20), (Some(1.0), Some(10_000.0)), None,
        "pinion teeth: the mesh phase is z1*theta1"),
    Variable::parameter("km", vr(KM), Tunable, Start::Real(2e8), (Some(0.0), None), N_PER_M,
        "mean mesh stiffness"),
    Variable::parameter("eps", vr(EPS), Tunable, Start::Real(0.1), (Some(0.0), Some(0.999)), None,
        "stiffness fluctuation: k = km*(1 + eps*cos(z1*theta1))"),
    Variable::parameter("ch", vr(CH), Tunable, Start::Real(1490.7), (Some(0.0), None), N_S_PER_M,
        "mesh damping coefficient (damping ratio xi = ch/(2*sqrt(km*m_e)), m_e of the paper's eq. 12)"),
    Variable::parameter("backlash", vr(BACKLASH), Tunable, Start::Real(1e-5), (Some(0.0), None), M,
        "total backlash 2b along the line of action"),
    Variable::parameter("ea", vr(EA), Tunable, Start::Real(3e-6), (None, None), M,
        "static transmission error amplitude: e = ea*sin(z1*theta1 + phiE)"),
    Variable::parameter("phiE", vr(PHI_E), Fixed, Start::Real(0.0), (None, None), RAD,
        "static transmission error phase"),
    Variable::parameter("stepSize", vr(STEP_SIZE), Fixed, Start::Real(2e-6), (Some(1e-12), Some(1.0)), S,
        "RK4 sub-step (Co-Simulation); resolve the mesh natural period 2*pi*sqrt(m_e/km) with ~100 or more (unstable values are refused)"),
    Variable::parameter("locateContacts", vr(LOCATE_CONTACTS), Fixed, Start::Boolean(true), (None, None), None,
        "split RK4 sub-steps where the deflection crosses +-backlash/2 (4th order kept; Co-Simulation)"),
    Variable::input("T1", vr(T1), 0.0, N_M, "driving torque on the pinion").within(-1e12, 1e12),
    Variable::input("T2", vr(T2), 0.0, N_M, "load torque on the wheel (resisting)").within(-1e12, 1e12),
    Variable::output("theta1", vr(THETA1), Continuous, Start::Real(0.0), RAD,
        "pinion angle; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("omega1", vr(OMEGA1), Continuous, Start::Real(0.0), RAD_S,
        "pinion speed; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("theta2", vr(THETA2), Continuous, Start::Real(0.0), RAD,
        "wheel angle; its start value is the initial condition", &[vr(THETA1), vr(DTE)]).within(-1e12, 1e12),
    Variable::output("omega2", vr(OMEGA2), Continuous, Start::Real(0.0), RAD_S,
        "wheel speed; its start value is the initial condition", &[vr(OMEGA1), vr(DTE_RATE)]).within(-1e12, 1e12),
    Variable::output("meshForce", vr(MESH_FORCE), Continuous, Start::None(VarType::Real), N,
        "dynamic mesh force k*f(delta) + ch*delta'", MESH_KNOWNS),
    Variable::output("dte", vr(DTE), Continuous, Start::None(VarType::Real), M,
        "dynamic transmission error rb1*theta1 - rb2*theta2 (paper eq. 8)", &[]),
    Variable::output("meshDeflection", vr(MESH_DEFLECTION), Continuous, Start::None(VarType::Real), M,
        "delta = dte - e (paper eq. 9), the coordinate of eq. 17 times its displacement scale", &[vr(THETA1), vr(DTE)]),
    Variable::output("contact", vr(CONTACT), Discrete, Start::None(VarType::Integer), None,
        "+1 drive-side contact, 0 separated, -1 back-side contact", &[vr(THETA1), vr(DTE)]),
    Variable::output("dissipatedEnergy", vr(DISSIPATED_ENERGY), Continuous, Start::None(VarType::Real), J,
        "energy dissipated by mesh damping since the start", &[]),
    Variable::output("inputWork", vr(INPUT_WORK), Continuous, Start::None(VarType::Real), J,
        "work of T1 minus work against T2 since the start", &[]),
    Variable::output("kineticEnergy", vr(KINETIC_ENERGY), Continuous, Start::None(VarType::Real), J,
        "(I1*omega1^2 + I2*omega2^2)/2", &[vr(OMEGA1), vr(DTE_RATE)]),
    Variable::output("elasticEnergy", vr(ELASTIC_ENERGY), Continuous, Start::None(VarType::Real), J,
        "k*f(delta)^2/2", &[vr(THETA1), vr(DTE)]),
    Variable::local("dteRate", vr(DTE_RATE), M_S,
        "d(dte)/dt = rb1*omega1 - rb2*omega2 (a Model Exchange state)"),
    Variable::local("der(theta1)", vr(DER_THETA1), RAD_S, "d(theta1)/dt")
        .derivative_of(vr(THETA1)).depending_on(&[vr(OMEGA1)]),
    Variable::local("der(omega1)", vr(DER_OMEGA1), RAD_S2, "d(omega1)/dt on the branch fixed since the last event")
        .derivative_of(vr(OMEGA1)).depending_on(ACCELERATION),
    Variable::local("der(dte)", vr(DER_DTE), M_S, "d(dte)/dt")
        .derivative_of(vr(DTE)).depending_on(&[vr(DTE_RATE)]),
    Variable::local("der(dteRate)", vr(DER_DTE_RATE), M_S2, "d(dteRate)/dt on the branch fixed since the last event")
        .derivative_of(vr(DTE_RATE)).depending_on(ACCELERATION),
    Variable::local("der(dissipatedEnergy)", vr(DER_DISSIPATED_ENERGY), W, "ch*delta'^2")
        .derivative_of(vr(DISSIPATED_ENERGY)).depending_on(MESH_KNOWNS),
    Variable::local("der(inputWork)", vr(DER_INPUT_WORK), W, "T1*omega1 - T2*omega2")
        .derivative_of(vr(INPUT_WORK)).depending_on(&[vr(T1), vr(T2), vr(OMEGA1), vr(DTE_RATE)]),
    Variable::local("gapDrive", vr(GAP_DRIVE), M,
        "meshDeflection - backlash/2: the event indicator of drive-side contact (positive in contact)")
        .depending_on(&[vr(THETA1), vr(DTE)]),
    Variable::local("gapBack", vr(GAP_BACK), M,
        "meshDeflection + backlash/2: the event indicator of back-side contact (negative in contact)")
        .depending_on(&[vr(THETA1), vr(DTE)]),
];
