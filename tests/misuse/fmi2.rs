//! The FMI 2.0 matrix: the instance, the function table with legal arguments, the hand-written
//! argument cases, and the regression tests of deviations these cases found.

use crate::common::blob::{bytes, reseal, with_state_code};
use crate::common::fmi2::moved;
use crate::common::known::{has_unstable_settings, has_unstable_tunable, known};
use crate::common::reference::{fmi2_rule, Interface, State, CS};
use crate::common::variables::{legal, models_of, Kind, Model, Version};
use crate::common::Fmu;
use crate::{
    any, expand, make_stable, make_unstable, stateful, with_indicators, Entry, Instance, Kinds,
    Spec,
};
use gearpair::core::variables::VarType;
use gearpair::ffi::fmi2::*;
use std::ffi::{c_char, c_void, CString};
use std::ptr::{null, null_mut};
use State::*;

impl Instance for Fmu {
    const VERSION: Version = Version::Fmi2;

    fn prepared(model: Model, interface: Interface, state: State) -> Fmu {
        Fmu::prepared(model, interface, state)
    }

    fn model(&self) -> Model {
        self.model
    }

    fn handle(&self) -> *mut c_void {
        self.c
    }

    fn observe(&self, state: State) -> Vec<u64> {
        Fmu::observe(self, state)
    }

    fn still_usable(&self, state: State) -> Result<(), String> {
        Fmu::still_usable(self, state)
    }

    fn messages(&self) -> Vec<(i32, String, String)> {
        self.log.lock().unwrap().clone()
    }

    fn set(&self, vr: u32, ty: VarType, value: f64) -> (&'static str, i32) {
        // SAFETY: see the file comment of main.rs.
        unsafe {
            match ty {
                VarType::Real => ("fmi2SetReal", fmi2SetReal(self.c, &vr, 1, &value)),
                VarType::Integer => (
                    "fmi2SetInteger",
                    fmi2SetInteger(self.c, &vr, 1, &(value as i32)),
                ),
                _ => (
                    "fmi2SetBoolean",
                    fmi2SetBoolean(self.c, &vr, 1, &(value as i32)),
                ),
            }
        }
    }

    fn get(&self, vr: u32, ty: VarType) -> (&'static str, i32) {
        let (mut real, mut int) = (0.0, 0);
        // SAFETY: see the file comment of main.rs.
        unsafe {
            match ty {
                VarType::Real => ("fmi2GetReal", fmi2GetReal(self.c, &vr, 1, &mut real)),
                VarType::Integer => ("fmi2GetInteger", fmi2GetInteger(self.c, &vr, 1, &mut int)),
                _ => ("fmi2GetBoolean", fmi2GetBoolean(self.c, &vr, 1, &mut int)),
            }
        }
    }
}

/// The instance time where it can be read (Co-Simulation, running), else 0.
fn time(c: fmi2Component) -> f64 {
    let mut t = 0.0;
    // SAFETY: a valid out-pointer; refused (and t kept) where the time cannot be read.
    unsafe { fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut t) };
    t
}

/// The first value reference of this type, if the model has one.
fn first(f: &Fmu, ty: VarType) -> Vec<u32> {
    f.model
        .refs(Version::Fmi2, ty)
        .into_iter()
        .take(1)
        .collect()
}

/// Continuous states the importer may set: near those of the instance (where they can be read).
fn legal_states(f: &Fmu) -> Vec<f64> {
    let mut x = vec![0.0; f.model.nx()];
    // SAFETY: an array of the announced length; refused (x kept) where they cannot be read.
    unsafe { fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len()) };
    moved(&x)
}

/// The first fixed Real parameter, if the model has one.
fn fixed_real(model: Model) -> Option<&'static gearpair::core::variables::Variable> {
    model
        .of_kind(Version::Fmi2, Kind::FixedParameter)
        .into_iter()
        .find(|v| v.start.var_type() == VarType::Real)
}

macro_rules! entry {
    ($name:ident, |$c:ident, $f:ident| $call:expr) => {
        Entry {
            name: stringify!($name),
            // SAFETY: see the file comment of main.rs.
            #[allow(unused_unsafe, unused_variables)]
            call: |$c: fmi2Component, $f: &Fmu| unsafe { $call },
        }
    };
}

