//! Load: an inertia with a speed-dependent resisting torque, for drivetrain co-simulations
//! (torques in, speed out):
//!
//! ```text
//! inertia·speed' = driveTorque − takeOffTorque − R(speed)
//! R(w) = coulombTorque·tanh(w/coulombSpeed) + viscousCoefficient·w + quadraticCoefficient·w·|w|
//! ```
//! The Coulomb part is smoothed over ±coulombSpeed so that the right-hand side stays smooth for
//! RK4. With no resistance it is a plain inertia, e.g. a motor rotor between a Motor's torque
//! (driveTorque) and a Shaft (takeOffTorque). Co-Simulation integrates with fixed RK4 sub-steps
//! of `stepSize` on the grid t_start + k·stepSize (the shared driver), so results at grid points do
//! not depend on the communication step.

pub mod physics;
#[cfg(test)]
mod tests;

use crate::core::model::{Capabilities, Declaration, ModelInfo, Now, Services, Steady, Stepping};
use crate::core::units::symbol::*;
use crate::core::variables::{vr, Start, VarType, Variability::*, Variable};
use physics::{Params, State};

crate::rows!(
    INERTIA, COULOMB_TORQUE, COULOMB_SPEED, VISCOUS, QUADRATIC, STEP_SIZE, DRIVE_TORQUE,
    TAKE_OFF_TORQUE, ANGLE, SPEED, RESISTING_TORQUE, KINETIC_ENERGY, DISSIPATED_ENERGY, INPUT_WORK,
    DER_ANGLE, DER_SPEED, DER_DISSIPATED_ENERGY, DER_INPUT_WORK,
);

/// The default quadratic (fan-like) load: 40 N.m at 375 rad/s, which the default Motor, Shaft and
/// GearPairTorsional drive to a steady state at a pinion speed of 750 rad/s.
pub const DEFAULT_QUADRATIC: f64 = 40.0 / (375.0 * 375.0);

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("inertia", vr(INERTIA), Fixed, Start::Real(0.02), (Some(1e-12), Some(1e30)), KG_M2,
        "moment of inertia"),
    Variable::parameter("coulombTorque", vr(COULOMB_TORQUE), Tunable, Start::Real(0.0), (Some(0.0), Some(1e12)), N_M,
        "constant resisting torque (Coulomb friction), smoothed over +-coulombSpeed"),
    Variable::parameter("coulombSpeed", vr(COULOMB_SPEED), Tunable, Start::Real(1.0), (Some(1e-9), Some(1e12)), RAD_S,
        "speed over which the Coulomb torque builds up: coulombTorque*tanh(speed/coulombSpeed)"),
    Variable::parameter("viscousCoefficient", vr(VISCOUS), Tunable, Start::Real(0.0), (Some(0.0), Some(1e12)), N_M_S_PER_RAD,
        "resisting torque per unit speed"),
    Variable::parameter("quadraticCoefficient", vr(QUADRATIC), Tunable, Start::Real(DEFAULT_QUADRATIC), (Some(0.0), Some(1e12)), N_M_S2_PER_RAD2,
        "resisting torque per speed squared (fan, propeller): quadraticCoefficient*speed*|speed|"),
    Variable::parameter("stepSize", vr(STEP_SIZE), Fixed, Start::Real(1e-5), (Some(1e-12), Some(1.0)), S,
        "RK4 sub-step (Co-Simulation; refused where RK4 would be unstable)"),
    Variable::input("driveTorque", vr(DRIVE_TORQUE), 0.0, N_M, "torque driving the inertia (e.g. from a shaft)").within(-1e12, 1e12),
    Variable::input("takeOffTorque", vr(TAKE_OFF_TORQUE), 0.0, N_M,
        "torque taken off through a second flange (e.g. a shaft driven by this inertia); 0 for an end load").within(-1e12, 1e12),
    Variable::output("angle", vr(ANGLE), Continuous, Start::Real(0.0), RAD,
        "angle; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("speed", vr(SPEED), Continuous, Start::Real(0.0), RAD_S,
        "speed; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("resistingTorque", vr(RESISTING_TORQUE), Continuous, Start::None(VarType::Real), N_M,
        "R(speed)", &[vr(SPEED)]),
    Variable::output("kineticEnergy", vr(KINETIC_ENERGY), Continuous, Start::None(VarType::Real), J,
        "inertia*speed^2/2", &[vr(SPEED)]),
    Variable::output("dissipatedEnergy", vr(DISSIPATED_ENERGY), Continuous, Start::None(VarType::Real), J,
        "energy dissipated by the resisting torque since the start", &[]),
    Variable::output("inputWork", vr(INPUT_WORK), Continuous, Start::None(VarType::Real), J,
        "work of driveTorque - takeOffTorque since the start", &[]),
    Variable::local("der(angle)", vr(DER_ANGLE), RAD_S, "speed")
        .derivative_of(vr(ANGLE)).depending_on(&[vr(SPEED)]),
    Variable::local("der(speed)", vr(DER_SPEED), RAD_S2, "(driveTorque - takeOffTorque - R(speed))/inertia")
        .derivative_of(vr(SPEED)).depending_on(&[vr(DRIVE_TORQUE), vr(TAKE_OFF_TORQUE), vr(SPEED)]),
    Variable::local("der(dissipatedEnergy)", vr(DER_DISSIPATED_ENERGY), W, "R(speed)*speed")
        .derivative_of(vr(DISSIPATED_ENERGY)).depending_on(&[vr(SPEED)]),
    Variable::local("der(inputWork)", vr(DER_INPUT_WORK), W, "(driveTorque - takeOffTorque)*speed")
        .derivative_of(vr(INPUT_WORK)).depending_on(&[vr(DRIVE_TORQUE), vr(TAKE_OFF_TORQUE), vr(SPEED)]),
];

