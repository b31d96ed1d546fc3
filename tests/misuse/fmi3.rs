//! The FMI 3.0 matrix: the instance, the function table with legal arguments, the hand-written
//! argument cases, and the regression tests of deviations these cases found (each a cell of the
//! matrix too, run on its own with its message checked).

use crate::common::blob::with_state_code;
use crate::common::fmi3::{record, Fmu3, ERROR, OK};
use crate::common::known::{has_unstable_settings, has_unstable_tunable, known};
use crate::common::reference::{interfaces, Interface, State, CS};
use crate::common::variables::{legal, models, Kind, Model, Version};
use crate::common::{Fmu, Log};
use crate::instances;
use crate::{any, expand, make_stable, make_unstable, stateful, with_indicators};
use crate::{Case, Entry, Instance, Kinds, Spec};
use gearpair::core::variables::{VarType, Variable};
use gearpair::ffi::fmi3::*;
use std::ffi::{c_int, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use State::*;

impl Instance for Fmu3 {
    const VERSION: Version = Version::Fmi3;

    fn prepared(model: Model, interface: Interface, state: State) -> Fmu3 {
        Fmu3::prepared(model, interface, state)
    }

    fn model(&self) -> Model {
        self.model
    }

    fn handle(&self) -> *mut c_void {
        self.c
    }

    fn observe(&self, state: State) -> Vec<u64> {
        Fmu3::observe(self, state)
    }

    fn still_usable(&self, state: State) -> Result<(), String> {
        Fmu3::still_usable(self, state)
    }

    fn messages(&self) -> Vec<(i32, String, String)> {
        Fmu3::messages(self)
    }

    fn set(&self, vr: u32, ty: VarType, value: f64) -> (&'static str, i32) {
        // SAFETY: see the file comment of main.rs.
        unsafe {
            match ty {
                VarType::Real => ("fmi3SetFloat64", fmi3SetFloat64(self.c, &vr, 1, &value, 1)),
                VarType::Integer => (
                    "fmi3SetInt32",
                    fmi3SetInt32(self.c, &vr, 1, &(value as i32), 1),
                ),
                VarType::Boolean => (
                    "fmi3SetBoolean",
                    fmi3SetBoolean(self.c, &vr, 1, &(value as u8), 1),
                ),
                VarType::UInt64 => (
                    "fmi3SetUInt64",
                    fmi3SetUInt64(self.c, &vr, 1, &(value as u64), 1),
                ),
            }
        }
    }

    fn get(&self, vr: u32, ty: VarType) -> (&'static str, i32) {
        // SAFETY: see the file comment of main.rs.
        unsafe {
            match ty {
                VarType::Real => (
                    "fmi3GetFloat64",
                    fmi3GetFloat64(self.c, &vr, 1, &mut 0.0, 1),
                ),
                VarType::Integer => ("fmi3GetInt32", fmi3GetInt32(self.c, &vr, 1, &mut 0, 1)),
                VarType::Boolean => ("fmi3GetBoolean", fmi3GetBoolean(self.c, &vr, 1, &mut 0, 1)),
                VarType::UInt64 => ("fmi3GetUInt64", fmi3GetUInt64(self.c, &vr, 1, &mut 0, 1)),
            }
        }
    }
}

fn input(f: &Fmu3) -> u32 {
    f.model.input().value_reference
}

fn calculated(f: &Fmu3) -> u32 {
    f.model.calculated().value_reference
}

/// The first scalar value reference of this type, if the model has one.
fn first(f: &Fmu3, ty: VarType) -> Vec<u32> {
    f.model
        .refs(Version::Fmi3, ty)
        .into_iter()
        .take(1)
        .collect()
}

/// Continuous states the importer may set: near those of the instance (where they can be read).
fn legal_states(f: &Fmu3) -> Vec<f64> {
    let mut x = vec![0.0; f.model.nx()];
    // SAFETY: an array of the announced length; refused (x kept) where they cannot be read.
    unsafe { fmi3GetContinuousStates(f.c, x.as_mut_ptr(), x.len()) };
    crate::common::fmi2::moved(&x)
}

/// A buffer for n values (never empty, so that its pointer is not NULL).
fn buffer(n: usize) -> Vec<f64> {
    vec![0.0; n.max(1)]
}

fn do_step(f: &Fmu3, t: f64, h: f64) -> fmi3Status {
    f.step(t, h).status
}

macro_rules! entry {
    ($name:ident, |$c:ident, $f:ident| $call:expr) => {
        Entry {
            name: stringify!($name),
            // SAFETY: see the file comment of main.rs.
            #[allow(unused_unsafe, unused_variables)]
            call: |$c: fmi3Instance, $f: &Fmu3| unsafe { $call },
        }
    };
}

/// A getter of a type no variable has, with no value references (fine in every state).
macro_rules! empty_get {
    ($name:ident, $ty:ty, $init:expr) => {
        entry!($name, |c, f| {
            let mut out: [$ty; 1] = [$init];
            $name(c, null(), 0, out.as_mut_ptr(), 0)
        })
    };
}

/// A setter of a type no variable has, with no value references.
macro_rules! empty_set {
    ($name:ident, $ty:ty, $init:expr) => {
        entry!($name, |c, f| {
            let values: [$ty; 1] = [$init];
            $name(c, null(), 0, values.as_ptr(), 0)
        })
    };
}

/// Every FMI 3.0 function that takes an instance (all but the three instantiation functions,
/// fmi3FreeInstance and fmi3GetVersion: 70 of the 75), with legal arguments.
pub fn entries() -> Vec<Entry<Fmu3>> {
    vec![
        entry!(fmi3SetDebugLogging, |c, f| fmi3SetDebugLogging(
            c,
            1,
            0,
            null()
        )),
        entry!(fmi3EnterInitializationMode, |c, f| {
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, f.model.stop())
        }),
        entry!(fmi3ExitInitializationMode, |c, f| {
            fmi3ExitInitializationMode(c)
        }),
        entry!(fmi3EnterEventMode, |c, f| fmi3EnterEventMode(c)),
        entry!(fmi3Terminate, |c, f| fmi3Terminate(c)),
        entry!(fmi3Reset, |c, f| fmi3Reset(c)),
        entry!(fmi3EnterConfigurationMode, |c, f| {
            fmi3EnterConfigurationMode(c)
        }),
        entry!(fmi3ExitConfigurationMode, |c, f| fmi3ExitConfigurationMode(
            c
        )),
        entry!(fmi3GetFloat64, |c, f| fmi3GetFloat64(
            c,
            &input(f),
            1,
            &mut 0.0,
            1
        )),
        entry!(fmi3GetInt32, |c, f| {
            let refs = first(f, VarType::Integer);
            fmi3GetInt32(
                c,
                refs.as_ptr(),
                refs.len(),
                [0; 1].as_mut_ptr(),
                refs.len(),
            )
        }),
        entry!(fmi3GetBoolean, |c, f| {
            let refs = first(f, VarType::Boolean);
            fmi3GetBoolean(
                c,
                refs.as_ptr(),
                refs.len(),
                [0; 1].as_mut_ptr(),
                refs.len(),
            )
        }),
        entry!(fmi3GetUInt64, |c, f| {
            let refs = first(f, VarType::UInt64);
            fmi3GetUInt64(
                c,
                refs.as_ptr(),
                refs.len(),
                [0; 1].as_mut_ptr(),
                refs.len(),
            )
        }),
        empty_get!(fmi3GetFloat32, f32, 0.0),
        empty_get!(fmi3GetInt8, i8, 0),
        empty_get!(fmi3GetUInt8, u8, 0),
        empty_get!(fmi3GetInt16, i16, 0),
        empty_get!(fmi3GetUInt16, u16, 0),
        empty_get!(fmi3GetUInt32, u32, 0),
        empty_get!(fmi3GetInt64, i64, 0),
        empty_get!(fmi3GetString, fmi3String, null()),
        entry!(fmi3GetBinary, |c, f| fmi3GetBinary(
            c,
            null(),
            0,
            [0usize; 1].as_mut_ptr(),
            [null(); 1].as_mut_ptr(),
            0
        )),
        entry!(fmi3SetFloat64, |c, f| {
            let v = f.model.input();
            fmi3SetFloat64(c, &v.value_reference, 1, &v.start_value(), 1)
        }),
        empty_set!(fmi3SetInt32, i32, 0),
        empty_set!(fmi3SetBoolean, u8, 0),
        empty_set!(fmi3SetUInt64, u64, 0),
        empty_set!(fmi3SetFloat32, f32, 0.0),
        empty_set!(fmi3SetInt8, i8, 0),
        empty_set!(fmi3SetUInt8, u8, 0),
        empty_set!(fmi3SetInt16, i16, 0),
        empty_set!(fmi3SetUInt16, u16, 0),
        empty_set!(fmi3SetUInt32, u32, 0),
        empty_set!(fmi3SetInt64, i64, 0),
        empty_set!(fmi3SetString, fmi3String, c"".as_ptr()),
        entry!(fmi3SetBinary, |c, f| fmi3SetBinary(
            c,
            null(),
            0,
            [0usize; 1].as_ptr(),
            [null(); 1].as_ptr(),
            0
        )),
        entry!(fmi3GetClock, |c, f| fmi3GetClock(
            c,
            &1,
            1,
            [0u8; 1].as_mut_ptr()
        )),
        entry!(fmi3SetClock, |c, f| fmi3SetClock(c, &1, 1, &1)),
        entry!(fmi3GetNumberOfVariableDependencies, |c, f| {
            fmi3GetNumberOfVariableDependencies(c, calculated(f), &mut 0)
        }),
        entry!(fmi3GetVariableDependencies, |c, f| {
            let (mut element, mut independent, mut index, mut kind) =
                ([0usize; 4], [0u32; 4], [0usize; 4], [0 as c_int; 4]);
            fmi3GetVariableDependencies(
                c,
                calculated(f),
                element.as_mut_ptr(),
                independent.as_mut_ptr(),
                index.as_mut_ptr(),
                kind.as_mut_ptr(),
                4,
            )
        }),
        entry!(fmi3GetDirectionalDerivative, |c, f| {
            fmi3GetDirectionalDerivative(c, &calculated(f), 1, &input(f), 1, &1.0, 1, &mut 0.0, 1)
        }),
        entry!(fmi3GetAdjointDerivative, |c, f| {
            fmi3GetAdjointDerivative(c, &calculated(f), 1, &input(f), 1, &1.0, 1, &mut 0.0, 1)
        }),
        entry!(fmi3GetIntervalDecimal, |c, f| fmi3GetIntervalDecimal(
            c, &1, 1, &mut 0.0, &mut 0
        )),
        entry!(fmi3GetIntervalFraction, |c, f| fmi3GetIntervalFraction(
            c, &1, 1, &mut 0, &mut 0, &mut 0
        )),
        entry!(fmi3GetShiftDecimal, |c, f| fmi3GetShiftDecimal(
            c, &1, 1, &mut 0.0
        )),
        entry!(fmi3GetShiftFraction, |c, f| fmi3GetShiftFraction(
            c, &1, 1, &mut 0, &mut 0
        )),
        entry!(fmi3SetIntervalDecimal, |c, f| fmi3SetIntervalDecimal(
            c, &1, 1, &0.1
        )),
        entry!(fmi3SetIntervalFraction, |c, f| fmi3SetIntervalFraction(
            c, &1, 1, &1, &10
        )),
        entry!(fmi3SetShiftDecimal, |c, f| fmi3SetShiftDecimal(
            c, &1, 1, &0.1
        )),
        entry!(fmi3SetShiftFraction, |c, f| fmi3SetShiftFraction(
            c, &1, 1, &1, &10
        )),
        entry!(fmi3GetFMUState, |c, f| fmi3GetFMUState(c, &mut null_mut())),
        entry!(fmi3SetFMUState, |c, f| fmi3SetFMUState(c, f.state())),
        entry!(fmi3FreeFMUState, |c, f| fmi3FreeFMUState(c, &mut f.state())),
        entry!(fmi3SerializedFMUStateSize, |c, f| {
            fmi3SerializedFMUStateSize(c, f.state(), &mut 0)
        }),
        entry!(fmi3SerializeFMUState, |c, f| {
            let mut buffer = vec![0u8; 1 << 16];
            fmi3SerializeFMUState(c, f.state(), buffer.as_mut_ptr(), buffer.len())
        }),
        entry!(fmi3DeserializeFMUState, |c, f| {
            let blob = f.serialized();
            fmi3DeserializeFMUState(c, blob.as_ptr(), blob.len(), &mut null_mut())
        }),
        entry!(fmi3EvaluateDiscreteStates, |c, f| {
            fmi3EvaluateDiscreteStates(c)
        }),
        entry!(fmi3UpdateDiscreteStates, |c, f| {
            let (mut a, mut b, mut d, mut e, mut g, mut t) = (0, 0, 0, 0, 0, 0.0);
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut g, &mut t)
        }),
        entry!(fmi3EnterContinuousTimeMode, |c, f| {
            fmi3EnterContinuousTimeMode(c)
        }),
        entry!(fmi3CompletedIntegratorStep, |c, f| {
            fmi3CompletedIntegratorStep(c, 1, &mut 0, &mut 0)
        }),
        entry!(fmi3SetTime, |c, f| fmi3SetTime(
            c,
            f.time() + f.model.step() / 4.0
        )),
        entry!(fmi3SetContinuousStates, |c, f| {
            let x = legal_states(f);
            fmi3SetContinuousStates(c, x.as_ptr(), x.len())
        }),
        entry!(fmi3GetNumberOfEventIndicators, |c, f| {
            fmi3GetNumberOfEventIndicators(c, &mut 0)
        }),
        entry!(fmi3GetNumberOfContinuousStates, |c, f| {
            fmi3GetNumberOfContinuousStates(c, &mut 0)
        }),
        entry!(fmi3EnterStepMode, |c, f| fmi3EnterStepMode(c)),
        entry!(fmi3GetOutputDerivatives, |c, f| fmi3GetOutputDerivatives(
            c,
            &calculated(f),
            1,
            &1,
            &mut 0.0,
            1
        )),
        entry!(fmi3DoStep, |c, f| {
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
        entry!(fmi3ActivateModelPartition, |c, f| {
            fmi3ActivateModelPartition(c, 1, f.time())
        }),
        entry!(fmi3GetContinuousStateDerivatives, |c, f| {
            fmi3GetContinuousStateDerivatives(c, buffer(f.model.nx()).as_mut_ptr(), f.model.nx())
        }),
        entry!(fmi3GetEventIndicators, |c, f| fmi3GetEventIndicators(
            c,
            buffer(f.model.ni()).as_mut_ptr(),
            f.model.ni()
        )),
        entry!(fmi3GetContinuousStates, |c, f| fmi3GetContinuousStates(
            c,
            buffer(f.model.nx()).as_mut_ptr(),
            f.model.nx()
        )),
        entry!(fmi3GetNominalsOfContinuousStates, |c, f| {
            fmi3GetNominalsOfContinuousStates(c, buffer(f.model.nx()).as_mut_ptr(), f.model.nx())
        }),
    ]
}

/// The models with Integer, Boolean, UInt64 scalars; with arrays.
fn with(ty: VarType) -> impl Fn(Model) -> bool {
    move |m| !m.refs(Version::Fmi3, ty).is_empty()
}
fn with_integers(m: Model) -> bool {
    with(VarType::Integer)(m)
}
fn with_booleans(m: Model) -> bool {
    with(VarType::Boolean)(m)
}
fn with_structural(m: Model) -> bool {
    m.has_structural_parameters()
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
            // values, wrong states, foreign handles.
            #[allow(unused_unsafe)]
            call: |$f: &Fmu3| unsafe { $call },
        }
    };
}