/// Every FMI 2.0 function that takes an instance, with legal arguments.
pub fn entries() -> Vec<Entry<Fmu>> {
    vec![
        entry!(fmi2SetDebugLogging, |c, f| fmi2SetDebugLogging(
            c,
            1,
            0,
            null()
        )),
        entry!(fmi2SetupExperiment, |c, f| fmi2SetupExperiment(
            c,
            0,
            0.0,
            0.0,
            1,
            f.model.stop()
        )),
        entry!(fmi2EnterInitializationMode, |c, f| {
            fmi2EnterInitializationMode(c)
        }),
        entry!(fmi2ExitInitializationMode, |c, f| {
            fmi2ExitInitializationMode(c)
        }),
        entry!(fmi2Terminate, |c, f| fmi2Terminate(c)),
        entry!(fmi2Reset, |c, f| fmi2Reset(c)),
        entry!(fmi2GetReal, |c, f| fmi2GetReal(
            c,
            &f.model.input().value_reference,
            1,
            &mut 0.0
        )),
        entry!(fmi2GetInteger, |c, f| {
            let refs = first(f, VarType::Integer);
            fmi2GetInteger(c, refs.as_ptr(), refs.len(), [0; 1].as_mut_ptr())
        }),
        entry!(fmi2GetBoolean, |c, f| {
            let refs = first(f, VarType::Boolean);
            fmi2GetBoolean(c, refs.as_ptr(), refs.len(), [0; 1].as_mut_ptr())
        }),
        entry!(fmi2GetString, |c, f| fmi2GetString(
            c,
            null(),
            0,
            null_mut()
        )),
        entry!(fmi2SetReal, |c, f| {
            let input = f.model.input();
            fmi2SetReal(c, &input.value_reference, 1, &input.start_value())
        }),
        entry!(fmi2SetInteger, |c, f| fmi2SetInteger(c, null(), 0, null())),
        entry!(fmi2SetBoolean, |c, f| fmi2SetBoolean(c, null(), 0, null())),
        entry!(fmi2SetString, |c, f| fmi2SetString(c, null(), 0, null())),
        entry!(fmi2GetFMUstate, |c, f| fmi2GetFMUstate(c, &mut null_mut())),
        entry!(fmi2SetFMUstate, |c, f| fmi2SetFMUstate(c, state_of(f))),
        entry!(fmi2FreeFMUstate, |c, f| fmi2FreeFMUstate(
            c,
            &mut state_of(f)
        )),
        entry!(fmi2SerializedFMUstateSize, |c, f| {
            fmi2SerializedFMUstateSize(c, state_of(f), &mut 0)
        }),
        entry!(fmi2SerializeFMUstate, |c, f| {
            let mut buffer = vec![0 as c_char; 1 << 16];
            fmi2SerializeFMUstate(c, state_of(f), buffer.as_mut_ptr(), buffer.len())
        }),
        entry!(fmi2DeSerializeFMUstate, |c, f| {
            let blob = f.serialized_state();
            fmi2DeSerializeFMUstate(c, blob.as_ptr(), blob.len(), &mut null_mut())
        }),
        entry!(fmi2GetDirectionalDerivative, |c, f| {
            let (unknown, known) = (
                f.model.calculated().value_reference,
                f.model.input().value_reference,
            );
            fmi2GetDirectionalDerivative(c, &unknown, 1, &known, 1, &1.0, &mut 0.0)
        }),
        entry!(fmi2EnterEventMode, |c, f| fmi2EnterEventMode(c)),
        entry!(fmi2NewDiscreteStates, |c, f| fmi2NewDiscreteStates(
            c,
            &mut fmi2EventInfo::default()
        )),
        entry!(fmi2EnterContinuousTimeMode, |c, f| {
            fmi2EnterContinuousTimeMode(c)
        }),
        entry!(fmi2CompletedIntegratorStep, |c, f| {
            fmi2CompletedIntegratorStep(c, 1, &mut 0, &mut 0)
        }),
        entry!(fmi2SetTime, |c, f| fmi2SetTime(c, 1.25 * f.model.step())),
        entry!(fmi2SetContinuousStates, |c, f| {
            let x = legal_states(f);
            fmi2SetContinuousStates(c, x.as_ptr(), x.len())
        }),
        entry!(fmi2GetDerivatives, |c, f| fmi2GetDerivatives(
            c,
            vector(f.model.nx()).as_mut_ptr(),
            f.model.nx()
        )),
        entry!(fmi2GetEventIndicators, |c, f| {
            fmi2GetEventIndicators(c, vector(f.model.ni()).as_mut_ptr(), f.model.ni())
        }),
        entry!(fmi2GetContinuousStates, |c, f| {
            fmi2GetContinuousStates(c, vector(f.model.nx()).as_mut_ptr(), f.model.nx())
        }),
        entry!(fmi2GetNominalsOfContinuousStates, |c, f| {
            fmi2GetNominalsOfContinuousStates(c, vector(f.model.nx()).as_mut_ptr(), f.model.nx())
        }),
        entry!(fmi2SetRealInputDerivatives, |c, f| {
            fmi2SetRealInputDerivatives(c, &f.model.input().value_reference, 1, &1, &1.0)
        }),
        entry!(fmi2GetRealOutputDerivatives, |c, f| {
            fmi2GetRealOutputDerivatives(c, &f.model.calculated().value_reference, 1, &1, &mut 0.0)
        }),
        entry!(fmi2DoStep, |c, f| fmi2DoStep(c, time(c), f.model.step(), 1)),
        entry!(fmi2CancelStep, |c, f| fmi2CancelStep(c)),
        entry!(fmi2GetStatus, |c, f| fmi2GetStatus(
            c,
            fmi2DoStepStatus,
            &mut 0
        )),
        entry!(fmi2GetRealStatus, |c, f| fmi2GetRealStatus(
            c,
            fmi2LastSuccessfulTime,
            &mut 0.0
        )),
        entry!(fmi2GetIntegerStatus, |c, f| fmi2GetIntegerStatus(
            c,
            fmi2LastSuccessfulTime,
            &mut 0
        )),
        entry!(fmi2GetBooleanStatus, |c, f| fmi2GetBooleanStatus(
            c,
            fmi2Terminated,
            &mut 0
        )),
        entry!(fmi2GetStringStatus, |c, f| fmi2GetStringStatus(
            c,
            fmi2PendingStatus,
            &mut null()
        )),
    ]
}

/// A buffer for n values (never empty, so that its pointer is not NULL).
fn vector(n: usize) -> Vec<f64> {
    vec![0.0; n.max(1)]
}

/// A new FMU state of the instance (leaked: the instance frees its states with it).
fn state_of(f: &Fmu) -> fmi2FMUstate {
    let mut state = null_mut();
    // SAFETY: a valid out-pointer.
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut state) }, 0);
    state
}

/// A serialized running state of the same model in the other interface.
fn other_interface_blob(f: &Fmu) -> Vec<c_char> {
    let (interface, state) = if f.interface.is_me() {
        (CS, Step)
    } else {
        (Interface::Me, Continuous)
    };
    Fmu::prepared(f.model, interface, state).serialized_state()
}

