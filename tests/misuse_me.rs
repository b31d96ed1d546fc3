//! The misuse matrix for FMI 2.0 Model Exchange: every case is a call that an importer might make
//! wrongly on a Model Exchange instance, in a given state (Instantiated, InitializationMode,
//! EventMode, ContinuousTimeMode, Terminated), or with bad pointers, sizes or values. Each must
//! return fmi2Error, log an fmi2Error message that starts with the function's name and names the
//! problem, leave every value as it was (all Real, Integer and Boolean variables, and the
//! continuous states, event indicators, derivatives and nominals where they may be read), and
//! leave the instance usable (a legal call afterwards succeeds).
//!
//! The rules are those of FMI 2.0 §3.2.3 with the FMU's documented leniencies: values may be read
//! in Instantiated, and a refused call changes nothing and keeps the state (no `error` state).
//! Also here: GearPairTorsional (6 states, 2 indicators) and Motor (no states, no indicators), and
//! regression tests of the deviations these tests found (zero, subnormal and overflowing tangent
//! vectors, states beyond their limits, times outside the run).
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance (or a
//! deliberately wrong handle, which the FMU checks against its registry), with pointers that are
//! NULL or point to live locals of at least the announced lengths.

mod common;

use common::*;
use gearpair::ffi::fmi2::*;
use std::ffi::c_char;
use std::ptr::{null, null_mut};

// ---- the models and their variables ------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Model {
    GearPair,
    Torsional,
    Motor,
}

/// What the matrix reads of a model to see that nothing changed.
struct Spec {
    reals: &'static [u32],
    integers: &'static [u32],
    booleans: &'static [u32],
    /// Continuous states and event indicators.
    nx: usize,
    ni: usize,
}

#[rustfmt::skip]
const GEAR_PAIR: Spec = Spec {
    reals: &[1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27],
    integers: &[8, 16, 28],
    booleans: &[10],
    nx: 4,
    ni: 2,
};

#[rustfmt::skip]
const TORSIONAL: Spec = Spec {
    reals: &[1, 2, 3, 4, 6, 7, 8, 9, 10, 11, 12, 14, 15, 16, 17, 18, 19, 20, 21, 22, 24, 25, 26,
             27, 28, 29, 30, 31, 32, 33, 34],
    integers: &[5, 23],
    booleans: &[13],
    nx: 6,
    ni: 2,
};

const MOTOR: Spec = Spec {
    reals: &[1, 2, 3, 4, 5],
    integers: &[],
    booleans: &[],
    nx: 0,
    ni: 0,
};

impl Model {
    fn spec(self) -> &'static Spec {
        match self {
            Model::GearPair => &GEAR_PAIR,
            Model::Torsional => &TORSIONAL,
            Model::Motor => &MOTOR,
        }
    }

    fn guid(self) -> String {
        let index = match self {
            Model::GearPair => 0,
            Model::Torsional => 1,
            Model::Motor => 2,
        };
        gearpair::served::fmi2_guids()[index].clone()
    }

    /// A time in ContinuousTimeMode, in the model's time scale.
    fn time(self) -> f64 {
        match self {
            Model::GearPair => 1.3,
            Model::Torsional => 1e-4,
            Model::Motor => 0.005,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Instantiated,
    Initialization,
    Event,
    Continuous,
    Terminated,
}

impl Phase {
    fn states_readable(self) -> bool {
        self != Phase::Instantiated
    }
    fn derivatives_readable(self) -> bool {
        matches!(self, Phase::Event | Phase::Continuous | Phase::Terminated)
    }
    fn nominals_readable(self) -> bool {
        self != Phase::Initialization
    }
}

fn me_instance(model: Model) -> Fmu {
    let fmu = Fmu::instantiate_with(&model.guid(), fmi2ModelExchange);
    assert!(
        !fmu.c.is_null(),
        "{model:?} instantiated for Model Exchange"
    );
    fmu
}

fn new_discrete_states(fmu: &Fmu) -> (fmi2Status, fmi2EventInfo) {
    let mut info = fmi2EventInfo::default();
    // SAFETY: see the file comment.
    let status = unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) };
    (status, info)
}

fn continuous_states(fmu: &Fmu, n: usize) -> Vec<f64> {
    let mut x = vec![f64::NAN; n];
    // SAFETY: see the file comment.
    let status = unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n) };
    assert_eq!(
        status,
        0,
        "fmi2GetContinuousStates: {}",
        fmu.last_error_any()
    );
    x
}

fn set_continuous_states(fmu: &Fmu, x: &[f64]) -> fmi2Status {
    // SAFETY: see the file comment.
    unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), x.len()) }
}

fn completed_integrator_step(fmu: &Fmu) -> (fmi2Status, fmi2Boolean) {
    let (mut enter, mut terminate) = (-1, -1);
    // SAFETY: see the file comment.
    let status = unsafe { fmi2CompletedIntegratorStep(fmu.c, 1, &mut enter, &mut terminate) };
    (status, enter)
}

/// An instance of `model` brought into `phase` by legal calls, with a non-trivial state: for
/// GearPair the initial condition x = 0.7, v = −0.2 (drive-side contact), then states
/// (0.8, −0.1, 0.6, 0.3) at t = 1.3.
fn prepared(model: Model, phase: Phase) -> Fmu {
    let fmu = me_instance(model);
    let c = fmu.c;
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 100.0), 0);
    if phase == Phase::Instantiated {
        return fmu;
    }
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    if model == Model::GearPair {
        assert_eq!(fmu.set_real(X, 0.7), 0);
        assert_eq!(fmu.set_real(V, -0.2), 0);
    }
    if phase == Phase::Initialization {
        return fmu;
    }
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    assert_eq!(new_discrete_states(&fmu).0, 0);
    assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
    let x = match model {
        Model::GearPair => vec![0.8, -0.1, 0.6, 0.3],
        _ => continuous_states(&fmu, model.spec().nx),
    };
    assert_eq!(fmi2SetTime(c, model.time()), 0);
    assert_eq!(set_continuous_states(&fmu, &x), 0);
    assert_eq!(completed_integrator_step(&fmu).0, 0);
    match phase {
        Phase::Event => {
            assert_eq!(fmi2EnterEventMode(c), 0);
            assert_eq!(new_discrete_states(&fmu).0, 0);
        }
        Phase::Terminated => assert_eq!(fmi2Terminate(c), 0),
        _ => {}
    }
    fmu
}