pub fn specs() -> Vec<Spec<Fmu3>> {
    let mut specs = value_specs();
    specs.extend(vector_specs());
    specs.extend(step_and_time_specs());
    specs.extend(fmu_state_specs());
    specs
}

/// NULL pointers and counts of values; values beyond the generated ones; the types no
/// variable has.
fn value_specs() -> Vec<Spec<Fmu3>> {
    vec![
        spec!(
            any,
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
            any,
            Any,
            [Initialization, Continuous, Step],
            "fmi3GetFloat64",
            "values is NULL but 1 elements were announced",
            |f| fmi3GetFloat64(f.c, &input(f), 1, null_mut(), 1)
        ),
        spec!(
            any,
            Any,
            [Event, Step, Terminated],
            "fmi3GetFloat64",
            "nValues = 2, but these value references hold 1 values",
            |f| fmi3GetFloat64(f.c, &input(f), 1, buffer(2).as_mut_ptr(), 2)
        ),
        spec!(
            any,
            Any,
            [Instantiated, Continuous, Step],
            "fmi3GetFloat64",
            "nValues = 0, but these value references hold 1 values",
            |f| fmi3GetFloat64(f.c, &input(f), 1, null_mut(), 0)
        ),
        spec!(
            any,
            Any,
            [Instantiated, Event, Step],
            "fmi3SetFloat64",
            "nValues = 2 for 1 scalar variables",
            |f| fmi3SetFloat64(f.c, &input(f), 1, [0.5, 0.5].as_ptr(), 2)
        ),
        spec!(
            any,
            Any,
            [Initialization, Continuous],
            "fmi3SetFloat64",
            "values is NULL but 1 elements were announced",
            |f| fmi3SetFloat64(f.c, &input(f), 1, null(), 1)
        ),
        spec!(
            any,
            Any,
            [Continuous, Step],
            "fmi3SetFloat64",
            "valueReferences is NULL but 2 elements were announced",
            |f| fmi3SetFloat64(f.c, null(), 2, [0.5, 0.5].as_ptr(), 2)
        ),
        spec!(
            with_integers,
            Any,
            [Instantiated, Initialization],
            "fmi3SetInt32",
            "nValues = 0 for 1 scalar variables",
            |f| fmi3SetInt32(f.c, first(f, VarType::Integer).as_ptr(), 1, null(), 0)
        ),
        spec!(
            with_integers,
            Any,
            [Initialization, Terminated],
            "fmi3GetInt32",
            "nValues = 3, but these value references hold 2 values",
            |f| {
                let refs = [first(f, VarType::Integer)[0]; 2];
                fmi3GetInt32(f.c, refs.as_ptr(), 2, [0; 3].as_mut_ptr(), 3)
            }
        ),
        spec!(
            with_booleans,
            Any,
            [Continuous, Step],
            "fmi3GetBoolean",
            "values is NULL but 1 elements were announced",
            |f| fmi3GetBoolean(f.c, first(f, VarType::Boolean).as_ptr(), 1, null_mut(), 1)
        ),
        spec!(
            with_structural,
            Any,
            [Instantiated, Configuration],
            "fmi3SetUInt64",
            "nValues = 2 for 1 scalar variables",
            |f| fmi3SetUInt64(
                f.c,
                first(f, VarType::UInt64).as_ptr(),
                1,
                [5, 5].as_ptr(),
                2
            )
        ),
        spec!(
            with_structural,
            Any,
            [Event, Step, Configuration],
            "fmi3GetUInt64",
            "nValues = 2, but these value references hold 1 values",
            |f| fmi3GetUInt64(
                f.c,
                first(f, VarType::UInt64).as_ptr(),
                1,
                [0u64; 2].as_mut_ptr(),
                2
            )
        ),
        spec!(
            with_structural,
            Any,
            [Instantiated, Configuration],
            "fmi3SetUInt64",
            "is beyond 2^53",
            |f| fmi3SetUInt64(f.c, first(f, VarType::UInt64).as_ptr(), 1, &(1 << 60), 1)
        ),
        spec!(
            with_structural,
            Any,
            [Configuration],
            "fmi3SetUInt64",
            "is beyond 2^53",
            |f| fmi3SetUInt64(f.c, first(f, VarType::UInt64).as_ptr(), 1, &u64::MAX, 1)
        ),
        spec!(
            with_booleans,
            Any,
            [Instantiated],
            "fmi3SetBoolean",
            "must be fmi3False (0) or fmi3True (1), got the byte 255",
            |f| {
                let refs = [first(f, VarType::Boolean)[0]; 2];
                fmi3SetBoolean(f.c, refs.as_ptr(), 2, [0, 255].as_ptr(), 2)
            }
        ),
        // ---- time (value reference 0) is the independent variable
        spec!(
            any,
            Any,
            [
                Instantiated,
                Configuration,
                Initialization,
                Event,
                Continuous,
                Step
            ],
            "fmi3SetFloat64",
            "cannot set time (value reference 0): it is the independent variable",
            |f| fmi3SetFloat64(f.c, &0, 1, &1.0, 1)
        ),
        spec!(
            any,
            Any,
            [Event, Continuous, Step],
            "fmi3SetFloat64",
            "cannot set time (value reference 0)",
            |f| fmi3SetFloat64(f.c, [input(f), 0].as_ptr(), 2, [0.5, 2.0].as_ptr(), 2)
        ),
        // ---- a list is refused as a whole
        spec!(
            |m| fixed_real(m).is_some() && crate::has_tunable(m),
            Any,
            [Event, Step],
            "fmi3SetFloat64",
            "cannot set",
            |f| {
                let (tunable, fixed) = (crate::tunable(f.model), fixed_real(f.model).unwrap());
                let refs = [tunable.value_reference, fixed.value_reference];
                fmi3SetFloat64(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [tunable.start_value(), legal(fixed)].as_ptr(),
                    2,
                )
            }
        ),
        spec!(
            crate::has_tunable,
            Me,
            [Continuous],
            "fmi3SetFloat64",
            "cannot set {tunable}: it is a Tunable parameter",
            |f| {
                let refs = [input(f), crate::tunable(f.model).value_reference];
                fmi3SetFloat64(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [0.5, crate::tunable(f.model).start_value()].as_ptr(),
                    2,
                )
            }
        ),
        spec!(
            |m| stateful(m) && crate::has_tunable(m),
            Me,
            [Continuous],
            "fmi3SetFloat64",
            "cannot set {tunable}",
            |f| {
                let (state, tunable) = (f.model.states()[0], crate::tunable(f.model));
                let refs = [state.value_reference, tunable.value_reference];
                fmi3SetFloat64(
                    f.c,
                    refs.as_ptr(),
                    2,
                    [legal_states(f)[0], tunable.start_value()].as_ptr(),
                    2,
                )
            }
        ),
        // A variable named twice, bad first: refused, though the second value is fine.
        spec!(
            any,
            Any,
            [Instantiated, Event, Continuous, Step],
            "fmi3SetFloat64",
            "{input} must be finite, got NaN",
            |f| fmi3SetFloat64(
                f.c,
                [input(f), input(f)].as_ptr(),
                2,
                [f64::NAN, 0.3].as_ptr(),
                2
            )
        ),
        // ---- unknown value references
        spec!(
            any,
            Any,
            [Instantiated, Continuous, Step, Terminated],
            "fmi3GetFloat64",
            "unknown value reference {unknown}",
            |f| fmi3GetFloat64(
                f.c,
                [input(f), crate::unknown(f.model)].as_ptr(),
                2,
                buffer(2).as_mut_ptr(),
                2
            )
        ),
        spec!(
            any,
            Any,
            [Initialization, Event, Step],
            "fmi3SetFloat64",
            "unknown value reference 4294967295",
            |f| fmi3SetFloat64(f.c, &u32::MAX, 1, &0.5, 1)
        ),
        spec!(
            any,
            Any,
            [Event, Continuous, Step],
            "fmi3GetInt32",
            "unknown value reference 0",
            |f| fmi3GetInt32(f.c, &0, 1, &mut 0, 1)
        ),
        // ---- the types no variable has (and clocks, binaries)
        spec!(
            any,
            Any,
            [Instantiated, Continuous, Terminated],
            "fmi3GetFloat32",
            "this model has no Float32 variables",
            |f| fmi3GetFloat32(f.c, &1, 1, &mut 0.0, 1)
        ),
        spec!(
            any,
            Any,
            [Event, Step],
            "fmi3SetFloat32",
            "this model has no Float32 variables",
            |f| fmi3SetFloat32(f.c, &1, 1, &0.5, 1)
        ),
        spec!(
            any,
            Any,
            [Initialization, Step],
            "fmi3GetInt8",
            "this model has no Int8 variables",
            |f| fmi3GetInt8(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3SetInt8",
            "this model has no Int8 variables",
            |f| fmi3SetInt8(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Event],
            "fmi3GetUInt8",
            "this model has no UInt8 variables",
            |f| fmi3GetUInt8(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Step, Initialization],
            "fmi3SetUInt8",
            "this model has no UInt8 variables",
            |f| fmi3SetUInt8(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Continuous, Step],
            "fmi3GetInt16",
            "this model has no Int16 variables",
            |f| fmi3GetInt16(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Event],
            "fmi3SetInt16",
            "this model has no Int16 variables",
            |f| fmi3SetInt16(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Terminated],
            "fmi3GetUInt16",
            "this model has no UInt16 variables",
            |f| fmi3GetUInt16(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Instantiated, Step],
            "fmi3SetUInt16",
            "this model has no UInt16 variables",
            |f| fmi3SetUInt16(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3GetUInt32",
            "this model has no UInt32 variables",
            |f| fmi3GetUInt32(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Initialization],
            "fmi3SetUInt32",
            "this model has no UInt32 variables",
            |f| fmi3SetUInt32(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Step, Continuous],
            "fmi3GetInt64",
            "this model has no Int64 variables",
            |f| fmi3GetInt64(f.c, &1, 1, &mut 0, 1)
        ),
        spec!(
            any,
            Any,
            [Event, Step],
            "fmi3SetInt64",
            "this model has no Int64 variables",
            |f| fmi3SetInt64(f.c, &1, 1, &1, 1)
        ),
        spec!(
            any,
            Any,
            [Event, Continuous],
            "fmi3GetString",
            "this model has no String variables",
            |f| fmi3GetString(f.c, &1, 1, &mut null(), 1)
        ),
        spec!(
            any,
            Any,
            [Instantiated, Step],
            "fmi3SetString",
            "this model has no String variables",
            |f| fmi3SetString(f.c, &1, 1, &c"text".as_ptr(), 1)
        ),
        spec!(
            any,
            Any,
            [Initialization, Continuous, Step],
            "fmi3GetBinary",
            "this model has no Binary variables",
            |f| fmi3GetBinary(f.c, &1, 1, &mut 0, &mut null(), 1)
        ),
        spec!(
            any,
            Any,
            [Instantiated, Event, Step],
            "fmi3SetBinary",
            "this model has no Binary variables",
            |f| fmi3SetBinary(f.c, &1, 1, &3, &[1u8, 2, 3].as_ptr(), 1)
        ),
        // ---- logging and initialization arguments
        spec!(
            any,
            Any,
            [Instantiated, Event, Step, Terminated],
            "fmi3SetDebugLogging",
            "categories is NULL but 1 elements were announced",
            |f| fmi3SetDebugLogging(f.c, 1, 1, null())
        ),
        spec!(
            any,
            Any,
            [Configuration, Continuous, Step],
            "fmi3SetDebugLogging",
            "loggingOn must be fmi3False or fmi3True, got the byte 2",
            |f| fmi3SetDebugLogging(f.c, 2, 0, null())
        ),
        spec!(
            any,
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
            any,
            Any,
            [Event, Continuous],
            "fmi3SetDebugLogging",
            "a category is NULL",
            |f| fmi3SetDebugLogging(f.c, 1, 1, [null()].as_ptr())
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "toleranceDefined must be fmi3False or fmi3True, got the byte 2",
            |f| fmi3EnterInitializationMode(f.c, 2, 1e-6, 0.0, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTimeDefined must be fmi3False or fmi3True, got the byte 255",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 255, 1.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "tolerance must be positive, got NaN",
            |f| fmi3EnterInitializationMode(f.c, 1, f64::NAN, 0.0, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "tolerance must be positive, got -0.001",
            |f| fmi3EnterInitializationMode(f.c, 1, -1e-3, 0.0, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "startTime must be finite, got NaN",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, f64::NAN, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "startTime must be finite, got -inf",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, f64::NEG_INFINITY, 0, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTime 0 must be a number not before startTime 1",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 1.0, 1, 0.0)
        ),
        spec!(
            any,
            Any,
            [Instantiated],
            "fmi3EnterInitializationMode",
            "stopTime NaN must be a number",
            |f| fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 1, f64::NAN)
        ),
    ]
}

/// The first fixed Real parameter, if the model has one.
fn fixed_real(model: Model) -> Option<&'static Variable> {
    model
        .of_kind(Version::Fmi3, Kind::FixedParameter)
        .into_iter()
        .find(|v| v.start.var_type() == VarType::Real)
}

/// The Model Exchange vectors: NULL pointers and wrong counts.
fn vector_specs() -> Vec<Spec<Fmu3>> {
    vec![
        spec!(
            any,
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
            stateful,
            Me,
            [Initialization, Terminated],
            "fmi3GetContinuousStates",
            "nContinuousStates: {nx-1} values announced, this model has {nx}",
            |f| fmi3GetContinuousStates(f.c, buffer(f.model.nx()).as_mut_ptr(), f.model.nx() - 1)
        ),
        spec!(
            stateful,
            Me,
            [Event],
            "fmi3GetContinuousStates",
            "continuousStates is NULL but {nx} elements were announced",
            |f| fmi3GetContinuousStates(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            any,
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
            stateful,
            Me,
            [Event, Continuous],
            "fmi3GetContinuousStateDerivatives",
            "derivatives is NULL but {nx} elements were announced",
            |f| fmi3GetContinuousStateDerivatives(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            any,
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
            with_indicators,
            Me,
            [Initialization, Continuous],
            "fmi3GetEventIndicators",
            "nEventIndicators: 0 values announced, this model has {ni}",
            |f| fmi3GetEventIndicators(f.c, null_mut(), 0)
        ),
        spec!(
            with_indicators,
            Me,
            [Continuous],
            "fmi3GetEventIndicators",
            "eventIndicators is NULL but {ni} elements were announced",
            |f| fmi3GetEventIndicators(f.c, null_mut(), f.model.ni())
        ),
        spec!(
            any,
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
            stateful,
            Me,
            [Event],
            "fmi3GetNominalsOfContinuousStates",
            "nominals is NULL but {nx} elements were announced",
            |f| fmi3GetNominalsOfContinuousStates(f.c, null_mut(), f.model.nx())
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: {nx+1} values announced, this model has {nx}",
            |f| {
                let mut x = legal_states(f);
                x.push(0.0);
                fmi3SetContinuousStates(f.c, x.as_ptr(), x.len())
            }
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: {nx-1} values announced, this model has {nx}",
            |f| fmi3SetContinuousStates(f.c, legal_states(f).as_ptr(), f.model.nx() - 1)
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "nContinuousStates: 0 values announced, this model has {nx}",
            |f| fmi3SetContinuousStates(f.c, null(), 0)
        ),
        spec!(
            stateful,
            Me,
            [Continuous],
            "fmi3SetContinuousStates",
            "continuousStates is NULL but {nx} elements were announced",
            |f| fmi3SetContinuousStates(f.c, null(), f.model.nx())
        ),
        spec!(
            any,
            Me,
            [Instantiated, Continuous],
            "fmi3GetNumberOfContinuousStates",
            "nContinuousStates is NULL",
            |f| fmi3GetNumberOfContinuousStates(f.c, null_mut())
        ),
        spec!(
            any,
            Me,
            [Event, Terminated],
            "fmi3GetNumberOfEventIndicators",
            "nEventIndicators is NULL",
            |f| fmi3GetNumberOfEventIndicators(f.c, null_mut())
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi3CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi3CompletedIntegratorStep(f.c, 1, null_mut(), &mut 0)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi3CompletedIntegratorStep",
            "enterEventMode or terminateSimulation is NULL",
            |f| fmi3CompletedIntegratorStep(f.c, 1, &mut 0, null_mut())
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi3CompletedIntegratorStep",
            "noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True, got the byte 2",
            |f| fmi3CompletedIntegratorStep(f.c, 2, &mut 0, &mut 0)
        ),
    ]
}

const DO_STEP_NULL: &str =
    "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL";

/// fmi3DoStep and fmi3SetTime; the model's own refusals of an unstable fixed step.
fn step_and_time_specs() -> Vec<Spec<Fmu3>> {
    vec![
        spec!(any, Cs, [Step], "fmi3DoStep", DO_STEP_NULL, |f| fmi3DoStep(
            f.c,
            f.time(),
            f.model.step(),
            0,
            null_mut(),
            &mut 0,
            &mut 0,
            &mut 0.0
        )),
        spec!(any, Cs, [Step], "fmi3DoStep", DO_STEP_NULL, |f| fmi3DoStep(
            f.c,
            f.time(),
            f.model.step(),
            0,
            &mut 0,
            null_mut(),
            &mut 0,
            &mut 0.0
        )),
        spec!(any, Cs, [Step], "fmi3DoStep", DO_STEP_NULL, |f| fmi3DoStep(
            f.c,
            f.time(),
            f.model.step(),
            0,
            &mut 0,
            &mut 0,
            null_mut(),
            &mut 0.0
        )),
        spec!(any, Cs, [Step], "fmi3DoStep", DO_STEP_NULL, |f| fmi3DoStep(
            f.c,
            f.time(),
            f.model.step(),
            0,
            &mut 0,
            &mut 0,
            &mut 0,
            null_mut()
        )),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True, got the byte 255",
            |f| fmi3DoStep(
                f.c,
                f.time(),
                f.model.step(),
                255,
                &mut 0,
                &mut 0,
                &mut 0,
                &mut 0.0
            )
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got NaN",
            |f| do_step(f, f.time(), f64::NAN)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got inf",
            |f| do_step(f, f.time(), f64::INFINITY)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got -",
            |f| do_step(f, f.time(), -f.model.step())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got 0",
            |f| do_step(f, f.time(), 0.0)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "communicationStepSize must be positive and finite, got -0",
            |f| do_step(f, f.time(), -0.0)
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "currentCommunicationPoint NaN does not match the instance time",
            |f| do_step(f, f64::NAN, f.model.step())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "currentCommunicationPoint inf does not match the instance time",
            |f| do_step(f, f64::INFINITY, f.model.step())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "does not match the instance time",
            |f| do_step(f, f.time() + f.model.step(), f.model.step())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "currentCommunicationPoint 0 does not match the instance time",
            |f| do_step(f, 0.0, f.model.step())
        ),
        spec!(
            any,
            Cs,
            [Step],
            "fmi3DoStep",
            "after stopTime {stop}",
            |f| do_step(f, f.time(), f.model.stop())
        ),
        // ---- fmi3SetTime (§3.2.1: not before startTime, the last event or the second-last
        // completed integrator step; past the stop time is accepted)
        spec!(
            any,
            Me,
            [Event, Continuous],
            "fmi3SetTime",
            "time must be finite, got NaN",
            |f| fmi3SetTime(f.c, f64::NAN)
        ),
        spec!(
            any,
            Me,
            [Continuous],
            "fmi3SetTime",
            "time must be finite, got inf",
            |f| fmi3SetTime(f.c, f64::INFINITY)
        ),
        spec!(
            any,
            Me,
            [Event],
            "fmi3SetTime",
            "time must be finite, got -inf",
            |f| fmi3SetTime(f.c, f64::NEG_INFINITY)
        ),
        spec!(
            any,
            Me,
            [Event, Continuous],
            "fmi3SetTime",
            "time -1 is before the start time 0",
            |f| fmi3SetTime(f.c, -1.0)
        ),
        // prepared: the event at t = step ...
        spec!(
            any,
            Me,
            [Event],
            "fmi3SetTime",
            "the last event or the second-last completed integrator step",
            |f| fmi3SetTime(f.c, f.time() / 2.0)
        ),
        // ... and a completed integrator step there, one more at 2·step.
        Spec {
            setup: Some(|f| {
                assert_eq!(fmi3SetTime(f.c, 2.0 * f.model.step()), OK);
                assert_eq!(f.completed_integrator_step(), OK);
            }),
            repair: Some(|_| {}),
            ..spec!(
                any,
                Me,
                [Continuous],
                "fmi3SetTime",
                "the last event or the second-last completed integrator step",
                |f| fmi3SetTime(f.c, f.model.step() / 2.0)
            )
        },
        // ---- the model's own refusals: an unstable fixed step (`common::known`)
        spec!(
            has_unstable_settings,
            Cs,
            [Initialization],
            "fmi3ExitInitializationMode",
            "{unstable}",
            |f| fmi3ExitInitializationMode(f.c)
        )
        .around(make_unstable, make_stable),
        spec!(
            has_unstable_tunable,
            Cs,
            [Event, Step],
            "fmi3SetFloat64",
            "{unstable}",
            |f| {
                let (name, value) = known(f.model).unstable_while_running.unwrap();
                f.set_f64(f.model.var_named(name).value_reference, value)
            }
        ),
    ]
}

/// A state of another, running instance of the same model and interface.
fn foreign_state(f: &Fmu3) -> (Fmu3, fmi3FMUState) {
    let state = if f.interface.is_me() {
        Continuous
    } else {
        Step
    };
    let other = Fmu3::prepared(f.model, f.interface, state);
    let handle = other.state();
    (other, handle)
}

/// A serialized running state of the same model in the other interface.
fn other_interface_blob(f: &Fmu3) -> Vec<u8> {
    let (interface, state) = if f.interface.is_me() {
        (CS, Step)
    } else {
        (Interface::Me, Continuous)
    };
    Fmu3::prepared(f.model, interface, state).serialized()
}

fn deserialize(f: &Fmu3, blob: &[u8]) -> fmi3Status {
    // SAFETY: a blob of the announced length and a valid out-pointer.
    unsafe { fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut null_mut()) }
}

/// States of other instances, models, interfaces and FMI versions; freed, damaged and garbage.
fn fmu_state_specs() -> Vec<Spec<Fmu3>> {
    const NOT_MINE: &str = "FMUstate 0x…was not created by this instance, or was already freed";
    const NOT_A_HANDLE: &str = "FMUstate 0x1234 was not made by this FMU: it belongs to another \
                                FMU, another copy of this library, or is not a handle at all";
    vec![
        spec!(any, Any, [Instantiated, Event, Continuous, Step], "fmi3GetFMUState", "FMUState is NULL",
            |f| fmi3GetFMUState(f.c, null_mut())),
        spec!(any, Any, [Initialization, Terminated], "fmi3FreeFMUState", "FMUState is NULL",
            |f| fmi3FreeFMUState(f.c, null_mut())),
        spec!(any, Any, [Continuous, Step], "fmi3DeserializeFMUState", "FMUState is NULL",
            |f| {
                let blob = f.serialized();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), null_mut())
            }),
        spec!(any, Any, [Instantiated, Event], "fmi3DeserializeFMUState", "serializedState is NULL but 10 elements were announced",
            |f| fmi3DeserializeFMUState(f.c, null(), 10, &mut null_mut())),
        spec!(any, Any, [Initialization, Step, Continuous], "fmi3SerializedFMUStateSize", "size is NULL",
            |f| fmi3SerializedFMUStateSize(f.c, f.state(), null_mut())),
        spec!(any, Any, [Event, Step], "fmi3SerializeFMUState", "serializedState is NULL",
            |f| fmi3SerializeFMUState(f.c, f.state(), null_mut(), 1 << 16)),
        spec!(any, Any, [Instantiated, Event, Continuous, Step, Terminated], "fmi3SetFMUState", NOT_MINE,
            |f| fmi3SetFMUState(f.c, foreign_state(f).1)),
        spec!(any, Any, [Initialization, Continuous, Step], "fmi3SetFMUState", NOT_MINE,
            |f| {
                let mut state = f.state();
                let handle = state;
                assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
                assert!(state.is_null());
                fmi3SetFMUState(f.c, handle)
            }),
        spec!(any, Any, [Event, Step], "fmi3SetFMUState", NOT_A_HANDLE,
            |f| fmi3SetFMUState(f.c, 0x1234 as fmi3FMUState)),
        spec!(any, Any, [Continuous, Configuration, Initialization], "fmi3SetFMUState",
            "FMUstate 0x…is an FMI 3.0 instance, not an FMU state",
            |f| fmi3SetFMUState(f.c, f.c as fmi3FMUState)),
        spec!(any, Any, [Step, Terminated], "fmi3SerializedFMUStateSize",
            "FMUstate 0x…is an FMI 2.0 instance, not an FMU state",
            |f| {
                // An FMI 2.0 instance of a model served in FMI 2.0 (any: the handle is refused
                // for its kind before any lookup).
                let other = crate::common::Fmu::of(f.model.other(), CS);
                fmi3SerializedFMUStateSize(f.c, other.c as fmi3FMUState, &mut 0)
            }),
        // fmi3GetFMUState updates the state the master's variable holds, which must be one of
        // this instance's live states (NULL asks for a new one).
        spec!(any, Any, [Instantiated, Event, Step], "fmi3GetFMUState", NOT_MINE,
            |f| {
                let (_other, mut state) = foreign_state(f);
                fmi3GetFMUState(f.c, &mut state)
            }),
        spec!(any, Any, [Continuous, Terminated], "fmi3GetFMUState", NOT_A_HANDLE,
            |f| fmi3GetFMUState(f.c, &mut (0x1234 as fmi3FMUState))),
        spec!(any, Any, [Configuration, Step], "fmi3GetFMUState", NOT_MINE,
            |f| {
                let mut state = f.state();
                let mut copy = state;
                assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
                fmi3GetFMUState(f.c, &mut copy)
            }),
        spec!(any, Any, [Continuous, Step, Instantiated], "fmi3SetFMUState", "FMUstate is NULL",
            |f| fmi3SetFMUState(f.c, null_mut())),
        spec!(any, Any, [Continuous, Step], "fmi3FreeFMUState", NOT_MINE,
            |f| fmi3FreeFMUState(f.c, &mut foreign_state(f).1)),
        spec!(any, Any, [Event, Terminated], "fmi3FreeFMUState", NOT_MINE,
            |f| {
                let mut state = f.state();
                let mut copy = state;
                assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
                fmi3FreeFMUState(f.c, &mut copy)
            }),
        spec!(any, Any, [Instantiated, Step, Continuous], "fmi3SerializedFMUStateSize", NOT_MINE,
            |f| fmi3SerializedFMUStateSize(f.c, foreign_state(f).1, &mut 0)),
        spec!(any, Any, [Event, Step, Continuous], "fmi3SerializeFMUState", "is smaller than the serialized state",
            |f| fmi3SerializeFMUState(f.c, f.state(), [0u8; 32].as_mut_ptr(), 32)),
        spec!(any, Any, [Terminated, Step], "fmi3SerializeFMUState", NOT_MINE,
            |f| {
                let mut buffer = vec![0u8; 1 << 16];
                fmi3SerializeFMUState(f.c, foreign_state(f).1, buffer.as_mut_ptr(), buffer.len())
            }),
        // ---- damaged and foreign blobs
        spec!(any, Any, [Event, Continuous, Step], "fmi3DeserializeFMUState", "the serialized state is truncated",
            |f| {
                let blob = f.serialized();
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len() - 9, &mut null_mut())
            }),
        spec!(any, Any, [Instantiated, Step, Continuous], "fmi3DeserializeFMUState", "checksum mismatch",
            |f| {
                let mut blob = f.serialized();
                let at = blob.len() - 20;
                blob[at] ^= 0x10;
                deserialize(f, &blob)
            }),
        spec!(any, Any, [Initialization, Step], "fmi3DeserializeFMUState", "trailing bytes after its checksum",
            |f| {
                let mut blob = f.serialized();
                blob.push(0);
                deserialize(f, &blob)
            }),
        spec!(any, Any, [Event, Terminated], "fmi3DeserializeFMUState", "too short to be a state of this FMU",
            |f| fmi3DeserializeFMUState(f.c, [0u8; 4].as_ptr(), 4, &mut null_mut())),
        spec!(any, Any, [Continuous, Step, Instantiated], "fmi3DeserializeFMUState", "the serialized state belongs to another model or interface",
            |f| deserialize(f, &Fmu3::prepared(f.model.other(), Interface::Me, Continuous).serialized())),
        spec!(any, Any, [Event, Continuous, Step], "fmi3DeserializeFMUState", "the serialized state belongs to another model or interface",
            |f| {
                // The FMI 2.0 state of the same model.
                let fmi2 = Fmu::prepared(f.model, CS, Step);
                deserialize(f, &crate::common::blob::bytes(&fmi2.serialized_state()))
            }),
        spec!(any, Any, [Instantiated, Event, Continuous, Step, Terminated], "fmi3DeserializeFMUState", "the serialized state is of the other interface",
            |f| deserialize(f, &other_interface_blob(f))),
        spec!(any, Me, [Continuous, Event], "fmi3DeserializeFMUState", "the serialized state is in StepMode but has Model Exchange states running",
            |f| deserialize(f, &with_state_code(f.serialized(), 5))),
        spec!(any, Cs, [Step], "fmi3DeserializeFMUState", "the serialized state is in ContinuousTimeMode but has a Co-Simulation simulator running",
            |f| deserialize(f, &with_state_code(f.serialized(), 4))),
        spec!(any, Any, [Continuous, Step], "fmi3DeserializeFMUState", "the serialized state is in Instantiated but has",
            |f| deserialize(f, &with_state_code(f.serialized(), 0))),
        spec!(any, Any, [Instantiated], "fmi3DeserializeFMUState", "the serialized state is in EventMode but has no interface",
            |f| deserialize(f, &with_state_code(f.serialized(), 3))),
        spec!(any, Any, [Event, Step], "fmi3DeserializeFMUState", "the serialized state has state code 7",
            |f| deserialize(f, &with_state_code(f.serialized(), 7))),
        spec!(any, Any, [Continuous, Step], "fmi3DeserializeFMUState", "the serialized state has state code 200",
            |f| deserialize(f, &with_state_code(f.serialized(), 200))),
    ]
}

