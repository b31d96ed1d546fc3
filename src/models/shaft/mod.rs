//! Shaft: a torsional spring-damper between two flanges, for drivetrain co-simulations (speeds in,
//! torque out):
//!
//! ```text
//! twist' = speedA − speedB,    torque = stiffness·twist + damping·(speedA − speedB)
//! ```
//! `torque` acts on flange B in the direction of rotation and on flange A against it. One state,
//! the twist (its start value is the initial twist), and the dissipated energy integrated with it.
//! Co-Simulation holds the speeds constant over a communication step (as every master does), so
//! the twist is integrated exactly: from the last time the inputs or parameters changed, the twist
//! grows linearly; results at a time do not depend on how the master cut the steps between two
//! input changes. Model Exchange integrates the same equations.

use crate::core::blob::{Reader, Writer};
use crate::core::model::{
    Capabilities, CoSimulation, EventUpdate, Model, ModelExchange, ModelInfo, Reached,
};
use crate::core::units::{self, Unit};
use crate::core::variables::{Start, VarType, Variability::*, Variable};

pub const STIFFNESS: usize = 0;
pub const DAMPING: usize = 1;
pub const SPEED_A: usize = 2;
pub const SPEED_B: usize = 3;
pub const TWIST: usize = 4;
pub const TORQUE: usize = 5;
pub const ELASTIC_ENERGY: usize = 6;
pub const DISSIPATED_ENERGY: usize = 7;
pub const DER_TWIST: usize = 8;
pub const DER_DISSIPATED_ENERGY: usize = 9;

pub const fn vr(row: usize) -> u32 {
    row as u32 + 1
}

const RAD: Option<&str> = Some("rad");
const RAD_S: Option<&str> = Some("rad/s");
const N_M: Option<&str> = Some("N.m");
const J: Option<&str> = Some("J");
const W: Option<&str> = Some("W");

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("stiffness", vr(STIFFNESS), Tunable, Start::Real(2000.0), (Some(0.0), Some(1e12)), Some("N.m/rad"),
        "torsional stiffness"),
    Variable::parameter("damping", vr(DAMPING), Tunable, Start::Real(1.0), (Some(0.0), Some(1e12)), Some("N.m.s/rad"),
        "torsional damping"),
    Variable::input("speedA", vr(SPEED_A), 0.0, RAD_S, "speed of flange A (the driving side)").within(-1e12, 1e12),
    Variable::input("speedB", vr(SPEED_B), 0.0, RAD_S, "speed of flange B (the driven side)").within(-1e12, 1e12),
    Variable::output("twist", vr(TWIST), Continuous, Start::Real(0.0), RAD,
        "angle of flange A minus angle of flange B; its start value is the initial twist", &[]).within(-1e12, 1e12),
    Variable::output("torque", vr(TORQUE), Continuous, Start::None(VarType::Real), N_M,
        "stiffness*twist + damping*(speedA - speedB): drives flange B, resists flange A",
        &[vr(SPEED_A), vr(SPEED_B), vr(TWIST)]),
    Variable::output("elasticEnergy", vr(ELASTIC_ENERGY), Continuous, Start::None(VarType::Real), J,
        "stiffness*twist^2/2", &[vr(TWIST)]),
    Variable::output("dissipatedEnergy", vr(DISSIPATED_ENERGY), Continuous, Start::None(VarType::Real), J,
        "energy dissipated by the damping since the start", &[]),
    Variable::local("der(twist)", vr(DER_TWIST), RAD_S, "speedA - speedB")
        .derivative_of(vr(TWIST)).depending_on(&[vr(SPEED_A), vr(SPEED_B)]),
    Variable::local("der(dissipatedEnergy)", vr(DER_DISSIPATED_ENERGY), W, "damping*(speedA - speedB)^2")
        .derivative_of(vr(DISSIPATED_ENERGY)).depending_on(&[vr(SPEED_A), vr(SPEED_B)]),
];

const UNITS: &[Unit] = &[
    units::N_M_PER_RAD,
    units::N_M_S_PER_RAD,
    units::RAD,
    units::RAD_PER_S,
    units::N_M,
    units::J,
    units::W,
];

const DOCUMENTATION: &str = r#"<h2>Equations</h2>
<pre>
twist' = speedA - speedB
torque = stiffness twist + damping (speedA - speedB)
</pre>
<p>Speeds in, torque out: <code>torque</code> drives flange B and resists flange A. Connect speedA/speedB to
the speed outputs of the inertias on either side (a motor rotor, a gear, a load) and torque to their torque
inputs. The torque depends directly on the speeds (through the damping).</p>
<h2>Co-Simulation</h2>
<p>The speeds are held constant over a communication step, as a master delivers them, and the twist is
integrated exactly: it grows linearly from the last time the inputs or parameters changed, so results do
not depend on how the master cut the steps in between. elasticEnergy + dissipatedEnergy equals the work
torque*(speedA - speedB) put in.</p>
<h2>Model Exchange</h2><p>States twist and dissipatedEnergy; no events.</p>"#;