/// Everything that can be read in `phase`, as bits: the variables, then the continuous states,
/// event indicators, derivatives and nominals where the state table allows reading them.
fn observe(fmu: &Fmu, model: Model, phase: Phase) -> Vec<u64> {
    let spec = model.spec();
    let c = fmu.c;
    let mut reals = vec![f64::NAN; spec.reals.len()];
    let mut integers = vec![0; spec.integers.len()];
    let mut booleans = vec![0; spec.booleans.len()];
    let mut x = vec![f64::NAN; spec.nx];
    let mut z = vec![f64::NAN; spec.ni];
    let mut dx = vec![f64::NAN; spec.nx];
    let mut nominal = vec![f64::NAN; spec.nx];
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(
            fmi2GetReal(c, spec.reals.as_ptr(), reals.len(), reals.as_mut_ptr()),
            0
        );
        assert_eq!(
            fmi2GetInteger(
                c,
                spec.integers.as_ptr(),
                integers.len(),
                integers.as_mut_ptr()
            ),
            0
        );
        assert_eq!(
            fmi2GetBoolean(
                c,
                spec.booleans.as_ptr(),
                booleans.len(),
                booleans.as_mut_ptr()
            ),
            0
        );
        if phase.states_readable() {
            assert_eq!(fmi2GetContinuousStates(c, x.as_mut_ptr(), x.len()), 0);
            assert_eq!(fmi2GetEventIndicators(c, z.as_mut_ptr(), z.len()), 0);
        }
        if phase.derivatives_readable() {
            assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), dx.len()), 0);
        }
        if phase.nominals_readable() {
            assert_eq!(
                fmi2GetNominalsOfContinuousStates(c, nominal.as_mut_ptr(), nominal.len()),
                0
            );
        }
    }
    let mut bits: Vec<u64> = reals.iter().map(|v| v.to_bits()).collect();
    bits.extend(integers.iter().map(|&i| i as u64));
    bits.extend(booleans.iter().map(|&b| b as u64));
    for vector in [x, z, dx, nominal] {
        bits.extend(vector.iter().map(|v| v.to_bits()));
    }
    bits
}

/// A legal call in each phase, to show the instance is still usable after the refusal.
fn still_usable(fmu: &Fmu, model: Model, phase: Phase) {
    let c = fmu.c;
    match phase {
        Phase::Instantiated => assert_eq!(fmi2EnterInitializationMode(c), 0),
        Phase::Initialization => assert_eq!(fmi2ExitInitializationMode(c), 0),
        Phase::Event => {
            assert_eq!(new_discrete_states(fmu).0, 0);
            assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
        }
        Phase::Continuous => {
            assert_eq!(fmi2SetTime(c, 1.5 * model.time()), 0);
            let mut dx = vec![0.0; model.spec().nx];
            // SAFETY: see the file comment.
            assert_eq!(
                unsafe { fmi2GetDerivatives(c, dx.as_mut_ptr(), dx.len()) },
                0
            );
            assert_eq!(completed_integrator_step(fmu).0, 0);
        }
        Phase::Terminated => {
            assert_eq!(fmi2Reset(c), 0);
            assert_eq!(fmi2EnterInitializationMode(c), 0);
        }
    }
}

// ---- the matrix ---------------------------------------------------------------------------------

struct Case {
    model: Model,
    phase: Phase,
    name: &'static str,
    /// The wrong call; returns its status.
    call: fn(&Fmu) -> fmi2Status,
    /// Words the logged message must contain (after the function's name).
    message: &'static str,
}

/// A case of `model` (GearPair when omitted).
macro_rules! case {
    ($model:ident, $phase:ident, $name:literal, $message:expr, |$fmu:ident| $call:expr) => {
        Case {
            model: Model::$model,
            phase: Phase::$phase,
            name: $name,
            // SAFETY: each call is deliberately wrong, but within what the FMU must survive:
            // NULL pointers, wrong counts with arrays of at least the announced length, bad
            // values, wrong states, foreign handles.
            #[allow(unused_unsafe)]
            call: |$fmu: &Fmu| unsafe { $call },
            message: $message,
        }
    };
    ($phase:ident, $name:literal, $message:expr, |$fmu:ident| $call:expr) => {
        case!(GearPair, $phase, $name, $message, |$fmu| $call)
    };
}

const OTHER_INTERFACE: &str =
    "a Co-Simulation function, but this instance was instantiated for the other interface";

/// An FMU state of a GearPair Co-Simulation instance after a step, serialized.
fn co_simulation_blob() -> Vec<c_char> {
    let cs = Fmu::stepping(&[]);
    assert_eq!(cs.step(0.0, 1.5), 0);
    cs.serialized_state()
}

/// A serialized state with its state-machine code replaced (and the checksum made valid again).
fn with_state_code(mut blob: Vec<c_char>, code: u8) -> Vec<c_char> {
    // magic (8 bytes), format version (4), token length (4), token, payload length (4), payload:
    // the payload starts with the state code.
    let length = u32::from_le_bytes([12, 13, 14, 15].map(|i| blob[i] as u8)) as usize;
    blob[20 + length] = code as c_char;
    reseal(&mut blob);
    blob
}

fn cases() -> Vec<Case> {
    let mut cases = state_cases();
    cases.extend(argument_cases());
    cases.extend(value_cases());
    cases.extend(interface_and_state_cases());
    cases.extend(other_model_cases());
    cases
}