/// From every table: the arrays count their elements (nValues) in every state; each continuous
/// state set bad through fmi3SetContinuousStates and (with an input in the same call)
/// fmi3SetFloat64, which checks it as a whole; a state named twice, bad first.
pub fn generated_cases() -> Vec<Case<Fmu3>> {
    let mut cases = Vec::new();
    for (model, interface, state) in instances(Version::Fmi3) {
        let here = (model, interface, state);
        // The Float64 arrays (the others are read with their own getters in the random
        // sequences).
        for array in model
            .arrays()
            .into_iter()
            .filter(|a| a.start.var_type() == VarType::Real)
        {
            // Each size configured in prepared (to its legal value) from Initialization Mode on.
            let n: usize = array
                .dimensions
                .iter()
                .map(|&size| {
                    let size = model.var(size).unwrap();
                    if matches!(state, Instantiated | Configuration) {
                        size.start_value() as usize
                    } else {
                        crate::common::fmi3::configured(size) as usize
                    }
                })
                .product();
            let vr = array.value_reference;
            for wrong in [n - 1, n + 1] {
                let phrase =
                    format!("nValues = {wrong}, but these value references hold {n} values");
                cases.push(Case::at(here, "fmi3GetFloat64", phrase, move |f: &Fmu3| {
                    // SAFETY: a buffer of at least the announced length.
                    unsafe { fmi3GetFloat64(f.c, &vr, 1, buffer(wrong).as_mut_ptr(), wrong) }
                }));
            }
            // Calculated: never set (with every element given: only that is wrong).
            if Kind::of(array).calculated()
                && crate::common::reference::rule_of(Version::Fmi3, "fmi3SetFloat64")
                    .states
                    .contains(&state)
            {
                let phrase = crate::common::reference::set_refusal(array, state, Version::Fmi3);
                cases.push(Case::at(here, "fmi3SetFloat64", phrase, move |f: &Fmu3| {
                    let values = vec![0.5; n];
                    // SAFETY: one value reference and an array of its elements.
                    unsafe { fmi3SetFloat64(f.c, &vr, 1, values.as_ptr(), n) }
                }));
            }
            // With a scalar and time: n + 2 values.
            let phrase = format!(
                "nValues = {n}, but these value references hold {} values",
                n + 2
            );
            // (A scalar Float64 variable: every model has one, an ensemble its grid's omega.)
            let scalar = model.refs(Version::Fmi3, VarType::Real)[0];
            cases.push(Case::at(here, "fmi3GetFloat64", phrase, move |f: &Fmu3| {
                let refs = [vr, 0, scalar];
                // SAFETY: a buffer of at least the announced length.
                unsafe { fmi3GetFloat64(f.c, refs.as_ptr(), 3, buffer(n).as_mut_ptr(), n) }
            }));
        }
        if !interface.is_me() || !matches!(state, Event | Continuous) {
            continue;
        }
        for (i, v) in model.states().into_iter().enumerate() {
            let vr = v.value_reference;
            // (value, as fmi3SetContinuousStates says it, as fmi3SetFloat64 says it)
            let mut bad: Vec<(f64, String, String)> = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
                .into_iter()
                .map(|value| {
                    let got = format!("must be finite, got {value}");
                    (
                        value,
                        format!("state {i} ({}) {got}", v.name),
                        format!("{} {got}", v.name),
                    )
                })
                .collect();
            for (value, phrase) in crate::common::variables::bad_values(v, Version::Fmi3) {
                if value.is_finite() {
                    bad.push((value, format!("state {i}: {phrase}"), phrase));
                }
            }
            for (value, as_state, as_variable) in bad {
                if state == Continuous {
                    cases.push(Case::at(
                        here,
                        "fmi3SetContinuousStates",
                        as_state,
                        move |f: &Fmu3| {
                            let mut x = legal_states(f);
                            x[i] = value;
                            // SAFETY: an array of the announced length.
                            unsafe { fmi3SetContinuousStates(f.c, x.as_ptr(), x.len()) }
                        },
                    ));
                }
                cases.push(Case::at(
                    here,
                    "fmi3SetFloat64",
                    as_variable.clone(),
                    move |f: &Fmu3| {
                        let refs = [input(f), vr];
                        // SAFETY: arrays of the announced lengths.
                        unsafe { fmi3SetFloat64(f.c, refs.as_ptr(), 2, [0.5, value].as_ptr(), 2) }
                    },
                ));
                cases.push(Case::at(
                    here,
                    "fmi3SetFloat64",
                    as_variable,
                    move |f: &Fmu3| {
                        let good = legal_states(f)[i];
                        // SAFETY: arrays of the announced lengths.
                        unsafe {
                            fmi3SetFloat64(f.c, [vr, vr].as_ptr(), 2, [value, good].as_ptr(), 2)
                        }
                    },
                ));
            }
        }
    }
    cases
}

