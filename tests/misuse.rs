//! The misuse matrix: every case is a call that an importer might make wrongly, in a given state.
//! Each must return the documented status, log a message naming the function and the problem,
//! leave every value as it was, and leave the instance usable.

mod common;

use common::*;
use gearpair::ffi::fmi2::*;
use std::ffi::{c_char, CString};
use std::ptr::{null, null_mut};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
}

struct Case {
    name: &'static str,
    phase: Phase,
    /// The wrong call; returns its status.
    call: fn(&Fmu) -> fmi2Status,
    /// Words the logged message must contain (after the function's name).
    message: &'static str,
}

fn prepared(phase: Phase) -> Fmu {
    let fmu = Fmu::new();
    // SAFETY: live instance; each call is legal in the state it is made in.
    {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, 100.0), 0);
        if phase == Phase::Instantiated {
            return fmu;
        }
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        if phase == Phase::Initialization {
            return fmu;
        }
        assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
        assert_eq!(fmi2DoStep(fmu.c, 0.0, 1.5, 1), 0);
        if phase == Phase::Terminated {
            assert_eq!(fmi2Terminate(fmu.c), 0);
        }
    }
    fmu
}

/// A legal call in each phase, to show the instance is still usable after the refusal.
fn still_usable(fmu: &Fmu, phase: Phase) {
    // SAFETY: live instance; legal calls.
    {
        match phase {
            Phase::Instantiated => assert_eq!(fmi2EnterInitializationMode(fmu.c), 0),
            Phase::Initialization => assert_eq!(fmi2ExitInitializationMode(fmu.c), 0),
            Phase::Stepping => assert_eq!(fmi2DoStep(fmu.c, 1.5, 1.0, 1), 0),
            Phase::Terminated => assert_eq!(fmi2Reset(fmu.c), 0),
        }
    }
}

macro_rules! case {
    ($phase:ident, $name:literal, $message:literal, |$fmu:ident| $call:expr) => {
        Case {
            name: $name,
            phase: Phase::$phase,
            // SAFETY: each call is deliberately wrong, but within what the FMU must survive:
            // NULL pointers, unknown references, bad values, wrong states.
            #[allow(unused_unsafe)]
            call: |$fmu: &Fmu| unsafe { $call },
            message: $message,
        }
    };
}

