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

use crate::core::blob::{Reader, Writer};
use crate::core::model::{
    Capabilities, CoSimulation, EventUpdate, Interface, Model, ModelExchange, ModelInfo, Reached,
};
use crate::core::units::{self, Unit};
use crate::core::variables::{Start, VarType, Variability::*, Variable};
use crate::numerics::fixed_step::{Arrival, Clock, Driver, Field, Point, System};
use physics::{Params, State};

pub const INERTIA: usize = 0;
pub const COULOMB_TORQUE: usize = 1;
pub const COULOMB_SPEED: usize = 2;
pub const VISCOUS: usize = 3;
pub const QUADRATIC: usize = 4;
pub const STEP_SIZE: usize = 5;
pub const DRIVE_TORQUE: usize = 6;
pub const TAKE_OFF_TORQUE: usize = 7;
pub const ANGLE: usize = 8;
pub const SPEED: usize = 9;
pub const RESISTING_TORQUE: usize = 10;
pub const KINETIC_ENERGY: usize = 11;
pub const DISSIPATED_ENERGY: usize = 12;
pub const INPUT_WORK: usize = 13;
pub const DER_ANGLE: usize = 14;
pub const DER_SPEED: usize = 15;
pub const DER_DISSIPATED_ENERGY: usize = 16;
pub const DER_INPUT_WORK: usize = 17;

pub const fn vr(row: usize) -> u32 {
    row as u32 + 1
}

const RAD: Option<&str> = Some("rad");
const RAD_S: Option<&str> = Some("rad/s");
const RAD_S2: Option<&str> = Some("rad/s2");
const N_M: Option<&str> = Some("N.m");
const J: Option<&str> = Some("J");
const W: Option<&str> = Some("W");