/// Functions called in a state where the standard (and the FMU's table) forbid them.
fn state_cases() -> Vec<Case> {
    vec![
        // ---- life cycle
        case!(
            Initialization,
            "fmi2SetupExperiment",
            "not allowed in state InitializationMode",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Event,
            "fmi2SetupExperiment",
            "not allowed in state EventMode",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Continuous,
            "fmi2SetupExperiment",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Terminated,
            "fmi2SetupExperiment",
            "not allowed in state Terminated",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Initialization,
            "fmi2EnterInitializationMode",
            "not allowed in state InitializationMode",
            |f| fmi2EnterInitializationMode(f.c)
        ),
        case!(
            Event,
            "fmi2EnterInitializationMode",
            "not allowed in state EventMode",
            |f| fmi2EnterInitializationMode(f.c)
        ),
        case!(
            Continuous,
            "fmi2EnterInitializationMode",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2EnterInitializationMode(f.c)
        ),
        case!(
            Terminated,
            "fmi2EnterInitializationMode",
            "not allowed in state Terminated",
            |f| fmi2EnterInitializationMode(f.c)
        ),
        case!(
            Instantiated,
            "fmi2ExitInitializationMode",
            "not allowed in state Instantiated",
            |f| fmi2ExitInitializationMode(f.c)
        ),
        case!(
            Event,
            "fmi2ExitInitializationMode",
            "not allowed in state EventMode",
            |f| fmi2ExitInitializationMode(f.c)
        ),
        case!(
            Continuous,
            "fmi2ExitInitializationMode",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2ExitInitializationMode(f.c)
        ),
        case!(
            Terminated,
            "fmi2ExitInitializationMode",
            "not allowed in state Terminated",
            |f| fmi2ExitInitializationMode(f.c)
        ),
        case!(
            Instantiated,
            "fmi2Terminate",
            "not allowed in state Instantiated",
            |f| fmi2Terminate(f.c)
        ),
        case!(
            Initialization,
            "fmi2Terminate",
            "not allowed in state InitializationMode",
            |f| fmi2Terminate(f.c)
        ),
        case!(
            Terminated,
            "fmi2Terminate",
            "not allowed in state Terminated",
            |f| fmi2Terminate(f.c)
        ),
        // ---- setting values
        case!(
            Terminated,
            "fmi2SetReal",
            "not allowed in state Terminated",
            |f| fmi2SetReal(f.c, &XI, 1, &0.1)
        ),
        case!(
            Terminated,
            "fmi2SetReal",
            "not allowed in state Terminated",
            |f| fmi2SetReal(f.c, [11].as_ptr(), 0, [0.0].as_ptr())
        ),
        case!(
            Continuous,
            "fmi2SetInteger",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2SetInteger(f.c, &8, 1, &200)
        ),
        case!(
            Terminated,
            "fmi2SetInteger",
            "not allowed in state Terminated",
            |f| fmi2SetInteger(f.c, &8, 1, &200)
        ),
        case!(
            Continuous,
            "fmi2SetBoolean",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2SetBoolean(f.c, &10, 1, &1)
        ),
        case!(
            Terminated,
            "fmi2SetBoolean",
            "not allowed in state Terminated",
            |f| fmi2SetBoolean(f.c, &10, 1, &1)
        ),
        case!(
            Continuous,
            "fmi2SetString",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2SetString(f.c, [1].as_ptr(), 0, [c"x".as_ptr()].as_ptr())
        ),
        case!(
            Terminated,
            "fmi2SetString",
            "not allowed in state Terminated",
            |f| fmi2SetString(f.c, [1].as_ptr(), 0, [c"x".as_ptr()].as_ptr())
        ),
        // ---- the event loop
        case!(
            Instantiated,
            "fmi2EnterEventMode",
            "not allowed in state Instantiated",
            |f| fmi2EnterEventMode(f.c)
        ),
        case!(
            Initialization,
            "fmi2EnterEventMode",
            "not allowed in state InitializationMode",
            |f| fmi2EnterEventMode(f.c)
        ),
        case!(
            Terminated,
            "fmi2EnterEventMode",
            "not allowed in state Terminated",
            |f| fmi2EnterEventMode(f.c)
        ),
        case!(
            Instantiated,
            "fmi2NewDiscreteStates",
            "not allowed in state Instantiated",
            |f| fmi2NewDiscreteStates(f.c, &mut fmi2EventInfo::default())
        ),
        case!(
            Initialization,
            "fmi2NewDiscreteStates",
            "not allowed in state InitializationMode",
            |f| fmi2NewDiscreteStates(f.c, &mut fmi2EventInfo::default())
        ),
        case!(
            Continuous,
            "fmi2NewDiscreteStates",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2NewDiscreteStates(f.c, &mut fmi2EventInfo::default())
        ),
        case!(
            Terminated,
            "fmi2NewDiscreteStates",
            "not allowed in state Terminated",
            |f| fmi2NewDiscreteStates(f.c, &mut fmi2EventInfo::default())
        ),
        case!(
            Instantiated,
            "fmi2EnterContinuousTimeMode",
            "not allowed in state Instantiated",
            |f| fmi2EnterContinuousTimeMode(f.c)
        ),
        case!(
            Initialization,
            "fmi2EnterContinuousTimeMode",
            "not allowed in state InitializationMode",
            |f| fmi2EnterContinuousTimeMode(f.c)
        ),
        case!(
            Continuous,
            "fmi2EnterContinuousTimeMode",
            "not allowed in state ContinuousTimeMode",
            |f| fmi2EnterContinuousTimeMode(f.c)
        ),
        case!(
            Terminated,
            "fmi2EnterContinuousTimeMode",
            "not allowed in state Terminated",
            |f| fmi2EnterContinuousTimeMode(f.c)
        ),
        // ---- continuous time
        case!(
            Instantiated,
            "fmi2CompletedIntegratorStep",
            "not allowed in state Instantiated",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, &mut 0)
        ),
        case!(
            Initialization,
            "fmi2CompletedIntegratorStep",
            "not allowed in state InitializationMode",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, &mut 0)
        ),
        case!(
            Event,
            "fmi2CompletedIntegratorStep",
            "not allowed in state EventMode",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, &mut 0)
        ),
        case!(
            Terminated,
            "fmi2CompletedIntegratorStep",
            "not allowed in state Terminated",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, &mut 0)
        ),
        case!(
            Instantiated,
            "fmi2SetContinuousStates",
            "not allowed in state Instantiated",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Initialization,
            "fmi2SetContinuousStates",
            "not allowed in state InitializationMode",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Event,
            "fmi2SetContinuousStates",
            "not allowed in state EventMode",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Terminated,
            "fmi2SetContinuousStates",
            "not allowed in state Terminated",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Instantiated,
            "fmi2SetTime",
            "not allowed in state Instantiated",
            |f| fmi2SetTime(f.c, 0.5)
        ),
        case!(
            Initialization,
            "fmi2SetTime",
            "not allowed in state InitializationMode",
            |f| fmi2SetTime(f.c, 0.5)
        ),
        case!(
            Terminated,
            "fmi2SetTime",
            "not allowed in state Terminated",
            |f| fmi2SetTime(f.c, 2.0)
        ),
        // ---- reading the ODE
        case!(
            Instantiated,
            "fmi2GetDerivatives",
            "not allowed in state Instantiated",
            |f| fmi2GetDerivatives(f.c, [0.0; 4].as_mut_ptr(), 4)
        ),
        case!(
            Initialization,
            "fmi2GetDerivatives",
            "not allowed in state InitializationMode",
            |f| fmi2GetDerivatives(f.c, [0.0; 4].as_mut_ptr(), 4)
        ),
        case!(
            Instantiated,
            "fmi2GetEventIndicators",
            "not allowed in state Instantiated",
            |f| fmi2GetEventIndicators(f.c, [0.0; 2].as_mut_ptr(), 2)
        ),
        case!(
            Instantiated,
            "fmi2GetContinuousStates",
            "not allowed in state Instantiated",
            |f| fmi2GetContinuousStates(f.c, [0.0; 4].as_mut_ptr(), 4)
        ),
        case!(
            Initialization,
            "fmi2GetNominalsOfContinuousStates",
            "not allowed in state InitializationMode",
            |f| fmi2GetNominalsOfContinuousStates(f.c, [0.0; 4].as_mut_ptr(), 4)
        ),
        // ---- not provided, in any state
        case!(
            Event,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative",
            |f| fmi2GetDirectionalDerivative(f.c, &X, 1, &XI, 1, &1.0, &mut 0.0)
        ),
        case!(
            Instantiated,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative",
            |f| fmi2GetDirectionalDerivative(f.c, &X, 1, &XI, 1, &1.0, &mut 0.0)
        ),
    ]
}