fn deserialize(f: &Fmu, blob: &[c_char], n: usize) -> fmi2Status {
    // SAFETY: a blob of at least n bytes and a valid out-pointer.
    unsafe { fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), n, &mut null_mut()) }
}

fn deserialize_bytes(f: &Fmu, blob: &[u8]) -> fmi2Status {
    f.deserialize(blob).0
}

fn with_integers(model: Model) -> bool {
    !model.refs(Version::Fmi2, VarType::Integer).is_empty()
}

fn with_booleans(model: Model) -> bool {
    !model.refs(Version::Fmi2, VarType::Boolean).is_empty()
}

macro_rules! spec {
    ($applies:expr, $kinds:ident, [$($state:ident),+], $function:literal, $message:expr, |$f:ident| $call:expr) => {
        Spec {
            applies: $applies,
            kinds: Kinds::$kinds,
            states: &[$($state),+],
            function: $function,
            message: $message,
            setup: None,
            repair: None,
            // SAFETY: each call is deliberately wrong, but within what the FMU must survive:
            // NULL pointers, wrong counts with arrays of at least the announced length, bad
            // values, foreign handles.
            #[allow(unused_unsafe)]
            call: |$f: &Fmu| unsafe { $call },
        }
    };
}

/// NULL pointers, unknown value references, wrong counts, bad times and steps, FMU states.
pub fn specs() -> Vec<Spec<Fmu>> {
    let mut specs = pointer_specs();
    specs.extend(vector_specs());
    specs.extend(time_and_step_specs());
    specs.extend(fmu_state_specs());
    specs
}

fn pointer_specs() -> Vec<Spec<Fmu>> {
    vec![
        spec!(
            any,
            Any,
            [Step, Continuous, Instantiated],
            "fmi2GetReal",
            "vr is NULL",
            |f| fmi2GetReal(f.c, null(), 1, &mut 0.0)
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2GetReal",
            "value is NULL",
            |f| fmi2GetReal(f.c, &f.model.input().value_reference, 1, null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Initialization],
            "fmi2SetReal",
            "vr is NULL",
            |f| fmi2SetReal(f.c, null(), 1, &0.1)
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2SetReal",
            "value is NULL",
            |f| fmi2SetReal(f.c, &f.model.input().value_reference, 1, null())
        ),
        spec!(
            with_integers,
            Any,
            [Step, Terminated],
            "fmi2GetInteger",
            "value is NULL",
            |f| fmi2GetInteger(f.c, first(f, VarType::Integer).as_ptr(), 1, null_mut())
        ),
        spec!(
            with_integers,
            Any,
            [Initialization],
            "fmi2SetInteger",
            "value is NULL",
            |f| fmi2SetInteger(f.c, first(f, VarType::Integer).as_ptr(), 1, null())
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2GetBoolean",
            "vr is NULL",
            |f| fmi2GetBoolean(f.c, null(), 1, &mut 0)
        ),
        spec!(
            with_booleans,
            Any,
            [Initialization],
            "fmi2SetBoolean",
            "value is NULL",
            |f| fmi2SetBoolean(f.c, first(f, VarType::Boolean).as_ptr(), 1, null())
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2GetString",
            "value is NULL",
            |f| fmi2GetString(f.c, &f.model.input().value_reference, 1, null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2GetString",
            "no String variables",
            |f| fmi2GetString(f.c, &f.model.input().value_reference, 1, &mut null())
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2SetString",
            "no String variables",
            |f| fmi2SetString(f.c, &f.model.input().value_reference, 1, &c"x".as_ptr())
        ),
        spec!(
            any,
            Any,
            [Step, Initialization],
            "fmi2SetDebugLogging",
            "categories is NULL",
            |f| fmi2SetDebugLogging(f.c, 1, 2, null())
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2SetDebugLogging",
            "a category is NULL",
            |f| fmi2SetDebugLogging(f.c, 1, 1, &null())
        ),
        spec!(
            any,
            Any,
            [Step, Instantiated],
            "fmi2SetDebugLogging",
            "unknown log category \"logEverything\"",
            |f| fmi2SetDebugLogging(f.c, 1, 1, &c"logEverything".as_ptr())
        ),
        spec!(
            any,
            Cs,
            [Step, Terminated],
            "fmi2GetRealStatus",
            "value is NULL",
            |f| fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, null_mut())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2GetBooleanStatus",
            "value is NULL",
            |f| fmi2GetBooleanStatus(f.c, fmi2Terminated, null_mut())
        ),
        spec!(
            any,
            Cs,
            [Step, Terminated],
            "fmi2GetRealStatus",
            "only fmi2LastSuccessfulTime (Real)",
            |f| fmi2GetRealStatus(f.c, fmi2Terminated, &mut 0.0)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2GetBooleanStatus",
            "only fmi2LastSuccessfulTime (Real)",
            |f| fmi2GetBooleanStatus(f.c, fmi2DoStepStatus, &mut 0)
        ),
        // ---- unknown value references; a list is refused as a whole
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2GetReal",
            "unknown value reference 0",
            |f| fmi2GetReal(f.c, &0, 1, &mut 0.0)
        ),
        spec!(
            any,
            Any,
            [Step, Instantiated],
            "fmi2GetReal",
            "unknown value reference 4000000000",
            |f| fmi2GetReal(f.c, &4_000_000_000, 1, &mut 0.0)
        ),
        spec!(
            any,
            Any,
            [Step, Event, Initialization],
            "fmi2GetReal",
            "unknown value reference {unknown}",
            |f| {
                let refs = [f.model.input().value_reference, crate::unknown(f.model)];
                fmi2GetReal(f.c, refs.as_ptr(), 2, [0.0; 2].as_mut_ptr())
            }
        ),
        spec!(
            crate::has_tunable,
            Any,
            [Step, Event, Instantiated],
            "fmi2SetReal",
            "{input} must be finite, got NaN",
            |f| {
                let refs = [
                    f.model.input().value_reference,
                    crate::tunable(f.model).value_reference,
                ];
                fmi2SetReal(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [f64::NAN, crate::tunable(f.model).start_value()].as_ptr(),
                )
            }
        ),
        spec!(
            |m| fixed_real(m).is_some() && crate::has_tunable(m),
            Any,
            [Step, Event],
            "fmi2SetReal",
            "cannot set",
            |f| {
                let (tunable, fixed) = (crate::tunable(f.model), fixed_real(f.model).unwrap());
                let refs = [tunable.value_reference, fixed.value_reference];
                fmi2SetReal(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [tunable.start_value(), legal(fixed)].as_ptr(),
                )
            }
        ),
        spec!(
            crate::has_tunable,
            Me,
            [Continuous],
            "fmi2SetReal",
            "cannot set {tunable}: it is a Tunable parameter",
            |f| {
                let refs = [
                    f.model.input().value_reference,
                    crate::tunable(f.model).value_reference,
                ];
                fmi2SetReal(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [0.5, crate::tunable(f.model).start_value()].as_ptr(),
                )
            }
        ),
    ]
}