const DOCUMENTATION: &str = r#"<h2>Equations</h2>
<pre>
inertia speed' = driveTorque - takeOffTorque - R(speed),   angle' = speed
R(w) = coulombTorque tanh(w/coulombSpeed) + viscousCoefficient w + quadraticCoefficient w |w|
</pre>
<p>Torques in, speed out. As an end load, connect driveTorque to a shaft's torque and leave takeOffTorque at 0;
as a motor rotor (no resistance), driveTorque from the Motor and takeOffTorque from the shaft it drives.</p>
<h2>Co-Simulation</h2>
<p>Classical RK4 with fixed sub-steps of stepSize on the grid t_start + k stepSize, the torques held over the
communication step. inputWork adds (driveTorque - takeOffTorque) times the angle of each sub-step, exact for
the torques held, so inputWork = kineticEnergy - kineticEnergy(0) + dissipatedEnergy up to the RK4 error.
RK4's stability on the linearised resistance is checked at every speed the load reaches: a stepSize
unstable at the start speed is refused, and a step that speeds the load up to where the stepSize is
unstable (the quadratic resistance's rate 2 q |speed| / inertia grows with the speed) is undone with
the stepSize that would be stable there.</p>
<h2>Model Exchange</h2><p>States angle, speed, dissipatedEnergy and inputWork; no events.</p>"#;

/// RK4's stability limit on the real axis: |h·λ| ≤ 2.785 for y' = −λy.
const RK4_REAL_STABILITY: f64 = 2.785;

/// The largest stable stepSize at `speed`, with a margin (0.99).
fn stable_step(p: &Params, speed: f64) -> f64 {
    0.99 * RK4_REAL_STABILITY / p.decay_rate(speed)
}

/// The speed at which the resistance balances the net torque (R is increasing): where a held
/// torque takes the load.
fn balancing_speed(p: &Params) -> f64 {
    let net = p.net_torque();
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    while p.resisting(hi) < net && hi < 1e12 {
        hi *= 2.0;
    }
    while p.resisting(lo) > net && lo > -1e12 {
        lo *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if p.resisting(mid) < net {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Why stepSize `h` is unstable at `speed`, and the stepSize stable both there and at the speed
/// the held torques drive the load to.
fn advice(h: f64, p: &Params, speed: f64) -> String {
    let rate = p.decay_rate(speed);
    let largest = stable_step(p, speed).min(stable_step(p, balancing_speed(p)));
    let lowest = VARIABLES[STEP_SIZE].min.expect("stepSize has a minimum");
    let fix = if largest >= lowest {
        format!("use stepSize <= {largest:.3e}")
    } else {
        format!("no stepSize down to its minimum {lowest:e} s is stable: raise the inertia or lower the resistance")
    };
    format!(
        "stepSize = {h:e} s is unstable for RK4 on the resistance linearised at speed {speed:e} \
         rad/s (decay rate {rate:e} 1/s): {fix}"
    )
}

pub struct Load;

impl Declaration for Load {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Load",
        description: "Rotating inertia with a speed-dependent resisting torque (Coulomb, viscous, \
                      quadratic), torques in and speed out, for drivetrain co-simulations",
        variables: VARIABLES,
        default_stop_time: 1.0,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
        event_indicators: &[],
        capabilities: Capabilities {
            needs_completed_integrator_step: false,
            step_events: false,
            model_exchange: true,
        },
    };
    const MODES: &'static [()] = &[()];
    const STEPPING: Stepping = Stepping::Rk4;
    const SERVICES: Services = Services::NONE;
    /// A tanh per stage.
    const RK4_COST: u64 = 2;

    type State = State;
    type Tangents = [State; 0];
    /// The work of the input torques.
    type Tally = [f64; 1];
    type Guards = [f64; 0];
    type Mode = ();
    type Params = Params;
    type Time = Steady;
    type Stage = ();
    type Field = Params;

    fn params(values: &[f64]) -> Params {
        Params::of(values)
    }

    fn grid(values: &[f64]) -> (f64, u32) {
        (values[STEP_SIZE], 1)
    }

    fn time_basis(_values: &[f64], _steps: u32, _t_start: f64) -> Steady {
        Steady
    }

    fn stage(_p: &Params, _phase: ()) {}

    fn initial(values: &[f64]) -> State {
        [values[ANGLE], values[SPEED], 0.0]
    }

    fn field(p: &Params, _mode: ()) -> Params {
        *p
    }

    fn flow(p: &Params, _stage: (), y: &State) -> State {
        p.derivative(y)
    }

    fn jacobian_times(p: &Params, _stage: (), y: &State, dy: &State) -> State {
        p.jacobian_times(y, dy)
    }

    /// The torques are constant over the sub-step, so their work is exact for the angle turned.
    fn tally(p: &Params, before: &State, after: &State) -> [f64; 1] {
        [p.net_torque() * (after[physics::component::ANGLE] - before[physics::component::ANGLE])]
    }

    fn tally_rate(p: &Params, _stage: (), y: &State) -> [f64; 1] {
        [p.net_torque() * y[physics::component::SPEED]]
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        let speed = now.y[physics::component::SPEED];
        match row {
            RESISTING_TORQUE => p.resisting(speed),
            KINETIC_ENERGY => 0.5 * p.inertia * speed * speed,
            other => unreachable!("row {other} is not an output of Load"),
        }
    }

    const STATE_LIMITED: bool = true;

    /// Stable at every speed reached (and at the start speed, when the run starts or the
    /// resistance changes).
    fn step_limit(p: &Params, y: &State) -> f64 {
        RK4_REAL_STABILITY / p.decay_rate(y[physics::component::SPEED])
    }

    fn explain_step_limit(p: &Params, y: &State, h: f64) -> String {
        advice(h, p, y[physics::component::SPEED])
    }
}