/// The default quadratic (fan-like) load: 40 N.m at 375 rad/s, which the default Motor, Shaft and
/// GearPairTorsional drive to a steady state at a pinion speed of 750 rad/s.
pub const DEFAULT_QUADRATIC: f64 = 40.0 / (375.0 * 375.0);

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("inertia", vr(INERTIA), Fixed, Start::Real(0.02), (Some(1e-12), Some(1e30)), Some("kg.m2"),
        "moment of inertia"),
    Variable::parameter("coulombTorque", vr(COULOMB_TORQUE), Tunable, Start::Real(0.0), (Some(0.0), Some(1e12)), N_M,
        "constant resisting torque (Coulomb friction), smoothed over +-coulombSpeed"),
    Variable::parameter("coulombSpeed", vr(COULOMB_SPEED), Tunable, Start::Real(1.0), (Some(1e-9), Some(1e12)), RAD_S,
        "speed over which the Coulomb torque builds up: coulombTorque*tanh(speed/coulombSpeed)"),
    Variable::parameter("viscousCoefficient", vr(VISCOUS), Tunable, Start::Real(0.0), (Some(0.0), Some(1e12)), Some("N.m.s/rad"),
        "resisting torque per unit speed"),
    Variable::parameter("quadraticCoefficient", vr(QUADRATIC), Tunable, Start::Real(DEFAULT_QUADRATIC), (Some(0.0), Some(1e12)), Some("N.m.s2/rad2"),
        "resisting torque per speed squared (fan, propeller): quadraticCoefficient*speed*|speed|"),
    Variable::parameter("stepSize", vr(STEP_SIZE), Fixed, Start::Real(1e-5), (Some(1e-12), Some(1.0)), Some("s"),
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

const UNITS: &[Unit] = &[
    units::KG_M2,
    units::N_M,
    units::RAD,
    units::RAD_PER_S,
    units::RAD_PER_S2,
    units::N_M_S_PER_RAD,
    units::N_M_S2_PER_RAD2,
    units::J,
    units::W,
    units::S,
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
A stepSize for which RK4 is unstable on the linearised resistance is refused.</p>
<h2>Model Exchange</h2><p>States angle, speed, dissipatedEnergy and inputWork; no events.</p>"#;

/// RK4's stability limit on the real axis: |h·λ| ≤ 2.785 for y' = −λy.
const RK4_REAL_STABILITY: f64 = 2.785;

/// Refuse a stepSize for which RK4 is unstable on the resistance linearised at the start speed.
fn check_stability(values: &[f64]) -> Result<(), String> {
    let p = Params::of(values);
    let rate = p.decay_rate(values[SPEED]);
    let h = values[STEP_SIZE];
    if h * rate <= RK4_REAL_STABILITY {
        return Ok(());
    }
    Err(format!(
        "stepSize = {h:e} s is unstable for RK4 on the linearised resistance (decay rate {rate:e} \
         1/s at the start speed): use stepSize <= {:.3e}",
        0.99 * RK4_REAL_STABILITY / rate
    ))
}

pub struct Load;

/// The equations for the shared driver: smooth, one branch, no time dependence.
pub struct Inertia {
    params: Params,
}

/// The work of the input torques, added per sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Work {
    pub input: f64,
}

impl System for Inertia {
    type Y = State;
    type Branch = ();
    type Stage = ();
    type Extra = Work;

    fn locates(&self) -> bool {
        false
    }

    fn stage_on_grid(&self, _half: usize) {}

    fn stage_after(&self, _half: usize, _dt: f64) {}

    fn derivative(&self, _field: Field<()>, _stage: (), y: &State) -> State {
        self.params.derivative(y)
    }

    fn branch_of(&self, _y: &State) {}

    fn exit(&self, _from: (), _to: ()) -> (f64, ()) {
        unreachable!("one branch: no crossings")
    }

    fn gap(&self, _y: &State, _boundary: f64) -> f64 {
        unreachable!("one branch: no crossings")
    }

    fn gap_rate(&self, _y: &State) -> f64 {
        unreachable!("one branch: no crossings")
    }

    fn gap_scale(&self, _boundary: f64) -> f64 {
        unreachable!("one branch: no crossings")
    }

    /// The torques are constant over the sub-step, so their work is exact for the angle turned.
    fn after_sub_step(&self, work: &mut Work, before: &State, after: &mut State) {
        work.input += self.params.net_torque() * (after.angle - before.angle);
    }

    fn at_grid_point(&self, _work: &mut Work, _y: &State, _time: impl Fn() -> f64) {}
}

pub type Sim = Driver<Inertia>;

fn outputs(values: &[f64], y: &State, input_work: f64, row: usize) -> f64 {
    let p = Params::of(values);
    match row {
        ANGLE => y.angle,
        SPEED => y.speed,
        RESISTING_TORQUE => p.resisting(y.speed),
        KINETIC_ENERGY => 0.5 * p.inertia * y.speed * y.speed,
        DISSIPATED_ENERGY => y.dissipated,
        INPUT_WORK => input_work,
        DER_ANGLE => y.speed,
        DER_SPEED => p.derivative(y).speed,
        DER_DISSIPATED_ENERGY => p.derivative(y).dissipated,
        DER_INPUT_WORK => p.net_torque() * y.speed,
        other => unreachable!("row {other} is not an output of Load"),
    }
}

impl Model for Load {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Load",
        description: "Rotating inertia with a speed-dependent resisting torque (Coulomb, viscous, \
                      quadratic), torques in and speed out, for drivetrain co-simulations",
        variables: VARIABLES,
        units: UNITS,
        default_stop_time: 1.0,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
        event_indicators: &[],
        capabilities: Capabilities {
            needs_completed_integrator_step: false,
            step_events: false,
        },
    };

    fn check(values: &[f64], interface: Interface) -> Result<(), String> {
        match interface {
            Interface::CoSimulation => check_stability(values),
            Interface::ModelExchange => Ok(()),
        }
    }
}

impl CoSimulation for Load {
    type Sim = Sim;
    type SimState = Point<Inertia>;

    fn start(values: &[f64], start_time: f64) -> Sim {
        let h = values[STEP_SIZE];
        let clock = Clock {
            t_start: start_time,
            h,
            cycle: h,
            steps_per_cycle: 1,
        };
        let y = State {
            angle: values[ANGLE],
            speed: values[SPEED],
            dissipated: 0.0,
        };
        let system = Inertia {
            params: Params::of(values),
        };
        Driver::new(system, clock, y, Work { input: 0.0 })
    }