fn vector_specs() -> Vec<Spec<Fmu>> {
    vec![
        spec!(
            any,
            Me,
            [Event],
            "fmi2NewDiscreteStates",
            "eventInfo is NULL",
            |f| fmi2NewDiscreteStates(f.c, null_mut())
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi2CompletedIntegratorStep(f.c, 1, null_mut(), &mut 0)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi2CompletedIntegratorStep(f.c, 1, &mut 0, null_mut())
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2SetContinuousStates",
            "x is NULL but {nx+1} elements were announced",
            |f| fmi2SetContinuousStates(f.c, null(), f.model.nx() + 1)
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi2SetContinuousStates",
            "x is NULL but {nx} elements were announced",
            |f| fmi2SetContinuousStates(f.c, null(), f.model.nx())
        ),
        spec!(
            any,
            Me,
            [Event, Continuous],
            "fmi2GetContinuousStates",
            "x is NULL but {nx+1} elements were announced",
            |f| fmi2GetContinuousStates(f.c, null_mut(), f.model.nx() + 1)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2GetDerivatives",
            "derivatives is NULL but {nx+1} elements were announced",
            |f| fmi2GetDerivatives(f.c, null_mut(), f.model.nx() + 1)
        ),
        spec!(
            any,
            Me,
            [Event],
            "fmi2GetEventIndicators",
            "eventIndicators is NULL but {ni+1} elements were announced",
            |f| fmi2GetEventIndicators(f.c, null_mut(), f.model.ni() + 1)
        ),
        spec!(
            any,
            Me,
            [Terminated],
            "fmi2GetNominalsOfContinuousStates",
            "x_nominal is NULL but {nx+1} elements were announced",
            |f| fmi2GetNominalsOfContinuousStates(f.c, null_mut(), f.model.nx() + 1)
        ),
        // ---- wrong counts
        spec!(
            stateful,
            Me,
            [Event, Initialization],
            "fmi2GetContinuousStates",
            "nx: {nx-1} values announced, this model has {nx}",
            |f| fmi2GetContinuousStates(f.c, vector(f.model.nx()).as_mut_ptr(), f.model.nx() - 1)
        ),
        spec!(
            any,
            Me,
            [Continuous, Terminated, Event],
            "fmi2GetContinuousStates",
            "nx: {nx+1} values announced, this model has {nx}",
            |f| fmi2GetContinuousStates(
                f.c,
                vector(f.model.nx() + 1).as_mut_ptr(),
                f.model.nx() + 1
            )
        ),
        spec!(
            stateful,
            Me,
            [Initialization],
            "fmi2GetContinuousStates",
            "nx: 0 values announced, this model has {nx}",
            |f| fmi2GetContinuousStates(f.c, null_mut(), 0)
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi2SetContinuousStates",
            "nx: {nx-1} values announced, this model has {nx}",
            |f| fmi2SetContinuousStates(f.c, legal_states(f).as_ptr(), f.model.nx() - 1)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2SetContinuousStates",
            "nx: {nx+1} values announced, this model has {nx}",
            |f| {
                let mut x = legal_states(f);
                x.push(0.0);
                fmi2SetContinuousStates(f.c, x.as_ptr(), x.len())
            }
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi2SetContinuousStates",
            "nx: 0 values announced, this model has {nx}",
            |f| fmi2SetContinuousStates(f.c, null(), 0)
        ),
        spec!(
            stateful,
            Me,
            [Event],
            "fmi2GetDerivatives",
            "nx: {nx-1} values announced, this model has {nx}",
            |f| fmi2GetDerivatives(f.c, vector(f.model.nx()).as_mut_ptr(), f.model.nx() - 1)
        ),
        spec!(
            any,
            Me,
            [Terminated, Continuous],
            "fmi2GetDerivatives",
            "nx: {nx+1} values announced, this model has {nx}",
            |f| fmi2GetDerivatives(f.c, vector(f.model.nx() + 1).as_mut_ptr(), f.model.nx() + 1)
        ),
        spec!(
            with_indicators,
            Me,
            [Event, Initialization],
            "fmi2GetEventIndicators",
            "ni: {ni-1} values announced, this model has {ni}",
            |f| fmi2GetEventIndicators(f.c, vector(f.model.ni()).as_mut_ptr(), f.model.ni() - 1)
        ),
        spec!(
            any,
            Me,
            [Continuous, Terminated],
            "fmi2GetEventIndicators",
            "ni: {ni+1} values announced, this model has {ni}",
            |f| fmi2GetEventIndicators(
                f.c,
                vector(f.model.ni() + 1).as_mut_ptr(),
                f.model.ni() + 1
            )
        ),
        spec!(
            with_indicators,
            Me,
            [Initialization],
            "fmi2GetEventIndicators",
            "ni: 0 values announced, this model has {ni}",
            |f| fmi2GetEventIndicators(f.c, null_mut(), 0)
        ),
        spec!(
            any,
            Me,
            [Instantiated, Event],
            "fmi2GetNominalsOfContinuousStates",
            "nx: {nx+1} values announced, this model has {nx}",
            |f| fmi2GetNominalsOfContinuousStates(
                f.c,
                vector(f.model.nx() + 1).as_mut_ptr(),
                f.model.nx() + 1
            )
        ),
        spec!(
            stateful,
            Me,
            [Instantiated],
            "fmi2GetNominalsOfContinuousStates",
            "nx: {nx-1} values announced, this model has {nx}",
            |f| fmi2GetNominalsOfContinuousStates(
                f.c,
                vector(f.model.nx()).as_mut_ptr(),
                f.model.nx() - 1
            )
        ),
    ]
}

