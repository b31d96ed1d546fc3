//! The few model-specific facts a variables table cannot give, in one place, keyed by the model's
//! identifier: settings that make a fixed step unstable or a motion rattle (`Known`), and what
//! the reference models of the random call sequences know of a model's equations (`Oracle`).
//! A model not named here gets the defaults, with which every suite still runs it: the tests
//! that need such a fact then check only what holds for every model.

use crate::common::variables::{Kind, Model, Version};
use gearpair::core::variables::{VarType, Variable};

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
            unstable: "is unstable for RK4 on the resistance linearised at speed…use stepSize <= ",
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

// ---- the reference models' knowledge of the equations --------------------------------------------

/// A model's values by table row (Integers and Booleans as f64), as a reference model keeps them.
#[derive(Clone, Copy)]
pub struct Values<'a> {
    pub model: Model,
    pub rows: &'a [f64],
}

impl Values<'_> {
    pub fn get(&self, name: &str) -> f64 {
        let row = self
            .model
            .info
            .variables
            .iter()
            .position(|v| v.name == name)
            .expect("a variable");
        self.rows[row]
    }
}

/// What was read of an instance: every scalar variable by table row (Integers and Booleans as
/// f64, NaN where the version has no such row), the arrays' elements, and the Model Exchange
/// vectors where the state allows reading them.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    pub model: Model,
    /// FMI 3.0's `time` (value reference 0); FMI 2.0's fmi2LastSuccessfulTime where it can be
    /// read, else NaN.
    pub time: f64,
    pub rows: Vec<f64>,
    pub arrays: Vec<Vec<f64>>,
    pub x: Option<Vec<f64>>,
    pub z: Option<Vec<f64>>,
    pub dx: Option<Vec<f64>>,
    pub nominal: Option<Vec<f64>>,
}

impl Observation {
    pub fn get(&self, name: &str) -> f64 {
        let row = self
            .model
            .info
            .variables
            .iter()
            .position(|v| v.name == name)
            .expect("a variable");
        self.rows[row]
    }

    pub fn array(&self, name: &str) -> &[f64] {
        let i = self
            .model
            .arrays()
            .iter()
            .position(|v| v.name == name)
            .expect("an array");
        &self.arrays[i]
    }

    /// Equal bit for bit (-0.0 is not 0.0, NaN is NaN).
    pub fn same(&self, other: &Observation) -> bool {
        let bits = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        let vectors = [
            (&self.x, &other.x),
            (&self.z, &other.z),
            (&self.dx, &other.dx),
            (&self.nominal, &other.nominal),
        ];
        self.time.to_bits() == other.time.to_bits()
            && bits(&self.rows, &other.rows)
            && self.arrays.len() == other.arrays.len()
            && self
                .arrays
                .iter()
                .zip(&other.arrays)
                .all(|(a, b)| bits(a, b))
            && vectors.iter().all(|(a, b)| match (a, b) {
                (Some(a), Some(b)) => bits(a, b),
                (None, None) => true,
                _ => false,
            })
    }

    /// As bits, for exact comparisons (-0.0 is not 0.0, NaN is NaN).
    pub fn bits(&self) -> Vec<u64> {
        let mut bits: Vec<u64> = [self.time]
            .iter()
            .chain(&self.rows)
            .chain(self.arrays.iter().flatten())
            .map(|v| v.to_bits())
            .collect();
        for vector in [&self.x, &self.z, &self.dx, &self.nominal] {
            match vector {
                Some(values) => bits.extend(values.iter().map(|v| v.to_bits())),
                None => bits.push(u64::MAX),
            }
        }
        bits
    }
}

/// What an event update reported (fmi2NewDiscreteStates, fmi3UpdateDiscreteStates).
#[derive(Clone, Copy, Debug)]
pub struct EventInfo {
    /// valuesOfContinuousStatesChanged (true where a state or the mode changed), or, when not
    /// reported, whether a state did.
    pub states_changed: bool,
    /// nextEventTime if nextEventTimeDefined; `reported`: the flags were asked for (not NULL).
    pub next_event_time: Option<f64>,
    pub reported: bool,
}

