//! Random FMI 2.0 call sequences through the exported C functions, checked call by call against a
//! small reference model of the Co-Simulation state machine written here, independently of
//! `src/instance.rs`: the FMI 2.0 standard's calling-sequence table (§4.2.4), the variable table of
//! the model description, and the leniencies documented in the README's misuse
//! table (inputs may be set in Instantiated, values may be read right after instantiation, a refused
//! call returns fmi2Error and changes nothing, the instance stays in its state).
//!
//! For every call: the status equals the model's (never fmi2Fatal, which would be a caught panic),
//! an fmi2Error is logged with the function's name, an fmi2OK logs no error, a refused call leaves
//! every value (and the time) bit for bit as it was, a restored FMU state gives back exactly the
//! values it was taken with, and the values read back are those the model expects.
//!
//! A sequence is a prelude that usually brings the instance into initialization or step mode (up
//! to 4 calls) and up to 32 random calls or save/step/restore/step replays: about 40 calls. The CI
//! run has 256 sequences, about 1 s in a debug build; `PROPTEST_CASES` overrides the number
//! (proptest reads it itself). The long run, about 30 s on one core:
//!
//! ```text
//! PROPTEST_CASES=100000 cargo test --release --test state_machine
//! ```
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers to live locals of at least the announced lengths.

mod common;

use common::Fmu;
use gearpair::ffi::fmi2::*;
use proptest::prelude::*;
use std::collections::HashMap;
use std::f64::consts::TAU;
use std::ffi::{c_char, CString};
use std::ptr::{null, null_mut};

// ---- the reference model ------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    Real,
    Integer,
    Boolean,
}

/// causality × variability × initial, as far as the state table cares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    FixedParameter,
    TunableParameter,
    Input,
    /// An output with initial="exact": its start value is the initial condition.
    ExactOutput,
    CalculatedOutput,
    /// A local variable (state derivatives, the tangent vector, the state-transition matrix).
    CalculatedLocal,
}

#[derive(Clone, Copy, Debug)]
struct Var {
    vr: u32,
    name: &'static str,
    ty: Ty,
    kind: Kind,
    min: f64,
    max: f64,
    start: f64,
}

const INF: f64 = f64::INFINITY;

/// The variables as modelDescription.xml declares them (see also the README's table).
#[rustfmt::skip]
const VARS: [Var; 28] = [
    Var { vr: 1, name: "xi", ty: Ty::Real, kind: Kind::TunableParameter, min: 0.0, max: 1e6, start: 0.05 },
    Var { vr: 2, name: "eps", ty: Ty::Real, kind: Kind::TunableParameter, min: 0.0, max: 0.999, start: 0.1 },
    Var { vr: 3, name: "b", ty: Ty::Real, kind: Kind::TunableParameter, min: 0.0, max: 1e6, start: 0.5 },
    Var { vr: 4, name: "Fm", ty: Ty::Real, kind: Kind::TunableParameter, min: -1e6, max: 1e6, start: 0.1 },
    Var { vr: 5, name: "Fh", ty: Ty::Real, kind: Kind::TunableParameter, min: -1e6, max: 1e6, start: 0.3 },
    Var { vr: 6, name: "omega", ty: Ty::Real, kind: Kind::FixedParameter, min: 1e-6, max: 1e6, start: 1.0 },
    Var { vr: 7, name: "phi", ty: Ty::Real, kind: Kind::FixedParameter, min: -1e6, max: 1e6, start: 0.0 },
    Var { vr: 8, name: "stepsPerPeriod", ty: Ty::Integer, kind: Kind::FixedParameter, min: 1.0, max: 100_000.0, start: 200.0 },
    Var { vr: 9, name: "lyapunovStart", ty: Ty::Real, kind: Kind::TunableParameter, min: -INF, max: INF, start: 0.0 },
    Var { vr: 10, name: "locateContacts", ty: Ty::Boolean, kind: Kind::FixedParameter, min: 0.0, max: 1.0, start: 1.0 },
    Var { vr: 11, name: "Fext", ty: Ty::Real, kind: Kind::Input, min: -1e6, max: 1e6, start: 0.0 },
    Var { vr: 12, name: "x", ty: Ty::Real, kind: Kind::ExactOutput, min: -1e6, max: 1e6, start: 0.0 },
    Var { vr: 13, name: "v", ty: Ty::Real, kind: Kind::ExactOutput, min: -1e6, max: 1e6, start: 0.0 },
    Var { vr: 14, name: "a", ty: Ty::Real, kind: Kind::CalculatedOutput, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 15, name: "meshForce", ty: Ty::Real, kind: Kind::CalculatedOutput, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 16, name: "contact", ty: Ty::Integer, kind: Kind::CalculatedOutput, min: -1.0, max: 1.0, start: f64::NAN },
    Var { vr: 17, name: "lyapunov", ty: Ty::Real, kind: Kind::CalculatedOutput, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 18, name: "der(x)", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 19, name: "der(v)", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 20, name: "tangentX", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 21, name: "tangentV", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 22, name: "der(tangentX)", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 23, name: "der(tangentV)", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 24, name: "stmXX", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 25, name: "stmXV", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 26, name: "stmVX", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 27, name: "stmVV", ty: Ty::Real, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
    Var { vr: 28, name: "stmExponent", ty: Ty::Integer, kind: Kind::CalculatedLocal, min: -INF, max: INF, start: f64::NAN },
];

fn var(vr: u32) -> Option<&'static Var> {
    VARS.iter().find(|v| v.vr == vr)
}

/// The states of the FMI 2.0 Co-Simulation state machine that a master can reach with this FMU
/// (it never returns fmi2Pending/fmi2Discard, so no stepInProgress/stepFailed/stepCanceled; and by
/// the README a refused call keeps the state, so `error` is never entered).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
}
use State::*;

/// FMI 2.0 §4.2.4, footnotes of the fmi2SetXXX row, plus the documented leniency (inputs in Instantiated).
fn settable(kind: Kind, state: State) -> bool {
    match state {
        // initial="exact" (parameters, x, v); inputs by the documented leniency
        Instantiated | InitializationMode => {
            !matches!(kind, Kind::CalculatedOutput | Kind::CalculatedLocal)
        }
        // causality="input", or causality="parameter" and variability="tunable"
        StepComplete => matches!(kind, Kind::Input | Kind::TunableParameter),
        Terminated => false,
    }
}

/// The fmi2SetXXX row of the state table (also for an empty list).
fn set_allowed(state: State) -> bool {
    matches!(state, Instantiated | InitializationMode | StepComplete)
}

/// fmi2GetXXX: initializationMode, stepComplete, terminated (and error states) by the standard,
/// and Instantiated by the documented leniency.
fn get_allowed(_state: State) -> bool {
    true
}

/// fmi2GetRealStatus(fmi2LastSuccessfulTime) / fmi2GetBooleanStatus(fmi2Terminated).
fn status_allowed(state: State) -> bool {
    matches!(state, StepComplete | Terminated)
}

/// Relative tolerance of a time read back (fmi2LastSuccessfulTime against the master's clock).
const TIME_TOLERANCE: f64 = 1e-9;

/// The tolerance of a communication point or stop time at time t with sub-step h, as the
/// README's misuse table states it: relative 1e-9 of the time, at most a thousandth of a
/// sub-step, at least 256 roundings of t.
fn time_tolerance(t: f64, h: f64) -> f64 {
    (1e-9 * t.abs().max(1.0))
        .min(1e-3 * h)
        .max(256.0 * f64::EPSILON * t.abs())
}

/// Three-valued comparison: Some(a <= b) when the margin is clear, None within rounding.
fn clearly_at_most(a: f64, b: f64) -> Option<bool> {
    if a <= 0.5 * b {
        Some(true)
    } else if a > 2.0 * b {
        Some(false)
    } else {
        None
    }
}

/// Three-valued: all Some(true) → Some(true); any Some(false) → Some(false); else None.
fn all_of(checks: &[Option<bool>]) -> Option<bool> {
    if checks.contains(&Some(false)) {
        Some(false)
    } else if checks.iter().all(|c| *c == Some(true)) {
        Some(true)
    } else {
        None
    }
}

