//! Random FMI 3.0 call sequences through the exported C functions, for GearPair in Model
//! Exchange and in Co-Simulation (each sequence with its own eventModeUsed and
//! earlyReturnAllowed), checked call by call against a reference model written here,
//! independently of the library's state table and equations:
//!
//! * the FMI 3.0.2 state machine (§2.3 common states, §3.2 Model Exchange, §4.2 Co-Simulation)
//!   as the Reference FMUs' `fmi3Functions.c` masks implement it, with the leniencies the FMU
//!   documents (values may be read in every state; a refused call returns fmi3Error, changes
//!   nothing and keeps the state). The deviations tests/misuse_fmi3.rs found are fixed, and the
//!   model follows the standard there too: fmi3EnterEventMode only from Continuous-Time or Step
//!   Mode; fmi3EvaluateDiscreteStates refused (providesEvaluateDiscreteStates is not declared);
//!   fmi3GetNumberOf* in Model Exchange only; fmi3SetTime not before the last event (or the end
//!   of initialization, or the time restored by fmi3SetFMUState) nor before the second-last
//!   completed integrator step; noSetFMUStatePriorToCurrentPoint checked as a Boolean; an Event
//!   Mode state refused by a Co-Simulation instance without event mode; a restored state keeping
//!   the Poincaré capacity of its own values; a bad value of a state refused even when a later
//!   value in the same call replaces it;
//! * the variables of the model description, with FMI 3.0's settability per state (the
//!   structural parameter poincareCapacity only in Instantiated and Configuration Mode, where
//!   nothing else may be set; `time`, value reference 0, never; in Model Exchange the continuous
//!   states x, v, tangentX, tangentV in Event and Continuous-Time Mode, checked as
//!   fmi3SetContinuousStates checks them), limits, types and Boolean bytes;
//! * Model Exchange: GearPair's equations (eq. 17 and the tangent equation, with the branch of f
//!   fixed at the last event), the renormalisation of the tangent vector, the Lyapunov time
//!   event, as in tests/state_machine_me.rs (copied from there, adapted to FMI 3.0);
//! * Co-Simulation: a second instance of the same library through FMI 2.0 (well tested by
//!   tests/state_machine.rs), driven with the same calls (setup, values, steps, FMU states),
//!   whose values the FMI 3.0 instance must reproduce bit for bit. After early returns (which
//!   the FMI 2.0 instance does not make: it gets the step the FMI 3.0 instance was first asked
//!   for, once that one has reached its end) they must agree to 1e-9: the early returns split
//!   sub-steps where the step without them splits them too, at the located crossings, and the
//!   results differ in the last bits at most (see
//!   `early_returns_change_results_in_the_last_bits_at_most`); another continuation after an
//!   early return ends the comparison until the next initialization. Further: early returns
//!   only with earlyReturnAllowed, at a contact change (the state on a boundary of the
//!   clearance, to the time's resolution), with eventHandlingNeeded exactly with
//!   eventModeUsed; without an early return no contact changed inside the step; steps end at
//!   currentCommunicationPoint + communicationStepSize; the Poincaré record of the last step
//!   (the mesh-period ends it passed, at most poincareCapacity); RK4 stability of the values
//!   (refused at fmi3ExitInitializationMode or at the set), computed here from the
//!   amplification factor of RK4; the stop time.
//!
//! After every call: the status is the model's (never fmi3Fatal); an fmi3Error is logged with
//! the function's name; an fmi3OK logs no error; a refused call leaves everything that can be
//! read bit for bit as it was; a restored FMU state (fmi3SetFMUState, also of deserialized
//! states) reads exactly as when it was taken (but the state-transition matrix and the Poincaré
//! record of the last step, which a restore clears); and what is read agrees with the model.
//!
//! 256 sequences per interface by default; `PROPTEST_CASES` overrides the number:
//!
//! ```text
//! PROPTEST_CASES=10000 cargo test --release --test state_machine_fmi3
//! ```
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers that are NULL or point to live locals of at least the announced lengths.

mod common;

use gearpair::ffi::fmi2;
use gearpair::ffi::fmi3::*;
use proptest::prelude::*;
use std::collections::HashMap;
use std::f64::consts::{LN_2, TAU};
use std::ffi::{c_int, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::{Mutex, OnceLock};

const OK: fmi3Status = 0;
const ERROR: fmi3Status = 3;
const FATAL: fmi3Status = 4;

// ---- an FMI 3.0 instance --------------------------------------------------------------------------

type Log = Mutex<Vec<(fmi3Status, String, String)>>;

unsafe extern "C" fn record(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    let text = |p: fmi3String| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings that live during the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    // SAFETY: env is the &Log given at instantiation; it outlives the instance.
    let log = unsafe { &*(env as *const Log) };
    log.lock()
        .unwrap()
        .push((status, text(category), text(message)));
}

/// How the instance was instantiated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Interface {
    Me,
    Cs {
        event_mode_used: bool,
        early_return_allowed: bool,
    },
}

impl Interface {
    fn is_me(self) -> bool {
        self == Interface::Me
    }
}

struct Fmu3 {
    c: fmi3Instance,
    log: Box<Log>,
}

impl Fmu3 {
    fn new(interface: Interface) -> Fmu3 {
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as *mut c_void;
        let token = CString::new(gearpair::served::fmi3_tokens()[0].clone()).unwrap();
        // SAFETY: see the file comment.
        let c = unsafe {
            match interface {
                Interface::Me => fmi3InstantiateModelExchange(
                    c"state machine".as_ptr(),
                    token.as_ptr(),
                    null(),
                    0,
                    0,
                    env,
                    Some(record),
                ),
                Interface::Cs {
                    event_mode_used,
                    early_return_allowed,
                } => fmi3InstantiateCoSimulation(
                    c"state machine".as_ptr(),
                    token.as_ptr(),
                    null(),
                    0,
                    0,
                    event_mode_used as u8,
                    early_return_allowed as u8,
                    null(),
                    0,
                    env,
                    Some(record),
                    None,
                ),
            }
        };
        assert!(!c.is_null(), "instantiated {interface:?}");
        Fmu3 { c, log }
    }

    fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    fn last_message(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last().map(|(_, _, m)| m.clone()).unwrap_or_default()
    }

    fn f64(&self, vr: u32) -> f64 {
        let mut value = f64::NAN;
        // SAFETY: see the file comment.
        let status = unsafe { fmi3GetFloat64(self.c, &vr, 1, &mut value, 1) };
        assert_eq!(status, OK, "{}", self.last_message());
        value
    }

    fn serialized(&self, state: fmi3FMUState) -> Vec<u8> {
        let mut size = 0;
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3SerializedFMUStateSize(self.c, state, &mut size), OK);
            let mut blob = vec![0u8; size];
            assert_eq!(
                fmi3SerializeFMUState(self.c, state, blob.as_mut_ptr(), size),
                OK
            );
            blob
        }
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        fmi3FreeInstance(self.c);
    }
}

// ---- the variables --------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    Float64,
    Int32,
    Boolean,
    UInt64,
}

/// causality × variability × initial, as far as the state machine cares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Independent,
    FixedParameter,
    TunableParameter,
    StructuralParameter,
    /// Fext: continuous.
    Input,
    /// x, v (initial = "exact"): their start values are the initial condition.
    ExactOutput,
    CalculatedOutput,
    CalculatedLocal,
}

impl Kind {
    fn calculated(self) -> bool {
        matches!(self, Kind::CalculatedOutput | Kind::CalculatedLocal)
    }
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
    /// An array of poincareCapacity elements.
    array: bool,
}

const INF: f64 = f64::INFINITY;
const NAN: f64 = f64::NAN;
/// Value references 0 (`time`) to 36.
const NV: usize = 37;

macro_rules! v {
    ($vr:literal, $name:literal, $ty:ident, $kind:ident, $min:expr, $max:expr, $start:expr) => {
        Var {
            vr: $vr,
            name: $name,
            ty: Ty::$ty,
            kind: Kind::$kind,
            min: $min,
            max: $max,
            start: $start,
            array: false,
        }
    };
    ($vr:literal, $name:literal, array) => {
        Var {
            vr: $vr,
            name: $name,
            ty: Ty::Float64,
            kind: Kind::CalculatedOutput,
            min: -INF,
            max: INF,
            start: NAN,
            array: true,
        }
    };
}

