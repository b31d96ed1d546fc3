//! A panic inside any entry point becomes fmi2Fatal with a log message, never an abort; the
//! instance then refuses everything but fmi2FreeInstance. Needs the test-only fault hook:
//! `cargo test --features fault-injection --test panic_boundary`.
#![cfg(feature = "fault-injection")]

mod common;

use common::*;
use gearpair::fmi2::*;
use std::ptr::{null, null_mut};

/// Every entry point that takes an instance, called with arguments that would otherwise succeed
/// or fail cleanly.
fn call(fmu: &Fmu, function: &str) -> fmi2Status {
    let mut real = 0.0;
    let mut integer = 0;
    let mut state: fmi2FMUstate = null_mut();
    let mut size = 0usize;
    // SAFETY: valid pointers throughout; the instance is live.
    unsafe {
        match function {
            "fmi2SetDebugLogging" => fmi2SetDebugLogging(fmu.c, 1, 0, null()),
            "fmi2SetupExperiment" => fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2EnterInitializationMode" => fmi2EnterInitializationMode(fmu.c),
            "fmi2ExitInitializationMode" => fmi2ExitInitializationMode(fmu.c),
            "fmi2Terminate" => fmi2Terminate(fmu.c),
            "fmi2Reset" => fmi2Reset(fmu.c),
            "fmi2GetReal" => fmi2GetReal(fmu.c, &XI, 1, &mut real),
            "fmi2GetInteger" => fmi2GetInteger(fmu.c, &8, 1, &mut integer),
            "fmi2GetBoolean" => fmi2GetBoolean(fmu.c, &10, 1, &mut integer),
            "fmi2GetString" => fmi2GetString(fmu.c, null(), 0, null_mut()),
            "fmi2SetReal" => fmi2SetReal(fmu.c, &XI, 1, &0.1),
            "fmi2SetInteger" => fmi2SetInteger(fmu.c, null(), 0, null()),
            "fmi2SetBoolean" => fmi2SetBoolean(fmu.c, null(), 0, null()),
            "fmi2SetString" => fmi2SetString(fmu.c, null(), 0, null()),
            "fmi2GetFMUstate" => fmi2GetFMUstate(fmu.c, &mut state),
            "fmi2SetFMUstate" => fmi2SetFMUstate(fmu.c, state),
            "fmi2FreeFMUstate" => fmi2FreeFMUstate(fmu.c, &mut state),
            "fmi2SerializedFMUstateSize" => fmi2SerializedFMUstateSize(fmu.c, state, &mut size),
            "fmi2SerializeFMUstate" => fmi2SerializeFMUstate(fmu.c, state, null_mut(), 0),
            "fmi2DeSerializeFMUstate" => fmi2DeSerializeFMUstate(fmu.c, null(), 0, &mut state),
            "fmi2GetDirectionalDerivative" => {
                fmi2GetDirectionalDerivative(fmu.c, null(), 0, null(), 0, null(), null_mut())
            }
            "fmi2SetRealInputDerivatives" => {
                fmi2SetRealInputDerivatives(fmu.c, null(), 0, null(), null())
            }
            "fmi2GetRealOutputDerivatives" => {
                fmi2GetRealOutputDerivatives(fmu.c, null(), 0, null(), null_mut())
            }
            "fmi2DoStep" => fmi2DoStep(fmu.c, 0.0, 1.0, 1),
            "fmi2CancelStep" => fmi2CancelStep(fmu.c),
            "fmi2GetStatus" => fmi2GetStatus(fmu.c, fmi2DoStepStatus, &mut integer),
            "fmi2GetRealStatus" => fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut real),
            "fmi2GetIntegerStatus" => fmi2GetIntegerStatus(fmu.c, 0, &mut integer),
            "fmi2GetBooleanStatus" => fmi2GetBooleanStatus(fmu.c, fmi2Terminated, &mut integer),
            "fmi2GetStringStatus" => fmi2GetStringStatus(fmu.c, fmi2PendingStatus, &mut null()),
            other => panic!("no call for {other}"),
        }
    }
}

const WITH_INSTANCE: [&str; 30] = [
    "fmi2SetDebugLogging",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// The one test of this binary, so that the process-wide fault switch cannot reach another test.
#[test]
fn a_panic_in_any_entry_point_becomes_fatal() {
    std::panic::set_hook(Box::new(|_| {})); // keep the output readable
    for function in WITH_INSTANCE {
        let fmu = Fmu::stepping(&[]);
        std::env::set_var("GEARPAIR_PANIC_IN", function);
        let status = call(&fmu, function);
        std::env::remove_var("GEARPAIR_PANIC_IN");
        assert_eq!(status, 4, "{function} returns fmi2Fatal");
        let (level, message) = {
            let log = fmu.log.lock().unwrap();
            let (level, _, message) = log.last().cloned().expect("a log line");
            (level, message)
        };
        assert_eq!(level, 4, "{function}: logged as fmi2Fatal");
        assert_eq!(
            message,
            format!("{function}: internal error, the instance is unusable: fault injected into {function}")
        );
        // Unusable from now on: every other call is refused as fatal, and freeing still works.
        assert_eq!(fmu.step(0.0, 1.0), 4, "after a panic in {function}");
        assert!(fmu
            .last_error_any()
            .contains("only fmi2FreeInstance is allowed"));
    }

    // fmi2Instantiate: the panic is caught and NULL returned.
    std::env::set_var("GEARPAIR_PANIC_IN", "fmi2Instantiate");
    let fmu = Fmu::instantiate_with(&guid(), fmi2CoSimulation);
    std::env::remove_var("GEARPAIR_PANIC_IN");
    assert!(fmu.c.is_null());

    // fmi2FreeInstance: the panic is caught and returns; the fault fires before anything is
    // freed, so the drop of `fmu` below frees the instance for real.
    let fmu = Fmu::new();
    std::env::set_var("GEARPAIR_PANIC_IN", "fmi2FreeInstance");
    // SAFETY: a live instance.
    unsafe { fmi2FreeInstance(fmu.c) };
    std::env::remove_var("GEARPAIR_PANIC_IN");
    let _ = std::panic::take_hook();
}