/// What the reference models know of a model's equations. The defaults know nothing beyond the
/// table; `oracle` gives a model's own.
pub trait Oracle: std::fmt::Debug {
    fn boxed(&self) -> Box<dyn Oracle>;

    /// A range of moderate values of a variable for the random sequences (None: around its start
    /// value, within its limits).
    fn typical(&self, _v: &Variable) -> Option<(f64, f64)> {
        None
    }

    /// Model Exchange states set by the importer (FMI 3.0: fmi3SetFloat64 at an event or in
    /// continuous time): are they all of a size with which finite results are promised, each
    /// within a thousand times its typical range? (fmi3SetContinuousStates picks them near the
    /// current or typical values; fmi3SetFloat64 may set any value within the limits, and
    /// GearPairTorsional's dte has none: at -1e300 its mesh force is -inf.)
    fn moderate_states(&self, states: &[&Variable], x: &[f64]) -> bool {
        states.iter().zip(x).all(|(v, &value)| {
            let (lo, hi) = self.typical(v).unwrap_or_else(|| typical_range(v));
            value.abs() <= 1e3 * lo.abs().max(hi.abs()).max(1.0)
        })
    }

    /// Co-Simulation: the fixed sub-step, if the model has one (a "stepSize" parameter).
    fn sub_step(&self, values: Values) -> Option<f64> {
        let step = values
            .model
            .of_kind(Version::Fmi2, Kind::FixedParameter)
            .into_iter()
            .find(|v| v.name == "stepSize");
        step.map(|v| values.get(v.name))
    }

    /// A relation between values the model requires in both interfaces, checked at the end of
    /// initialization and at every later set that changes a value: the phrase of the refusal
    /// if these values break it (None: they keep it, or the model has none).
    fn inconsistent(&self, _values: Values) -> Option<&'static str> {
        None
    }

    /// Co-Simulation: is the fixed step stable with these values (None: not known, or within
    /// rounding of the limit: the FMU decides)?
    fn stable(&self, _values: Values) -> Option<bool> {
        None
    }

    /// Do these values keep every output finite (the rest taints the run: then finite results
    /// are not promised, and the FMU may refuse a step whose results overflow)? By default: every
    /// stored Real within its moderate range.
    fn moderate(&self, values: Values, _start_time: f64) -> bool {
        values
            .model
            .info
            .variables
            .iter()
            .zip(values.rows)
            .all(|(v, &value)| {
                if !v.is_stored() || v.start.var_type() != VarType::Real || value == 0.0 {
                    return true;
                }
                let (lo, hi) = self.typical(v).unwrap_or_else(|| typical_range(v));
                value >= lo && value <= hi
            })
    }

    /// Co-Simulation: with these values no step can make the motion blow up (else the FMU may
    /// undo and refuse a step whose results are not finite, as documented)?
    fn bounded(&self, _values: Values, _start_time: f64) -> bool {
        false
    }

    /// Continuous states for fmiXSetContinuousStates from a selector and two fractions per state
    /// (None: near `current`, or typical values of the states).
    fn states(
        &self,
        _values: Values,
        _current: &[f64],
        _parts: &[(u8, f64, f64)],
    ) -> Option<Vec<f64>> {
        None
    }

    /// What a restored FMU state reads, from what was read when it was taken (GearPair: the
    /// records of the last step are cleared).
    fn restored(&self, read: &Observation) -> Observation {
        read.clone()
    }

    /// Are the outputs finite at the start with these values (None: rounding decides)?
    fn start_outputs_finite(&self, _values: Values) -> Option<bool> {
        Some(true)
    }

    /// Co-Simulation (and both interfaces before initialization ends): what was read agrees
    /// with the model.
    fn check_outputs(&self, _values: Values, _read: &Observation, _running: bool, _context: &str) {}

    /// Co-Simulation: a step (start, end) returned early: is the state on an event (None: not
    /// known)?
    fn at_event(&self, _values: Values, _read: &Observation) -> Option<bool> {
        None
    }

    /// Co-Simulation: a step from `before` to `after` that did not return early: no event
    /// inside it (where the model can tell).
    fn check_no_event_inside(
        &self,
        _values: Values,
        _before: &Observation,
        _after: &Observation,
        _context: &str,
    ) {
    }

    /// Co-Simulation after a step (start, end), for a model with arrays: the records of the step
    /// (no oracle has any yet: GearPairEnsemble's Poincaré records are checked in
    /// tests/gear_pair.rs).
    fn check_step_records(
        &self,
        _values: Values,
        _read: &Observation,
        _last_step: Option<(f64, f64)>,
        _start_time: f64,
        _context: &str,
    ) {
    }

    // ---- Model Exchange

    /// The end of initialization: an event at time t with the states x.
    fn start(&mut self, _values: Values, _t: f64, _x: &[f64]) {}

    /// What was read agrees with the equations at (t, x); learn what the FMU chose within
    /// rounding (which branch of a piecewise right-hand side).
    fn check_exchange(
        &mut self,
        _values: Values,
        _t: f64,
        _x: &[f64],
        _running: bool,
        _read: &Observation,
        _context: &str,
    ) {
    }

    /// A model's own refusal of continuous states beyond the table's limits: the phrase.
    fn refuses_states(&self, _x: &[f64]) -> Option<&'static str> {
        None
    }

    /// fmiXCompletedIntegratorStep at x: must an event come (None: not known)?
    fn event_needed(&self, _values: Values, _x: &[f64]) -> Option<bool> {
        None
    }

    /// An event at time t took the states from `old` to `new` and reported `info`: check it,
    /// and take the model's discrete state on.
    fn event(
        &mut self,
        _values: Values,
        _t: f64,
        _old: &[f64],
        _new: &[f64],
        _info: EventInfo,
        _context: &str,
    ) {
    }
}