/// What the model knows about an instance (or an FMU state taken from one).
#[derive(Clone, Debug)]
struct Model {
    state: State,
    /// Settable values by value reference (Integer and Boolean as f64).
    values: [f64; 29],
    start_time: f64,
    stop_time: Option<f64>,
    /// The master's clock: start time plus the sum of accepted step sizes.
    time: f64,
    /// The dynamics have run with values for which finite outputs cannot be promised (an unstable
    /// sub-step, huge loads or initial conditions); cleared only by fmi2Reset or a clean state.
    tainted: bool,
    /// Names the complete hidden state (solver, tangent vector, grid): two equal lineages must
    /// give bit-identical results for the same step. 0 is the just-instantiated state.
    lineage: u64,
}

impl Model {
    fn fresh() -> Model {
        let mut values = [f64::NAN; 29];
        for v in &VARS {
            values[v.vr as usize] = v.start;
        }
        Model {
            state: Instantiated,
            values,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            tainted: false,
            lineage: 0,
        }
    }

    fn value(&self, name: &str) -> f64 {
        let v = VARS.iter().find(|v| v.name == name).expect("known name");
        self.values[v.vr as usize]
    }

    /// The RK4 sub-step 2π/(ω·stepsPerPeriod).
    fn sub_step(&self) -> f64 {
        TAU / (self.value("omega") * self.value("stepsPerPeriod"))
    }

    /// Values for which the dynamics stay bounded and every output finite: the classical RK4 is
    /// stable for h·|λ| below about 2.8; here |λ| ≤ 2·xi + 1.5 (xi ≤ 2 or so, stiffness ≤ 2).
    fn moderate(&self) -> bool {
        let bounded = ["b", "Fm", "Fh", "phi", "Fext", "x", "v", "lyapunovStart"]
            .iter()
            .all(|name| self.value(name).abs() <= 1e3);
        let stable = self.sub_step() * (2.0 * self.value("xi") + 1.5) < 1.5;
        bounded && stable && self.start_time.abs() <= 1e7
    }

    /// Is classical RK4 stable with this sub-step (README: refused otherwise)? The eigenvalues
    /// of x'' + 2·xi·x' + k·x, k in {0, 1 ± eps}, must lie in RK4's stability region, which
    /// contains the left half-disc of radius 2.6 and lies inside |z| < 2.9. None in between.
    fn stable(&self, values: &[f64; 29]) -> Option<bool> {
        let xi = values[1];
        let eps = values[2];
        let h = TAU / (values[6] * values[8]);
        let largest = [0.0, 1.0 - eps, 1.0 + eps]
            .iter()
            .map(|&k| {
                let c = 2.0 * xi;
                let discriminant = c * c - 4.0 * k;
                if discriminant >= 0.0 {
                    0.5 * (c + discriminant.sqrt())
                } else {
                    k.sqrt()
                }
            })
            .fold(0.0f64, f64::max);
        let z = h * largest;
        if z <= 2.6 {
            Some(true)
        } else if z >= 2.9 {
            Some(false)
        } else {
            None
        }
    }

    /// Does the time axis at t resolve a sub-step (README: f64 rounding of t at most 1/1024 of
    /// the sub-step)?
    fn resolves(&self, t: f64) -> Option<bool> {
        clearly_at_most(f64::EPSILON * t.abs(), self.sub_step() / 1024.0)
    }

    /// Finite outputs are promised now.
    fn predictable(&self) -> bool {
        !self.tainted && self.moderate()
    }

    /// Are the outputs finite at the start (before the first step)? Within the limits of the
    /// table every term of a and meshForce is bounded (|Fm|, |Fext|, |x|, |v| ≤ 1e6,
    /// |Fh·ω²| ≤ 1e18, stiffness ≤ 2, |f(x)| ≤ |x|) except the damping 2·xi·v, as xi has no upper
    /// limit. None when rounding decides: 2·xi overflows but xi·v does not (or the reverse).
    fn start_outputs_finite(&self) -> Option<bool> {
        let (xi, v) = (self.value("xi"), self.value("v"));
        let one = (2.0 * xi * v).is_finite();
        let other = (2.0 * (xi * v)).is_finite();
        (one == other).then_some(one)
    }
}

/// The model's answer to one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Expect {
    Ok,
    Error,
    /// fmi2OK, or fmi2Error with a message containing this reason: "non-finite" for a step whose
    /// state became non-finite (only with immoderate values), "would be" for leaving
    /// initialization when rounding decides whether an output overflows.
    OkOrRefused(&'static [&'static str]),
}

// ---- the calls ------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug)]
enum RealValue {
    /// In the variable's moderate range: fraction in [0, 1).
    Typical(f64),
    Min,
    Max,
    BelowMin,
    AboveMax,
    NegZero,
    NaN,
    Inf,
    NegInf,
}

