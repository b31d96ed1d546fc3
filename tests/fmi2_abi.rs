//! Drives the exported FMI 2.0 functions in-process, as an importer would: life cycle, values,
//! stepping, FMU states, logging and the refusal of misuse.

mod common;

use common::*;
use gearpair::ffi::fmi2::*;
use std::ffi::{c_char, CStr, CString};

#[test]
fn version_and_platform() {
    // SAFETY: static strings.
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(
            CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(),
            "default"
        );
    }
}

#[test]
fn instantiate_refuses_wrong_guid_type_and_null_callbacks() {
    let fmu = Fmu::instantiate_with("{00000000-0000-0000-0000-000000000000}", fmi2CoSimulation);
    assert!(fmu.c.is_null());
    assert!(fmu.last_error().contains("fmi2Instantiate: fmuGUID"));
    let fmu = Fmu::instantiate_with(&guid(), 2);
    assert!(fmu.c.is_null());
    assert!(fmu
        .last_error()
        .contains("neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"));
    let fmu = Fmu::instantiate_with(&guid(), fmi2ModelExchange);
    assert!(!fmu.c.is_null(), "Model Exchange is served too");
    let guid = CString::new(guid()).unwrap();
    // SAFETY: NULL callbacks is exactly what is tested.
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    // SAFETY: freeing NULL must be harmless.
    fmi2FreeInstance(std::ptr::null_mut());
}

#[test]
fn a_light_load_period_two_orbit_through_the_abi() {
    let fmu = Fmu::stepping(&[(XI, 0.16), (FH, 0.3)]);
    for k in 0..300 {
        assert_eq!(fmu.step(k as f64 * PERIOD, PERIOD), 0);
    }
    let x = |fmu: &Fmu, k: usize| {
        assert_eq!(fmu.step(k as f64 * PERIOD, PERIOD), 0);
        fmu.real(X)
    };
    let (x1, x2, x3) = (x(&fmu, 300), x(&fmu, 301), x(&fmu, 302));
    assert!((x1 - x3).abs() < 1e-9, "period 2 returns: {x1} {x3}");
    assert!((x1 - x2).abs() > 0.1, "but not period 1: {x1} {x2}");
}

#[test]
fn grid_aligned_results_do_not_depend_on_the_communication_step() {
    let params = [(XI, 0.05), (FH, 0.3)];
    let one = Fmu::stepping(&params);
    assert_eq!(one.step(0.0, 10.0 * PERIOD), 0);
    let ten = Fmu::stepping(&params);
    for k in 0..10 {
        assert_eq!(ten.step(k as f64 * PERIOD, PERIOD), 0);
    }
    let many = Fmu::stepping(&params);
    let h = PERIOD / 200.0;
    let mut t = 0.0;
    for k in 1..=2000 {
        assert_eq!(many.step(t, h), 0);
        t = k as f64 * h; // the master's clock, computed as masters do
    }
    assert_eq!(one.bits(), ten.bits());
    assert_eq!(one.bits(), many.bits());
}

#[test]
fn fmu_states_restore_and_serialize_bit_for_bit() {
    let fmu = Fmu::stepping(&[(XI, 0.05), (FH, 0.3)]);
    assert_eq!(fmu.step(0.0, 7.3 * PERIOD), 0);
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: state is a valid out-pointer.
    assert_eq!(unsafe { fmi2GetFMUstate(fmu.c, &mut state) }, 0);
    assert_eq!(fmu.step(7.3 * PERIOD, 5.0 * PERIOD), 0);
    let expected = fmu.bits();

    // Restore in the same instance.
    // SAFETY: state came from this instance.
    assert_eq!({ fmi2SetFMUstate(fmu.c, state) }, 0);
    assert_eq!(fmu.step(7.3 * PERIOD, 5.0 * PERIOD), 0);
    assert_eq!(fmu.bits(), expected);

    // Serialize, restore in a fresh instance.
    let mut size = 0usize;
    // SAFETY: valid out-pointers and a buffer of the announced size.
    let blob = unsafe {
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, state, &mut size), 0);
        let mut blob = vec![0 as c_char; size];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, state, blob.as_mut_ptr(), size),
            0
        );
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), 0);
        assert!(state.is_null());
        blob
    };
    let fresh = Fmu::new();
    let mut restored: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: blob holds `size` bytes; restored is a valid out-pointer.
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(fresh.c, blob.as_ptr(), size, &mut restored),
            0
        );
        assert_eq!(fmi2SetFMUstate(fresh.c, restored), 0);
    }
    assert_eq!(fresh.step(7.3 * PERIOD, 5.0 * PERIOD), 0);
    assert_eq!(fresh.bits(), expected);

    // A corrupted blob is refused and changes nothing.
    let mut corrupted = blob.clone();
    corrupted[size / 2] ^= 0x10;
    let before = fresh.bits();
    // SAFETY: as above.
    let status =
        unsafe { fmi2DeSerializeFMUstate(fresh.c, corrupted.as_ptr(), size, &mut restored) };
    assert_eq!(status, 3);
    assert!(fresh
        .last_error()
        .contains("fmi2DeSerializeFMUstate: the serialized state is corrupted"));
    assert_eq!(fresh.bits(), before);
}