/// NULL pointers, wrong counts and non-finite states or times.
fn argument_cases() -> Vec<Case> {
    vec![
        // ---- NULL pointers
        case!(Event, "fmi2NewDiscreteStates", "eventInfo is NULL", |f| {
            fmi2NewDiscreteStates(f.c, null_mut())
        }),
        case!(
            Continuous,
            "fmi2CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi2CompletedIntegratorStep(f.c, 1, null_mut(), &mut 0)
        ),
        case!(
            Continuous,
            "fmi2CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, null_mut())
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "x is NULL but 4 elements were announced",
            |f| fmi2SetContinuousStates(f.c, null(), 4)
        ),
        case!(
            Event,
            "fmi2GetContinuousStates",
            "x is NULL but 4 elements were announced",
            |f| fmi2GetContinuousStates(f.c, null_mut(), 4)
        ),
        case!(
            Continuous,
            "fmi2GetDerivatives",
            "derivatives is NULL but 4 elements were announced",
            |f| fmi2GetDerivatives(f.c, null_mut(), 4)
        ),
        case!(
            Event,
            "fmi2GetEventIndicators",
            "eventIndicators is NULL but 2 elements were announced",
            |f| fmi2GetEventIndicators(f.c, null_mut(), 2)
        ),
        case!(
            Terminated,
            "fmi2GetNominalsOfContinuousStates",
            "x_nominal is NULL but 4 elements were announced",
            |f| fmi2GetNominalsOfContinuousStates(f.c, null_mut(), 4)
        ),
        case!(Continuous, "fmi2GetReal", "vr is NULL", |f| {
            fmi2GetReal(f.c, null(), 1, &mut 0.0)
        }),
        case!(Continuous, "fmi2SetReal", "value is NULL", |f| {
            fmi2SetReal(f.c, &11, 1, null())
        }),
        case!(Continuous, "fmi2GetFMUstate", "FMUstate is NULL", |f| {
            fmi2GetFMUstate(f.c, null_mut())
        }),
        // ---- wrong counts (GearPair: nx = 4, ni = 2)
        case!(
            Event,
            "fmi2GetContinuousStates",
            "nx: 3 values announced, this model has 4",
            |f| fmi2GetContinuousStates(f.c, [0.0; 4].as_mut_ptr(), 3)
        ),
        case!(
            Continuous,
            "fmi2GetContinuousStates",
            "nx: 5 values announced, this model has 4",
            |f| fmi2GetContinuousStates(f.c, [0.0; 5].as_mut_ptr(), 5)
        ),
        case!(
            Initialization,
            "fmi2GetContinuousStates",
            "nx: 0 values announced, this model has 4",
            |f| fmi2GetContinuousStates(f.c, null_mut(), 0)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "nx: 2 values announced, this model has 4",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2].as_ptr(), 2)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "nx: 5 values announced, this model has 4",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, 0.0, 0.0].as_ptr(), 5)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "nx: 0 values announced, this model has 4",
            |f| fmi2SetContinuousStates(f.c, null(), 0)
        ),
        case!(
            Event,
            "fmi2GetDerivatives",
            "nx: 2 values announced, this model has 4",
            |f| fmi2GetDerivatives(f.c, [0.0; 2].as_mut_ptr(), 2)
        ),
        case!(
            Terminated,
            "fmi2GetDerivatives",
            "nx: 6 values announced, this model has 4",
            |f| fmi2GetDerivatives(f.c, [0.0; 6].as_mut_ptr(), 6)
        ),
        case!(
            Event,
            "fmi2GetEventIndicators",
            "ni: 1 values announced, this model has 2",
            |f| fmi2GetEventIndicators(f.c, [0.0; 2].as_mut_ptr(), 1)
        ),
        case!(
            Continuous,
            "fmi2GetEventIndicators",
            "ni: 4 values announced, this model has 2",
            |f| fmi2GetEventIndicators(f.c, [0.0; 4].as_mut_ptr(), 4)
        ),
        case!(
            Initialization,
            "fmi2GetEventIndicators",
            "ni: 0 values announced, this model has 2",
            |f| fmi2GetEventIndicators(f.c, null_mut(), 0)
        ),
        case!(
            Instantiated,
            "fmi2GetNominalsOfContinuousStates",
            "nx: 1 values announced, this model has 4",
            |f| fmi2GetNominalsOfContinuousStates(f.c, [0.0; 1].as_mut_ptr(), 1)
        ),
        // ---- non-finite states and times
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "state 0 (x) must be finite, got NaN",
            |f| fmi2SetContinuousStates(f.c, [f64::NAN, 0.2, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "state 1 (v) must be finite, got inf",
            |f| fmi2SetContinuousStates(f.c, [0.1, f64::INFINITY, 1.0, 0.0].as_ptr(), 4)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "state 2 (tangentX) must be finite, got NaN",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, f64::NAN, 0.0].as_ptr(), 4)
        ),
        case!(
            Continuous,
            "fmi2SetContinuousStates",
            "state 3 (tangentV) must be finite, got -inf",
            |f| fmi2SetContinuousStates(f.c, [0.1, 0.2, 1.0, f64::NEG_INFINITY].as_ptr(), 4)
        ),
        case!(
            Continuous,
            "fmi2SetTime",
            "time must be finite, got NaN",
            |f| fmi2SetTime(f.c, f64::NAN)
        ),
        case!(
            Continuous,
            "fmi2SetTime",
            "time must be finite, got inf",
            |f| fmi2SetTime(f.c, f64::INFINITY)
        ),
        case!(Event, "fmi2SetTime", "time must be finite, got -inf", |f| {
            fmi2SetTime(f.c, f64::NEG_INFINITY)
        }),
        case!(Event, "fmi2SetTime", "time must be finite, got NaN", |f| {
            fmi2SetTime(f.c, f64::NAN)
        }),
    ]
}