    fn update(sim: &mut Sim, values: &[f64]) {
        sim.system.params = Params::of(values);
    }

    fn output(sim: &Sim, values: &[f64], row: usize) -> f64 {
        outputs(values, &sim.now.y, sim.now.extra.input, row)
    }

    fn time(sim: &Sim) -> f64 {
        sim.time()
    }

    fn sub_step(sim: &Sim) -> f64 {
        sim.clock.h
    }

    fn sub_steps_to(sim: &Sim, t: f64) -> u64 {
        sim.grid_point_of(t)
            .steps
            .saturating_sub(sim.grid_point().steps)
    }

    fn advance(sim: &mut Sim, t: f64, _stop_at_event: bool) -> Reached {
        let target = sim.grid_point_of(t);
        match sim.advance_to::<false>(target) {
            Arrival::Target | Arrival::Crossing => Reached::Target,
        }
    }

    fn is_finite(sim: &Sim) -> bool {
        let y = &sim.now.y;
        [y.angle, y.speed, y.dissipated, sim.now.extra.input]
            .iter()
            .all(|v| v.is_finite())
    }

    fn state(sim: &Sim) -> Point<Inertia> {
        sim.now
    }

    fn restore(
        _existing: Option<Sim>,
        values: &[f64],
        start_time: f64,
        state: Point<Inertia>,
    ) -> Sim {
        let mut sim = Self::start(values, start_time);
        sim.now = state;
        sim
    }

    fn write_state(s: &Point<Inertia>, out: &mut Writer) {
        for value in [s.y.angle, s.y.speed, s.y.dissipated, s.extra.input] {
            out.f64(value);
        }
        out.u64(s.cycles);
        out.f64(s.offset);
    }

    fn read_state(
        r: &mut Reader,
        values: &[f64],
        _start_time: f64,
    ) -> Result<Point<Inertia>, String> {
        let y = State {
            angle: r.finite("angle")?,
            speed: r.finite("speed")?,
            dissipated: r.finite("dissipated energy")?,
        };
        let input = r.finite("input work")?;
        let cycles = r.u64()?;
        let offset = r.finite("offset")?;
        if cycles >= 1 << 53 {
            return Err(format!(
                "the serialized state is {cycles} sub-steps in: more than 2^53"
            ));
        }
        if !(0.0..values[STEP_SIZE]).contains(&offset) {
            return Err(format!(
                "the serialized state's offset {offset} is outside one sub-step"
            ));
        }
        Ok(Point {
            y,
            branch: (),
            cycles,
            phase: 0,
            offset,
            extra: Work { input },
        })
    }
}

impl ModelExchange for Load {
    type Discrete = ();

    fn initial(values: &[f64], _start_time: f64, x: &mut [f64]) {
        x.copy_from_slice(&[values[ANGLE], values[SPEED], 0.0, 0.0]);
    }

    fn derivatives(values: &[f64], _t: f64, x: &[f64], _d: &(), dx: &mut [f64]) {
        let y = State {
            angle: x[0],
            speed: x[1],
            dissipated: x[2],
        };
        for (slot, row) in
            dx.iter_mut()
                .zip([DER_ANGLE, DER_SPEED, DER_DISSIPATED_ENERGY, DER_INPUT_WORK])
        {
            *slot = outputs(values, &y, x[3], row);
        }
    }

    fn event_indicators(_values: &[f64], _t: f64, _x: &[f64], _d: &(), _z: &mut [f64]) {}

    fn event_update(_values: &[f64], _t: f64, _x: &mut [f64], _d: &mut ()) -> EventUpdate {
        EventUpdate::default()
    }

    fn output(values: &[f64], _t: f64, x: &[f64], _d: &(), row: usize) -> f64 {
        let y = State {
            angle: x[0],
            speed: x[1],
            dissipated: x[2],
        };
        outputs(values, &y, x[3], row)
    }

    fn write_discrete(_d: &(), _out: &mut Writer) {}

    fn read_discrete(_r: &mut Reader, _values: &[f64]) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests;