/// Continuous states, one of them bad: not finite, or beyond its declared limits (all of
/// them, for every state of every model).
pub fn state_value_cases() -> Vec<crate::Case<Fmu>> {
    let mut cases = Vec::new();
    for model in models_of(Version::Fmi2) {
        for (i, v) in model.states().into_iter().enumerate() {
            let mut bad = vec![
                (
                    f64::NAN,
                    format!("state {i} ({}) must be finite, got NaN", v.name),
                ),
                (
                    f64::INFINITY,
                    format!("state {i} ({}) must be finite, got inf", v.name),
                ),
                (
                    f64::NEG_INFINITY,
                    format!("state {i} ({}) must be finite, got -inf", v.name),
                ),
            ];
            for (value, phrase) in crate::common::variables::bad_values(v, Version::Fmi2) {
                if value.is_finite() {
                    bad.push((value, format!("state {i}: {phrase}")));
                }
            }
            for (value, phrase) in bad {
                let here = (model, Interface::Me, Continuous);
                cases.push(crate::Case::at(
                    here,
                    "fmi2SetContinuousStates",
                    phrase,
                    move |f: &Fmu| {
                        let mut x = legal_states(f);
                        x[i] = value;
                        // SAFETY: an array of the announced length.
                        unsafe { fmi2SetContinuousStates(f.c, x.as_ptr(), x.len()) }
                    },
                ));
            }
        }
    }
    cases
}

