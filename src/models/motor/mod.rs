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

use crate::core::model::{Capabilities, Declaration, ModelInfo, Now, Services, Stepping};
use crate::core::units::symbol::*;
use crate::core::variables::{vr, Start, VarType, Variability::*, Variable};

crate::rows!(STALL_TORQUE, NO_LOAD_SPEED, RAMP_TIME, SPEED, TORQUE);

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("stallTorque", vr(STALL_TORQUE), Tunable, Start::Real(80.0), (Some(-1e12), Some(1e12)), N_M,
        "torque at zero speed after the ramp"),
    Variable::parameter("noLoadSpeed", vr(NO_LOAD_SPEED), Tunable, Start::Real(1000.0), (Some(1e-9), Some(1e12)), RAD_S,
        "speed at which the torque falls to zero"),
    Variable::parameter("rampTime", vr(RAMP_TIME), Tunable, Start::Real(0.01), (Some(0.0), Some(1e12)), S,
        "duration of the linear start-up ramp of the torque (0: no ramp)"),
    Variable::input("speed", vr(SPEED), 0.0, RAD_S, "shaft speed").within(-1e12, 1e12),
    Variable::output("torque", vr(TORQUE), Continuous, Start::None(VarType::Real), N_M,
        "driving torque", &[vr(SPEED)]),
];

pub struct Motor;

/// The torque-speed curve, the ramp and the speed input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    stall_torque: f64,
    no_load_speed: f64,
    ramp_time: f64,
    speed: f64,
}

fn torque(p: &Params, elapsed: f64) -> f64 {
    let ramp = if p.ramp_time > 0.0 {
        (elapsed / p.ramp_time).clamp(0.0, 1.0)
    } else {
        1.0
    };
    ramp * p.stall_torque * (1.0 - p.speed / p.no_load_speed)
}

impl Declaration for Motor {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Motor",
        description: "Drive motor with a linear torque-speed curve and a start-up ramp \
                      (speed in, torque out), for drivetrain co-simulations with GearPairTorsional",
        variables: VARIABLES,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: "<h2>Equation</h2><pre>torque = min(1, (t - t_start)/rampTime) stallTorque (1 - speed/noLoadSpeed)</pre>\
                        <p>Co-Simulation: evaluated at the current communication point from the speed input \
                        (direct feedthrough). Model Exchange: no states; a time event where the ramp ends.</p>",
        event_indicators: &[],
        capabilities: Capabilities::SMOOTH,
    };
    const MODES: &'static [()] = &[()];
    /// No states: a communication step is one evaluation at its end.
    const STEPPING: Stepping = Stepping::Exact;
    const SERVICES: Services = Services::NONE;

    type State = [f64; 0];
    type Tangents = [[f64; 0]; 0];
    type Tally = [f64; 0];
    type Guards = [f64; 0];
    type Mode = ();
    type Params = Params;
    crate::autonomous!();
    type Field = ();

    fn params(values: &[f64]) -> Params {
        Params {
            stall_torque: values[STALL_TORQUE],
            no_load_speed: values[NO_LOAD_SPEED],
            ramp_time: values[RAMP_TIME],
            speed: values[SPEED],
        }
    }

    fn initial(_values: &[f64]) -> [f64; 0] {
        []
    }

    fn field(_p: &Params, _mode: ()) {}

    fn flow(_f: &(), _stage: (), _y: &[f64; 0]) -> [f64; 0] {
        []
    }

    fn jacobian_times(_f: &(), _stage: (), _y: &[f64; 0], _dy: &[f64; 0]) -> [f64; 0] {
        []
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        assert_eq!(row, TORQUE, "torque is the only output");
        torque(p, now.t - now.t_start)
    }

    /// The end of the ramp.
    fn time_event(p: &Params, t_start: f64, t: f64) -> Option<f64> {
        let ramp_end = t_start + p.ramp_time;
        (t < ramp_end).then_some(ramp_end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::cosim::testing::{out, run};
    use crate::numerics::exchange::Exchange;
    use crate::numerics::roles::{check_roles, roles};

    #[test]
    fn torque_speed_curve_and_ramp() {
        check_roles::<Motor>();
        let mut values: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
        values[SPEED] = 500.0; // half the default no-load speed
        assert_eq!(out(&run::<Motor>(&values, 1.0, &[]), &values, TORQUE), 0.0);
        let half_ramp = out(&run::<Motor>(&values, 1.0, &[1.005]), &values, TORQUE);
        assert!((half_ramp - 0.5 * 80.0 * 0.5).abs() < 1e-9, "{half_ramp}");
        assert_eq!(
            out(&run::<Motor>(&values, 1.0, &[1.005, 2.0]), &values, TORQUE),
            40.0
        );
        // Model Exchange: the same curve at the importer's time, a time event at the ramp's end.
        let mut me = Exchange::<Motor>::initial(&values, 1.0);
        me.time = 1.005;
        assert_eq!(
            me.output(&values, 1.0, &roles::<Motor>(), TORQUE),
            half_ramp
        );
        me.time = 1.0;
        assert_eq!(me.event_update(&values, 1.0).next_time_event, Some(1.01));
    }
}