/// The variables as modelDescription/fmi3/GearPair.xml declares them.
#[rustfmt::skip]
const VARS: [Var; NV] = [
    v!(0, "time", Float64, Independent, -INF, INF, NAN),
    v!(1, "xi", Float64, TunableParameter, 0.0, 1e6, 0.05),
    v!(2, "eps", Float64, TunableParameter, 0.0, 0.999, 0.1),
    v!(3, "b", Float64, TunableParameter, 0.0, 1e6, 0.5),
    v!(4, "Fm", Float64, TunableParameter, -1e6, 1e6, 0.1),
    v!(5, "Fh", Float64, TunableParameter, -1e6, 1e6, 0.3),
    v!(6, "omega", Float64, FixedParameter, 1e-6, 1e6, 1.0),
    v!(7, "phi", Float64, FixedParameter, -1e6, 1e6, 0.0),
    v!(8, "stepsPerPeriod", Int32, FixedParameter, 1.0, 100_000.0, 200.0),
    v!(9, "lyapunovStart", Float64, TunableParameter, -INF, INF, 0.0),
    v!(10, "locateContacts", Boolean, FixedParameter, 0.0, 1.0, 1.0),
    v!(11, "Fext", Float64, Input, -1e6, 1e6, 0.0),
    v!(12, "x", Float64, ExactOutput, -1e6, 1e6, 0.0),
    v!(13, "v", Float64, ExactOutput, -1e6, 1e6, 0.0),
    v!(14, "a", Float64, CalculatedOutput, -INF, INF, NAN),
    v!(15, "meshForce", Float64, CalculatedOutput, -INF, INF, NAN),
    v!(16, "contact", Int32, CalculatedOutput, -1.0, 1.0, NAN),
    v!(17, "lyapunov", Float64, CalculatedOutput, -INF, INF, NAN),
    v!(18, "der(x)", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(19, "der(v)", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(20, "tangentX", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(21, "tangentV", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(22, "der(tangentX)", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(23, "der(tangentV)", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(24, "stmXX", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(25, "stmXV", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(26, "stmVX", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(27, "stmVV", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(28, "stmExponent", Int32, CalculatedLocal, -INF, INF, NAN),
    v!(29, "gapDrive", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(30, "gapBack", Float64, CalculatedLocal, -INF, INF, NAN),
    v!(31, "poincareCapacity", UInt64, StructuralParameter, 1.0, 1e6, 1000.0),
    v!(32, "poincareCount", Int32, CalculatedOutput, -INF, INF, NAN),
    v!(33, "poincareTime", array),
    v!(34, "poincareX", array),
    v!(35, "poincareV", array),
    v!(36, "poincareLyapunovSum", array),
];

fn var(vr: u32) -> Option<&'static Var> {
    VARS.get(vr as usize)
}

const XI: usize = 1;
const EPS: usize = 2;
const B: usize = 3;
const FM: usize = 4;
const FH: usize = 5;
const OMEGA: usize = 6;
const PHI: usize = 7;
const STEPS: usize = 8;
const LYAPUNOV_START: usize = 9;
const LOCATE: usize = 10;
const FEXT: usize = 11;
const X0: usize = 12;
const V0: usize = 13;
const CAPACITY: usize = 31;

/// The scalar Float64 variables, `time` first.
const REALS: [u32; 27] = [
    0, 1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 29,
    30,
];
const INTEGERS: [u32; 4] = [8, 16, 28, 32];
const ARRAYS: [u32; 4] = [33, 34, 35, 36];
/// What the FMI 2.0 instance has of them.
const FMI2_REALS: [u32; 24] = [
    1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27,
];
const FMI2_INTEGERS: [u32; 3] = [8, 16, 28];
const NX: usize = 4;
const NI: usize = 2;

// ---- the state machine ------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    /// Model Exchange only.
    ContinuousTimeMode,
    /// Co-Simulation only.
    StepMode,
    Terminated,
}
use State::*;

impl State {
    /// After fmi3ExitInitializationMode: the interface runs (also when terminated).
    fn running(self) -> bool {
        matches!(self, EventMode | ContinuousTimeMode | StepMode | Terminated)
    }

    fn name(self) -> &'static str {
        match self {
            Instantiated => "Instantiated",
            ConfigurationMode => "ConfigurationMode",
            InitializationMode => "InitializationMode",
            EventMode => "EventMode",
            ContinuousTimeMode => "ContinuousTimeMode",
            StepMode => "StepMode",
            Terminated => "Terminated",
        }
    }
}

/// FMI 3.0.2 §2.3.3–§2.3.6, §3.2.1, §4.2.1: which variables fmi3Set{VariableType} may set (but
/// Model Exchange's continuous states: see `me_state`).
fn settable(kind: Kind, state: State) -> bool {
    match state {
        // initial = exact (parameters, structural parameters, x, v) and inputs.
        Instantiated => !kind.calculated() && kind != Kind::Independent,
        ConfigurationMode => kind == Kind::StructuralParameter,
        InitializationMode => matches!(
            kind,
            Kind::FixedParameter | Kind::TunableParameter | Kind::Input | Kind::ExactOutput
        ),
        EventMode | StepMode => matches!(kind, Kind::Input | Kind::TunableParameter),
        ContinuousTimeMode => kind == Kind::Input,
        Terminated => false,
    }
}

/// The index among Model Exchange's continuous states (x, v, tangentX, tangentV) of a value
/// reference: FMI 3.0.2 §2.3.5 and §3.2.1 allow fmi3SetFloat64 of them in Event and
/// Continuous-Time Mode (reinit is not declared, so false).
fn me_state(vr: u32) -> Option<usize> {
    [12, 13, 20, 21].iter().position(|&s| s == vr)
}

/// The message for a variable other than a structural parameter set in Configuration Mode.
const CONFIGURATION_RULE: &str = "only structural parameters may be set in ConfigurationMode";
/// fmi3SetTime before the last event or the second-last completed integrator step.
const TIME_HISTORY: &str = "the last event or the second-last completed integrator step";

/// The functions whose state rules the model needs in several places.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Function {
    /// fmi3SetFloat64 (MASK_fmi3SetFloat64, but not in Terminated, where the standard allows no
    /// fmi3Set).
    SetFloat64,
    /// fmi3SetInt32, fmi3SetBoolean, fmi3SetUInt64 (MASK_fmi3SetInt8).
    SetOther,
    /// The Model Exchange vectors (MASK_fmi3GetContinuousStateDerivatives).
    Vectors,
}

fn allowed(function: Function, interface: Interface, state: State) -> bool {
    match function {
        Function::SetFloat64 => state != Terminated,
        Function::SetOther => !matches!(state, ContinuousTimeMode | Terminated),
        Function::Vectors => {
            interface.is_me()
                && matches!(
                    state,
                    InitializationMode | EventMode | ContinuousTimeMode | Terminated
                )
        }
    }
}

// ---- the equations (Model Exchange; as tests/state_machine_me.rs) --------------------------------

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

    /// The region x is in with the true clearance function (contact output).
    fn of(x: f64, b: f64) -> Region {
        if x > b {
            Region::Drive
        } else if x < -b {
            Region::Back
        } else {
            Region::Separated
        }
    }
}

type Regions = u8;

fn margin(b: f64) -> f64 {
    1e-8 * b.max(1.0)
}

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

/// The tangent vector's norm is kept in [2^-8, 2^8]: clearly outside (Some(true)), clearly
/// inside (Some(false)), within rounding of a limit (None).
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

/// The right-hand side at time t on the branch of `region`, with the size of each component's
/// terms (for the tolerance).
fn rhs(values: &[f64; NV], t: f64, x: &[f64; 4], region: Region) -> ([f64; 4], [f64; 4]) {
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
fn acceleration_and_mesh_force(values: &[f64; NV], t: f64, x: f64, v: f64) -> (f64, f64, f64) {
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

/// The tangent vector of the initial condition, read once from a fresh instance.
fn initial_tangent() -> [f64; 2] {
    static TANGENT: OnceLock<[f64; 2]> = OnceLock::new();
    *TANGENT.get_or_init(|| {
        let fmu = Fmu3::new(Interface::Me);
        let mut x = [f64::NAN; NX];
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3EnterInitializationMode(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3GetContinuousStates(fmu.c, x.as_mut_ptr(), NX), OK);
        }
        let norm = x[2].hypot(x[3]);
        assert!((norm - 1.0).abs() < 1e-15, "initial tangent {x:?}");
        [x[2], x[3]]
    })
}

/// Is classical RK4 with step h stable for x'' + c·x' + k·x = 0, for every stiffness the
/// motion can have (separated, and 1 + eps·cos ωt in contact)? From the amplification factor
/// R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 at z = h·λ for both eigenvalues λ.
fn rk4_stable(values: &[f64; NV]) -> bool {
    let (xi, eps, omega, steps) = (values[XI], values[EPS], values[OMEGA], values[STEPS]);
    let h = TAU / (omega * steps);
    let c = 2.0 * xi;
    [0.0, 1.0 - eps, 1.0, 1.0 + eps].iter().all(|&k| {
        let discriminant = c * c - 4.0 * k;
        let roots = if discriminant >= 0.0 {
            let s = discriminant.sqrt();
            [((-c + s) / 2.0, 0.0), ((-c - s) / 2.0, 0.0)]
        } else {
            let s = (-discriminant).sqrt();
            [(-c / 2.0, s / 2.0), (-c / 2.0, -s / 2.0)]
        };
        roots.iter().all(|&(re, im)| {
            let z = (h * re, h * im);
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let z2 = mul(z, z);
            let z3 = mul(z2, z);
            let z4 = mul(z3, z);
            let r = (
                1.0 + z.0 + z2.0 / 2.0 + z3.0 / 6.0 + z4.0 / 24.0,
                z.1 + z2.1 / 2.0 + z3.1 / 6.0 + z4.1 / 24.0,
            );
            r.0.hypot(r.1) <= 1.0 + 1e-9
        })
    })
}

// ---- the reference model --------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Lyapunov {
    Waiting,
    Started { t0: f64, ln0: f64 },
    StartedSomewhere,
    Unknown,
}

fn starts_at(t: f64, start: f64) -> Option<bool> {
    if t >= start {
        Some(true)
    } else if t < start - 1e-9 * start.abs().max(1.0) {
        Some(false)
    } else {
        None
    }
}

/// What the model knows of the FMI 2.0 instance that mirrors a Co-Simulation run.
#[derive(Clone, Copy, Debug)]
struct Mirror {
    /// It received every change the FMI 3.0 instance did, at the same time.
    synced: bool,
    /// Its time.
    time: f64,
    /// Its last step (start, end).
    last: Option<(f64, f64)>,
    /// The step the FMI 3.0 instance was asked for at the mirror's time, while that one has
    /// returned early and not yet reached an end: (communication point, step size).
    pending: Option<(f64, f64)>,
    /// Must the FMI 3.0 instance's values equal the mirror's bit for bit (else, after early
    /// returns, to 1e-9)?
    exact: bool,
}

const NEW_MIRROR: Mirror = Mirror {
    synced: true,
    time: 0.0,
    last: None,
    pending: None,
    exact: true,
};

#[derive(Clone, Debug)]
struct Model {
    interface: Interface,
    state: State,
    /// Settable values by value reference (Int32, Boolean, UInt64 as f64); x and v are the
    /// start values.
    values: [f64; NV],
    start_time: f64,
    stop_time: Option<f64>,
    /// From the end of initialization: the time.
    time: f64,
    // ---- Model Exchange
    x: [f64; 4],
    regions: Regions,
    exponent: i64,
    lyapunov: Lyapunov,
    // ---- Co-Simulation
    /// The last step (start, end) since initialization or a restore.
    last_step: Option<(f64, f64)>,
    /// The largest distance of an accepted communication point from the instance time (within
    /// the FMU's tolerance): the FMU may later end a step that much off point + step size
    /// (FMI 3.0.2 §4.2.1 allows lastSuccessfulTime to deviate).
    time_slack: f64,
    mirror: Mirror,
    // ---- fmi3SetTime's limit (Model Exchange)
    /// The time at the last fmi3EnterEventMode, the end of initialization or the restore, and
    /// at the second-last fmi3CompletedIntegratorStep since: fmi3SetTime may not go before it.
    earliest: f64,
    /// The time at the last fmi3CompletedIntegratorStep since then.
    last_completed: Option<f64>,
}

impl Model {
    /// At an event (fmi3EnterEventMode, the end of initialization, a restored state): time may
    /// not go back before now, and the integrator steps count afresh.
    fn events_from_now(&mut self) {
        self.earliest = self.time;
        self.last_completed = None;
    }

    fn fresh(interface: Interface) -> Model {
        let mut values = [f64::NAN; NV];
        for v in &VARS {
            values[v.vr as usize] = v.start;
        }
        Model {
            interface,
            state: Instantiated,
            values,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            x: [f64::NAN; 4],
            regions: 0,
            exponent: 0,
            lyapunov: Lyapunov::Waiting,
            last_step: None,
            time_slack: 0.0,
            mirror: NEW_MIRROR,
            earliest: f64::NEG_INFINITY,
            last_completed: None,
        }
    }

    fn b(&self) -> f64 {
        self.values[B]
    }

    /// The sub-step of Co-Simulation.
    fn sub_step(&self) -> f64 {
        TAU / (self.values[OMEGA] * self.values[STEPS])
    }

    fn period(&self) -> f64 {
        TAU / self.values[OMEGA]
    }

    /// Time, continuous states and possible regions as the FMU sees them (Model Exchange, and
    /// both interfaces before the end of initialization: those of the start values).
    fn view(&self) -> (f64, [f64; 4], Regions) {
        if self.state.running() && self.interface.is_me() {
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

    /// fmi3ExitInitializationMode.
    fn start(&mut self) {
        let (t, x, regions) = self.view();
        self.time = t;
        self.events_from_now();
        match self.interface {
            Interface::Me => {
                self.state = EventMode;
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
            Interface::Cs {
                event_mode_used, ..
            } => {
                self.state = if event_mode_used { EventMode } else { StepMode };
                self.last_step = None;
                if self.mirror.synced {
                    self.mirror = Mirror {
                        time: t,
                        ..NEW_MIRROR
                    };
                }
            }
        }
    }
}

// ---- the calls ------------------------------------------------------------------------------------

/// A value for fmi3SetFloat64: one of the variable's moderate values, or a bad one.
#[derive(Clone, Copy, Debug)]
enum RealValue {
    Pick(usize),
    BelowMin,
    AboveMax,
    NegZero,
    NaN,
    Inf,
    NegInf,
}

/// Values with a margin to every limit the model checks (RK4 stability: see `rk4_stable`).
fn moderate(vr: u32) -> &'static [f64] {
    match vr {
        1 => &[0.0, 0.05, 0.3, 2.0, 50.0],
        2 => &[0.0, 0.1, 0.5, 0.9],
        3 => &[0.0, 0.2, 0.5, 1.0],
        4 => &[0.0, 0.1, -0.5, 2.0],
        5 => &[0.0, 0.3, -1.0, 2.5],
        6 => &[0.5, 1.0, 2.0],
        7 => &[0.0, 1.0, -2.5],
        9 => &[0.0, 5.0, 30.0, -10.0],
        11 => &[0.0, 0.4, -1.5],
        12 => &[0.0, 0.7, -0.3, 1.5, 0.5],
        13 => &[0.0, -0.2, 0.8],
        _ => &[0.5, -1.0],
    }
}

impl RealValue {
    fn for_var(self, vr: u32) -> f64 {
        let (min, max) = var(vr).map_or((-INF, INF), |v| (v.min, v.max));
        match self {
            RealValue::Pick(i) => {
                let choices = moderate(vr);
                choices[i % choices.len()]
            }
            RealValue::BelowMin if min.is_finite() => min.next_down(),
            RealValue::AboveMax if max.is_finite() => max.next_up(),
            // The tangent vector (settable in Model Exchange): huge, but with derivatives that
            // stay finite for every damping the sequences use.
            RealValue::BelowMin if me_state(vr).is_some() => -1e300,
            RealValue::AboveMax if me_state(vr).is_some() => 1e300,
            RealValue::BelowMin => -f64::MAX,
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
    After(f64),
    Before,
    NaN,
}

/// fmi3SetTime's argument.
#[derive(Clone, Copy, Debug)]
enum TimeValue {
    Span(f64),
    Ahead(f64),
    AtLyapunovStart(i8),
    BeforeStart,
    NaN,
    Inf,
    NegInf,
}

#[derive(Clone, Copy, Debug)]
enum XValue {
    Typical(f64),
    OnBoundary { upper: bool, nudge: i8 },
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
    Polar { log2_norm: f64, angle: f64 },
    AtLimit { upper: bool },
    Zero,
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
            Count::Less => n.saturating_sub(1),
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
    Stale(usize),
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

/// fmi3DoStep's currentCommunicationPoint.
#[derive(Clone, Copy, Debug)]
enum Point {
    Current,
    /// Within the FMU's tolerance of the current time.
    Within,
    Off(f64),
    NaN,
}

/// fmi3DoStep's communicationStepSize.
#[derive(Clone, Copy, Debug)]
enum Size {
    SubSteps(u32),
    /// To the grid point this many sub-steps after the next one.
    ToGrid(u32),
    Periods(f64),
    /// Shorter than the time's rounding: a no-op.
    Tiny,
    PastStop,
    Bad(f64),
}

/// Optional functions this FMU does not provide, and the other interface's functions.
#[derive(Clone, Copy, Debug)]
enum Refused {
    DirectionalDerivative,
    AdjointDerivative,
    Clock,
    Interval,
    Shift,
    VariableDependencies,
    OutputDerivatives,
    ActivateModelPartition,
    Binary,
    Float32,
    String,
}

#[derive(Clone, Debug)]
enum Op {
    EnterConfigurationMode,
    ExitConfigurationMode,
    EnterInitializationMode {
        tolerance: Option<f64>,
        start: f64,
        stop: StopTime,
    },
    ExitInitializationMode,
    EnterEventMode,
    UpdateDiscreteStates {
        null: bool,
    },
    EvaluateDiscreteStates,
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
    GetNumbers,
    /// fmi3CompletedIntegratorStep (or fmi3DoStep) with noSetFMUStatePriorToCurrentPoint a byte
    /// other than 0 and 1.
    NonBoolean {
        completed_step: bool,
        byte: u8,
    },
    EnterStepMode,
    DoStep {
        point: Point,
        size: Size,
    },
    /// As an importer does: fmi3DoStep, and after each early return (through Event Mode if
    /// `events`) fmi3DoStep to the end again.
    StepTo {
        size: Size,
        events: bool,
    },
    Terminate,
    Reset,
    SetFloat64 {
        list: Vec<(u32, RealValue)>,
        extra_value: bool,
    },
    SetInt32(Vec<(u32, i32)>),
    SetBoolean(Vec<(u32, u8)>),
    SetUInt64(Vec<(u32, u64)>),
    GetFloat64 {
        refs: Vec<u32>,
        extra: i8,
    },
    GetInt32(Vec<u32>),
    GetBoolean(Vec<u32>),
    GetUInt64(Vec<u32>),
    GetFMUState(usize),
    SetFMUState(Handle),
    FreeFMUState(Handle),
    SerializedSize(Handle),
    Serialize {
        slot: usize,
        short_buffer: bool,
    },
    Deserialize {
        blob: usize,
        damage: Damage,
        slot: usize,
    },
    Refused(Refused),
}

const SLOTS: usize = 2;

// ---- strategies -------------------------------------------------------------------------------------

fn real_ref() -> impl Strategy<Value = u32> {
    prop_oneof![
        14 => prop::sample::select(vec![1u32, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13]),
        3 => prop::sample::select(vec![14u32, 15, 17, 18, 20, 21, 24, 29, 33]),
        1 => prop::sample::select(vec![8u32, 10, 31]),
        1 => prop::sample::select(vec![0u32, 1000, u32::MAX]),
    ]
}

fn real_value() -> impl Strategy<Value = RealValue> {
    prop_oneof![
        16 => (0..8usize).prop_map(RealValue::Pick),
        1 => Just(RealValue::BelowMin),
        1 => Just(RealValue::AboveMax),
        1 => Just(RealValue::NegZero),
        1 => Just(RealValue::NaN),
        1 => Just(RealValue::Inf),
        1 => Just(RealValue::NegInf),
    ]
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
        1 => Just(Tangent::Zero),
        3 => Just(Tangent::Keep),
    ];
    let bad = prop_oneof![
        10 => Just(None),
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

fn time_value() -> impl Strategy<Value = TimeValue> {
    prop_oneof![
        6 => (0.0..1.0f64).prop_map(TimeValue::Span),
        6 => prop_oneof![(0.0..3.0f64), Just(0.0), Just(1e-9)].prop_map(TimeValue::Ahead),
        2 => (-2..=2i8).prop_map(TimeValue::AtLyapunovStart),
        1 => Just(TimeValue::BeforeStart),
        1 => Just(TimeValue::NaN),
        1 => Just(TimeValue::Inf),
        1 => Just(TimeValue::NegInf),
    ]
}

fn size() -> impl Strategy<Value = Size> {
    prop_oneof![
        4 => prop::sample::select(vec![1u32, 3, 17]).prop_map(Size::SubSteps),
        6 => prop::sample::select(vec![0u32, 4, 60]).prop_map(Size::ToGrid),
        5 => prop::sample::select(vec![0.37, 1.0, 2.5]).prop_map(Size::Periods),
        1 => Just(Size::Tiny),
        1 => Just(Size::PastStop),
        1 => prop::sample::select(vec![f64::NAN, 0.0, -0.0, -1.0, INF]).prop_map(Size::Bad),
    ]
}

fn point() -> impl Strategy<Value = Point> {
    prop_oneof![
        16 => Just(Point::Current),
        1 => Just(Point::Within),
        1 => prop::sample::select(vec![1.0, -1.0]).prop_map(Point::Off),
        1 => Just(Point::NaN),
    ]
}

fn refused() -> impl Strategy<Value = Refused> {
    prop::sample::select(vec![
        Refused::DirectionalDerivative,
        Refused::AdjointDerivative,
        Refused::Clock,
        Refused::Interval,
        Refused::Shift,
        Refused::VariableDependencies,
        Refused::OutputDerivatives,
        Refused::ActivateModelPartition,
        Refused::Binary,
        Refused::Float32,
        Refused::String,
    ])
}

fn enter_initialization_mode() -> impl Strategy<Value = Op> {
    let tolerance = prop_oneof![
        4 => Just(None),
        2 => Just(Some(1e-6)),
        1 => prop::sample::select(vec![0.0, -1.0, f64::NAN]).prop_map(Some),
    ];
    let start = prop_oneof![
        8 => prop::sample::select(vec![0.0, 1.5, -3.0, 1e3]),
        1 => prop::sample::select(vec![f64::NAN, INF, -INF]),
    ];
    let stop = prop_oneof![
        6 => Just(StopTime::Undefined),
        4 => prop::sample::select(vec![0.0, 10.0, 40.0]).prop_map(StopTime::After),
        1 => Just(StopTime::Before),
        1 => Just(StopTime::NaN),
    ];
    (tolerance, start, stop).prop_map(|(tolerance, start, stop)| Op::EnterInitializationMode {
        tolerance,
        start,
        stop,
    })
}

/// The calls of both interfaces (each is refused on the other one).
fn common_op() -> BoxedStrategy<Op> {
    let integer = prop_oneof![
        8 => prop::sample::select(vec![20, 50, 200]),
        2 => prop::sample::select(vec![0, -1, 100_001, i32::MIN]),
    ];
    let boolean = prop::sample::select(vec![0u8, 1, 1, 0, 2, 255]);
    let capacity = prop::sample::select(vec![1u64, 3, 8, 8, 1000, 0, 1_000_001, 1 << 60]);
    prop_oneof![
        2 => Just(Op::EnterConfigurationMode),
        2 => Just(Op::ExitConfigurationMode),
        2 => enter_initialization_mode(),
        3 => Just(Op::ExitInitializationMode),
        4 => Just(Op::EnterEventMode),
        5 => any::<bool>().prop_map(|null| Op::UpdateDiscreteStates { null }),
        1 => Just(Op::EvaluateDiscreteStates),
        1 => Just(Op::Terminate),
        1 => Just(Op::Reset),
        8 => (prop::collection::vec((real_ref(), real_value()), 0..4), prop::bool::weighted(0.05))
            .prop_map(|(list, extra_value)| Op::SetFloat64 { list, extra_value }),
        2 => (refs(real_ref()), prop::sample::select(vec![0i8, 0, 0, 1, -1]))
            .prop_map(|(refs, extra)| Op::GetFloat64 { refs, extra }),
        2 => prop::collection::vec((prop::sample::select(vec![8u32, 8, 16, 1, 99]), integer), 0..3)
            .prop_map(Op::SetInt32),
        1 => refs(prop::sample::select(vec![8u32, 16, 28, 32, 12])).prop_map(Op::GetInt32),
        2 => prop::collection::vec((prop::sample::select(vec![10u32, 10, 8, 0]), boolean), 0..3)
            .prop_map(Op::SetBoolean),
        1 => refs(prop::sample::select(vec![10u32, 1])).prop_map(Op::GetBoolean),
        3 => prop::collection::vec((prop::sample::select(vec![31u32, 31, 31, 8]), capacity), 0..2)
            .prop_map(Op::SetUInt64),
        1 => refs(prop::sample::select(vec![31u32, 8])).prop_map(Op::GetUInt64),
        4 => (0..SLOTS).prop_map(Op::GetFMUState),
        4 => handle().prop_map(Op::SetFMUState),
        2 => handle().prop_map(Op::FreeFMUState),
        1 => handle().prop_map(Op::SerializedSize),
        2 => (0..SLOTS, prop::bool::weighted(0.2)).prop_map(|(slot, short_buffer)| Op::Serialize {
            slot,
            short_buffer
        }),
        3 => (0..8usize, damage(), 0..SLOTS).prop_map(|(blob, damage, slot)| Op::Deserialize {
            blob,
            damage,
            slot
        }),
        1 => refused().prop_map(Op::Refused),
    ]
    .boxed()
}

fn me_op() -> BoxedStrategy<Op> {
    let vector = prop::sample::select(vec![
        Vector::ContinuousStates,
        Vector::Derivatives,
        Vector::EventIndicators,
        Vector::Nominals,
    ]);
    prop_oneof![
        12 => common_op(),
        3 => Just(Op::EnterContinuousTimeMode),
        3 => prop::bool::weighted(0.1).prop_map(|null| Op::CompletedIntegratorStep { null }),
        4 => time_value().prop_map(Op::SetTime),
        5 => (states(), count(), prop::bool::weighted(0.05))
            .prop_map(|(states, count, null)| Op::SetContinuousStates { states, count, null }),
        3 => (vector, count(), prop::bool::weighted(0.1))
            .prop_map(|(which, count, null)| Op::GetVector { which, count, null }),
        1 => Just(Op::GetNumbers),
        1 => non_boolean(),
        1 => Just(Op::EnterStepMode),
        1 => (point(), size()).prop_map(|(point, size)| Op::DoStep { point, size }),
    ]
    .boxed()
}

fn cs_op() -> BoxedStrategy<Op> {
    prop_oneof![
        12 => common_op(),
        3 => Just(Op::EnterStepMode),
        6 => (point(), size()).prop_map(|(point, size)| Op::DoStep { point, size }),
        4 => (size(), any::<bool>()).prop_map(|(size, events)| Op::StepTo { size, events }),
        1 => Just(Op::EnterContinuousTimeMode),
        1 => Just(Op::GetNumbers),
        1 => non_boolean(),
        1 => time_value().prop_map(Op::SetTime),
        1 => (vector_any(), count()).prop_map(|(which, count)| Op::GetVector { which, count, null: false }),
    ]
    .boxed()
}

fn non_boolean() -> impl Strategy<Value = Op> {
    (any::<bool>(), prop::sample::select(vec![2u8, 7, 128, 255])).prop_map(
        |(completed_step, byte)| Op::NonBoolean {
            completed_step,
            byte,
        },
    )
}

fn vector_any() -> impl Strategy<Value = Vector> {
    prop::sample::select(vec![
        Vector::ContinuousStates,
        Vector::Derivatives,
        Vector::EventIndicators,
        Vector::Nominals,
    ])
}

/// Model Exchange: the event loop; an integrator step; an event with changes.
fn me_chunk() -> impl Strategy<Value = Vec<Op>> {
    let event_loop = any::<bool>().prop_map(|twice| {
        let mut ops = vec![Op::EnterEventMode, Op::UpdateDiscreteStates { null: false }];
        if twice {
            ops.push(Op::UpdateDiscreteStates { null: false });
        }
        ops.push(Op::EnterContinuousTimeMode);
        ops
    });
    let integrator_step =
        (prop_oneof![(0.0..2.0f64), Just(1e-9)], states()).prop_map(|(h, mut states)| {
            states.bad = None;
            if matches!(states.tangent, Tangent::Zero) {
                states.tangent = Tangent::Keep;
            }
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
            ]
        });
    // (with the states: a reinitialisation at the event)
    let changes = prop::collection::vec(
        (
            prop::sample::select(vec![1u32, 2, 3, 4, 5, 9, 11, 12, 13, 20, 21]),
            (0..8usize).prop_map(RealValue::Pick),
        ),
        1..4,
    )
    .prop_map(|list| {
        vec![
            Op::EnterEventMode,
            Op::SetFloat64 {
                list,
                extra_value: false,
            },
            Op::UpdateDiscreteStates { null: false },
            Op::EnterContinuousTimeMode,
        ]
    });
    prop_oneof![
        14 => me_op().prop_map(|op| vec![op]),
        3 => event_loop,
        2 => changes,
        5 => integrator_step,
        2 => replay(me_op()),
        1 => round_trip(me_op()),
    ]
}

/// Co-Simulation: steps; an event with changes; save, change, restore.
fn cs_chunk() -> impl Strategy<Value = Vec<Op>> {
    let changes = (
        prop::collection::vec(
            (
                prop::sample::select(vec![1u32, 2, 3, 4, 5, 9, 11]),
                (0..8usize).prop_map(RealValue::Pick),
            ),
            1..3,
        ),
        size(),
    )
        .prop_map(|(list, size)| {
            vec![
                Op::SetFloat64 {
                    list,
                    extra_value: false,
                },
                Op::StepTo { size, events: true },
            ]
        });
    prop_oneof![
        14 => cs_op().prop_map(|op| vec![op]),
        6 => (size(), any::<bool>()).prop_map(|(size, events)| vec![Op::StepTo { size, events }]),
        2 => changes,
        2 => replay(cs_op()),
        1 => round_trip(cs_op()),
    ]
}

/// Save, change, restore: the restored state must read as when it was saved.
fn replay(op: BoxedStrategy<Op>) -> impl Strategy<Value = Vec<Op>> {
    (0..SLOTS, prop::collection::vec(op, 1..4)).prop_map(|(slot, changes)| {
        let mut ops = vec![Op::GetFMUState(slot)];
        ops.extend(changes);
        ops.push(Op::SetFMUState(Handle::Slot(slot)));
        ops
    })
}

/// Save and serialize, change, deserialize and restore: it must read as when it was saved.
fn round_trip(op: BoxedStrategy<Op>) -> impl Strategy<Value = Vec<Op>> {
    (0..SLOTS, prop::collection::vec(op, 1..4)).prop_map(|(slot, changes)| {
        let other = (slot + 1) % SLOTS;
        let mut ops = vec![
            Op::GetFMUState(slot),
            Op::Serialize {
                slot,
                short_buffer: false,
            },
        ];
        ops.extend(changes);
        ops.extend([
            Op::Deserialize {
                blob: 0,
                damage: Damage::None,
                slot: other,
            },
            Op::SetFMUState(Handle::Slot(other)),
        ]);
        ops
    })
}

/// Most sequences start by bringing the instance into a running state, most with a small
/// poincareCapacity (set in Configuration Mode or in Instantiated).
fn prelude(interface: Interface) -> impl Strategy<Value = Vec<Op>> {
    let capacity = prop::sample::select(vec![1u64, 3, 8]);
    let configure = prop_oneof![
        1 => Just(vec![]),
        2 => capacity.clone().prop_map(|capacity| vec![
            Op::EnterConfigurationMode,
            Op::SetUInt64(vec![(31, capacity)]),
            Op::ExitConfigurationMode,
        ]),
        1 => capacity.prop_map(|capacity| vec![Op::SetUInt64(vec![(31, capacity)])]),
    ];
    let enter = (
        prop::sample::select(vec![0.0, 1.5, -3.0, 1e3]),
        prop::sample::select(vec![StopTime::Undefined, StopTime::After(40.0)]),
    )
        .prop_map(|(start, stop)| Op::EnterInitializationMode {
            tolerance: None,
            start,
            stop,
        });
    let sets = prop::collection::vec(
        (
            prop::sample::select(vec![1u32, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13]),
            (0..8usize).prop_map(RealValue::Pick),
        ),
        0..5,
    )
    .prop_map(|list| Op::SetFloat64 {
        list,
        extra_value: false,
    });
    let steps = prop_oneof![
        Just(vec![]),
        prop::sample::select(vec![20, 50]).prop_map(|n| vec![Op::SetInt32(vec![(8, n)])])
    ];
    (configure, enter, sets, steps, 0..6u8).prop_map(
        move |(configure, enter, sets, steps, depth)| {
            let mut ops = configure;
            if depth == 0 {
                return ops;
            }
            ops.extend([enter, sets]);
            ops.extend(steps);
            if depth == 1 {
                return ops;
            }
            ops.push(Op::ExitInitializationMode);
            if depth == 2 {
                return ops;
            }
            match interface {
                Interface::Me => ops.extend([
                    Op::UpdateDiscreteStates { null: false },
                    Op::EnterContinuousTimeMode,
                ]),
                Interface::Cs {
                    event_mode_used: true,
                    ..
                } => ops.extend([Op::UpdateDiscreteStates { null: false }, Op::EnterStepMode]),
                Interface::Cs { .. } => {}
            }
            ops
        },
    )
}

fn me_sequence() -> impl Strategy<Value = Vec<Op>> {
    (
        prelude(Interface::Me),
        prop::collection::vec(me_chunk(), 1..=22),
    )
        .prop_map(|(mut ops, chunks)| {
            ops.extend(chunks.into_iter().flatten());
            ops
        })
}

fn cs_sequence() -> impl Strategy<Value = (Interface, Vec<Op>)> {
    (any::<bool>(), any::<bool>()).prop_flat_map(|(event_mode_used, early_return_allowed)| {
        let interface = Interface::Cs {
            event_mode_used,
            early_return_allowed,
        };
        (
            Just(interface),
            prelude(interface),
            prop::collection::vec(cs_chunk(), 1..=20),
        )
            .prop_map(|(interface, mut ops, chunks)| {
                ops.extend(chunks.into_iter().flatten());
                (interface, ops)
            })
    })
}

// ---- observing ----------------------------------------------------------------------------------

/// Everything that can be read: every variable (arrays with all their elements), and in Model
/// Exchange the numbers and, where the state allows, the vectors.
#[derive(Clone, Debug, PartialEq)]
struct Observation {
    reals: [f64; 27],
    integers: [i32; 4],
    boolean: u8,
    capacity: u64,
    /// poincareTime, X, V, LyapunovSum, each `capacity` long.
    arrays: Vec<f64>,
    x: Option<[f64; NX]>,
    z: Option<[f64; NI]>,
    dx: Option<[f64; NX]>,
    nominal: Option<[f64; NX]>,
}

impl Observation {
    fn real(&self, vr: u32) -> f64 {
        let i = REALS
            .iter()
            .position(|&r| r == vr)
            .expect("a scalar Float64");
        self.reals[i]
    }

    fn integer(&self, vr: u32) -> i32 {
        let i = INTEGERS.iter().position(|&r| r == vr).expect("an Int32");
        self.integers[i]
    }

    /// Column `i` of the Poincaré arrays.
    fn array(&self, i: usize) -> &[f64] {
        let n = self.capacity as usize;
        &self.arrays[i * n..(i + 1) * n]
    }

    fn bits(&self) -> Vec<u64> {
        let mut bits: Vec<u64> = self.reals.iter().map(|v| v.to_bits()).collect();
        bits.extend(self.integers.iter().map(|&i| i as u64));
        bits.push(self.boolean as u64);
        bits.push(self.capacity);
        bits.extend(self.arrays.iter().map(|v| v.to_bits()));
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

    /// As it reads after a restore: the state-transition matrix and the Poincaré record of the
    /// last step are cleared.
    fn restored(&self) -> Observation {
        let mut o = self.clone();
        for (vr, value) in [(24, 1.0), (25, 0.0), (26, 0.0), (27, 1.0)] {
            let i = REALS.iter().position(|&r| r == vr).unwrap();
            o.reals[i] = value;
        }
        o.integers[2] = 0;
        o.integers[3] = 0;
        o.arrays.iter_mut().for_each(|v| *v = 0.0);
        o
    }
}

fn observe(fmu: &Fmu3, interface: Interface, state: State, context: &str) -> Observation {
    let c = fmu.c;
    let mut o = Observation {
        reals: [f64::NAN; 27],
        integers: [i32::MIN; 4],
        boolean: 7,
        capacity: u64::MAX,
        arrays: Vec::new(),
        x: None,
        z: None,
        dx: None,
        nominal: None,
    };
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(
            fmi3GetUInt64(c, &31, 1, &mut o.capacity, 1),
            OK,
            "{context}: {}",
            fmu.last_message()
        );
        let n = o.capacity as usize;
        o.arrays = vec![f64::NAN; 4 * n];
        let statuses = [
            fmi3GetFloat64(c, REALS.as_ptr(), REALS.len(), o.reals.as_mut_ptr(), 27),
            fmi3GetInt32(c, INTEGERS.as_ptr(), 4, o.integers.as_mut_ptr(), 4),
            fmi3GetBoolean(c, &10, 1, &mut o.boolean, 1),
            fmi3GetFloat64(c, ARRAYS.as_ptr(), 4, o.arrays.as_mut_ptr(), 4 * n),
        ];
        assert_eq!(
            statuses,
            [OK; 4],
            "{context}: reading the values: {}",
            fmu.last_message()
        );
        if allowed(Function::Vectors, interface, state) {
            let (mut x, mut z, mut dx, mut nominal) = ([NAN; NX], [NAN; NI], [NAN; NX], [NAN; NX]);
            let statuses = [
                fmi3GetContinuousStates(c, x.as_mut_ptr(), NX),
                fmi3GetEventIndicators(c, z.as_mut_ptr(), NI),
                fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), NX),
                fmi3GetNominalsOfContinuousStates(c, nominal.as_mut_ptr(), NX),
            ];
            assert_eq!(
                statuses,
                [OK; 4],
                "{context}: reading the vectors: {}",
                fmu.last_message()
            );
            (o.x, o.z, o.dx, o.nominal) = (Some(x), Some(z), Some(dx), Some(nominal));
        }
    }
    o
}

/// The FMI 2.0 mirror's values, by FMI 2.0 value reference (24 Reals, 3 Integers, 1 Boolean).
fn observe_fmi2(mirror: &common::Fmu) -> ([f64; 24], [i32; 3], i32) {
    let mut reals = [f64::NAN; 24];
    let mut integers = [i32::MIN; 3];
    let mut boolean = -1;
    // SAFETY: see the file comment.
    unsafe {
        let statuses = [
            fmi2::fmi2GetReal(mirror.c, FMI2_REALS.as_ptr(), 24, reals.as_mut_ptr()),
            fmi2::fmi2GetInteger(mirror.c, FMI2_INTEGERS.as_ptr(), 3, integers.as_mut_ptr()),
            fmi2::fmi2GetBoolean(mirror.c, &10, 1, &mut boolean),
        ];
        assert_eq!(
            statuses,
            [0; 3],
            "the FMI 2.0 mirror: {}",
            mirror.last_error_any()
        );
    }
    (reals, integers, boolean)
}

// ---- running a sequence ---------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Expect {
    Ok,
    /// fmi3Error, with a message containing this (if given).
    Error(Option<&'static str>),
    /// Within rounding of a limit: either is right.
    Either,
    /// fmi3OK, or fmi3Error for this documented reason.
    OkOr(&'static str),
}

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

/// What an accepted fmi3Set makes of the model's values and (Model Exchange) states.
#[derive(Clone, Copy, Debug)]
struct Next {
    values: [f64; NV],
    x: [f64; NX],
}

fn expect_of(next: &Result<Next, Option<&'static str>>) -> Expect {
    match next {
        Ok(_) => Expect::Ok,
        Err(phrase) => Expect::Error(*phrase),
    }
}

fn ok_if(condition: bool) -> Expect {
    if condition {
        Expect::Ok
    } else {
        Expect::Error(None)
    }
}

const ME_FUNCTION: &str =
    "a Model Exchange function, but this instance was instantiated for the other interface";
const CS_FUNCTION: &str =
    "a Co-Simulation function, but this instance was instantiated for the other interface";

#[derive(Clone, Debug)]
struct Saved {
    model: Model,
    observed: Observation,
    /// The FMI 2.0 mirror's state at the same time (Co-Simulation, while in sync).
    mirror: Option<usize>,
}

#[derive(Clone)]
struct Blob {
    bytes: Vec<u8>,
    /// What it restores; or it must be refused, for the reason this phrase names (another
    /// interface; Event Mode for an instance without event mode).
    saved: Result<Saved, &'static str>,
}

enum Outcome {
    Refused,
    Unchanged,
    Restored(Box<Observation>),
    Changed,
}

/// fmi3DoStep's outputs.
#[derive(Clone, Copy, Debug)]
struct StepOut {
    status: fmi3Status,
    event_handling_needed: u8,
    terminate: u8,
    early_return: u8,
    last_successful_time: f64,
}

struct Runner {
    fmu: Fmu3,
    model: Model,
    /// Co-Simulation: the FMI 2.0 instance driven with the same steps.
    mirror: Option<common::Fmu>,
    slots: [fmi3FMUState; SLOTS],
    live: HashMap<usize, Saved>,
    stale: Vec<fmi3FMUState>,
    blobs: Vec<Blob>,
    _others: Vec<Fmu3>,
    foreign: fmi3FMUState,
    fresh: Observation,
    context: String,
}

impl Runner {
    fn new(interface: Interface) -> Runner {
        let fmu = Fmu3::new(interface);
        let fresh = observe(&fmu, interface, Instantiated, "fresh");
        let mirror = (!interface.is_me()).then(common::Fmu::new);
        let mut runner = Runner {
            fmu,
            model: Model::fresh(interface),
            mirror,
            slots: [null_mut(); SLOTS],
            live: HashMap::new(),
            stale: Vec::new(),
            blobs: Vec::new(),
            _others: Vec::new(),
            foreign: null_mut(),
            fresh,
            context: String::new(),
        };
        // A running state of another instance of the same interface (foreign FMU state), and
        // a running state of the other interface (a blob that must be refused).
        let other = running_instance(interface);
        let wrong = running_instance(if interface.is_me() {
            Interface::Cs {
                event_mode_used: false,
                early_return_allowed: false,
            }
        } else {
            Interface::Me
        });
        let mut state = null_mut();
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3GetFMUState(other.c, &mut runner.foreign), OK);
            assert_eq!(fmi3GetFMUState(wrong.c, &mut state), OK);
        }
        runner.blobs.push(Blob {
            bytes: wrong.serialized(state),
            saved: Err("of the other interface"),
        });
        runner._others = vec![other, wrong];
        // Co-Simulation without event mode: a state in Event Mode (of an instance with event
        // mode) must be refused.
        if let Interface::Cs {
            event_mode_used: false,
            early_return_allowed,
        } = interface
        {
            let events = running_instance(Interface::Cs {
                event_mode_used: true,
                early_return_allowed,
            });
            // SAFETY: see the file comment.
            unsafe {
                assert_eq!(fmi3EnterEventMode(events.c), OK);
                assert_eq!(fmi3GetFMUState(events.c, &mut state), OK);
            }
            runner.blobs.push(Blob {
                bytes: events.serialized(state),
                saved: Err("instantiated with eventModeUsed = false"),
            });
            runner._others.push(events);
        }
        runner
    }

    fn c(&self) -> fmi3Instance {
        self.fmu.c
    }

    fn interface(&self) -> Interface {
        self.model.interface
    }

    /// Make one C call and check its status and what it logged.
    fn call(&self, function: &str, expect: Expect, f: impl FnOnce() -> fmi3Status) -> fmi3Status {
        let logged = self.fmu.log_len();
        let status = f();
        let new: Vec<_> = self.fmu.log.lock().unwrap()[logged..].to_vec();
        assert_ne!(
            status, FATAL,
            "{}: {function} returned fmi3Fatal: {new:?}",
            self.context
        );
        match (expect, status) {
            (Expect::Ok | Expect::OkOr(_), OK)
            | (Expect::Error(_) | Expect::OkOr(_), ERROR)
            | (Expect::Either, OK | ERROR) => {}
            _ => panic!(
                "{}: {function} returned {status}, the model expects {expect:?}; logged {new:?}",
                self.context
            ),
        }
        let prefix = format!("{function}: ");
        if status == ERROR {
            assert!(
                new.iter().any(|(s, _, m)| *s == ERROR
                    && m.starts_with(&prefix)
                    && m.len() > prefix.len()),
                "{}: {function} returned fmi3Error without logging it: {new:?}",
                self.context
            );
            if let Expect::Error(Some(phrase)) | Expect::OkOr(phrase) = expect {
                assert!(
                    new.iter().any(|(_, _, m)| m.contains(phrase)),
                    "{}: {function} was refused for another reason than \"{phrase}\": {new:?}",
                    self.context
                );
            }
        } else {
            assert!(
                new.iter().all(|(s, _, _)| *s < ERROR),
                "{}: {function} returned fmi3OK but logged an error: {new:?}",
                self.context
            );
        }
        status
    }

    fn observe(&self) -> Observation {
        observe(&self.fmu, self.interface(), self.model.state, &self.context)
    }

    fn run(&mut self, ops: &[Op]) {
        for (i, op) in ops.iter().enumerate() {
            self.context = format!("call {i} {op:?} in {}", self.model.state.name());
            let before = self.observe();
            let outcome = self.apply(op);
            let after = self.observe();
            match outcome {
                Outcome::Refused | Outcome::Unchanged => assert_eq!(
                    after.bits(),
                    before.bits(),
                    "{}: a refused or read-only call changed what can be read:\n{before:?}\n{after:?}",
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

    // ---- checking what was read -------------------------------------------------------------------

    fn check(&mut self, o: &Observation) {
        let context = self.context.clone();
        let m = &self.model;
        for vr in [1u32, 2, 3, 4, 5, 6, 7, 9, 11] {
            assert_eq!(
                o.real(vr).to_bits(),
                m.values[vr as usize].to_bits(),
                "{context}: {} reads {}, the model has {}",
                VARS[vr as usize].name,
                o.real(vr),
                m.values[vr as usize]
            );
        }
        assert_eq!(
            o.integer(8) as f64,
            m.values[STEPS],
            "{context}: stepsPerPeriod"
        );
        assert_eq!(
            o.boolean as f64, m.values[LOCATE],
            "{context}: locateContacts"
        );
        assert_eq!(
            o.capacity as f64, m.values[CAPACITY],
            "{context}: poincareCapacity"
        );
        let time = if m.state.running() {
            m.time
        } else {
            m.start_time
        };
        assert_eq!(o.real(0).to_bits(), time.to_bits(), "{context}: time");
        let x = o.real(12);
        let b = m.b();
        // The indicators of the contact regions, and the contact output.
        assert_eq!(
            o.real(29).to_bits(),
            (x - b).to_bits(),
            "{context}: gapDrive"
        );
        assert_eq!(
            o.real(30).to_bits(),
            (x + b).to_bits(),
            "{context}: gapBack"
        );
        assert_eq!(
            o.real(18).to_bits(),
            o.real(13).to_bits(),
            "{context}: der(x) = v"
        );
        assert_eq!(
            o.real(22).to_bits(),
            o.real(21).to_bits(),
            "{context}: der(tangentX) = tangentV"
        );
        if m.interface.is_me() || !m.state.running() {
            self.check_exchange(o);
        } else {
            self.check_co_simulation(o);
        }
    }

    /// Model Exchange, and both interfaces before the end of initialization: the equations.
    fn check_exchange(&mut self, o: &Observation) {
        let context = self.context.clone();
        let m = &self.model;
        assert_eq!(
            [24, 25, 26, 27].map(|vr| o.real(vr)),
            [1.0, 0.0, 0.0, 1.0],
            "{context}: no Co-Simulation step, the state-transition matrix is the identity"
        );
        assert_eq!(o.integer(28), 0, "{context}: stmExponent");
        assert_eq!(o.integer(32), 0, "{context}: poincareCount");
        assert!(
            o.arrays.iter().all(|&v| v == 0.0),
            "{context}: Poincaré arrays"
        );

        let (t, x, regions) = m.view();
        for (vr, value) in [(12, x[0]), (13, x[1]), (20, x[2]), (21, x[3])] {
            assert_eq!(
                o.real(vr).to_bits(),
                value.to_bits(),
                "{context}: {} reads {}, the model has {value}",
                VARS[vr as usize].name,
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
        // The branch of f in use: the contact output names it; it must be one the model allows.
        let contact = o.integer(16);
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
        let (dx, size) = rhs(&m.values, t, &x, region);
        for (vr, i) in [(19, 1), (23, 3)] {
            assert!(
                close(o.real(vr), dx[i], size[i]),
                "{context}: {} = {}, the model has {} at t = {t}, x = {x:?}, {region:?}",
                VARS[vr as usize].name,
                o.real(vr),
                dx[i]
            );
        }
        if let Some(derivatives) = o.dx {
            for i in 0..NX {
                assert!(
                    close(derivatives[i], dx[i], size[i]),
                    "{context}: derivative {i} = {}, the model has {}",
                    derivatives[i],
                    dx[i]
                );
            }
            assert_eq!(
                [derivatives[1], derivatives[3]].map(f64::to_bits),
                [o.real(19), o.real(23)].map(f64::to_bits),
                "{context}: fmi3GetContinuousStateDerivatives and der(v), der(tangentV)"
            );
        }
        if let Some(z) = o.z {
            assert_eq!(
                z.map(f64::to_bits),
                [o.real(29), o.real(30)].map(f64::to_bits),
                "{context}: event indicators {z:?} are gapDrive and gapBack"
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

    /// Co-Simulation after initialization: the FMI 2.0 mirror's values, the Poincaré record.
    fn check_co_simulation(&self, o: &Observation) {
        let context = &self.context;
        let m = &self.model;
        assert!(o.reals.iter().all(|v| v.is_finite()), "{context}: {o:?}");
        // The contact output: the region of x (on a boundary, within rounding, either side:
        // the simulator's branch).
        let (x, b) = (o.real(12), m.b());
        let contact = o.integer(16);
        assert!(
            REGIONS
                .iter()
                .any(|r| r.code() == contact && regions_near(x, b) & r.bit() != 0),
            "{context}: contact {contact} at x = {x}, b = {b}"
        );
        let mirror = m.mirror;
        if mirror.synced && mirror.pending.is_none() && mirror.time.to_bits() == m.time.to_bits() {
            let fmu2 = self.mirror.as_ref().expect("a mirror in Co-Simulation");
            let (reals, integers, boolean) = observe_fmi2(fmu2);
            let same_step = mirror.last == m.last_step;
            for (i, &vr) in FMI2_REALS.iter().enumerate() {
                if (24..=27).contains(&vr) && !same_step {
                    continue;
                }
                let (got, want) = (o.real(vr), reals[i]);
                let equal = if mirror.exact {
                    got.to_bits() == want.to_bits()
                } else {
                    (got - want).abs() <= 1e-9 * (1.0 + want.abs())
                };
                assert!(
                    equal,
                    "{context}: {} = {got}, the FMI 2.0 instance has {want} ({mirror:?}, last step {:?})",
                    VARS[vr as usize].name,
                    m.last_step
                );
            }
            for (i, &vr) in FMI2_INTEGERS.iter().enumerate() {
                if vr == 28 && !same_step {
                    continue;
                }
                let (got, want) = (o.integer(vr), integers[i]);
                assert!(
                    got == want || !mirror.exact && vr == 16 && only(regions_near(x, b)).is_none(),
                    "{context}: {} = {got}, the FMI 2.0 instance has {want}",
                    VARS[vr as usize].name
                );
            }
            assert_eq!(o.boolean as i32, boolean, "{context}: locateContacts");
        }
        // The Poincaré record of the last step: the mesh-period ends t0 + k·T in (start, end].
        let count = o.integer(32);
        let capacity = o.capacity as usize;
        assert!(
            (0..=capacity as i32).contains(&count),
            "{context}: poincareCount {count} of {capacity}"
        );
        let times = o.array(0);
        assert!(
            o.arrays.iter().all(|v| v.is_finite()),
            "{context}: Poincaré arrays"
        );
        for column in 0..4 {
            assert!(
                o.array(column)[count as usize..].iter().all(|&v| v == 0.0),
                "{context}: Poincaré arrays past poincareCount"
            );
        }
        let Some((start, end)) = m.last_step else {
            assert_eq!(count, 0, "{context}: no step since the start or a restore");
            return;
        };
        let period = m.period();
        let tolerance = 1e-9 * period.max(end.abs());
        let k = |t: f64| (t - m.start_time) / period;
        let lo = (k(end - tolerance).floor() - k(start + tolerance).floor()).max(0.0);
        let hi = (k(end + tolerance).floor() - k(start - tolerance).floor()).max(0.0);
        let (lo, hi) = (lo.min(capacity as f64), hi.min(capacity as f64));
        assert!(
            (lo..=hi).contains(&(count as f64)),
            "{context}: poincareCount {count}, the step ({start}, {end}] passes {lo}..={hi} \
             period ends"
        );
        for (i, &t) in times[..count as usize].iter().enumerate() {
            let periods = k(t);
            assert!(
                (periods - periods.round()).abs() < 1e-9 * periods.abs().max(1.0)
                    && t > start - tolerance
                    && t <= end + tolerance,
                "{context}: poincareTime[{i}] = {t} is not a period end in ({start}, {end}]"
            );
            if i > 0 {
                assert!(
                    ((t - times[i - 1]) - period).abs() <= tolerance,
                    "{context}: Poincaré times {times:?}"
                );
            }
        }
        if let Some(&last) = times[..count as usize].last() {
            if (last - end).abs() <= 4.0 * f64::EPSILON * last_abs(end) {
                assert_eq!(
                    [
                        o.array(1)[count as usize - 1],
                        o.array(2)[count as usize - 1]
                    ]
                    .map(f64::to_bits),
                    [o.real(12), o.real(13)].map(f64::to_bits),
                    "{context}: the last Poincaré point is where the step ended"
                );
            }
        }
    }

    fn refuse_or(&self, status: fmi3Status, ok: Outcome) -> Outcome {
        if status == OK {
            ok
        } else {
            Outcome::Refused
        }
    }

    // ---- the calls --------------------------------------------------------------------------------

    fn apply(&mut self, op: &Op) -> Outcome {
        let c = self.c();
        let state = self.model.state;
        let interface = self.interface();
        let me = interface.is_me();
        match op {
            Op::EnterConfigurationMode => {
                let status = self.call(
                    "fmi3EnterConfigurationMode",
                    ok_if(state == Instantiated),
                    || fmi3EnterConfigurationMode(c),
                );
                if status == OK {
                    self.model.state = ConfigurationMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::ExitConfigurationMode => {
                let status = self.call(
                    "fmi3ExitConfigurationMode",
                    ok_if(state == ConfigurationMode),
                    || fmi3ExitConfigurationMode(c),
                );
                if status == OK {
                    self.model.state = Instantiated;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::EnterInitializationMode {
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
                let status = self.call("fmi3EnterInitializationMode", expect, || {
                    fmi3EnterInitializationMode(
                        c,
                        tolerance.is_some() as u8,
                        tolerance.unwrap_or(f64::NAN),
                        *start,
                        stop_value.is_some() as u8,
                        stop_value.unwrap_or(f64::NAN),
                    )
                });
                if status == OK {
                    self.model.state = InitializationMode;
                    self.model.start_time = *start;
                    self.model.stop_time = stop_value;
                    if let Some(fmu2) = &self.mirror {
                        assert_eq!(
                            fmi2::fmi2SetupExperiment(
                                fmu2.c,
                                0,
                                0.0,
                                *start,
                                stop_value.is_some() as c_int,
                                stop_value.unwrap_or(0.0)
                            ),
                            0
                        );
                        assert_eq!(fmi2::fmi2EnterInitializationMode(fmu2.c), 0);
                    }
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::ExitInitializationMode => {
                // Values were checked when set; RK4 stability is checked now (Co-Simulation).
                let stable = me || rk4_stable(&self.model.values);
                let expect = if state != InitializationMode {
                    Expect::Error(Some("not allowed in state"))
                } else if !stable {
                    Expect::Error(Some("is unstable"))
                } else {
                    Expect::Ok
                };
                let status = self.call("fmi3ExitInitializationMode", expect, || {
                    fmi3ExitInitializationMode(c)
                });
                if status == OK {
                    self.model.start();
                    if let Some(fmu2) = &self.mirror {
                        if self.model.mirror.synced {
                            assert_eq!(
                                fmi2::fmi2ExitInitializationMode(fmu2.c),
                                0,
                                "{}: the FMI 2.0 mirror: {}",
                                self.context,
                                fmu2.last_error_any()
                            );
                        }
                    }
                }
                self.refuse_or(status, Outcome::Changed)
            }
            Op::EnterEventMode => {
                // From Continuous-Time Mode (§3.2.1) or Step Mode (§4.2.1), not in Event Mode.
                let expect = match interface {
                    Interface::Me => ok_if(state == ContinuousTimeMode),
                    Interface::Cs {
                        event_mode_used: false,
                        ..
                    } if state == StepMode => Expect::Error(Some("eventModeUsed = false")),
                    Interface::Cs {
                        event_mode_used, ..
                    } => ok_if(event_mode_used && state == StepMode),
                };
                let status = self.call("fmi3EnterEventMode", expect, || fmi3EnterEventMode(c));
                if status == OK {
                    self.model.state = EventMode;
                    self.model.events_from_now();
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::UpdateDiscreteStates { null } => self.update_discrete_states(*null),
            Op::EvaluateDiscreteStates => {
                // §2.3.5: only with providesEvaluateDiscreteStates, which is not declared.
                let expect = Expect::Error(Some(if state == EventMode {
                    "providesEvaluateDiscreteStates"
                } else {
                    "not allowed in state"
                }));
                let status = self.call("fmi3EvaluateDiscreteStates", expect, || {
                    fmi3EvaluateDiscreteStates(c)
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::EnterContinuousTimeMode => {
                let expect = if !me {
                    Expect::Error(Some(ME_FUNCTION))
                } else {
                    ok_if(state == EventMode)
                };
                let status = self.call("fmi3EnterContinuousTimeMode", expect, || {
                    fmi3EnterContinuousTimeMode(c)
                });
                if status == OK {
                    self.model.state = ContinuousTimeMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::CompletedIntegratorStep { null } => self.completed_integrator_step(*null),
            Op::SetTime(value) => self.set_time(*value),
            Op::SetContinuousStates {
                states,
                count,
                null,
            } => self.set_continuous_states(states, *count, *null),
            Op::GetVector { which, count, null } => self.get_vector(*which, *count, *null),
            Op::GetNumbers => {
                // §2.3.2: "can only be called in Model Exchange" (in any of its states).
                let expect = if me {
                    Expect::Ok
                } else {
                    Expect::Error(Some(ME_FUNCTION))
                };
                let (mut nx, mut ni) = (usize::MAX, usize::MAX);
                self.call("fmi3GetNumberOfContinuousStates", expect, || unsafe {
                    fmi3GetNumberOfContinuousStates(c, &mut nx)
                });
                self.call("fmi3GetNumberOfEventIndicators", expect, || unsafe {
                    fmi3GetNumberOfEventIndicators(c, &mut ni)
                });
                let expected = if me {
                    (NX, NI)
                } else {
                    (usize::MAX, usize::MAX)
                };
                assert_eq!((nx, ni), expected, "{}", self.context);
                Outcome::Unchanged
            }
            Op::NonBoolean {
                completed_step,
                byte,
            } => self.non_boolean(*completed_step, *byte),
            Op::EnterStepMode => {
                let expect = if me {
                    Expect::Error(Some(CS_FUNCTION))
                } else {
                    ok_if(state == EventMode)
                };
                let status = self.call("fmi3EnterStepMode", expect, || fmi3EnterStepMode(c));
                if status == OK {
                    self.model.state = StepMode;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::DoStep { point, size } => {
                let point = self.point(*point);
                let h = self.size(*size, point);
                self.do_step(point, h).1
            }
            Op::StepTo { size, events } => self.step_to(*size, *events),
            Op::Terminate => {
                let expect = ok_if(matches!(state, EventMode | ContinuousTimeMode | StepMode));
                let status = self.call("fmi3Terminate", expect, || fmi3Terminate(c));
                if status == OK {
                    self.model.state = Terminated;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Reset => {
                self.call("fmi3Reset", Expect::Ok, || fmi3Reset(c));
                self.model = Model::fresh(interface);
                if let Some(fmu2) = &self.mirror {
                    assert_eq!(fmi2::fmi2Reset(fmu2.c), 0);
                }
                Outcome::Restored(Box::new(self.fresh.clone()))
            }
            Op::SetFloat64 { list, extra_value } => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let mut values: Vec<f64> = list.iter().map(|(vr, v)| v.for_var(*vr)).collect();
                let next = self.set_values(Function::SetFloat64, Ty::Float64, &refs, &values);
                let expect = if !allowed(Function::SetFloat64, interface, state) {
                    Expect::Error(Some("not allowed in state"))
                } else if refs.contains(&0) {
                    Expect::Error(Some("cannot set time (value reference 0)"))
                } else if *extra_value {
                    Expect::Error(Some("scalar variables"))
                } else {
                    expect_of(&next)
                };
                if *extra_value {
                    values.push(0.5);
                }
                let status = self.call("fmi3SetFloat64", expect, || unsafe {
                    fmi3SetFloat64(c, refs.as_ptr(), refs.len(), values.as_ptr(), values.len())
                });
                let next = next.ok().filter(|_| !extra_value);
                if let (OK, Some(next)) = (status, &next) {
                    self.model.x = next.x;
                }
                self.commit(status, next, &refs)
            }
            Op::SetInt32(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<i32> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Function::SetOther, Ty::Int32, &refs, &as_real);
                let status = self.call("fmi3SetInt32", expect_of(&next), || unsafe {
                    fmi3SetInt32(c, refs.as_ptr(), refs.len(), values.as_ptr(), values.len())
                });
                self.commit(status, next.ok(), &refs)
            }
            Op::SetBoolean(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<u8> = list.iter().map(|(_, v)| *v).collect();
                let as_real: Vec<f64> = values.iter().map(|&v| v as f64).collect();
                let next = self.set_values(Function::SetOther, Ty::Boolean, &refs, &as_real);
                let status = self.call("fmi3SetBoolean", expect_of(&next), || unsafe {
                    fmi3SetBoolean(c, refs.as_ptr(), refs.len(), values.as_ptr(), values.len())
                });
                self.commit(status, next.ok(), &refs)
            }
            Op::SetUInt64(list) => {
                let refs: Vec<u32> = list.iter().map(|(vr, _)| *vr).collect();
                let values: Vec<u64> = list.iter().map(|(_, v)| *v).collect();
                // Beyond 2^53 a UInt64 has no exact f64: refused (and beyond the maximum).
                let as_real: Vec<f64> = values
                    .iter()
                    .map(|&v| if v <= 1 << 53 { v as f64 } else { f64::NAN })
                    .collect();
                let next = self.set_values(Function::SetOther, Ty::UInt64, &refs, &as_real);
                let status = self.call("fmi3SetUInt64", expect_of(&next), || unsafe {
                    fmi3SetUInt64(c, refs.as_ptr(), refs.len(), values.as_ptr(), values.len())
                });
                self.commit(status, next.ok(), &refs)
            }
            Op::GetFloat64 { refs, extra } => {
                let n: usize = refs
                    .iter()
                    .map(|&vr| match var(vr) {
                        Some(v) if v.array => self.model.values[CAPACITY] as usize,
                        _ => 1,
                    })
                    .sum();
                let count = (n as isize + *extra as isize).max(0) as usize;
                let valid = refs
                    .iter()
                    .all(|&vr| var(vr).is_some_and(|v| v.ty == Ty::Float64));
                let expect = ok_if(valid && count == n);
                let mut out = vec![0.0; count.max(1)];
                let status = self.call("fmi3GetFloat64", expect, || unsafe {
                    fmi3GetFloat64(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), count)
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetInt32(refs) => {
                let expect = get_expect(Ty::Int32, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi3GetInt32", expect, || unsafe {
                    fmi3GetInt32(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), out.len())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetBoolean(refs) => {
                let expect = get_expect(Ty::Boolean, refs);
                let mut out = vec![7u8; refs.len()];
                let status = self.call("fmi3GetBoolean", expect, || unsafe {
                    fmi3GetBoolean(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), out.len())
                });
                if status == OK {
                    assert!(out.iter().all(|&b| b <= 1), "{}: {out:?}", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetUInt64(refs) => {
                let expect = get_expect(Ty::UInt64, refs);
                let mut out = vec![0; refs.len()];
                let status = self.call("fmi3GetUInt64", expect, || unsafe {
                    fmi3GetUInt64(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), out.len())
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetFMUState(slot) => {
                let existing = self.slots[*slot];
                let saved = self.saved_now();
                let mut handle = existing;
                self.call("fmi3GetFMUState", Expect::Ok, || unsafe {
                    fmi3GetFMUState(c, &mut handle)
                });
                assert!(!handle.is_null(), "{}: NULL state", self.context);
                if self.live.contains_key(&(existing as usize)) {
                    assert_eq!(handle, existing, "{}: overwritten in place", self.context);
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
            Op::SetFMUState(h) => {
                let value = self.handle_value(*h);
                let known = self.live.get(&(value as usize)).cloned();
                let status = self.call("fmi3SetFMUState", ok_if(known.is_some()), || {
                    fmi3SetFMUState(c, value)
                });
                match known {
                    Some(saved) if status == OK => self.restore(saved),
                    _ => Outcome::Refused,
                }
            }
            Op::FreeFMUState(h) => {
                let mut value = self.handle_value(*h);
                let original = value;
                let known = value.is_null() || self.live.contains_key(&(value as usize));
                let status = self.call("fmi3FreeFMUState", ok_if(known), || unsafe {
                    fmi3FreeFMUState(c, &mut value)
                });
                if status == OK {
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
                let status = self.call("fmi3SerializedFMUStateSize", ok_if(known), || unsafe {
                    fmi3SerializedFMUStateSize(c, value, &mut size)
                });
                if status == OK {
                    assert!(size > 0, "{}", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Serialize { slot, short_buffer } => {
                let value = self.slots[*slot];
                let known = self.live.get(&(value as usize)).cloned();
                let mut size = 0usize;
                let status = self.call(
                    "fmi3SerializedFMUStateSize",
                    ok_if(known.is_some()),
                    || unsafe { fmi3SerializedFMUStateSize(c, value, &mut size) },
                );
                let length = if status == OK {
                    size - *short_buffer as usize
                } else {
                    512
                };
                let mut bytes = vec![0u8; length];
                let expect = if known.is_none() {
                    Expect::Error(None)
                } else if *short_buffer {
                    Expect::Error(Some("is smaller than the serialized state"))
                } else {
                    Expect::Ok
                };
                let status = self.call("fmi3SerializeFMUState", expect, || unsafe {
                    fmi3SerializeFMUState(c, value, bytes.as_mut_ptr(), bytes.len())
                });
                if let (OK, Some(saved)) = (status, known) {
                    self.blobs.push(Blob {
                        bytes,
                        saved: Ok(saved),
                    });
                }
                Outcome::Unchanged
            }
            Op::Deserialize { blob, damage, slot } => {
                // 0 is the latest blob.
                let n = self.blobs.len();
                let Blob { bytes, saved } = self.blobs[n - 1 - blob % n].clone();
                let bytes = damaged(&bytes, *damage);
                let existing = self.slots[*slot];
                let mut handle = existing;
                let expect = match (damage, &saved) {
                    (Damage::None, Ok(_)) => Expect::Ok,
                    (Damage::None, Err(phrase)) => Expect::Error(Some(phrase)),
                    _ => Expect::Error(None),
                };
                let status = self.call("fmi3DeserializeFMUState", expect, || unsafe {
                    fmi3DeserializeFMUState(c, bytes.as_ptr(), bytes.len(), &mut handle)
                });
                if status == OK {
                    assert!(!handle.is_null(), "{}", self.context);
                    if self.live.contains_key(&(existing as usize)) {
                        assert_eq!(handle, existing, "{}: overwritten in place", self.context);
                    } else {
                        assert!(
                            !self.live.contains_key(&(handle as usize)),
                            "{}",
                            self.context
                        );
                    }
                    self.slots[*slot] = handle;
                    self.live.insert(
                        handle as usize,
                        saved.unwrap_or_else(|why| panic!("accepted a blob to refuse ({why})")),
                    );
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
            Op::Refused(which) => self.refused(*which),
        }
    }

    fn commit(&mut self, status: fmi3Status, next: Option<Next>, refs: &[u32]) -> Outcome {
        let (OK, Some(Next { values, .. })) = (status, next) else {
            return Outcome::Refused;
        };
        let changed = values
            .iter()
            .zip(&self.model.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        // The FMI 2.0 mirror gets the same values (but the FMI 3.0-only poincareCapacity),
        // while it is at the same time; else it falls out of sync.
        if let Some(fmu2) = &self.mirror {
            let m = &self.model;
            let at_same_time = !m.state.running()
                || (m.mirror.pending.is_none() && m.mirror.time.to_bits() == m.time.to_bits());
            if changed && !at_same_time {
                self.model.mirror.synced = false;
            }
            if self.model.mirror.synced && changed {
                for &vr in refs.iter().filter(|&&vr| vr != CAPACITY as u32) {
                    let value = values[vr as usize];
                    // SAFETY: see the file comment.
                    let status = unsafe {
                        match VARS[vr as usize].ty {
                            Ty::Float64 => fmi2::fmi2SetReal(fmu2.c, &vr, 1, &value),
                            Ty::Int32 => fmi2::fmi2SetInteger(fmu2.c, &vr, 1, &(value as i32)),
                            _ => fmi2::fmi2SetBoolean(fmu2.c, &vr, 1, &(value as i32)),
                        }
                    };
                    assert_eq!(
                        status,
                        0,
                        "{}: the FMI 2.0 mirror refused {vr} = {value}: {}",
                        self.context,
                        fmu2.last_error_any()
                    );
                }
            }
        }
        self.model.values = values;
        Outcome::Changed
    }

    /// The model's values and states after an fmi3Set, or why it must be refused (a phrase of
    /// the message, if the model knows which check comes first).
    fn set_values(
        &self,
        function: Function,
        ty: Ty,
        refs: &[u32],
        values: &[f64],
    ) -> Result<Next, Option<&'static str>> {
        let state = self.model.state;
        if !allowed(function, self.interface(), state) {
            return Err(Some("not allowed in state"));
        }
        // Every value reference must be of the type, and a Boolean a 0 or 1 byte (a UInt64 not
        // beyond 2^53, NaN here), before anything else is looked at.
        let vars: Option<Vec<&Var>> = refs
            .iter()
            .map(|&vr| var(vr).filter(|v| v.ty == ty))
            .collect();
        let Some(vars) = vars else {
            return Err(None);
        };
        let byte_ok = |value: f64| match ty {
            Ty::Boolean => value == 0.0 || value == 1.0,
            Ty::UInt64 => !value.is_nan(),
            Ty::Int32 | Ty::Float64 => true,
        };
        if !values.iter().all(|&value| byte_ok(value)) {
            return Err(None);
        }
        let states_settable =
            self.interface().is_me() && matches!(state, EventMode | ContinuousTimeMode);
        let mut next = self.model.values;
        let mut x = self.model.x;
        let mut states_set = false;
        // The validity of the last value of each state in the call, and whether an earlier one
        // was bad.
        let mut state_valid = [true; NX];
        let mut overwritten_bad = false;
        for (v, &value) in vars.iter().zip(values) {
            let valid = match ty {
                Ty::Boolean => true,
                Ty::Int32 | Ty::UInt64 => {
                    value.is_finite() && value.fract() == 0.0 && value >= v.min && value <= v.max
                }
                Ty::Float64 => value.is_finite() && value >= v.min && value <= v.max,
            };
            if let (true, Some(i)) = (states_settable, me_state(v.vr)) {
                overwritten_bad |= !state_valid[i];
                state_valid[i] = valid;
                x[i] = value;
                states_set = true;
                continue;
            }
            if !settable(v.kind, state) {
                return Err((state == ConfigurationMode).then_some(CONFIGURATION_RULE));
            }
            if !valid {
                return Err(None);
            }
            next[v.vr as usize] = value;
        }
        // A bad value of a state is refused even when a later value in the call replaces it,
        // as for any other variable.
        if overwritten_bad {
            return Err(None);
        }
        // States set with fmi3SetFloat64: as fmi3SetContinuousStates, a tangent vector with a
        // direction and a finite norm.
        let norm = x[2].hypot(x[3]);
        if !state_valid.iter().all(|&v| v) || states_set && (norm == 0.0 || !norm.is_finite()) {
            return Err(None);
        }
        // While Co-Simulation runs, values for which RK4 is unstable are refused at the set.
        let running_cs = !self.interface().is_me() && state.running();
        let changed = next
            .iter()
            .zip(&self.model.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        if running_cs && changed && !rk4_stable(&next) {
            return Err(Some("is unstable"));
        }
        Ok(Next { values: next, x })
    }

    fn saved_now(&self) -> Saved {
        let mirror = match &self.mirror {
            Some(fmu2) if self.model.mirror.synced => {
                let mut state = null_mut();
                // SAFETY: see the file comment.
                assert_eq!(unsafe { fmi2::fmi2GetFMUstate(fmu2.c, &mut state) }, 0);
                Some(state as usize)
            }
            _ => None,
        };
        Saved {
            model: self.model.clone(),
            observed: self.observe(),
            mirror,
        }
    }

    /// fmi3SetFMUState accepted: the saved model, and the mirror's state of the same time.
    fn restore(&mut self, saved: Saved) -> Outcome {
        let mut model = saved.model.clone();
        model.events_from_now();
        if !model.interface.is_me() {
            model.last_step = None;
            model.mirror.last = None;
            match (saved.mirror, &self.mirror) {
                (Some(state), Some(fmu2)) => {
                    assert_eq!(
                        fmi2::fmi2SetFMUstate(fmu2.c, state as fmi2::fmi2FMUstate),
                        0,
                        "{}: the FMI 2.0 mirror",
                        self.context
                    );
                }
                _ => model.mirror.synced = false,
            }
        }
        self.model = model;
        Outcome::Restored(Box::new(saved.observed.restored()))
    }

    fn handle_value(&self, h: Handle) -> fmi3FMUState {
        match h {
            Handle::Slot(i) => self.slots[i],
            Handle::Stale(i) if !self.stale.is_empty() => self.stale[i % self.stale.len()],
            Handle::Stale(_) | Handle::Garbage => 0x1000 as fmi3FMUState,
            Handle::Foreign => self.foreign,
            Handle::Null => null_mut(),
        }
    }

    // ---- Model Exchange ---------------------------------------------------------------------------

    /// fmi3UpdateDiscreteStates: in Model Exchange one pass (never another iteration): the
    /// region of x is taken, the tangent vector renormalised by a power of two if its norm left
    /// [2^-8, 2^8], the Lyapunov estimate started at lyapunovStart (announced as the next time
    /// event until then); in Co-Simulation nothing to do (the simulator switched the branch at
    /// the located contact already).
    fn update_discrete_states(&mut self, null: bool) -> Outcome {
        let c = self.c();
        let expect = ok_if(self.model.state == EventMode);
        let mut flags = [7u8; 5];
        let mut next = f64::NAN;
        let status = {
            let [a, b, d, e, g] = &mut flags;
            let pointers: [*mut u8; 5] = if null {
                [null_mut(); 5]
            } else {
                [a, b, d, e, g]
            };
            let next_pointer = if null {
                null_mut()
            } else {
                &mut next as *mut f64
            };
            self.call("fmi3UpdateDiscreteStates", expect, || unsafe {
                fmi3UpdateDiscreteStates(
                    c,
                    pointers[0],
                    pointers[1],
                    pointers[2],
                    pointers[3],
                    pointers[4],
                    next_pointer,
                )
            })
        };
        if status != OK {
            return Outcome::Refused;
        }
        let context = self.context.clone();
        if !null {
            assert!(flags.iter().all(|&f| f <= 1), "{context}: {flags:?}");
            assert_eq!(
                [flags[0], flags[1], flags[2]],
                [0, 0, 0],
                "{context}: discreteStatesNeedUpdate, terminateSimulation, nominalsChanged"
            );
        }
        if !self.interface().is_me() {
            if !null {
                assert_eq!([flags[3], flags[4]], [0, 0], "{context}: Co-Simulation");
            }
            return Outcome::Unchanged;
        }
        // Renormalisation of the tangent vector, read back.
        let old = self.model.x;
        let norm = old[2].hypot(old[3]);
        let mut new = [f64::NAN; NX];
        // SAFETY: see the file comment.
        assert_eq!(
            unsafe { fmi3GetContinuousStates(c, new.as_mut_ptr(), NX) },
            OK
        );
        let changed = new.map(f64::to_bits) != old.map(f64::to_bits);
        if !null {
            assert_eq!(
                flags[3], changed as u8,
                "{context}: valuesOfContinuousStatesChanged"
            );
        }
        if let Some(expected) = tangent_out_of_range(norm) {
            assert_eq!(
                changed, expected,
                "{context}: renormalised with |tangent| = {norm}"
            );
        }
        if changed {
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
        self.model.regions = regions_near(self.model.x[0], self.model.b());
        let (known, running, waiting) = self.model.lyapunov_event();
        if null {
            self.model.lyapunov = match known {
                Some(true) => running,
                Some(false) => waiting,
                None => Lyapunov::Unknown,
            };
            return Outcome::Changed;
        }
        let defined = flags[4];
        if let Some(known) = known {
            assert_eq!(
                defined, !known as u8,
                "{context}: nextEventTimeDefined at t = {} with lyapunovStart = {} ({:?})",
                self.model.time, self.model.values[LYAPUNOV_START], self.model.lyapunov
            );
        }
        if defined == 1 {
            assert_eq!(
                next.to_bits(),
                self.model.values[LYAPUNOV_START].to_bits(),
                "{context}: the next time event is lyapunovStart"
            );
            self.model.lyapunov = waiting;
        } else {
            self.model.lyapunov = running;
        }
        Outcome::Changed
    }

    fn completed_integrator_step(&mut self, null: bool) -> Outcome {
        let c = self.c();
        let expect = if !self.interface().is_me() {
            Expect::Error(Some(ME_FUNCTION))
        } else {
            ok_if(self.model.state == ContinuousTimeMode && !null)
        };
        let (mut enter, mut terminate) = (7u8, 7u8);
        let pointers = if null {
            (null_mut(), &mut terminate as *mut u8)
        } else {
            (&mut enter as *mut u8, &mut terminate as *mut u8)
        };
        let status = self.call("fmi3CompletedIntegratorStep", expect, || unsafe {
            fmi3CompletedIntegratorStep(c, 1, pointers.0, pointers.1)
        });
        if status == OK {
            let m = &mut self.model;
            if let Some(previous) = m.last_completed {
                m.earliest = m.earliest.max(previous);
            }
            m.last_completed = Some(m.time);
            let m = &self.model;
            let region = only(m.regions).expect("the region is known in continuous time");
            let norm = m.x[2].hypot(m.x[3]);
            let needed = any_of(&[
                clearly_in(region, m.x[0], m.b()).map(|inside| !inside),
                tangent_out_of_range(norm),
            ]);
            assert_eq!(terminate, 0, "{}: terminateSimulation", self.context);
            assert!(enter <= 1, "{}: enterEventMode = {enter}", self.context);
            if let Some(needed) = needed {
                assert_eq!(
                    enter,
                    needed as u8,
                    "{}: enterEventMode at x = {:?}, {region:?}, b = {}",
                    self.context,
                    m.x,
                    m.b()
                );
            }
        }
        self.refuse_or(status, Outcome::Unchanged)
    }

    fn set_time(&mut self, value: TimeValue) -> Outcome {
        let c = self.c();
        let m = &self.model;
        let horizon = m.stop_time.map_or(60.0, |stop| stop - m.start_time);
        let not_before_start = |t: f64| t.max(m.start_time);
        let t = match value {
            TimeValue::Span(u) => m.start_time + u * horizon,
            TimeValue::Ahead(h) => m.time + h,
            TimeValue::AtLyapunovStart(k) => {
                let start = m.values[LYAPUNOV_START];
                not_before_start(start + k as f64 * 1e-13 * start.abs().max(1.0))
            }
            TimeValue::BeforeStart => m.start_time - 1.0,
            TimeValue::NaN => f64::NAN,
            TimeValue::Inf => INF,
            TimeValue::NegInf => -INF,
        };
        // §3.2.1: not before startTime, the last fmi3EnterEventMode (here also the end of
        // initialization and a restored state's time) and the second-last completed integrator
        // step. Times past the stop time are accepted by design (integrators evaluate past the
        // end and interpolate).
        let expect = if !self.interface().is_me() {
            Expect::Error(Some(ME_FUNCTION))
        } else if !matches!(m.state, EventMode | ContinuousTimeMode) {
            Expect::Error(Some("not allowed in state"))
        } else if !t.is_finite() {
            Expect::Error(Some("time must be finite"))
        } else if t < m.start_time {
            Expect::Error(Some("is before the start time"))
        } else if t < m.earliest {
            Expect::Error(Some(TIME_HISTORY))
        } else {
            Expect::Ok
        };
        let status = self.call("fmi3SetTime", expect, || fmi3SetTime(c, t));
        if status == OK {
            self.model.time = t;
        }
        self.refuse_or(status, Outcome::Changed)
    }

    /// The continuous states of an fmi3SetContinuousStates call.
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
            Tangent::Zero => [0.0, 0.0],
            Tangent::Keep if m.state.running() => [m.x[2], m.x[3]],
            Tangent::Keep => initial_tangent(),
        };
        let mut states = [x, v, tangent[0], tangent[1]];
        if let Some((i, kind)) = s.bad {
            states[i] = [f64::NAN, INF, -INF][kind as usize];
        }
        states
    }

    fn set_continuous_states(&mut self, s: &States, count: Count, is_null: bool) -> Outcome {
        let c = self.c();
        let x = self.states(s);
        let n = count.of(NX);
        let zero_tangent = x[2] == 0.0 && x[3] == 0.0;
        let expect = if !self.interface().is_me() {
            Expect::Error(Some(ME_FUNCTION))
        } else {
            one_fault(&[
                (
                    self.model.state != ContinuousTimeMode,
                    "not allowed in state",
                ),
                (is_null && n > 0, "continuousStates is NULL"),
                (n != NX, "values announced, this model has 4"),
                (s.bad.is_some() && !is_null, "must be finite"),
                (
                    zero_tangent && s.bad.is_none() && !is_null,
                    "has no direction",
                ),
            ])
        };
        let mut array = [0.0; NX + 1];
        array[..NX].copy_from_slice(&x);
        let pointer = if is_null { null() } else { array.as_ptr() };
        let status = self.call("fmi3SetContinuousStates", expect, || unsafe {
            fmi3SetContinuousStates(c, pointer, n)
        });
        if status == OK {
            self.model.x = x;
        }
        self.refuse_or(status, Outcome::Changed)
    }

    fn get_vector(&mut self, which: Vector, count: Count, null: bool) -> Outcome {
        let c = self.c();
        let state = self.model.state;
        let (function, name, n) = match which {
            Vector::ContinuousStates => ("fmi3GetContinuousStates", "continuousStates is NULL", NX),
            Vector::Derivatives => (
                "fmi3GetContinuousStateDerivatives",
                "derivatives is NULL",
                NX,
            ),
            Vector::EventIndicators => ("fmi3GetEventIndicators", "eventIndicators is NULL", NI),
            Vector::Nominals => ("fmi3GetNominalsOfContinuousStates", "nominals is NULL", NX),
        };
        let count = count.of(n);
        let expect = if !self.interface().is_me() {
            Expect::Error(Some(ME_FUNCTION))
        } else {
            one_fault(&[
                (null && count > 0, name),
                (
                    !allowed(Function::Vectors, self.interface(), state),
                    "not allowed in state",
                ),
                (count != n, "values announced"),
            ])
        };
        let mut out = [f64::NAN; NX + 1];
        let pointer = if null { null_mut() } else { out.as_mut_ptr() };
        let status = self.call(function, expect, || unsafe {
            match which {
                Vector::ContinuousStates => fmi3GetContinuousStates(c, pointer, count),
                Vector::Derivatives => fmi3GetContinuousStateDerivatives(c, pointer, count),
                Vector::EventIndicators => fmi3GetEventIndicators(c, pointer, count),
                Vector::Nominals => fmi3GetNominalsOfContinuousStates(c, pointer, count),
            }
        });
        if status == OK {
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

    // ---- Co-Simulation ----------------------------------------------------------------------------

    fn point(&self, point: Point) -> f64 {
        let t = self.model.time;
        match point {
            Point::Current => t,
            Point::Within => t + 1e-12 * t.abs().max(1.0),
            Point::Off(delta) => t + delta,
            Point::NaN => f64::NAN,
        }
    }

    fn size(&self, size: Size, point: f64) -> f64 {
        let m = &self.model;
        let h = m.sub_step();
        match size {
            Size::SubSteps(k) => k as f64 * h,
            Size::ToGrid(k) => {
                let next = ((m.time - m.start_time) / h).floor() + 1.0 + k as f64;
                m.start_time + next * h - point
            }
            Size::Periods(f) => f * m.period(),
            Size::Tiny => 1e-15 * point.abs().max(1.0),
            Size::PastStop => m.stop_time.map_or(30.0, |stop| stop - point + 1.0),
            Size::Bad(value) => value,
        }
    }

    /// fmi3DoStep(point, h): the status, the model's time and the mirror, and the outcome.
    fn do_step(&mut self, point: f64, h: f64) -> (StepOut, Outcome) {
        let c = self.c();
        let m = &self.model;
        let t = m.time;
        let target = point + h;
        let stop = m.stop_time;
        let past_stop = stop.map(|stop| {
            let margin = 1e-6 * stop.abs().max(1.0);
            if target > stop + margin {
                Some(true)
            } else if target < stop - margin {
                Some(false)
            } else {
                None
            }
        });
        let off = !point.is_finite() || (point - t).abs() > 1e-9 * t.abs().max(1.0);
        let bad_size = !h.is_finite() || h <= 0.0;
        let mut expect = if self.interface().is_me() {
            Expect::Error(Some(CS_FUNCTION))
        } else {
            one_fault(&[
                (m.state != StepMode, "not allowed in state"),
                (
                    bad_size,
                    "communicationStepSize must be positive and finite",
                ),
                (off, "does not match the instance time"),
                (past_stop == Some(Some(true)), "after stopTime"),
            ])
        };
        if expect == Expect::Ok && past_stop == Some(None) {
            expect = Expect::Either;
        }
        // Undamped motion can grow without bound (parametric resonance): a step whose state
        // would not be finite is undone and refused (documented).
        if expect == Expect::Ok {
            expect = Expect::OkOr("the step was undone");
        }
        let (x_before, b) = (self.fmu.f64(12), m.b());
        let mut out = StepOut {
            status: OK,
            event_handling_needed: 7,
            terminate: 7,
            early_return: 7,
            last_successful_time: f64::NAN,
        };
        out.status = self.call("fmi3DoStep", expect, || unsafe {
            fmi3DoStep(
                c,
                point,
                h,
                0,
                &mut out.event_handling_needed,
                &mut out.terminate,
                &mut out.early_return,
                &mut out.last_successful_time,
            )
        });
        if out.status != OK {
            return (out, Outcome::Refused);
        }
        let context = self.context.clone();
        let Interface::Cs {
            event_mode_used,
            early_return_allowed,
        } = self.interface()
        else {
            unreachable!("refused in Model Exchange")
        };
        let last = out.last_successful_time;
        assert_eq!(out.terminate, 0, "{context}: terminateSimulation");
        assert_eq!(
            last.to_bits(),
            self.fmu.f64(0).to_bits(),
            "{context}: lastSuccessfulTime is the time"
        );
        let gap = |x: f64| (x - b).abs().min((x + b).abs()) / b.max(1.0);
        let x_after = self.fmu.f64(12);
        // A located crossing is as precise as the time can be: |v|·(rounding of t).
        let resolution = 1e-9 + 1e3 * self.fmu.f64(13).abs() * f64::EPSILON * last_abs(t);
        let scale = target.abs().max(1.0);
        if out.early_return == 1 {
            assert!(early_return_allowed, "{context}: early return not allowed");
            // (At the communication point itself when the crossing is closer to it than the
            // time's resolution: FMI 3.0.2 §4.2.1 allows that.)
            assert!(
                last >= t && last < target,
                "{context}: returned early at {last}"
            );
            assert!(
                gap(x_after) < resolution,
                "{context}: returned early at {last}, x = {x_after}, off the contact boundaries ±{b}"
            );
            assert_eq!(
                out.event_handling_needed, event_mode_used as u8,
                "{context}: eventHandlingNeeded"
            );
            let mirror = &mut self.model.mirror;
            if mirror.pending.is_none() && mirror.time.to_bits() == t.to_bits() {
                mirror.pending = Some((point, h));
            }
        } else {
            assert_eq!(out.early_return, 0, "{context}: earlyReturn");
            assert_eq!(
                out.event_handling_needed, 0,
                "{context}: eventHandlingNeeded"
            );
            // The end is the target, within rounding (and the FMU's tolerance of the point).
            let slack = self.model.time_slack.max((point - t).abs());
            self.model.time_slack = slack;
            let tolerance = 1e-12 * scale + 2.0 * slack;
            assert!(
                (last - target).abs() <= tolerance || (h < 1e-12 * scale && last == t),
                "{context}: the step to {target} ended at {last}"
            );
            // Without an early return no contact changed strictly inside the step (but with
            // b = 0, where both branches of f are the same line and there is no kink to locate).
            if early_return_allowed
                && b > 0.0
                && gap(x_before) > resolution
                && gap(x_after) > resolution
            {
                assert_eq!(
                    Region::of(x_before, b),
                    Region::of(x_after, b),
                    "{context}: the contact changed inside a step that did not return early \
                     (x {x_before} -> {x_after}, b = {b})"
                );
            }
            self.mirror_step(point, h, last);
        }
        // A step whose end is after the instance time integrates (and clears the record of the
        // last step), even when the end rounds back to the same time.
        if target > t {
            self.model.last_step = Some((t, last));
        }
        self.model.time = last;
        (out, Outcome::Changed)
    }

    /// The FMI 2.0 mirror follows a step of the FMI 3.0 instance that reached its end.
    fn mirror_step(&mut self, point: f64, h: f64, last: f64) {
        let m = &mut self.model;
        let Some(fmu2) = &self.mirror else { return };
        if !m.mirror.synced {
            return;
        }
        let mirror_start = m.mirror.time;
        let (call, exact) = match m.mirror.pending.take() {
            // The same call as the FMI 3.0 instance got.
            None => ((point, h), m.mirror.exact),
            // The call the FMI 3.0 instance got first, and it reached that end after early
            // returns: the early returns split the sub-steps where the step without them splits
            // them too (at the located crossings); the results can differ in the last bits (see
            // `early_returns_change_results_in_the_last_bits_at_most`).
            Some((p0, h0)) if ((p0 + h0) - last).abs() <= 1e-12 * last_abs(last) => {
                ((p0, h0), false)
            }
            // Another step after an early return: a partial sub-step more, another result.
            Some(_) => {
                m.mirror.synced = false;
                return;
            }
        };
        if call.1 > 0.0 {
            assert_eq!(
                fmi2::fmi2DoStep(fmu2.c, call.0, call.1, 1),
                0,
                "{}: the FMI 2.0 mirror's step {call:?}: {}",
                self.context,
                fmu2.last_error_any()
            );
        }
        let mut time = f64::NAN;
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(
                fmi2::fmi2GetRealStatus(fmu2.c, fmi2::fmi2LastSuccessfulTime, &mut time),
                0
            );
        }
        m.mirror.exact = exact && time.to_bits() == last.to_bits();
        if time.to_bits() != last.to_bits() {
            // Rounding of the end of a chain of early returns, off the grid.
            assert!(
                (time - last).abs() <= 1e-12 * last_abs(last),
                "{}: the FMI 2.0 mirror is at {time}, the FMI 3.0 instance at {last}",
                self.context
            );
            m.mirror.synced = false;
        }
        if call.0 + call.1 > mirror_start {
            m.mirror.last = Some((mirror_start, time));
        }
        m.mirror.time = time;
    }

    /// As an importer does: fmi3DoStep to the end, through Event Mode after each early return
    /// (if `events` and eventHandlingNeeded).
    fn step_to(&mut self, size: Size, events: bool) -> Outcome {
        let point = self.model.time;
        let h = self.size(size, point);
        let target = point + h;
        let (mut out, outcome) = self.do_step(point, h);
        if out.status != OK {
            return outcome;
        }
        let c = self.c();
        let mut standing = 0;
        let mut previous = point;
        for _ in 0..1000 {
            if out.early_return != 1 {
                break;
            }
            // An early return that did not advance is allowed, but the next step must.
            standing = if self.model.time == previous {
                standing + 1
            } else {
                0
            };
            previous = self.model.time;
            assert!(
                standing < 2,
                "{}: no progress after early returns",
                self.context
            );
            if events && out.event_handling_needed == 1 {
                self.call("fmi3EnterEventMode", Expect::Ok, || fmi3EnterEventMode(c));
                self.model.state = EventMode;
                self.update_discrete_states(false);
                self.call("fmi3EnterStepMode", Expect::Ok, || fmi3EnterStepMode(c));
                self.model.state = StepMode;
            }
            let t = self.model.time;
            out = self.do_step(t, target - t).0;
            if out.status != OK {
                // The motion blew up (undone and refused, as documented).
                return Outcome::Changed;
            }
        }
        assert_eq!(out.early_return, 0, "{}: 1000 early returns", self.context);
        Outcome::Changed
    }

    // ---- the rest ----------------------------------------------------------------------------------

    /// noSetFMUStatePriorToCurrentPoint is an fmi3Boolean: a byte other than 0 and 1 is refused,
    /// and nothing changes.
    fn non_boolean(&mut self, completed_step: bool, byte: u8) -> Outcome {
        let c = self.c();
        let (me, state, t) = (self.interface().is_me(), self.model.state, self.model.time);
        let (function, legal) = if completed_step {
            (
                "fmi3CompletedIntegratorStep",
                me && state == ContinuousTimeMode,
            )
        } else {
            ("fmi3DoStep", !me && state == StepMode)
        };
        // (Otherwise also refused for the state or the interface: either message will do.)
        let expect = Expect::Error(
            legal.then_some("noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True"),
        );
        let (mut a, mut b, mut d, mut last) = (7u8, 7u8, 7u8, f64::NAN);
        self.call(function, expect, || unsafe {
            if completed_step {
                fmi3CompletedIntegratorStep(c, byte, &mut a, &mut b)
            } else {
                fmi3DoStep(
                    c,
                    t,
                    self.model.sub_step(),
                    byte,
                    &mut a,
                    &mut b,
                    &mut d,
                    &mut last,
                )
            }
        });
        assert_eq!(
            (a, b, d, last.to_bits()),
            (7, 7, 7, f64::NAN.to_bits()),
            "{}: a refused call wrote its outputs",
            self.context
        );
        Outcome::Refused
    }

    fn refused(&mut self, which: Refused) -> Outcome {
        let c = self.c();
        let me = self.interface().is_me();
        let (vr, known, seed, mut out) = (15u32, 11u32, 1.0, 0.0);
        let setters_allowed = allowed(Function::SetOther, self.interface(), self.model.state);
        let float_setters_allowed =
            allowed(Function::SetFloat64, self.interface(), self.model.state);
        if let Refused::Float32 = which {
            // No value references: fine where fmi3SetFloat64 is allowed.
            self.call("fmi3SetFloat32", ok_if(float_setters_allowed), || unsafe {
                fmi3SetFloat32(c, null(), 0, null(), 0)
            });
        }
        // SAFETY: see the file comment.
        let (name, phrase, status) = unsafe {
            match which {
                Refused::DirectionalDerivative => (
                    "fmi3GetDirectionalDerivative",
                    "providesDirectionalDerivatives",
                    fmi3GetDirectionalDerivative(c, &vr, 1, &known, 1, &seed, 1, &mut out, 1),
                ),
                Refused::AdjointDerivative => (
                    "fmi3GetAdjointDerivative",
                    "providesAdjointDerivatives",
                    fmi3GetAdjointDerivative(c, &vr, 1, &known, 1, &seed, 1, &mut out, 1),
                ),
                Refused::Clock => (
                    "fmi3GetClock",
                    "no Clock variables",
                    fmi3GetClock(c, &1, 1, &mut 0),
                ),
                Refused::Interval => (
                    "fmi3GetIntervalDecimal",
                    "no clocks",
                    fmi3GetIntervalDecimal(c, &1, 1, &mut out, &mut 0),
                ),
                Refused::Shift => (
                    "fmi3SetShiftDecimal",
                    "no clocks",
                    fmi3SetShiftDecimal(c, &1, 1, &0.5),
                ),
                Refused::VariableDependencies => (
                    "fmi3GetNumberOfVariableDependencies",
                    "variable dependencies",
                    fmi3GetNumberOfVariableDependencies(c, 15, &mut 0),
                ),
                Refused::OutputDerivatives => (
                    "fmi3GetOutputDerivatives",
                    if me {
                        CS_FUNCTION
                    } else {
                        "output derivatives are not provided"
                    },
                    fmi3GetOutputDerivatives(c, &vr, 1, &1, &mut out, 1),
                ),
                Refused::ActivateModelPartition => (
                    "fmi3ActivateModelPartition",
                    if me {
                        CS_FUNCTION
                    } else {
                        "Scheduled Execution"
                    },
                    fmi3ActivateModelPartition(c, 1, self.model.time),
                ),
                Refused::Binary if setters_allowed => (
                    "fmi3SetBinary",
                    "no Binary variables",
                    fmi3SetBinary(c, &1, 1, &1, &[7u8].as_ptr(), 1),
                ),
                Refused::Binary => (
                    "fmi3GetBinary",
                    "no Binary variables",
                    fmi3GetBinary(c, &1, 1, &mut 0, &mut null(), 1),
                ),
                // fmi3SetFloat32 follows fmi3SetFloat64's states (Float32 can be continuous).
                Refused::Float32 if float_setters_allowed => (
                    "fmi3SetFloat32",
                    "no Float32 variables",
                    fmi3SetFloat32(c, &1, 1, &0.5, 1),
                ),
                Refused::Float32 => (
                    "fmi3GetFloat32",
                    "no Float32 variables",
                    fmi3GetFloat32(c, &1, 1, &mut 0.0, 1),
                ),
                Refused::String => (
                    "fmi3GetString",
                    "no String variables",
                    fmi3GetString(c, &1, 1, &mut null(), 1),
                ),
            }
        };
        self.after_refused(name, phrase, status)
    }

    /// Check a call made already: refused with a message naming it and containing `phrase`.
    fn after_refused(&self, name: &str, phrase: &str, status: fmi3Status) -> Outcome {
        let log = self.fmu.log.lock().unwrap();
        let (s, _, message) = log.last().cloned().unwrap_or_default();
        assert_eq!(status, ERROR, "{}: {name} returned {status}", self.context);
        assert!(
            s == ERROR && message.starts_with(&format!("{name}: ")) && message.contains(phrase),
            "{}: {name}: logged {message:?}, expected \"{phrase}\"",
            self.context
        );
        Outcome::Refused
    }
}

fn last_abs(t: f64) -> f64 {
    t.abs().max(1.0)
}

/// An instance at t = 0.7 in Continuous-Time Mode or Step Mode.
fn running_instance(interface: Interface) -> Fmu3 {
    let f = Fmu3::new(interface);
    let mut flags = [0u8; 5];
    let [a, b, d, e, g] = &mut flags;
    let (mut next, mut last) = (0.0, 0.0);
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        match interface {
            Interface::Me => {
                assert_eq!(fmi3UpdateDiscreteStates(f.c, a, b, d, e, g, &mut next), OK);
                assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK);
                assert_eq!(fmi3SetTime(f.c, 0.7), OK);
            }
            Interface::Cs {
                event_mode_used, ..
            } => {
                if event_mode_used {
                    assert_eq!(fmi3UpdateDiscreteStates(f.c, a, b, d, e, g, &mut next), OK);
                    assert_eq!(fmi3EnterStepMode(f.c), OK);
                }
                let (mut x, mut y, mut z) = (0, 0, 0);
                assert_eq!(
                    fmi3DoStep(f.c, 0.0, 0.7, 0, &mut x, &mut y, &mut z, &mut last),
                    OK
                );
            }
        }
    }
    f
}

/// fmi3Get* of this type: allowed in every state (the documented leniency); every value
/// reference must be one of a scalar variable of that type.
fn get_expect(ty: Ty, refs: &[u32]) -> Expect {
    ok_if(
        refs.iter()
            .all(|&vr| var(vr).is_some_and(|v| v.ty == ty && !v.array)),
    )
}

fn reseal(blob: &mut [u8]) {
    let n = blob.len() - 8;
    let checksum = gearpair::core::checksum::fnv1a_64(&blob[..n]).to_le_bytes();
    blob[n..].copy_from_slice(&checksum);
}

fn damaged(blob: &[u8], damage: Damage) -> Vec<u8> {
    let mut bytes = blob.to_vec();
    let n = bytes.len();
    match damage {
        Damage::None => {}
        Damage::Truncate(fraction) => bytes.truncate(((n as f64 * fraction) as usize).min(n - 1)),
        Damage::FlipBit(at, bit) => bytes[((n as f64 * at) as usize).min(n - 1)] ^= 1 << bit,
        Damage::Extend(byte) => bytes.push(byte),
        Damage::OtherVersion => {
            bytes[8] = 3;
            reseal(&mut bytes);
        }
        Damage::OtherModel => {
            bytes[17] ^= 0x04;
            reseal(&mut bytes);
        }
    }
    bytes
}

fn config() -> ProptestConfig {
    ProptestConfig {
        // 256 cases unless PROPTEST_CASES says otherwise (read by ProptestConfig::default()).
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

#[test]
fn random_model_exchange_call_sequences_follow_the_fmi3_state_machine() {
    common::property(
        "state_machine_fmi3 ME",
        config(),
        me_sequence(),
        |ops| ops.len(),
        |ops| Runner::new(Interface::Me).run(&ops),
    );
}

#[test]
fn random_co_simulation_call_sequences_follow_the_fmi3_state_machine() {
    common::property(
        "state_machine_fmi3 CS",
        config(),
        cs_sequence(),
        |(_, ops)| ops.len(),
        |(interface, ops)| Runner::new(interface).run(&ops),
    );
}

// ---- plain tests --------------------------------------------------------------------------------

/// The table here is the model's: names, value references, types, causalities, start values and
/// limits (FMI 3.0 serves every row; `time` is value reference 0).
#[test]
fn the_reference_table_is_the_model_description() {
    use gearpair::core::variables::{Causality, Initial, Start, VarType, Variability};
    use gearpair::models::gear_pair::VARIABLES;
    assert_eq!(
        VARIABLES.len(),
        VARS.len() - 1,
        "a row was added: extend VARS"
    );
    for (mine, theirs) in VARS[1..].iter().zip(VARIABLES) {
        let kind = match (theirs.causality, theirs.variability, theirs.initial) {
            (Causality::Parameter, Variability::Fixed, _) => Kind::FixedParameter,
            (Causality::Parameter, Variability::Tunable, _) => Kind::TunableParameter,
            (Causality::StructuralParameter, _, _) => Kind::StructuralParameter,
            (Causality::Input, Variability::Continuous, _) => Kind::Input,
            (Causality::Output, _, Some(Initial::Exact)) => Kind::ExactOutput,
            (Causality::Output, _, _) => Kind::CalculatedOutput,
            (Causality::Local, _, _) => Kind::CalculatedLocal,
            other => panic!("unexpected combination {other:?}"),
        };
        let ty = match theirs.start.var_type() {
            VarType::Real => Ty::Float64,
            VarType::Integer => Ty::Int32,
            VarType::Boolean => Ty::Boolean,
            VarType::UInt64 => Ty::UInt64,
        };
        let start = match theirs.start {
            Start::Real(x) => x,
            Start::Integer(i) => i as f64,
            Start::Boolean(b) => b as i32 as f64,
            Start::UInt64(u) => u as f64,
            Start::None(_) => f64::NAN,
        };
        // Outputs and locals that are calculated are the same to the state machine.
        let same_kind = mine.kind == kind || mine.kind.calculated() && kind.calculated();
        assert!(
            mine.vr == theirs.value_reference
                && mine.name == theirs.name
                && mine.ty == ty
                && same_kind
                && mine.array == (theirs.dimension == Some(31)),
            "{mine:?} is {theirs:?}"
        );
        assert_eq!(start.to_bits(), mine.start.to_bits(), "{}", mine.name);
        if !kind.calculated() && ty != Ty::Boolean {
            assert_eq!(theirs.min.unwrap_or(-INF), mine.min, "{}", mine.name);
            assert_eq!(theirs.max.unwrap_or(INF), mine.max, "{}", mine.name);
        }
    }
}

/// The RK4 stability test here agrees with the FMU where it matters: at the values the
/// sequences use, and at both sides of the limits of the default parameters.
#[test]
fn rk4_stability_is_decided_with_a_margin() {
    let mut values = [f64::NAN; NV];
    for v in &VARS {
        values[v.vr as usize] = v.start;
    }
    assert!(rk4_stable(&values));
    values[STEPS] = 1.0;
    assert!(!rk4_stable(&values), "h = 2π");
    values[STEPS] = 3.0;
    assert!(
        rk4_stable(&values),
        "h = 2π/3 (the FMU's advice for the default values)"
    );
    // Every combination the sequences can make is clearly stable or clearly unstable: the
    // decision does not change when h moves by 5 %.
    for &xi in moderate(1) {
        for &eps in moderate(2) {
            for &omega in moderate(6) {
                for steps in [20.0, 50.0, 200.0] {
                    values[XI] = xi;
                    values[EPS] = eps;
                    values[STEPS] = steps;
                    let decision = {
                        values[OMEGA] = omega;
                        rk4_stable(&values)
                    };
                    for factor in [0.95, 1.05] {
                        values[OMEGA] = omega * factor;
                        assert_eq!(
                            rk4_stable(&values),
                            decision,
                            "xi {xi} eps {eps} omega {omega} steps {steps}"
                        );
                    }
                }
            }
        }
    }
}

/// By hand, through the reference model: Co-Simulation with event mode and early return, an FMU
/// state taken in the middle of a chain of early returns and restored, a serialized state, a
/// structural parameter set in Configuration Mode, calls refused in Event and Step Mode.
#[test]
fn a_co_simulation_run_by_hand() {
    let interface = Interface::Cs {
        event_mode_used: true,
        early_return_allowed: true,
    };
    let ops = vec![
        Op::EnterConfigurationMode,
        Op::SetUInt64(vec![(31, 3)]),
        Op::ExitConfigurationMode,
        Op::EnterInitializationMode {
            tolerance: None,
            start: 0.0,
            stop: StopTime::After(200.0),
        },
        Op::SetFloat64 {
            list: vec![(12, RealValue::Pick(1)), (13, RealValue::Pick(1))],
            extra_value: false,
        },
        Op::ExitInitializationMode,
        // In Event Mode: not again, no fmi3EvaluateDiscreteStates, no Model Exchange numbers.
        Op::EnterEventMode,
        Op::EvaluateDiscreteStates,
        Op::GetNumbers,
        Op::UpdateDiscreteStates { null: false },
        Op::EnterStepMode,
        Op::NonBoolean {
            completed_step: false,
            byte: 255,
        },
        Op::StepTo {
            size: Size::Periods(2.5),
            events: true,
        },
        Op::DoStep {
            point: Point::Current,
            size: Size::Periods(2.5),
        },
        Op::GetFMUState(0),
        Op::Serialize {
            slot: 0,
            short_buffer: false,
        },
        Op::StepTo {
            size: Size::ToGrid(60),
            events: false,
        },
        Op::SetFloat64 {
            list: vec![(1, RealValue::Pick(2))],
            extra_value: false,
        },
        Op::StepTo {
            size: Size::Periods(1.0),
            events: true,
        },
        Op::SetFMUState(Handle::Slot(0)),
        Op::StepTo {
            size: Size::ToGrid(4),
            events: true,
        },
        Op::Deserialize {
            blob: 1,
            damage: Damage::None,
            slot: 1,
        },
        Op::SetFMUState(Handle::Slot(1)),
        Op::Terminate,
        Op::Reset,
    ];
    Runner::new(interface).run(&ops);
}

/// By hand: the Model Exchange event loop through the reference model (a crossing into contact,
/// a renormalisation, the time event at lyapunovStart, an FMU state restored across it), with
/// fmi3SetTime refused before the last event and the states set with fmi3SetFloat64 at an event.
#[test]
fn a_model_exchange_run_by_hand() {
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
        Op::EnterInitializationMode {
            tolerance: None,
            start: 0.0,
            stop: StopTime::After(200.0),
        },
        // lyapunovStart = 5, b = 0.2
        Op::SetFloat64 {
            list: vec![(9, RealValue::Pick(1)), (3, RealValue::Pick(1))],
            extra_value: false,
        },
        Op::GetVector {
            which: Vector::Derivatives,
            count: Count::Exact,
            null: false,
        },
        Op::ExitInitializationMode,
        Op::UpdateDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        Op::GetFMUState(0),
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
            Tangent::Polar {
                log2_norm: -10.0,
                angle: 1.0,
            },
        ),
        Op::CompletedIntegratorStep { null: false },
        Op::EnterEventMode,
        Op::EnterEventMode,
        Op::UpdateDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        // Before the event at t = 1.5: refused; then the second-last step counts.
        Op::SetTime(TimeValue::Span(0.0)),
        Op::SetTime(TimeValue::AtLyapunovStart(0)),
        Op::CompletedIntegratorStep { null: false },
        Op::EnterEventMode,
        Op::UpdateDiscreteStates { null: true },
        Op::EvaluateDiscreteStates,
        // A reinitialisation: x = −0.3, tangentV = 0.5 (and Fext).
        Op::SetFloat64 {
            list: vec![
                (12, RealValue::Pick(2)),
                (21, RealValue::Pick(0)),
                (11, RealValue::Pick(1)),
            ],
            extra_value: false,
        },
        Op::UpdateDiscreteStates { null: false },
        Op::EnterContinuousTimeMode,
        Op::SetTime(TimeValue::Ahead(0.5)),
        Op::CompletedIntegratorStep { null: false },
        Op::SetTime(TimeValue::Ahead(0.5)),
        Op::CompletedIntegratorStep { null: false },
        Op::SetTime(TimeValue::Ahead(-0.25)),
        Op::SetTime(TimeValue::Ahead(-0.4)),
        Op::NonBoolean {
            completed_step: true,
            byte: 2,
        },
        Op::GetNumbers,
        Op::SetTime(TimeValue::Ahead(2.0)),
        Op::GetFloat64 {
            refs: vec![17, 33],
            extra: 0,
        },
        Op::SetFMUState(Handle::Slot(0)),
        Op::Terminate,
        Op::GetVector {
            which: Vector::ContinuousStates,
            count: Count::Exact,
            null: false,
        },
        Op::Reset,
    ];
    Runner::new(Interface::Me).run(&ops);
}

/// What the Co-Simulation comparison relies on, shown on one case: steps with early returns
/// at the located contact changes (here also from an off-grid communication point) end where
/// the same steps without early returns end, with the same values to the last bits (the step
/// without them splits its sub-steps at the same crossings; the stops change a rounding here
/// and there: here the tangent vector and lyapunov differ by 1 ulp, elsewhere x and v too).
#[test]
fn early_returns_change_results_in_the_last_bits_at_most() {
    let make = |early_return_allowed: bool| {
        let f = Fmu3::new(Interface::Cs {
            event_mode_used: false,
            early_return_allowed,
        });
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, -3.0, 0, 0.0), OK);
            assert_eq!(fmi3SetFloat64(f.c, &4, 1, &-0.5, 1), OK);
            assert_eq!(fmi3SetInt32(f.c, &8, 1, &20, 1), OK);
            assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        }
        f
    };
    let step_to = |f: &Fmu3, target: f64| {
        let mut returns = 0;
        loop {
            let t = f.f64(0);
            let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
            // SAFETY: see the file comment.
            let status = unsafe {
                fmi3DoStep(
                    f.c,
                    t,
                    target - t,
                    0,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
            };
            assert_eq!(status, OK);
            if early == 0 {
                return returns;
            }
            returns += 1;
        }
    };
    let (early, plain) = (make(true), make(false));
    let h = TAU / 20.0;
    let off_grid = -3.0 + 1.37 * TAU;
    let grid = -3.0 + (((off_grid + 3.0) / h).floor() + 1.0) * h;
    let mut returns = 0;
    for target in [-3.0 + 0.37 * TAU, off_grid, grid] {
        returns += step_to(&early, target);
        assert_eq!(step_to(&plain, target), 0);
        assert_eq!(early.f64(0).to_bits(), plain.f64(0).to_bits());
        for vr in [12, 13, 17, 20, 21] {
            let (a, b) = (early.f64(vr), plain.f64(vr));
            assert!(
                (a - b).abs() <= 1e-14 * b.abs(),
                "{vr} at {target}: {a} vs {b}"
            );
        }
    }
    assert!(returns >= 3, "{returns} early returns");
}