fn time_and_step_specs() -> Vec<Spec<Fmu>> {
    vec![
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi2SetupExperiment",
            "startTime must be finite",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, f64::NAN, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi2SetupExperiment",
            "must be a number not before startTime",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 5.0, 1, 1.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi2SetupExperiment",
            "tolerance must be positive",
            |f| fmi2SetupExperiment(f.c, 1, -1.0, 0.0, 0, 0.0)
        ),
        spec!(
            any,
            Me,
            [Continuous, Event],
            "fmi2SetTime",
            "time must be finite, got NaN",
            |f| fmi2SetTime(f.c, f64::NAN)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2SetTime",
            "time must be finite, got inf",
            |f| fmi2SetTime(f.c, f64::INFINITY)
        ),
        spec!(
            any,
            Me,
            [Event],
            "fmi2SetTime",
            "time must be finite, got -inf",
            |f| fmi2SetTime(f.c, f64::NEG_INFINITY)
        ),
        spec!(
            any,
            Me,
            [Event, Continuous],
            "fmi2SetTime",
            "time -1 is before the start time 0",
            |f| fmi2SetTime(f.c, -1.0)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got -1",
            |f| fmi2DoStep(f.c, f.time(), -1.0, 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got 0",
            |f| fmi2DoStep(f.c, f.time(), 0.0, 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got NaN",
            |f| fmi2DoStep(f.c, f.time(), f64::NAN, 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got inf",
            |f| fmi2DoStep(f.c, f.time(), f64::INFINITY, 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "currentCommunicationPoint 0 does not match the instance time",
            |f| fmi2DoStep(f.c, 0.0, f.model.step(), 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "currentCommunicationPoint NaN does not match",
            |f| fmi2DoStep(f.c, f64::NAN, f.model.step(), 1)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DoStep",
            "after stopTime {stop}",
            |f| fmi2DoStep(f.c, f.time(), f.model.stop(), 1)
        ),
        // ---- the model's own refusals: an unstable fixed step (`common::known`)
        spec!(
            has_unstable_settings,
            Cs,
            [Initialization],
            "fmi2ExitInitializationMode",
            "{unstable}",
            |f| fmi2ExitInitializationMode(f.c)
        )
        .around(make_unstable, make_stable),
        spec!(
            has_unstable_tunable,
            Cs,
            [Step],
            "fmi2SetReal",
            "{unstable}",
            |f| {
                let (name, value) = known(f.model).unstable_while_running.unwrap();
                fmi2SetReal(f.c, &f.model.var_named(name).value_reference, 1, &value)
            }
        ),
    ]
}

fn fmu_state_specs() -> Vec<Spec<Fmu>> {
    const NOT_MINE: &str = "FMUstate 0x…was not created by this instance, or was already freed";
    const NOT_A_HANDLE: &str = "FMUstate 0x1000 was not made by this FMU: it belongs to another \
                                FMU, another copy of this library, or is not a handle at all";
    vec![
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2GetFMUstate",
            "FMUstate is NULL",
            |f| fmi2GetFMUstate(f.c, null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2SetFMUstate",
            "FMUstate is NULL",
            |f| fmi2SetFMUstate(f.c, null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Terminated],
            "fmi2FreeFMUstate",
            "FMUstate is NULL",
            |f| fmi2FreeFMUstate(f.c, null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Instantiated],
            "fmi2SerializedFMUstateSize",
            "FMUstate is NULL",
            |f| fmi2SerializedFMUstateSize(f.c, null_mut(), &mut 0)
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2SerializedFMUstateSize",
            "size is NULL",
            |f| fmi2SerializedFMUstateSize(f.c, state_of(f), null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2SerializeFMUstate",
            "serializedState is NULL",
            |f| fmi2SerializeFMUstate(f.c, state_of(f), null_mut(), 4096)
        ),
        spec!(
            any,
            Any,
            [Step, Terminated],
            "fmi2DeSerializeFMUstate",
            "serializedState is NULL",
            |f| fmi2DeSerializeFMUstate(f.c, null(), 100, &mut null_mut())
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2DeSerializeFMUstate",
            "FMUstate is NULL",
            |f| {
                let blob = f.serialized_state();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), null_mut())
            }
        ),
        // ---- handles of no state of this instance: not a handle of this library at all (a
        // small number), a handle of another kind (an instance), a live state of another
        // instance (of either interface)
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2SetFMUstate",
            NOT_A_HANDLE,
            |f| fmi2SetFMUstate(f.c, 0x1000 as fmi2FMUstate)
        ),
        spec!(
            any,
            Any,
            [Continuous, Initialization],
            "fmi2SetFMUstate",
            "FMUstate 0x…is an FMI 2.0 instance, not an FMU state",
            |f| fmi2SetFMUstate(f.c, f.c as fmi2FMUstate)
        ),
        spec!(
            any,
            Any,
            [Step, Terminated],
            "fmi2SerializedFMUstateSize",
            "FMUstate 0x…is an FMI 3.0 instance, not an FMU state",
            |f| {
                let other = crate::common::fmi3::Fmu3::new(f.model, CS);
                fmi2SerializedFMUstateSize(f.c, other.c as fmi2FMUstate, &mut 0)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Continuous, Instantiated],
            "fmi2SetFMUstate",
            NOT_MINE,
            |f| {
                let other = Fmu::prepared(f.model, f.interface, Initialization);
                fmi2SetFMUstate(f.c, state_of(&other))
            }
        ),
        spec!(any, Me, [Continuous], "fmi2SetFMUstate", NOT_MINE, |f| {
            fmi2SetFMUstate(f.c, state_of(&Fmu::prepared(f.model, CS, Step)))
        }),
        // fmi2GetFMUstate updates the state the master's variable holds, which must be one of
        // this instance's live states (NULL asks for a new one).
        spec!(
            any,
            Any,
            [Step, Event, Instantiated],
            "fmi2GetFMUstate",
            NOT_MINE,
            |f| {
                let other = Fmu::prepared(f.model, f.interface, Initialization);
                let mut state = state_of(&other);
                fmi2GetFMUstate(f.c, &mut state)
            }
        ),
        spec!(
            any,
            Any,
            [Continuous, Terminated],
            "fmi2GetFMUstate",
            NOT_A_HANDLE,
            |f| fmi2GetFMUstate(f.c, &mut (0x1000 as fmi2FMUstate))
        ),
        spec!(
            any,
            Any,
            [Step, Initialization],
            "fmi2GetFMUstate",
            NOT_MINE,
            |f| {
                let mut state = state_of(f);
                let mut copy = state;
                assert_eq!(fmi2FreeFMUstate(f.c, &mut state), 0);
                fmi2GetFMUstate(f.c, &mut copy)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2SetFMUstate",
            "already freed",
            |f| {
                let mut state = state_of(f);
                let handle = state;
                assert_eq!(fmi2FreeFMUstate(f.c, &mut state), 0);
                fmi2SetFMUstate(f.c, handle)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2FreeFMUstate",
            "already freed",
            |f| {
                let mut state = state_of(f);
                let mut copy = state;
                assert_eq!(fmi2FreeFMUstate(f.c, &mut state), 0);
                fmi2FreeFMUstate(f.c, &mut copy)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Terminated],
            "fmi2SerializeFMUstate",
            "smaller than the serialized state",
            |f| {
                let mut buffer = [0 as c_char; 32];
                fmi2SerializeFMUstate(f.c, state_of(f), buffer.as_mut_ptr(), buffer.len())
            }
        ),
        // ---- damaged and foreign blobs
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2DeSerializeFMUstate",
            "truncated",
            |f| {
                let blob = f.serialized_state();
                deserialize(f, &blob, blob.len() - 9)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2DeSerializeFMUstate",
            "checksum mismatch",
            |f| {
                let mut blob = bytes(&f.serialized_state());
                let at = blob.len() - 20;
                blob[at] ^= 0x10;
                deserialize_bytes(f, &blob)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Instantiated],
            "fmi2DeSerializeFMUstate",
            "format version 7",
            |f| {
                let mut blob = bytes(&f.serialized_state());
                blob[crate::common::blob::VERSION_AT] = 7;
                reseal(&mut blob);
                deserialize_bytes(f, &blob)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Event],
            "fmi2DeSerializeFMUstate",
            "belongs to another model",
            |f| {
                let mut blob = bytes(&f.serialized_state());
                blob[crate::common::blob::TOKEN_AT + 1] ^= 0x04; // a character of the GUID
                reseal(&mut blob);
                deserialize_bytes(f, &blob)
            }
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi2DeSerializeFMUstate",
            "belongs to another model",
            |f| {
                let blob =
                    Fmu::prepared(f.model.other(), f.interface, Initialization).serialized_state();
                deserialize(f, &blob, blob.len())
            }
        ),
        spec!(
            any,
            Any,
            [Step, Instantiated, Event],
            "fmi2DeSerializeFMUstate",
            "the serialized state is of the other interface",
            |f| {
                let blob = other_interface_blob(f);
                deserialize(f, &blob, blob.len())
            }
        ),
        spec!(
            any,
            Any,
            [Step, Terminated],
            "fmi2DeSerializeFMUstate",
            "too short",
            |f| deserialize(f, &[0 as c_char; 4], 0)
        ),
        spec!(
            any,
            Any,
            [Step, Initialization],
            "fmi2DeSerializeFMUstate",
            "bad magic",
            |f| {
                let blob = CString::new("this is not a state of this FMU at all").unwrap();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.as_bytes().len(), &mut null_mut())
            }
        ),
        spec!(
            any,
            Me,
            [Event],
            "fmi2DeSerializeFMUstate",
            "is in StepComplete but has Model Exchange states running",
            |f| deserialize_bytes(f, &with_state_code(bytes(&f.serialized_state()), 4))
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi2DeSerializeFMUstate",
            "is in Instantiated but has Model Exchange states running",
            |f| deserialize_bytes(f, &with_state_code(bytes(&f.serialized_state()), 0))
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi2DeSerializeFMUstate",
            "the serialized state is in EventMode",
            |f| deserialize_bytes(f, &with_state_code(bytes(&f.serialized_state()), 2))
        ),
    ]
}

// ---- the tests -------------------------------------------------------------------------------------

#[test]
fn every_fmi2_misuse_is_refused_and_changes_nothing() {
    let entries = entries();
    let mut cases = crate::state_cases(&entries);
    cases.extend(crate::value_cases());
    cases.extend(state_value_cases());
    cases.extend(expand(Version::Fmi2, specs()));
    crate::assert_complete(&cases, &entries, &["fmi2Reset"]);
    crate::run_all("misuse FMI 2.0", &cases);
}

#[test]
fn every_allowed_fmi2_call_succeeds() {
    let (failures, count) = crate::allowed_calls(&entries());
    crate::common::report("misuse FMI 2.0", "allowed calls that succeed", count);
    assert!(
        failures.is_empty(),
        "{} of {count} allowed calls failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn instantiate_refuses_null_arguments() {
    for model in models_of(Version::Fmi2) {
        let guid = CString::new(model.guid()).unwrap();
        let fmu = Fmu::of(model, CS);
        let callbacks: *const fmi2CallbackFunctions = fmu.callbacks();
        // SAFETY: NULL name / GUID / callbacks are what is tested; the rest is valid.
        unsafe {
            assert!(fmi2Instantiate(null(), 1, guid.as_ptr(), null(), callbacks, 0, 0).is_null());
            assert!(fmi2Instantiate(c"n".as_ptr(), 1, null(), null(), callbacks, 0, 0).is_null());
            assert!(
                fmi2Instantiate(c"n".as_ptr(), 1, guid.as_ptr(), null(), null(), 0, 0).is_null()
            );
        }
        let log = fmu.log.lock().unwrap();
        for message in [
            "fmi2Instantiate: instanceName is NULL",
            "fmi2Instantiate: fmuGUID is NULL",
        ] {
            assert!(
                log.iter().any(|(_, _, m)| m == message),
                "{model:?}: {log:?}"
            );
        }
    }
}

/// fmi2Reset in every state gives what a fresh instance reads; freeing NULL is harmless.
#[test]
fn reset_works_in_every_state_and_free_null_is_harmless() {
    for (model, interface, state) in crate::common::reference::instances(Version::Fmi2) {
        let fmu = Fmu::prepared(model, interface, state);
        assert_eq!(fmi2Reset(fmu.c), 0, "{model:?} {interface:?} {state:?}");
        let fresh = Fmu::of(model, interface);
        assert_eq!(
            fmu.observe(Instantiated),
            fresh.observe(Instantiated),
            "{model:?} {interface:?} {state:?}"
        );
    }
    fmi2FreeInstance(null_mut());
}

/// The state table forbids fmi2SetXXX in Terminated, also with an empty list.
#[test]
fn set_calls_with_an_empty_list_are_refused_after_terminate() {
    for (model, interface, state) in crate::common::reference::instances(Version::Fmi2) {
        if state != Terminated {
            continue;
        }
        let fmu = Fmu::prepared(model, interface, state);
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
            "{model:?} {interface:?}: fmi2SetReal/Integer/Boolean/String with nvr = 0"
        );
    }
}

/// A model without continuous states (or event indicators): the vector functions with n = 0
/// and NULL pointers succeed in every state that allows them, and the event loop runs.
#[test]
fn vectors_of_length_zero_with_null_pointers_are_fine() {
    type Get = unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status;
    type Length = fn(Model) -> usize;
    let vectors: [(&str, Get, Length); 4] = [
        (
            "fmi2GetContinuousStates",
            fmi2GetContinuousStates,
            Model::nx,
        ),
        ("fmi2GetDerivatives", fmi2GetDerivatives, Model::nx),
        (
            "fmi2GetNominalsOfContinuousStates",
            fmi2GetNominalsOfContinuousStates,
            Model::nx,
        ),
        ("fmi2GetEventIndicators", fmi2GetEventIndicators, Model::ni),
    ];
    let mut checked = 0;
    for (model, interface, state) in crate::common::reference::instances(Version::Fmi2) {
        if !interface.is_me() {
            continue;
        }
        let fmu = Fmu::prepared(model, interface, state);
        for (function, get, n) in vectors {
            if n(model) == 0 && fmi2_rule(function).states.contains(&state) {
                checked += 1;
                // SAFETY: no values announced.
                assert_eq!(
                    unsafe { get(fmu.c, null_mut(), 0) },
                    0,
                    "{model:?} {state:?} {function}"
                );
            }
        }
        if model.nx() == 0 && state == Continuous {
            // SAFETY: no values announced.
            assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, null(), 0) }, 0);
            assert_eq!(fmu.completed_integrator_step(), (0, 0), "{model:?}");
            assert_eq!(fmi2EnterEventMode(fmu.c), 0);
            let (status, info) = fmu.new_discrete_states();
            assert_eq!((status, info.newDiscreteStatesNeeded), (0, 0), "{model:?}");
            assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), 0);
        }
        let log = fmu.log.lock().unwrap();
        assert!(
            log.iter().all(|(s, _, _)| *s < 3),
            "{model:?} {state:?}: {log:?}"
        );
    }
    assert!(checked > 0, "no model without states or indicators");
}

