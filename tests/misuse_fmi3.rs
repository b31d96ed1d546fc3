//! The FMI 3.0 misuse matrix: every call an importer might make wrongly on an FMI 3.0 instance of
//! any of the five models (GearPair, GearPairTorsional, Motor, Shaft, Load), instantiated for
//! Model Exchange or for Co-Simulation with each combination of eventModeUsed and
//! earlyReturnAllowed the model allows (eventModeUsed only with hasEventMode), in each
//! state it can be in (Instantiated, ConfigurationMode, InitializationMode, EventMode,
//! ContinuousTimeMode, StepMode, Terminated). Each case must
//!
//! * return fmi3Error (never fmi3Fatal),
//! * log an fmi3Error message that starts with "<functionName>: " and names the problem,
//! * leave every value that can be read bit for bit as it was: every variable of every type
//!   (`time`, arrays with all their elements), and in Model Exchange the continuous states, event
//!   indicators, derivatives, nominals and their numbers,
//! * leave the instance usable: a legal call afterwards succeeds.
//!
//! The state rules are written here from the standard, independently of `src/fmi3/state.rs`:
//! FMI 3.0.2 §2.3 (common states), §3.2 (Model Exchange), §4.2 (Co-Simulation) and the masks of
//! the Modelica Reference FMUs' `fmi3Functions.c`, with the leniencies that the FMU documents and
//! the Reference FMUs share (values may be read in every state; fmi3SetTime in Event Mode;
//! fmi3GetNumberOf* in every Model Exchange state), and one the FMU chose (fmi3SetTime past a
//! defined stop time, for integrators that evaluate beyond the end of the run). The matrix is
//! generated from that table: every function in every state (and interface) where the standard
//! forbids it; then the same table is
//! checked the other way, every function with legal arguments in every state where it is allowed
//! must succeed. Hand-written cases add NULL pointers, wrong counts (nValues counts array
//! elements), non-finite and out-of-range values, variables not settable in the state, the
//! independent variable, non-Boolean bytes, foreign, freed and damaged FMU states, bad steps and
//! times (fmi3SetTime before the last event), Model Exchange states set with fmi3SetFloat64.
//! The deviations from the standard these tests found are fixed; each has a regression test
//! near the end of this file ("found by these tests: ..., now ..."), and its cells are in the
//! matrix.
//!
//! Also here: the documented Co-Simulation semantics of early return and event mode
//! (`src/fmi3/api.rs`, `do_step`), NULL and stale instance handles, and instantiation misuse.
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance (or a
//! deliberately NULL, freed or foreign handle, which the FMU checks against its registry), with
//! pointers that are NULL or point to live locals of at least the announced lengths, and strings
//! that are NUL-terminated.

mod common;

use gearpair::core::variables::{VarType, Variable};
use gearpair::ffi::fmi3::*;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::rc::Rc;
use std::sync::Mutex;

const OK: fmi3Status = 0;
const ERROR: fmi3Status = 3;
const FATAL: fmi3Status = 4;

// ---- an FMI 3.0 instance, driven through the exported functions -----------------------------------

/// Log lines received by the test logger: (status, category, message).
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Model {
    GearPair,
    Torsional,
    Motor,
    Shaft,
    Load,
}
use Model::{GearPair, Load, Motor, Shaft, Torsional};

const ALL_MODELS: [Model; 5] = [GearPair, Torsional, Motor, Shaft, Load];
const GP: [Model; 1] = [GearPair];
const TO: [Model; 1] = [Torsional];
const MO: [Model; 1] = [Motor];
const SH: [Model; 1] = [Shaft];
const LO: [Model; 1] = [Load];
/// The models with continuous states and event indicators (and Integer and Boolean variables).
const GEARS: [Model; 2] = [GearPair, Torsional];
/// The models with continuous states.
const STATEFUL: [Model; 4] = [GearPair, Torsional, Shaft, Load];
/// The models without events: hasEventMode = false.
const EVENTLESS: [Model; 3] = [Motor, Shaft, Load];

impl Model {
    fn index(self) -> usize {
        match self {
            GearPair => 0,
            Torsional => 1,
            Motor => 2,
            Shaft => 3,
            Load => 4,
        }
    }

    fn token(self) -> String {
        gearpair::served::fmi3_tokens()[self.index()].clone()
    }

    /// The variables table (everything but `time`, value reference 0).
    fn variables(self) -> &'static [Variable] {
        gearpair::served::MODELS[self.index()].info.variables
    }

    fn nx(self) -> usize {
        [4, 6, 0, 2, 4][self.index()]
    }

    fn ni(self) -> usize {
        [2, 2, 0, 0, 0][self.index()]
    }

    /// hasEventMode and mightReturnEarlyFromDoStep.
    fn has_event_mode(self) -> bool {
        !EVENTLESS.contains(&self)
    }

    fn has_structural_parameters(self) -> bool {
        self == GearPair
    }

    /// A communication step (Co-Simulation) or a time increment (Model Exchange). Load's is
    /// 100 of its RK4 sub-steps (stepSize = 1e-5); Shaft integrates exactly.
    fn step(self) -> f64 {
        [1.5, 1e-4, 0.005, 0.005, 1e-3][self.index()]
    }

    fn stop(self) -> f64 {
        [100.0, 0.1, 0.1, 0.1, 0.1][self.index()]
    }

    /// A continuous input, and a legal value for it.
    fn input(self) -> (u32, &'static str, f64) {
        [
            (11, "Fext", 0.25),
            (14, "T1", 1.0),
            (4, "speed", 10.0),
            (3, "speedA", 10.0),
            (7, "driveTorque", 5.0),
        ][self.index()]
    }

    /// A tunable parameter, and a legal value for it.
    fn tunable(self) -> (u32, &'static str, f64) {
        [
            (1, "xi", 0.06),
            (8, "ch", 1500.0),
            (1, "stallTorque", 21.0),
            (1, "stiffness", 1500.0),
            (2, "coulombTorque", 1.0),
        ][self.index()]
    }

    /// A calculated output.
    fn calculated(self) -> (u32, &'static str) {
        [
            (15, "meshForce"),
            (20, "meshForce"),
            (5, "torque"),
            (6, "torque"),
            (11, "resistingTorque"),
        ][self.index()]
    }

    /// A continuous state (Model Exchange) and its index among the states, if the model has one.
    fn a_state(self) -> Option<(u32, &'static str, usize)> {
        [
            Some((13, "v", 1)),
            Some((17, "omega1", 1)),
            None,
            Some((5, "twist", 0)),
            Some((10, "speed", 1)),
        ][self.index()]
    }

    /// The first value reference of a variable of this type, if the model has one.
    fn first(self, ty: VarType) -> Vec<u32> {
        self.variables()
            .iter()
            .filter(|v| v.start.var_type() == ty && v.dimension.is_none())
            .map(|v| v.value_reference)
            .take(1)
            .collect()
    }

    /// Continuous states that fmi3SetContinuousStates accepts.
    fn legal_states(self) -> Vec<f64> {
        match self {
            GearPair => vec![0.8, -0.1, 0.6, 0.3],
            Torsional => vec![0.0; 6],
            Motor => vec![],
            Shaft => vec![0.01, 0.5],
            Load => vec![0.1, 2.0, 0.0, 0.0],
        }
    }
}

/// The placeholders of a message phrase, for `model`.
fn expand(text: &str, model: Model) -> String {
    let (nx, ni) = (model.nx(), model.ni());
    text.replace("{nx+1}", &(nx + 1).to_string())
        .replace("{nx-1}", &nx.saturating_sub(1).to_string())
        .replace("{nx}", &nx.to_string())
        .replace("{ni+1}", &(ni + 1).to_string())
        .replace("{ni}", &ni.to_string())
        .replace("{input}", model.input().1)
        .replace("{tunable}", model.tunable().1)
        .replace("{calculated}", model.calculated().1)
}

/// How an instance was instantiated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Me,
    Cs {
        event_mode: bool,
        early_return: bool,
    },
}

/// Co-Simulation without event mode and early return; with early return only; with event mode
/// only; with both.
const CS_PLAIN: Kind = Kind::Cs {
    event_mode: false,
    early_return: false,
};
const CS_EARLY: Kind = Kind::Cs {
    event_mode: false,
    early_return: true,
};
const CS_EVENTS: Kind = Kind::Cs {
    event_mode: true,
    early_return: false,
};
const CS_BOTH: Kind = Kind::Cs {
    event_mode: true,
    early_return: true,
};
const KINDS: [Kind; 5] = [Kind::Me, CS_PLAIN, CS_EARLY, CS_EVENTS, CS_BOTH];

impl Kind {
    fn is_me(self) -> bool {
        self == Kind::Me
    }

    /// Can the instance be in Event Mode?
    fn event_mode(self) -> bool {
        match self {
            Kind::Me => true,
            Kind::Cs { event_mode, .. } => event_mode,
        }
    }
}

/// The kinds an instance of `model` can be: Motor, Shaft and Load have no event mode, so
/// eventModeUsed = true is refused for them (see `models_without_events_refuse_event_mode_used`).
fn kinds_of(model: Model) -> Vec<Kind> {
    KINDS
        .into_iter()
        .filter(|k| {
            model.has_event_mode()
                || !matches!(
                    k,
                    Kind::Cs {
                        event_mode: true,
                        ..
                    }
                )
        })
        .collect()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Configuration,
    Initialization,
    Event,
    Continuous,
    Step,
    Terminated,
}
use Phase::*;

const PHASES: [Phase; 7] = [
    Instantiated,
    Configuration,
    Initialization,
    Event,
    Continuous,
    Step,
    Terminated,
];

impl Phase {
    /// As FMI 3.0 names the state.
    fn name(self) -> &'static str {
        match self {
            Instantiated => "Instantiated",
            Configuration => "ConfigurationMode",
            Initialization => "InitializationMode",
            Event => "EventMode",
            Continuous => "ContinuousTimeMode",
            Step => "StepMode",
            Terminated => "Terminated",
        }
    }

    fn reachable(self, model: Model, kind: Kind) -> bool {
        match self {
            Configuration => model.has_structural_parameters(),
            Event => kind.event_mode(),
            Continuous => kind.is_me(),
            Step => !kind.is_me(),
            _ => true,
        }
    }

    /// The Model Exchange vectors (states, indicators, derivatives, nominals) may be read.
    fn vectors_readable(self) -> bool {
        matches!(self, Initialization | Event | Continuous | Terminated)
    }
}

/// fmi3DoStep's outputs.
#[derive(Clone, Copy, Debug)]
struct StepResult {
    status: fmi3Status,
    event_handling_needed: u8,
    terminate: u8,
    early_return: u8,
    last_successful_time: f64,
}

struct Fmu3 {
    c: fmi3Instance,
    log: Box<Log>,
    model: Model,
    kind: Kind,
}

impl Fmu3 {
    /// Instantiate with these raw flags (the instance may be NULL).
    fn raw(model: Model, kind: Kind, flags: (u8, u8)) -> Fmu3 {
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as *mut c_void;
        let token = CString::new(model.token()).unwrap();
        // SAFETY: see the file comment.
        let c = unsafe {
            match kind {
                Kind::Me => fmi3InstantiateModelExchange(
                    c"misuse".as_ptr(),
                    token.as_ptr(),
                    null(),
                    0,
                    0,
                    env,
                    Some(record),
                ),
                Kind::Cs { .. } => fmi3InstantiateCoSimulation(
                    c"misuse".as_ptr(),
                    token.as_ptr(),
                    c"/tmp/misuse/resources/".as_ptr(),
                    0,
                    0,
                    flags.0,
                    flags.1,
                    null(),
                    0,
                    env,
                    Some(record),
                    None,
                ),
            }
        };
        Fmu3 {
            c,
            log,
            model,
            kind,
        }
    }

    fn new(model: Model, kind: Kind) -> Fmu3 {
        let flags = match kind {
            Kind::Me => (0, 0),
            Kind::Cs {
                event_mode,
                early_return,
            } => (event_mode as u8, early_return as u8),
        };
        let fmu = Fmu3::raw(model, kind, flags);
        assert!(!fmu.c.is_null(), "{model:?} {kind:?}: {:?}", fmu.messages());
        fmu
    }

    fn messages(&self) -> Vec<(fmi3Status, String, String)> {
        self.log.lock().unwrap().clone()
    }

    fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    fn last_message(&self) -> String {
        self.log
            .lock()
            .unwrap()
            .last()
            .map(|(_, _, m)| m.clone())
            .unwrap_or_default()
    }

    fn f64(&self, vr: u32) -> f64 {
        let mut value = f64::NAN;
        // SAFETY: see the file comment.
        let status = unsafe { fmi3GetFloat64(self.c, &vr, 1, &mut value, 1) };
        assert_eq!(status, OK, "reading {vr}: {}", self.last_message());
        value
    }

    fn u64(&self, vr: u32) -> u64 {
        let mut value = 0;
        // SAFETY: see the file comment.
        let status = unsafe { fmi3GetUInt64(self.c, &vr, 1, &mut value, 1) };
        assert_eq!(status, OK, "reading {vr}: {}", self.last_message());
        value
    }

    fn time(&self) -> f64 {
        self.f64(0)
    }

    fn set_f64(&self, vr: u32, value: f64) -> fmi3Status {
        // SAFETY: see the file comment.
        unsafe { fmi3SetFloat64(self.c, &vr, 1, &value, 1) }
    }

    fn step(&self, t: f64, h: f64) -> StepResult {
        let (mut event, mut terminate, mut early) = (7, 7, 7);
        let mut last = f64::NAN;
        // SAFETY: see the file comment.
        let status = unsafe {
            fmi3DoStep(
                self.c,
                t,
                h,
                0,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        StepResult {
            status,
            event_handling_needed: event,
            terminate,
            early_return: early,
            last_successful_time: last,
        }
    }

    /// fmi3UpdateDiscreteStates: the status, the five flags and nextEventTime.
    fn update(&self) -> (fmi3Status, [u8; 5], f64) {
        let mut flags = [7u8; 5];
        let mut next = f64::NAN;
        let [a, b, c, d, e] = &mut flags;
        // SAFETY: see the file comment.
        let status = unsafe { fmi3UpdateDiscreteStates(self.c, a, b, c, d, e, &mut next) };
        (status, flags, next)
    }

    fn continuous_states(&self) -> Vec<f64> {
        let mut x = vec![f64::NAN; self.model.nx()];
        // SAFETY: see the file comment.
        let status = unsafe { fmi3GetContinuousStates(self.c, x.as_mut_ptr(), x.len()) };
        assert_eq!(status, OK, "{}", self.last_message());
        x
    }

    fn completed_integrator_step(&self) -> fmi3Status {
        let (mut enter, mut terminate) = (7, 7);
        // SAFETY: see the file comment.
        unsafe { fmi3CompletedIntegratorStep(self.c, 1, &mut enter, &mut terminate) }
    }

    /// A new FMU state of this instance.
    fn state(&self) -> fmi3FMUState {
        let mut state = null_mut();
        // SAFETY: see the file comment.
        assert_eq!(unsafe { fmi3GetFMUState(self.c, &mut state) }, OK);
        state
    }

    /// The current state, serialized.
    fn serialized(&self) -> Vec<u8> {
        let mut state = self.state();
        let mut size = 0;
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3SerializedFMUStateSize(self.c, state, &mut size), OK);
            let mut blob = vec![0u8; size];
            assert_eq!(
                fmi3SerializeFMUState(self.c, state, blob.as_mut_ptr(), size),
                OK
            );
            assert_eq!(fmi3FreeFMUState(self.c, &mut state), OK);
            blob
        }
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        fmi3FreeInstance(self.c);
    }
}

/// An instance of `model` brought into `phase` by legal calls, with a non-trivial state: GearPair
/// has poincareCapacity = 7 after Configuration Mode and the initial condition x = 0.7, v = −0.2
/// (drive-side contact); in Model Exchange the states are then set at t = step, in
/// Co-Simulation one step is taken.
fn prepared(model: Model, kind: Kind, phase: Phase) -> Fmu3 {
    assert!(phase.reachable(model, kind), "{model:?} {kind:?} {phase:?}");
    let f = Fmu3::new(model, kind);
    let c = f.c;
    let ok = |status: fmi3Status, what: &str| {
        assert_eq!(
            status,
            OK,
            "preparing {model:?} {kind:?} {phase:?}: {what}: {}",
            f.last_message()
        );
    };
    // SAFETY: see the file comment.
    unsafe {
        if phase == Instantiated {
            return f;
        }
        if model.has_structural_parameters() {
            ok(fmi3EnterConfigurationMode(c), "fmi3EnterConfigurationMode");
            if phase == Configuration {
                return f;
            }
            ok(fmi3SetUInt64(c, &31, 1, &7, 1), "poincareCapacity");
            ok(fmi3ExitConfigurationMode(c), "fmi3ExitConfigurationMode");
        }
        ok(
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, model.stop()),
            "fmi3EnterInitializationMode",
        );
        if model == GearPair {
            ok(f.set_f64(12, 0.7), "x");
            ok(f.set_f64(13, -0.2), "v");
        }
        if phase == Initialization {
            return f;
        }
        ok(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");
        match kind {
            Kind::Me => {
                ok(f.update().0, "fmi3UpdateDiscreteStates");
                ok(
                    fmi3EnterContinuousTimeMode(c),
                    "fmi3EnterContinuousTimeMode",
                );
                ok(fmi3SetTime(c, model.step()), "fmi3SetTime");
                let x = match model {
                    GearPair => model.legal_states(),
                    _ => f.continuous_states(),
                };
                ok(
                    fmi3SetContinuousStates(c, x.as_ptr(), x.len()),
                    "fmi3SetContinuousStates",
                );
                ok(f.completed_integrator_step(), "fmi3CompletedIntegratorStep");
            }
            Kind::Cs { event_mode, .. } => {
                if event_mode {
                    ok(f.update().0, "fmi3UpdateDiscreteStates");
                    ok(fmi3EnterStepMode(c), "fmi3EnterStepMode");
                }
                ok(f.step(0.0, model.step()).status, "fmi3DoStep");
            }
        }
        match phase {
            Event => {
                ok(fmi3EnterEventMode(c), "fmi3EnterEventMode");
                ok(f.update().0, "fmi3UpdateDiscreteStates");
            }
            Terminated => ok(fmi3Terminate(c), "fmi3Terminate"),
            _ => {}
        }
    }
    f
}