#[test]
fn misuse_is_refused_with_a_message_naming_the_function() {
    let fmu = Fmu::new();
    // SAFETY: the pointers are either valid or deliberately NULL with a non-zero count.
    unsafe {
        assert_eq!(fmi2DoStep(fmu.c, 0.0, 1.0, 0), 3);
        assert!(fmu
            .last_error()
            .starts_with("fmi2DoStep: not allowed in state Instantiated"));
        let mut value = 0.0;
        assert_eq!(fmi2GetReal(fmu.c, std::ptr::null(), 1, &mut value), 3);
        assert!(fmu.last_error().contains("fmi2GetReal: vr is NULL"));
        assert_eq!(fmi2GetReal(fmu.c, &999, 1, &mut value), 3);
        assert!(fmu.last_error().contains("unknown value reference 999"));
        assert_eq!(fmi2SetReal(fmu.c, &XI, 1, &f64::NAN), 3);
        assert!(fmu.last_error().contains("xi must be finite"));
        assert_eq!(fmi2SetReal(fmu.c, &B, 1, &-1.0), 3);
        assert_eq!(fmi2SetInteger(fmu.c, &STEPS_PER_PERIOD, 1, &0), 3);
        assert_eq!(fmi2SetBoolean(fmu.c, &LOCATE, 1, &7), 3);
        let category = c"%s%n%s";
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 1, &category.as_ptr()), 3);
        assert!(fmu.last_error().contains("unknown log category \"%s%n%s\""));
        assert_eq!(
            fmi2GetDirectionalDerivative(fmu.c, &X, 1, &XI, 1, &1.0, &mut value),
            3
        );
        assert!(fmu.last_error().contains("providesDirectionalDerivative"));
        assert_eq!(fmi2CancelStep(fmu.c), 3);
        // Not a handle of this library at all (handles carry a per-load tag: >= 2^40).
        assert_eq!(fmi2SetFMUstate(fmu.c, 0x1234 as fmi2FMUstate), 3);
        assert!(fmu
            .last_error()
            .contains("FMUstate 0x1234 was not made by this FMU"));
        assert_eq!(fmi2Terminate(fmu.c), 3);
        // NULL instance: refused, nothing to log to.
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1.0, 0), 3);
    }
    assert_eq!(fmu.real(XI), 0.05, "refused calls keep the previous values");

    let fmu = Fmu::stepping(&[]);
    for (t, h, what) in [
        (0.0, -1.0, "positive"),
        (0.0, 0.0, "positive"),
        (0.0, f64::NAN, "positive"),
        (0.0, f64::INFINITY, "positive"),
        (1.0, 1.0, "does not match"),
    ] {
        assert_eq!(fmu.step(t, h), 3);
        assert!(fmu.last_error().contains(what), "{t} {h}");
    }
    assert_eq!(fmu.set_real(OMEGA, 2.0), 3);
    assert!(fmu
        .last_error()
        .contains("cannot set omega: it is a Fixed parameter"));
    assert_eq!(fmu.step(0.0, 1.0), 0, "still usable after refused calls");
}

#[test]
fn reset_gives_a_fresh_instance() {
    let fmu = Fmu::stepping(&[(XI, 0.1)]);
    assert_eq!(fmu.step(0.0, 3.0), 0);
    // SAFETY: live instance.
    {
        assert_eq!(fmi2Reset(fmu.c), 0);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    }
    assert_eq!(fmu.real(XI), 0.05);
    assert_eq!(fmu.real(X), 0.0);
    // SAFETY: live instance.
    assert_eq!({ fmi2ExitInitializationMode(fmu.c) }, 0);
    assert_eq!(fmu.step(0.0, 3.0), 0);
    let fresh = Fmu::stepping(&[]);
    assert_eq!(fresh.step(0.0, 3.0), 0);
    assert_eq!(fmu.bits(), fresh.bits());
}

#[test]
fn instances_in_threads_match_a_serial_run() {
    let run = |xi: f64| {
        let fmu = Fmu::stepping(&[(XI, xi)]);
        assert_eq!(fmu.step(0.0, 50.0 * PERIOD), 0);
        fmu.bits()
    };
    let xis: Vec<f64> = (0..8).map(|i| 0.02 + 0.02 * i as f64).collect();
    let serial: Vec<_> = xis.iter().map(|&xi| run(xi)).collect();
    let threaded: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = xis.iter().map(|&xi| scope.spawn(move || run(xi))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(serial, threaded);
}

#[test]
fn status_queries() {
    let fmu = Fmu::stepping(&[]);
    assert_eq!(fmu.step(0.0, 2.5), 0);
    let mut time = 0.0;
    let mut terminated = 1;
    // SAFETY: valid out-pointers.
    unsafe {
        assert_eq!(
            fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut time),
            0
        );
        assert_eq!(
            fmi2GetBooleanStatus(fmu.c, fmi2Terminated, &mut terminated),
            0
        );
        let mut status = 0;
        assert_eq!(fmi2GetStatus(fmu.c, fmi2DoStepStatus, &mut status), 3);
    }
    assert_eq!(time, 2.5);
    assert_eq!(terminated, 0);
}

#[test]
fn every_model_of_the_library_instantiates_by_its_guid() {
    for model in gearpair::served::MODELS {
        let guid = gearpair::fmi2::model_description::guid(&model.info);
        let fmu = Fmu::instantiate_with(&guid, fmi2CoSimulation);
        assert!(
            !fmu.c.is_null(),
            "{}: {}",
            model.info.identifier,
            fmu.last_error()
        );
        // SAFETY: live instance.
        {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
            assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
        }
        assert_eq!(fmu.step(0.0, 1e-3), 0, "{}", model.info.identifier);
    }
}
