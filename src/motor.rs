//! Motor: a drive with a linear torque-speed curve and a start-up ramp, to couple with
//! GearPairTorsional in drivetrain co-simulations (speed in, torque out):
//!
//! ```text
//! torque = ramp(t)·stallTorque·(1 − speed/noLoadSpeed),   ramp(t) = min(1, (t − t_start)/rampTime)
//! ```
//! No state; the torque is evaluated from the speed input and the time of the last
//! communication point (direct feedthrough from `speed`).

use crate::fmu::{units, Model, ModelInfo, Unit};
use crate::state_blob::{Reader, Writer};
use crate::variables::{Start, VarType, Variability::*, Variable};

pub const STALL_TORQUE: usize = 0;
pub const NO_LOAD_SPEED: usize = 1;
pub const RAMP_TIME: usize = 2;
pub const SPEED: usize = 3;
pub const TORQUE: usize = 4;

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("stallTorque", 1, Tunable, Start::Real(20.0), (None, None), Some("N.m"),
        "torque at zero speed after the ramp"),
    Variable::parameter("noLoadSpeed", 2, Tunable, Start::Real(300.0), (Some(1e-9), None), Some("rad/s"),
        "speed at which the torque falls to zero"),
    Variable::parameter("rampTime", 3, Tunable, Start::Real(0.01), (Some(0.0), None), Some("s"),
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
                        <p>Evaluated at the current communication point from the speed input (direct feedthrough).</p>",
    };
    type Sim = Clock;
    type State = Clock;

    fn start(_values: &[f64], start_time: f64) -> Clock {
        Clock {
            start: start_time,
            now: start_time,
        }
    }

    fn update(_sim: &mut Clock, _values: &[f64]) {}

    fn output(sim: Option<&Clock>, values: &[f64], _start_time: f64, index: usize) -> f64 {
        assert_eq!(index, TORQUE, "torque is the only output");
        torque(values, sim.map_or(0.0, |c| c.now - c.start))
    }

    fn time(sim: &Clock) -> f64 {
        sim.now
    }

    fn sub_steps_to(_sim: &Clock, _t: f64) -> u64 {
        0
    }

    fn advance(sim: &mut Clock, t: f64) {
        sim.now = t;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::check_table;

    #[test]
    fn torque_speed_curve_and_ramp() {
        check_table(VARIABLES);
        let mut values: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
        values[SPEED] = 150.0;
        let mut clock = Motor::start(&values, 1.0);
        assert_eq!(Motor::output(Some(&clock), &values, 1.0, TORQUE), 0.0);
        Motor::advance(&mut clock, 1.005);
        let half_ramp = Motor::output(Some(&clock), &values, 1.0, TORQUE);
        assert!((half_ramp - 0.5 * 20.0 * 0.5).abs() < 1e-9, "{half_ramp}");
        Motor::advance(&mut clock, 2.0);
        assert_eq!(Motor::output(Some(&clock), &values, 1.0, TORQUE), 10.0);
    }
}