// ---- the tests -------------------------------------------------------------------------------------

/// The state matrix (in a test of its own, to run beside the rest).
#[test]
fn every_fmi3_call_where_the_standard_forbids_it_is_refused() {
    crate::run_all("misuse FMI 3.0 states", &crate::state_cases(&entries()));
}

#[test]
fn every_fmi3_misuse_of_arguments_and_values_is_refused_and_changes_nothing() {
    let mut cases = crate::value_cases();
    cases.extend(generated_cases());
    cases.extend(expand(Version::Fmi3, specs()));
    crate::run_all("misuse FMI 3.0 arguments and values", &cases);
    // With the state matrix: every model, interface and state, and every function but
    // fmi3Reset (allowed in every state but Fatal; the handle test refuses it).
    let entries = entries();
    cases.extend(crate::state_cases(&entries));
    crate::assert_complete(&cases, &entries, &["fmi3Reset"]);
}

#[test]
fn every_allowed_fmi3_call_succeeds() {
    let (failures, count) = crate::allowed_calls(&entries());
    crate::common::report("misuse FMI 3.0", "allowed calls that succeed", count);
    assert!(
        failures.is_empty(),
        "{} of {count} allowed calls failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// NULL, freed and foreign (FMI 2.0) instance handles: every function returns fmi3Error, with
/// nothing to log to, and nothing happens to live instances.
#[test]
fn null_freed_and_foreign_handles_are_refused_by_every_function() {
    let model = models()
        .find(|m| m.has_event_mode())
        .expect("a model with events");
    let both = Interface::Cs {
        event_mode: true,
        early_return: true,
    };
    let live = Fmu3::prepared(model, Interface::Me, Continuous);
    let before = live.observe(Continuous);
    let stale = Fmu3::new(model, Interface::Me).c;
    let cs = Fmu3::new(model, both);
    let stale_cs = Fmu3::new(model, both).c;
    let fmi2 = Fmu::of(model, CS);
    let fmi2_values = fmi2.all_values();
    let logged = (live.log_len(), cs.log_len(), fmi2.log_len());
    let entries = entries();
    for entry in &entries {
        for (handle, what) in [
            (null_mut(), "NULL"),
            (stale, "a freed Model Exchange instance"),
            (stale_cs, "a freed Co-Simulation instance"),
            (fmi2.c, "an FMI 2.0 instance"),
            (0xdead_0000usize as fmi3Instance, "garbage"),
        ] {
            let interface = crate::common::reference::fmi3_rule(entry.name).belongs;
            let reference = if interface == crate::common::reference::Belongs::Cs {
                &cs
            } else {
                &live
            };
            assert_eq!(
                (entry.call)(handle, reference),
                ERROR,
                "{} with {what}",
                entry.name
            );
        }
    }
    crate::common::report(
        "misuse FMI 3.0 handles",
        "functions x bad handles",
        entries.len() * 5,
    );
    // A freed handle stays freed: a second fmi3FreeInstance, and one of NULL, are harmless.
    fmi3FreeInstance(stale);
    fmi3FreeInstance(null_mut());
    assert_eq!(
        (live.log_len(), cs.log_len(), fmi2.log_len()),
        logged,
        "the live instances were told nothing"
    );
    assert_eq!(live.observe(Continuous), before);
    assert_eq!(fmi2.all_values(), fmi2_values);
    assert_eq!(live.still_usable(Continuous), Ok(()));
}

/// An instantiation with this token and flags (visible, loggingOn, eventModeUsed,
/// earlyReturnAllowed), and its log.
fn instantiate_cs(
    name: *const std::ffi::c_char,
    token: *const std::ffi::c_char,
    flags: [u8; 4],
) -> (fmi3Instance, Box<Log>) {
    let log: Box<Log> = Box::default();
    let env = &*log as *const Log as *mut c_void;
    // SAFETY: the strings are NULL or NUL-terminated; the log outlives the instance.
    let c = unsafe {
        fmi3InstantiateCoSimulation(
            name,
            token,
            null(),
            flags[0],
            flags[1],
            flags[2],
            flags[3],
            null(),
            0,
            env,
            Some(record),
            None,
        )
    };
    (c, log)
}

fn logged(log: &Log, function: &str, phrase: &str) -> bool {
    log.lock().unwrap().iter().any(|(s, _, m)| {
        *s == ERROR && m.starts_with(&format!("{function}: ")) && m.contains(phrase)
    })
}

/// Instantiation that must fail: NULL (logged if there is a logger), never a half-made instance.
#[test]
fn instantiation_misuse_returns_null_with_a_message() {
    // SAFETY: a static string.
    assert_eq!(
        unsafe { CStr::from_ptr(fmi3GetVersion()) }.to_str(),
        Ok("3.0")
    );
    for model in models() {
        let token = CString::new(model.token()).unwrap();
        let x = c"x".as_ptr();
        for (phrase, flags, name, token) in [
            ("instantiationToken is NULL", [0, 0, 0, 0], x, null()),
            (
                "instantiationToken {wrong} matches none of this binary's models",
                [0, 0, 0, 0],
                x,
                c"{wrong}".as_ptr(),
            ),
            ("instanceName is NULL", [0, 0, 0, 0], null(), token.as_ptr()),
            (
                "visible must be fmi3False or fmi3True, got the byte 255",
                [255, 0, 0, 0],
                x,
                token.as_ptr(),
            ),
            (
                "loggingOn must be fmi3False or fmi3True, got the byte 2",
                [0, 2, 0, 0],
                x,
                token.as_ptr(),
            ),
            (
                "eventModeUsed must be fmi3False or fmi3True, got the byte 7",
                [0, 0, 7, 0],
                x,
                token.as_ptr(),
            ),
            (
                "earlyReturnAllowed must be fmi3False or fmi3True, got the byte 255",
                [0, 0, 1, 255],
                x,
                token.as_ptr(),
            ),
        ] {
            let (c, log) = instantiate_cs(name, token, flags);
            let made = !c.is_null();
            fmi3FreeInstance(c);
            assert!(!made, "{model:?} {phrase}: instantiated");
            assert!(
                logged(&log, "fmi3InstantiateCoSimulation", phrase),
                "{model:?} {phrase}: {log:?}"
            );
        }
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as *mut c_void;
        // SAFETY: the strings are NULL or NUL-terminated; the log outlives the instances.
        unsafe {
            let wrong =
                fmi3InstantiateModelExchange(x, c"{0}".as_ptr(), null(), 0, 0, env, Some(record));
            let invisible =
                fmi3InstantiateModelExchange(x, token.as_ptr(), null(), 2, 0, env, Some(record));
            let se = fmi3InstantiateScheduledExecution(
                x,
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
            // Without a logger: NULL, silently.
            let silent = fmi3InstantiateModelExchange(x, null(), null(), 0, 0, null_mut(), None);
            assert!(
                [wrong, invisible, se, silent].iter().all(|c| c.is_null()),
                "{model:?}"
            );
            // A model served as Co-Simulation only (an ensemble): NULL, with legal arguments.
            if !model.has_model_exchange() {
                let me = fmi3InstantiateModelExchange(
                    x,
                    token.as_ptr(),
                    null(),
                    0,
                    0,
                    env,
                    Some(record),
                );
                assert!(me.is_null(), "{model:?}: instantiated for Model Exchange");
                assert!(
                    logged(
                        &log,
                        "fmi3InstantiateModelExchange",
                        &format!(
                            "{model:?} is served as Co-Simulation only (its model description \
                             has no ModelExchange)"
                        )
                    ),
                    "{log:?}"
                );
            }
        }
        assert!(
            logged(
                &log,
                "fmi3InstantiateModelExchange",
                "matches none of this binary's models"
            ),
            "{log:?}"
        );
        assert!(
            logged(
                &log,
                "fmi3InstantiateModelExchange",
                "visible must be fmi3False or fmi3True, got the byte 2"
            ),
            "{log:?}"
        );
        assert!(
            logged(
                &log,
                "fmi3InstantiateScheduledExecution",
                "Scheduled Execution is not provided"
            ),
            "{log:?}"
        );
    }
}

// ---- the documented Co-Simulation semantics -------------------------------------------------------

/// How close the state is to the boundary of its contact regions: the smallest event indicator
/// relative to the largest (0 on a boundary).
fn contact_gap(f: &Fmu3) -> f64 {
    let z: Vec<f64> = f
        .model
        .info
        .event_indicators
        .iter()
        .map(|&vr| f.f64(vr).abs())
        .collect();
    let (least, most) = z
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, m), &v| (l.min(v), m.max(v)));
    if least == 0.0 {
        0.0
    } else {
        least / most
    }
}

/// A Co-Simulation instance at t = 0 in Step Mode, with a motion that has many events where
/// `common::known` knows one.
fn stepping(model: Model, interface: Interface) -> Fmu3 {
    let f = Fmu3::new(model, interface);
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    crate::set_named(&f, known(model).rattle);
    assert_eq!(fmi3ExitInitializationMode(f.c), OK, "{}", f.last_message());
    if interface.event_mode() {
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
            .rows(Version::Fmi3)
            .filter(|v| {
                v.start.var_type() == VarType::Real
                    && v.dimensions.is_empty()
                    && !v.name.starts_with("stm")
            })
            .map(|v| v.value_reference),
    );
    refs.iter().map(|&vr| f.f64(vr).to_bits()).collect()
}

/// With earlyReturnAllowed, fmi3DoStep returns early at every located event: earlyReturn,
/// lastSuccessfulTime = the instance's time = the event's instant (an event indicator zero),
/// and with eventModeUsed eventHandlingNeeded, after which the importer goes through Event Mode
/// (fmi3EnterEventMode, fmi3UpdateDiscreteStates with nothing to report and nothing changed,
/// fmi3EnterStepMode). Continuing from each return gives, at the end, the result of one step
/// without early return (to the last bits). For every model with events, over the rattling
/// motion of `common::known` (or 100 communication steps of the default motion).
#[test]
fn early_return_stops_at_every_event() {
    for model in models().filter(|m| m.has_event_mode()) {
        let k = known(model);
        let horizon = k.rattle_horizon.unwrap_or(100.0 * model.step());
        let plain = stepping(model, CS);
        let result = plain.step(0.0, horizon);
        assert_eq!(result.status, OK, "{}", plain.last_message());
        assert_eq!((result.early_return, result.event_handling_needed), (0, 0));
        for interface in interfaces(Version::Fmi3, model)
            .into_iter()
            .filter(|i| i.early_return())
        {
            let f = stepping(model, interface);
            let (mut t, mut returns) = (0.0, 0);
            while horizon - t > 1e-12 * horizon {
                let r = f.step(t, horizon - t);
                let context = format!("{model:?} {interface:?} step from {t}");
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
                        "{context}: returned at {} off the event (gap {})",
                        r.last_successful_time,
                        contact_gap(&f)
                    );
                    assert_eq!(
                        r.event_handling_needed,
                        interface.event_mode() as u8,
                        "{context}: eventHandlingNeeded"
                    );
                    if interface.event_mode() {
                        let before = reals(&f);
                        assert_eq!(fmi3EnterEventMode(f.c), OK, "{context}");
                        assert_eq!((f.update().0, f.update().1), (OK, [0; 5]), "{context}");
                        assert_eq!(fmi3EnterStepMode(f.c), OK, "{context}");
                        assert_eq!(reals(&f), before, "{context}: the event changed values");
                    }
                } else {
                    assert_eq!(
                        (r.early_return, r.event_handling_needed),
                        (0, 0),
                        "{context}"
                    );
                    assert!(
                        (r.last_successful_time - horizon).abs() <= 1e-12 * horizon,
                        "{context}: ended at {}",
                        r.last_successful_time
                    );
                }
                t = r.last_successful_time;
            }
            assert!(
                returns >= k.rattle_events,
                "{model:?} {interface:?}: only {returns} early returns"
            );
            // The same end, and the same values to the last bits (the stops split sub-steps
            // where the step without them splits them too, at the crossings).
            assert_eq!(f.time().to_bits(), plain.time().to_bits());
            for (a, b) in reals(&f).into_iter().zip(reals(&plain)) {
                let (a, b) = (f64::from_bits(a), f64::from_bits(b));
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                    "{model:?} {interface:?}: {a} differs from {b}, one step without early return"
                );
            }
        }
    }
}