/// Everything that can be read in `phase`, as bits: every variable of every type (arrays with
/// all their elements), and in Model Exchange the numbers of states and indicators and, where
/// the standard allows reading them, the states, indicators, derivatives and nominals.
fn observe(f: &Fmu3, phase: Phase) -> Vec<u64> {
    let c = f.c;
    let vars = f.model.variables();
    let refs = |ty: VarType| -> Vec<u32> {
        vars.iter()
            .filter(|v| v.start.var_type() == ty)
            .map(|v| v.value_reference)
            .collect()
    };
    let mut reals = vec![0u32];
    reals.extend(refs(VarType::Real));
    let length = |vr: u32| -> usize {
        let dimension = vars
            .iter()
            .find(|v| v.value_reference == vr)
            .and_then(|v| v.dimension);
        dimension.map_or(1, |d| f.u64(d) as usize)
    };
    let n_reals: usize = reals.iter().map(|&vr| length(vr)).sum();
    let (ints, bools, u64s) = (
        refs(VarType::Integer),
        refs(VarType::Boolean),
        refs(VarType::UInt64),
    );
    let mut real_values = vec![f64::NAN; n_reals];
    let mut int_values = vec![i32::MIN; ints.len()];
    let mut bool_values = vec![7u8; bools.len()];
    let mut u64_values = vec![u64::MAX; u64s.len()];
    let mut bits = Vec::new();
    // SAFETY: see the file comment.
    unsafe {
        let statuses = [
            fmi3GetFloat64(
                c,
                reals.as_ptr(),
                reals.len(),
                real_values.as_mut_ptr(),
                n_reals,
            ),
            fmi3GetInt32(
                c,
                ints.as_ptr(),
                ints.len(),
                int_values.as_mut_ptr(),
                ints.len(),
            ),
            fmi3GetBoolean(
                c,
                bools.as_ptr(),
                bools.len(),
                bool_values.as_mut_ptr(),
                bools.len(),
            ),
            fmi3GetUInt64(
                c,
                u64s.as_ptr(),
                u64s.len(),
                u64_values.as_mut_ptr(),
                u64s.len(),
            ),
        ];
        assert_eq!(
            statuses,
            [OK; 4],
            "reading every variable in {phase:?}: {}",
            f.last_message()
        );
        bits.extend(real_values.iter().map(|v| v.to_bits()));
        bits.extend(int_values.iter().map(|&i| i as u64));
        bits.extend(bool_values.iter().map(|&b| b as u64));
        bits.extend(u64_values);
        if f.kind.is_me() {
            let (mut nx, mut ni) = (usize::MAX, usize::MAX);
            assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut nx), OK);
            assert_eq!(fmi3GetNumberOfEventIndicators(c, &mut ni), OK);
            assert_eq!((nx, ni), (f.model.nx(), f.model.ni()));
            bits.extend([nx as u64, ni as u64]);
            if phase.vectors_readable() {
                let mut x = vec![f64::NAN; nx];
                let mut dx = vec![f64::NAN; nx];
                let mut z = vec![f64::NAN; ni];
                let mut nominal = vec![f64::NAN; nx];
                let statuses = [
                    fmi3GetContinuousStates(c, x.as_mut_ptr(), nx),
                    fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), nx),
                    fmi3GetEventIndicators(c, z.as_mut_ptr(), ni),
                    fmi3GetNominalsOfContinuousStates(c, nominal.as_mut_ptr(), nx),
                ];
                assert_eq!(
                    statuses,
                    [OK; 4],
                    "reading the vectors in {phase:?}: {}",
                    f.last_message()
                );
                for vector in [x, dx, z, nominal] {
                    bits.extend(vector.iter().map(|v| v.to_bits()));
                }
            }
        }
    }
    bits
}

/// A legal call in each phase, to show the instance is still usable after a refusal.
fn still_usable(f: &Fmu3, phase: Phase) -> Result<(), String> {
    let c = f.c;
    let step = f.model.step();
    // SAFETY: see the file comment.
    let statuses: Vec<(&str, fmi3Status)> = unsafe {
        match phase {
            Instantiated => vec![(
                "fmi3EnterInitializationMode",
                fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, f.model.stop()),
            )],
            Configuration => vec![("fmi3ExitConfigurationMode", fmi3ExitConfigurationMode(c))],
            Initialization => vec![("fmi3ExitInitializationMode", fmi3ExitInitializationMode(c))],
            Event => {
                let update = f.update().0;
                let leave = if f.kind.is_me() {
                    fmi3EnterContinuousTimeMode(c)
                } else {
                    fmi3EnterStepMode(c)
                };
                vec![("fmi3UpdateDiscreteStates", update), ("leaving", leave)]
            }
            Continuous => {
                let t = fmi3SetTime(c, f.time() + step / 2.0);
                let mut dx = vec![0.0; f.model.nx()];
                let d = fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), dx.len());
                vec![
                    ("fmi3SetTime", t),
                    ("fmi3GetContinuousStateDerivatives", d),
                    ("fmi3CompletedIntegratorStep", f.completed_integrator_step()),
                ]
            }
            Step => vec![("fmi3DoStep", f.step(f.time(), step).status)],
            Terminated => vec![
                ("fmi3Reset", fmi3Reset(c)),
                (
                    "fmi3EnterInitializationMode",
                    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, f.model.stop()),
                ),
            ],
        }
    };
    match statuses.iter().find(|(_, s)| *s != OK) {
        None => Ok(()),
        Some((what, status)) => Err(format!(
            "not usable afterwards: {what} returned {status}: {}",
            f.last_message()
        )),
    }
}

// ---- the standard's table of every function -------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Belongs {
    Both,
    Me,
    Cs,
    /// Scheduled Execution, which these FMUs do not serve.
    Se,
}

/// A function with legal arguments, and where FMI 3.0 allows it.
struct Entry {
    name: &'static str,
    belongs: Belongs,
    /// The states the standard allows it in (conditions: `standard_refusal`).
    states: &'static [Phase],
    /// An optional function the FMU does not provide: refused everywhere, with this phrase.
    unsupported: Option<&'static str>,
    /// The call on instance `c` (normally `f.c`; other handles in the handle tests).
    call: fn(fmi3Instance, &Fmu3) -> fmi3Status,
}

const ALL: &[Phase] = &PHASES;
/// fmi3SetFloat32/64 (the Reference FMUs' MASK_fmi3SetFloat64 without Terminated, where the
/// standard allows no fmi3Set).
const SET_FLOAT: &[Phase] = &[
    Instantiated,
    Configuration,
    Initialization,
    Event,
    Continuous,
    Step,
];
/// fmi3Set of the types that cannot be continuous (MASK_fmi3SetInt8 without Terminated).
const SET_OTHER: &[Phase] = &[Instantiated, Configuration, Initialization, Event, Step];
const ME_VECTORS: &[Phase] = &[Initialization, Event, Continuous, Terminated];
const DIRECTIONAL: &[Phase] = &[Initialization, Event, Continuous, Step, Terminated];

const NO_DEPENDENCIES: &str = "variable dependencies are given in the model description only";
const NO_DERIVATIVES: &str = "providesDirectionalDerivatives=\"false\"";
const NO_CLOCKS: &str = "this model has no clocks";
const NO_CLOCK_VARIABLES: &str = "this model has no Clock variables";

macro_rules! entry {
    ($name:ident, $belongs:ident, $states:expr, $unsupported:expr, |$c:ident, $f:ident| $call:expr) => {
        Entry {
            name: stringify!($name),
            belongs: Belongs::$belongs,
            states: $states,
            unsupported: $unsupported,
            // SAFETY: see the file comment.
            #[allow(unused_unsafe, unused_variables)]
            call: |$c: fmi3Instance, $f: &Fmu3| unsafe { $call },
        }
    };
}

/// A getter of a type no variable has, with no value references (fine in every state).
macro_rules! empty_get {
    ($name:ident, $ty:ty, $init:expr) => {
        entry!($name, Both, ALL, None, |c, f| {
            let mut out: [$ty; 1] = [$init];
            $name(c, null(), 0, out.as_mut_ptr(), 0)
        })
    };
}

/// A setter of a type no variable has, with no value references.
macro_rules! empty_set {
    ($name:ident, $ty:ty, $init:expr, $states:expr) => {
        entry!($name, Both, $states, None, |c, f| {
            let values: [$ty; 1] = [$init];
            $name(c, null(), 0, values.as_ptr(), 0)
        })
    };
}

/// Every FMI 3.0 function that takes an instance (all but the three instantiation functions,
/// fmi3FreeInstance and fmi3GetVersion: 70 of the 75).
fn entries() -> Vec<Entry> {
    vec![
        entry!(fmi3SetDebugLogging, Both, ALL, None, |c, f| {
            fmi3SetDebugLogging(c, 1, 0, null())
        }),
        entry!(
            fmi3EnterInitializationMode,
            Both,
            &[Instantiated],
            None,
            |c, f| fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, f.model.stop())
        ),
        entry!(
            fmi3ExitInitializationMode,
            Both,
            &[Initialization],
            None,
            |c, f| fmi3ExitInitializationMode(c)
        ),
        entry!(
            fmi3EnterEventMode,
            Both,
            &[Continuous, Step],
            None,
            |c, f| fmi3EnterEventMode(c)
        ),
        entry!(
            fmi3Terminate,
            Both,
            &[Event, Continuous, Step],
            None,
            |c, f| fmi3Terminate(c)
        ),
        entry!(fmi3Reset, Both, ALL, None, |c, f| fmi3Reset(c)),
        entry!(
            fmi3EnterConfigurationMode,
            Both,
            &[Instantiated],
            None,
            |c, f| fmi3EnterConfigurationMode(c)
        ),
        entry!(
            fmi3ExitConfigurationMode,
            Both,
            &[Configuration],
            None,
            |c, f| fmi3ExitConfigurationMode(c)
        ),
        // ---- values
        entry!(fmi3GetFloat64, Both, ALL, None, |c, f| {
            let mut value = 0.0;
            fmi3GetFloat64(c, &f.model.input().0, 1, &mut value, 1)
        }),
        entry!(fmi3GetInt32, Both, ALL, None, |c, f| {
            let refs = f.model.first(VarType::Integer);
            let mut out = [0; 1];
            fmi3GetInt32(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), refs.len())
        }),
        entry!(fmi3GetBoolean, Both, ALL, None, |c, f| {
            let refs = f.model.first(VarType::Boolean);
            let mut out = [0; 1];
            fmi3GetBoolean(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), refs.len())
        }),
        entry!(fmi3GetUInt64, Both, ALL, None, |c, f| {
            let refs = f.model.first(VarType::UInt64);
            let mut out = [0; 1];
            fmi3GetUInt64(c, refs.as_ptr(), refs.len(), out.as_mut_ptr(), refs.len())
        }),
        empty_get!(fmi3GetFloat32, f32, 0.0),
        empty_get!(fmi3GetInt8, i8, 0),
        empty_get!(fmi3GetUInt8, u8, 0),
        empty_get!(fmi3GetInt16, i16, 0),
        empty_get!(fmi3GetUInt16, u16, 0),
        empty_get!(fmi3GetUInt32, u32, 0),
        empty_get!(fmi3GetInt64, i64, 0),
        empty_get!(fmi3GetString, fmi3String, null()),
        entry!(fmi3GetBinary, Both, ALL, None, |c, f| {
            let (mut sizes, mut values) = ([0usize; 1], [null(); 1]);
            fmi3GetBinary(c, null(), 0, sizes.as_mut_ptr(), values.as_mut_ptr(), 0)
        }),
        entry!(fmi3SetFloat64, Both, SET_FLOAT, None, |c, f| {
            let (vr, _, value) = f.model.input();
            fmi3SetFloat64(c, &vr, 1, &value, 1)
        }),
        empty_set!(fmi3SetInt32, i32, 0, SET_OTHER),
        empty_set!(fmi3SetBoolean, u8, 0, SET_OTHER),
        empty_set!(fmi3SetUInt64, u64, 0, SET_OTHER),
        empty_set!(fmi3SetFloat32, f32, 0.0, SET_FLOAT),
        empty_set!(fmi3SetInt8, i8, 0, SET_OTHER),
        empty_set!(fmi3SetUInt8, u8, 0, SET_OTHER),
        empty_set!(fmi3SetInt16, i16, 0, SET_OTHER),
        empty_set!(fmi3SetUInt16, u16, 0, SET_OTHER),
        empty_set!(fmi3SetUInt32, u32, 0, SET_OTHER),
        empty_set!(fmi3SetInt64, i64, 0, SET_OTHER),
        empty_set!(fmi3SetString, fmi3String, c"".as_ptr(), SET_OTHER),
        entry!(fmi3SetBinary, Both, SET_OTHER, None, |c, f| {
            let (sizes, values) = ([0usize; 1], [null(); 1]);
            fmi3SetBinary(c, null(), 0, sizes.as_ptr(), values.as_ptr(), 0)
        }),
        entry!(fmi3GetClock, Both, ALL, Some(NO_CLOCK_VARIABLES), |c, f| {
            let mut out = [0u8; 1];
            fmi3GetClock(c, &1, 1, out.as_mut_ptr())
        }),
        entry!(fmi3SetClock, Both, ALL, Some(NO_CLOCK_VARIABLES), |c, f| {
            fmi3SetClock(c, &1, 1, &1)
        }),
        // ---- dependencies and derivatives: not provided
        entry!(
            fmi3GetNumberOfVariableDependencies,
            Both,
            ALL,
            Some(NO_DEPENDENCIES),
            |c, f| {
                let mut n = 0;
                fmi3GetNumberOfVariableDependencies(c, f.model.calculated().0, &mut n)
            }
        ),
        entry!(
            fmi3GetVariableDependencies,
            Both,
            ALL,
            Some(NO_DEPENDENCIES),
            |c, f| {
                let (mut element, mut independent, mut index, mut kind) =
                    ([0usize; 4], [0u32; 4], [0usize; 4], [0 as c_int; 4]);
                fmi3GetVariableDependencies(
                    c,
                    f.model.calculated().0,
                    element.as_mut_ptr(),
                    independent.as_mut_ptr(),
                    index.as_mut_ptr(),
                    kind.as_mut_ptr(),
                    4,
                )
            }
        ),
        entry!(
            fmi3GetDirectionalDerivative,
            Both,
            DIRECTIONAL,
            Some(NO_DERIVATIVES),
            |c, f| {
                let (unknown, known, seed, mut out) =
                    (f.model.calculated().0, f.model.input().0, 1.0, 0.0);
                fmi3GetDirectionalDerivative(c, &unknown, 1, &known, 1, &seed, 1, &mut out, 1)
            }
        ),
        entry!(
            fmi3GetAdjointDerivative,
            Both,
            DIRECTIONAL,
            Some(NO_DERIVATIVES),
            |c, f| {
                let (unknown, known, seed, mut out) =
                    (f.model.calculated().0, f.model.input().0, 1.0, 0.0);
                fmi3GetAdjointDerivative(c, &unknown, 1, &known, 1, &seed, 1, &mut out, 1)
            }
        ),
        // ---- clocks: none
        entry!(
            fmi3GetIntervalDecimal,
            Both,
            ALL,
            Some(NO_CLOCKS),
            |c, f| {
                let (mut interval, mut qualifier) = (0.0, 0);
                fmi3GetIntervalDecimal(c, &1, 1, &mut interval, &mut qualifier)
            }
        ),
        entry!(
            fmi3GetIntervalFraction,
            Both,
            ALL,
            Some(NO_CLOCKS),
            |c, f| {
                let (mut counter, mut resolution, mut qualifier) = (0, 0, 0);
                fmi3GetIntervalFraction(c, &1, 1, &mut counter, &mut resolution, &mut qualifier)
            }
        ),
        entry!(fmi3GetShiftDecimal, Both, ALL, Some(NO_CLOCKS), |c, f| {
            let mut shift = 0.0;
            fmi3GetShiftDecimal(c, &1, 1, &mut shift)
        }),
        entry!(fmi3GetShiftFraction, Both, ALL, Some(NO_CLOCKS), |c, f| {
            let (mut counter, mut resolution) = (0, 0);
            fmi3GetShiftFraction(c, &1, 1, &mut counter, &mut resolution)
        }),
        entry!(
            fmi3SetIntervalDecimal,
            Both,
            ALL,
            Some(NO_CLOCKS),
            |c, f| fmi3SetIntervalDecimal(c, &1, 1, &0.1)
        ),
        entry!(
            fmi3SetIntervalFraction,
            Both,
            ALL,
            Some(NO_CLOCKS),
            |c, f| fmi3SetIntervalFraction(c, &1, 1, &1, &10)
        ),
        entry!(fmi3SetShiftDecimal, Both, ALL, Some(NO_CLOCKS), |c, f| {
            fmi3SetShiftDecimal(c, &1, 1, &0.1)
        }),
        entry!(fmi3SetShiftFraction, Both, ALL, Some(NO_CLOCKS), |c, f| {
            fmi3SetShiftFraction(c, &1, 1, &1, &10)
        }),
        // ---- FMU states (allowed in every state of the super state FMU State Settable)
        entry!(fmi3GetFMUState, Both, ALL, None, |c, f| {
            let mut state = null_mut();
            fmi3GetFMUState(c, &mut state)
        }),
        entry!(fmi3SetFMUState, Both, ALL, None, |c, f| fmi3SetFMUState(
            c,
            f.state()
        )),
        entry!(fmi3FreeFMUState, Both, ALL, None, |c, f| {
            let mut state = f.state();
            fmi3FreeFMUState(c, &mut state)
        }),
        entry!(fmi3SerializedFMUStateSize, Both, ALL, None, |c, f| {
            let mut size = 0;
            fmi3SerializedFMUStateSize(c, f.state(), &mut size)
        }),
        entry!(fmi3SerializeFMUState, Both, ALL, None, |c, f| {
            let mut buffer = vec![0u8; 1 << 16];
            fmi3SerializeFMUState(c, f.state(), buffer.as_mut_ptr(), buffer.len())
        }),
        entry!(fmi3DeserializeFMUState, Both, ALL, None, |c, f| {
            let blob = f.serialized();
            let mut state = null_mut();
            fmi3DeserializeFMUState(c, blob.as_ptr(), blob.len(), &mut state)
        }),
        // ---- events
        entry!(fmi3EvaluateDiscreteStates, Both, &[Event], None, |c, f| {
            fmi3EvaluateDiscreteStates(c)
        }),
        entry!(fmi3UpdateDiscreteStates, Both, &[Event], None, |c, f| {
            let (mut a, mut b, mut d, mut e, mut g, mut t) = (0, 0, 0, 0, 0, 0.0);
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut g, &mut t)
        }),
        // ---- Model Exchange
        entry!(fmi3EnterContinuousTimeMode, Me, &[Event], None, |c, f| {
            fmi3EnterContinuousTimeMode(c)
        }),
        entry!(
            fmi3CompletedIntegratorStep,
            Me,
            &[Continuous],
            None,
            |c, f| {
                let (mut enter, mut terminate) = (0, 0);
                fmi3CompletedIntegratorStep(c, 1, &mut enter, &mut terminate)
            }
        ),
        entry!(fmi3SetTime, Me, &[Event, Continuous], None, |c, f| {
            fmi3SetTime(c, f.time() + f.model.step() / 4.0)
        }),
        entry!(fmi3SetContinuousStates, Me, &[Continuous], None, |c, f| {
            let x = f.model.legal_states();
            fmi3SetContinuousStates(c, x.as_ptr(), x.len())
        }),
        entry!(
            fmi3GetContinuousStateDerivatives,
            Me,
            ME_VECTORS,
            None,
            |c, f| {
                let mut dx = vec![0.0; f.model.nx()];
                fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), dx.len())
            }
        ),
        entry!(fmi3GetEventIndicators, Me, ME_VECTORS, None, |c, f| {
            let mut z = vec![0.0; f.model.ni()];
            fmi3GetEventIndicators(c, z.as_mut_ptr(), z.len())
        }),
        entry!(fmi3GetContinuousStates, Me, ME_VECTORS, None, |c, f| {
            let mut x = vec![0.0; f.model.nx()];
            fmi3GetContinuousStates(c, x.as_mut_ptr(), x.len())
        }),
        entry!(
            fmi3GetNominalsOfContinuousStates,
            Me,
            ME_VECTORS,
            None,
            |c, f| {
                let mut nominal = vec![0.0; f.model.nx()];
                fmi3GetNominalsOfContinuousStates(c, nominal.as_mut_ptr(), nominal.len())
            }
        ),
        entry!(fmi3GetNumberOfEventIndicators, Me, ALL, None, |c, f| {
            let mut n = 0;
            fmi3GetNumberOfEventIndicators(c, &mut n)
        }),
        entry!(fmi3GetNumberOfContinuousStates, Me, ALL, None, |c, f| {
            let mut n = 0;
            fmi3GetNumberOfContinuousStates(c, &mut n)
        }),
        // ---- Co-Simulation
        entry!(fmi3EnterStepMode, Cs, &[Event], None, |c, f| {
            fmi3EnterStepMode(c)
        }),
        entry!(
            fmi3GetOutputDerivatives,
            Cs,
            &[Step, Terminated],
            Some("output derivatives are not provided"),
            |c, f| {
                let (order, mut out) = (1, 0.0);
                fmi3GetOutputDerivatives(c, &f.model.calculated().0, 1, &order, &mut out, 1)
            }
        ),
        entry!(fmi3DoStep, Cs, &[Step], None, |c, f| {
            let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
            fmi3DoStep(
                c,
                f.time(),
                f.model.step(),
                0,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        }),
        entry!(
            fmi3ActivateModelPartition,
            Se,
            &[],
            Some("Scheduled Execution is not provided"),
            |c, f| fmi3ActivateModelPartition(c, 1, f.time())
        ),
    ]
}