/// Variables that may not be set in the state, and values out of their limits.
fn value_cases() -> Vec<Case> {
    vec![
        // ---- EventMode: inputs and tunable parameters only
        case!(Event, "fmi2SetReal", "cannot set omega: it is a Fixed parameter and the instance is in state EventMode", |f| {
            fmi2SetReal(f.c, &OMEGA, 1, &2.0)
        }),
        case!(Event, "fmi2SetReal", "cannot set phi: it is a Fixed parameter", |f| {
            fmi2SetReal(f.c, &7, 1, &0.5)
        }),
        case!(Event, "fmi2SetInteger", "cannot set stepsPerPeriod: it is a Fixed parameter", |f| {
            fmi2SetInteger(f.c, &STEPS_PER_PERIOD, 1, &100)
        }),
        case!(Event, "fmi2SetBoolean", "cannot set locateContacts: it is a Fixed parameter", |f| {
            fmi2SetBoolean(f.c, &LOCATE, 1, &0)
        }),
        case!(Event, "fmi2SetReal", "cannot set x: it is an output whose start value (the initial condition) can only be set before fmi2ExitInitializationMode; now in state EventMode", |f| {
            fmi2SetReal(f.c, &X, 1, &0.2)
        }),
        case!(Event, "fmi2SetReal", "cannot set v: it is an output whose start value", |f| {
            fmi2SetReal(f.c, &V, 1, &0.2)
        }),
        // The whole list is refused: xi is fine, omega is not.
        case!(Event, "fmi2SetReal", "cannot set omega", |f| {
            fmi2SetReal(f.c, [XI, OMEGA].as_ptr(), 2, [0.2, 2.0].as_ptr())
        }),
        // ---- ContinuousTimeMode: continuous inputs only
        case!(Continuous, "fmi2SetReal", "cannot set xi: it is a Tunable parameter and the instance is in state ContinuousTimeMode", |f| {
            fmi2SetReal(f.c, &XI, 1, &0.2)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set b: it is a Tunable parameter", |f| {
            fmi2SetReal(f.c, &B, 1, &0.3)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set lyapunovStart: it is a Tunable parameter", |f| {
            fmi2SetReal(f.c, &9, 1, &3.0)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set x: it is an output whose start value", |f| {
            fmi2SetReal(f.c, &X, 1, &0.2)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set Fm", |f| {
            fmi2SetReal(f.c, [11, 4].as_ptr(), 2, [0.5, 0.5].as_ptr())
        }),
        // ---- calculated outputs and locals, never
        case!(Instantiated, "fmi2SetReal", "cannot set meshForce: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &15, 1, &0.1)
        }),
        case!(Initialization, "fmi2SetReal", "cannot set a: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &14, 1, &0.1)
        }),
        case!(Event, "fmi2SetReal", "cannot set lyapunov: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &LYAPUNOV, 1, &0.1)
        }),
        case!(Event, "fmi2SetReal", "cannot set der(x): it is calculated by the model", |f| {
            fmi2SetReal(f.c, &18, 1, &0.1)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set der(v): it is calculated by the model", |f| {
            fmi2SetReal(f.c, &19, 1, &0.1)
        }),
        case!(Continuous, "fmi2SetReal", "cannot set tangentX: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &20, 1, &0.1)
        }),
        case!(Initialization, "fmi2SetReal", "cannot set tangentV: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &21, 1, &0.1)
        }),
        case!(Event, "fmi2SetReal", "cannot set der(tangentV): it is calculated by the model", |f| {
            fmi2SetReal(f.c, &23, 1, &0.1)
        }),
        case!(Instantiated, "fmi2SetReal", "cannot set stmXX: it is calculated by the model", |f| {
            fmi2SetReal(f.c, &24, 1, &1.0)
        }),
        case!(Initialization, "fmi2SetInteger", "cannot set contact: it is calculated by the model", |f| {
            fmi2SetInteger(f.c, &16, 1, &1)
        }),
        case!(Event, "fmi2SetInteger", "cannot set stmExponent: it is calculated by the model", |f| {
            fmi2SetInteger(f.c, &28, 1, &0)
        }),
        // ---- bad values of settable variables
        case!(Continuous, "fmi2SetReal", "Fext must be finite", |f| {
            fmi2SetReal(f.c, &11, 1, &f64::NAN)
        }),
        case!(Continuous, "fmi2SetReal", "Fext = 2000000 is above its maximum 1000000", |f| {
            fmi2SetReal(f.c, &11, 1, &2e6)
        }),
        case!(Event, "fmi2SetReal", "xi = -0.1 is below its minimum 0", |f| {
            fmi2SetReal(f.c, &XI, 1, &-0.1)
        }),
        case!(Event, "fmi2SetReal", "eps = 1 is above its maximum 0.999", |f| {
            fmi2SetReal(f.c, &2, 1, &1.0)
        }),
        case!(Event, "fmi2SetReal", "lyapunovStart must be finite", |f| {
            fmi2SetReal(f.c, &9, 1, &f64::INFINITY)
        }),
        case!(Initialization, "fmi2SetReal", "x = 2000000 is above its maximum 1000000", |f| {
            fmi2SetReal(f.c, &X, 1, &2e6)
        }),
        case!(Event, "fmi2SetBoolean", "is xi (Real), not a Boolean", |f| {
            fmi2SetBoolean(f.c, &XI, 1, &1)
        }),
        case!(Continuous, "fmi2GetReal", "unknown value reference 1000", |f| {
            fmi2GetReal(f.c, &1000, 1, &mut 0.0)
        }),
        case!(Event, "fmi2GetInteger", "is x (Real), not a Integer", |f| {
            fmi2GetInteger(f.c, &X, 1, &mut 0)
        }),
        case!(Continuous, "fmi2GetString", "no String variables", |f| {
            fmi2GetString(f.c, &1, 1, &mut null())
        }),
        case!(Event, "fmi2SetString", "no String variables", |f| {
            fmi2SetString(f.c, &1, 1, &c"x".as_ptr())
        }),
    ]
}