/// Without earlyReturnAllowed every step reaches its end, also across events, and no event is
/// reported even with eventModeUsed; models without events never return early. The six steps
/// stay within the default experiment (GearPairEnsemble's default step is its stop time).
#[test]
fn without_early_return_a_step_always_reaches_its_end() {
    for model in models() {
        let h = known(model)
            .rattle_horizon
            .map_or((20.0 * model.step()).min(model.stop() / 6.0), |horizon| {
                horizon / 30.0
            });
        for interface in interfaces(Version::Fmi3, model)
            .into_iter()
            .filter(|i| !i.is_me())
        {
            if interface.early_return() && model.has_event_mode() {
                continue;
            }
            let f = stepping(model, interface);
            let mut t = 0.0;
            for i in 0..6 {
                let r = f.step(t, h);
                let context = format!("{model:?} {interface:?} step {i} from {t}");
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
}

/// A structural parameter sizes its arrays: set in Instantiated (the others at the small values
/// `prepared` gives them), each array has the product of its dimensions' elements (nValues
/// counts them, and another count is refused), all of them together too; before initialization
/// each element is the array's start value, after a step every Float64 element is finite.
#[test]
fn arrays_follow_their_structural_parameter() {
    let mut cases = 0;
    for model in models() {
        let structural = model.of_kind(Version::Fmi3, Kind::StructuralParameter);
        for size in &structural {
            let others: Vec<(u32, u64)> = structural
                .iter()
                .filter(|v| v.value_reference != size.value_reference)
                .map(|v| (v.value_reference, crate::common::fmi3::configured(v)))
                .collect();
            let sized: Vec<&Variable> = model
                .arrays()
                .into_iter()
                .filter(|a| a.dimensions.contains(&size.value_reference))
                .collect();
            if sized.is_empty() {
                // The one that sizes no array (its records: tests/gear_pair.rs).
                assert_eq!(size.name, "samplesPerPeriod", "{model:?}: sizes no array");
                continue;
            }
            // The elements of an array with `size` = n.
            let elements = |a: &Variable, n: u64| -> usize {
                a.dimensions
                    .iter()
                    .map(|&d| match others.iter().find(|(vr, _)| *vr == d) {
                        Some(&(_, other)) => other as usize,
                        None => n as usize,
                    })
                    .product()
            };
            let reals: Vec<&Variable> = sized
                .iter()
                .copied()
                .filter(|a| a.start.var_type() == VarType::Real)
                .collect();
            let refs: Vec<u32> = reals.iter().map(|a| a.value_reference).collect();
            let start = |a: &Variable| match a.start {
                gearpair::core::variables::Start::None(_) => None,
                _ => Some(a.start_value()),
            };
            let with_size = |n: u64| {
                let f = Fmu3::new(model, CS);
                for &(vr, value) in others.iter().chain(&[(size.value_reference, n)]) {
                    // SAFETY: one value reference and one value.
                    assert_eq!(unsafe { fmi3SetUInt64(f.c, &vr, 1, &value, 1) }, OK);
                }
                f
            };
            let read = |f: &Fmu3, refs: &[u32], n: usize| {
                let mut values = vec![f64::NAN; n];
                // SAFETY: an array of the announced length.
                let status = unsafe {
                    fmi3GetFloat64(f.c, refs.as_ptr(), refs.len(), values.as_mut_ptr(), n)
                };
                (status, values)
            };
            let f = with_size(5);
            for a in &sized {
                assert_eq!(
                    f.values_in(&[a.value_reference]),
                    elements(a, 5),
                    "{model:?}: {}",
                    a.name
                );
            }
            for a in &reals {
                let n = elements(a, 5);
                let (status, values) = read(&f, &[a.value_reference], n);
                assert_eq!(status, OK, "{model:?}: {}: {}", a.name, f.last_message());
                if let Some(s) = start(a) {
                    assert!(values.iter().all(|&v| v == s), "{model:?}: {}", a.name);
                }
                let wrong = elements(a, size.start_value() as u64);
                assert_eq!(
                    read(&f, &[a.value_reference], wrong).0,
                    ERROR,
                    "{model:?}: {} with {wrong} values",
                    a.name
                );
            }
            assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3ExitInitializationMode(f.c), OK, "{}", f.last_message());
            // Within the default experiment (GearPairEnsemble's is one step).
            let h = (3.5 * model.step()).min(model.stop());
            assert_eq!(f.step(0.0, h).status, OK, "{model:?}: {}", f.last_message());
            let n: usize = reals.iter().map(|a| elements(a, 5)).sum();
            let (status, all) = read(&f, &refs, n);
            assert_eq!(status, OK, "{model:?}: {}", f.last_message());
            assert!(all.iter().all(|v| v.is_finite()), "{model:?}: {all:?}");
            // The longest arrays allowed too (the random sequences keep them shorter).
            if let Some(max) = size.max {
                let f = with_size(max as u64);
                let total: usize = sized.iter().map(|a| elements(a, max as u64)).sum();
                assert_eq!(f.values_in(&refs_of(&sized)), total, "{model:?}");
                let first = reals[0];
                let (status, values) =
                    read(&f, &[first.value_reference], elements(first, max as u64));
                assert_eq!(status, OK, "{model:?}: {}", f.last_message());
                let s = start(first).unwrap_or(0.0);
                assert!(values.iter().all(|&v| v == s), "{model:?}: {}", first.name);
            }
            cases += 1;
        }
    }
    assert!(cases > 0, "no model has a structural parameter");
}

fn refs_of(vars: &[&Variable]) -> Vec<u32> {
    vars.iter().map(|v| v.value_reference).collect()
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
    let formerly_accepted = |c: &Case<Fmu3>| match c.function.as_str() {
        "fmi3EnterEventMode" | "fmi3EvaluateDiscreteStates" => c.state == Event,
        "fmi3EnterConfigurationMode" => {
            !c.model.has_structural_parameters() && c.state == Instantiated
        }
        "fmi3GetNumberOfContinuousStates" | "fmi3GetNumberOfEventIndicators" => {
            !c.interface.is_me()
        }
        _ => false,
    };
    let cases: Vec<Case<Fmu3>> = crate::state_cases(&entries())
        .into_iter()
        .filter(formerly_accepted)
        .collect();
    for name in [
        "fmi3EnterEventMode",
        "fmi3EnterConfigurationMode",
        "fmi3EvaluateDiscreteStates",
        "fmi3GetNumberOfContinuousStates",
        "fmi3GetNumberOfEventIndicators",
    ] {
        assert!(
            cases.iter().any(|c| c.function == name),
            "{name} is not in it"
        );
    }
    crate::run_all("misuse FMI 3.0 regression", &cases);
    // The messages name the rule.
    for model in models().filter(|m| m.has_model_exchange()) {
        let f = Fmu3::prepared(model, Interface::Me, Instantiated);
        if !model.has_structural_parameters() {
            assert_eq!(fmi3EnterConfigurationMode(f.c), ERROR);
            assert!(
                f.last_message()
                    .contains(&format!("{model:?} has no structural parameters")),
                "{}",
                f.last_message()
            );
        }
        let f = Fmu3::prepared(model, Interface::Me, Event);
        assert_eq!(fmi3EnterEventMode(f.c), ERROR);
        assert!(
            f.last_message().contains("not allowed in state EventMode"),
            "{}",
            f.last_message()
        );
        assert_eq!(fmi3EvaluateDiscreteStates(f.c), ERROR);
        assert!(
            f.last_message()
                .contains("providesEvaluateDiscreteStates is not declared"),
            "{}",
            f.last_message()
        );
    }
}

/// Found by these tests: Motor (hasEventMode = false) was instantiated with eventModeUsed =
/// fmi3True, and then went into Event Mode at fmi3ExitInitializationMode. FMI 3.0.2 §2.3.1:
/// "eventModeUsed ... may only be fmi3True, if hasEventMode = true, otherwise the FMU must raise
/// an error." Now fmi3InstantiateCoSimulation returns NULL with the error logged, for every model
/// without events, with or without earlyReturnAllowed; without eventModeUsed they are
/// instantiated, and the models with events are with it.
#[test]
fn models_without_events_refuse_event_mode_used() {
    for model in models() {
        for early_return in [0, 1] {
            let events = Interface::Cs {
                event_mode: true,
                early_return: early_return == 1,
            };
            let f = Fmu3::raw(model, events, [0, 1, early_return]);
            let (made, messages) = (!f.c.is_null(), f.messages());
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
                    && m.contains(model.identifier())),
                "{model:?}: {messages:?}"
            );
        }
        let f = Fmu3::raw(
            model,
            Interface::Cs {
                event_mode: false,
                early_return: true,
            },
            [0, 0, 1],
        );
        assert!(!f.c.is_null(), "{model:?}: {:?}", f.messages());
    }
}