fn other_interface(which: &str) -> String {
    format!("a {which} function, but this instance was instantiated for the other interface")
}

/// Where the standard forbids `entry` for this instance: the phrases the refusal may name (any
/// of them). None: allowed.
fn standard_refusal(entry: &Entry, model: Model, kind: Kind, phase: Phase) -> Option<Vec<String>> {
    match entry.belongs {
        Belongs::Me if !kind.is_me() => return Some(vec![other_interface("Model Exchange")]),
        Belongs::Cs if kind.is_me() => return Some(vec![other_interface("Co-Simulation")]),
        Belongs::Se => {
            return Some(vec![
                "Scheduled Execution is not provided".into(),
                "instantiated for the other interface".into(),
            ])
        }
        _ => {}
    }
    if let Some(why) = entry.unsupported {
        return Some(vec![why.into()]);
    }
    if !entry.states.contains(&phase) {
        return Some(vec![format!("not allowed in state {}", phase.name())]);
    }
    match entry.name {
        // §2.3.6: in Configuration Mode only structural parameters may be set.
        "fmi3SetFloat64" if phase == Configuration => Some(vec![expand(
            "cannot set {input}: only structural parameters may be set in ConfigurationMode",
            model,
        )]),
        // §4.2.1: must not be called with eventModeUsed = false.
        "fmi3EnterEventMode" if !kind.event_mode() => Some(vec!["eventModeUsed = false".into()]),
        // §2.3.2: must not be called if the FMU has no structural parameters.
        "fmi3EnterConfigurationMode" if !model.has_structural_parameters() => {
            Some(vec!["has no structural parameters".into()])
        }
        // §2.3.5: may only be called if providesEvaluateDiscreteStates = true (it is not declared).
        "fmi3EvaluateDiscreteStates" => Some(vec!["providesEvaluateDiscreteStates".into()]),
        _ => None,
    }
}

// ---- the cases ------------------------------------------------------------------------------------

/// A refused call, on a fresh instance of `model` and `kind` in `phase`.
struct Case {
    model: Model,
    kind: Kind,
    phase: Phase,
    name: &'static str,
    /// The logged message must contain one of these.
    phrases: Vec<String>,
    /// Legal calls after the preparation, before the values are read.
    setup: Option<fn(&Fmu3)>,
    call: Rc<dyn Fn(&Fmu3) -> fmi3Status>,
    /// Legal calls after the refusal that undo the setup, before the instance is used again.
    repair: Option<fn(&Fmu3)>,
}

/// The state matrix: every function where the standard forbids it.
fn state_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for entry in entries() {
        let call = entry.call;
        for model in ALL_MODELS {
            for kind in kinds_of(model) {
                for phase in PHASES {
                    if !phase.reachable(model, kind) {
                        continue;
                    }
                    let Some(phrases) = standard_refusal(&entry, model, kind, phase) else {
                        continue;
                    };
                    cases.push(Case {
                        model,
                        kind,
                        phase,
                        name: entry.name,
                        phrases,
                        setup: None,
                        call: Rc::new(move |f: &Fmu3| call(f.c, f)),
                        repair: None,
                    });
                }
            }
        }
    }
    cases
}

#[derive(Clone, Copy, Debug)]
enum Kinds {
    Any,
    Me,
    Cs,
}

impl Kinds {
    fn matches(self, kind: Kind) -> bool {
        match self {
            Kinds::Any => true,
            Kinds::Me => kind.is_me(),
            Kinds::Cs => !kind.is_me(),
        }
    }
}

/// A hand-written case, for every combination of its models, kinds and phases that exists.
struct Spec {
    models: &'static [Model],
    kinds: Kinds,
    phases: &'static [Phase],
    name: &'static str,
    /// With the placeholders of `expand`.
    message: &'static str,
    setup: Option<fn(&Fmu3)>,
    call: fn(&Fmu3) -> fmi3Status,
    repair: Option<fn(&Fmu3)>,
}

impl Spec {
    /// Legal calls before the wrong one, and the legal calls that undo them afterwards.
    fn around(mut self, setup: fn(&Fmu3), repair: fn(&Fmu3)) -> Spec {
        self.setup = Some(setup);
        self.repair = Some(repair);
        self
    }
}

macro_rules! spec {
    ($models:expr, $kinds:ident, [$($phase:ident),+], $name:literal, $message:expr, |$f:ident| $call:expr) => {
        Spec {
            models: &$models,
            kinds: Kinds::$kinds,
            phases: &[$($phase),+],
            name: $name,
            message: $message,
            setup: None,
            repair: None,
            // SAFETY: each call is deliberately wrong, but within what the FMU must survive:
            // NULL pointers, wrong counts with arrays of at least the announced length, bad
            // values, wrong states, foreign handles.
            #[allow(unused_unsafe)]
            call: |$f: &Fmu3| unsafe { $call },
        }
    };
}

fn expand_specs(specs: Vec<Spec>) -> Vec<Case> {
    let mut cases = Vec::new();
    for spec in specs {
        let before = cases.len();
        for &model in spec.models {
            for kind in kinds_of(model) {
                if !spec.kinds.matches(kind) {
                    continue;
                }
                for &phase in spec.phases {
                    if !phase.reachable(model, kind) {
                        continue;
                    }
                    let call = spec.call;
                    cases.push(Case {
                        model,
                        kind,
                        phase,
                        name: spec.name,
                        phrases: vec![expand(spec.message, model)],
                        setup: spec.setup,
                        call: Rc::new(call),
                        repair: spec.repair,
                    });
                }
            }
        }
        assert!(
            cases.len() > before,
            "the case {} \"{}\" applies to no instance",
            spec.name,
            spec.message
        );
    }
    cases
}

/// A buffer of n values for the arrays of a call.
fn buffer(n: usize) -> Vec<f64> {
    vec![0.0; n.max(1)]
}

/// NULL pointers and wrong counts.
fn argument_specs() -> Vec<Spec> {
    vec![
        // ---- values
        spec!(
            ALL_MODELS,
            Any,
            [
                Instantiated,
                Initialization,
                Event,
                Continuous,
                Step,
                Terminated
            ],
            "fmi3GetFloat64",
            "valueReferences is NULL but 1 elements were announced",
            |f| fmi3GetFloat64(f.c, null(), 1, &mut 0.0, 1)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Initialization, Continuous, Step],
            "fmi3GetFloat64",
            "values is NULL but 1 elements were announced",
            |f| fmi3GetFloat64(f.c, &f.model.input().0, 1, null_mut(), 1)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Event, Step, Terminated],
            "fmi3GetFloat64",
            "nValues = 2, but these value references hold 1 values",
            |f| fmi3GetFloat64(f.c, &f.model.input().0, 1, buffer(2).as_mut_ptr(), 2)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated, Continuous, Step],
            "fmi3GetFloat64",
            "nValues = 0, but these value references hold 1 values",
            |f| fmi3GetFloat64(f.c, &f.model.input().0, 1, null_mut(), 0)
        ),
        // Arrays: nValues counts their elements (poincareCapacity, 1000 at first, 7 once set).
        spec!(
            GP,
            Any,
            [Instantiated, Configuration],
            "fmi3GetFloat64",
            "nValues = 7, but these value references hold 1000 values",
            |f| fmi3GetFloat64(f.c, &33, 1, buffer(7).as_mut_ptr(), 7)
        ),
        spec!(
            GP,
            Any,
            [Initialization, Event, Continuous, Step, Terminated],
            "fmi3GetFloat64",
            "nValues = 1000, but these value references hold 7 values",
            |f| fmi3GetFloat64(f.c, &34, 1, buffer(1000).as_mut_ptr(), 1000)
        ),
        spec!(
            GP,
            Any,
            [Event, Continuous, Step],
            "fmi3GetFloat64",
            "nValues = 3, but these value references hold 15 values",
            |f| fmi3GetFloat64(f.c, [33, 12, 36].as_ptr(), 3, buffer(15).as_mut_ptr(), 3)
        ),
        spec!(
            GP,
            Any,
            [Step, Terminated],
            "fmi3GetFloat64",
            "nValues = 16, but these value references hold 15 values",
            |f| fmi3GetFloat64(f.c, [35, 0, 36].as_ptr(), 3, buffer(16).as_mut_ptr(), 16)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated, Event, Step],
            "fmi3SetFloat64",
            "nValues = 2 for 1 scalar variables",
            |f| fmi3SetFloat64(f.c, &f.model.input().0, 1, [0.5, 0.5].as_ptr(), 2)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Initialization, Continuous],
            "fmi3SetFloat64",
            "values is NULL but 1 elements were announced",
            |f| fmi3SetFloat64(f.c, &f.model.input().0, 1, null(), 1)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Continuous, Step],
            "fmi3SetFloat64",
            "valueReferences is NULL but 2 elements were announced",
            |f| fmi3SetFloat64(f.c, null(), 2, [0.5, 0.5].as_ptr(), 2)
        ),
        spec!(
            GP,
            Any,
            [Instantiated, Initialization],
            "fmi3SetInt32",
            "nValues = 0 for 1 scalar variables",
            |f| fmi3SetInt32(f.c, &8, 1, null(), 0)
        ),
        spec!(
            GP,
            Any,
            [Instantiated, Configuration],
            "fmi3SetUInt64",
            "nValues = 2 for 1 scalar variables",
            |f| fmi3SetUInt64(f.c, &31, 1, [5, 5].as_ptr(), 2)
        ),
        spec!(
            GP,
            Any,
            [Event, Step, Configuration],
            "fmi3GetUInt64",
            "nValues = 2, but these value references hold 1 values",
            |f| fmi3GetUInt64(f.c, &31, 1, [0u64; 2].as_mut_ptr(), 2)
        ),
        spec!(
            GEARS,
            Any,
            [Continuous, Step],
            "fmi3GetBoolean",
            "values is NULL but 1 elements were announced",
            |f| fmi3GetBoolean(
                f.c,
                f.model.first(VarType::Boolean).as_ptr(),
                1,
                null_mut(),
                1
            )
        ),
        spec!(
            GEARS,
            Any,
            [Initialization, Terminated],
            "fmi3GetInt32",
            "nValues = 3, but these value references hold 2 values",
            |f| {
                let refs = [f.model.first(VarType::Integer)[0]; 2];
                fmi3GetInt32(f.c, refs.as_ptr(), 2, [0; 3].as_mut_ptr(), 3)
            }
        ),
        // ---- Model Exchange vectors (GearPair: 4 states, 2 indicators; Torsional 6, 2; Motor 0, 0;
        // Shaft 2, 0; Load 4, 0)
        spec!(
            ALL_MODELS,
            Me,
            [Event, Continuous],
            "fmi3GetContinuousStates",
            "nContinuousStates: {nx+1} values announced, this model has {nx}",
            |f| fmi3GetContinuousStates(
                f.c,
                buffer(f.model.nx() + 1).as_mut_ptr(),
                f.model.nx() + 1
            )
        ),
        spec!(
            STATEFUL,
            Me,
            [Initialization, Terminated],
            "fmi3GetContinuousStates",
            "nContinuousStates: {nx-1} values announced, this model has {nx}",
            |f| fmi3GetContinuousStates(f.c, buffer(f.model.nx()).as_mut_ptr(), f.model.nx() - 1)
        ),
        spec!(
            STATEFUL,
            Me,
            [Event],
            "fmi3GetContinuousStates",
            "continuousStates is NULL but {nx} elements were announced",
            |f| fmi3GetContinuousStates(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Continuous, Terminated],
            "fmi3GetContinuousStateDerivatives",
            "nContinuousStates: {nx+1} values announced, this model has {nx}",
            |f| fmi3GetContinuousStateDerivatives(
                f.c,
                buffer(f.model.nx() + 1).as_mut_ptr(),
                f.model.nx() + 1
            )
        ),
        spec!(
            STATEFUL,
            Me,
            [Event, Continuous],
            "fmi3GetContinuousStateDerivatives",
            "derivatives is NULL but {nx} elements were announced",
            |f| fmi3GetContinuousStateDerivatives(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Event, Continuous],
            "fmi3GetEventIndicators",
            "nEventIndicators: {ni+1} values announced, this model has {ni}",
            |f| fmi3GetEventIndicators(
                f.c,
                buffer(f.model.ni() + 1).as_mut_ptr(),
                f.model.ni() + 1
            )
        ),
        spec!(
            GEARS,
            Me,
            [Initialization, Continuous],
            "fmi3GetEventIndicators",
            "nEventIndicators: 0 values announced, this model has {ni}",
            |f| fmi3GetEventIndicators(f.c, null_mut(), 0)
        ),
        spec!(
            GEARS,
            Me,
            [Continuous],
            "fmi3GetEventIndicators",
            "eventIndicators is NULL but {ni} elements were announced",
            |f| fmi3GetEventIndicators(f.c, null_mut(), f.model.ni())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Initialization, Terminated],
            "fmi3GetNominalsOfContinuousStates",
            "nContinuousStates: {nx+1} values announced, this model has {nx}",
            |f| fmi3GetNominalsOfContinuousStates(
                f.c,
                buffer(f.model.nx() + 1).as_mut_ptr(),
                f.model.nx() + 1
            )
        ),
        spec!(
            STATEFUL,
            Me,
            [Event],
            "fmi3GetNominalsOfContinuousStates",
            "nominals is NULL but {nx} elements were announced",
            |f| fmi3GetNominalsOfContinuousStates(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: {nx+1} values announced, this model has {nx}",
            |f| {
                let mut x = f.model.legal_states();
                x.push(0.0);
                fmi3SetContinuousStates(f.c, x.as_ptr(), x.len())
            }
        ),
        spec!(
            STATEFUL,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: {nx-1} values announced, this model has {nx}",
            |f| fmi3SetContinuousStates(f.c, f.model.legal_states().as_ptr(), f.model.nx() - 1)
        ),
        spec!(
            STATEFUL,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: 0 values announced, this model has {nx}",
            |f| fmi3SetContinuousStates(f.c, null(), 0)
        ),
        spec!(
            STATEFUL,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "continuousStates is NULL but {nx} elements were announced",
            |f| fmi3SetContinuousStates(f.c, null(), f.model.nx())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Instantiated, Continuous],
            "fmi3GetNumberOfContinuousStates",
            "nContinuousStates is NULL",
            |f| fmi3GetNumberOfContinuousStates(f.c, null_mut())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Event, Terminated],
            "fmi3GetNumberOfEventIndicators",
            "nEventIndicators is NULL",
            |f| fmi3GetNumberOfEventIndicators(f.c, null_mut())
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Continuous],
            "fmi3CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi3CompletedIntegratorStep(f.c, 1, null_mut(), &mut 0)
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Continuous],
            "fmi3CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi3CompletedIntegratorStep(f.c, 1, &mut 0, null_mut())
        ),
        // ---- fmi3DoStep's out-pointers
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.step(),
                0,
                null_mut(),
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.step(),
                0,
                &mut 0,
                null_mut(),
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                null_mut(),
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                null_mut()
            )
        ),
        // ---- FMU-state pointers
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated, Event, Continuous, Step],
            "fmi3GetFMUState",
            "FMUState is NULL",
            |f| fmi3GetFMUState(f.c, null_mut())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Initialization, Terminated],
            "fmi3FreeFMUState",
            "FMUState is NULL",
            |f| fmi3FreeFMUState(f.c, null_mut())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Continuous, Step],
            "fmi3DeserializeFMUState",
            "FMUState is NULL",
            |f| {
                let blob = f.serialized();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), null_mut())
            }
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated, Event],
            "fmi3DeserializeFMUState",
            "serializedState is NULL but 10 elements were announced",
            |f| fmi3DeserializeFMUState(f.c, null(), 10, &mut null_mut())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Initialization, Step, Continuous],
            "fmi3SerializedFMUStateSize",
            "size is NULL",
            |f| fmi3SerializedFMUStateSize(f.c, f.state(), null_mut())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Event, Step],
            "fmi3SerializeFMUState",
            "serializedState is NULL",
            |f| fmi3SerializeFMUState(f.c, f.state(), null_mut(), 1 << 16)
        ),
        // ---- logging
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated, Event, Step, Terminated],
            "fmi3SetDebugLogging",
            "categories is NULL but 1 elements were announced",
            |f| fmi3SetDebugLogging(f.c, 1, 1, null())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Configuration, Continuous, Step],
            "fmi3SetDebugLogging",
            "loggingOn must be fmi3False or fmi3True, got the byte 2",
            |f| fmi3SetDebugLogging(f.c, 2, 0, null())
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Initialization, Step],
            "fmi3SetDebugLogging",
            "unknown log category \"logNothing\"",
            |f| fmi3SetDebugLogging(
                f.c,
                1,
                2,
                [c"logEvents".as_ptr(), c"logNothing".as_ptr()].as_ptr()
            )
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Event, Continuous],
            "fmi3SetDebugLogging",
            "a category is NULL",
            |f| fmi3SetDebugLogging(f.c, 1, 1, [null()].as_ptr())
        ),
        // ---- fmi3EnterInitializationMode's arguments
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "toleranceDefined must be fmi3False or fmi3True, got the byte 2",
            |f| fmi3EnterInitializationMode(f.c, 2, 1e-6, 0.0, 0, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTimeDefined must be fmi3False or fmi3True, got the byte 255",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 255, 1.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "tolerance must be positive, got NaN",
            |f| fmi3EnterInitializationMode(f.c, 1, f64::NAN, 0.0, 0, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "tolerance must be positive, got -0.001",
            |f| fmi3EnterInitializationMode(f.c, 1, -1e-3, 0.0, 0, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "startTime must be finite, got NaN",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, f64::NAN, 0, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "startTime must be finite, got -inf",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, f64::NEG_INFINITY, 0, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTime 0 must be a number not before startTime 1",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 1.0, 1, 0.0)
        ),
        spec!(
            ALL_MODELS,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTime NaN must be a number",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 1, f64::NAN)
        ),
    ]
}

