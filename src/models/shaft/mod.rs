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

use crate::core::model::{Capabilities, Declaration, ModelInfo, Now, Services, Stepping};
use crate::core::units::symbol::*;
use crate::core::variables::{vr, Start, VarType, Variability::*, Variable};

crate::rows! {
    STIFFNESS, DAMPING, SPEED_A, SPEED_B, TWIST, TORQUE, ELASTIC_ENERGY, DISSIPATED_ENERGY,
    DER_TWIST, DER_DISSIPATED_ENERGY,
}

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("stiffness", vr(STIFFNESS), Tunable, Start::Real(2000.0), (Some(0.0), Some(1e12)), N_M_PER_RAD,
        "torsional stiffness"),
    Variable::parameter("damping", vr(DAMPING), Tunable, Start::Real(1.0), (Some(0.0), Some(1e12)), N_M_S_PER_RAD,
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

/// (twist, dissipated energy)
pub type State = [f64; 2];

/// The held speeds and the shaft's coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    stiffness: f64,
    damping: f64,
    /// speedA − speedB
    rate: f64,
}

impl Params {
    /// damping·rate², the dissipated power.
    fn dissipation(&self) -> f64 {
        self.damping * self.rate * self.rate
    }
}

impl Declaration for Shaft {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Shaft",
        description: "Torsional shaft: a spring-damper between two flanges (speeds in, torque \
                      out), for drivetrain co-simulations with GearPairTorsional, Motor and Load",
        variables: VARIABLES,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
        event_indicators: &[],
        capabilities: Capabilities::SMOOTH,
    };
    const MODES: &'static [()] = &[()];
    /// The held speeds make the twist grow linearly: exact, no sub-steps.
    const STEPPING: Stepping = Stepping::Exact;
    const SERVICES: Services = Services::NONE;

    type State = State;
    type Tangents = [State; 0];
    type Tally = [f64; 0];
    type Guards = [f64; 0];
    type Mode = ();
    type Params = Params;
    crate::autonomous!();
    type Field = Params;

    fn params(values: &[f64]) -> Params {
        Params {
            stiffness: values[STIFFNESS],
            damping: values[DAMPING],
            rate: values[SPEED_A] - values[SPEED_B],
        }
    }

    fn initial(values: &[f64]) -> State {
        [values[TWIST], 0.0]
    }

    fn field(p: &Params, _mode: ()) -> Params {
        *p
    }

    fn flow(p: &Params, _stage: (), _y: &State) -> State {
        [p.rate, p.dissipation()]
    }

    fn jacobian_times(_p: &Params, _stage: (), _y: &State, _dy: &State) -> State {
        [0.0, 0.0]
    }

    fn exact(p: &Params, _mode: (), anchor: &State, elapsed: f64) -> State {
        [
            anchor[0] + p.rate * elapsed,
            anchor[1] + p.dissipation() * elapsed,
        ]
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        let twist = now.y[0];
        match row {
            TORQUE => p.stiffness * twist + p.damping * p.rate,
            ELASTIC_ENERGY => 0.5 * p.stiffness * twist * twist,
            other => unreachable!("row {other} is not an output of Shaft"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::cosim::testing::{out, run};
    use crate::numerics::roles::check_roles;

    fn values(speed_a: f64, speed_b: f64) -> Vec<f64> {
        let mut v: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
        v[SPEED_A] = speed_a;
        v[SPEED_B] = speed_b;
        v
    }

    #[test]
    fn the_table_is_consistent() {
        check_roles::<Shaft>();
    }

    /// Constant speeds: the twist grows linearly, the torque is the spring-damper law, and the
    /// energy balance elastic + dissipated = ∫ torque·(speedA − speedB) dt holds exactly.
    #[test]
    fn twist_torque_and_energy_balance_under_constant_speeds() {
        let v = values(10.0, 9.5);
        let sim = run::<Shaft>(&v, 0.0, &[0.2]);
        let twist = out(&sim, &v, TWIST);
        assert!((twist - 0.1).abs() < 1e-15, "{twist}");
        let torque = out(&sim, &v, TORQUE);
        assert!((torque - (2000.0 * 0.1 + 1.0 * 0.5)).abs() < 1e-12);
        // work of the torque: ∫ (k·0.5·t + d·0.5)·0.5 dt from 0 to 0.2
        let work = 0.5 * (2000.0 * 0.5 * 0.2 * 0.2 / 2.0 + 1.0 * 0.5 * 0.2);
        let stored = out(&sim, &v, ELASTIC_ENERGY) + out(&sim, &v, DISSIPATED_ENERGY);
        assert!((stored - work).abs() < 1e-12, "{stored} vs {work}");
    }

    /// Cutting the time between two input changes into steps changes nothing, bit for bit.
    #[test]
    fn results_do_not_depend_on_how_the_steps_are_cut() {
        let v = values(3.0, -1.25);
        let one = run::<Shaft>(&v, 0.5, &[2.0]);
        let times: Vec<f64> = (1..=1000).map(|k| 0.5 + 1.5 * k as f64 / 1000.0).collect();
        let many = run::<Shaft>(&v, 0.5, &times);
        for row in [TWIST, TORQUE, ELASTIC_ENERGY, DISSIPATED_ENERGY] {
            assert_eq!(
                out(&one, &v, row).to_bits(),
                out(&many, &v, row).to_bits(),
                "row {row}"
            );
        }
    }

    /// A change of the speeds re-anchors: the twist keeps what it had and grows at the new rate.
    #[test]
    fn a_speed_change_continues_from_the_twist_reached() {
        let mut v = values(1.0, 0.0);
        let mut sim = run::<Shaft>(&v, 0.0, &[1.0]);
        v[SPEED_B] = 3.0;
        sim.update(&v);
        sim.advance(1.5, false, u64::MAX).unwrap();
        let twist = out(&sim, &v, TWIST);
        assert!((twist - (1.0 - 2.0 * 0.5)).abs() < 1e-15, "{twist}");
    }
}
