//! Random FMI 2.0 Model Exchange call sequences through the exported C functions, checked call by
//! call against a small reference model written here, independently of the library's state table
//! and equations: the FMI 2.0 Model Exchange calling sequence (§3.2.3), the variable table of the
//! model description, the rules the FMU documents (values may be read in Instantiated; a refused
//! call returns fmi2Error, changes nothing and keeps the state), and GearPair's equations:
//!
//! ```text
//! x' = v,  v' = Fm + Fext + Fh·ω²·sin(ω·t + φ) − 2·ξ·v − (1 + ε·cos ω·t)·(gain·x − offset)
//! δx' = δv,  δv' = −2·ξ·δv − (1 + ε·cos ω·t)·gain·δx
//! ```
//! with the branch (gain, offset) of the contact region decided at the last event by where x is:
//! (1, b) for x > b, (0, 0) for |x| ≤ b, (1, −b) for x < −b. A state within rounding of a
//! boundary (1e-8 of max(b, 1) here) may be on either side; the `contact` output then tells
//! which side the FMU took, and the model follows it.
//!
//! The model keeps the state-machine state, the settable values, the start and stop time, the
//! time, the continuous states as last set (or renormalised), the region, the Lyapunov start and
//! the saved FMU states. For every call: the status is the model's (never fmi2Fatal), an
//! fmi2Error is logged with the function's name and an fmi2OK logs no error, a refused call
//! leaves everything that can be read bit for bit as it was, a restored FMU state gives back
//! exactly what was read when it was taken, and what is read afterwards is what the model
//! predicts: values and continuous states exactly, derivatives, event indicators, `a`,
//! `meshForce` and `lyapunov` to 1e-14 of the size of their terms.
//!
//! Times given to fmi2SetTime stay within [startTime, stopTime] and the tangent vector's norm
//! within 2^±12: outside, the FMU deviates from the rules (see the `#[ignore]`d reproducers in
//! tests/misuse_me.rs).
//!
//! A sequence is a prelude that usually brings the instance into ContinuousTimeMode and up to 32
//! random calls, event loops, integrator steps or save/change/restore replays: about 50 calls.
//! 256 sequences by default; `PROPTEST_CASES` overrides the number (proptest reads it itself):
//!
//! ```text
//! PROPTEST_CASES=20000 cargo test --release --test state_machine_me
//! ```
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers that are NULL or point to live locals of at least the announced lengths.

mod common;

use common::Fmu;
use gearpair::ffi::fmi2::*;
use proptest::prelude::*;
use std::collections::HashMap;
use std::f64::consts::{LN_2, TAU};
use std::ffi::c_char;
use std::ptr::{null, null_mut};
use std::sync::OnceLock;

// ---- the variables --------------------------------------------------------------------------------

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
    /// Fext, the only input: continuous.
    Input,
    /// An output with initial="exact" (x, v): its start value is the initial condition.
    ExactOutput,
    CalculatedOutput,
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

/// The variables as modelDescription.xml declares them.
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

/// The value references of the settable values, by name.
const XI: usize = 1;
const EPS: usize = 2;
const B: usize = 3;
const FM: usize = 4;
const FH: usize = 5;
const OMEGA: usize = 6;
const PHI: usize = 7;
const LYAPUNOV_START: usize = 9;
const FEXT: usize = 11;
const X0: usize = 12;
const V0: usize = 13;

/// Every Real, Integer and Boolean variable, as read for an observation.
const REALS: [u32; 24] = [
    1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27,
];
const INTEGERS: [u32; 3] = [8, 16, 28];
const BOOLEANS: [u32; 1] = [10];
const NX: usize = 4;
const NI: usize = 2;

// ---- the state machine ------------------------------------------------------------------------------

/// The FMI 2.0 Model Exchange states this FMU can be in (a refused call keeps the state, so the
/// standard's `error` state is never entered; a panic would be `fatal`, never expected).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
}
use State::*;

impl State {
    /// After fmi2ExitInitializationMode: the Model Exchange state exists (also when terminated).
    fn running(self) -> bool {
        matches!(self, EventMode | ContinuousTimeMode | Terminated)
    }
}

/// FMI 2.0 §3.2.3, the footnotes of the fmi2SetXXX row: before the end of initialization
/// variables with initial="exact" (parameters, x, v) and inputs; in event mode inputs and tunable
/// parameters; in continuous-time mode continuous inputs.
fn settable(kind: Kind, state: State) -> bool {
    match state {
        Instantiated | InitializationMode => {
            !matches!(kind, Kind::CalculatedOutput | Kind::CalculatedLocal)
        }
        EventMode => matches!(kind, Kind::Input | Kind::TunableParameter),
        ContinuousTimeMode => kind == Kind::Input,
        Terminated => false,
    }
}

/// The state table of FMI 2.0 Model Exchange, with the documented leniency that values may be
/// read in Instantiated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Function {
    SetReal,
    /// fmi2SetInteger, fmi2SetBoolean, fmi2SetString (not in continuous-time mode)
    SetDiscrete,
    Get,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominals,
}

fn allowed(function: Function, state: State) -> bool {
    use Function::*;
    match function {
        SetReal => !matches!(state, Terminated),
        SetDiscrete => matches!(state, Instantiated | InitializationMode | EventMode),
        Get => true,
        GetDerivatives => state.running(),
        GetEventIndicators | GetContinuousStates => state != Instantiated,
        GetNominals => state != InitializationMode,
    }
}

// ---- the equations --------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Region {
    Back,
    Separated,
    Drive,
}

const REGIONS: [Region; 3] = [Region::Back, Region::Separated, Region::Drive];

impl Region {
    fn code(self) -> i32 {
        match self {
            Region::Back => -1,
            Region::Separated => 0,
            Region::Drive => 1,
        }
    }

    /// f(x) = gain·x − offset on this branch.
    fn branch(self, b: f64) -> (f64, f64) {
        match self {
            Region::Back => (1.0, -b),
            Region::Separated => (0.0, 0.0),
            Region::Drive => (1.0, b),
        }
    }

    /// The closed interval of x of this region.
    fn interval(self, b: f64) -> (f64, f64) {
        match self {
            Region::Back => (-INF, -b),
            Region::Separated => (-b, b),
            Region::Drive => (b, INF),
        }
    }

    fn bit(self) -> u8 {
        1 << (self.code() + 1)
    }
}

/// A set of regions.
type Regions = u8;

/// How close to a boundary counts as "on it" (either side may be taken).
fn margin(b: f64) -> f64 {
    1e-8 * b.max(1.0)
}

/// The regions that x may be taken to be in: those whose closed interval is within the margin.
fn regions_near(x: f64, b: f64) -> Regions {
    let m = margin(b);
    REGIONS
        .iter()
        .filter(|r| {
            let (lo, hi) = r.interval(b);
            x >= lo - m && x <= hi + m
        })
        .fold(0, |set, r| set | r.bit())
}

fn only(regions: Regions) -> Option<Region> {
    let mut it = REGIONS.iter().filter(|r| regions & r.bit() != 0);
    match (it.next(), it.next()) {
        (Some(&r), None) => Some(r),
        _ => None,
    }
}

/// Is x in this region with a margin (Some(true)), out of it with a margin (Some(false))?
fn clearly_in(region: Region, x: f64, b: f64) -> Option<bool> {
    let (lo, hi) = region.interval(b);
    let m = margin(b);
    if x > lo + m && x < hi - m {
        Some(true)
    } else if x < lo - m || x > hi + m {
        Some(false)
    } else {
        None
    }
}

/// The tangent vector's norm is kept in [2^-8, 2^8]: is it clearly outside (Some(true)), clearly
/// inside (Some(false)), or within rounding of a limit (None)?
fn tangent_out_of_range(norm: f64) -> Option<bool> {
    let (lo, hi, rel) = (2f64.powi(-8), 2f64.powi(8), 1e-12);
    if norm < lo * (1.0 - rel) || norm > hi * (1.0 + rel) {
        Some(true)
    } else if norm > lo * (1.0 + rel) && norm < hi * (1.0 - rel) {
        Some(false)
    } else {
        None
    }
}

fn any_of(checks: &[Option<bool>]) -> Option<bool> {
    if checks.contains(&Some(true)) {
        Some(true)
    } else if checks.iter().all(|c| *c == Some(false)) {
        Some(false)
    } else {
        None
    }
}