/// After an accepted call, no Fatal, every Real output finite, and the instance's own FMU state
/// serializes and deserializes.
fn assert_sound(fmu: &Fmu, what: &str) {
    let log = fmu.log.lock().unwrap().clone();
    assert!(
        log.iter().all(|(s, _, _)| *s != 4),
        "{what}: fmi2Fatal: {log:?}"
    );
    assert!(
        fmu.continuous_states().iter().all(|v| v.is_finite()),
        "{what}"
    );
    for vr in fmu.model.refs(Version::Fmi2, VarType::Real) {
        let value = fmu.real(vr);
        assert!(
            value.is_finite(),
            "{what}: value reference {vr} reads {value}"
        );
    }
    let blob = fmu.serialized_state();
    let (status, _) = fmu.deserialize(&bytes(&blob));
    assert_eq!(
        status,
        0,
        "{what}: its own FMU state is refused: {}",
        fmu.last_error_any()
    );
}

/// Found by these tests: fmi2SetTime accepted any finite time, and a state saved after
/// t > stopTime could not be deserialized. Now times before the start time (where the model has
/// no solution) are refused; times past the stop time are accepted, because integrators such as
/// fmpy's CVode evaluate the right-hand side beyond the end and interpolate back, and every
/// accepted time's state restores.
#[test]
fn fmi2_set_time_refuses_times_before_the_start_and_every_accepted_time_restores() {
    for model in models_of(Version::Fmi2) {
        let fmu = Fmu::prepared(model, Interface::Me, Continuous);
        assert_eq!(fmi2SetTime(fmu.c, -1.0), 3);
        let message = fmu.last_error_any();
        assert!(
            message.starts_with("fmi2SetTime: ") && message.contains("before the start time"),
            "{message}"
        );
        assert_sound(&fmu, "after refusing t = -1");
        let stop = model.stop();
        for t in [stop, stop + 1e-12 * stop, 1.5 * stop, 0.0, -1e-12] {
            let fmu = Fmu::prepared(model, Interface::Me, Continuous);
            assert_eq!(fmi2SetTime(fmu.c, t), 0, "{model:?} t = {t}");
            assert_sound(&fmu, &format!("{model:?} t = {t}"));
        }
    }
}

