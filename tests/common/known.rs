//! The few model-specific facts a variables table cannot give, in one place, keyed by the model's
//! identifier. A model not named here gets the default, with which every suite still runs it:
//! the tests that need such a fact then check only what holds for every model.

use crate::common::variables::Model;

#[derive(Clone, Copy, Debug)]
pub struct Known {
    /// Co-Simulation: values (by variable name) for which the fixed step is unstable, so that
    /// fmiXExitInitializationMode refuses them with `unstable`; and the values that repair it.
    pub unstable_at_exit: &'static [(&'static str, f64)],
    pub stable_again: &'static [(&'static str, f64)],
    /// A tunable value for which the running fixed step becomes unstable: refused at the set.
    pub unstable_while_running: Option<(&'static str, f64)>,
    /// The phrase of those refusals ("…" between parts that must come in this order).
    pub unstable: &'static str,
    /// Initial conditions with many events inside a Co-Simulation run (early returns), the
    /// length of that run and the fewest events it has.
    pub rattle: &'static [(&'static str, f64)],
    pub rattle_horizon: Option<f64>,
    pub rattle_events: usize,
}

const DEFAULT: Known = Known {
    unstable_at_exit: &[],
    stable_again: &[],
    unstable_while_running: None,
    unstable: "is unstable",
    rattle: &[],
    rattle_horizon: None,
    rattle_events: 0,
};

pub fn known(model: Model) -> Known {
    match model.identifier() {
        "GearPair" => Known {
            unstable_at_exit: &[("stepsPerPeriod", 1.0)],
            stable_again: &[("stepsPerPeriod", 200.0)],
            unstable_while_running: Some(("xi", 1e5)),
            unstable: "is unstable for xi = …RK4 is stable up to h = ",
            // Light load, many impacts.
            rattle: &[("x", 0.7), ("v", -0.2)],
            rattle_horizon: Some(20.0 * std::f64::consts::TAU),
            rattle_events: 5,
            ..DEFAULT
        },
        "GearPairTorsional" => Known {
            unstable_at_exit: &[("stepSize", 1e-3)],
            stable_again: &[("stepSize", 2e-6)],
            unstable: "is unstable for RK4 on the mesh mode…RK4 is stable up to…use stepSize <= ",
            // Turning freely at 200 rad/s with a transmission error larger than the backlash.
            rattle: &[("ea", 2e-5), ("omega1", 200.0), ("omega2", 100.0)],
            rattle_horizon: Some(1e-2),
            rattle_events: 5,
            ..DEFAULT
        },
        // stepSize 0.5 s against a decay rate of 50 1/s (viscous 1 N.m.s/rad on 0.02 kg.m2), and
        // 1e-5 s against 5e5 1/s.
        "Load" => Known {
            unstable_at_exit: &[("stepSize", 0.5), ("viscousCoefficient", 1.0)],
            stable_again: &[("stepSize", 1e-5)],
            unstable_while_running: Some(("viscousCoefficient", 1e4)),
            unstable: "is unstable for RK4 on the linearised resistance…use stepSize <= ",
            ..DEFAULT
        },
        _ => DEFAULT,
    }
}

/// Whether the model has a known unstable setting.
pub fn has_unstable_settings(model: Model) -> bool {
    !known(model).unstable_at_exit.is_empty()
}

/// Whether a tunable value is known to make the running step unstable.
pub fn has_unstable_tunable(model: Model) -> bool {
    known(model).unstable_while_running.is_some()
}