/// The right-hand side at time t on the branch of `region`, with the size of the terms of each
/// component (for the tolerance).
fn rhs(values: &[f64; 29], t: f64, x: &[f64; 4], region: Region) -> ([f64; 4], [f64; 4]) {
    let (xi, eps, b) = (values[XI], values[EPS], values[B]);
    let (fm, fh, omega, phi, fext) = (
        values[FM],
        values[FH],
        values[OMEGA],
        values[PHI],
        values[FEXT],
    );
    let stiffness = 1.0 + eps * (omega * t).cos();
    let excitation = fh * omega * omega;
    let load = fm + fext + excitation * (omega * t + phi).sin();
    let (gain, offset) = region.branch(b);
    let dv = load - 2.0 * xi * x[1] - stiffness * (gain * x[0] - offset);
    let ddv = -2.0 * xi * x[3] - stiffness * gain * x[2];
    let size_v = fm.abs()
        + fext.abs()
        + excitation.abs()
        + (2.0 * xi * x[1]).abs()
        + stiffness * ((gain * x[0]).abs() + offset.abs());
    let size_dv = (2.0 * xi * x[3]).abs() + stiffness * (gain * x[2]).abs();
    (
        [x[1], dv, x[3], ddv],
        [x[1].abs(), size_v, x[3].abs(), size_dv],
    )
}

/// a and meshForce with the true clearance function, and the size of their terms.
fn acceleration_and_mesh_force(values: &[f64; 29], t: f64, x: f64, v: f64) -> (f64, f64, f64) {
    let (xi, eps, b) = (values[XI], values[EPS], values[B]);
    let omega = values[OMEGA];
    let stiffness = 1.0 + eps * (omega * t).cos();
    let excitation = values[FH] * omega * omega;
    let load = values[FM] + values[FEXT] + excitation * (omega * t + values[PHI]).sin();
    let f = if x > b {
        x - b
    } else if x < -b {
        x + b
    } else {
        0.0
    };
    let mesh_force = stiffness * f + 2.0 * xi * v;
    let size = values[FM].abs()
        + values[FEXT].abs()
        + excitation.abs()
        + (2.0 * xi * v).abs()
        + stiffness * (x.abs() + b);
    (load - mesh_force, mesh_force, size)
}

fn close(got: f64, want: f64, size: f64) -> bool {
    (got - want).abs() <= 1e-14 * size + 1e-300
}

/// The tangent vector of the initial condition, read once from a fresh instance: a unit vector.
fn initial_tangent() -> [f64; 2] {
    static TANGENT: OnceLock<[f64; 2]> = OnceLock::new();
    *TANGENT.get_or_init(|| {
        let fmu = Fmu::instantiate_with(&common::guid(), fmi2ModelExchange);
        let mut x = [f64::NAN; NX];
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        // SAFETY: see the file comment.
        assert_eq!(
            unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), NX) },
            0
        );
        let norm = x[2].hypot(x[3]);
        assert!((norm - 1.0).abs() < 1e-15, "initial tangent {x:?}");
        [x[2], x[3]]
    })
}

// ---- the reference model --------------------------------------------------------------------------

/// Where the Lyapunov estimate stands.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Lyapunov {
    /// Not started: the first event at or after lyapunovStart starts it (a time event).
    Waiting,
    /// Started at an event at t0, where the tangent's log-norm (with the powers of two removed
    /// so far) was ln0.
    Started { t0: f64, ln0: f64 },
    /// Started at an event that was within rounding of lyapunovStart: where is not known.
    StartedSomewhere,
    /// Started or not: not known.
    Unknown,
}

/// Does an event at t start the estimate (FMI: the time event at lyapunovStart)? None within
/// rounding of it.
fn starts_at(t: f64, start: f64) -> Option<bool> {
    if t >= start {
        Some(true)
    } else if t < start - 1e-9 * start.abs().max(1.0) {
        Some(false)
    } else {
        None
    }
}

/// What the model knows about an instance (or an FMU state taken from one).
#[derive(Clone, Debug)]
struct Model {
    state: State,
    /// Settable values by value reference (Integer and Boolean as f64); x and v are the start
    /// values (the initial condition).
    values: [f64; 29],
    start_time: f64,
    stop_time: Option<f64>,
    /// From the end of initialization: the time, the continuous states (x, v, δx, δv), the
    /// region of the branch and the Lyapunov estimate.
    time: f64,
    x: [f64; 4],
    regions: Regions,
    /// log2 of the factors removed from the tangent vector.
    exponent: i64,
    lyapunov: Lyapunov,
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
            x: [f64::NAN; 4],
            regions: 0,
            exponent: 0,
            lyapunov: Lyapunov::Waiting,
        }
    }

    fn b(&self) -> f64 {
        self.values[B]
    }

    /// Time, continuous states and possible regions as the FMU sees them now: before the end of
    /// initialization those of the start values.
    fn view(&self) -> (f64, [f64; 4], Regions) {
        if self.state.running() {
            (self.time, self.x, self.regions)
        } else {
            let [tx, tv] = initial_tangent();
            let x = [self.values[X0], self.values[V0], tx, tv];
            (self.start_time, x, regions_near(x[0], self.b()))
        }
    }

    fn log_norm(&self) -> f64 {
        self.exponent as f64 * LN_2 + self.x[2].hypot(self.x[3]).ln()
    }

    /// A time for fmi2SetTime within [startTime, stopTime] (outside, the FMU deviates).
    fn clamp_time(&self, t: f64) -> f64 {
        t.max(self.start_time).min(self.stop_time.unwrap_or(INF))
    }

    /// The Lyapunov bookkeeping of an event now: whether the estimate runs after it (None: not
    /// known), and the state for either answer (if running, if not).
    fn lyapunov_event(&self) -> (Option<bool>, Lyapunov, Lyapunov) {
        let starts = starts_at(self.time, self.values[LYAPUNOV_START]);
        let now = Lyapunov::Started {
            t0: self.time,
            ln0: self.log_norm(),
        };
        match (self.lyapunov, starts) {
            (Lyapunov::Waiting, Some(true)) => (Some(true), now, now),
            (Lyapunov::Waiting, Some(false)) => (Some(false), Lyapunov::Waiting, Lyapunov::Waiting),
            (Lyapunov::Waiting, None) => (None, now, Lyapunov::Waiting),
            (started @ (Lyapunov::Started { .. } | Lyapunov::StartedSomewhere), _) => {
                (Some(true), started, started)
            }
            (Lyapunov::Unknown, Some(true)) => (
                Some(true),
                Lyapunov::StartedSomewhere,
                Lyapunov::StartedSomewhere,
            ),
            (Lyapunov::Unknown, _) => (None, Lyapunov::StartedSomewhere, Lyapunov::Waiting),
        }
    }

    /// fmi2ExitInitializationMode: the initial condition, the region of x, the time event.
    fn start(&mut self) {
        let (t, x, regions) = self.view();
        self.state = EventMode;
        self.time = t;
        self.x = x;
        self.regions = regions;
        self.exponent = 0;
        self.lyapunov = Lyapunov::Waiting;
        let (known, running, waiting) = self.lyapunov_event();
        self.lyapunov = match known {
            Some(true) => running,
            Some(false) => waiting,
            None => Lyapunov::Unknown,
        };
    }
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
}

#[derive(Clone, Copy, Debug)]
enum TimeValue {
    /// startTime + u·(stopTime − startTime), or + u·60 without a stop time.
    Span(f64),
    /// The current time + this much (clamped to the stop time).
    Ahead(f64),
    /// lyapunovStart + k·1e-13·max(|lyapunovStart|, 1): the time event, within rounding.
    AtLyapunovStart(i8),
    NaN,
    Inf,
    NegInf,
}

#[derive(Clone, Copy, Debug)]
enum XValue {
    /// In [−3, 3).
    Typical(f64),
    /// ±b + k·1e-12·max(b, 1): on a boundary, within rounding.
    OnBoundary { upper: bool, nudge: i8 },
    /// ±b + delta: clearly on one side of a boundary.
    NearBoundary { upper: bool, delta: f64 },
}

#[derive(Clone, Copy, Debug)]
enum VValue {
    Typical(f64),
    Zero,
    Tiny(bool),
}

#[derive(Clone, Copy, Debug)]
enum Tangent {
    /// Norm 2^l, l in [−12, 12], at this angle.
    Polar { log2_norm: f64, angle: f64 },
    /// Norm exactly 2^±8, the limits of renormalisation.
    AtLimit { upper: bool },
    /// As it is.
    Keep,
}