impl RealValue {
    fn for_var(self, vr: u32) -> f64 {
        let (lo, hi) = match var(vr).map(|v| v.name) {
            Some("xi") => (0.0, 2.0),
            Some("eps") => (0.0, 0.999),
            Some("b") => (0.0, 2.0),
            Some("omega") => (0.5, 2.0),
            Some("phi") => (-4.0, 4.0),
            Some("lyapunovStart") => (-10.0, 50.0),
            Some("x" | "v") => (-3.0, 3.0),
            Some("Fm" | "Fh" | "Fext") => (-5.0, 5.0),
            _ => (-1.0, 1.0),
        };
        let (min, max) = var(vr).map_or((-INF, INF), |v| (v.min, v.max));
        match self {
            RealValue::Typical(u) => lo + u * (hi - lo),
            RealValue::Min if min.is_finite() => min,
            RealValue::Min => -1e300,
            RealValue::Max if max.is_finite() => max,
            RealValue::Max => 1e300,
            RealValue::BelowMin if min.is_finite() => min.next_down(),
            RealValue::BelowMin => -f64::MAX,
            RealValue::AboveMax if max.is_finite() => max.next_up(),
            RealValue::AboveMax => f64::MAX,
            RealValue::NegZero => -0.0,
            RealValue::NaN => f64::NAN,
            RealValue::Inf => INF,
            RealValue::NegInf => -INF,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum StopTime {
    Undefined,
    /// start + delta
    After(f64),
    Before,
    NaN,
    Inf,
    NegInf,
}

#[derive(Clone, Copy, Debug)]
enum Point {
    /// The master's clock.
    Exact,
    /// Off by 1e-12 relative: within rounding, accepted.
    Near(f64),
    /// Off by this much relative (≥ 1e-6): refused.
    Off(f64),
    NaN,
    Inf,
}

#[derive(Clone, Copy, Debug)]
enum Size {
    /// This many RK4 sub-steps (0.001 to 400).
    SubSteps(f64),
    /// Whole mesh periods (or 1000 sub-steps each when a period has more).
    Periods(u8),
    /// So little past a grid point that the FMU takes it for rounding (a fraction of 1e-9
    /// sub-steps): the step is accepted and the master's clock moves on by that much.
    BelowGridResolution(f64),
    Smallest,
    Zero,
    NegZero,
    Negative,
    NaN,
    Inf,
    NegInf,
    /// So large that it needs more sub-steps than one call may take.
    Huge,
}

#[derive(Clone, Copy, Debug)]
enum Handle {
    Slot(usize),
    /// A handle that was freed earlier (its address may have been reused since).
    Stale(usize),
    /// A live state of another instance.
    Foreign,
    Garbage,
    Null,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Damage {
    None,
    Truncate(f64),
    FlipBit(f64, u8),
    Extend(u8),
    OtherVersion,
    OtherModel,
}

#[derive(Clone, Copy, Debug)]
enum Unsupported {
    DirectionalDerivative,
    InputDerivatives,
    OutputDerivatives,
    CancelStep,
    Status(i32),
    IntegerStatus(i32),
    StringStatus(i32),
}

#[derive(Clone, Debug)]
enum Op {
    SetupExperiment {
        tolerance: Option<f64>,
        start: f64,
        stop: StopTime,
    },
    EnterInitializationMode,
    ExitInitializationMode,
    DoStep {
        point: Point,
        size: Size,
        no_prior: bool,
    },
    Terminate,
    Reset,
    SetReal(Vec<(u32, RealValue)>),
    GetReal(Vec<u32>),
    SetInteger(Vec<(u32, i32)>),
    GetInteger(Vec<u32>),
    SetBoolean(Vec<(u32, i32)>),
    GetBoolean(Vec<u32>),
    SetString(usize),
    GetString(Vec<u32>),
    GetFMUstate(usize),
    SetFMUstate(Handle),
    FreeFMUstate(Handle),
    SerializedSize(Handle),
    Serialize {
        slot: usize,
        short_buffer: bool,
    },
    DeSerialize {
        blob: usize,
        damage: Damage,
        slot: usize,
    },
    SetDebugLogging {
        on: bool,
        categories: Vec<&'static str>,
    },
    Unsupported(Unsupported),
    RealStatus(i32),
    BooleanStatus(i32),
}

const SLOTS: usize = 2;

fn real_ref() -> impl Strategy<Value = u32> {
    prop_oneof![
        12 => prop::sample::select(vec![1u32, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17]),
        2 => 18..=27u32,
        1 => prop::sample::select(vec![8u32, 10, 16, 28, 32]),
        1 => prop::sample::select(vec![0u32, 31, 33, 36, 37, 99, u32::MAX]),
    ]
}

fn real_value() -> impl Strategy<Value = RealValue> {
    prop_oneof![
        12 => (0.0..1.0f64).prop_map(RealValue::Typical),
        1 => Just(RealValue::Min),
        1 => Just(RealValue::Max),
        1 => Just(RealValue::BelowMin),
        1 => Just(RealValue::AboveMax),
        1 => Just(RealValue::NegZero),
        1 => Just(RealValue::NaN),
        1 => Just(RealValue::Inf),
        1 => Just(RealValue::NegInf),
    ]
}

fn integer_ref() -> impl Strategy<Value = u32> {
    prop_oneof![6 => Just(8u32), 2 => Just(16u32), 1 => Just(1u32), 1 => Just(10u32), 1 => Just(99u32)]
}

fn boolean_ref() -> impl Strategy<Value = u32> {
    prop_oneof![6 => Just(10u32), 1 => Just(8u32), 1 => Just(1u32), 1 => Just(0u32)]
}

fn refs(element: impl Strategy<Value = u32>) -> impl Strategy<Value = Vec<u32>> {
    prop::collection::vec(element, 0..4)
}

fn handle() -> impl Strategy<Value = Handle> {
    prop_oneof![
        8 => (0..SLOTS).prop_map(Handle::Slot),
        2 => (0..8usize).prop_map(Handle::Stale),
        1 => Just(Handle::Foreign),
        1 => Just(Handle::Garbage),
        1 => Just(Handle::Null),
    ]
}

fn point() -> impl Strategy<Value = Point> {
    prop_oneof![
        20 => Just(Point::Exact),
        3 => prop::sample::select(vec![-1.0, 1.0]).prop_map(Point::Near),
        3 => prop::sample::select(vec![-1.0, -1e-3, -1e-6, 1e-6, 1e-3, 1.0]).prop_map(Point::Off),
        1 => Just(Point::NaN),
        1 => Just(Point::Inf),
    ]
}

fn size() -> impl Strategy<Value = Size> {
    prop_oneof![
        8 => (-3.0..2.6f64).prop_map(|e| Size::SubSteps(10f64.powf(e))),
        // A few sizes that recur, so that steps get repeated from restored states.
        8 => prop::sample::select(vec![0.37, 1.0, 12.5, 200.0]).prop_map(Size::SubSteps),
        6 => (1..=3u8).prop_map(Size::Periods),
        2 => prop::sample::select(vec![2e-10, 5e-10, 9e-10]).prop_map(Size::BelowGridResolution),
        1 => Just(Size::Smallest),
        1 => Just(Size::Zero),
        1 => Just(Size::NegZero),
        1 => Just(Size::Negative),
        1 => Just(Size::NaN),
        1 => Just(Size::Inf),
        1 => Just(Size::NegInf),
        1 => Just(Size::Huge),
    ]
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        6 => Just(Damage::None),
        1 => (0.0..1.0f64).prop_map(Damage::Truncate),
        1 => (0.0..1.0f64, 0..8u8).prop_map(|(at, bit)| Damage::FlipBit(at, bit)),
        1 => any::<u8>().prop_map(Damage::Extend),
        1 => Just(Damage::OtherVersion),
        1 => Just(Damage::OtherModel),
    ]
}

fn unsupported() -> impl Strategy<Value = Unsupported> {
    prop_oneof![
        Just(Unsupported::DirectionalDerivative),
        Just(Unsupported::InputDerivatives),
        Just(Unsupported::OutputDerivatives),
        Just(Unsupported::CancelStep),
        (0..4i32).prop_map(Unsupported::Status),
        (0..4i32).prop_map(Unsupported::IntegerStatus),
        (0..4i32).prop_map(Unsupported::StringStatus),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    let tolerance = prop_oneof![
        4 => Just(None),
        2 => Just(Some(1e-6)),
        1 => prop::sample::select(vec![0.0, -1.0, f64::NAN]).prop_map(Some),
    ];
    let start = prop_oneof![
        8 => prop::sample::select(vec![0.0, 1.5, -3.0, 1e6]),
        1 => prop::sample::select(vec![f64::NAN, INF, -INF]),
    ];
    let stop = prop_oneof![
        6 => Just(StopTime::Undefined),
        4 => prop::sample::select(vec![0.0, 5.0, 100.0]).prop_map(StopTime::After),
        1 => Just(StopTime::Before),
        1 => Just(StopTime::NaN),
        1 => Just(StopTime::Inf),
        1 => Just(StopTime::NegInf),
    ];
    let integer = prop_oneof![
        8 => prop::sample::select(vec![1, 2, 50, 200, 1000]),
        1 => Just(100_000),
        3 => prop::sample::select(vec![0, -1, 100_001, i32::MIN, i32::MAX]),
    ];
    let boolean = prop::sample::select(vec![0, 1, 1, 0, 2, -1, i32::MIN]);
    let category = prop::sample::select(vec![
        "logStatusError",
        "logStatusWarning",
        "logCalls",
        "logAll",
        "",
    ]);
    prop_oneof![
        3 => (tolerance, start, stop).prop_map(|(tolerance, start, stop)| Op::SetupExperiment {
            tolerance,
            start,
            stop
        }),
        4 => Just(Op::EnterInitializationMode),
        4 => Just(Op::ExitInitializationMode),
        20 => (point(), size(), any::<bool>()).prop_map(|(point, size, no_prior)| Op::DoStep {
            point,
            size,
            no_prior
        }),
        1 => Just(Op::Terminate),
        2 => Just(Op::Reset),
        8 => prop::collection::vec((real_ref(), real_value()), 0..4).prop_map(Op::SetReal),
        2 => refs(real_ref()).prop_map(Op::GetReal),
        3 => prop::collection::vec((integer_ref(), integer), 0..3).prop_map(Op::SetInteger),
        1 => refs(integer_ref()).prop_map(Op::GetInteger),
        2 => prop::collection::vec((boolean_ref(), boolean), 0..3).prop_map(Op::SetBoolean),
        1 => refs(boolean_ref()).prop_map(Op::GetBoolean),
        1 => (0..3usize).prop_map(Op::SetString),
        1 => refs(real_ref()).prop_map(Op::GetString),
        6 => (0..SLOTS).prop_map(Op::GetFMUstate),
        6 => handle().prop_map(Op::SetFMUstate),
        2 => handle().prop_map(Op::FreeFMUstate),
        1 => handle().prop_map(Op::SerializedSize),
        3 => (0..SLOTS, prop::bool::weighted(0.2)).prop_map(|(slot, short_buffer)| Op::Serialize {
            slot,
            short_buffer
        }),
        3 => (0..8usize, damage(), 0..SLOTS).prop_map(|(blob, damage, slot)| Op::DeSerialize {
            blob,
            damage,
            slot
        }),
        1 => (any::<bool>(), prop::collection::vec(category, 0..3))
            .prop_map(|(on, categories)| Op::SetDebugLogging { on, categories }),
        2 => unsupported().prop_map(Op::Unsupported),
        1 => (0..4i32).prop_map(Op::RealStatus),
        1 => (0..4i32).prop_map(Op::BooleanStatus),
    ]
}

// ---- running a sequence ---------------------------------------------------------------------------

/// What an FMU state holds for the model, with the values the FMU reported when it was taken.
#[derive(Clone, Debug)]
struct Saved {
    model: Model,
    observed: Vec<u64>,
}

struct Runner {
    fmu: Fmu,
    model: Model,
    /// The master's fmi2FMUstate variables.
    slots: [fmi2FMUstate; SLOTS],
    /// Live FMU states by handle value.
    live: HashMap<usize, Saved>,
    stale: Vec<fmi2FMUstate>,
    blobs: Vec<(Vec<c_char>, Saved)>,
    /// Another instance, for a foreign FMU state handle.
    _other: Fmu,
    foreign: fmi2FMUstate,
    fresh_values: Vec<u64>,
    /// Results of accepted steps by (lineage, communication point, step size): a repeated step
    /// from a restored state must give the same values bit for bit, and the same lineage.
    steps: HashMap<(u64, u64, u64), (Vec<u64>, u64)>,
    next_lineage: u64,
    /// The call being checked, for messages.
    context: String,
}

fn observe(fmu: &Fmu) -> Vec<u64> {
    let reals: Vec<u32> = vec![1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17];
    let mut values = vec![0.0; reals.len()];
    let (mut ints, mut flag) = ([0; 2], 0);
    // SAFETY: arrays of the announced lengths.
    unsafe {
        assert_eq!(
            fmi2GetReal(fmu.c, reals.as_ptr(), reals.len(), values.as_mut_ptr()),
            0
        );
        assert_eq!(
            fmi2GetInteger(fmu.c, [8, 16].as_ptr(), 2, ints.as_mut_ptr()),
            0
        );
        assert_eq!(fmi2GetBoolean(fmu.c, &10, 1, &mut flag), 0);
    }
    let mut bits: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
    bits.extend(ints.iter().map(|&i| i as u64));
    bits.push(flag as u64);
    bits
}

/// Are the outputs x, v, a, meshForce and lyapunov among these observed values all finite?
fn outputs_finite(observed: &[u64]) -> bool {
    // Reals in the order of `Fmu::all_values`: 1, 2, 3, 4, 5, 6, 7, 9, 11, then 12 to 15 and 17.
    observed[9..14]
        .iter()
        .all(|&bits| f64::from_bits(bits).is_finite())
}

impl Runner {
    fn new() -> Runner {
        let fmu = Fmu::new();
        let fresh_values = observe(&fmu);
        let other = Fmu::stepping(&[]);
        assert_eq!(other.step(0.0, 1.5), 0);
        let mut foreign = null_mut();
        // SAFETY: a live instance and a valid out-pointer.
        assert_eq!(unsafe { fmi2GetFMUstate(other.c, &mut foreign) }, 0);
        let mut other_model = Model::fresh();
        other_model.state = StepComplete;
        other_model.time = 1.5;
        other_model.lineage = u64::MAX;
        let other_blob = (
            other.serialized_state(),
            Saved {
                model: other_model,
                observed: observe(&other),
            },
        );
        Runner {
            fmu,
            model: Model::fresh(),
            slots: [null_mut(); SLOTS],
            live: HashMap::new(),
            stale: Vec::new(),
            blobs: vec![other_blob],
            _other: other,
            foreign,
            fresh_values,
            steps: HashMap::new(),
            next_lineage: 1,
            context: String::new(),
        }
    }

    fn c(&self) -> fmi2Component {
        self.fmu.c
    }

    /// Make one C call and check its status and what it logged.
    fn call(&self, function: &str, expect: Expect, f: impl FnOnce() -> fmi2Status) -> fmi2Status {
        let logged = self.fmu.log_len();
        let status = f();
        assert_ne!(
            status, 4,
            "{}: fmi2Fatal (a panic in the FMU)",
            self.context
        );
        let new: Vec<_> = self.fmu.log.lock().unwrap()[logged..].to_vec();
        match (expect, status) {
            (Expect::Ok, 0) | (Expect::Error, 3) | (Expect::OkOrRefused(_), 0 | 3) => {}
            _ => panic!(
                "{}: {function} returned {status}, the model expects {expect:?}; logged {new:?}",
                self.context
            ),
        }
        let prefix = format!("{function}: ");
        if status == 3 {
            assert!(
                new.iter()
                    .any(|(s, _, m)| *s == 3 && m.starts_with(&prefix) && m.len() > prefix.len()),
                "{}: {function} returned fmi2Error without logging it: {new:?}",
                self.context
            );
            if let Expect::OkOrRefused(reasons) = expect {
                assert!(
                    new.iter()
                        .any(|(_, _, m)| reasons.iter().any(|reason| m.contains(reason))),
                    "{}: {function} was refused for another reason than {reasons:?}: {new:?}",
                    self.context
                );
            }
        } else {
            assert!(
                new.iter().all(|(s, _, _)| *s < 3),
                "{}: {function} returned fmi2OK but logged an error: {new:?}",
                self.context
            );
        }
        status
    }

    fn fmu_time(&self) -> f64 {
        let mut t = f64::NAN;
        // SAFETY: a live instance and a valid out-pointer.
        let status = unsafe { fmi2GetRealStatus(self.c(), fmi2LastSuccessfulTime, &mut t) };
        assert_eq!(status, 0, "{}: fmi2GetRealStatus", self.context);
        t
    }

    fn time_matches(t: f64, reference: f64) -> bool {
        (t - reference).abs() <= TIME_TOLERANCE * reference.abs().max(1.0)
    }

    fn saved_now(&self) -> Saved {
        Saved {
            model: self.model.clone(),
            observed: observe(&self.fmu),
        }
    }

    /// The values read back agree with the model.
    fn check_values(&self, observed: &[u64]) {
        const REALS: [u32; 14] = [1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17];
        let m = &self.model;
        let real = |vr: u32| {
            let i = REALS.iter().position(|&r| r == vr).expect("a Real");
            f64::from_bits(observed[i])
        };
        for vr in [1, 2, 3, 4, 5, 6, 7, 9, 11] {
            assert_eq!(
                real(vr).to_bits(),
                m.values[vr as usize].to_bits(),
                "{}: {} reads {}, the model has {}",
                self.context,
                var(vr).unwrap().name,
                real(vr),
                m.values[vr as usize]
            );
        }
        let (steps, contact, locate) = (observed[14] as i32, observed[15] as i32, observed[16]);
        assert_eq!(steps as f64, m.value("stepsPerPeriod"), "{}", self.context);
        assert_eq!(locate as f64, m.value("locateContacts"), "{}", self.context);
        let (x, v) = (real(12), real(13));
        if matches!(m.state, Instantiated | InitializationMode) {
            // Before initialization the outputs x and v are their start values.
            assert_eq!(x.to_bits(), m.value("x").to_bits(), "{}: x", self.context);
            assert_eq!(v.to_bits(), m.value("v").to_bits(), "{}: v", self.context);
            assert_eq!(real(17), 0.0, "{}: lyapunov before the start", self.context);
        }
        let b = m.value("b");
        let expected_contact = if x > b {
            1
        } else if x < -b {
            -1
        } else {
            0
        };
        assert_eq!(
            contact, expected_contact,
            "{}: contact at x = {x}",
            self.context
        );
        if m.predictable() {
            for vr in REALS {
                assert!(
                    real(vr).is_finite(),
                    "{}: {} = {} with moderate values",
                    self.context,
                    var(vr).unwrap().name,
                    real(vr)
                );
            }
        }
    }

    fn run(&mut self, ops: &[Op]) {
        for (i, op) in ops.iter().enumerate() {
            self.context = format!("call {i} {op:?} in {:?}", self.model.state);
            let before = observe(&self.fmu);
            let time_before = status_allowed(self.model.state).then(|| self.fmu_time());
            let outcome = self.apply(op);
            let after = observe(&self.fmu);
            match outcome {
                Outcome::Refused => {
                    assert_eq!(
                        after, before,
                        "{}: a refused call changed values",
                        self.context
                    );
                    if let Some(t) = time_before {
                        assert_eq!(
                            self.fmu_time().to_bits(),
                            t.to_bits(),
                            "{}: a refused call changed the time",
                            self.context
                        );
                    }
                }
                Outcome::Unchanged => assert_eq!(after, before, "{}", self.context),
                Outcome::Restored(expected) => {
                    assert_eq!(after, expected, "{}: restored values differ", self.context)
                }
                Outcome::Changed => {
                    self.model.lineage = self.next_lineage;
                    self.next_lineage += 1;
                }
                Outcome::Stepped(key) => match self.steps.get(&key) {
                    Some((values, lineage)) => {
                        assert_eq!(
                            &after, values,
                            "{}: the same step from the same state gave other values",
                            self.context
                        );
                        self.model.lineage = *lineage;
                    }
                    None => {
                        self.model.lineage = self.next_lineage;
                        self.next_lineage += 1;
                        self.steps.insert(key, (after.clone(), self.model.lineage));
                    }
                },
            }
            self.check_values(&after);
            if status_allowed(self.model.state) {
                let t = self.fmu_time();
                assert!(
                    Self::time_matches(t, self.model.time),
                    "{}: the FMU is at t = {t}, the master at {}",
                    self.context,
                    self.model.time
                );
            }
        }
    }

    fn refuse_or(&self, status: fmi2Status, ok: Outcome) -> Outcome {
        if status == 0 {
            ok
        } else {
            Outcome::Refused
        }
    }

    fn apply(&mut self, op: &Op) -> Outcome {
        let c = self.c();
        let state = self.model.state;
        match op {
            Op::SetupExperiment {
                tolerance,
                start,
                stop,
            } => {
                let stop_value = match stop {
                    StopTime::Undefined => None,
                    StopTime::After(delta) => Some(start + delta),
                    StopTime::Before => Some(start - 1.0),
                    StopTime::NaN => Some(f64::NAN),
                    StopTime::Inf => Some(INF),
                    StopTime::NegInf => Some(-INF),
                };
                let valid = start.is_finite()
                    && tolerance.is_none_or(|t| t > 0.0)
                    && stop_value.is_none_or(|s| s >= *start);
                let expect = ok_if(state == Instantiated && valid);
                // Undefined tolerance and stop time come with garbage that must be ignored.
                let status = self.call("fmi2SetupExperiment", expect, || {
                    fmi2SetupExperiment(
                        c,
                        tolerance.is_some() as i32,
                        tolerance.unwrap_or(f64::NAN),
                        *start,
                        stop_value.is_some() as i32,
                        stop_value.unwrap_or(f64::NAN),
                    )
                });
                if status == 0 {
                    self.model.start_time = *start;
                    self.model.time = *start;
                    self.model.stop_time = stop_value.filter(|s| s.is_finite());
                }
                // The start time moves the forcing phase, so a and meshForce change.
                self.refuse_or(status, Outcome::Changed)
            }
            Op::EnterInitializationMode => {
                let status = self.call(
                    "fmi2EnterInitializationMode",
                    ok_if(state == Instantiated),
                    || fmi2EnterInitializationMode(c),
                );
                if status == 0 {
                    self.model.state = InitializationMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::ExitInitializationMode => {
                // Every value was checked when it was set; leaving initialization is refused
                // when the RK4 sub-step is unstable, when the start time cannot resolve it, or
                // when an output would be non-finite at the start.
                let m = &self.model;
                let checks = [
                    m.stable(&m.values),
                    m.resolves(m.start_time),
                    m.start_outputs_finite(),
                ];
                let expect = match (state, all_of(&checks)) {
                    (InitializationMode, Some(fine)) => ok_if(fine),
                    (InitializationMode, None) => {
                        Expect::OkOrRefused(&["would be", "unstable", "cannot resolve"])
                    }
                    _ => Expect::Error,
                };
                let status = self.call("fmi2ExitInitializationMode", expect, || {
                    fmi2ExitInitializationMode(c)
                });
                if status == 0 {
                    self.model.state = StepComplete;
                    self.model.time = self.model.start_time;
                    self.model.tainted = !self.model.moderate();
                    // The start values of x and v are the initial condition.
                    for (vr, name) in [(12, "x"), (13, "v")] {
                        assert_eq!(
                            self.fmu.real(vr).to_bits(),
                            self.model.value(name).to_bits(),
                            "{}: {name} after initialization",
                            self.context
                        );
                    }
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::DoStep {
                point,
                size,
                no_prior,
            } => self.do_step(*point, *size, *no_prior),
            Op::Terminate => {
                let status = self.call("fmi2Terminate", ok_if(state == StepComplete), || {
                    fmi2Terminate(c)
                });
                if status == 0 {
                    self.model.state = Terminated;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Reset => {
                self.call("fmi2Reset", Expect::Ok, || fmi2Reset(c));
                self.model = Model::fresh();
                Outcome::Restored(self.fresh_values.clone())
            }
            Op::SetReal(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<f64> = list.iter().map(|(vr, v)| v.for_var(*vr)).collect();
                let next = self.set_values(Ty::Real, &refs, &values);
                let status = self.call("fmi2SetReal", self.set_expect(&next), || unsafe {
                    fmi2SetReal(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetInteger(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<i32> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Ty::Integer, &refs, &as_real);
                let status = self.call("fmi2SetInteger", self.set_expect(&next), || unsafe {
                    fmi2SetInteger(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetBoolean(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<i32> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Ty::Boolean, &refs, &as_real);
                let status = self.call("fmi2SetBoolean", self.set_expect(&next), || unsafe {
                    fmi2SetBoolean(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetString(n) => {
                // This model has no String variables: only an empty list is fine.
                let refs = vec![1u32; *n];
                let strings = vec![c"text".as_ptr(); *n];
                let expect = ok_if(set_allowed(state) && *n == 0);
                let status = self.call("fmi2SetString", expect, || unsafe {
                    fmi2SetString(c, refs.as_ptr(), refs.len(), strings.as_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetReal(refs) => {
                let expect = self.get_expect(Ty::Real, refs);
                let mut out = vec![0.0; refs.len()];
                let status = self.call("fmi2GetReal", expect, || unsafe {
                    fmi2GetReal(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetInteger(refs) => {
                let expect = self.get_expect(Ty::Integer, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi2GetInteger", expect, || unsafe {
                    fmi2GetInteger(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetBoolean(refs) => {
                let expect = self.get_expect(Ty::Boolean, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi2GetBoolean", expect, || unsafe {
                    fmi2GetBoolean(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetString(refs) => {
                let expect = ok_if(get_allowed(state) && refs.is_empty());
                let mut out = vec![null(); refs.len()];
                let status = self.call("fmi2GetString", expect, || unsafe {
                    fmi2GetString(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetFMUstate(slot) => {
                let existing = self.slots[*slot];
                let saved = self.saved_now();
                let mut handle = existing;
                self.call("fmi2GetFMUstate", Expect::Ok, || unsafe {
                    fmi2GetFMUstate(c, &mut handle)
                });
                assert!(!handle.is_null(), "{}: NULL state", self.context);
                if self.live.contains_key(&(existing as usize)) {
                    assert_eq!(
                        handle, existing,
                        "{}: an existing state is reused",
                        self.context
                    );
                } else {
                    assert!(
                        !self.live.contains_key(&(handle as usize)),
                        "{}: a new state has the handle of a live one",
                        self.context
                    );
                }
                self.slots[*slot] = handle;
                self.live.insert(handle as usize, saved);
                Outcome::Unchanged
            }
            Op::SetFMUstate(h) => {
                let value = self.handle_value(*h);
                let known = self.live.get(&(value as usize)).cloned();
                let status = self.call("fmi2SetFMUstate", ok_if(known.is_some()), || {
                    fmi2SetFMUstate(c, value)
                });
                match known {
                    Some(saved) if status == 0 => {
                        self.model = saved.model;
                        Outcome::Restored(saved.observed)
                    }
                    _ => Outcome::Refused,
                }
            }
            Op::FreeFMUstate(h) => {
                let mut value = self.handle_value(*h);
                let original = value;
                let known = value.is_null() || self.live.contains_key(&(value as usize));
                let status = self.call("fmi2FreeFMUstate", ok_if(known), || unsafe {
                    fmi2FreeFMUstate(c, &mut value)
                });
                if status == 0 {
                    assert!(
                        value.is_null(),
                        "{}: the freed handle is NULLed",
                        self.context
                    );
                    if !original.is_null() {
                        self.live.remove(&(original as usize));
                        self.stale.push(original);
                        for slot in &mut self.slots {
                            if *slot == original {
                                *slot = null_mut();
                            }
                        }
                    }
                } else {
                    assert_eq!(
                        value, original,
                        "{}: a refused free changed the handle",
                        self.context
                    );
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::SerializedSize(h) => {
                let value = self.handle_value(*h);
                let known = self.live.contains_key(&(value as usize));
                let mut size = 0usize;
                let status = self.call("fmi2SerializedFMUstateSize", ok_if(known), || unsafe {
                    fmi2SerializedFMUstateSize(c, value, &mut size)
                });
                if status == 0 {
                    assert!(size > 0, "{}", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Serialize { slot, short_buffer } => {
                let value = self.slots[*slot];
                let known = self.live.get(&(value as usize)).cloned();
                let mut size = 0usize;
                let status = self.call(
                    "fmi2SerializedFMUstateSize",
                    ok_if(known.is_some()),
                    || unsafe { fmi2SerializedFMUstateSize(c, value, &mut size) },
                );
                let length = if status == 0 {
                    size - *short_buffer as usize
                } else {
                    512
                };
                let mut blob = vec![0 as c_char; length];
                let expect = ok_if(known.is_some() && !short_buffer);
                let status = self.call("fmi2SerializeFMUstate", expect, || unsafe {
                    fmi2SerializeFMUstate(c, value, blob.as_mut_ptr(), blob.len())
                });
                if let (0, Some(saved)) = (status, known) {
                    self.blobs.push((blob, saved));
                }
                Outcome::Unchanged
            }
            Op::DeSerialize { blob, damage, slot } => {
                let (original, saved) = self.blobs[blob % self.blobs.len()].clone();
                let bytes = damaged(&original, *damage);
                let existing = self.slots[*slot];
                let mut handle = existing;
                // An undamaged blob of this FMU is accepted, unless an output of the state was
                // non-finite (possible only with immoderate values): such states are refused.
                let expect = ok_if(*damage == Damage::None && outputs_finite(&saved.observed));
                let status = self.call("fmi2DeSerializeFMUstate", expect, || unsafe {
                    fmi2DeSerializeFMUstate(c, bytes.as_ptr(), bytes.len(), &mut handle)
                });
                if status == 0 {
                    assert!(!handle.is_null(), "{}", self.context);
                    if self.live.contains_key(&(existing as usize)) {
                        assert_eq!(
                            handle, existing,
                            "{}: an existing state is reused",
                            self.context
                        );
                    } else {
                        assert!(
                            !self.live.contains_key(&(handle as usize)),
                            "{}",
                            self.context
                        );
                    }
                    self.slots[*slot] = handle;
                    self.live.insert(handle as usize, saved);
                    Outcome::Unchanged
                } else {
                    assert_eq!(
                        handle, existing,
                        "{}: a refused call changed the handle",
                        self.context
                    );
                    Outcome::Refused
                }
            }
            Op::SetDebugLogging { on, categories } => {
                const KNOWN: [&str; 7] = [
                    "logEvents",
                    "logStatusWarning",
                    "logStatusDiscard",
                    "logStatusError",
                    "logStatusFatal",
                    "logCalls",
                    "logAll",
                ];
                let known = categories.iter().all(|name| KNOWN.contains(name));
                let strings: Vec<CString> = categories
                    .iter()
                    .map(|s| CString::new(*s).unwrap())
                    .collect();
                let pointers: Vec<*const c_char> = strings.iter().map(|s| s.as_ptr()).collect();
                let status = self.call("fmi2SetDebugLogging", ok_if(known), || unsafe {
                    fmi2SetDebugLogging(c, *on as i32, pointers.len(), pointers.as_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Unsupported(which) => {
                // Not provided (capability flags), or status kinds this FMU never has: fmi2Error
                // in every state.
                let status = match which {
                    Unsupported::DirectionalDerivative => {
                        let (unknown, known, dv, mut out) = ([12u32], [1u32], [1.0], [0.0]);
                        self.call("fmi2GetDirectionalDerivative", Expect::Error, || {
                            fmi2GetDirectionalDerivative(
                                c,
                                unknown.as_ptr(),
                                1,
                                known.as_ptr(),
                                1,
                                dv.as_ptr(),
                                out.as_mut_ptr(),
                            )
                        })
                    }
                    Unsupported::InputDerivatives => {
                        self.call("fmi2SetRealInputDerivatives", Expect::Error, || {
                            fmi2SetRealInputDerivatives(c, &11, 1, &1, &1.0)
                        })
                    }
                    Unsupported::OutputDerivatives => {
                        let mut out = 0.0;
                        self.call("fmi2GetRealOutputDerivatives", Expect::Error, || {
                            fmi2GetRealOutputDerivatives(c, &12, 1, &1, &mut out)
                        })
                    }
                    Unsupported::CancelStep => {
                        self.call("fmi2CancelStep", Expect::Error, || fmi2CancelStep(c))
                    }
                    Unsupported::Status(kind) => {
                        let mut out = 0;
                        self.call("fmi2GetStatus", Expect::Error, || {
                            fmi2GetStatus(c, *kind, &mut out)
                        })
                    }
                    Unsupported::IntegerStatus(kind) => {
                        let mut out = 0;
                        self.call("fmi2GetIntegerStatus", Expect::Error, || {
                            fmi2GetIntegerStatus(c, *kind, &mut out)
                        })
                    }
                    Unsupported::StringStatus(kind) => {
                        let mut out = null();
                        self.call("fmi2GetStringStatus", Expect::Error, || {
                            fmi2GetStringStatus(c, *kind, &mut out)
                        })
                    }
                };
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::RealStatus(kind) => {
                let expect = ok_if(*kind == fmi2LastSuccessfulTime && status_allowed(state));
                let mut out = f64::NAN;
                let status = self.call("fmi2GetRealStatus", expect, || unsafe {
                    fmi2GetRealStatus(c, *kind, &mut out)
                });
                if status == 0 {
                    assert!(Self::time_matches(out, self.model.time), "{}", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::BooleanStatus(kind) => {
                let expect = ok_if(*kind == fmi2Terminated && status_allowed(state));
                let mut out = -1;
                let status = self.call("fmi2GetBooleanStatus", expect, || unsafe {
                    fmi2GetBooleanStatus(c, *kind, &mut out)
                });
                if status == 0 {
                    assert_eq!(out, 0, "{}: the FMU never asks to terminate", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
        }
    }

    fn handle_value(&self, h: Handle) -> fmi2FMUstate {
        match h {
            Handle::Slot(i) => self.slots[i],
            Handle::Stale(i) if !self.stale.is_empty() => self.stale[i % self.stale.len()],
            Handle::Stale(_) | Handle::Garbage => 0x1000 as fmi2FMUstate,
            Handle::Foreign => self.foreign,
            Handle::Null => null_mut(),
        }
    }

    /// The model's values after an fmi2SetXXX of this type, or None when it must be refused.
    fn set_values(&self, ty: Ty, refs: &[u32], values: &[f64]) -> Option<[f64; 29]> {
        if !set_allowed(self.model.state) {
            return None;
        }
        let mut next = self.model.values;
        for (&vr, &value) in refs.iter().zip(values) {
            let v = var(vr).filter(|v| v.ty == ty)?;
            if !settable(v.kind, self.model.state) {
                return None;
            }
            let valid = match ty {
                Ty::Boolean => value == 0.0 || value == 1.0,
                _ => value.is_finite() && value >= v.min && value <= v.max,
            };
            if !valid {
                return None;
            }
            next[vr as usize] = value;
        }
        Some(next)
    }

    /// A set in step mode is also refused when it makes the RK4 sub-step unstable (README).
    fn set_expect(&self, next: &Option<[f64; 29]>) -> Expect {
        match next {
            None => Expect::Error,
            Some(values) if self.model.state == StepComplete => match self.model.stable(values) {
                Some(stable) => ok_if(stable),
                None => Expect::OkOrRefused(&["unstable"]),
            },
            Some(_) => Expect::Ok,
        }
    }

    fn commit(&mut self, status: fmi2Status, next: Option<[f64; 29]>) -> Outcome {
        match (status, next) {
            (0, Some(values)) => {
                self.model.values = values;
                Outcome::Changed
            }
            _ => Outcome::Refused,
        }
    }

    fn get_expect(&self, ty: Ty, refs: &[u32]) -> Expect {
        ok_if(
            get_allowed(self.model.state)
                && refs.iter().all(|&vr| var(vr).is_some_and(|v| v.ty == ty)),
        )
    }

    fn do_step(&mut self, point: Point, size: Size, no_prior: bool) -> Outcome {
        let m = &self.model;
        let t = m.time;
        let scale = t.abs().max(1.0);
        let cp = match point {
            Point::Exact => t,
            Point::Near(sign) => t + sign * 1e-12 * scale,
            Point::Off(relative) => t + relative * scale,
            Point::NaN => f64::NAN,
            Point::Inf => INF,
        };
        let h_sub = m.sub_step();
        let period = TAU / m.value("omega");
        let h = match size {
            Size::SubSteps(n) => n * h_sub,
            Size::Periods(k) if m.value("stepsPerPeriod") <= 1000.0 => k as f64 * period,
            Size::Periods(k) => k as f64 * 1000.0 * h_sub,
            Size::BelowGridResolution(fraction) => fraction * h_sub,
            Size::Smallest => f64::from_bits(1),
            Size::Zero => 0.0,
            Size::NegZero => -0.0,
            Size::Negative => -h_sub,
            Size::NaN => f64::NAN,
            Size::Inf => INF,
            Size::NegInf => -INF,
            Size::Huge => 1e300,
        };
        let basic = m.state == StepComplete && h.is_finite() && h > 0.0 && cp.is_finite();
        let valid = if basic {
            let target = cp + h;
            all_of(&[
                clearly_at_most((cp - t).abs(), time_tolerance(t, h_sub)),
                m.stop_time.map_or(Some(true), |stop| {
                    clearly_at_most((target - stop).max(0.0), time_tolerance(stop, h_sub))
                }),
                // One call integrates at most 5e7 sub-steps.
                clearly_at_most(h / h_sub, 5e7),
                m.resolves(target),
            ])
        } else {
            Some(false)
        };
        let expect = match (valid, m.predictable()) {
            (Some(false), _) => Expect::Error,
            (Some(true), true) => Expect::Ok,
            (Some(true), false) => Expect::OkOrRefused(&["undone"]),
            (None, _) => Expect::OkOrRefused(&[
                "does not match",
                "after stopTime",
                "sub-steps",
                "resolution",
                "undone",
            ]),
        };
        let c = self.c();
        let status = self.call("fmi2DoStep", expect, || {
            fmi2DoStep(c, cp, h, no_prior as i32)
        });
        if status == 0 {
            let key = (self.model.lineage, cp.to_bits(), h.to_bits());
            self.model.time = t + h;
            self.model.tainted |= !self.model.moderate();
            Outcome::Stepped(key)
        } else {
            Outcome::Refused
        }
    }
}

enum Outcome {
    /// fmi2Error: nothing may have changed.
    Refused,
    /// fmi2OK of a call that changes no value.
    Unchanged,
    /// fmi2OK of a call that restores these values.
    Restored(Vec<u64>),
    /// fmi2OK of a call that may change values (checked against the model afterwards).
    Changed,
    /// fmi2OK of a step from this (lineage, communication point, step size).
    Stepped((u64, u64, u64)),
}

fn ok_if(condition: bool) -> Expect {
    if condition {
        Expect::Ok
    } else {
        Expect::Error
    }
}

fn damaged(blob: &[c_char], damage: Damage) -> Vec<c_char> {
    let mut bytes = blob.to_vec();
    let n = bytes.len();
    match damage {
        Damage::None => {}
        Damage::Truncate(fraction) => bytes.truncate(((n as f64 * fraction) as usize).min(n - 1)),
        Damage::FlipBit(at, bit) => bytes[((n as f64 * at) as usize).min(n - 1)] ^= 1 << bit,
        Damage::Extend(byte) => bytes.push(byte as c_char),
        Damage::OtherVersion => {
            bytes[8] = 3; // format 3; this FMU reads 2
            common::reseal(&mut bytes);
        }
        Damage::OtherModel => {
            bytes[17] ^= 0x04; // a character of the GUID
            common::reseal(&mut bytes);
        }
    }
    bytes
}

fn config() -> ProptestConfig {
    ProptestConfig {
        // 256 cases unless PROPTEST_CASES says otherwise (read by ProptestConfig::default()).
        // Failures are reported with their shrunk call sequence; no regression files are written.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Most sequences start by bringing the instance into initialization or step mode, so that the
/// random calls that follow are spread over all states.
fn prelude() -> impl Strategy<Value = Vec<Op>> {
    let setup = (
        prop::sample::select(vec![0.0, 1.5, -3.0, 1e6]),
        prop::sample::select(vec![StopTime::Undefined, StopTime::After(100.0)]),
    )
        .prop_map(|(start, stop)| Op::SetupExperiment {
            tolerance: None,
            start,
            stop,
        });
    let sets = prop::collection::vec(
        (
            prop::sample::select(vec![1u32, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13]),
            (0.0..1.0f64).prop_map(RealValue::Typical),
        ),
        0..4,
    )
    .prop_map(Op::SetReal);
    prop_oneof![
        1 => Just(vec![]),
        1 => (setup.clone(), sets.clone()).prop_map(|(setup, sets)| vec![
            setup,
            Op::EnterInitializationMode,
            sets,
        ]),
        3 => (setup, sets).prop_map(|(setup, sets)| vec![
            setup,
            Op::EnterInitializationMode,
            sets,
            Op::ExitInitializationMode,
        ]),
    ]
}

/// Save, step, restore and repeat the step: the repeat must give the same values bit for bit.
fn replay() -> impl Strategy<Value = Vec<Op>> {
    (0..SLOTS, size(), any::<bool>()).prop_map(|(slot, size, no_prior)| {
        let step = Op::DoStep {
            point: Point::Exact,
            size,
            no_prior,
        };
        vec![
            Op::GetFMUstate(slot),
            step.clone(),
            Op::SetFMUstate(Handle::Slot(slot)),
            step,
        ]
    })
}

fn sequence() -> impl Strategy<Value = Vec<Op>> {
    let chunk = prop_oneof![
        15 => op().prop_map(|op| vec![op]),
        1 => replay(),
    ];
    (prelude(), prop::collection::vec(chunk, 1..=32)).prop_map(|(mut ops, chunks)| {
        ops.extend(chunks.into_iter().flatten());
        ops
    })
}

#[test]
fn random_call_sequences_follow_the_fmi2_state_machine() {
    common::property(
        "state_machine",
        config(),
        sequence(),
        |ops| ops.len(),
        |ops| Runner::new().run(&ops),
    );
}

#[test]
fn the_reference_table_is_the_model_description() {
    use gearpair::core::variables::{Causality, Initial, Start, VarType, Variability};
    use gearpair::models::gear_pair::VARIABLES;
    // The reference covers the first 28 rows; the rows after them are calculated locals (the
    // clearances) and FMI 3.0-only rows, which this FMI 2.0 state machine never touches.
    let fmi2_rows: Vec<_> = VARIABLES.iter().filter(|v| !v.fmi3_only).collect();
    let extra: Vec<_> = fmi2_rows[VARS.len()..]
        .iter()
        .map(|v| (v.name, v.causality))
        .collect();
    assert_eq!(
        extra,
        [
            ("gapDrive", Causality::Local),
            ("gapBack", Causality::Local)
        ]
    );
    for (mine, theirs) in VARS.iter().zip(fmi2_rows) {
        let kind = match (theirs.causality, theirs.variability, theirs.initial) {
            (Causality::Parameter, Variability::Fixed, _) => Kind::FixedParameter,
            (Causality::Parameter, Variability::Tunable, _) => Kind::TunableParameter,
            (Causality::Input, _, _) => Kind::Input,
            (Causality::Output, _, Some(Initial::Exact)) => Kind::ExactOutput,
            (Causality::Output, _, _) => Kind::CalculatedOutput,
            (Causality::Local, _, _) => Kind::CalculatedLocal,
            other => panic!("unexpected combination {other:?}"),
        };
        let ty = match theirs.start.var_type() {
            VarType::Real => Ty::Real,
            VarType::Integer => Ty::Integer,
            VarType::Boolean => Ty::Boolean,
            VarType::UInt64 => panic!("{}: UInt64 is FMI 3.0-only", theirs.name),
        };
        let start = match theirs.start {
            Start::Real(x) => x,
            Start::Integer(i) => i as f64,
            Start::Boolean(b) => b as i32 as f64,
            Start::UInt64(_) => unreachable!("rejected above"),
            Start::None(_) => f64::NAN,
        };
        assert_eq!(
            (mine.vr, mine.name, mine.ty, mine.kind),
            (theirs.value_reference, theirs.name, ty, kind)
        );
        assert_eq!(start.to_bits(), mine.start.to_bits(), "{}", mine.name);
        if !matches!(kind, Kind::CalculatedOutput | Kind::CalculatedLocal) && ty != Ty::Boolean {
            assert_eq!(theirs.min.unwrap_or(-INF), mine.min, "{}", mine.name);
            assert_eq!(theirs.max.unwrap_or(INF), mine.max, "{}", mine.name);
        }
    }
}

// ---- deviations found by the random sequences, as plain tests ------------------------------------

fn terminated() -> Fmu {
    let fmu = Fmu::stepping(&[]);
    assert_eq!(fmu.step(0.0, 1.0), 0);
    // SAFETY: a live instance.
    assert_eq!({ fmi2Terminate(fmu.c) }, 0);
    fmu
}

/// The state table forbids fmi2SetXXX in Terminated (README: fmi2Error), also with an empty list.
#[test]
fn set_calls_with_an_empty_list_are_refused_after_terminate() {
    let fmu = terminated();
    let (vr, real, int, string) = ([1u32], [0.1], [1], [c"x".as_ptr()]);
    // SAFETY: arrays of at least the announced (zero) length.
    let statuses = unsafe {
        [
            fmi2SetReal(fmu.c, vr.as_ptr(), 0, real.as_ptr()),
            fmi2SetInteger(fmu.c, vr.as_ptr(), 0, int.as_ptr()),
            fmi2SetBoolean(fmu.c, vr.as_ptr(), 0, int.as_ptr()),
            fmi2SetString(fmu.c, vr.as_ptr(), 0, string.as_ptr()),
        ]
    };
    assert_eq!(
        statuses, [3; 4],
        "fmi2SetReal/Integer/Boolean/String with nvr = 0"
    );
}

/// After fmi2DoStep(t, h) returned fmi2OK the instance is at t + h, so the master's next
/// communication point t + h must be accepted — also for a step shorter than the FMU's grid
/// snapping (1e-9 sub-steps), which matters when a sub-step is longer than 1.
#[test]
fn an_accepted_step_advances_the_time_by_its_size() {
    let fmu = Fmu::new();
    // stepsPerPeriod = 3: the longest stable sub-step, 2π/3.
    let h = 2e-10 * TAU / 3.0; // 2e-10 sub-steps
                               // SAFETY: a live instance and valid pointers.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        assert_eq!(fmi2SetInteger(fmu.c, &8, 1, &3), 0);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    }
    assert_eq!(fmu.step(0.0, h), 0);
    let mut t = f64::NAN;
    // SAFETY: a live instance and a valid out-pointer.
    assert_eq!(
        unsafe { fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut t) },
        0
    );
    assert_eq!(
        fmu.step(h, 1.0),
        0,
        "the FMU is at t = {t} after a step to {h}: {:?}",
        fmu.log.lock().unwrap().last()
    );
}

/// A start time at which f64 cannot resolve the sub-step (and where omega·startTime overflows) is
/// refused when initialization ends (README's misuse table): before, a step at t = 1e303 returned
/// fmi2OK and time never moved. The instance stays in initialization mode, where it can be fixed.
#[test]
fn a_start_time_that_cannot_resolve_the_sub_step_is_refused_at_the_end_of_initialization() {
    let fmu = Fmu::new();
    // omega first (finite outputs at the default start time), then the start time.
    assert_eq!(fmu.set_real(common::OMEGA, 1e6), 0);
    // SAFETY: a live instance.
    {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e303, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    }
    // SAFETY: a live instance.
    assert_eq!({ fmi2ExitInitializationMode(fmu.c) }, 3);
    let message = fmu.last_error();
    assert!(
        message.starts_with("fmi2ExitInitializationMode: ") && message.contains("cannot resolve"),
        "{message}"
    );
    assert_eq!(
        fmu.set_real(common::OMEGA, 1.0),
        0,
        "still in initialization mode"
    );
    assert_eq!(
        fmi2ExitInitializationMode(fmu.c),
        3,
        "1e303 is still too far"
    );
    assert_eq!(fmi2Reset(fmu.c), 0);
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e6, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    assert_eq!(fmu.step(1e6, 1.0), 0);
    assert!(fmu.real(14).is_finite(), "a is finite");
}

/// A value set is read back bit for bit, also -0.0 where the value was +0.0 (found by the random
/// sequences: `SetReal([(7, NegZero)])` in Instantiated reads phi = 0).
#[test]
fn a_negative_zero_is_read_back_as_set() {
    let fmu = Fmu::new();
    for (vr, name) in [
        (7, "phi"),
        (9, "lyapunovStart"),
        (11, "Fext"),
        (12, "x"),
        (13, "v"),
    ] {
        assert_eq!(fmu.set_real(vr, -0.0), 0, "{name}");
        assert_eq!(
            fmu.real(vr).to_bits(),
            (-0.0f64).to_bits(),
            "{name} set to -0.0 reads {}",
            fmu.real(vr)
        );
    }
}

/// fmi2DeSerializeFMUstate takes back a state that this FMU serialized after legal calls: here a
/// master stepping by 0.01 up to stopTime = 100, whose last step ends 1.4e-11 past it (within the
/// tolerance of fmi2DoStep, which accepts it).
#[test]
fn a_state_saved_at_the_stop_time_can_be_deserialized() {
    let fmu = Fmu::new();
    // SAFETY: a live instance.
    {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, 100.0), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    }
    let mut t = 0.0;
    for _ in 0..10_000 {
        assert_eq!(fmu.step(t, 0.01), 0, "at t = {t}");
        t += 0.01;
    }
    let blob = fmu.serialized_state();
    let mut state = null_mut();
    // SAFETY: a live instance, a blob of the announced length and a valid out-pointer.
    let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, blob.as_ptr(), blob.len(), &mut state) };
    assert_eq!(status, 0, "at t = {t}: {}", fmu.last_error_any());
}

/// A set that fmi2SetReal accepts in step mode leaves a state that the FMU can also take back
/// from its serialized form; otherwise the set itself must be refused. xi has no upper limit, and
/// with xi = f64::MAX the outputs a and meshForce are not finite, for which
/// fmi2DeSerializeFMUstate refuses a state.
#[test]
fn a_state_after_an_accepted_set_can_be_deserialized() {
    let fmu = Fmu::stepping(&[]);
    assert_eq!(fmu.step(0.0, 12.345), 0);
    if fmu.set_real(common::XI, f64::MAX) != 0 {
        return; // refused: nothing unusable was stored
    }
    let blob = fmu.serialized_state();
    let mut state = null_mut();
    // SAFETY: a live instance, a blob of the announced length and a valid out-pointer.
    let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, blob.as_ptr(), blob.len(), &mut state) };
    assert_eq!(
        status,
        0,
        "fmi2SetReal(xi = f64::MAX) was accepted, a = {}, meshForce = {}; its state is refused: {}",
        fmu.real(14),
        fmu.real(15),
        fmu.last_error_any()
    );
}