/// Found by these tests: fmi3SetFloat64 of a Model Exchange state in Event and Continuous-Time
/// Mode returned fmi3Error "cannot set x: it is an output whose start value (the initial
/// condition) can only be set before fmi3ExitInitializationMode". FMI 3.0.2 §2.3.5 (Event Mode:
/// "... and -- in Model Exchange only -- continuous-time states with reinit = false") and §3.2.1
/// (Continuous-Time Mode: "Set continuous-time states x_c(t): fmi3SetFloat64,
/// fmi3SetContinuousStates"); the Reference FMUs allow it since 0.0.34 (modelica/Reference-FMUs
/// #618). Now every continuous state of every model is settable there, checked as
/// fmi3SetContinuousStates checks them (the refusals are in the matrix); fmi3GetContinuousStates
/// and fmi3GetFloat64 read the new values, together with other variables set in the same call,
/// and they survive the event. In Co-Simulation and before the run they stay what they were.
#[test]
fn model_exchange_states_are_settable_with_set_float64() {
    for model in models().filter(|&m| stateful(m)) {
        let states: Vec<u32> = model.states().iter().map(|v| v.value_reference).collect();
        let input = model.input();
        for state in [Event, Continuous] {
            let f = Fmu3::prepared(model, Interface::Me, state);
            let context = format!("{model:?} {state:?}");
            let x = crate::common::fmi2::moved(&f.continuous_states());
            let mut refs = vec![input.value_reference];
            refs.extend(&states);
            let mut values = vec![legal(input)];
            values.extend(&x);
            // SAFETY: arrays of the announced lengths.
            let status = unsafe {
                fmi3SetFloat64(
                    f.c,
                    refs.as_ptr(),
                    refs.len(),
                    values.as_ptr(),
                    values.len(),
                )
            };
            assert_eq!(status, OK, "{context}: {}", f.last_message());
            assert_eq!(f.continuous_states(), x, "{context}");
            assert_eq!(
                refs.iter().map(|&vr| f.f64(vr)).collect::<Vec<_>>(),
                values,
                "{context}"
            );
            if state == Event {
                assert_eq!(f.update().0, OK, "{context}");
                assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK, "{context}");
                assert_eq!(f.continuous_states(), x, "{context}");
            }
        }
        let first = model.states()[0];
        let f = Fmu3::prepared(model, CS, Step);
        assert_eq!(
            f.set_f64(first.value_reference, legal(first)),
            ERROR,
            "{model:?}"
        );
    }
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
    for model in models().filter(|m| m.has_model_exchange()) {
        let s = model.step();
        // prepared: a completed integrator step at t = s, then the event there.
        let f = Fmu3::prepared(model, Interface::Me, Event);
        assert_eq!(
            fmi3SetTime(f.c, s / 1.5),
            ERROR,
            "{model:?}: before the last event"
        );
        let expected = format!(
            "fmi3SetTime: time {} is before {s}, the last event",
            s / 1.5
        );
        assert!(
            f.last_message().starts_with(&expected),
            "{}",
            f.last_message()
        );
        assert_eq!(f.time(), s);
        assert_eq!(fmi3SetTime(f.c, s), OK, "at the last event");
        // Non-finite times and times before the start keep their own messages.
        assert_eq!(fmi3SetTime(f.c, f64::NAN), ERROR);
        assert!(f.last_message().contains("time must be finite, got NaN"));
        assert_eq!(fmi3SetTime(f.c, -1.0), ERROR);
        assert!(f
            .last_message()
            .contains("time -1 is before the start time 0"));
        // Found last: a time a little before startTime, within the tolerance of the start
        // check, was accepted however late the last event was.
        assert_eq!(
            (fmi3SetTime(f.c, -5e-10), f.time()),
            (ERROR, s),
            "{model:?}: {}",
            f.last_message()
        );

        let f = Fmu3::prepared(model, Interface::Me, Continuous);
        assert_eq!(
            fmi3SetTime(f.c, s / 3.0),
            OK,
            "one completed step: the limit is the start"
        );
        for t in [2.0 * s, 2.5 * s] {
            assert_eq!(fmi3SetTime(f.c, t), OK);
            assert_eq!(f.completed_integrator_step(), OK);
        }
        assert_eq!(
            fmi3SetTime(f.c, 2.2 * s),
            OK,
            "after the second-last completed step"
        );
        assert_eq!(
            fmi3SetTime(f.c, 2.0 * s),
            OK,
            "at the second-last completed step"
        );
        assert_eq!(
            fmi3SetTime(f.c, 1.8 * s),
            ERROR,
            "before the second-last completed step"
        );
        assert!(
            f.last_message()
                .contains(&format!("is before {},", 2.0 * s)),
            "{}",
            f.last_message()
        );

        // An FMU state taken at t = s; steps to 4·s move the limit to 3·s; restored, it is s.
        let f = Fmu3::prepared(model, Interface::Me, Continuous);
        let mut state = f.state();
        for t in [3.0 * s, 4.0 * s] {
            assert_eq!(fmi3SetTime(f.c, t), OK);
            assert_eq!(f.completed_integrator_step(), OK);
        }
        assert_eq!(fmi3SetTime(f.c, 2.0 * s), ERROR);
        // SAFETY: a state of this instance.
        unsafe {
            assert_eq!(fmi3SetFMUState(f.c, state), OK);
            assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
        }
        assert_eq!(f.time(), s);
        assert_eq!(fmi3SetTime(f.c, s / 1.5), ERROR, "before the restored time");
        assert_eq!(fmi3SetTime(f.c, 2.0 * s), OK, "after the restored time");

        // After fmi3Reset and a new initialization only the start counts.
        assert_eq!(fmi3Reset(f.c), OK);
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        assert_eq!(f.update().0, OK);
        assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK);
        assert_eq!(fmi3SetTime(f.c, s / 6.0), OK, "{}", f.last_message());
    }
}