/// Values: the independent variable, non-finite, out of range, not settable in the state, of
/// another type, not Boolean.
fn value_specs() -> Vec<Spec> {
    vec![
        // ---- time (value reference 0) is the independent variable
        spec!(ALL_MODELS, Any, [Instantiated, Initialization, Event, Continuous, Step],
            "fmi3SetFloat64", "cannot set time (value reference 0): it is the independent variable",
            |f| fmi3SetFloat64(f.c, &0, 1, &1.0, 1)),
        spec!(GP, Any, [Configuration],
            "fmi3SetFloat64", "cannot set time (value reference 0)",
            |f| fmi3SetFloat64(f.c, &0, 1, &0.0, 1)),
        spec!(ALL_MODELS, Any, [Event, Continuous, Step],
            "fmi3SetFloat64", "cannot set time (value reference 0)",
            |f| fmi3SetFloat64(f.c, [f.model.input().0, 0].as_ptr(), 2, [0.5, 2.0].as_ptr(), 2)),
        // ---- non-finite values
        spec!(ALL_MODELS, Any, [Instantiated, Initialization, Event, Continuous, Step],
            "fmi3SetFloat64", "{input} must be finite, got NaN",
            |f| fmi3SetFloat64(f.c, &f.model.input().0, 1, &f64::NAN, 1)),
        spec!(ALL_MODELS, Any, [Event, Continuous, Step],
            "fmi3SetFloat64", "{input} must be finite, got inf",
            |f| fmi3SetFloat64(f.c, &f.model.input().0, 1, &f64::INFINITY, 1)),
        spec!(ALL_MODELS, Any, [Instantiated, Step],
            "fmi3SetFloat64", "{input} must be finite, got -inf",
            |f| fmi3SetFloat64(f.c, &f.model.input().0, 1, &f64::NEG_INFINITY, 1)),
        spec!(ALL_MODELS, Any, [Initialization, Event, Step],
            "fmi3SetFloat64", "{tunable} must be finite, got NaN",
            |f| fmi3SetFloat64(f.c, &f.model.tunable().0, 1, &f64::NAN, 1)),
        spec!(GP, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "lyapunovStart must be finite, got inf",
            |f| fmi3SetFloat64(f.c, &9, 1, &f64::INFINITY, 1)),
        // ---- out of range (GearPair)
        spec!(GP, Any, [Instantiated, Initialization, Event, Step],
            "fmi3SetFloat64", "xi = -0.1 is below its minimum 0",
            |f| fmi3SetFloat64(f.c, &1, 1, &-0.1, 1)),
        spec!(GP, Any, [Instantiated, Event, Step],
            "fmi3SetFloat64", "eps = 1 is above its maximum 0.999",
            |f| fmi3SetFloat64(f.c, &2, 1, &1.0, 1)),
        spec!(GP, Any, [Instantiated, Event, Continuous, Step],
            "fmi3SetFloat64", "Fext = 2000000 is above its maximum 1000000",
            |f| fmi3SetFloat64(f.c, &11, 1, &2e6, 1)),
        spec!(GP, Any, [Initialization],
            "fmi3SetFloat64", "x = 2000000 is above its maximum 1000000",
            |f| fmi3SetFloat64(f.c, &12, 1, &2e6, 1)),
        spec!(GP, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "omega = 0 is below its minimum",
            |f| fmi3SetFloat64(f.c, &6, 1, &0.0, 1)),
        spec!(GP, Any, [Instantiated, Initialization],
            "fmi3SetInt32", "stepsPerPeriod = 0 is below its minimum 1",
            |f| fmi3SetInt32(f.c, &8, 1, &0, 1)),
        spec!(GP, Any, [Instantiated],
            "fmi3SetInt32", "stepsPerPeriod = 100001 is above its maximum 100000",
            |f| fmi3SetInt32(f.c, &8, 1, &100_001, 1)),
        // ---- out of range (Torsional, Motor)
        spec!(TO, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "I1 = 0 is below its minimum",
            |f| fmi3SetFloat64(f.c, &1, 1, &0.0, 1)),
        spec!(TO, Any, [Event, Step],
            "fmi3SetFloat64", "eps = 1.5 is above its maximum 0.999",
            |f| fmi3SetFloat64(f.c, &7, 1, &1.5, 1)),
        spec!(TO, Any, [Continuous, Step],
            "fmi3SetFloat64", "T1 = 2000000000000 is above its maximum 1000000000000",
            |f| fmi3SetFloat64(f.c, &14, 1, &2e12, 1)),
        spec!(TO, Any, [Instantiated],
            "fmi3SetInt32", "z1 = 0 is below its minimum 1",
            |f| fmi3SetInt32(f.c, &5, 1, &0, 1)),
        spec!(MO, Any, [Instantiated, Event, Step],
            "fmi3SetFloat64", "noLoadSpeed = 0 is below its minimum",
            |f| fmi3SetFloat64(f.c, &2, 1, &0.0, 1)),
        spec!(MO, Any, [Continuous, Step],
            "fmi3SetFloat64", "speed = -2000000000000 is below its minimum -1000000000000",
            |f| fmi3SetFloat64(f.c, &4, 1, &-2e12, 1)),
        // ---- out of range (Shaft, Load)
        spec!(SH, Any, [Instantiated, Initialization, Event, Step],
            "fmi3SetFloat64", "stiffness = -1 is below its minimum 0",
            |f| fmi3SetFloat64(f.c, &1, 1, &-1.0, 1)),
        spec!(SH, Any, [Event, Continuous, Step],
            "fmi3SetFloat64", "speedB = 2000000000000 is above its maximum 1000000000000",
            |f| fmi3SetFloat64(f.c, &4, 1, &2e12, 1)),
        spec!(SH, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "twist = -2000000000000 is below its minimum -1000000000000",
            |f| fmi3SetFloat64(f.c, &5, 1, &-2e12, 1)),
        spec!(LO, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "inertia = 0 is below its minimum",
            |f| fmi3SetFloat64(f.c, &1, 1, &0.0, 1)),
        spec!(LO, Any, [Instantiated, Initialization],
            "fmi3SetFloat64", "stepSize = 2 is above its maximum 1",
            |f| fmi3SetFloat64(f.c, &6, 1, &2.0, 1)),
        spec!(LO, Any, [Event, Step],
            "fmi3SetFloat64", "coulombSpeed = 0 is below its minimum",
            |f| fmi3SetFloat64(f.c, &3, 1, &0.0, 1)),
        spec!(LO, Any, [Continuous, Step],
            "fmi3SetFloat64", "takeOffTorque = 2000000000000 is above its maximum 1000000000000",
            |f| fmi3SetFloat64(f.c, &8, 1, &2e12, 1)),
        // ---- not settable in the state (§2.3.3–§2.3.6, §3.2.1, §4.2.1)
        spec!(GP, Any, [Event, Step],
            "fmi3SetFloat64", "cannot set omega: it is a Fixed parameter and the instance is in state",
            |f| fmi3SetFloat64(f.c, &6, 1, &1.1, 1)),
        spec!(GP, Any, [Event, Step],
            "fmi3SetFloat64", "cannot set omega",
            |f| fmi3SetFloat64(f.c, [1, 6].as_ptr(), 2, [0.07, 1.1].as_ptr(), 2)),
        spec!(GP, Any, [Event, Step],
            "fmi3SetInt32", "cannot set stepsPerPeriod: it is a Fixed parameter",
            |f| fmi3SetInt32(f.c, &8, 1, &100, 1)),
        spec!(GP, Any, [Event, Step],
            "fmi3SetBoolean", "cannot set locateContacts: it is a Fixed parameter",
            |f| fmi3SetBoolean(f.c, &10, 1, &0, 1)),
        spec!(TO, Any, [Event, Step],
            "fmi3SetFloat64", "cannot set I1: it is a Fixed parameter",
            |f| fmi3SetFloat64(f.c, &1, 1, &3e-3, 1)),
        spec!(TO, Any, [Event, Step],
            "fmi3SetInt32", "cannot set z1: it is a Fixed parameter",
            |f| fmi3SetInt32(f.c, &5, 1, &30, 1)),
        spec!(ALL_MODELS, Me, [Continuous],
            "fmi3SetFloat64", "cannot set {tunable}: it is a Tunable parameter and the instance is in state ContinuousTimeMode",
            |f| fmi3SetFloat64(f.c, &f.model.tunable().0, 1, &f.model.tunable().2, 1)),
        spec!(ALL_MODELS, Me, [Continuous],
            "fmi3SetFloat64", "cannot set {tunable}",
            |f| {
                let refs = [f.model.input().0, f.model.tunable().0];
                fmi3SetFloat64(f.c, refs.as_ptr(), 2, [f.model.input().2, f.model.tunable().2].as_ptr(), 2)
            }),
        // The start values of Co-Simulation outputs (the initial condition): not after initialization.
        spec!(GP, Cs, [Event, Step],
            "fmi3SetFloat64", "cannot set x: it is an output whose start value (the initial condition) can only be set before fmi3ExitInitializationMode",
            |f| fmi3SetFloat64(f.c, &12, 1, &0.1, 1)),
        spec!(TO, Cs, [Event, Step],
            "fmi3SetFloat64", "cannot set omega1: it is an output whose start value",
            |f| fmi3SetFloat64(f.c, &17, 1, &1.0, 1)),
        spec!(GP, Cs, [Step],
            "fmi3SetFloat64", "cannot set tangentX: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &20, 1, &1.0, 1)),
        spec!(SH, Cs, [Step],
            "fmi3SetFloat64", "cannot set twist: it is an output whose start value",
            |f| fmi3SetFloat64(f.c, &5, 1, &0.1, 1)),
        spec!(SH, Cs, [Step],
            "fmi3SetFloat64", "cannot set dissipatedEnergy: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &8, 1, &0.1, 1)),
        spec!(LO, Cs, [Step],
            "fmi3SetFloat64", "cannot set speed: it is an output whose start value",
            |f| fmi3SetFloat64(f.c, &10, 1, &1.0, 1)),
        spec!(LO, Any, [Instantiated, Initialization, Step],
            "fmi3SetFloat64", "cannot set inputWork: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &14, 1, &0.1, 1)),
        spec!(LO, Any, [Event, Step],
            "fmi3SetFloat64", "cannot set inertia: it is a Fixed parameter",
            |f| fmi3SetFloat64(f.c, &1, 1, &0.03, 1)),
        spec!(LO, Any, [Event, Step],
            "fmi3SetFloat64", "cannot set stepSize: it is a Fixed parameter",
            |f| fmi3SetFloat64(f.c, &6, 1, &2e-5, 1)),
        // Model Exchange: an output whose start value is an initial condition but that is not a
        // continuous state stays unsettable after initialization (Torsional's wheel speed).
        spec!(TO, Me, [Event, Continuous],
            "fmi3SetFloat64", "cannot set omega2: it is an output whose start value",
            |f| fmi3SetFloat64(f.c, &19, 1, &1.0, 1)),
        // Calculated variables, never.
        spec!(ALL_MODELS, Any, [Instantiated, Initialization, Event, Continuous, Step],
            "fmi3SetFloat64", "cannot set {calculated}: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &f.model.calculated().0, 1, &0.5, 1)),
        spec!(GP, Any, [Instantiated, Initialization, Event, Step],
            "fmi3SetFloat64", "cannot set poincareTime: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &33, 1, &0.5, 1)),
        spec!(GP, Any, [Initialization, Event, Step],
            "fmi3SetInt32", "cannot set poincareCount: it is calculated by the model",
            |f| fmi3SetInt32(f.c, &32, 1, &1, 1)),
        spec!(GP, Any, [Instantiated, Event],
            "fmi3SetInt32", "cannot set contact: it is calculated by the model",
            |f| fmi3SetInt32(f.c, &16, 1, &1, 1)),
        spec!(GP, Any, [Instantiated, Continuous],
            "fmi3SetFloat64", "cannot set gapDrive: it is calculated by the model",
            |f| fmi3SetFloat64(f.c, &29, 1, &0.5, 1)),
        spec!(GP, Any, [Initialization, Step],
            "fmi3SetInt32", "cannot set stmExponent: it is calculated by the model",
            |f| fmi3SetInt32(f.c, &28, 1, &0, 1)),
        spec!(TO, Any, [Event, Step],
            "fmi3SetInt32", "cannot set contact: it is calculated by the model",
            |f| fmi3SetInt32(f.c, &23, 1, &0, 1)),
        // The structural parameter: only in Instantiated and Configuration Mode.
        spec!(GP, Any, [Initialization, Event, Step],
            "fmi3SetUInt64", "cannot set poincareCapacity: it is a structural parameter: set it in Instantiated or ConfigurationMode",
            |f| fmi3SetUInt64(f.c, &31, 1, &9, 1)),
        // Configuration Mode: only structural parameters.
        spec!(GP, Any, [Configuration],
            "fmi3SetFloat64", "cannot set xi: only structural parameters may be set in ConfigurationMode",
            |f| fmi3SetFloat64(f.c, &1, 1, &0.07, 1)),
        spec!(GP, Any, [Configuration],
            "fmi3SetFloat64", "cannot set x: only structural parameters may be set in ConfigurationMode",
            |f| fmi3SetFloat64(f.c, &12, 1, &0.3, 1)),
        spec!(GP, Any, [Configuration],
            "fmi3SetInt32", "cannot set stepsPerPeriod: only structural parameters may be set in ConfigurationMode",
            |f| fmi3SetInt32(f.c, &8, 1, &100, 1)),
        spec!(GP, Any, [Configuration],
            "fmi3SetBoolean", "cannot set locateContacts: only structural parameters may be set in ConfigurationMode",
            |f| fmi3SetBoolean(f.c, &10, 1, &0, 1)),
        // ---- the structural parameter's values
        spec!(GP, Any, [Instantiated, Configuration],
            "fmi3SetUInt64", "poincareCapacity = 0 is below its minimum 1",
            |f| fmi3SetUInt64(f.c, &31, 1, &0, 1)),
        spec!(GP, Any, [Instantiated, Configuration],
            "fmi3SetUInt64", "poincareCapacity = 1000001 is above its maximum 1000000",
            |f| fmi3SetUInt64(f.c, &31, 1, &1_000_001, 1)),
        spec!(GP, Any, [Instantiated, Configuration],
            "fmi3SetUInt64", "is beyond 2^53",
            |f| fmi3SetUInt64(f.c, &31, 1, &(1 << 60), 1)),
        spec!(GP, Any, [Configuration],
            "fmi3SetUInt64", "is beyond 2^53",
            |f| fmi3SetUInt64(f.c, &31, 1, &u64::MAX, 1)),
        // ---- Booleans other than 0 and 1
        spec!(GEARS, Any, [Instantiated, Initialization],
            "fmi3SetBoolean", "must be fmi3False (0) or fmi3True (1), got the byte 2",
            |f| fmi3SetBoolean(f.c, f.model.first(VarType::Boolean).as_ptr(), 1, &2, 1)),
        spec!(GEARS, Any, [Instantiated],
            "fmi3SetBoolean", "must be fmi3False (0) or fmi3True (1), got the byte 255",
            |f| {
                let refs = [f.model.first(VarType::Boolean)[0]; 2];
                fmi3SetBoolean(f.c, refs.as_ptr(), 2, [0, 255].as_ptr(), 2)
            }),
        // ---- unknown value references and wrong types
        spec!(ALL_MODELS, Any, [Instantiated, Continuous, Step, Terminated],
            "fmi3GetFloat64", "unknown value reference 1000",
            |f| fmi3GetFloat64(f.c, [f.model.input().0, 1000].as_ptr(), 2, buffer(2).as_mut_ptr(), 2)),
        spec!(ALL_MODELS, Any, [Initialization, Event, Step],
            "fmi3SetFloat64", "unknown value reference 4294967295",
            |f| fmi3SetFloat64(f.c, &u32::MAX, 1, &0.5, 1)),
        spec!(ALL_MODELS, Any, [Event, Continuous, Step],
            "fmi3GetInt32", "unknown value reference 0",
            |f| fmi3GetInt32(f.c, &0, 1, &mut 0, 1)),
        spec!(GP, Any, [Event, Continuous, Step],
            "fmi3GetInt32", "value reference 12 is x (Real), not a Integer variable",
            |f| fmi3GetInt32(f.c, &12, 1, &mut 0, 1)),
        spec!(GP, Any, [Instantiated, Step],
            "fmi3GetFloat64", "value reference 31 is poincareCapacity (UInt64), not a Real variable",
            |f| fmi3GetFloat64(f.c, &31, 1, &mut 0.0, 1)),
        spec!(GP, Any, [Instantiated, Event],
            "fmi3SetBoolean", "value reference 1 is xi (Real), not a Boolean variable",
            |f| fmi3SetBoolean(f.c, &1, 1, &1, 1)),
        spec!(GP, Any, [Configuration, Step],
            "fmi3GetUInt64", "value reference 8 is stepsPerPeriod (Integer), not a UInt64 variable",
            |f| fmi3GetUInt64(f.c, &8, 1, &mut 0, 1)),
        spec!(GP, Any, [Initialization],
            "fmi3SetUInt64", "value reference 8 is stepsPerPeriod (Integer), not a UInt64 variable",
            |f| fmi3SetUInt64(f.c, &8, 1, &100, 1)),
        spec!(TO, Any, [Continuous, Step],
            "fmi3GetInt32", "value reference 14 is T1 (Real), not a Integer variable",
            |f| fmi3GetInt32(f.c, &14, 1, &mut 0, 1)),
        spec!(MO, Any, [Instantiated, Step],
            "fmi3GetBoolean", "value reference 1 is stallTorque (Real), not a Boolean variable",
            |f| fmi3GetBoolean(f.c, &1, 1, &mut 0, 1)),
        spec!(SH, Any, [Instantiated, Continuous, Step],
            "fmi3GetInt32", "value reference 1 is stiffness (Real), not a Integer variable",
            |f| fmi3GetInt32(f.c, &1, 1, &mut 0, 1)),
        spec!(LO, Any, [Event, Step],
            "fmi3SetBoolean", "value reference 6 is stepSize (Real), not a Boolean variable",
            |f| fmi3SetBoolean(f.c, &6, 1, &1, 1)),
        // ---- the types no variable has (and clocks, binaries)
        spec!(ALL_MODELS, Any, [Instantiated, Continuous, Terminated],
            "fmi3GetFloat32", "this model has no Float32 variables",
            |f| fmi3GetFloat32(f.c, &1, 1, &mut 0.0, 1)),
        spec!(ALL_MODELS, Any, [Event, Step],
            "fmi3SetFloat32", "this model has no Float32 variables",
            |f| fmi3SetFloat32(f.c, &1, 1, &0.5, 1)),
        spec!(ALL_MODELS, Any, [Initialization, Step],
            "fmi3GetInt8", "this model has no Int8 variables",
            |f| fmi3GetInt8(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Instantiated],
            "fmi3SetInt8", "this model has no Int8 variables",
            |f| fmi3SetInt8(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Event],
            "fmi3GetUInt8", "this model has no UInt8 variables",
            |f| fmi3GetUInt8(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Step, Initialization],
            "fmi3SetUInt8", "this model has no UInt8 variables",
            |f| fmi3SetUInt8(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Continuous, Step],
            "fmi3GetInt16", "this model has no Int16 variables",
            |f| fmi3GetInt16(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Event],
            "fmi3SetInt16", "this model has no Int16 variables",
            |f| fmi3SetInt16(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Terminated],
            "fmi3GetUInt16", "this model has no UInt16 variables",
            |f| fmi3GetUInt16(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Instantiated, Step],
            "fmi3SetUInt16", "this model has no UInt16 variables",
            |f| fmi3SetUInt16(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Instantiated],
            "fmi3GetUInt32", "this model has no UInt32 variables",
            |f| fmi3GetUInt32(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Initialization],
            "fmi3SetUInt32", "this model has no UInt32 variables",
            |f| fmi3SetUInt32(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Step, Continuous],
            "fmi3GetInt64", "this model has no Int64 variables",
            |f| fmi3GetInt64(f.c, &1, 1, &mut 0, 1)),
        spec!(ALL_MODELS, Any, [Event, Step],
            "fmi3SetInt64", "this model has no Int64 variables",
            |f| fmi3SetInt64(f.c, &1, 1, &1, 1)),
        spec!(ALL_MODELS, Any, [Event, Continuous],
            "fmi3GetString", "this model has no String variables",
            |f| fmi3GetString(f.c, &1, 1, &mut null(), 1)),
        spec!(ALL_MODELS, Any, [Instantiated, Step],
            "fmi3SetString", "this model has no String variables",
            |f| fmi3SetString(f.c, &1, 1, &c"text".as_ptr(), 1)),
        spec!(ALL_MODELS, Any, [Initialization, Continuous, Step],
            "fmi3GetBinary", "this model has no Binary variables",
            |f| fmi3GetBinary(f.c, &1, 1, &mut 0, &mut null(), 1)),
        spec!(ALL_MODELS, Any, [Instantiated, Event, Step],
            "fmi3SetBinary", "this model has no Binary variables",
            |f| fmi3SetBinary(f.c, &1, 1, &3, &[1u8, 2, 3].as_ptr(), 1)),
    ]
}

/// The model's own refusals: unstable sub-steps (Co-Simulation).
fn model_specs() -> Vec<Spec> {
    vec![
        spec!(
            GP,
            Cs,
            [Initialization],
            "fmi3ExitInitializationMode",
            "is unstable",
            |f| fmi3ExitInitializationMode(f.c)
        )
        .around(
            // SAFETY (both): see the file comment.
            |f| assert_eq!(unsafe { fmi3SetInt32(f.c, &8, 1, &1, 1) }, OK),
            |f| assert_eq!(unsafe { fmi3SetInt32(f.c, &8, 1, &200, 1) }, OK),
        ),
        spec!(
            TO,
            Cs,
            [Initialization],
            "fmi3ExitInitializationMode",
            "is unstable for RK4 on the mesh mode",
            |f| fmi3ExitInitializationMode(f.c)
        )
        .around(
            |f| assert_eq!(f.set_f64(12, 1e-3), OK),
            |f| assert_eq!(f.set_f64(12, 2e-6), OK),
        ),
        spec!(
            GP,
            Cs,
            [Event, Step],
            "fmi3SetFloat64",
            "is unstable",
            |f| fmi3SetFloat64(f.c, &1, 1, &1e5, 1)
        ),
        // Load: stepSize 0.5 s against a decay rate of 50 1/s (viscous 1 N.m.s/rad on 0.02
        // kg.m2), and 1e-5 s against 5e5 1/s.
        spec!(
            LO,
            Cs,
            [Initialization],
            "fmi3ExitInitializationMode",
            "is unstable for RK4 on the linearised resistance",
            |f| fmi3ExitInitializationMode(f.c)
        )
        .around(
            |f| assert_eq!((f.set_f64(6, 0.5), f.set_f64(4, 1.0)), (OK, OK)),
            |f| assert_eq!(f.set_f64(6, 1e-5), OK),
        ),
        spec!(
            LO,
            Cs,
            [Step],
            "fmi3SetFloat64",
            "is unstable for RK4 on the linearised resistance",
            |f| fmi3SetFloat64(f.c, &4, 1, &1e4, 1)
        ),
    ]
}

/// fmi3DoStep's step size and communication point; fmi3SetTime; fmi3SetContinuousStates.
fn time_and_state_specs() -> Vec<Spec> {
    vec![
        // ---- fmi3DoStep
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got NaN",
            |f| fmi3DoStep(f.c, f.time(), f64::NAN, 0, &mut 0, &mut 0, &mut 0, &mut 0.0)
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got inf",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f64::INFINITY,
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got -",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                -f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got 0",
            |f| fmi3DoStep(f.c, f.time(), 0.0, 0, &mut 0, &mut 0, &mut 0, &mut 0.0)
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got -0",
            |f| fmi3DoStep(f.c, f.time(), -0.0, 0, &mut 0, &mut 0, &mut 0, &mut 0.0)
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "currentCommunicationPoint NaN does not match the instance time",
            |f| fmi3DoStep(
                f.c,
                f64::NAN,
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "currentCommunicationPoint inf does not match the instance time",
            |f| fmi3DoStep(
                f.c,
                f64::INFINITY,
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "does not match the instance time",
            |f| fmi3DoStep(
                f.c,
                f.time() + f.model.step(),
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "does not match the instance time",
            |f| fmi3DoStep(
                f.c,
                0.0,
                f.model.step(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            ALL_MODELS,
            Cs,
            [Step],
            "fmi3DoStep",
            "after stopTime",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.stop(),
                0,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        // ---- fmi3SetTime (§3.2.1: time >= startTime; past the stop time is an error, §2.3.3)
        spec!(
            ALL_MODELS,
            Me,
            [Event, Continuous],
            "fmi3SetTime",
            "time must be finite, got NaN",
            |f| fmi3SetTime(f.c, f64::NAN)
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Continuous],
            "fmi3SetTime",
            "time must be finite, got inf",
            |f| fmi3SetTime(f.c, f64::INFINITY)
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Event],
            "fmi3SetTime",
            "time must be finite, got -inf",
            |f| fmi3SetTime(f.c, f64::NEG_INFINITY)
        ),
        spec!(
            ALL_MODELS,
            Me,
            [Event, Continuous],
            "fmi3SetTime",
            "time -1 is before the start time 0",
            |f| fmi3SetTime(f.c, -1.0)
        ),
        // §3.2.1: not before the last fmi3EnterEventMode (prepared: at t = step) ...
        spec!(
            ALL_MODELS,
            Me,
            [Event],
            "fmi3SetTime",
            "the last event or the second-last completed integrator step",
            |f| fmi3SetTime(f.c, f.time() / 2.0)
        ),
        // ... nor before the second-last fmi3CompletedIntegratorStep (prepared: one at t = step,
        // then one more at 2·step).
        spec!(
            ALL_MODELS,
            Me,
            [Continuous],
            "fmi3SetTime",
            "the last event or the second-last completed integrator step",
            |f| fmi3SetTime(f.c, f.model.step() / 2.0)
        )
        .around(
            |f| {
                assert_eq!(fmi3SetTime(f.c, 2.0 * f.model.step()), OK);
                assert_eq!(f.completed_integrator_step(), OK);
            },
            |_| {},
        ),
        // ---- fmi3SetContinuousStates
        spec!(
            STATEFUL,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "must be finite, got NaN",
            |f| {
                let mut x = f.model.legal_states();
                x[0] = f64::NAN;
                fmi3SetContinuousStates(f.c, x.as_ptr(), x.len())
            }
        ),
        spec!(
            GP,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 1 (v) must be finite, got inf",
            |f| fmi3SetContinuousStates(f.c, [0.1, f64::INFINITY, 1.0, 0.0].as_ptr(), 4)
        ),
        spec!(
            GP,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 3 (tangentV) must be finite, got -inf",
            |f| fmi3SetContinuousStates(f.c, [0.1, 0.2, 1.0, f64::NEG_INFINITY].as_ptr(), 4)
        ),
        spec!(
            GP,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 0: x = 2000000 is above its maximum 1000000",
            |f| fmi3SetContinuousStates(f.c, [2e6, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        spec!(
            GP,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "the tangent vector (tangentX, tangentV) = (0, 0) has no direction",
            |f| fmi3SetContinuousStates(f.c, [0.1, 0.2, 0.0, 0.0].as_ptr(), 4)
        ),
        spec!(
            TO,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 4 (dissipatedEnergy) must be finite, got NaN",
            |f| fmi3SetContinuousStates(f.c, [0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0].as_ptr(), 6)
        ),
        spec!(
            SH,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 1 (dissipatedEnergy) must be finite, got inf",
            |f| fmi3SetContinuousStates(f.c, [0.0, f64::INFINITY].as_ptr(), 2)
        ),
        spec!(
            LO,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "state 0: angle = 2000000000000 is above its maximum 1000000000000",
            |f| fmi3SetContinuousStates(f.c, [2e12, 0.0, 0.0, 0.0].as_ptr(), 4)
        ),
        // ---- Model Exchange states set with fmi3SetFloat64 (Event and Continuous-Time Mode):
        // checked as fmi3SetContinuousStates checks them, the whole call refused for one bad value
        spec!(
            STATEFUL,
            Me,
            [Event, Continuous],
            "fmi3SetFloat64",
            "must be finite, got NaN",
            |f| {
                let (state, ..) = f.model.a_state().unwrap();
                let (input, _, value) = f.model.input();
                fmi3SetFloat64(
                    f.c,
                    [input, state].as_ptr(),
                    2,
                    [value, f64::NAN].as_ptr(),
                    2,
                )
            }
        ),
        spec!(
            STATEFUL,
            Me,
            [Event, Continuous],
            "fmi3SetFloat64",
            "is above its maximum",
            |f| {
                let (state, ..) = f.model.a_state().unwrap();
                let (input, _, value) = f.model.input();
                fmi3SetFloat64(f.c, [state, input].as_ptr(), 2, [2e12, value].as_ptr(), 2)
            }
        ),
        spec!(
            GP,
            Me,
            [Event, Continuous],
            "fmi3SetFloat64",
            "the tangent vector (tangentX, tangentV) = (0, 0) has no direction",
            |f| fmi3SetFloat64(f.c, [12, 20, 21].as_ptr(), 3, [0.1, 0.0, -0.0].as_ptr(), 3)
        ),
        spec!(
            GP,
            Me,
            [Event, Continuous],
            "fmi3SetFloat64",
            "the norm of the tangent vector",
            |f| fmi3SetFloat64(f.c, [20, 21].as_ptr(), 2, [f64::MAX, -f64::MAX].as_ptr(), 2)
        ),
        // A state with a value that is fine, and a parameter that is not settable here.
        spec!(
            STATEFUL,
            Me,
            [Continuous],
            "fmi3SetFloat64",
            "cannot set {tunable}",
            |f| {
                let (state, ..) = f.model.a_state().unwrap();
                let (tunable, _, value) = f.model.tunable();
                fmi3SetFloat64(f.c, [state, tunable].as_ptr(), 2, [0.25, value].as_ptr(), 2)
            }
        ),
    ]
}

/// A serialized state with its state-machine code replaced (and the checksum made valid again).
/// Layout: magic (8 bytes), format version (4), token length (4), token, payload length (4),
/// payload (its first byte is the state code), FNV-1a-64 checksum (8).
fn with_state_code(mut blob: Vec<u8>, code: u8) -> Vec<u8> {
    let length = u32::from_le_bytes(blob[12..16].try_into().unwrap()) as usize;
    blob[20 + length] = code;
    reseal(&mut blob);
    blob
}

fn reseal(blob: &mut [u8]) {
    let n = blob.len() - 8;
    let checksum = gearpair::core::checksum::fnv1a_64(&blob[..n]).to_le_bytes();
    blob[n..].copy_from_slice(&checksum);
}

/// A state of another, running instance of the same model and kind.
fn foreign_state(f: &Fmu3) -> (Fmu3, fmi3FMUState) {
    let phase = if f.kind.is_me() { Continuous } else { Step };
    let other = prepared(f.model, f.kind, phase);
    let state = other.state();
    (other, state)
}

/// A serialized running state of `model` in the other interface than `kind`.
fn other_interface_blob(model: Model, kind: Kind) -> Vec<u8> {
    let (other, phase) = if kind.is_me() {
        (
            Kind::Cs {
                event_mode: false,
                early_return: false,
            },
            Step,
        )
    } else {
        (Kind::Me, Continuous)
    };
    prepared(model, other, phase).serialized()
}

/// States of other instances, models, interfaces and FMI versions; freed, damaged and garbage.
fn fmu_state_specs() -> Vec<Spec> {
    vec![
        spec!(ALL_MODELS, Any, [Instantiated, Event, Continuous, Step, Terminated],
            "fmi3SetFMUState", "FMUstate was not created by this instance, or was already freed",
            |f| {
                let (_other, state) = foreign_state(f);
                fmi3SetFMUState(f.c, state)
            }),
        spec!(ALL_MODELS, Any, [Initialization, Continuous, Step],
            "fmi3SetFMUState", "FMUstate was not created by this instance, or was already freed",
            |f| {
                let mut state = f.state();
                let handle = state;
                assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
                assert!(state.is_null());
                fmi3SetFMUState(f.c, handle)
            }),
        spec!(ALL_MODELS, Any, [Event, Step],
            "fmi3SetFMUState", "FMUstate was not created by this instance",
            |f| fmi3SetFMUState(f.c, 0x1234 as fmi3FMUState)),
        spec!(ALL_MODELS, Any, [Continuous, Step, Instantiated],
            "fmi3SetFMUState", "FMUstate is NULL",
            |f| fmi3SetFMUState(f.c, null_mut())),
        spec!(ALL_MODELS, Any, [Continuous, Step],
            "fmi3FreeFMUState", "FMUState was not created by this instance, or was already freed",
            |f| {
                let (_other, mut state) = foreign_state(f);
                fmi3FreeFMUState(f.c, &mut state)
            }),
        spec!(ALL_MODELS, Any, [Event, Terminated],
            "fmi3FreeFMUState", "FMUState was not created by this instance, or was already freed",
            |f| {
                let mut state = f.state();
                let mut copy = state;
                assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
                fmi3FreeFMUState(f.c, &mut copy)
            }),
        spec!(ALL_MODELS, Any, [Instantiated, Step, Continuous],
            "fmi3SerializedFMUStateSize", "FMUstate was not created by this instance",
            |f| {
                let (_other, state) = foreign_state(f);
                fmi3SerializedFMUStateSize(f.c, state, &mut 0)
            }),
        spec!(ALL_MODELS, Any, [Event, Step, Continuous],
            "fmi3SerializeFMUState", "is smaller than the serialized state",
            |f| {
                let mut buffer = [0u8; 32];
                fmi3SerializeFMUState(f.c, f.state(), buffer.as_mut_ptr(), buffer.len())
            }),
        spec!(ALL_MODELS, Any, [Terminated, Step],
            "fmi3SerializeFMUState", "FMUstate was not created by this instance",
            |f| {
                let (_other, state) = foreign_state(f);
                let mut buffer = vec![0u8; 1 << 16];
                fmi3SerializeFMUState(f.c, state, buffer.as_mut_ptr(), buffer.len())
            }),
        // ---- damaged and foreign blobs
        spec!(ALL_MODELS, Any, [Event, Continuous, Step],
            "fmi3DeserializeFMUState", "the serialized state is truncated",
            |f| {
                let blob = f.serialized();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len() - 9, &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Instantiated, Step, Continuous],
            "fmi3DeserializeFMUState", "checksum mismatch",
            |f| {
                let mut blob = f.serialized();
                let at = blob.len() - 20;
                blob[at] ^= 0x10;
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Initialization, Step],
            "fmi3DeserializeFMUState", "trailing bytes after its checksum",
            |f| {
                let mut blob = f.serialized();
                blob.push(0);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Event, Terminated],
            "fmi3DeserializeFMUState", "too short to be a state of this FMU",
            |f| fmi3DeserializeFMUState(f.c, [0u8; 4].as_ptr(), 4, &mut null_mut())),
        spec!(ALL_MODELS, Any, [Continuous, Step, Instantiated],
            "fmi3DeserializeFMUState", "the serialized state belongs to another model or interface",
            |f| {
                let other = match f.model {
                    GearPair => Torsional,
                    Torsional => Motor,
                    Motor => Shaft,
                    Shaft => Load,
                    Load => GearPair,
                };
                let blob = prepared(other, Kind::Me, Continuous).serialized();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(GP, Any, [Event, Continuous, Step],
            "fmi3DeserializeFMUState", "the serialized state belongs to another model or interface",
            |f| {
                // The FMI 2.0 state of the same model.
                let fmu2 = common::Fmu::stepping(&[]);
                assert_eq!(fmu2.step(0.0, 1.5), 0);
                let blob: Vec<u8> = fmu2.serialized_state().iter().map(|&b| b as u8).collect();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Instantiated, Event, Continuous, Step, Terminated],
            "fmi3DeserializeFMUState", "the serialized state is of the other interface",
            |f| {
                let blob = other_interface_blob(f.model, f.kind);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Me, [Continuous, Event],
            "fmi3DeserializeFMUState", "the serialized state is in StepMode but has Model Exchange states running",
            |f| {
                let blob = with_state_code(f.serialized(), 5);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Cs, [Step],
            "fmi3DeserializeFMUState", "the serialized state is in ContinuousTimeMode but has a Co-Simulation simulator running",
            |f| {
                let blob = with_state_code(f.serialized(), 4);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Continuous, Step],
            "fmi3DeserializeFMUState", "the serialized state is in Instantiated but has",
            |f| {
                let blob = with_state_code(f.serialized(), 0);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Instantiated],
            "fmi3DeserializeFMUState", "the serialized state is in EventMode but has no interface",
            |f| {
                let blob = with_state_code(f.serialized(), 3);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Event, Step],
            "fmi3DeserializeFMUState", "the serialized state has state code 7",
            |f| {
                let blob = with_state_code(f.serialized(), 7);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
        spec!(ALL_MODELS, Any, [Continuous, Step],
            "fmi3DeserializeFMUState", "the serialized state has state code 200",
            |f| {
                let blob = with_state_code(f.serialized(), 200);
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }),
    ]
}

fn cases() -> Vec<Case> {
    let mut cases = state_cases();
    let mut specs = argument_specs();
    specs.extend(value_specs());
    specs.extend(model_specs());
    specs.extend(time_and_state_specs());
    specs.extend(fmu_state_specs());
    cases.extend(expand_specs(specs));
    cases
}

/// Run one case: a refusal with fmi3Error, the message, nothing changed, still usable.
fn run_case(case: &Case) -> Result<(), String> {
    let f = prepared(case.model, case.kind, case.phase);
    if let Some(setup) = case.setup {
        setup(&f);
    }
    let before = observe(&f, case.phase);
    let logged_before = f.log_len();
    let status = (case.call)(&f);
    let new = f.messages()[logged_before..].to_vec();
    let prefix = format!("{}: ", case.name);
    let named = new
        .iter()
        .any(|(s, _, m)| *s == ERROR && m.starts_with(&prefix) && m.len() > prefix.len());
    let explained = new
        .iter()
        .any(|(_, _, m)| m.starts_with(&prefix) && case.phrases.iter().any(|p| m.contains(p)));
    let fatal = new.iter().any(|(s, _, _)| *s == FATAL);
    let problem = if status != ERROR {
        Some(format!("status {status}"))
    } else if fatal {
        Some("fmi3Fatal logged".into())
    } else if !named {
        Some("no fmi3Error message starting with the function's name".into())
    } else if !explained {
        Some(format!("the message does not say {:?}", case.phrases))
    } else if observe(&f, case.phase) != before {
        Some("VALUES CHANGED".into())
    } else {
        if let Some(repair) = case.repair {
            repair(&f);
        }
        still_usable(&f, case.phase).err()
    };
    match problem {
        None => Ok(()),
        Some(problem) => Err(format!(
            "{} on {:?} {:?} in {:?}: {problem}; logged {:?}",
            case.name,
            case.model,
            case.kind,
            case.phase,
            new.iter().map(|(_, _, m)| m).collect::<Vec<_>>()
        )),
    }
}

fn run_all(cases: &[Case]) -> Vec<String> {
    cases.iter().filter_map(|c| run_case(c).err()).collect()
}

#[test]
fn every_fmi3_misuse_is_refused_and_changes_nothing() {
    let cases = cases();
    assert!(cases.len() > 2000, "the matrix has {} cases", cases.len());
    common::report("misuse_fmi3", "misuse cases refused", cases.len());
    // Every model, interface kind, state and function is in it.
    for model in ALL_MODELS {
        for kind in kinds_of(model) {
            for phase in PHASES.iter().filter(|p| p.reachable(model, kind)) {
                assert!(
                    cases
                        .iter()
                        .any(|c| (c.model, c.kind, c.phase) == (model, kind, *phase)),
                    "no case for {model:?} {kind:?} {phase:?}"
                );
            }
        }
    }
    // fmi3Reset is allowed in every state but Fatal (the handle test refuses it).
    for entry in entries().iter().filter(|e| e.name != "fmi3Reset") {
        assert!(
            cases.iter().any(|c| c.name == entry.name),
            "{} is never refused",
            entry.name
        );
    }
    let failures = run_all(&cases);
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The table the other way round: every function that is not an unsupported optional one, with
/// legal arguments, succeeds in every state where the standard allows it (the documented
/// leniencies included), and logs no error.
#[test]
fn every_allowed_call_succeeds() {
    let mut failures = Vec::new();
    let mut count = 0;
    for entry in entries() {
        for model in ALL_MODELS {
            for kind in kinds_of(model) {
                for phase in PHASES.iter().copied().filter(|p| p.reachable(model, kind)) {
                    if standard_refusal(&entry, model, kind, phase).is_some() {
                        continue;
                    }
                    count += 1;
                    let f = prepared(model, kind, phase);
                    let status = (entry.call)(f.c, &f);
                    let errors: Vec<_> =
                        f.messages().into_iter().filter(|m| m.0 >= ERROR).collect();
                    if status != OK || !errors.is_empty() {
                        failures.push(format!(
                            "{} on {model:?} {kind:?} in {phase:?}: status {status}, {errors:?}",
                            entry.name
                        ));
                    }
                }
            }
        }
    }
    assert!(count > 1500, "{count} allowed calls");
    common::report("misuse_fmi3", "allowed calls that succeed", count);
    assert!(
        failures.is_empty(),
        "{} of {count} allowed calls failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---- handles --------------------------------------------------------------------------------------

/// NULL, freed and foreign (FMI 2.0) instance handles: every function returns fmi3Error, with
/// nothing to log to, and nothing happens to live instances.
#[test]
fn null_freed_and_foreign_handles_are_refused_by_every_function() {
    let live = prepared(GearPair, Kind::Me, Continuous);
    let before = observe(&live, Continuous);
    let freed = Fmu3::new(GearPair, Kind::Me);
    let stale = freed.c;
    drop(freed);
    let cs = Fmu3::new(Torsional, CS_BOTH);
    let stale_cs = {
        let f = Fmu3::new(Torsional, CS_BOTH);
        f.c
    };
    let fmi2 = common::Fmu::new();
    let logged = (live.log_len(), cs.log_len(), fmi2.log_len());
    for entry in entries() {
        for (handle, what) in [
            (null_mut(), "NULL"),
            (stale, "a freed Model Exchange instance"),
            (stale_cs, "a freed Co-Simulation instance"),
            (fmi2.c, "an FMI 2.0 instance"),
            (0xdead_0000usize as fmi3Instance, "garbage"),
        ] {
            let reference = if entry.belongs == Belongs::Cs {
                &cs
            } else {
                &live
            };
            let status = (entry.call)(handle, reference);
            assert_eq!(status, ERROR, "{} with {what}", entry.name);
        }
    }
    common::report("misuse_fmi3 handles", "functions x bad handles", entries().len() * 5);
    // A freed handle stays freed: a second fmi3FreeInstance, and one of NULL, are harmless.
    fmi3FreeInstance(stale);
    fmi3FreeInstance(null_mut());
    assert_eq!(
        (live.log_len(), cs.log_len(), fmi2.log_len()),
        logged,
        "the live instances were told nothing"
    );
    assert_eq!(observe(&live, Continuous), before);
    assert_eq!(fmi2.all_values().len(), 17);
    assert_eq!(still_usable(&live, Continuous), Ok(()));
}

/// Instantiation that must fail: NULL (logged if there is a logger), never a half-made instance.
#[test]
fn instantiation_misuse_returns_null_with_a_message() {
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(CStr::from_ptr(fmi3GetVersion()).to_str(), Ok("3.0"));
    }
    let token = CString::new(GearPair.token()).unwrap();
    let cs =
        |name: *const c_char, token: *const c_char, flags: [u8; 3]| -> (fmi3Instance, Box<Log>) {
            let log: Box<Log> = Box::default();
            let env = &*log as *const Log as *mut c_void;
            // SAFETY: see the file comment.
            let c = unsafe {
                fmi3InstantiateCoSimulation(
                    name,
                    token,
                    null(),
                    0,
                    flags[0],
                    flags[1],
                    flags[2],
                    null(),
                    0,
                    env,
                    Some(record),
                    None,
                )
            };
            (c, log)
        };
    let cases: Vec<(&str, (fmi3Instance, Box<Log>))> = vec![
        (
            "instantiationToken is NULL",
            cs(c"x".as_ptr(), null(), [0, 0, 0]),
        ),
        (
            "instantiationToken {wrong} matches none of this binary's models",
            cs(c"x".as_ptr(), c"{wrong}".as_ptr(), [0, 0, 0]),
        ),
        (
            "instanceName is NULL",
            cs(null(), token.as_ptr(), [0, 0, 0]),
        ),
        (
            "loggingOn must be fmi3False or fmi3True, got the byte 2",
            cs(c"x".as_ptr(), token.as_ptr(), [2, 0, 0]),
        ),
        (
            "eventModeUsed must be fmi3False or fmi3True, got the byte 7",
            cs(c"x".as_ptr(), token.as_ptr(), [0, 7, 0]),
        ),
        (
            "earlyReturnAllowed must be fmi3False or fmi3True, got the byte 255",
            cs(c"x".as_ptr(), token.as_ptr(), [0, 1, 255]),
        ),
    ];
    for (phrase, (c, log)) in &cases {
        assert!(c.is_null(), "{phrase}: instantiated");
        let log = log.lock().unwrap();
        assert!(
            log.iter().any(|(s, _, m)| *s == ERROR
                && m.starts_with("fmi3InstantiateCoSimulation: ")
                && m.contains(phrase)),
            "{phrase}: {log:?}"
        );
    }
    let log: Box<Log> = Box::default();
    let env = &*log as *const Log as *mut c_void;
    // SAFETY: see the file comment.
    unsafe {
        let me = fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            c"{0}".as_ptr(),
            null(),
            0,
            0,
            env,
            Some(record),
        );
        assert!(me.is_null());
        let se = fmi3InstantiateScheduledExecution(
            c"x".as_ptr(),
            token.as_ptr(),
            null(),
            0,
            0,
            env,
            Some(record),
            None,
            None,
            None,
        );
        assert!(se.is_null());
        // Without a logger: NULL, silently.
        assert!(fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            null(),
            null(),
            0,
            0,
            null_mut(),
            None
        )
        .is_null());
    }
    let log = log.lock().unwrap();
    assert!(
        log.iter().any(|(s, _, m)| *s == ERROR
            && m.starts_with("fmi3InstantiateModelExchange: ")
            && m.contains("matches none of this binary's models")),
        "{log:?}"
    );
    assert!(
        log.iter().any(|(s, _, m)| *s == ERROR
            && m.starts_with("fmi3InstantiateScheduledExecution: ")
            && m.contains("Scheduled Execution is not provided")),
        "{log:?}"
    );
}

// ---- the documented Co-Simulation semantics -------------------------------------------------------

/// The contact gap of a model's state: how far it is from the nearest boundary of its contact
/// regions, relative to the clearance (GearPair: x ∓ b; Torsional: the indicators gapDrive and
/// gapBack).
fn contact_gap(f: &Fmu3) -> f64 {
    match f.model {
        GearPair => {
            let (x, b) = (f.f64(12), f.f64(3));
            (x - b).abs().min((x + b).abs()) / b.max(1.0)
        }
        Torsional => {
            let (drive, back, backlash) = (f.f64(35), f.f64(36), f.f64(9));
            drive.abs().min(back.abs()) / backlash
        }
        Motor | Shaft | Load => unreachable!("{:?} has no contacts", f.model),
    }
}

/// A Co-Simulation instance at t = 0 in Step Mode, with a motion that changes contact often:
/// GearPair from x = 0.7, v = −0.2 (light load, many impacts); Torsional rattling.
fn stepping(model: Model, kind: Kind) -> Fmu3 {
    let f = Fmu3::new(model, kind);
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    match model {
        GearPair => {
            assert_eq!(f.set_f64(12, 0.7), OK);
            assert_eq!(f.set_f64(13, -0.2), OK);
        }
        Torsional => {
            // Rattling: turning freely at 200 rad/s with a transmission error larger than
            // the backlash.
            assert_eq!(f.set_f64(10, 2e-5), OK);
            assert_eq!(f.set_f64(17, 200.0), OK);
            assert_eq!(f.set_f64(19, 100.0), OK);
        }
        Motor | Shaft | Load => {}
    }
    assert_eq!(fmi3ExitInitializationMode(f.c), OK, "{}", f.last_message());
    if kind.event_mode() {
        assert_eq!(f.update().0, OK);
        assert_eq!(fmi3EnterStepMode(f.c), OK);
    }
    f
}

/// Every scalar Float64 value of the instance (`time` included) as bits, but the
/// state-transition matrix of the last step (which depends on where the last step started).
fn reals(f: &Fmu3) -> Vec<u64> {
    let mut refs = vec![0u32];
    refs.extend(
        f.model
            .variables()
            .iter()
            .filter(|v| v.start.var_type() == VarType::Real && v.dimension.is_none())
            .filter(|v| !v.name.starts_with("stm"))
            .map(|v| v.value_reference),
    );
    refs.iter().map(|&vr| f.f64(vr).to_bits()).collect()
}

/// With earlyReturnAllowed, fmi3DoStep returns early at every located contact change:
/// earlyReturn, lastSuccessfulTime = the instance's time = the contact instant (the state on the
/// boundary of a contact region), and with eventModeUsed eventHandlingNeeded, after which the
/// importer goes through Event Mode (fmi3EnterEventMode, fmi3UpdateDiscreteStates with nothing
/// to report and nothing changed, fmi3EnterStepMode). Continuing from each return gives, at the
/// end, the result of one step without early return (to the last bits).
#[test]
fn early_return_stops_at_every_contact_change() {
    for (model, horizon) in [(GearPair, 20.0 * std::f64::consts::TAU), (Torsional, 1e-2)] {
        let plain = stepping(model, CS_PLAIN);
        let result = plain.step(0.0, horizon);
        assert_eq!(result.status, OK, "{}", plain.last_message());
        assert_eq!((result.early_return, result.event_handling_needed), (0, 0));
        for kind in [CS_EARLY, CS_BOTH] {
            let f = stepping(model, kind);
            let mut t = 0.0;
            let mut returns = 0;
            while horizon - t > 1e-12 * horizon {
                let r = f.step(t, horizon - t);
                let context = format!("{model:?} {kind:?} step from {t}");
                assert_eq!(r.status, OK, "{context}: {}", f.last_message());
                assert_eq!(r.terminate, 0, "{context}");
                assert_eq!(
                    r.last_successful_time.to_bits(),
                    f.time().to_bits(),
                    "{context}: lastSuccessfulTime is the instance time"
                );
                if r.early_return == 1 {
                    returns += 1;
                    assert!(
                        r.last_successful_time > t && r.last_successful_time < horizon,
                        "{context}: returned at {}",
                        r.last_successful_time
                    );
                    assert!(
                        contact_gap(&f) < 1e-9,
                        "{context}: returned at {} off a contact boundary (gap {})",
                        r.last_successful_time,
                        contact_gap(&f)
                    );
                    assert_eq!(
                        r.event_handling_needed,
                        kind.event_mode() as u8,
                        "{context}: eventHandlingNeeded"
                    );
                    if kind.event_mode() {
                        let before = reals(&f);
                        {
                            assert_eq!(fmi3EnterEventMode(f.c), OK, "{context}");
                            let (status, flags, _) = f.update();
                            assert_eq!((status, flags), (OK, [0; 5]), "{context}");
                            assert_eq!(fmi3EnterStepMode(f.c), OK, "{context}");
                        }
                        assert_eq!(reals(&f), before, "{context}: the event changed values");
                    }
                } else {
                    assert_eq!(r.early_return, 0, "{context}");
                    assert_eq!(r.event_handling_needed, 0, "{context}");
                    assert!(
                        (r.last_successful_time - horizon).abs() <= 1e-12 * horizon,
                        "{context}: ended at {}",
                        r.last_successful_time
                    );
                }
                t = r.last_successful_time;
            }
            assert!(
                returns >= 5,
                "{model:?} {kind:?}: only {returns} early returns"
            );
            // The same end, and the same values to the last bits (the stops split sub-steps
            // where the step without them splits them too, at the crossings).
            assert_eq!(f.time().to_bits(), plain.time().to_bits());
            for (a, b) in reals(&f).into_iter().zip(reals(&plain)) {
                let (a, b) = (f64::from_bits(a), f64::from_bits(b));
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                    "{model:?} {kind:?}: {a} differs from {b}, one step without early return"
                );
            }
        }
    }
}

/// Without earlyReturnAllowed every step reaches its end, also across contact changes, and no
/// event is reported even with eventModeUsed; the same for Motor, Shaft and Load, which never
/// return early (Load's steps are whole numbers of its RK4 sub-steps, Shaft's are exact).
#[test]
fn without_early_return_a_step_always_reaches_its_end() {
    for (model, kind, h) in [
        (GearPair, CS_PLAIN, 7.0),
        (GearPair, CS_EVENTS, 7.0),
        (Torsional, CS_PLAIN, 3e-4),
        (Torsional, CS_EVENTS, 3e-4),
        (Motor, CS_PLAIN, 0.02),
        (Motor, CS_EARLY, 0.02),
        (Shaft, CS_PLAIN, 0.02),
        (Shaft, CS_EARLY, 0.02),
        (Load, CS_PLAIN, 2e-3),
        (Load, CS_EARLY, 2e-3),
    ] {
        let f = stepping(model, kind);
        let mut t = 0.0;
        for i in 0..6 {
            let r = f.step(t, h);
            let context = format!("{model:?} {kind:?} step {i} from {t}");
            assert_eq!(r.status, OK, "{context}: {}", f.last_message());
            assert_eq!(
                (r.event_handling_needed, r.terminate, r.early_return),
                (0, 0, 0),
                "{context}"
            );
            let end = t + h;
            assert!(
                (r.last_successful_time - end).abs() <= 1e-12 * end,
                "{context}: ended at {}",
                r.last_successful_time
            );
            assert_eq!(
                f.time().to_bits(),
                r.last_successful_time.to_bits(),
                "{context}"
            );
            t = r.last_successful_time;
        }
    }
}

/// The structural parameter sizes the arrays: set in Instantiated (or Configuration Mode), the
/// poincare* arrays have that many elements (nValues counts them), and a Co-Simulation step over
/// three mesh periods records their ends, oldest first, zeros after them.
#[test]
fn the_poincare_arrays_follow_the_structural_parameter() {
    let period = std::f64::consts::TAU;
    let f = Fmu3::new(GearPair, CS_PLAIN);
    let read = |n: usize| {
        let mut values = vec![f64::NAN; n];
        // SAFETY: see the file comment.
        let status = unsafe { fmi3GetFloat64(f.c, &33, 1, values.as_mut_ptr(), n) };
        (status, values)
    };
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(fmi3SetUInt64(f.c, &31, 1, &5, 1), OK);
        assert_eq!(read(5), (OK, vec![0.0; 5]));
        assert_eq!(read(1000).0, ERROR);
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
    }
    assert_eq!(f.step(0.0, 3.5 * period).status, OK);
    let mut count = 0;
    // SAFETY: see the file comment.
    assert_eq!(unsafe { fmi3GetInt32(f.c, &32, 1, &mut count, 1) }, OK);
    assert_eq!(count, 3);
    let (status, times) = read(5);
    assert_eq!(status, OK);
    assert_eq!(times, vec![period, 2.0 * period, 3.0 * period, 0.0, 0.0]);
    // All four arrays at once: 20 values.
    let mut all = vec![f64::NAN; 20];
    // SAFETY: see the file comment.
    let status = unsafe { fmi3GetFloat64(f.c, [33, 34, 35, 36].as_ptr(), 4, all.as_mut_ptr(), 20) };
    assert_eq!(status, OK);
    assert_eq!(all[..5], times[..]);
}

// ---- deviations from the standard found by these tests, now fixed (regression tests) ------------

/// Found by these tests: fmi3EnterEventMode in Event Mode, fmi3EnterConfigurationMode for a model
/// without structural parameters, fmi3EvaluateDiscreteStates, and fmi3GetNumberOfContinuousStates
/// / fmi3GetNumberOfEventIndicators in Co-Simulation returned fmi3OK. FMI 3.0.2: fmi3EnterEventMode
/// changes from Continuous-Time Mode (§3.2.1) or Step Mode (§4.2.1) to Event Mode (the Reference
/// FMUs' MASK_fmi3EnterEventMode is ContinuousTimeMode | StepMode); fmi3EnterConfigurationMode
/// "must not be called if the FMU contains no structural parameter" (§2.3.2);
/// fmi3EvaluateDiscreteStates "may only be called if providesEvaluateDiscreteStates is true"
/// (§2.3.5; not declared); fmi3GetNumberOf* "can only be called in Model Exchange". Now each is
/// refused with fmi3Error ("not allowed in state EventMode", "has no structural parameters",
/// "providesEvaluateDiscreteStates is not declared", "a Model Exchange function"), changing
/// nothing. These cells are in the matrix; here they are run on their own.
#[test]
fn calls_the_standard_forbids_are_refused() {
    let formerly_accepted = |c: &Case| match c.name {
        "fmi3EnterEventMode" => c.phase == Event,
        "fmi3EnterConfigurationMode" => {
            !c.model.has_structural_parameters() && c.phase == Instantiated
        }
        "fmi3EvaluateDiscreteStates" => c.phase == Event,
        "fmi3GetNumberOfContinuousStates" | "fmi3GetNumberOfEventIndicators" => !c.kind.is_me(),
        _ => false,
    };
    let cases: Vec<Case> = state_cases()
        .into_iter()
        .filter(|c| formerly_accepted(c))
        .collect();
    for name in [
        "fmi3EnterEventMode",
        "fmi3EnterConfigurationMode",
        "fmi3EvaluateDiscreteStates",
        "fmi3GetNumberOfContinuousStates",
        "fmi3GetNumberOfEventIndicators",
    ] {
        assert!(cases.iter().any(|c| c.name == name), "{name} is not in it");
    }
    assert!(cases.len() > 40, "{}", cases.len());
    common::report("misuse_fmi3 regression", "calls the standard forbids", cases.len());
    let failures = run_all(&cases);
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // The messages name the rule.
    for (model, kind, phase, call, phrase) in [
        (
            Motor,
            CS_PLAIN,
            Instantiated,
            fmi3EnterConfigurationMode as extern "C" fn(fmi3Instance) -> fmi3Status,
            "Motor has no structural parameters",
        ),
        (
            Load,
            Kind::Me,
            Instantiated,
            fmi3EnterConfigurationMode,
            "has no structural parameters",
        ),
        (
            GearPair,
            Kind::Me,
            Event,
            fmi3EnterEventMode,
            "not allowed in state EventMode",
        ),
        (
            Torsional,
            CS_BOTH,
            Event,
            fmi3EnterEventMode,
            "not allowed in state EventMode",
        ),
        (
            GearPair,
            CS_EVENTS,
            Event,
            fmi3EvaluateDiscreteStates,
            "providesEvaluateDiscreteStates is not declared",
        ),
    ] {
        let f = prepared(model, kind, phase);
        assert_eq!(call(f.c), ERROR, "{model:?} {kind:?} {phase:?}");
        assert!(
            f.last_message().contains(phrase),
            "{model:?} {kind:?} {phase:?}: {}",
            f.last_message()
        );
    }
}

/// Found by these tests: Motor (hasEventMode = false) was instantiated with eventModeUsed =
/// fmi3True, and then went into Event Mode at fmi3ExitInitializationMode. FMI 3.0.2 §2.3.1:
/// "eventModeUsed ... may only be fmi3True, if hasEventMode = true, otherwise the FMU must raise
/// an error." Now fmi3InstantiateCoSimulation returns NULL with the error logged, for every model
/// without events (Motor, Shaft, Load), with or without earlyReturnAllowed; without eventModeUsed
/// they are instantiated, and the models with events are with it.
#[test]
fn models_without_events_refuse_event_mode_used() {
    for model in ALL_MODELS {
        for early_return in [0, 1] {
            let f = Fmu3::raw(model, CS_EVENTS, (1, early_return));
            let made = !f.c.is_null();
            let messages = f.messages();
            drop(f);
            if model.has_event_mode() {
                assert!(made, "{model:?}: {messages:?}");
                continue;
            }
            assert!(!made, "{model:?}: instantiated with eventModeUsed = true");
            assert!(
                messages.iter().any(|(s, _, m)| *s == ERROR
                    && m.starts_with("fmi3InstantiateCoSimulation: ")
                    && m.contains("hasEventMode = false")
                    && m.contains(&format!("{model:?}"))),
                "{model:?}: {messages:?}"
            );
        }
        let f = Fmu3::raw(model, CS_EARLY, (0, 1));
        assert!(!f.c.is_null(), "{model:?}: {:?}", f.messages());
    }
}

/// Found by these tests: fmi3SetFloat64 of a Model Exchange state (GearPair's x and v) in Event
/// and Continuous-Time Mode returned fmi3Error "cannot set x: it is an output whose start value
/// (the initial condition) can only be set before fmi3ExitInitializationMode". FMI 3.0.2 §2.3.5
/// (Event Mode: "... and -- in Model Exchange only -- continuous-time states with reinit = false")
/// and §3.2.1 (Continuous-Time Mode: "Set continuous-time states x_c(t): fmi3SetFloat64,
/// fmi3SetContinuousStates"); the Reference FMUs allow it since 0.0.34 (modelica/Reference-FMUs
/// #618). Now every continuous state is settable there (x, v, tangentX, tangentV of GearPair, the
/// states of GearPairTorsional, Shaft and Load), checked as fmi3SetContinuousStates checks them
/// (the refusals are in the matrix); fmi3GetContinuousStates and fmi3GetFloat64 read the new
/// values, together with other variables set in the same call, and they survive the event.
#[test]
fn model_exchange_states_are_settable_with_set_float64() {
    for model in STATEFUL {
        let (vr, name, index) = model.a_state().unwrap();
        let (input, _, input_value) = model.input();
        for phase in [Event, Continuous] {
            let f = prepared(model, Kind::Me, phase);
            let context = format!("{model:?} {phase:?} {name}");
            // SAFETY: see the file comment.
            let status = unsafe {
                fmi3SetFloat64(f.c, [input, vr].as_ptr(), 2, [input_value, 0.3].as_ptr(), 2)
            };
            assert_eq!(status, OK, "{context}: {}", f.last_message());
            assert_eq!(f.continuous_states()[index], 0.3, "{context}");
            assert_eq!((f.f64(vr), f.f64(input)), (0.3, input_value), "{context}");
            if phase == Event {
                assert_eq!(f.update().0, OK, "{context}");
                assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK, "{context}");
                assert_eq!(f.continuous_states()[index], 0.3, "{context}");
            }
        }
    }
    // GearPair: all four states, the tangent vector among them.
    let f = prepared(GearPair, Kind::Me, Continuous);
    let x = [-0.4, 0.9, 0.6, -0.8];
    // SAFETY: see the file comment.
    let status = unsafe { fmi3SetFloat64(f.c, [12, 13, 20, 21].as_ptr(), 4, x.as_ptr(), 4) };
    assert_eq!(status, OK, "{}", f.last_message());
    assert_eq!(f.continuous_states(), x);
    // In Co-Simulation and before the run they stay what they were.
    let f = prepared(GearPair, CS_PLAIN, Step);
    assert_eq!(f.set_f64(12, 0.3), ERROR);
    let f = prepared(GearPair, Kind::Me, Initialization);
    assert_eq!(f.set_f64(20, 0.3), ERROR);
    assert!(f.last_message().contains("it is calculated by the model"));
}

/// Found by these tests: fmi3SetTime accepted any time not before startTime, so an importer could
/// go back before the event it had just handled. FMI 3.0.2 §3.2.1, fmi3SetTime: "time must be
/// larger or equal to: startTime, the time at the second last call to
/// fmi3CompletedIntegratorStep, the time at the last call to fmi3EnterEventMode". Now such a
/// time is refused (fmi3Error, "... is before <t>, the last event or the second-last completed
/// integrator step", the time unchanged); the end of initialization counts as an event; after
/// fmi3SetFMUState the limit is the restored time, and a new initialization starts afresh.
#[test]
fn set_time_cannot_go_back_past_the_last_event() {
    // prepared: a completed integrator step at t = 1.5, then the event there.
    let f = prepared(GearPair, Kind::Me, Event);
    assert_eq!(fmi3SetTime(f.c, 1.0), ERROR, "before the last event");
    assert!(
        f.last_message()
            .starts_with("fmi3SetTime: time 1 is before 1.5, the last event"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.time(), 1.5);
    assert_eq!(fmi3SetTime(f.c, 1.5), OK, "at the last event");
    // Non-finite times and times before the start keep their own messages.
    assert_eq!(fmi3SetTime(f.c, f64::NAN), ERROR);
    assert!(f.last_message().contains("time must be finite, got NaN"));
    assert_eq!(fmi3SetTime(f.c, -1.0), ERROR);
    assert!(f
        .last_message()
        .contains("time -1 is before the start time 0"));

    let f = prepared(GearPair, Kind::Me, Continuous);
    assert_eq!(
        fmi3SetTime(f.c, 0.5),
        OK,
        "one completed step: the limit is the start"
    );
    for t in [2.0, 2.5] {
        assert_eq!(fmi3SetTime(f.c, t), OK);
        assert_eq!(f.completed_integrator_step(), OK);
    }
    assert_eq!(
        fmi3SetTime(f.c, 2.2),
        OK,
        "after the second-last completed step"
    );
    assert_eq!(
        fmi3SetTime(f.c, 2.0),
        OK,
        "at the second-last completed step"
    );
    assert_eq!(
        fmi3SetTime(f.c, 1.8),
        ERROR,
        "before the second-last completed step"
    );
    assert!(
        f.last_message().contains("is before 2,"),
        "{}",
        f.last_message()
    );

    // An FMU state taken at t = 1.5; steps to 4 move the limit to 3; restored, it is 1.5.
    let f = prepared(GearPair, Kind::Me, Continuous);
    let mut state = f.state();
    for t in [3.0, 4.0] {
        assert_eq!(fmi3SetTime(f.c, t), OK);
        assert_eq!(f.completed_integrator_step(), OK);
    }
    assert_eq!(fmi3SetTime(f.c, 2.0), ERROR);
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(fmi3SetFMUState(f.c, state), OK);
        assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
    }
    assert_eq!(f.time(), 1.5);
    assert_eq!(fmi3SetTime(f.c, 1.0), ERROR, "before the restored time");
    assert_eq!(fmi3SetTime(f.c, 2.0), OK, "after the restored time");

    // After fmi3Reset and a new initialization only the start counts.
    assert_eq!(fmi3Reset(f.c), OK);
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi3ExitInitializationMode(f.c), OK);
    assert_eq!(f.update().0, OK);
    assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK);
    assert_eq!(fmi3SetTime(f.c, 0.25), OK, "{}", f.last_message());
}

/// Found by these tests: a state saved in Event Mode by an instance with eventModeUsed = fmi3True
/// was accepted by fmi3DeserializeFMUState and fmi3SetFMUState of an instance with eventModeUsed
/// = fmi3False, which was then in Event Mode, where it can never be (FMI 3.0.2 §2.3.1, §4.2.1).
/// Now the blob is refused (fmi3Error naming eventModeUsed) and the instance stays in Step Mode;
/// an instance with event mode takes it, and a Step Mode state goes into either.
#[test]
fn an_event_mode_state_is_refused_without_event_mode() {
    let source = prepared(GearPair, CS_BOTH, Event);
    let blob = source.serialized();
    let f = prepared(GearPair, CS_PLAIN, Step);
    let mut state = null_mut();
    // SAFETY: see the file comment.
    unsafe {
        let status = fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut state);
        assert_eq!(status, ERROR, "an Event Mode state deserialized");
        assert!(state.is_null());
        assert!(
            f.last_message().contains(
                "the serialized state is in EventMode, but this instance was instantiated with \
                 eventModeUsed = false"
            ),
            "{}",
            f.last_message()
        );
        assert_eq!(f.update().0, ERROR, "in Event Mode");
        assert_eq!(f.step(f.time(), 1.0).status, OK, "in Step Mode");

        let g = prepared(GearPair, CS_EVENTS, Step);
        assert_eq!(
            fmi3DeserializeFMUState(g.c, blob.as_ptr(), blob.len(), &mut state),
            OK
        );
        assert_eq!(fmi3SetFMUState(g.c, state), OK);
        assert_eq!(fmi3FreeFMUState(g.c, &mut state), OK);
        assert_eq!(g.update().0, OK, "restored into Event Mode");

        let step_blob = prepared(GearPair, CS_PLAIN, Step).serialized();
        for kind in [CS_EVENTS, CS_BOTH, CS_EARLY] {
            let h = prepared(GearPair, kind, Step);
            assert_eq!(
                fmi3DeserializeFMUState(h.c, step_blob.as_ptr(), step_blob.len(), &mut state),
                OK,
                "{kind:?}: {}",
                h.last_message()
            );
            assert_eq!(fmi3SetFMUState(h.c, state), OK);
            assert_eq!(fmi3FreeFMUState(h.c, &mut state), OK);
            assert_eq!(h.step(h.time(), 1.0).status, OK, "{kind:?}");
        }
    }
}

/// Found by these tests: poincareCapacity is the length of the poincare* arrays and "the most
/// mesh-period ends one step records", but fmi3SetFMUState reused GearPair's Co-Simulation
/// simulator when its grid settings matched, with the Poincaré record of the capacity it was
/// started with: a state with capacity 3 restored into an instance started with 1000 recorded
/// poincareCount = 10 > poincareCapacity = 3 points over 10 mesh periods, the first three
/// instead of the last three; 1000 restored into 3 recorded only 3. Now the simulator is rebuilt
/// when the capacity differs, and the restored instance records what the saving one records.
#[test]
fn a_restored_state_keeps_its_poincare_capacity() {
    let period = std::f64::consts::TAU;
    let with_capacity = |capacity: u64| {
        let f = Fmu3::new(GearPair, CS_PLAIN);
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(fmi3SetUInt64(f.c, &31, 1, &capacity, 1), OK);
            assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        }
        assert_eq!(f.step(0.0, 0.5).status, OK);
        f
    };
    for (saved, running) in [(3, 1000), (1000, 3), (5, 5)] {
        let source = with_capacity(saved);
        let blob = source.serialized();
        let f = with_capacity(running);
        let mut state = null_mut();
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut state),
                OK
            );
            assert_eq!(fmi3SetFMUState(f.c, state), OK);
        }
        assert_eq!(f.u64(31), saved);
        for g in [&source, &f] {
            assert_eq!(g.step(0.5, 10.0 * period).status, OK);
        }
        let mut counts = [0i32; 2];
        let mut arrays = vec![vec![f64::NAN; saved as usize]; 2];
        for (i, g) in [&source, &f].iter().enumerate() {
            // SAFETY: see the file comment.
            unsafe {
                assert_eq!(fmi3GetInt32(g.c, &32, 1, &mut counts[i], 1), OK);
                assert_eq!(
                    fmi3GetFloat64(g.c, &33, 1, arrays[i].as_mut_ptr(), saved as usize),
                    OK
                );
            }
        }
        assert_eq!(counts[0], 10.min(saved as i32));
        assert_eq!(
            counts[1], counts[0],
            "saved {saved}, running {running}: poincareCount"
        );
        assert_eq!(
            arrays[1], arrays[0],
            "saved {saved}, running {running}: poincareTime"
        );
        // The last ones: the tenth period end is the last recorded.
        assert_eq!(arrays[1][counts[1] as usize - 1], 10.0 * period);
    }
}

/// Found by these tests: the FMU's own rule (src/ffi/fmi3.rs: "Arguments and arrays of
/// [fmi3Boolean] are read here as bytes, so a value other than 0 or 1 from a buggy importer is an
/// error") held for loggingOn, toleranceDefined, stopTimeDefined, eventModeUsed,
/// earlyReturnAllowed and Boolean values, but noSetFMUStatePriorToCurrentPoint (fmi3DoStep,
/// fmi3CompletedIntegratorStep) and visible (instantiation) were ignored unread: the byte 2 was
/// accepted with fmi3OK. Now they are checked too: fmi3Error (nothing changed) or NULL, with the
/// argument named.
#[test]
fn every_boolean_argument_is_checked() {
    let phrase =
        |name: &str, byte: u8| format!("{name} must be fmi3False or fmi3True, got the byte {byte}");
    let f = prepared(GearPair, CS_PLAIN, Step);
    let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
    let t = f.time();
    // SAFETY: see the file comment.
    unsafe {
        for byte in [2, 255] {
            let status = fmi3DoStep(
                f.c,
                t,
                1.0,
                byte,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            );
            assert_eq!(status, ERROR, "fmi3DoStep with {byte}");
            assert!(
                f.last_message()
                    .contains(&phrase("noSetFMUStatePriorToCurrentPoint", byte)),
                "{}",
                f.last_message()
            );
            assert_eq!(f.time(), t);
        }
        assert_eq!(f.step(t, 1.0).status, OK);
        let me = prepared(GearPair, Kind::Me, Continuous);
        for byte in [2, 7] {
            let status = fmi3CompletedIntegratorStep(me.c, byte, &mut event, &mut terminate);
            assert_eq!(status, ERROR, "fmi3CompletedIntegratorStep with {byte}");
            assert!(
                me.last_message()
                    .contains(&phrase("noSetFMUStatePriorToCurrentPoint", byte)),
                "{}",
                me.last_message()
            );
        }
        for byte in [0, 1] {
            assert_eq!(
                fmi3CompletedIntegratorStep(me.c, byte, &mut event, &mut terminate),
                OK
            );
        }
        let token = CString::new(GearPair.token()).unwrap();
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as *mut c_void;
        let c = fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            token.as_ptr(),
            null(),
            2,
            0,
            env,
            Some(record),
        );
        let made = !c.is_null();
        fmi3FreeInstance(c);
        assert!(!made, "instantiated with visible = 2");
        let c = fmi3InstantiateCoSimulation(
            c"x".as_ptr(),
            token.as_ptr(),
            null(),
            255,
            0,
            0,
            0,
            null(),
            0,
            env,
            Some(record),
            None,
        );
        let made = !c.is_null();
        fmi3FreeInstance(c);
        assert!(!made, "instantiated with visible = 255");
        let log = log.lock().unwrap();
        assert!(
            log.iter().any(|(s, _, m)| *s == ERROR
                && m.starts_with("fmi3InstantiateModelExchange: ")
                && m.contains(&phrase("visible", 2))),
            "{log:?}"
        );
        assert!(
            log.iter().any(|(s, _, m)| *s == ERROR
                && m.starts_with("fmi3InstantiateCoSimulation: ")
                && m.contains(&phrase("visible", 255))),
            "{log:?}"
        );
    }
}

/// Found by these tests: fmi3SetFloat32 with no value references (these models have no Float32
/// variables) was refused in Continuous-Time Mode with "not allowed in state ContinuousTimeMode",
/// while fmi3SetFloat64 was not. FMI 3.0.2 §3.2.1: in Continuous-Time Mode fmi3Set{VariableType}
/// is allowed for continuous inputs and states, which can be of type Float32 (the Reference FMUs'
/// MASK_fmi3SetFloat32 includes ContinuousTimeMode). Now fmi3SetFloat32 follows fmi3SetFloat64's
/// states: fine for no value references, and refused for one because there is no such variable.
#[test]
fn set_float32_is_allowed_in_continuous_time_mode() {
    for model in ALL_MODELS {
        let f = prepared(model, Kind::Me, Continuous);
        // SAFETY: see the file comment.
        unsafe {
            assert_eq!(
                fmi3SetFloat32(f.c, null(), 0, null(), 0),
                OK,
                "{model:?}: {}",
                f.last_message()
            );
            assert_eq!(fmi3SetFloat32(f.c, &1, 1, &0.5, 1), ERROR);
        }
        assert!(
            f.last_message().starts_with("fmi3SetFloat32: ")
                && f.last_message()
                    .contains("this model has no Float32 variables"),
            "{model:?}: {}",
            f.last_message()
        );
    }
}

/// Found by these tests: in Configuration Mode an input was refused with "cannot set Fext: only
/// continuous inputs may be set in ConfigurationMode" — Fext is a continuous input, so the message
/// named the wrong reason. FMI 3.0.2 §2.3.6: in Configuration Mode only structural parameters may
/// be set. Now every other variable is refused with that reason.
#[test]
fn an_input_in_configuration_mode_is_refused_for_the_right_reason() {
    let f = prepared(GearPair, Kind::Me, Configuration);
    let rule = "only structural parameters may be set in ConfigurationMode";
    // SAFETY: see the file comment.
    let statuses = unsafe {
        [
            ("Fext", fmi3SetFloat64(f.c, &11, 1, &0.5, 1)),
            ("xi", fmi3SetFloat64(f.c, &1, 1, &0.07, 1)),
            ("x", fmi3SetFloat64(f.c, &12, 1, &0.3, 1)),
            ("stepsPerPeriod", fmi3SetInt32(f.c, &8, 1, &100, 1)),
            ("locateContacts", fmi3SetBoolean(f.c, &10, 1, &0, 1)),
        ]
    };
    let messages: Vec<String> = f
        .messages()
        .into_iter()
        .filter(|(s, _, _)| *s == ERROR)
        .map(|(_, _, m)| m)
        .collect();
    assert_eq!(messages.len(), statuses.len(), "{messages:?}");
    for ((name, status), message) in statuses.iter().zip(&messages) {
        assert_eq!(*status, ERROR, "{name}");
        assert!(
            message.contains(&format!("cannot set {name}: {rule}")),
            "{name}: {message}"
        );
    }
    // SAFETY: see the file comment.
    assert_eq!(unsafe { fmi3SetUInt64(f.c, &31, 1, &9, 1) }, OK);
}

// ---- the last two deviations found by these tests, fixed --------------------------------------

/// FMI 3.0.2 §3.2.1, fmi3SetTime: "time must be larger or equal to: startTime, the time at the
/// second last call to fmi3CompletedIntegratorStep, the time at the last call to
/// fmi3EnterEventMode". A time before the last event is refused ("... the last event or the
/// second-last completed integrator step") only if it is not before startTime; a time a little
/// before startTime, within the tolerance the start check allows (1e-9·max(1, |startTime|)), is
/// accepted however late the last event was: after the event at t = 1.5, fmi3SetTime(-5e-10)
/// returned fmi3OK and the instance was back before its start and before the event. Now
/// fmi3Error (the time unchanged), as for fmi3SetTime(1.0).
#[test]
fn set_time_just_before_the_start_cannot_go_back_past_the_last_event() {
    let f = prepared(GearPair, Kind::Me, Event);
    assert_eq!(f.time(), 1.5);
    let status = fmi3SetTime(f.c, -5e-10);
    let time = f.time();
    assert_eq!(
        (status, time),
        (ERROR, 1.5),
        "fmi3SetTime(-5e-10) after the event at 1.5: {}",
        f.last_message()
    );
}

/// fmi3SetFloat64 of Model Exchange states in Event and Continuous-Time Mode is "checked like
/// fmi3SetContinuousStates, the whole call refused if any value is bad" (src/fmi3/api.rs: the
/// states of the call are merged into the state vector, which is then checked as a whole). A
/// state named twice in one call was checked only with its last value: fmi3SetFloat64(x, x)
/// with (NaN, 0.3), or with (−2e6, 0.3) below x's minimum −1e6, returned fmi3OK and set x = 0.3
/// — found by tests/state_machine_fmi3.rs. Now every value is checked against its limits, as for
/// any other variable named twice (Fext with (NaN, 0.3) is refused): fmi3Error, nothing changed.
#[test]
fn a_bad_state_value_set_again_in_the_same_call_is_refused() {
    let f = prepared(GearPair, Kind::Me, Continuous);
    let x = f.continuous_states();
    // SAFETY: see the file comment.
    unsafe {
        let status = fmi3SetFloat64(f.c, [11, 11].as_ptr(), 2, [f64::NAN, 0.3].as_ptr(), 2);
        assert_eq!(status, ERROR, "Fext twice, NaN first");
        for bad in [f64::NAN, -2e6] {
            let status = fmi3SetFloat64(f.c, [12, 12].as_ptr(), 2, [bad, 0.3].as_ptr(), 2);
            assert_eq!(
                (status, f.continuous_states()),
                (ERROR, x.clone()),
                "x twice, {bad} first: {}",
                f.last_message()
            );
        }
    }
}