/// A moderate range of a variable without the model's own: around its start value (at least ±0.5),
/// within its limits.
pub fn typical_range(v: &Variable) -> (f64, f64) {
    let s = v.start_value();
    let span = 0.5 * s.abs().max(1.0);
    (
        (s - span).max(v.min.unwrap_or(f64::NEG_INFINITY)),
        (s + span).min(v.max.unwrap_or(f64::INFINITY)),
    )
}

#[derive(Clone, Debug)]
struct Nothing;

impl Oracle for Nothing {
    fn boxed(&self) -> Box<dyn Oracle> {
        Box::new(self.clone())
    }
}

/// Clutch: static friction holds at least what kinetic friction transmits (muStatic >=
/// muKinetic, as its variables table describes muStatic). The random sequences keep both
/// within typical ranges that respect it, but for the limits and the values they pick beyond.
#[derive(Clone, Debug)]
struct Clutch;

impl Oracle for Clutch {
    fn boxed(&self) -> Box<dyn Oracle> {
        Box::new(self.clone())
    }

    fn typical(&self, v: &Variable) -> Option<(f64, f64)> {
        match v.name {
            "muKinetic" => Some((0.05, 0.3)),
            "muStatic" => Some((0.3, 0.8)),
            _ => None,
        }
    }

    fn inconsistent(&self, values: Values) -> Option<&'static str> {
        (values.get("muStatic") < values.get("muKinetic")).then_some("is below muKinetic")
    }
}

/// What the reference models know of `model`'s equations.
pub fn oracle(model: Model) -> Box<dyn Oracle> {
    match model.identifier() {
        "GearPair" => Box::new(crate::common::gear_pair::Equations::new()),
        "Clutch" => Box::new(Clutch),
        _ => Box::new(Nothing),
    }
}
