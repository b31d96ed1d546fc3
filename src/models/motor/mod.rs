//! Motor: a drive with a linear torque-speed curve and a start-up ramp, to couple with
//! GearPairTorsional in drivetrain co-simulations (speed in, torque out). The defaults (80 N.m at
//! stall, 1000 rad/s at no load) drive the default GearPairTorsional and Load to a steady state at
//! a pinion speed of 750 rad/s (the Load's 40 N.m at 375 rad/s, halved by the gear ratio):
//!
//! ```text
//! torque = ramp(t)·stallTorque·(1 − speed/noLoadSpeed),   ramp(t) = min(1, (t − t_start)/rampTime)
//! ```
//! No continuous state; the torque follows the speed input directly (direct feedthrough). In
//! Co-Simulation it is evaluated at the time of the last communication point; in Model Exchange
//! at the importer's time, with a time event where the ramp ends.

use crate::core::blob::{Reader, Writer};
use crate::core::model::{
    Capabilities, CoSimulation, EventUpdate, Model, ModelExchange, ModelInfo, Reached,
};
use crate::core::units::{self, Unit};
use crate::core::variables::{Start, VarType, Variability::*, Variable};

pub const STALL_TORQUE: usize = 0;
pub const NO_LOAD_SPEED: usize = 1;
pub const RAMP_TIME: usize = 2;
pub const SPEED: usize = 3;
pub const TORQUE: usize = 4;

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("stallTorque", 1, Tunable, Start::Real(80.0), (Some(-1e12), Some(1e12)), Some("N.m"),
        "torque at zero speed after the ramp"),
    Variable::parameter("noLoadSpeed", 2, Tunable, Start::Real(1000.0), (Some(1e-9), Some(1e12)), Some("rad/s"),
        "speed at which the torque falls to zero"),
    Variable::parameter("rampTime", 3, Tunable, Start::Real(0.01), (Some(0.0), Some(1e12)), Some("s"),
        "duration of the linear start-up ramp of the torque (0: no ramp)"),
    Variable::input("speed", 4, 0.0, Some("rad/s"), "shaft speed").within(-1e12, 1e12),
    Variable::output("torque", 5, Continuous, Start::None(VarType::Real), Some("N.m"),
        "driving torque", &[4]),
];

const UNITS: &[Unit] = &[units::N_M, units::RAD_PER_S, units::S];

pub struct Motor;

/// The start time and the time reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    start: f64,
    now: f64,
}

fn torque(values: &[f64], elapsed: f64) -> f64 {
    let ramp_time = values[RAMP_TIME];
    let ramp = if ramp_time > 0.0 {
        (elapsed / ramp_time).clamp(0.0, 1.0)
    } else {
        1.0
    };
    ramp * values[STALL_TORQUE] * (1.0 - values[SPEED] / values[NO_LOAD_SPEED])
}

impl Model for Motor {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Motor",
        description: "Drive motor with a linear torque-speed curve and a start-up ramp \
                      (speed in, torque out), for drivetrain co-simulations with GearPairTorsional",
        variables: VARIABLES,
        units: UNITS,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: "<h2>Equation</h2><pre>torque = min(1, (t - t_start)/rampTime) stallTorque (1 - speed/noLoadSpeed)</pre>\
                        <p>Co-Simulation: evaluated at the current communication point from the speed input \
                        (direct feedthrough). Model Exchange: no states; a time event where the ramp ends.</p>",
        event_indicators: &[],
        capabilities: Capabilities {
            needs_completed_integrator_step: false,
            step_events: false,
        },
    };
}

impl CoSimulation for Motor {
    type Sim = Clock;
    type SimState = Clock;

    fn start(_values: &[f64], start_time: f64) -> Clock {
        Clock {
            start: start_time,
            now: start_time,
        }
    }

    fn update(_sim: &mut Clock, _values: &[f64]) {}