pub struct Shaft;

fn relative_speed(values: &[f64]) -> f64 {
    values[SPEED_A] - values[SPEED_B]
}

/// Since the last change of inputs or parameters: where the twist and the dissipated energy were
/// then, and the rates they grow at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Twist {
    pub anchor_time: f64,
    pub anchor_twist: f64,
    pub anchor_dissipated: f64,
    pub rate: f64,
    pub dissipation: f64,
    pub now: f64,
}

impl Twist {
    fn twist(&self) -> f64 {
        self.anchor_twist + self.rate * (self.now - self.anchor_time)
    }

    fn dissipated(&self) -> f64 {
        self.anchor_dissipated + self.dissipation * (self.now - self.anchor_time)
    }

    /// Start growing at the rates of `values` from now.
    fn anchor(&mut self, values: &[f64]) {
        let rate = relative_speed(values);
        *self = Twist {
            anchor_time: self.now,
            anchor_twist: self.twist(),
            anchor_dissipated: self.dissipated(),
            rate,
            dissipation: values[DAMPING] * rate * rate,
            now: self.now,
        };
    }
}

fn outputs(values: &[f64], twist: f64, dissipated: f64, row: usize) -> f64 {
    let rate = relative_speed(values);
    match row {
        TWIST => twist,
        TORQUE => values[STIFFNESS] * twist + values[DAMPING] * rate,
        ELASTIC_ENERGY => 0.5 * values[STIFFNESS] * twist * twist,
        DISSIPATED_ENERGY => dissipated,
        DER_TWIST => rate,
        DER_DISSIPATED_ENERGY => values[DAMPING] * rate * rate,
        other => unreachable!("row {other} is not an output of Shaft"),
    }
}

impl Model for Shaft {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Shaft",
        description: "Torsional shaft: a spring-damper between two flanges (speeds in, torque \
                      out), for drivetrain co-simulations with GearPairTorsional, Motor and Load",
        variables: VARIABLES,
        units: UNITS,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
        event_indicators: &[],
        capabilities: Capabilities {
            needs_completed_integrator_step: false,
            step_events: false,
        },
    };
}

impl CoSimulation for Shaft {
    type Sim = Twist;
    type SimState = Twist;

    fn start(values: &[f64], start_time: f64) -> Twist {
        let mut sim = Twist {
            anchor_time: start_time,
            anchor_twist: values[TWIST],
            anchor_dissipated: 0.0,
            rate: 0.0,
            dissipation: 0.0,
            now: start_time,
        };
        sim.anchor(values);
        sim
    }

    fn update(sim: &mut Twist, values: &[f64]) {
        sim.anchor(values);
    }

    fn output(sim: &Twist, values: &[f64], row: usize) -> f64 {
        outputs(values, sim.twist(), sim.dissipated(), row)
    }

    fn time(sim: &Twist) -> f64 {
        sim.now
    }

    /// Exact integration: no sub-steps. The time tolerance uses the resolution of time alone.
    fn sub_step(_sim: &Twist) -> f64 {
        f64::INFINITY
    }

    fn sub_steps_to(_sim: &Twist, _t: f64) -> u64 {
        0
    }

    fn advance(sim: &mut Twist, t: f64, _stop_at_event: bool) -> Reached {
        sim.now = t;
        Reached::Target
    }

    fn is_finite(sim: &Twist) -> bool {
        sim.twist().is_finite() && sim.dissipated().is_finite()
    }

    fn state(sim: &Twist) -> Twist {
        *sim
    }

    fn restore(_existing: Option<Twist>, _values: &[f64], _start_time: f64, state: Twist) -> Twist {
        state
    }

    fn write_state(s: &Twist, out: &mut Writer) {
        for value in [
            s.anchor_time,
            s.anchor_twist,
            s.anchor_dissipated,
            s.rate,
            s.dissipation,
            s.now,
        ] {
            out.f64(value);
        }
    }

    fn read_state(r: &mut Reader, values: &[f64], start_time: f64) -> Result<Twist, String> {
        let s = Twist {
            anchor_time: r.finite("anchor time")?,
            anchor_twist: r.finite("twist")?,
            anchor_dissipated: r.finite("dissipated energy")?,
            rate: r.finite("twist rate")?,
            dissipation: r.finite("dissipation rate")?,
            now: r.finite("time")?,
        };
        let rate = relative_speed(values);
        if s.rate != rate || s.dissipation != values[DAMPING] * rate * rate {
            return Err("the serialized state's rates do not match its speeds and damping".into());
        }
        if !(start_time <= s.anchor_time && s.anchor_time <= s.now) {
            return Err(format!(
                "the serialized state's times are out of order: start {start_time}, last input \
                 change {}, now {}",
                s.anchor_time, s.now
            ));
        }
        if s.anchor_dissipated < 0.0 {
            return Err("the serialized state's dissipated energy is negative".into());
        }
        Ok(s)
    }
}