#[derive(Clone, Copy, Debug)]
struct States {
    x: XValue,
    v: VValue,
    tangent: Tangent,
    /// A component that is NaN (0), inf (1) or −inf (2).
    bad: Option<(usize, u8)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Count {
    Exact,
    Zero,
    Less,
    More,
}

impl Count {
    fn of(self, n: usize) -> usize {
        match self {
            Count::Exact => n,
            Count::Zero => 0,
            Count::Less => n - 1,
            Count::More => n + 1,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Vector {
    ContinuousStates,
    Derivatives,
    EventIndicators,
    Nominals,
}

#[derive(Clone, Copy, Debug)]
enum Handle {
    Slot(usize),
    /// A handle that was freed earlier.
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

/// Co-Simulation functions, refused on a Model Exchange instance in every state.
#[derive(Clone, Copy, Debug)]
enum CoSimulation {
    DoStep,
    CancelStep,
    Status(i32),
    RealStatus(i32),
    IntegerStatus(i32),
    BooleanStatus(i32),
    StringStatus(i32),
    InputDerivatives,
    OutputDerivatives,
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
    EnterEventMode,
    NewDiscreteStates {
        null: bool,
    },
    EnterContinuousTimeMode,
    CompletedIntegratorStep {
        null: bool,
    },
    SetTime(TimeValue),
    SetContinuousStates {
        states: States,
        count: Count,
        null: bool,
    },
    GetVector {
        which: Vector,
        count: Count,
        null: bool,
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
    CoSimulation(CoSimulation),
    DirectionalDerivative,
}

const SLOTS: usize = 2;

// ---- strategies -------------------------------------------------------------------------------------

fn real_ref() -> impl Strategy<Value = u32> {
    prop_oneof![
        12 => prop::sample::select(vec![1u32, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13]),
        3 => prop::sample::select(vec![14u32, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27]),
        1 => prop::sample::select(vec![8u32, 10, 16, 28]),
        // No variable has these (rows appended later get value references from 29 on).
        1 => prop::sample::select(vec![0u32, 1000, 99_999, u32::MAX]),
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
    prop_oneof![6 => Just(8u32), 2 => Just(16u32), 1 => Just(28u32), 1 => Just(1u32), 1 => Just(99u32)]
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

fn time_value() -> impl Strategy<Value = TimeValue> {
    prop_oneof![
        6 => (0.0..1.0f64).prop_map(TimeValue::Span),
        6 => prop_oneof![(0.0..3.0f64), Just(0.0), Just(1e-9)].prop_map(TimeValue::Ahead),
        2 => (-2..=2i8).prop_map(TimeValue::AtLyapunovStart),
        1 => Just(TimeValue::NaN),
        1 => Just(TimeValue::Inf),
        1 => Just(TimeValue::NegInf),
    ]
}

fn states() -> impl Strategy<Value = States> {
    let x = prop_oneof![
        6 => (0.0..1.0f64).prop_map(XValue::Typical),
        2 => (any::<bool>(), -2..=2i8).prop_map(|(upper, nudge)| XValue::OnBoundary { upper, nudge }),
        2 => (any::<bool>(), prop::sample::select(vec![-1e-2, -1e-6, 1e-6, 1e-2]))
            .prop_map(|(upper, delta)| XValue::NearBoundary { upper, delta }),
    ];
    let v = prop_oneof![
        6 => (0.0..1.0f64).prop_map(VValue::Typical),
        1 => Just(VValue::Zero),
        1 => any::<bool>().prop_map(VValue::Tiny),
    ];
    let tangent = prop_oneof![
        6 => (-12.0..12.0f64, 0.0..TAU).prop_map(|(log2_norm, angle)| Tangent::Polar { log2_norm, angle }),
        1 => any::<bool>().prop_map(|upper| Tangent::AtLimit { upper }),
        3 => Just(Tangent::Keep),
    ];
    let bad = prop_oneof![
        8 => Just(None),
        1 => (0..NX, 0..3u8).prop_map(Some),
    ];
    (x, v, tangent, bad).prop_map(|(x, v, tangent, bad)| States { x, v, tangent, bad })
}

fn count() -> impl Strategy<Value = Count> {
    prop_oneof![
        12 => Just(Count::Exact),
        1 => Just(Count::Zero),
        1 => Just(Count::Less),
        1 => Just(Count::More),
    ]
}

fn co_simulation() -> impl Strategy<Value = CoSimulation> {
    prop_oneof![
        Just(CoSimulation::DoStep),
        Just(CoSimulation::CancelStep),
        (0..4i32).prop_map(CoSimulation::Status),
        (0..4i32).prop_map(CoSimulation::RealStatus),
        (0..4i32).prop_map(CoSimulation::IntegerStatus),
        (0..4i32).prop_map(CoSimulation::BooleanStatus),
        (0..4i32).prop_map(CoSimulation::StringStatus),
        Just(CoSimulation::InputDerivatives),
        Just(CoSimulation::OutputDerivatives),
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
    ];
    let integer = prop_oneof![
        8 => prop::sample::select(vec![1, 2, 50, 200, 1000]),
        3 => prop::sample::select(vec![0, -1, 100_001, i32::MIN, i32::MAX]),
    ];
    let boolean = prop::sample::select(vec![0, 1, 1, 0, 2, -1]);
    let vector = prop::sample::select(vec![
        Vector::ContinuousStates,
        Vector::Derivatives,
        Vector::EventIndicators,
        Vector::Nominals,
    ]);
    prop_oneof![
        2 => (tolerance, start, stop).prop_map(|(tolerance, start, stop)| Op::SetupExperiment {
            tolerance,
            start,
            stop
        }),
        3 => Just(Op::EnterInitializationMode),
        3 => Just(Op::ExitInitializationMode),
        6 => Just(Op::EnterEventMode),
        6 => prop::bool::weighted(0.1).prop_map(|null| Op::NewDiscreteStates { null }),
        6 => Just(Op::EnterContinuousTimeMode),
        6 => prop::bool::weighted(0.1).prop_map(|null| Op::CompletedIntegratorStep { null }),
        8 => time_value().prop_map(Op::SetTime),
        10 => (states(), count(), prop::bool::weighted(0.05))
            .prop_map(|(states, count, null)| Op::SetContinuousStates { states, count, null }),
        6 => (vector, count(), prop::bool::weighted(0.1))
            .prop_map(|(which, count, null)| Op::GetVector { which, count, null }),
        1 => Just(Op::Terminate),
        1 => Just(Op::Reset),
        8 => prop::collection::vec((real_ref(), real_value()), 0..4).prop_map(Op::SetReal),
        2 => refs(real_ref()).prop_map(Op::GetReal),
        2 => prop::collection::vec((integer_ref(), integer), 0..3).prop_map(Op::SetInteger),
        1 => refs(integer_ref()).prop_map(Op::GetInteger),
        2 => prop::collection::vec((boolean_ref(), boolean), 0..3).prop_map(Op::SetBoolean),
        1 => refs(boolean_ref()).prop_map(Op::GetBoolean),
        1 => (0..3usize).prop_map(Op::SetString),
        1 => refs(real_ref()).prop_map(Op::GetString),
        5 => (0..SLOTS).prop_map(Op::GetFMUstate),
        5 => handle().prop_map(Op::SetFMUstate),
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
        2 => co_simulation().prop_map(Op::CoSimulation),
        1 => Just(Op::DirectionalDerivative),
    ]
}

/// The event loop: enter event mode, update the discrete states (once or twice), back to
/// continuous time.
fn event_loop() -> impl Strategy<Value = Vec<Op>> {
    any::<bool>().prop_map(|twice| {
        let mut ops = vec![Op::EnterEventMode, Op::NewDiscreteStates { null: false }];
        if twice {
            ops.push(Op::NewDiscreteStates { null: false });
        }
        ops.push(Op::EnterContinuousTimeMode);
        ops
    })
}

/// An integrator step as an importer makes it: time, states, completed step, derivatives.
fn integrator_step() -> impl Strategy<Value = Vec<Op>> {
    (prop_oneof![(0.0..2.0f64), Just(1e-9)], states()).prop_map(|(h, mut states)| {
        states.bad = None;
        vec![
            Op::SetTime(TimeValue::Ahead(h)),
            Op::SetContinuousStates {
                states,
                count: Count::Exact,
                null: false,
            },
            Op::CompletedIntegratorStep { null: false },
            Op::GetVector {
                which: Vector::Derivatives,
                count: Count::Exact,
                null: false,
            },
            Op::GetVector {
                which: Vector::EventIndicators,
                count: Count::Exact,
                null: false,
            },
        ]
    })
}

/// An event at which the importer changes inputs and tunable parameters (b moves the
/// boundaries, lyapunovStart the time event) before the discrete states are updated.
fn event_with_changes() -> impl Strategy<Value = Vec<Op>> {
    let change = (
        prop::sample::select(vec![1u32, 2, 3, 4, 5, 9, 11]),
        prop_oneof![
            8 => (0.0..1.0f64).prop_map(RealValue::Typical),
            1 => Just(RealValue::Min),
            1 => Just(RealValue::NegZero),
        ],
    );
    prop::collection::vec(change, 1..4).prop_map(|changes| {
        vec![
            Op::EnterEventMode,
            Op::SetReal(changes),
            Op::NewDiscreteStates { null: false },
            Op::EnterContinuousTimeMode,
        ]
    })
}

/// Save, change, restore: the restored state must read exactly as when it was saved.
fn replay() -> impl Strategy<Value = Vec<Op>> {
    (0..SLOTS, prop::collection::vec(op(), 1..4)).prop_map(|(slot, changes)| {
        let mut ops = vec![Op::GetFMUstate(slot)];
        ops.extend(changes);
        ops.push(Op::SetFMUstate(Handle::Slot(slot)));
        ops
    })
}

/// Most sequences start by bringing the instance into initialization, event or continuous-time
/// mode, so that the random calls that follow are spread over all states.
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
        0..5,
    )
    .prop_map(Op::SetReal);
    prop_oneof![
        1 => Just(vec![]),
        1 => (setup.clone(), sets.clone()).prop_map(|(setup, sets)| vec![
            setup,
            Op::EnterInitializationMode,
            sets,
        ]),
        1 => (setup.clone(), sets.clone()).prop_map(|(setup, sets)| vec![
            setup,
            Op::EnterInitializationMode,
            sets,
            Op::ExitInitializationMode,
        ]),
        4 => (setup, sets).prop_map(|(setup, sets)| vec![
            setup,
            Op::EnterInitializationMode,
            sets,
            Op::ExitInitializationMode,
            Op::NewDiscreteStates { null: false },
            Op::EnterContinuousTimeMode,
        ]),
    ]
}

fn sequence() -> impl Strategy<Value = Vec<Op>> {
    let chunk = prop_oneof![
        14 => op().prop_map(|op| vec![op]),
        3 => event_loop(),
        2 => event_with_changes(),
        4 => integrator_step(),
        2 => replay(),
    ];
    (prelude(), prop::collection::vec(chunk, 1..=32)).prop_map(|(mut ops, chunks)| {
        ops.extend(chunks.into_iter().flatten());
        ops
    })
}

// ---- running a sequence ---------------------------------------------------------------------------

/// Everything that can be read in the model's state: the variables, and the continuous states,
/// event indicators, derivatives and nominals where the state table allows.
#[derive(Clone, Debug, PartialEq)]
struct Observation {
    reals: [f64; 24],
    integers: [i32; 3],
    boolean: i32,
    x: Option<[f64; NX]>,
    z: Option<[f64; NI]>,
    dx: Option<[f64; NX]>,
    nominal: Option<[f64; NX]>,
}

impl Observation {
    fn real(&self, vr: u32) -> f64 {
        let i = REALS.iter().position(|&r| r == vr).expect("a Real");
        self.reals[i]
    }

    /// As bits, for exact comparisons (-0.0 is not 0.0, NaN is NaN).
    fn bits(&self) -> Vec<u64> {
        let mut bits: Vec<u64> = self.reals.iter().map(|v| v.to_bits()).collect();
        bits.extend(self.integers.iter().map(|&i| i as u64));
        bits.push(self.boolean as u64);
        let vectors = [
            self.x.map(|v| v.to_vec()),
            self.z.map(|v| v.to_vec()),
            self.dx.map(|v| v.to_vec()),
            self.nominal.map(|v| v.to_vec()),
        ];
        for vector in vectors {
            match vector {
                Some(values) => bits.extend(values.iter().map(|v| v.to_bits())),
                None => bits.push(u64::MAX),
            }
        }
        bits
    }
}

fn observe(fmu: &Fmu, state: State, context: &str) -> Observation {
    let c = fmu.c;
    let mut o = Observation {
        reals: [f64::NAN; 24],
        integers: [i32::MIN; 3],
        boolean: i32::MIN,
        x: None,
        z: None,
        dx: None,
        nominal: None,
    };
    // SAFETY: see the file comment.
    unsafe {
        let statuses = [
            fmi2GetReal(c, REALS.as_ptr(), REALS.len(), o.reals.as_mut_ptr()),
            fmi2GetInteger(
                c,
                INTEGERS.as_ptr(),
                INTEGERS.len(),
                o.integers.as_mut_ptr(),
            ),
            fmi2GetBoolean(c, BOOLEANS.as_ptr(), 1, &mut o.boolean),
        ];
        assert_eq!(statuses, [0; 3], "{context}: reading the values");
        if allowed(Function::GetContinuousStates, state) {
            let mut x = [f64::NAN; NX];
            assert_eq!(
                fmi2GetContinuousStates(c, x.as_mut_ptr(), NX),
                0,
                "{context}"
            );
            o.x = Some(x);
        }
        if allowed(Function::GetEventIndicators, state) {
            let mut z = [f64::NAN; NI];
            assert_eq!(
                fmi2GetEventIndicators(c, z.as_mut_ptr(), NI),
                0,
                "{context}"
            );
            o.z = Some(z);
        }
        if allowed(Function::GetDerivatives, state) {
            let mut dx = [f64::NAN; NX];
            assert_eq!(
                fmi2GetDerivatives(c, dx.as_mut_ptr(), NX),
                0,
                "{context}: {}",
                fmu.last_error_any()
            );
            o.dx = Some(dx);
        }
        if allowed(Function::GetNominals, state) {
            let mut nominal = [f64::NAN; NX];
            assert_eq!(
                fmi2GetNominalsOfContinuousStates(c, nominal.as_mut_ptr(), NX),
                0,
                "{context}"
            );
            o.nominal = Some(nominal);
        }
    }
    o
}

/// The model's answer to one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Expect {
    Ok,
    /// fmi2Error, with a message containing this (if given).
    Error(Option<&'static str>),
}

/// fmi2Error naming the fault if exactly one of these is present, fmi2Error if several (which one
/// is reported first is the FMU's choice), fmi2OK if none.
fn one_fault(faults: &[(bool, &'static str)]) -> Expect {
    let present: Vec<&'static str> = faults
        .iter()
        .filter(|(fault, _)| *fault)
        .map(|(_, phrase)| *phrase)
        .collect();
    match present.as_slice() {
        [] => Expect::Ok,
        [phrase] => Expect::Error(Some(phrase)),
        _ => Expect::Error(None),
    }
}

fn ok_if(condition: bool) -> Expect {
    if condition {
        Expect::Ok
    } else {
        Expect::Error(None)
    }
}

const OTHER_INTERFACE: &str =
    "a Co-Simulation function, but this instance was instantiated for the other interface";

/// What an FMU state holds for the model, with what was read when it was taken.
#[derive(Clone, Debug)]
struct Saved {
    model: Model,
    observed: Observation,
}

/// A serialized state, and what it restores (None: it must be refused, being of another
/// interface).
#[derive(Clone)]
struct Blob {
    bytes: Vec<c_char>,
    saved: Option<Saved>,
}

enum Outcome {
    /// fmi2Error: nothing may have changed.
    Refused,
    /// fmi2OK of a call that changes nothing that can be read.
    Unchanged,
    /// fmi2OK of a call that restores what was read then.
    Restored(Box<Observation>),
    /// fmi2OK of a call that may change values (checked against the model afterwards).
    Changed,
}

struct Runner {
    fmu: Fmu,
    model: Model,
    /// The master's fmi2FMUstate variables.
    slots: [fmi2FMUstate; SLOTS],
    /// Live FMU states by handle value.
    live: HashMap<usize, Saved>,
    stale: Vec<fmi2FMUstate>,
    blobs: Vec<Blob>,
    /// Other instances, for foreign FMU states and blobs.
    _others: Vec<Fmu>,
    foreign: fmi2FMUstate,
    fresh: Observation,
    context: String,
}

impl Runner {
    /// A runner without foreign states.
    fn bare() -> Runner {
        let fmu = Fmu::instantiate_with(&common::guid(), fmi2ModelExchange);
        assert!(!fmu.c.is_null());
        let fresh = observe(&fmu, Instantiated, "fresh");
        Runner {
            fmu,
            model: Model::fresh(),
            slots: [null_mut(); SLOTS],
            live: HashMap::new(),
            stale: Vec::new(),
            blobs: Vec::new(),
            _others: Vec::new(),
            foreign: null_mut(),
            fresh,
            context: String::new(),
        }
    }

    fn new() -> Runner {
        let mut runner = Runner::bare();
        // A Model Exchange state of another instance, in continuous-time mode (checked by a run
        // of its own): its blob restores that state here too.
        let mut other = Runner::bare();
        other.run(&[
            Op::SetupExperiment {
                tolerance: None,
                start: 0.0,
                stop: StopTime::Undefined,
            },
            Op::EnterInitializationMode,
            Op::SetReal(vec![
                (12, RealValue::Typical(0.9)),
                (3, RealValue::Typical(0.2)),
            ]),
            Op::ExitInitializationMode,
            Op::NewDiscreteStates { null: false },
            Op::EnterContinuousTimeMode,
            Op::SetTime(TimeValue::Ahead(0.7)),
        ]);
        let mut foreign = null_mut();
        // SAFETY: see the file comment.
        assert_eq!(unsafe { fmi2GetFMUstate(other.fmu.c, &mut foreign) }, 0);
        runner.blobs.push(Blob {
            bytes: other.fmu.serialized_state(),
            saved: Some(Saved {
                model: other.model.clone(),
                observed: observe(&other.fmu, other.model.state, "other"),
            }),
        });
        // A Co-Simulation state after a step: of the other interface.
        let cs = Fmu::stepping(&[]);
        assert_eq!(cs.step(0.0, 1.5), 0);
        runner.blobs.push(Blob {
            bytes: cs.serialized_state(),
            saved: None,
        });
        runner.foreign = foreign;
        runner._others = vec![other.fmu, cs];
        runner
    }

    fn c(&self) -> fmi2Component {
        self.fmu.c
    }

    /// Make one C call and check its status and what it logged.
    fn call(&self, function: &str, expect: Expect, f: impl FnOnce() -> fmi2Status) -> fmi2Status {
        let logged = self.fmu.log_len();
        let status = f();
        let new: Vec<_> = self.fmu.log.lock().unwrap()[logged..].to_vec();
        assert_ne!(
            status, 4,
            "{}: {function} returned fmi2Fatal (a panic in the FMU): {new:?}",
            self.context
        );
        match (expect, status) {
            (Expect::Ok, 0) | (Expect::Error(_), 3) => {}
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
            if let Expect::Error(Some(phrase)) = expect {
                assert!(
                    new.iter().any(|(_, _, m)| m.contains(phrase)),
                    "{}: {function} was refused for another reason than \"{phrase}\": {new:?}",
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

    fn observe(&self) -> Observation {
        observe(&self.fmu, self.model.state, &self.context)
    }

    fn saved_now(&self) -> Saved {
        Saved {
            model: self.model.clone(),
            observed: self.observe(),
        }
    }

    fn run(&mut self, ops: &[Op]) {
        for (i, op) in ops.iter().enumerate() {
            self.context = format!("call {i} {op:?} in {:?}", self.model.state);
            let before = self.observe();
            let outcome = self.apply(op);
            let after = self.observe();
            match outcome {
                Outcome::Refused => assert_eq!(
                    after.bits(),
                    before.bits(),
                    "{}: a refused call changed what can be read:\n{before:?}\n{after:?}",
                    self.context
                ),
                Outcome::Unchanged => assert_eq!(
                    after.bits(),
                    before.bits(),
                    "{}: {before:?}\n{after:?}",
                    self.context
                ),
                Outcome::Restored(expected) => assert_eq!(
                    after.bits(),
                    expected.bits(),
                    "{}: the restored state reads otherwise:\n{expected:?}\n{after:?}",
                    self.context
                ),
                Outcome::Changed => {}
            }
            self.check(&after);
        }
    }

    /// What was read agrees with the model; the region is learnt from `contact` where the model
    /// allows either side of a boundary.
    fn check(&mut self, o: &Observation) {
        let context = self.context.clone();
        let m = &self.model;
        for vr in [1u32, 2, 3, 4, 5, 6, 7, 9, 11] {
            assert_eq!(
                o.real(vr).to_bits(),
                m.values[vr as usize].to_bits(),
                "{context}: {} reads {}, the model has {}",
                var(vr).unwrap().name,
                o.real(vr),
                m.values[vr as usize]
            );
        }
        assert_eq!(
            o.integers[0] as f64, m.values[8],
            "{context}: stepsPerPeriod"
        );
        assert_eq!(o.boolean as f64, m.values[10], "{context}: locateContacts");
        // No Co-Simulation step: the state-transition matrix of none.
        assert_eq!(
            [24, 25, 26, 27].map(|vr| o.real(vr)),
            [1.0, 0.0, 0.0, 1.0],
            "{context}: stm"
        );
        assert_eq!(o.integers[2], 0, "{context}: stmExponent");

        let (t, x, regions) = m.view();
        for (vr, value) in [(12, x[0]), (13, x[1]), (20, x[2]), (21, x[3])] {
            assert_eq!(
                o.real(vr).to_bits(),
                value.to_bits(),
                "{context}: {} reads {}, the model has {value}",
                var(vr).unwrap().name,
                o.real(vr)
            );
        }
        if let Some(states) = o.x {
            assert_eq!(
                states.map(f64::to_bits),
                x.map(f64::to_bits),
                "{context}: continuous states {states:?}, the model has {x:?}"
            );
        }
        // The region: the contact output names the branch in use.
        let contact = o.integers[1];
        let region = REGIONS
            .iter()
            .copied()
            .find(|r| r.code() == contact)
            .unwrap_or_else(|| panic!("{context}: contact = {contact}"));
        assert!(
            regions & region.bit() != 0,
            "{context}: contact {contact} at x = {}, b = {}; the model allows {regions:#05b}",
            x[0],
            m.b()
        );
        if m.state.running() {
            self.model.regions = region.bit();
        }
        let m = &self.model;

        // The right-hand side, on that branch.
        let (dx, size) = rhs(&m.values, t, &x, region);
        assert_eq!(
            o.real(18).to_bits(),
            x[1].to_bits(),
            "{context}: der(x) = v"
        );
        assert_eq!(
            o.real(22).to_bits(),
            x[3].to_bits(),
            "{context}: der(tangentX)"
        );
        for (vr, i) in [(19, 1), (23, 3)] {
            assert!(
                close(o.real(vr), dx[i], size[i]),
                "{context}: {} = {}, the model has {} at t = {t}, x = {x:?}, {region:?}",
                var(vr).unwrap().name,
                o.real(vr),
                dx[i]
            );
        }
        if let Some(derivatives) = o.dx {
            for i in 0..NX {
                assert!(
                    close(derivatives[i], dx[i], size[i]),
                    "{context}: derivative {i} = {}, the model has {} at t = {t}, x = {x:?}, \
                     {region:?}",
                    derivatives[i],
                    dx[i]
                );
            }
            assert_eq!(derivatives[0].to_bits(), x[1].to_bits(), "{context}");
            assert_eq!(derivatives[2].to_bits(), x[3].to_bits(), "{context}");
            assert_eq!(
                [derivatives[1], derivatives[3]].map(f64::to_bits),
                [o.real(19), o.real(23)].map(f64::to_bits),
                "{context}: fmi2GetDerivatives and der(v), der(tangentV)"
            );
        }
        if let Some(z) = o.z {
            let b = m.b();
            let size = x[0].abs() + b;
            assert!(
                close(z[0], x[0] - b, size) && close(z[1], x[0] + b, size),
                "{context}: event indicators {z:?} at x = {}, b = {b}",
                x[0]
            );
        }
        if let Some(nominal) = o.nominal {
            assert!(
                nominal.iter().all(|v| v.is_finite() && *v > 0.0),
                "{context}: nominals {nominal:?}"
            );
        }
        let (a, mesh_force, size) = acceleration_and_mesh_force(&m.values, t, x[0], x[1]);
        assert!(
            close(o.real(14), a, size) && close(o.real(15), mesh_force, size),
            "{context}: a = {}, meshForce = {}, the model has {a}, {mesh_force}",
            o.real(14),
            o.real(15)
        );
        // The Lyapunov estimate: 0 until it starts, then the growth of the tangent's log-norm.
        let lyapunov = o.real(17);
        let expected = if !m.state.running() {
            Some((0.0, 0.0))
        } else {
            match m.lyapunov {
                Lyapunov::Waiting => Some((0.0, 0.0)),
                Lyapunov::Started { t0, ln0 } if t > t0 => {
                    let terms = (m.exponent as f64 * LN_2).abs()
                        + x[2].hypot(x[3]).ln().abs()
                        + ln0.abs()
                        + 1.0;
                    let value = (m.log_norm() - ln0) / (t - t0);
                    Some((value, 1e-13 * terms / (t - t0) + 1e-13 * value.abs()))
                }
                Lyapunov::Started { .. } => Some((0.0, 0.0)),
                Lyapunov::StartedSomewhere | Lyapunov::Unknown => None,
            }
        };
        match expected {
            Some((value, tolerance)) => assert!(
                (lyapunov - value).abs() <= tolerance,
                "{context}: lyapunov = {lyapunov}, the model has {value} ({:?})",
                m.lyapunov
            ),
            None => assert!(lyapunov.is_finite(), "{context}: lyapunov = {lyapunov}"),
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
                };
                let valid = start.is_finite()
                    && tolerance.is_none_or(|t| t > 0.0)
                    && stop_value.is_none_or(|s| s >= *start);
                let expect = ok_if(state == Instantiated && valid);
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
                    self.model.stop_time = stop_value;
                }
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
                self.refuse_or(status, Outcome::Changed)
            }
            Op::ExitInitializationMode => {
                // Every value was checked when it was set, and all stay finite with them.
                let status = self.call(
                    "fmi2ExitInitializationMode",
                    ok_if(state == InitializationMode),
                    || fmi2ExitInitializationMode(c),
                );
                if status == 0 {
                    self.model.start();
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::EnterEventMode => {
                let expect = ok_if(matches!(state, EventMode | ContinuousTimeMode));
                let status = self.call("fmi2EnterEventMode", expect, || fmi2EnterEventMode(c));
                if status == 0 {
                    self.model.state = EventMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::NewDiscreteStates { null } => self.new_discrete_states(*null),
            Op::EnterContinuousTimeMode => {
                let status = self.call(
                    "fmi2EnterContinuousTimeMode",
                    ok_if(state == EventMode),
                    || fmi2EnterContinuousTimeMode(c),
                );
                if status == 0 {
                    self.model.state = ContinuousTimeMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::CompletedIntegratorStep { null } => {
                let expect = ok_if(state == ContinuousTimeMode && !null);
                let (mut enter, mut terminate) = (-1, -1);
                let pointers = if *null {
                    (null_mut(), &mut terminate as *mut fmi2Boolean)
                } else {
                    (&mut enter as *mut fmi2Boolean, &mut terminate as *mut _)
                };
                let status = self.call("fmi2CompletedIntegratorStep", expect, || unsafe {
                    fmi2CompletedIntegratorStep(c, 1, pointers.0, pointers.1)
                });
                if status == 0 {
                    let m = &self.model;
                    let region = only(m.regions).expect("the region is known in continuous time");
                    let norm = m.x[2].hypot(m.x[3]);
                    let needed = any_of(&[
                        clearly_in(region, m.x[0], m.b()).map(|inside| !inside),
                        tangent_out_of_range(norm),
                    ]);
                    assert_eq!(terminate, 0, "{}: terminateSimulation", self.context);
                    assert!(
                        enter == 0 || enter == 1,
                        "{}: enterEventMode = {enter}",
                        self.context
                    );
                    if let Some(needed) = needed {
                        assert_eq!(
                            enter,
                            needed as i32,
                            "{}: enterEventMode at x = {:?}, {region:?}, b = {}",
                            self.context,
                            m.x,
                            m.b()
                        );
                    }
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::SetTime(value) => {
                let m = &self.model;
                let t = match *value {
                    TimeValue::Span(u) => {
                        let span = m.stop_time.map_or(60.0, |stop| stop - m.start_time);
                        m.clamp_time(m.start_time + u * span)
                    }
                    TimeValue::Ahead(h) => m.clamp_time(m.time + h),
                    TimeValue::AtLyapunovStart(k) => {
                        let start = m.values[LYAPUNOV_START];
                        m.clamp_time(start + k as f64 * 1e-13 * start.abs().max(1.0))
                    }
                    TimeValue::NaN => f64::NAN,
                    TimeValue::Inf => INF,
                    TimeValue::NegInf => -INF,
                };
                let expect = if !matches!(state, EventMode | ContinuousTimeMode) {
                    Expect::Error(Some("not allowed in state"))
                } else if !t.is_finite() {
                    Expect::Error(Some("time must be finite"))
                } else {
                    Expect::Ok
                };
                let status = self.call("fmi2SetTime", expect, || fmi2SetTime(c, t));
                if status == 0 {
                    self.model.time = t;
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::SetContinuousStates {
                states,
                count,
                null: is_null,
            } => {
                let x = self.states(states);
                let n = count.of(NX);
                // x and v have declared limits (near a backlash at its maximum, x leaves them).
                let limit = |above: bool| {
                    x[..2].iter().zip([12, 13]).any(|(&value, vr)| {
                        let var = var(vr).expect("x and v");
                        value.is_finite()
                            && if above {
                                value > var.max
                            } else {
                                value < var.min
                            }
                    })
                };
                let expect = one_fault(&[
                    (state != ContinuousTimeMode, "not allowed in state"),
                    (*is_null && n > 0, "x is NULL"),
                    (n != NX, "values announced, this model has 4"),
                    (states.bad.is_some() && !*is_null, "must be finite"),
                    (limit(true) && !*is_null && n == NX, "is above its maximum"),
                    (limit(false) && !*is_null && n == NX, "is below its minimum"),
                ]);
                let mut array = [0.0; NX + 1];
                array[..NX].copy_from_slice(&x);
                let pointer = if *is_null { null() } else { array.as_ptr() };
                let status = self.call("fmi2SetContinuousStates", expect, || unsafe {
                    fmi2SetContinuousStates(c, pointer, n)
                });
                if status == 0 {
                    self.model.x = x;
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::GetVector { which, count, null } => self.get_vector(*which, *count, *null),
            Op::Terminate => {
                let expect = ok_if(matches!(state, EventMode | ContinuousTimeMode));
                let status = self.call("fmi2Terminate", expect, || fmi2Terminate(c));
                if status == 0 {
                    self.model.state = Terminated;
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::Reset => {
                self.call("fmi2Reset", Expect::Ok, || fmi2Reset(c));
                self.model = Model::fresh();
                Outcome::Restored(Box::new(self.fresh.clone()))
            }
            Op::SetReal(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<f64> = list.iter().map(|(vr, v)| v.for_var(*vr)).collect();
                let next = self.set_values(Function::SetReal, Ty::Real, &refs, &values);
                let status = self.call("fmi2SetReal", ok_if(next.is_some()), || unsafe {
                    fmi2SetReal(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetInteger(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<i32> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Function::SetDiscrete, Ty::Integer, &refs, &as_real);
                let status = self.call("fmi2SetInteger", ok_if(next.is_some()), || unsafe {
                    fmi2SetInteger(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetBoolean(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<i32> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Function::SetDiscrete, Ty::Boolean, &refs, &as_real);
                let status = self.call("fmi2SetBoolean", ok_if(next.is_some()), || unsafe {
                    fmi2SetBoolean(c, refs.as_ptr(), refs.len(), values.as_ptr())
                });
                self.commit(status, next)
            }
            Op::SetString(n) => {
                // No String variables: only an empty list is fine.
                let refs = vec![1u32; *n];
                let strings = vec![c"text".as_ptr(); *n];
                let expect = ok_if(allowed(Function::SetDiscrete, state) && *n == 0);
                let status = self.call("fmi2SetString", expect, || unsafe {
                    fmi2SetString(c, refs.as_ptr(), refs.len(), strings.as_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetReal(refs) => {
                let expect = get_expect(state, Ty::Real, refs);
                let mut out = vec![0.0; refs.len()];
                let status = self.call("fmi2GetReal", expect, || unsafe {
                    fmi2GetReal(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetInteger(refs) => {
                let expect = get_expect(state, Ty::Integer, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi2GetInteger", expect, || unsafe {
                    fmi2GetInteger(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetBoolean(refs) => {
                let expect = get_expect(state, Ty::Boolean, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi2GetBoolean", expect, || unsafe {
                    fmi2GetBoolean(c, refs.as_ptr(), refs.len(), out.as_mut_ptr())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetString(refs) => {
                let expect = ok_if(allowed(Function::Get, state) && refs.is_empty());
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
                    assert_eq!(handle, existing, "{}: reused", self.context);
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
                        Outcome::Restored(Box::new(saved.observed))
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
                        "{}: a refused free changed it",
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
                let mut bytes = vec![0 as c_char; length];
                let expect = ok_if(known.is_some() && !short_buffer);
                let status = self.call("fmi2SerializeFMUstate", expect, || unsafe {
                    fmi2SerializeFMUstate(c, value, bytes.as_mut_ptr(), bytes.len())
                });
                if let (0, Some(saved)) = (status, known) {
                    self.blobs.push(Blob {
                        bytes,
                        saved: Some(saved),
                    });
                }
                Outcome::Unchanged
            }
            Op::DeSerialize { blob, damage, slot } => {
                let Blob { bytes, saved } = self.blobs[blob % self.blobs.len()].clone();
                let bytes = damaged(&bytes, *damage);
                let existing = self.slots[*slot];
                let mut handle = existing;
                let expect = match (damage, &saved) {
                    (Damage::None, Some(_)) => Expect::Ok,
                    (Damage::None, None) => Expect::Error(Some("of the other interface")),
                    _ => Expect::Error(None),
                };
                let status = self.call("fmi2DeSerializeFMUstate", expect, || unsafe {
                    fmi2DeSerializeFMUstate(c, bytes.as_ptr(), bytes.len(), &mut handle)
                });
                if status == 0 {
                    assert!(!handle.is_null(), "{}", self.context);
                    if self.live.contains_key(&(existing as usize)) {
                        assert_eq!(handle, existing, "{}: reused", self.context);
                    } else {
                        assert!(
                            !self.live.contains_key(&(handle as usize)),
                            "{}",
                            self.context
                        );
                    }
                    self.slots[*slot] = handle;
                    self.live.insert(handle as usize, saved.expect("accepted"));
                    Outcome::Unchanged
                } else {
                    assert_eq!(
                        handle, existing,
                        "{}: a refused call changed it",
                        self.context
                    );
                    Outcome::Refused
                }
            }
            Op::CoSimulation(which) => {
                let expect = Expect::Error(Some(OTHER_INTERFACE));
                let status = match *which {
                    CoSimulation::DoStep => self.call("fmi2DoStep", expect, || {
                        fmi2DoStep(c, self.model.time, 0.1, 1)
                    }),
                    CoSimulation::CancelStep => {
                        self.call("fmi2CancelStep", expect, || fmi2CancelStep(c))
                    }
                    CoSimulation::Status(kind) => {
                        self.call("fmi2GetStatus", expect, || fmi2GetStatus(c, kind, &mut 0))
                    }
                    CoSimulation::RealStatus(kind) => {
                        self.call("fmi2GetRealStatus", expect, || unsafe {
                            fmi2GetRealStatus(c, kind, &mut 0.0)
                        })
                    }
                    CoSimulation::IntegerStatus(kind) => {
                        self.call("fmi2GetIntegerStatus", expect, || {
                            fmi2GetIntegerStatus(c, kind, &mut 0)
                        })
                    }
                    CoSimulation::BooleanStatus(kind) => {
                        self.call("fmi2GetBooleanStatus", expect, || unsafe {
                            fmi2GetBooleanStatus(c, kind, &mut 0)
                        })
                    }
                    CoSimulation::StringStatus(kind) => {
                        self.call("fmi2GetStringStatus", expect, || {
                            fmi2GetStringStatus(c, kind, &mut null())
                        })
                    }
                    CoSimulation::InputDerivatives => {
                        self.call("fmi2SetRealInputDerivatives", expect, || {
                            fmi2SetRealInputDerivatives(c, &11, 1, &1, &1.0)
                        })
                    }
                    CoSimulation::OutputDerivatives => {
                        self.call("fmi2GetRealOutputDerivatives", expect, || {
                            fmi2GetRealOutputDerivatives(c, &12, 1, &1, &mut 0.0)
                        })
                    }
                };
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::DirectionalDerivative => {
                let expect = Expect::Error(Some("providesDirectionalDerivative"));
                let (unknown, known, dv, mut out) = ([12u32], [1u32], [1.0], [0.0]);
                let status = self.call("fmi2GetDirectionalDerivative", expect, || {
                    fmi2GetDirectionalDerivative(
                        c,
                        unknown.as_ptr(),
                        1,
                        known.as_ptr(),
                        1,
                        dv.as_ptr(),
                        out.as_mut_ptr(),
                    )
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
        }
    }

    /// fmi2NewDiscreteStates: one pass (never another iteration); the region of x is taken, the
    /// tangent vector renormalised by a power of two if its norm left [2^-8, 2^8], the Lyapunov
    /// estimate started at lyapunovStart (announced as the next time event until then).
    fn new_discrete_states(&mut self, null: bool) -> Outcome {
        let c = self.c();
        let expect = ok_if(self.model.state == EventMode && !null);
        let mut info = fmi2EventInfo {
            newDiscreteStatesNeeded: -1,
            terminateSimulation: -1,
            nominalsOfContinuousStatesChanged: -1,
            valuesOfContinuousStatesChanged: -1,
            nextEventTimeDefined: -1,
            nextEventTime: f64::NAN,
        };
        let pointer = if null {
            null_mut()
        } else {
            &mut info as *mut fmi2EventInfo
        };
        let status = self.call("fmi2NewDiscreteStates", expect, || unsafe {
            fmi2NewDiscreteStates(c, pointer)
        });
        if status != 0 {
            return Outcome::Refused;
        }
        let context = self.context.clone();
        assert_eq!(
            (
                info.newDiscreteStatesNeeded,
                info.terminateSimulation,
                info.nominalsOfContinuousStatesChanged
            ),
            (0, 0, 0),
            "{context}: {info:?}"
        );
        // Renormalisation of the tangent vector.
        let old = self.model.x;
        let norm = old[2].hypot(old[3]);
        let changed = info.valuesOfContinuousStatesChanged;
        assert!(changed == 0 || changed == 1, "{context}: {info:?}");
        if let Some(expected) = tangent_out_of_range(norm) {
            assert_eq!(
                changed, expected as i32,
                "{context}: valuesOfContinuousStatesChanged with |tangent| = {norm}"
            );
        }
        if changed == 1 {
            let mut new = [f64::NAN; NX];
            // SAFETY: see the file comment.
            assert_eq!(
                unsafe { fmi2GetContinuousStates(c, new.as_mut_ptr(), NX) },
                0
            );
            assert_eq!(
                [new[0], new[1]].map(f64::to_bits),
                [old[0], old[1]].map(f64::to_bits),
                "{context}: x and v are not changed by an event"
            );
            let k0 = norm.log2().floor() as i64;
            let k = (k0 - 1..=k0 + 1)
                .find(|&k| {
                    let factor = 2f64.powi(-k as i32);
                    (old[2] * factor).to_bits() == new[2].to_bits()
                        && (old[3] * factor).to_bits() == new[3].to_bits()
                })
                .unwrap_or_else(|| {
                    panic!("{context}: tangent {old:?} became {new:?}: not a power of two")
                });
            assert_eq!(
                tangent_out_of_range(new[2].hypot(new[3])),
                Some(false),
                "{context}: renormalised to {new:?}"
            );
            self.model.x = new;
            self.model.exponent += k;
        }
        // The region of x (either side on a boundary: the contact output tells later).
        self.model.regions = regions_near(self.model.x[0], self.model.b());
        // The time event at lyapunovStart.
        let (known, running, waiting) = self.model.lyapunov_event();
        let defined = info.nextEventTimeDefined;
        assert!(defined == 0 || defined == 1, "{context}: {info:?}");
        if let Some(known) = known {
            assert_eq!(
                defined, !known as i32,
                "{context}: nextEventTimeDefined at t = {} with lyapunovStart = {} ({:?})",
                self.model.time, self.model.values[LYAPUNOV_START], self.model.lyapunov
            );
        }
        if defined == 1 {
            assert_eq!(
                info.nextEventTime.to_bits(),
                self.model.values[LYAPUNOV_START].to_bits(),
                "{context}: the next time event is lyapunovStart"
            );
            self.model.lyapunov = waiting;
        } else {
            self.model.lyapunov = running;
        }
        Outcome::Changed
    }

    fn get_vector(&mut self, which: Vector, count: Count, null: bool) -> Outcome {
        let c = self.c();
        let state = self.model.state;
        let (function, name, n, allowed_here) = match which {
            Vector::ContinuousStates => (
                "fmi2GetContinuousStates",
                "x is NULL",
                NX,
                allowed(Function::GetContinuousStates, state),
            ),
            Vector::Derivatives => (
                "fmi2GetDerivatives",
                "derivatives is NULL",
                NX,
                allowed(Function::GetDerivatives, state),
            ),
            Vector::EventIndicators => (
                "fmi2GetEventIndicators",
                "eventIndicators is NULL",
                NI,
                allowed(Function::GetEventIndicators, state),
            ),
            Vector::Nominals => (
                "fmi2GetNominalsOfContinuousStates",
                "x_nominal is NULL",
                NX,
                allowed(Function::GetNominals, state),
            ),
        };
        let count = count.of(n);
        let expect = one_fault(&[
            (null && count > 0, name),
            (!allowed_here, "not allowed in state"),
            (count != n, "values announced"),
        ]);
        let mut out = [f64::NAN; NX + 1];
        let pointer = if null { null_mut() } else { out.as_mut_ptr() };
        let status = self.call(function, expect, || unsafe {
            match which {
                Vector::ContinuousStates => fmi2GetContinuousStates(c, pointer, count),
                Vector::Derivatives => fmi2GetDerivatives(c, pointer, count),
                Vector::EventIndicators => fmi2GetEventIndicators(c, pointer, count),
                Vector::Nominals => fmi2GetNominalsOfContinuousStates(c, pointer, count),
            }
        });
        if status == 0 {
            let o = self.observe();
            let expected = match which {
                Vector::ContinuousStates => o.x.map(|v| v.to_vec()),
                Vector::Derivatives => o.dx.map(|v| v.to_vec()),
                Vector::EventIndicators => o.z.map(|v| v.to_vec()),
                Vector::Nominals => o.nominal.map(|v| v.to_vec()),
            };
            assert_eq!(
                expected.map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
                Some(out[..n].iter().map(|x| x.to_bits()).collect()),
                "{}: read twice",
                self.context
            );
        }
        self.refuse_or(status, Outcome::Unchanged)
    }

    /// The continuous states of an fmi2SetContinuousStates call.
    fn states(&self, s: &States) -> [f64; NX] {
        let m = &self.model;
        let b = m.b();
        let x = match s.x {
            XValue::Typical(u) => -3.0 + 6.0 * u,
            XValue::OnBoundary { upper, nudge } => {
                let base = if upper { b } else { -b };
                base + nudge as f64 * 1e-12 * b.max(1.0)
            }
            XValue::NearBoundary { upper, delta } => {
                let base = if upper { b } else { -b };
                base + delta * b.max(1.0)
            }
        };
        let v = match s.v {
            VValue::Typical(u) => -3.0 + 6.0 * u,
            VValue::Zero => 0.0,
            VValue::Tiny(positive) => {
                if positive {
                    1e-12
                } else {
                    -1e-12
                }
            }
        };
        let tangent = match s.tangent {
            Tangent::Polar { log2_norm, angle } => {
                let norm = log2_norm.exp2();
                [norm * angle.cos(), norm * angle.sin()]
            }
            Tangent::AtLimit { upper } => [if upper { 256.0 } else { 1.0 / 256.0 }, 0.0],
            Tangent::Keep if m.state.running() => [m.x[2], m.x[3]],
            Tangent::Keep => initial_tangent(),
        };
        let mut states = [x, v, tangent[0], tangent[1]];
        if let Some((i, kind)) = s.bad {
            states[i] = [f64::NAN, INF, -INF][kind as usize];
        }
        states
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

    /// The model's values after an fmi2SetXXX, or None when it must be refused.
    fn set_values(
        &self,
        function: Function,
        ty: Ty,
        refs: &[u32],
        values: &[f64],
    ) -> Option<[f64; 29]> {
        let state = self.model.state;
        if !allowed(function, state) {
            return None;
        }
        let mut next = self.model.values;
        for (&vr, &value) in refs.iter().zip(values) {
            let v = var(vr).filter(|v| v.ty == ty)?;
            if !settable(v.kind, state) {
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

    fn commit(&mut self, status: fmi2Status, next: Option<[f64; 29]>) -> Outcome {
        match (status, next) {
            (0, Some(values)) => {
                self.model.values = values;
                Outcome::Changed
            }
            _ => Outcome::Refused,
        }
    }
}

/// fmi2GetXXX is allowed in every state (Instantiated by the documented leniency); every value
/// reference must be one of a variable of that type.
fn get_expect(state: State, ty: Ty, refs: &[u32]) -> Expect {
    ok_if(
        allowed(Function::Get, state) && refs.iter().all(|&vr| var(vr).is_some_and(|v| v.ty == ty)),
    )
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
            bytes[8] = 3; // another format version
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

#[test]
fn random_model_exchange_call_sequences_follow_the_fmi2_state_machine() {
    common::property(
        "state_machine_me",
        config(),
        sequence(),
        |ops| ops.len(),
        |ops| Runner::new().run(&ops),
    );
}

// ---- plain tests --------------------------------------------------------------------------------

#[test]
fn the_reference_table_is_the_model_description() {
    use gearpair::core::variables::{Causality, Initial, Start, VarType, Variability};
    use gearpair::models::gear_pair::VARIABLES;
    // Rows are only appended: those after the 28 here are not used by these tests.
    assert!(VARIABLES.len() >= VARS.len());
    for (mine, theirs) in VARS.iter().zip(VARIABLES) {
        let kind = match (theirs.causality, theirs.variability, theirs.initial) {
            (Causality::Parameter, Variability::Fixed, _) => Kind::FixedParameter,
            (Causality::Parameter, Variability::Tunable, _) => Kind::TunableParameter,
            (Causality::Input, Variability::Continuous, _) => Kind::Input,
            (Causality::Output, _, Some(Initial::Exact)) => Kind::ExactOutput,
            (Causality::Output, _, _) => Kind::CalculatedOutput,
            (Causality::Local, _, _) => Kind::CalculatedLocal,
            other => panic!("unexpected combination {other:?}"),
        };
        #[allow(unreachable_patterns)] // types of other FMI versions
        let ty = match theirs.start.var_type() {
            VarType::Real => Ty::Real,
            VarType::Integer => Ty::Integer,
            VarType::Boolean => Ty::Boolean,
            _ => panic!("{}: a type GearPair does not have in FMI 2.0", theirs.name),
        };
        #[allow(unreachable_patterns)]
        let start = match theirs.start {
            Start::Real(x) => x,
            Start::Integer(i) => i as f64,
            Start::Boolean(b) => b as i32 as f64,
            Start::None(_) => f64::NAN,
            _ => panic!("{}: a start value GearPair does not have", theirs.name),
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

/// The event loop by hand, through the reference model: a crossing of x = b from the separated
/// region into drive-side contact, a renormalisation, the time event at lyapunovStart, and an
/// FMU state restored across all of it.
#[test]
fn an_event_loop_by_hand() {
    let tangent = |log2_norm, angle| Tangent::Polar { log2_norm, angle };
    let at = |x, tangent| Op::SetContinuousStates {
        states: States {
            x,
            v: VValue::Typical(0.6),
            tangent,
            bad: None,
        },
        count: Count::Exact,
        null: false,
    };
    let ops = vec![
        Op::SetupExperiment {
            tolerance: None,
            start: 0.0,
            stop: StopTime::After(100.0),
        },
        Op::EnterInitializationMode,
        // lyapunovStart = 40, b = 0.4
        Op::SetReal(vec![
            (9, RealValue::Typical(5.0 / 6.0)),
            (3, RealValue::Typical(0.2)),
        ]),
        Op::ExitInitializationMode,
        Op::NewDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        Op::GetFMUstate(0),
        Op::SetTime(TimeValue::Ahead(1.0)),
        at(
            XValue::NearBoundary {
                upper: true,
                delta: -1e-2,
            },
            Tangent::Keep,
        ),
        Op::CompletedIntegratorStep { null: false },
        Op::SetTime(TimeValue::Ahead(0.5)),
        at(
            XValue::NearBoundary {
                upper: true,
                delta: 1e-2,
            },
            tangent(-10.0, 1.0),
        ),
        // Inconsistent region and a tangent vector too short: an event is asked for.
        Op::CompletedIntegratorStep { null: false },
        Op::EnterEventMode,
        Op::NewDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        Op::SetTime(TimeValue::AtLyapunovStart(0)),
        at(
            XValue::OnBoundary {
                upper: true,
                nudge: 1,
            },
            Tangent::Keep,
        ),
        Op::CompletedIntegratorStep { null: false },
        Op::EnterEventMode,
        Op::NewDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        Op::SetTime(TimeValue::Ahead(2.0)),
        Op::GetVector {
            which: Vector::Derivatives,
            count: Count::Exact,
            null: false,
        },
        Op::GetReal(vec![17]),
        Op::SetFMUstate(Handle::Slot(0)),
        Op::Terminate,
        Op::GetVector {
            which: Vector::ContinuousStates,
            count: Count::Exact,
            null: false,
        },
    ];
    let mut runner = Runner::new();
    runner.run(&ops);
}
