//! Load: an inertia with a speed-dependent resisting torque (torques in, speed out), for
//! drivetrain co-simulations. Equations and solver notes: `DOCUMENTATION` (the FMU's too).

#[cfg(test)]
mod tests;

use crate::core::model::{Capabilities, Declaration, ModelInfo, Now, Services, Stepping};
use crate::core::units::symbol::*;
use crate::core::variables::{vr, Start, VarType, Variability::*, Variable};
use crate::numerics::stability::RK4_REAL_STABILITY;

crate::rows! {
    INERTIA, COULOMB_TORQUE, COULOMB_SPEED, VISCOUS, QUADRATIC, STEP_SIZE, DRIVE_TORQUE,
    TAKE_OFF_TORQUE, ANGLE, SPEED, RESISTING_TORQUE, KINETIC_ENERGY, DISSIPATED_ENERGY, INPUT_WORK,
    DER_ANGLE, DER_SPEED, DER_DISSIPATED_ENERGY, DER_INPUT_WORK,
}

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
communication step. inputWork adds (driveTorque - takeOffTorque) times each sub-step's angle, exact for held
torques: inputWork = kineticEnergy - kineticEnergy(0) + dissipatedEnergy up to the RK4 error. RK4's stability
on the linearised resistance is checked at every speed the load reaches (the quadratic part's rate
2 q |speed| / inertia grows with the speed): an unstable stepSize is refused, or the step undone, with one
that is stable up to the speed the held torques drive the load to.</p>
<h2>Model Exchange</h2><p>States angle, speed, dissipatedEnergy and inputWork; no events.</p>"#;

/// The fastest the held torques can drive the load: where the viscous and quadratic parts alone
/// balance them (Coulomb friction only slows it); any speed where there is no quadratic part.
fn top_speed(p: &Params) -> f64 {
    let (q, c, net) = (p.quadratic, p.viscous, p.net_torque.abs());
    // Without a quadratic part this is 0/0, and `max` takes the number.
    ((c.hypot(2.0 * (q * net).sqrt()) - c) / (2.0 * q)).max(0.0)
}

/// Why stepSize `h` is unstable at `speed`, and a stepSize stable both there and at every speed
/// the held torques can drive the load to.
fn advice(h: f64, p: &Params, speed: f64) -> String {
    let rate = p.decay_rate(speed);
    let largest = 0.99 * RK4_REAL_STABILITY / p.decay_rate(speed.abs().max(top_speed(p)));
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

/// Parameters and the (held) input torques.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    pub inertia: f64,
    pub coulomb_torque: f64,
    pub coulomb_speed: f64,
    pub viscous: f64,
    pub quadratic: f64,
    /// driveTorque − takeOffTorque, held over the communication step.
    pub net_torque: f64,
}

/// Angle, speed, dissipated energy (the input work is a tally, exact per sub-step).
pub type State = [f64; 3];

/// The components of `State`.
pub mod component {
    pub const ANGLE: usize = 0;
    pub const SPEED: usize = 1;
}

impl Params {
    /// R(w): always against the motion (R(w)·w ≥ 0).
    pub fn resisting(&self, speed: f64) -> f64 {
        self.coulomb_torque * (speed / self.coulomb_speed).tanh()
            + self.viscous * speed
            + self.quadratic * speed * speed.abs()
    }

    /// dR/dw at `speed`, the Coulomb part's slope scaled by `sech2` (sech²(speed/coulombSpeed),
    /// or 1 for its steepest, at w = 0).
    fn slope(&self, speed: f64, sech2: f64) -> f64 {
        self.coulomb_torque / self.coulomb_speed * sech2
            + self.viscous
            + 2.0 * self.quadratic * speed.abs()
    }

    /// The decay rate of a speed perturbation at `speed`, at its largest for the Coulomb part:
    /// what RK4's stability depends on.
    pub fn decay_rate(&self, speed: f64) -> f64 {
        self.slope(speed, 1.0) / self.inertia
    }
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
        capabilities: Capabilities::SMOOTH,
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
    crate::autonomous!();
    type Field = Params;

    fn params(values: &[f64]) -> Params {
        Params {
            inertia: values[INERTIA],
            coulomb_torque: values[COULOMB_TORQUE],
            coulomb_speed: values[COULOMB_SPEED],
            viscous: values[VISCOUS],
            quadratic: values[QUADRATIC],
            net_torque: values[DRIVE_TORQUE] - values[TAKE_OFF_TORQUE],
        }
    }

    fn grid(values: &[f64]) -> (f64, u32) {
        (values[STEP_SIZE], 1)
    }

    fn initial(values: &[f64]) -> State {
        [values[ANGLE], values[SPEED], 0.0]
    }

    fn field(p: &Params, _mode: ()) -> Params {
        *p
    }

    fn flow(p: &Params, _stage: (), y: &State) -> State {
        let speed = y[component::SPEED];
        let resisting = p.resisting(speed);
        [
            speed,
            (p.net_torque - resisting) / p.inertia,
            resisting * speed,
        ]
    }

    fn jacobian_times(p: &Params, _stage: (), y: &State, dy: &State) -> State {
        let speed = y[component::SPEED];
        let sech = 1.0 / (speed / p.coulomb_speed).cosh();
        let slope = p.slope(speed, sech * sech);
        let d_speed = dy[component::SPEED];
        [
            d_speed,
            -slope * d_speed / p.inertia,
            (slope * speed + p.resisting(speed)) * d_speed,
        ]
    }

    /// The torques are constant over the sub-step, so their work is exact for the angle turned.
    fn tally(p: &Params, before: &State, after: &State) -> [f64; 1] {
        [p.net_torque * (after[component::ANGLE] - before[component::ANGLE])]
    }

    fn tally_rate(p: &Params, _stage: (), y: &State) -> [f64; 1] {
        [p.net_torque * y[component::SPEED]]
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        let speed = now.y[component::SPEED];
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
        RK4_REAL_STABILITY / p.decay_rate(y[component::SPEED])
    }

    fn explain_step_limit(p: &Params, y: &State, h: f64) -> String {
        advice(h, p, y[component::SPEED])
    }
}