impl ModelExchange for Shaft {
    type Discrete = ();

    fn initial(values: &[f64], _start_time: f64, x: &mut [f64]) {
        x.copy_from_slice(&[values[TWIST], 0.0]);
    }

    fn derivatives(values: &[f64], _t: f64, _x: &[f64], _d: &(), dx: &mut [f64]) {
        dx[0] = outputs(values, 0.0, 0.0, DER_TWIST);
        dx[1] = outputs(values, 0.0, 0.0, DER_DISSIPATED_ENERGY);
    }

    fn event_indicators(_values: &[f64], _t: f64, _x: &[f64], _d: &(), _z: &mut [f64]) {}

    fn event_update(_values: &[f64], _t: f64, _x: &mut [f64], _d: &mut ()) -> EventUpdate {
        EventUpdate::default()
    }

    fn output(values: &[f64], _t: f64, x: &[f64], _d: &(), row: usize) -> f64 {
        outputs(values, x[0], x[1], row)
    }

    fn write_discrete(_d: &(), _out: &mut Writer) {}

    fn read_discrete(_r: &mut Reader, _values: &[f64]) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::variables::check_table;

    fn values(speed_a: f64, speed_b: f64) -> Vec<f64> {
        let mut v: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
        v[SPEED_A] = speed_a;
        v[SPEED_B] = speed_b;
        v
    }

    #[test]
    fn the_table_is_consistent() {
        check_table(VARIABLES);
    }

    /// Constant speeds: the twist grows linearly, the torque is the spring-damper law, and the
    /// energy balance elastic + dissipated = ∫ torque·(speedA − speedB) dt holds exactly.
    #[test]
    fn twist_torque_and_energy_balance_under_constant_speeds() {
        let v = values(10.0, 9.5);
        let mut sim = Shaft::start(&v, 0.0);
        Shaft::advance(&mut sim, 0.2, false);
        let twist = <Shaft as CoSimulation>::output(&sim, &v, TWIST);
        assert!((twist - 0.1).abs() < 1e-15, "{twist}");
        let torque = <Shaft as CoSimulation>::output(&sim, &v, TORQUE);
        assert!((torque - (2000.0 * 0.1 + 1.0 * 0.5)).abs() < 1e-12);
        // work of the torque: ∫ (k·0.5·t + d·0.5)·0.5 dt from 0 to 0.2
        let work = 0.5 * (2000.0 * 0.5 * 0.2 * 0.2 / 2.0 + 1.0 * 0.5 * 0.2);
        let stored = <Shaft as CoSimulation>::output(&sim, &v, ELASTIC_ENERGY)
            + <Shaft as CoSimulation>::output(&sim, &v, DISSIPATED_ENERGY);
        assert!((stored - work).abs() < 1e-12, "{stored} vs {work}");
    }

    /// Cutting the time between two input changes into steps changes nothing, bit for bit.
    #[test]
    fn results_do_not_depend_on_how_the_steps_are_cut() {
        let v = values(3.0, -1.25);
        let mut one = Shaft::start(&v, 0.5);
        Shaft::advance(&mut one, 2.0, false);
        let mut many = Shaft::start(&v, 0.5);
        for k in 1..=1000 {
            Shaft::advance(&mut many, 0.5 + 1.5 * k as f64 / 1000.0, false);
        }
        for row in [TWIST, TORQUE, ELASTIC_ENERGY, DISSIPATED_ENERGY] {
            let a = <Shaft as CoSimulation>::output(&one, &v, row);
            let b = <Shaft as CoSimulation>::output(&many, &v, row);
            assert_eq!(a.to_bits(), b.to_bits(), "row {row}");
        }
    }

    /// A change of the speeds re-anchors: the twist keeps what it had and grows at the new rate.
    #[test]
    fn a_speed_change_continues_from_the_twist_reached() {
        let mut v = values(1.0, 0.0);
        let mut sim = Shaft::start(&v, 0.0);
        Shaft::advance(&mut sim, 1.0, false);
        v[SPEED_B] = 3.0;
        Shaft::update(&mut sim, &v);
        Shaft::advance(&mut sim, 1.5, false);
        let twist = <Shaft as CoSimulation>::output(&sim, &v, TWIST);
        assert!((twist - (1.0 - 2.0 * 0.5)).abs() < 1e-15, "{twist}");
    }
}