fn cases() -> Vec<Case> {
    vec![
        // ---- NULL pointers
        case!(Stepping, "fmi2GetReal", "vr is NULL", |f| fmi2GetReal(
            f.c,
            null(),
            1,
            &mut 0.0
        )),
        case!(Stepping, "fmi2GetReal", "value is NULL", |f| fmi2GetReal(
            f.c,
            &XI,
            1,
            null_mut()
        )),
        case!(Stepping, "fmi2SetReal", "vr is NULL", |f| fmi2SetReal(
            f.c,
            null(),
            1,
            &0.1
        )),
        case!(Stepping, "fmi2SetReal", "value is NULL", |f| fmi2SetReal(
            f.c,
            &XI,
            1,
            null()
        )),
        case!(Stepping, "fmi2GetInteger", "value is NULL", |f| {
            fmi2GetInteger(f.c, &8, 1, null_mut())
        }),
        case!(Initialization, "fmi2SetInteger", "value is NULL", |f| {
            fmi2SetInteger(f.c, &8, 1, null())
        }),
        case!(
            Stepping,
            "fmi2GetBoolean",
            "vr is NULL",
            |f| fmi2GetBoolean(f.c, null(), 1, &mut 0)
        ),
        case!(Initialization, "fmi2SetBoolean", "value is NULL", |f| {
            fmi2SetBoolean(f.c, &10, 1, null())
        }),
        case!(Stepping, "fmi2GetString", "value is NULL", |f| {
            fmi2GetString(f.c, &1, 1, null_mut())
        }),
        case!(Stepping, "fmi2SetDebugLogging", "categories is NULL", |f| {
            fmi2SetDebugLogging(f.c, 1, 2, null())
        }),
        case!(Stepping, "fmi2SetDebugLogging", "a category is NULL", |f| {
            fmi2SetDebugLogging(f.c, 1, 1, &null())
        }),
        case!(Stepping, "fmi2GetFMUstate", "FMUstate is NULL", |f| {
            fmi2GetFMUstate(f.c, null_mut())
        }),
        case!(Stepping, "fmi2SetFMUstate", "FMUstate is NULL", |f| {
            fmi2SetFMUstate(f.c, null_mut())
        }),
        case!(Stepping, "fmi2FreeFMUstate", "FMUstate is NULL", |f| {
            fmi2FreeFMUstate(f.c, null_mut())
        }),
        case!(
            Stepping,
            "fmi2SerializedFMUstateSize",
            "FMUstate is NULL",
            |f| fmi2SerializedFMUstateSize(f.c, null_mut(), &mut 0)
        ),
        case!(
            Stepping,
            "fmi2SerializedFMUstateSize",
            "size is NULL",
            |f| {
                let mut state = null_mut();
                fmi2GetFMUstate(f.c, &mut state);
                fmi2SerializedFMUstateSize(f.c, state, null_mut())
            }
        ),
        case!(
            Stepping,
            "fmi2SerializeFMUstate",
            "serializedState is NULL",
            |f| {
                let mut state = null_mut();
                fmi2GetFMUstate(f.c, &mut state);
                fmi2SerializeFMUstate(f.c, state, null_mut(), 4096)
            }
        ),
        case!(
            Stepping,
            "fmi2DeSerializeFMUstate",
            "serializedState is NULL",
            |f| fmi2DeSerializeFMUstate(f.c, null(), 100, &mut null_mut())
        ),
        case!(
            Stepping,
            "fmi2DeSerializeFMUstate",
            "FMUstate is NULL",
            |f| {
                let blob = f.serialized_state();
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), null_mut())
            }
        ),
        case!(Stepping, "fmi2GetRealStatus", "value is NULL", |f| {
            fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, null_mut())
        }),
        case!(Stepping, "fmi2GetBooleanStatus", "value is NULL", |f| {
            fmi2GetBooleanStatus(f.c, fmi2Terminated, null_mut())
        }),
        // ---- unknown or mistyped value references
        case!(Stepping, "fmi2GetReal", "unknown value reference 0", |f| {
            fmi2GetReal(f.c, &0, 1, &mut 0.0)
        }),
        case!(
            Stepping,
            "fmi2GetReal",
            "unknown value reference 4000000000",
            |f| fmi2GetReal(f.c, &4_000_000_000, 1, &mut 0.0)
        ),
        case!(
            Stepping,
            "fmi2GetInteger",
            "is xi (Real), not a Integer",
            |f| fmi2GetInteger(f.c, &XI, 1, &mut 0)
        ),
        case!(
            Initialization,
            "fmi2SetBoolean",
            "is xi (Real), not a Boolean",
            |f| fmi2SetBoolean(f.c, &XI, 1, &1)
        ),
        case!(
            Initialization,
            "fmi2SetReal",
            "is stepsPerPeriod (Integer), not a Real",
            |f| fmi2SetReal(f.c, &8, 1, &100.0)
        ),
        case!(Stepping, "fmi2SetString", "no String variables", |f| {
            fmi2SetString(f.c, &1, 1, &c"x".as_ptr())
        }),
        case!(Stepping, "fmi2GetReal", "unknown value reference 99", |f| {
            fmi2GetReal(f.c, [1, 99].as_ptr(), 2, [0.0; 2].as_mut_ptr())
        }),
        // ---- calls in a state where the standard forbids them
        case!(
            Instantiated,
            "fmi2DoStep",
            "not allowed in state Instantiated",
            |f| fmi2DoStep(f.c, 0.0, 1.0, 1)
        ),
        case!(
            Initialization,
            "fmi2DoStep",
            "not allowed in state InitializationMode",
            |f| fmi2DoStep(f.c, 0.0, 1.0, 1)
        ),
        case!(
            Terminated,
            "fmi2DoStep",
            "not allowed in state Terminated",
            |f| fmi2DoStep(f.c, 1.5, 1.0, 1)
        ),
        case!(
            Instantiated,
            "fmi2ExitInitializationMode",
            "not allowed in state Instantiated",
            |f| fmi2ExitInitializationMode(f.c)
        ),
        case!(
            Stepping,
            "fmi2EnterInitializationMode",
            "not allowed in state StepComplete",
            |f| fmi2EnterInitializationMode(f.c)
        ),
        case!(
            Initialization,
            "fmi2SetupExperiment",
            "not allowed in state InitializationMode",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Stepping,
            "fmi2SetupExperiment",
            "not allowed in state StepComplete",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0)
        ),
        case!(
            Instantiated,
            "fmi2Terminate",
            "not allowed in state Instantiated",
            |f| fmi2Terminate(f.c)
        ),
        case!(
            Terminated,
            "fmi2Terminate",
            "not allowed in state Terminated",
            |f| fmi2Terminate(f.c)
        ),
        case!(
            Stepping,
            "fmi2SetReal",
            "cannot set x: it is an output whose start value",
            |f| fmi2SetReal(f.c, &X, 1, &0.2)
        ),
        case!(
            Stepping,
            "fmi2SetReal",
            "cannot set omega: it is a Fixed parameter",
            |f| fmi2SetReal(f.c, &OMEGA, 1, &2.0)
        ),
        case!(
            Stepping,
            "fmi2SetInteger",
            "cannot set stepsPerPeriod: it is a Fixed parameter",
            |f| fmi2SetInteger(f.c, &8, 1, &100)
        ),
        case!(
            Stepping,
            "fmi2SetBoolean",
            "cannot set locateContacts: it is a Fixed parameter",
            |f| fmi2SetBoolean(f.c, &10, 1, &0)
        ),
        case!(
            Terminated,
            "fmi2SetReal",
            "not allowed in state Terminated",
            |f| fmi2SetReal(f.c, &XI, 1, &0.1)
        ),
        case!(
            Initialization,
            "fmi2SetReal",
            "cannot set a: it is calculated by the model",
            |f| fmi2SetReal(f.c, &14, 1, &0.1)
        ),
        case!(
            Instantiated,
            "fmi2GetRealStatus",
            "not allowed in state Instantiated",
            |f| fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut 0.0)
        ),
        // ---- bad values
        case!(Stepping, "fmi2SetReal", "xi must be finite", |f| {
            fmi2SetReal(f.c, &XI, 1, &f64::NAN)
        }),
        case!(
            Stepping,
            "fmi2SetReal",
            "xi = -0.1 is below its minimum 0",
            |f| fmi2SetReal(f.c, &XI, 1, &-0.1)
        ),
        case!(
            Stepping,
            "fmi2SetReal",
            "b = -1 is below its minimum 0",
            |f| fmi2SetReal(f.c, &B, 1, &-1.0)
        ),
        case!(
            Stepping,
            "fmi2SetReal",
            "eps = 1 is above its maximum 0.999",
            |f| fmi2SetReal(f.c, &2, 1, &1.0)
        ),
        case!(Stepping, "fmi2SetReal", "Fm must be finite", |f| {
            fmi2SetReal(f.c, &4, 1, &f64::INFINITY)
        }),
        case!(Stepping, "fmi2SetReal", "Fext must be finite", |f| {
            fmi2SetReal(f.c, &11, 1, &f64::NAN)
        }),
        case!(Stepping, "fmi2SetReal", "xi must be finite", |f| {
            fmi2SetReal(f.c, [1, 2].as_ptr(), 2, [f64::NAN, 0.2].as_ptr())
        }),
        case!(
            Initialization,
            "fmi2SetInteger",
            "stepsPerPeriod = 0 is below its minimum 1",
            |f| fmi2SetInteger(f.c, &8, 1, &0)
        ),
        case!(
            Initialization,
            "fmi2SetInteger",
            "stepsPerPeriod = 1000000 is above its maximum",
            |f| fmi2SetInteger(f.c, &8, 1, &1_000_000)
        ),
        case!(
            Initialization,
            "fmi2SetBoolean",
            "locateContacts must be fmi2False (0) or fmi2True (1), got 2",
            |f| fmi2SetBoolean(f.c, &10, 1, &2)
        ),
        case!(
            Initialization,
            "fmi2SetReal",
            "omega = 0 is below its minimum",
            |f| fmi2SetReal(f.c, &OMEGA, 1, &0.0)
        ),
        case!(Initialization, "fmi2SetReal", "x must be finite", |f| {
            fmi2SetReal(f.c, &X, 1, &f64::NEG_INFINITY)
        }),
        case!(
            Instantiated,
            "fmi2SetupExperiment",
            "startTime must be finite",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, f64::NAN, 0, 0.0)
        ),
        case!(
            Instantiated,
            "fmi2SetupExperiment",
            "must be a number not before startTime",
            |f| fmi2SetupExperiment(f.c, 0, 0.0, 5.0, 1, 1.0)
        ),
        case!(
            Instantiated,
            "fmi2SetupExperiment",
            "tolerance must be positive",
            |f| fmi2SetupExperiment(f.c, 1, -1.0, 0.0, 0, 0.0)
        ),
        // ---- communication steps
        case!(
            Stepping,
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got -1",
            |f| fmi2DoStep(f.c, 1.5, -1.0, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got 0",
            |f| fmi2DoStep(f.c, 1.5, 0.0, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got NaN",
            |f| fmi2DoStep(f.c, 1.5, f64::NAN, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "communicationStepSize must be positive and finite, got inf",
            |f| fmi2DoStep(f.c, 1.5, f64::INFINITY, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "currentCommunicationPoint 1.4 does not match the instance time 1.5",
            |f| fmi2DoStep(f.c, 1.4, 1.0, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "currentCommunicationPoint NaN does not match",
            |f| fmi2DoStep(f.c, f64::NAN, 1.0, 1)
        ),
        case!(
            Stepping,
            "fmi2DoStep",
            "after stopTime 100",
            |f| fmi2DoStep(f.c, 1.5, 200.0, 1)
        ),
        // ---- FMU states
        case!(
            Stepping,
            "fmi2SetFMUstate",
            "not created by this instance",
            |f| fmi2SetFMUstate(f.c, 0x1000 as fmi2FMUstate)
        ),
        case!(
            Stepping,
            "fmi2SetFMUstate",
            "not created by this instance",
            |f| {
                let other = Fmu::stepping(&[]);
                let mut state = null_mut();
                fmi2GetFMUstate(other.c, &mut state);
                fmi2SetFMUstate(f.c, state)
            }
        ),
        case!(Stepping, "fmi2SetFMUstate", "already freed", |f| {
            let mut state = null_mut();
            fmi2GetFMUstate(f.c, &mut state);
            let handle = state;
            fmi2FreeFMUstate(f.c, &mut state);
            fmi2SetFMUstate(f.c, handle)
        }),
        case!(Stepping, "fmi2FreeFMUstate", "already freed", |f| {
            let mut state = null_mut();
            fmi2GetFMUstate(f.c, &mut state);
            let mut copy = state;
            fmi2FreeFMUstate(f.c, &mut state);
            fmi2FreeFMUstate(f.c, &mut copy)
        }),
        case!(
            Stepping,
            "fmi2SerializeFMUstate",
            "smaller than the serialized state",
            |f| {
                let mut state = null_mut();
                fmi2GetFMUstate(f.c, &mut state);
                let mut buffer = [0 as c_char; 16];
                fmi2SerializeFMUstate(f.c, state, buffer.as_mut_ptr(), buffer.len())
            }
        ),
        case!(Stepping, "fmi2DeSerializeFMUstate", "truncated", |f| {
            let blob = f.serialized_state();
            let mut state = null_mut();
            fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len() - 9, &mut state)
        }),
        case!(
            Stepping,
            "fmi2DeSerializeFMUstate",
            "checksum mismatch",
            |f| {
                let mut blob = f.serialized_state();
                blob[40] ^= 1;
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Stepping,
            "fmi2DeSerializeFMUstate",
            "format version 7",
            |f| {
                let mut blob = f.serialized_state();
                blob[8] = 7;
                reseal(&mut blob);
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(
            Stepping,
            "fmi2DeSerializeFMUstate",
            "belongs to another model",
            |f| {
                let mut blob = f.serialized_state();
                blob[17] ^= 0x04; // a character of the GUID
                reseal(&mut blob);
                fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.len(), &mut null_mut())
            }
        ),
        case!(Stepping, "fmi2DeSerializeFMUstate", "too short", |f| {
            fmi2DeSerializeFMUstate(f.c, [0 as c_char; 4].as_ptr(), 0, &mut null_mut())
        }),
        case!(Stepping, "fmi2DeSerializeFMUstate", "bad magic", |f| {
            let blob = CString::new("this is not a GearPair state at all").unwrap();
            fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), blob.as_bytes().len(), &mut null_mut())
        }),
        // ---- unsupported functions and other status queries
        case!(
            Stepping,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative",
            |f| fmi2GetDirectionalDerivative(f.c, &X, 1, &XI, 1, &1.0, &mut 0.0)
        ),
        case!(
            Stepping,
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs",
            |f| fmi2SetRealInputDerivatives(f.c, &11, 1, &1, &1.0)
        ),
        case!(
            Stepping,
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder",
            |f| fmi2GetRealOutputDerivatives(f.c, &X, 1, &1, &mut 0.0)
        ),
        case!(Stepping, "fmi2CancelStep", "no step is in progress", |f| {
            fmi2CancelStep(f.c)
        }),
        case!(
            Stepping,
            "fmi2GetStatus",
            "never returns fmi2Pending",
            |f| fmi2GetStatus(f.c, fmi2DoStepStatus, &mut 0)
        ),
        case!(
            Stepping,
            "fmi2GetIntegerStatus",
            "only fmi2LastSuccessfulTime (Real)",
            |f| fmi2GetIntegerStatus(f.c, fmi2LastSuccessfulTime, &mut 0)
        ),
        case!(Stepping, "fmi2GetStringStatus", "fmi2Pending", |f| {
            fmi2GetStringStatus(f.c, fmi2PendingStatus, &mut null())
        }),
        case!(
            Stepping,
            "fmi2GetRealStatus",
            "only fmi2LastSuccessfulTime (Real)",
            |f| fmi2GetRealStatus(f.c, fmi2Terminated, &mut 0.0)
        ),
        case!(
            Stepping,
            "fmi2GetBooleanStatus",
            "only fmi2LastSuccessfulTime (Real)",
            |f| fmi2GetBooleanStatus(f.c, fmi2DoStepStatus, &mut 0)
        ),
        case!(
            Stepping,
            "fmi2SetDebugLogging",
            "unknown log category \"logEverything\"",
            |f| fmi2SetDebugLogging(f.c, 1, 1, &c"logEverything".as_ptr())
        ),
    ]
}

#[test]
fn every_misuse_is_refused_and_changes_nothing() {
    let cases = cases();
    assert!(cases.len() >= 40, "the matrix has {} cases", cases.len());
    common::report("misuse (FMI 2.0 CS)", "misuse cases refused", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let fmu = prepared(case.phase);
        let before = fmu.all_values();
        let logged_before = fmu.log_len();
        let status = (case.call)(&fmu);
        let log = fmu.log.lock().unwrap().clone();
        let expected_prefix = format!("{}: ", case.name);
        let message = log
            .get(logged_before..)
            .and_then(|new| new.iter().find(|(_, _, m)| m.starts_with(&expected_prefix)))
            .map(|(s, _, m)| (*s, m.clone()));
        let ok = status == 3
            && message
                .as_ref()
                .is_some_and(|(s, m)| *s == 3 && m.contains(case.message))
            && fmu.all_values() == before;
        if !ok {
            failures.push(format!(
                "{} in {:?}: status {status}, message {message:?}, expected \"{}\"{}",
                case.name,
                case.phase,
                case.message,
                if fmu.all_values() == before {
                    ""
                } else {
                    ", VALUES CHANGED"
                }
            ));
            continue;
        }
        still_usable(&fmu, case.phase);
    }
    assert!(
        failures.is_empty(),
        "{} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn instantiate_refuses_null_arguments() {
    let guid = CString::new(guid()).unwrap();
    let fmu = Fmu::new();
    let callbacks: *const fmi2CallbackFunctions = fmu._callbacks_for_tests();
    // SAFETY: NULL name / GUID / callbacks are what is tested; the rest is valid.
    unsafe {
        assert!(fmi2Instantiate(null(), 1, guid.as_ptr(), null(), callbacks, 0, 0).is_null());
        assert!(fmi2Instantiate(c"n".as_ptr(), 1, null(), null(), callbacks, 0, 0).is_null());
        assert!(fmi2Instantiate(c"n".as_ptr(), 1, guid.as_ptr(), null(), null(), 0, 0).is_null());
    }
    let log = fmu.log.lock().unwrap();
    assert!(log
        .iter()
        .any(|(_, _, m)| m == "fmi2Instantiate: instanceName is NULL"));
    assert!(log
        .iter()
        .any(|(_, _, m)| m == "fmi2Instantiate: fmuGUID is NULL"));
}

#[test]
fn reset_works_in_every_state_and_free_null_is_harmless() {
    for phase in [
        Phase::Instantiated,
        Phase::Initialization,
        Phase::Stepping,
        Phase::Terminated,
    ] {
        let fmu = prepared(phase);
        // SAFETY: live instance.
        assert_eq!({ fmi2Reset(fmu.c) }, 0, "{phase:?}");
        assert_eq!(fmu.all_values(), Fmu::new().all_values(), "{phase:?}");
    }
    // SAFETY: NULL is explicitly allowed.
    fmi2FreeInstance(null_mut());
}