/// The time event of Motor is where its ramp ends (start time + rampTime), until it has passed.
#[test]
fn motor_announces_the_end_of_its_ramp() {
    let motor = Model::named("Motor");
    let fmu = Fmu::prepared(motor, Interface::Me, Event);
    let ramp = fmu.real(motor.var_named("rampTime").value_reference);
    assert!(ramp > fmu.model.step(), "prepared before the ramp ends");
    let (status, info) = fmu.new_discrete_states();
    assert_eq!(status, 0);
    assert_eq!((info.nextEventTimeDefined, info.nextEventTime), (1, ramp));
    assert_eq!(fmi2SetTime(fmu.c, ramp), 0);
    let (status, info) = fmu.new_discrete_states();
    assert_eq!((status, info.nextEventTimeDefined), (0, 0));
}

/// Found by these tests: fmi2SetContinuousStates checked only that the states are finite, so
/// GearPair's x = f64::MAX (declared max 1e6) made `a` -inf. Now the declared limits of every
/// state hold (each refusal is in the matrix), and the instance stays sound.
#[test]
fn continuous_states_beyond_their_declared_limits_are_refused() {
    for model in models_of(Version::Fmi2).filter(|&m| stateful(m)) {
        let fmu = Fmu::prepared(model, Interface::Me, Continuous);
        let before = fmu.continuous_states();
        for (i, v) in model.states().into_iter().enumerate() {
            for value in [
                v.max.map(|max| 2.0 * max + 1.0),
                v.min.map(|min| min - min.abs() - 1.0),
            ]
            .into_iter()
            .flatten()
            {
                let mut x = before.clone();
                x[i] = value;
                // SAFETY: an array of the announced length.
                assert_eq!(
                    unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), x.len()) },
                    3,
                    "{model:?} {}",
                    v.name
                );
                let message = fmu.last_error_any();
                assert!(
                    message.starts_with("fmi2SetContinuousStates: ")
                        && message.contains(&format!("{} =", v.name)),
                    "{message}"
                );
                assert_eq!(fmu.continuous_states(), before);
            }
        }
        assert_sound(&fmu, &format!("{model:?} after the refusals"));
    }
}
