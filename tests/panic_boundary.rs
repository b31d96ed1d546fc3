//! A panic inside any entry point becomes fmi2Fatal with a log message, never an abort; the
//! instance then refuses everything but fmi2FreeInstance. Needs the test-only fault hook:
//! `cargo test --features fault-injection --test panic_boundary`.
#![cfg(feature = "fault-injection")]

mod common;

use common::*;
use gearpair::ffi::fmi2::*;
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
            "fmi2EnterEventMode" => fmi2EnterEventMode(fmu.c),
            "fmi2NewDiscreteStates" => {
                let mut info = fmi2EventInfo::default();
                fmi2NewDiscreteStates(fmu.c, &mut info)
            }
            "fmi2EnterContinuousTimeMode" => fmi2EnterContinuousTimeMode(fmu.c),
            "fmi2CompletedIntegratorStep" => {
                let (mut enter, mut terminate) = (0, 0);
                fmi2CompletedIntegratorStep(fmu.c, 1, &mut enter, &mut terminate)
            }
            "fmi2SetTime" => fmi2SetTime(fmu.c, 0.5),
            "fmi2SetContinuousStates" => fmi2SetContinuousStates(fmu.c, [0.0; 4].as_ptr(), 4),
            "fmi2GetDerivatives" => fmi2GetDerivatives(fmu.c, [0.0; 4].as_mut_ptr(), 4),
            "fmi2GetEventIndicators" => fmi2GetEventIndicators(fmu.c, [0.0; 2].as_mut_ptr(), 2),
            "fmi2GetContinuousStates" => fmi2GetContinuousStates(fmu.c, [0.0; 4].as_mut_ptr(), 4),
            "fmi2GetNominalsOfContinuousStates" => {
                fmi2GetNominalsOfContinuousStates(fmu.c, [0.0; 4].as_mut_ptr(), 4)
            }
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

/// The Model Exchange functions, called on a Model Exchange instance.
const MODEL_EXCHANGE: [&str; 10] = [
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];

/// A Model Exchange instance in event mode.
fn exchanging() -> Fmu {
    let fmu = Fmu::instantiate_with(&guid(), fmi2ModelExchange);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    fmu
}

/// The one test of this binary, so that the process-wide fault switch cannot reach another test.
#[test]
fn a_panic_in_any_entry_point_becomes_fatal() {
    let printed = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counter = printed.clone();
    // Panics inside the FMU's calls never reach this hook: they go to the logger only.
    std::panic::set_hook(Box::new(move |_| {
        counter.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }));
    let cases = WITH_INSTANCE
        .iter()
        .map(|f| (*f, false))
        .chain(MODEL_EXCHANGE.iter().map(|f| (*f, true)));
    for (function, exchange) in cases {
        let fmu = if exchange {
            exchanging()
        } else {
            Fmu::stepping(&[])
        };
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
        let expected = format!(
            "{function}: internal error, the instance is unusable: fault injected into {function} at "
        );
        assert!(message.starts_with(&expected), "{message}");
        // Unusable from now on: every other call is refused as fatal, and freeing still works.
        assert_eq!(fmi2Reset(fmu.c), 4, "after a panic in {function}");
        assert!(fmu.last_error_any().contains("only freeing it is allowed"));
    }
    assert_eq!(
        printed.load(std::sync::atomic::Ordering::SeqCst),
        0,
        "a panic inside the FMU was printed by the host's panic hook"
    );

    // fmi2Instantiate: the panic is caught and NULL returned.
    std::env::set_var("GEARPAIR_PANIC_IN", "fmi2Instantiate");
    let fmu = Fmu::instantiate_with(&guid(), fmi2CoSimulation);
    std::env::remove_var("GEARPAIR_PANIC_IN");
    assert!(fmu.c.is_null());

    // fmi2FreeInstance: the panic is caught and returns; the fault fires before anything is
    // freed, so the drop of `fmu` below frees the instance for real.
    let fmu = Fmu::new();
    std::env::set_var("GEARPAIR_PANIC_IN", "fmi2FreeInstance");
    fmi2FreeInstance(fmu.c);
    std::env::remove_var("GEARPAIR_PANIC_IN");
    let _ = std::panic::take_hook();
}