/// Co-Simulation functions on a Model Exchange instance, and FMU states that are not this
/// instance's or not of this interface.
fn interface_and_state_cases() -> Vec<Case> {
    vec![
        // ---- the other interface
        case!(Event, "fmi2DoStep", OTHER_INTERFACE, |f| fmi2DoStep(
            f.c, 1.3, 0.1, 1
        )),
        case!(Continuous, "fmi2DoStep", OTHER_INTERFACE, |f| fmi2DoStep(
            f.c, 1.3, 0.1, 1
        )),
        case!(Instantiated, "fmi2DoStep", OTHER_INTERFACE, |f| fmi2DoStep(
            f.c, 0.0, 0.1, 1
        )),
        case!(
            Event,
            "fmi2CancelStep",
            OTHER_INTERFACE,
            |f| fmi2CancelStep(f.c)
        ),
        case!(Continuous, "fmi2GetStatus", OTHER_INTERFACE, |f| {
            fmi2GetStatus(f.c, fmi2DoStepStatus, &mut 0)
        }),
        case!(Event, "fmi2GetRealStatus", OTHER_INTERFACE, |f| {
            fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut 0.0)
        }),
        case!(Terminated, "fmi2GetRealStatus", OTHER_INTERFACE, |f| {
            fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut 0.0)
        }),
        case!(Event, "fmi2GetIntegerStatus", OTHER_INTERFACE, |f| {
            fmi2GetIntegerStatus(f.c, fmi2LastSuccessfulTime, &mut 0)
        }),
        case!(Terminated, "fmi2GetBooleanStatus", OTHER_INTERFACE, |f| {
            fmi2GetBooleanStatus(f.c, fmi2Terminated, &mut 0)
        }),
        case!(Event, "fmi2GetStringStatus", OTHER_INTERFACE, |f| {
            fmi2GetStringStatus(f.c, fmi2PendingStatus, &mut null())
        }),
        case!(
            Initialization,
            "fmi2SetRealInputDerivatives",
            OTHER_INTERFACE,
            |f| fmi2SetRealInputDerivatives(f.c, &11, 1, &1, &1.0)
        ),
        case!(
            Event,
            "fmi2GetRealOutputDerivatives",
            OTHER_INTERFACE,
            |f| fmi2GetRealOutputDerivatives(f.c, &X, 1, &1, &mut 0.0)
        ),
        // ---- FMU states
        case!(
            Continuous,
            "fmi2SetFMUstate",
            "not created by this instance",
            |f| {
                let other = Fmu::stepping(&[]);
                let mut state = null_mut();
                assert_eq!(fmi2GetFMUstate(other.c, &mut state), 0);
                fmi2SetFMUstate(f.c, state)
            }
        ),
        case!(
            Event,
            "fmi2SetFMUstate",
            "not created by this instance",
            |f| {
                let other = prepared(Model::GearPair, Phase::Event);
                let mut state = null_mut();
                assert_eq!(fmi2GetFMUstate(other.c, &mut state), 0);
                fmi2SetFMUstate(f.c, state)
            }
        ),
        case!(Continuous, "fmi2SetFMUstate", "already freed", |f| {
            let mut state = null_mut();
            assert_eq!(fmi2GetFMUstate(f.c, &mut state), 0);
            let handle = state;
            assert_eq!(fmi2FreeFMUstate(f.c, &mut state), 0);
            fmi2SetFMUstate(f.c, handle)
        }),
        case!(
            Event,
            "fmi2DeSerializeFMUstate",
            "the serialized state is of the other interface",
            |f| {
                let blob = co_simulation_blob();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Instantiated,
            "fmi2DeSerializeFMUstate",
            "the serialized state is of the other interface",
            |f| {
                let blob = co_simulation_blob();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Continuous,
            "fmi2DeSerializeFMUstate",
            "belongs to another model",
            |f| {
                let blob = prepared(Model::Torsional, Phase::Continuous).serialized_state();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Event,
            "fmi2DeSerializeFMUstate",
            "is in StepComplete but has Model Exchange states running",
            |f| {
                let blob = with_state_code(f.serialized_state(), 4);
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Continuous,
            "fmi2DeSerializeFMUstate",
            "is in Instantiated but has Model Exchange states running",
            |f| {
                let blob = with_state_code(f.serialized_state(), 0);
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Continuous,
            "fmi2DeSerializeFMUstate",
            "checksum mismatch",
            |f| {
                let mut blob = f.serialized_state();
                let last = blob.len() - 20;
                blob[last] ^= 0x10;
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(Event, "fmi2DeSerializeFMUstate", "truncated", |f| {
            let blob = f.serialized_state();
            fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len() - 9, &mut null_mut())
        }),
        case!(
            Terminated,
            "fmi2SerializeFMUstate",
            "smaller than the serialized state",
            |f| {
                let mut state = null_mut();
                assert_eq!(fmi2GetFMUstate(f.c, &mut state), 0);
                let mut buffer = [0 as c_char; 32];
                fmi2SerializeFMUstate(f.c, state, buffer.as_mut_ptr(), buffer.len())
            }
        ),
    ]
}

/// GearPairTorsional (nx = 6, ni = 2) and Motor (nx = 0, ni = 0).
fn other_model_cases() -> Vec<Case> {
    vec![
        // ---- GearPairTorsional
        case!(
            Torsional,
            Event,
            "fmi2GetContinuousStates",
            "nx: 4 values announced, this model has 6",
            |f| fmi2GetContinuousStates(f.c, [0.0; 6].as_mut_ptr(), 4)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2GetDerivatives",
            "nx: 7 values announced, this model has 6",
            |f| fmi2GetDerivatives(f.c, [0.0; 7].as_mut_ptr(), 7)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2GetEventIndicators",
            "ni: 3 values announced, this model has 2",
            |f| fmi2GetEventIndicators(f.c, [0.0; 3].as_mut_ptr(), 3)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2SetContinuousStates",
            "nx: 4 values announced, this model has 6",
            |f| fmi2SetContinuousStates(f.c, [0.0; 4].as_ptr(), 4)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2SetContinuousStates",
            "state 4 (dissipatedEnergy) must be finite, got NaN",
            |f| fmi2SetContinuousStates(f.c, [0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0].as_ptr(), 6)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2SetContinuousStates",
            "state 0 (theta1) must be finite, got inf",
            |f| {
                fmi2SetContinuousStates(f.c, [f64::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0].as_ptr(), 6)
            }
        ),
        case!(
            Torsional,
            Event,
            "fmi2SetReal",
            "cannot set I1: it is a Fixed parameter",
            |f| fmi2SetReal(f.c, &1, 1, &1e-3)
        ),
        case!(
            Torsional,
            Event,
            "fmi2SetInteger",
            "cannot set z1: it is a Fixed parameter",
            |f| fmi2SetInteger(f.c, &5, 1, &30)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2SetReal",
            "cannot set km: it is a Tunable parameter",
            |f| fmi2SetReal(f.c, &6, 1, &1e8)
        ),
        case!(
            Torsional,
            Continuous,
            "fmi2SetReal",
            "cannot set theta1: it is an output whose start value",
            |f| fmi2SetReal(f.c, &16, 1, &0.1)
        ),
        case!(
            Torsional,
            Event,
            "fmi2SetReal",
            "cannot set dte: it is calculated by the model",
            |f| fmi2SetReal(f.c, &21, 1, &0.1)
        ),
        case!(
            Torsional,
            Initialization,
            "fmi2NewDiscreteStates",
            "not allowed in state InitializationMode",
            |f| fmi2NewDiscreteStates(f.c, &mut fmi2EventInfo::default())
        ),
        case!(Torsional, Event, "fmi2DoStep", OTHER_INTERFACE, |f| {
            fmi2DoStep(f.c, 1e-4, 1e-5, 1)
        }),
        case!(
            Torsional,
            Continuous,
            "fmi2DeSerializeFMUstate",
            "belongs to another model",
            |f| {
                let blob = prepared(Model::GearPair, Phase::Continuous).serialized_state();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        // ---- Motor: no states, no event indicators
        case!(
            Motor,
            Event,
            "fmi2GetContinuousStates",
            "nx: 1 values announced, this model has 0",
            |f| fmi2GetContinuousStates(f.c, [0.0; 1].as_mut_ptr(), 1)
        ),
        case!(
            Motor,
            Continuous,
            "fmi2SetContinuousStates",
            "nx: 1 values announced, this model has 0",
            |f| fmi2SetContinuousStates(f.c, [0.0; 1].as_ptr(), 1)
        ),
        case!(
            Motor,
            Continuous,
            "fmi2GetDerivatives",
            "nx: 1 values announced, this model has 0",
            |f| fmi2GetDerivatives(f.c, [0.0; 1].as_mut_ptr(), 1)
        ),
        case!(
            Motor,
            Terminated,
            "fmi2GetEventIndicators",
            "ni: 1 values announced, this model has 0",
            |f| fmi2GetEventIndicators(f.c, [0.0; 1].as_mut_ptr(), 1)
        ),
        case!(
            Motor,
            Instantiated,
            "fmi2GetNominalsOfContinuousStates",
            "nx: 1 values announced, this model has 0",
            |f| fmi2GetNominalsOfContinuousStates(f.c, [0.0; 1].as_mut_ptr(), 1)
        ),
        case!(
            Motor,
            Continuous,
            "fmi2GetContinuousStates",
            "x is NULL but 1 elements were announced",
            |f| fmi2GetContinuousStates(f.c, null_mut(), 1)
        ),
        case!(
            Motor,
            Event,
            "fmi2SetContinuousStates",
            "not allowed in state EventMode",
            |f| fmi2SetContinuousStates(f.c, null(), 0)
        ),
        case!(
            Motor,
            Instantiated,
            "fmi2GetDerivatives",
            "not allowed in state Instantiated",
            |f| fmi2GetDerivatives(f.c, null_mut(), 0)
        ),
        case!(
            Motor,
            Continuous,
            "fmi2SetReal",
            "cannot set stallTorque: it is a Tunable parameter",
            |f| fmi2SetReal(f.c, &1, 1, &10.0)
        ),
        case!(
            Motor,
            Event,
            "fmi2SetReal",
            "cannot set torque: it is calculated by the model",
            |f| fmi2SetReal(f.c, &5, 1, &10.0)
        ),
        case!(
            Motor,
            Continuous,
            "fmi2SetTime",
            "time must be finite, got NaN",
            |f| fmi2SetTime(f.c, f64::NAN)
        ),
        case!(Motor, Event, "fmi2GetRealStatus", OTHER_INTERFACE, |f| {
            fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut 0.0)
        }),
    ]
}

#[test]
fn every_model_exchange_misuse_is_refused_and_changes_nothing() {
    let cases = cases();
    assert!(cases.len() >= 60, "the matrix has {} cases", cases.len());
    common::report("misuse_me (FMI 2.0 ME)", "misuse cases refused", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let fmu = prepared(case.model, case.phase);
        let before = observe(&fmu, case.model, case.phase);
        let logged_before = fmu.log_len();
        let status = (case.call)(&fmu);
        let log = fmu.log.lock().unwrap().clone();
        let new = log.get(logged_before..).unwrap_or_default();
        let prefix = format!("{}: ", case.name);
        let message = new
            .iter()
            .find(|(_, _, m)| m.starts_with(&prefix))
            .map(|(s, _, m)| (*s, m.clone()));
        let fatal = new.iter().any(|(s, _, _)| *s == 4);
        let unchanged = !fatal && observe(&fmu, case.model, case.phase) == before;
        let ok = status == 3
            && !fatal
            && message
                .as_ref()
                .is_some_and(|(s, m)| *s == 3 && m.contains(case.message))
            && unchanged;
        if !ok {
            failures.push(format!(
                "{} on {:?} in {:?}: status {status}, message {message:?}, expected \"{}\"{}",
                case.name,
                case.model,
                case.phase,
                case.message,
                if unchanged { "" } else { ", VALUES CHANGED" }
            ));
            continue;
        }
        still_usable(&fmu, case.model, case.phase);
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

// ---- what is fine -----------------------------------------------------------------------------

/// Motor has no continuous states and no event indicators: the vector functions with nx = 0 (or
/// ni = 0) and NULL pointers succeed in every state that allows them, and the event loop runs.
#[test]
fn motor_vectors_of_length_zero_with_null_pointers_are_fine() {
    let fmu = prepared(Model::Motor, Phase::Instantiated);
    let c = fmu.c;
    // SAFETY: see the file comment.
    unsafe {
        assert_eq!(fmi2GetNominalsOfContinuousStates(c, null_mut(), 0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2GetContinuousStates(c, null_mut(), 0), 0);
        assert_eq!(fmi2GetEventIndicators(c, null_mut(), 0), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        for _ in 0..2 {
            assert_eq!(fmi2GetContinuousStates(c, null_mut(), 0), 0);
            assert_eq!(fmi2GetEventIndicators(c, null_mut(), 0), 0);
            assert_eq!(fmi2GetDerivatives(c, null_mut(), 0), 0);
            assert_eq!(fmi2GetNominalsOfContinuousStates(c, null_mut(), 0), 0);
            let (status, info) = new_discrete_states(&fmu);
            assert_eq!(status, 0);
            assert_eq!(info.newDiscreteStatesNeeded, 0);
            assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
            assert_eq!(fmi2SetTime(c, 0.004), 0);
            assert_eq!(fmi2SetContinuousStates(c, null(), 0), 0);
            assert_eq!(fmi2GetDerivatives(c, null_mut(), 0), 0);
            let (status, enter) = completed_integrator_step(&fmu);
            assert_eq!((status, enter), (0, 0));
            assert_eq!(fmi2EnterEventMode(c), 0);
        }
        assert_eq!(fmi2Terminate(c), 0);
        assert_eq!(fmi2GetContinuousStates(c, null_mut(), 0), 0);
        assert_eq!(fmi2GetDerivatives(c, null_mut(), 0), 0);
    }
    let log = fmu.log.lock().unwrap();
    assert!(log.iter().all(|(s, _, _)| *s < 3), "{log:?}");
}

/// The time event of Motor is where its ramp ends (start time + rampTime), until it has passed.
#[test]
fn motor_announces_the_end_of_its_ramp() {
    let fmu = prepared(Model::Motor, Phase::Event);
    // prepared: start 0, rampTime 0.01, now at t = 0.005.
    let (status, info) = new_discrete_states(&fmu);
    assert_eq!(status, 0);
    assert_eq!((info.nextEventTimeDefined, info.nextEventTime), (1, 0.01));
    assert_eq!(fmi2SetTime(fmu.c, 0.01), 0);
    let (status, info) = new_discrete_states(&fmu);
    assert_eq!((status, info.nextEventTimeDefined), (0, 0));
}

// ---- deviations these tests found, now regression tests ----------------------------------------

/// An instance in ContinuousTimeMode after the event at t = 0 (x = 0.7, v = −0.2 at the start).
fn continuous() -> Fmu {
    prepared(Model::GearPair, Phase::Continuous)
}

/// After an accepted call, every output is finite, the instance never becomes Fatal, and its FMU
/// state can be serialized and taken back.
fn assert_sound(fmu: &Fmu, what: &str) {
    let log = fmu.log.lock().unwrap().clone();
    assert!(
        log.iter().all(|(s, _, _)| *s != 4),
        "{what}: fmi2Fatal: {log:?}"
    );
    let mut x = [f64::NAN; 4];
    // SAFETY: see the file comment.
    assert_eq!(
        unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), 4) },
        0,
        "{what}"
    );
    assert!(x.iter().all(|v| v.is_finite()), "{what}: states {x:?}");
    for vr in [X, V, 14, 15, LYAPUNOV] {
        let value = fmu.real(vr);
        assert!(
            value.is_finite(),
            "{what}: value reference {vr} reads {value}"
        );
    }
    let blob = fmu.serialized_state();
    let mut state = null_mut();
    // SAFETY: see the file comment.
    let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, blob.as_ptr(), blob.len(), &mut state) };
    assert_eq!(
        status,
        0,
        "{what}: its own FMU state is refused: {}",
        fmu.last_error_any()
    );
}

/// The event loop after an integrator step that left the tangent vector at `tangent`: the
/// renormalisation event gives a finite tangent vector of norm in [1, 2) and a sound instance.
fn event_with_tangent(tangent: [f64; 2]) -> Fmu {
    let fmu = continuous();
    let what = format!("tangent {tangent:?}");
    let status = set_continuous_states(&fmu, &[0.8, -0.1, tangent[0], tangent[1]]);
    assert_eq!(status, 0, "{what}: {}", fmu.last_error_any());
    assert_eq!(fmi2SetTime(fmu.c, 2.0), 0);
    let (status, enter) = completed_integrator_step(&fmu);
    assert_eq!(
        (status, enter),
        (0, 1),
        "{what}: renormalisation is asked for"
    );
    assert_eq!(fmi2EnterEventMode(fmu.c), 0);
    let (status, info) = new_discrete_states(&fmu);
    assert_eq!(status, 0, "{what}: {}", fmu.last_error_any());
    assert_eq!(info.valuesOfContinuousStatesChanged, 1, "{what}");
    let mut x = [0.0; 4];
    // SAFETY: see the file header.
    assert_eq!(
        unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), 4) },
        0
    );
    let norm = x[2].hypot(x[3]);
    assert!((1.0..2.0).contains(&norm), "{what}: renormalised to {x:?}");
    // scaled by a power of two exactly: the direction is kept bit for bit
    for (after, before) in [(x[2], tangent[0]), (x[3], tangent[1])] {
        assert_eq!(significand(after), significand(before), "{what}: {x:?}");
    }
    assert_sound(&fmu, &what);
    fmu
}

/// `value` scaled by a power of two into [1, 2) (exact: halving and doubling lose nothing here).
fn significand(value: f64) -> f64 {
    let mut m = value.abs();
    while m >= 2.0 {
        m /= 2.0;
    }
    while m != 0.0 && m < 1.0 {
        m *= 2.0;
    }
    m.copysign(value)
}

/// Found by these tests: a zero tangent vector was accepted, and the renormalisation event then
/// panicked (the exponent of log2(0)) and made the instance Fatal. Now fmi2SetContinuousStates
/// refuses it and changes nothing.
#[test]
fn a_zero_tangent_vector_is_refused() {
    let fmu = continuous();
    let before = continuous_states(&fmu, 4);
    assert_eq!(set_continuous_states(&fmu, &[0.8, -0.1, 0.0, 0.0]), 3);
    assert!(
        fmu.last_error_any()
            .starts_with("fmi2SetContinuousStates: ")
            && fmu.last_error_any().contains("has no direction"),
        "{}",
        fmu.last_error_any()
    );
    assert_eq!(continuous_states(&fmu, 4), before);
    assert_sound(&fmu, "after the refusal");
}

/// Found by these tests: a subnormal tangent vector was "renormalised" by 2^1030 = inf. Now the
/// factor is applied in two exact halves.
#[test]
fn a_subnormal_tangent_vector_is_renormalised_to_finite_values() {
    event_with_tangent([1e-310, 0.0]);
    event_with_tangent([5e-324, 0.0]);
    event_with_tangent([-3e-320, 2e-321]);
}

/// Found by these tests: a tangent vector whose norm overflows was renormalised to (0, 0). Now it
/// is refused; the largest one whose norm is finite is renormalised.
#[test]
fn a_tangent_vector_whose_norm_overflows_is_refused() {
    let fmu = continuous();
    assert_eq!(
        set_continuous_states(&fmu, &[0.8, -0.1, f64::MAX, f64::MAX]),
        3
    );
    assert!(
        fmu.last_error_any().contains("overflows"),
        "{}",
        fmu.last_error_any()
    );
    event_with_tangent([f64::MAX, 0.0]);
    event_with_tangent([1e300, -1e300]);
}

/// Found by these tests: fmi2SetContinuousStates checked only that the states are finite, so x =
/// f64::MAX (declared max 1e6) made `a` -inf. Now the declared limits of x and v hold.
#[test]
fn continuous_states_beyond_their_declared_limits_are_refused() {
    let fmu = continuous();
    let before = continuous_states(&fmu, 4);
    for (x, name) in [
        ([f64::MAX, 0.0, 1.0, 0.0], "x ="),
        ([0.8, -2e6, 1.0, 0.0], "v ="),
    ] {
        assert_eq!(set_continuous_states(&fmu, &x), 3, "{x:?}");
        let message = fmu.last_error_any();
        assert!(
            message.starts_with("fmi2SetContinuousStates: ") && message.contains(name),
            "{message}"
        );
        assert_eq!(continuous_states(&fmu, 4), before);
    }
    assert_sound(&fmu, "after the refusals");
}

/// Found by these tests: fmi2SetTime accepted any finite time, and a state saved after
/// t > stopTime could not be deserialized. Now times before the start time (where the model has
/// no solution) are refused; times past the stop time are accepted, because integrators such as
/// fmpy's CVode evaluate the right-hand side beyond the end and interpolate back, and every
/// accepted time's state restores.
#[test]
fn fmi2_set_time_refuses_times_before_the_start_and_every_accepted_time_restores() {
    let fmu = continuous();
    assert_eq!(fmi2SetTime(fmu.c, -1.0), 3);
    assert!(
        fmu.last_error_any().starts_with("fmi2SetTime: ")
            && fmu.last_error_any().contains("before the start time"),
        "{}",
        fmu.last_error_any()
    );
    assert_sound(&fmu, "after refusing t = -1");
    for t in [100.0, 100.0 + 1e-12, 150.0, 0.0, -1e-12] {
        let fmu = continuous();
        assert_eq!(fmi2SetTime(fmu.c, t), 0, "t = {t}");
        assert_sound(&fmu, &format!("t = {t}"));
    }
}