/// Found by these tests: a state saved in Event Mode by an instance with eventModeUsed = fmi3True
/// was accepted by fmi3DeserializeFMUState and fmi3SetFMUState of an instance with eventModeUsed
/// = fmi3False, which was then in Event Mode, where it can never be (FMI 3.0.2 §2.3.1, §4.2.1).
/// Now the blob is refused (fmi3Error naming eventModeUsed) and the instance stays in Step Mode;
/// an instance with event mode takes it, and a Step Mode state goes into either.
#[test]
fn an_event_mode_state_is_refused_without_event_mode() {
    let events = Interface::Cs {
        event_mode: true,
        early_return: false,
    };
    let both = Interface::Cs {
        event_mode: true,
        early_return: true,
    };
    let early = Interface::Cs {
        event_mode: false,
        early_return: true,
    };
    for model in models().filter(|m| m.has_event_mode()) {
        let blob = Fmu3::prepared(model, both, Event).serialized();
        let f = Fmu3::prepared(model, CS, Step);
        let mut state = null_mut();
        // SAFETY: blobs of the announced lengths, valid out-pointers, states of the instances.
        unsafe {
            assert_eq!(
                fmi3DeserializeFMUState(f.c, blob.as_ptr(), blob.len(), &mut state),
                ERROR,
                "an Event Mode state deserialized"
            );
            assert!(state.is_null());
            let phrase = "the serialized state is in EventMode, but this instance was instantiated with eventModeUsed = false";
            assert!(f.last_message().contains(phrase), "{}", f.last_message());
            assert_eq!(f.update().0, ERROR, "in Event Mode");
            assert_eq!(f.step(f.time(), model.step()).status, OK, "in Step Mode");

            let g = Fmu3::prepared(model, events, Step);
            assert_eq!(
                fmi3DeserializeFMUState(g.c, blob.as_ptr(), blob.len(), &mut state),
                OK
            );
            assert_eq!(fmi3SetFMUState(g.c, state), OK);
            assert_eq!(fmi3FreeFMUState(g.c, &mut state), OK);
            assert_eq!(g.update().0, OK, "restored into Event Mode");

            let step_blob = Fmu3::prepared(model, CS, Step).serialized();
            for interface in [events, both, early] {
                let h = Fmu3::prepared(model, interface, Step);
                assert_eq!(
                    fmi3DeserializeFMUState(h.c, step_blob.as_ptr(), step_blob.len(), &mut state),
                    OK,
                    "{interface:?}: {}",
                    h.last_message()
                );
                assert_eq!(fmi3SetFMUState(h.c, state), OK);
                assert_eq!(fmi3FreeFMUState(h.c, &mut state), OK);
                assert_eq!(h.step(h.time(), model.step()).status, OK, "{interface:?}");
            }
        }
    }
}