    fn output(sim: &Clock, values: &[f64], row: usize) -> f64 {
        assert_eq!(row, TORQUE, "torque is the only output");
        torque(values, sim.now - sim.start)
    }

    fn time(sim: &Clock) -> f64 {
        sim.now
    }

    /// No sub-steps: a communication step is one evaluation. The time tolerance uses the
    /// resolution of the time alone.
    fn sub_step(_sim: &Clock) -> f64 {
        f64::INFINITY
    }

    fn sub_steps_to(_sim: &Clock, _t: f64) -> u64 {
        0
    }

    fn advance(sim: &mut Clock, t: f64, _stop_at_event: bool) -> Reached {
        sim.now = t;
        Reached::Target
    }

    fn is_finite(sim: &Clock) -> bool {
        sim.now.is_finite()
    }

    fn state(sim: &Clock) -> Clock {
        *sim
    }

    fn restore(_existing: Option<Clock>, _values: &[f64], _start_time: f64, state: Clock) -> Clock {
        state
    }

    fn write_state(state: &Clock, out: &mut Writer) {
        out.f64(state.start);
        out.f64(state.now);
    }

    fn read_state(r: &mut Reader, _values: &[f64], _start_time: f64) -> Result<Clock, String> {
        let start = r.finite("start time")?;
        let now = r.finite("time")?;
        if now < start {
            return Err(format!(
                "the serialized state's time {now} is before its start {start}"
            ));
        }
        Ok(Clock { start, now })
    }
}

impl ModelExchange for Motor {
    /// The start time (the ramp is measured from it).
    type Discrete = f64;

    fn initial(_values: &[f64], start_time: f64, _x: &mut [f64]) -> f64 {
        start_time
    }

    fn derivatives(_values: &[f64], _t: f64, _x: &[f64], _start: &f64, _dx: &mut [f64]) {}

    fn event_indicators(_values: &[f64], _t: f64, _x: &[f64], _start: &f64, _z: &mut [f64]) {}

    fn event_update(values: &[f64], t: f64, _x: &mut [f64], start: &mut f64) -> EventUpdate {
        let ramp_end = *start + values[RAMP_TIME];
        EventUpdate {
            states_changed: false,
            next_time_event: (t < ramp_end).then_some(ramp_end),
        }
    }

    fn output(values: &[f64], t: f64, _x: &[f64], start: &f64, row: usize) -> f64 {
        assert_eq!(row, TORQUE, "torque is the only output");
        torque(values, t - start)
    }

    fn write_discrete(start: &f64, out: &mut Writer) {
        out.f64(*start);
    }

    fn read_discrete(r: &mut Reader, _values: &[f64]) -> Result<f64, String> {
        r.finite("start time")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::variables::check_table;

    #[test]
    fn torque_speed_curve_and_ramp() {
        check_table(VARIABLES);
        let mut values: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
        values[SPEED] = 500.0; // half the default no-load speed
        let mut clock = Motor::start(&values, 1.0);
        assert_eq!(
            <Motor as CoSimulation>::output(&clock, &values, TORQUE),
            0.0
        );
        Motor::advance(&mut clock, 1.005, false);
        let half_ramp = <Motor as CoSimulation>::output(&clock, &values, TORQUE);
        assert!((half_ramp - 0.5 * 80.0 * 0.5).abs() < 1e-9, "{half_ramp}");
        Motor::advance(&mut clock, 2.0, false);
        assert_eq!(
            <Motor as CoSimulation>::output(&clock, &values, TORQUE),
            40.0
        );
        // Model Exchange: the same curve at the importer's time, a time event at the ramp's end.
        let mut start = Motor::initial(&values, 1.0, &mut []);
        assert_eq!(
            <Motor as ModelExchange>::output(&values, 1.005, &[], &start, TORQUE),
            half_ramp
        );
        let update = Motor::event_update(&values, 1.0, &mut [], &mut start);
        assert_eq!(update.next_time_event, Some(1.01));
    }
}
