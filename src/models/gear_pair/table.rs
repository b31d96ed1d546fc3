//! GearPair's variables table, a public contract: names, value references, causalities and
//! start values of the first 17 rows are those of the README's variable table and never
//! change; rows are only appended. The value reference of each row is its index + 1.

pub use crate::core::variables::vr;
use crate::core::variables::{Start, VarType, Variability::*, Variable};

crate::rows! {
    XI, EPS, B, FM, FH, OMEGA, PHI, STEPS_PER_PERIOD, LYAPUNOV_START, LOCATE_CONTACTS, FEXT, X,
    V, A, MESH_FORCE, CONTACT, LYAPUNOV, DER_X, DER_V, TANGENT_X, TANGENT_V, DER_TANGENT_X,
    DER_TANGENT_V, STM_XX, STM_XV, STM_VX, STM_VV, STM_EXPONENT, GAP_DRIVE, GAP_BACK,
}

/// Limits for quantities the physics leaves unbounded, far beyond any meaningful value, so that
/// no accepted value can overflow the right-hand side.
const BOUNDED: (Option<f64>, Option<f64>) = (Some(-1e6), Some(1e6));

/// Every variable, in model-description order (ModelStructure indices are 1-based into it).
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("xi", vr(XI), Tunable, Start::Real(0.05), (Some(0.0), Some(1e6)), None,
        "mesh damping ratio xi"),
    Variable::parameter("eps", vr(EPS), Tunable, Start::Real(0.1), (Some(0.0), Some(0.999)), None,
        "stiffness fluctuation eps = k_a/k_m (the stiffness 1 + eps*cos(omega*t) stays positive)"),
    Variable::parameter("b", vr(B), Tunable, Start::Real(0.5), (Some(0.0), Some(1e6)), None,
        "half backlash b (dimensionless; total clearance 2b)"),
    Variable::parameter("Fm", vr(FM), Tunable, Start::Real(0.1), BOUNDED, None,
        "mean load Fm"),
    Variable::parameter("Fh", vr(FH), Tunable, Start::Real(0.3), BOUNDED, None,
        "transmission-error excitation amplitude Fh"),
    Variable::parameter("omega", vr(OMEGA), Fixed, Start::Real(1.0), (Some(1e-6), Some(1e6)), None,
        "mesh frequency ratio omega"),
    Variable::parameter("phi", vr(PHI), Fixed, Start::Real(0.0), BOUNDED, None,
        "transmission-error phase phi (rad)"),
    Variable::parameter("stepsPerPeriod", vr(STEPS_PER_PERIOD), Fixed, Start::Integer(200), (Some(1.0), Some(100_000.0)), None,
        "RK4 sub-steps per mesh period 2*pi/omega (Co-Simulation; refused where RK4 would be unstable)"),
    Variable::parameter("lyapunovStart", vr(LYAPUNOV_START), Tunable, Start::Real(0.0), (None, None), None,
        "time from which the Lyapunov estimate accumulates (Co-Simulation: restarts at the next sub-step grid point when changed; Model Exchange: a time event, so a change after the estimate has started has no effect)"),
    Variable::parameter("locateContacts", vr(LOCATE_CONTACTS), Fixed, Start::Boolean(true), (None, None), None,
        "split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper (Co-Simulation)"),
    Variable::input("Fext", vr(FEXT), 0.0, None,
        "extra force added to the load (for coupling), held constant over a communication step")
        .within(-1e6, 1e6),
    Variable::output("x", vr(X), Continuous, Start::Real(0.0), None,
        "relative mesh displacement; its start value is the initial condition", &[])
        .within(-1e6, 1e6),
    Variable::output("v", vr(V), Continuous, Start::Real(0.0), None,
        "dx/dt; its start value is the initial condition", &[])
        .within(-1e6, 1e6),
    Variable::output("a", vr(A), Continuous, Start::None(VarType::Real), None,
        "d2x/dt2 (with the true clearance function)", &[vr(FEXT), vr(X), vr(V)]),
    Variable::output("meshForce", vr(MESH_FORCE), Continuous, Start::None(VarType::Real), None,
        "dynamic mesh force (1 + eps*cos(omega*t))*f(x) + 2*xi*v", &[vr(X), vr(V)]),
    Variable::output("contact", vr(CONTACT), Discrete, Start::None(VarType::Integer), None,
        "+1 drive-side contact (x > b), 0 separated, -1 back-side contact (x < -b)", &[vr(X)]),
    Variable::output("lyapunov", vr(LYAPUNOV), Continuous, Start::None(VarType::Real), None,
        "running largest Lyapunov exponent per unit time since lyapunovStart (0 before)",
        &[vr(TANGENT_X), vr(TANGENT_V)]),
    Variable::local("der(x)", vr(DER_X), None, "dx/dt (Model Exchange state derivative)")
        .derivative_of(vr(X)).depending_on(&[vr(V)]),
    Variable::local("der(v)", vr(DER_V), None,
        "dv/dt on the branch of f fixed since the last event (Model Exchange state derivative)")
        .derivative_of(vr(V)).depending_on(&[vr(FEXT), vr(X), vr(V)]),
    Variable::local("tangentX", vr(TANGENT_X), None,
        "x component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)"),
    Variable::local("tangentV", vr(TANGENT_V), None,
        "v component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)"),
    Variable::local("der(tangentX)", vr(DER_TANGENT_X), None, "d(tangentX)/dt")
        .derivative_of(vr(TANGENT_X)).depending_on(&[vr(TANGENT_V)]),
    Variable::local("der(tangentV)", vr(DER_TANGENT_V), None, "d(tangentV)/dt")
        .derivative_of(vr(TANGENT_V)).depending_on(&[vr(TANGENT_X), vr(TANGENT_V)]),
    Variable::local("stmXX", vr(STM_XX), None,
        "state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dx(start) (computed when first read; identity before a step and in Model Exchange)"),
    Variable::local("stmXV", vr(STM_XV), None,
        "state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dv(start)"),
    Variable::local("stmVX", vr(STM_VX), None,
        "state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dx(start)"),
    Variable::local("stmVV", vr(STM_VV), None,
        "state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dv(start)"),
    Variable::local_integer("stmExponent", vr(STM_EXPONENT),
        "the state-transition matrix of the last step is 2^stmExponent times (stmXX stmXV; stmVX stmVV): kept finite over long steps"),
    Variable::local("gapDrive", vr(GAP_DRIVE), None,
        "x - b: the event indicator of drive-side contact (positive in contact)")
        .depending_on(&[vr(X)]),
    Variable::local("gapBack", vr(GAP_BACK), None,
        "x + b: the event indicator of back-side contact (negative in contact)")
        .depending_on(&[vr(X)]),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::variables::{Causality, Initial, Variability};

    #[test]
    fn the_table_is_consistent() {
        crate::numerics::roles::check_roles::<super::super::GearPair>();
        for (row, v) in VARIABLES.iter().enumerate() {
            assert_eq!(v.value_reference, vr(row), "{}", v.name);
        }
    }

    #[test]
    fn the_public_contract_of_design_section_2() {
        use Causality::*;
        // (name, causality, variability, start) exactly as the README's variable table lists them.
        let contract: &[(&str, Causality, Variability, Start)] = &[
            ("xi", Parameter, Variability::Tunable, Start::Real(0.05)),
            ("eps", Parameter, Variability::Tunable, Start::Real(0.1)),
            ("b", Parameter, Variability::Tunable, Start::Real(0.5)),
            ("Fm", Parameter, Variability::Tunable, Start::Real(0.1)),
            ("Fh", Parameter, Variability::Tunable, Start::Real(0.3)),
            ("omega", Parameter, Variability::Fixed, Start::Real(1.0)),
            ("phi", Parameter, Variability::Fixed, Start::Real(0.0)),
            (
                "stepsPerPeriod",
                Parameter,
                Variability::Fixed,
                Start::Integer(200),
            ),
            (
                "lyapunovStart",
                Parameter,
                Variability::Tunable,
                Start::Real(0.0),
            ),
            (
                "locateContacts",
                Parameter,
                Variability::Fixed,
                Start::Boolean(true),
            ),
            ("Fext", Input, Variability::Continuous, Start::Real(0.0)),
            ("x", Output, Variability::Continuous, Start::Real(0.0)),
            ("v", Output, Variability::Continuous, Start::Real(0.0)),
            (
                "a",
                Output,
                Variability::Continuous,
                Start::None(VarType::Real),
            ),
            (
                "meshForce",
                Output,
                Variability::Continuous,
                Start::None(VarType::Real),
            ),
            (
                "contact",
                Output,
                Variability::Discrete,
                Start::None(VarType::Integer),
            ),
            (
                "lyapunov",
                Output,
                Variability::Continuous,
                Start::None(VarType::Real),
            ),
        ];
        for (expected, actual) in contract.iter().zip(VARIABLES) {
            assert_eq!(
                (expected.0, expected.1, expected.2, expected.3),
                (
                    actual.name,
                    actual.causality,
                    actual.variability,
                    actual.start
                )
            );
        }
        assert_eq!(VARIABLES[X].initial, Some(Initial::Exact));
        assert_eq!(VARIABLES[LYAPUNOV].initial, Some(Initial::Calculated));
        // Rows after the contract are additions: locals only (every importer reads scalars).
        assert!(VARIABLES[contract.len()..]
            .iter()
            .all(|v| v.causality == Local && !v.fmi3_only));
    }

    #[test]
    fn limits_are_checked() {
        assert!(VARIABLES[XI].check_value(-0.01).is_err());
        assert!(VARIABLES[XI].check_value(f64::NAN).is_err());
        assert!(VARIABLES[FM].check_value(f64::INFINITY).is_err());
        assert!(VARIABLES[EPS].check_value(1.0).is_err());
        assert!(VARIABLES[B].check_value(0.0).is_ok());
        assert!(VARIABLES[STEPS_PER_PERIOD].check_value(0.0).is_err());
    }
}