/// Found by these tests: the FMU's own rule (src/ffi/fmi3.rs: "Arguments and arrays of
/// [fmi3Boolean] are read here as bytes, so a value other than 0 or 1 from a buggy importer is an
/// error") held for loggingOn, toleranceDefined, stopTimeDefined, eventModeUsed,
/// earlyReturnAllowed and Boolean values, but noSetFMUStatePriorToCurrentPoint (fmi3DoStep,
/// fmi3CompletedIntegratorStep) and visible (instantiation) were ignored unread: the byte 2 was
/// accepted with fmi3OK. Now they are checked too: fmi3Error (nothing changed) or NULL, with the
/// argument named (the matrix has these cells; here the bytes 7 and 128, and 0 and 1 accepted).
#[test]
fn every_boolean_argument_is_checked() {
    let phrase = |byte: u8| {
        format!(
            "noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True, got the byte {byte}"
        )
    };
    for model in models() {
        let f = Fmu3::prepared(model, CS, Step);
        // Half a step: within the stop time `prepared` sets (one step for GearPairEnsemble).
        let h = model.step() / 2.0;
        let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
        let t = f.time();
        for byte in [7, 128] {
            // SAFETY: valid out-pointers.
            let status = unsafe {
                fmi3DoStep(
                    f.c,
                    t,
                    h,
                    byte,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
            };
            assert_eq!(status, ERROR, "fmi3DoStep with {byte}");
            assert!(
                f.last_message().contains(&phrase(byte)),
                "{}",
                f.last_message()
            );
            assert_eq!(f.time(), t);
        }
        assert_eq!(f.step(t, h).status, OK, "{model:?}: {}", f.last_message());
        if !model.has_model_exchange() {
            continue;
        }
        let me = Fmu3::prepared(model, Interface::Me, Continuous);
        for byte in [7, 128, 0, 1] {
            // SAFETY: valid out-pointers.
            let status =
                unsafe { fmi3CompletedIntegratorStep(me.c, byte, &mut event, &mut terminate) };
            assert_eq!(
                status,
                if byte <= 1 { OK } else { ERROR },
                "fmi3CompletedIntegratorStep with {byte}"
            );
        }
    }
}

/// Found by these tests: fmi3SetFloat32 with no value references (these models have no Float32
/// variables) was refused in Continuous-Time Mode with "not allowed in state ContinuousTimeMode",
/// while fmi3SetFloat64 was not. FMI 3.0.2 §3.2.1: in Continuous-Time Mode fmi3Set{VariableType}
/// is allowed for continuous inputs and states, which can be of type Float32 (the Reference FMUs'
/// MASK_fmi3SetFloat32 includes ContinuousTimeMode). Now fmi3SetFloat32 follows fmi3SetFloat64's
/// states: fine for no value references (in the allowed-call table), and refused for one because
/// there is no such variable (in the matrix).
#[test]
fn set_float32_is_allowed_in_continuous_time_mode() {
    for model in models().filter(|m| m.has_model_exchange()) {
        let f = Fmu3::prepared(model, Interface::Me, Continuous);
        // SAFETY: no value references, no values.
        assert_eq!(
            unsafe { fmi3SetFloat32(f.c, null(), 0, null(), 0) },
            OK,
            "{model:?}: {}",
            f.last_message()
        );
    }
}
