//! Shared by the integration tests: an FMU instance driven through the exported C functions,
//! with a logger that records every message.
#![allow(dead_code)]

use gearpair::ffi::fmi2::*;

/// The GearPair model's GUID.
pub fn guid() -> String {
    gearpair::served::fmi2_guids()[0].clone()
}
use std::ffi::{c_void, CStr, CString};
use std::sync::Mutex;

/// Log lines received by the test logger: (status, category, message).
pub type Log = Mutex<Vec<(i32, String, String)>>;

/// The logger, defined with the fixed arguments that the FMU passes ("%s" and one string).
extern "C" fn record(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    message: fmi2String,
) {
    // SAFETY: env is the &Log passed to fmi2Instantiate; the strings are NUL-terminated.
    let (log, category, format, message) = unsafe {
        (
            &*(env as *const Log),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(format).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    assert_eq!(
        format, "%s",
        "messages must be passed as an argument, never as the format"
    );
    log.lock().unwrap().push((status, category, message));
}

pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
    _callbacks: Box<fmi2CallbackFunctions>,
}

pub const XI: u32 = 1;
pub const B: u32 = 3;
pub const FH: u32 = 5;
pub const OMEGA: u32 = 6;
pub const STEPS_PER_PERIOD: u32 = 8;
pub const LOCATE: u32 = 10;
pub const X: u32 = 12;
pub const V: u32 = 13;
pub const LYAPUNOV: u32 = 17;
pub const PERIOD: f64 = std::f64::consts::TAU;

impl Fmu {
    pub fn instantiate_with(guid: &str, fmu_type: fmi2Type) -> Fmu {
        let log: Box<Log> = Box::default();
        // SAFETY (x86_64 System V and AArch64 Linux): a variadic call passes the first six
        // integer/pointer arguments exactly as a fixed-argument call does, so a logger defined
        // with those six fixed arguments receives them correctly (fmpy does the same in Python).
        let logger: fmi2CallbackLogger = unsafe {
            std::mem::transmute::<
                extern "C" fn(
                    fmi2ComponentEnvironment,
                    fmi2String,
                    fmi2Status,
                    fmi2String,
                    fmi2String,
                    fmi2String,
                ),
                fmi2CallbackLogger,
            >(record)
        };
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const Log as *mut c_void,
        });
        let name = CString::new("test instance").unwrap();
        let guid = CString::new(guid).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                c"file:///tmp/Gear%20Pair/resources".as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        Fmu {
            c,
            log,
            _callbacks: callbacks,
        }
    }

    pub fn new() -> Fmu {
        let fmu = Fmu::instantiate_with(&guid(), fmi2CoSimulation);
        assert!(!fmu.c.is_null());
        fmu
    }

    pub fn stepping(params: &[(u32, f64)]) -> Fmu {
        let fmu = Fmu::new();
        // SAFETY: c is a live instance.
        {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        }
        for &(vr, value) in params {
            assert_eq!(fmu.set_real(vr, value), 0);
        }
        // SAFETY: c is a live instance.
        assert_eq!({ fmi2ExitInitializationMode(fmu.c) }, 0);
        fmu
    }

    pub fn set_real(&self, vr: u32, value: f64) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { fmi2SetReal(self.c, &vr, 1, &value) }
    }

    pub fn real(&self, vr: u32) -> f64 {
        let mut value = f64::NAN;
        // SAFETY: one value reference and one slot.
        assert_eq!(unsafe { fmi2GetReal(self.c, &vr, 1, &mut value) }, 0);
        value
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: c is a live instance.
        fmi2DoStep(self.c, t, h, 1)
    }

    pub fn last_error(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last()
            .map(|(status, _, message)| {
                assert_eq!(*status, 3, "logged as fmi2Error: {message}");
                message.clone()
            })
            .unwrap_or_default()
    }

    pub fn bits(&self) -> [u64; 3] {
        [X, V, LYAPUNOV].map(|vr| self.real(vr).to_bits())
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: c is NULL or a live instance, freed once.
        fmi2FreeInstance(self.c);
    }
}

impl Fmu {
    /// Every variable's value as bits (Reals, then Integers, then the Boolean): for checking
    /// that a refused call changed nothing.
    pub fn all_values(&self) -> Vec<u64> {
        let reals: Vec<u32> = vec![1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15, 17];
        let mut values = vec![0.0; reals.len()];
        let (mut ints, mut flag) = ([0; 2], 0);
        // SAFETY: arrays of the announced lengths.
        unsafe {
            assert_eq!(
                fmi2GetReal(self.c, reals.as_ptr(), reals.len(), values.as_mut_ptr()),
                0
            );
            assert_eq!(
                fmi2GetInteger(self.c, [8, 16].as_ptr(), 2, ints.as_mut_ptr()),
                0
            );
            assert_eq!(fmi2GetBoolean(self.c, &10, 1, &mut flag), 0);
        }
        let mut bits: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
        bits.extend(ints.iter().map(|&i| i as u64));
        bits.push(flag as u64);
        bits
    }

    pub fn _callbacks_for_tests(&self) -> &fmi2CallbackFunctions {
        &self._callbacks
    }

    /// The last logged message, whatever its status.
    pub fn last_error_any(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last().map(|(_, _, m)| m.clone()).unwrap_or_default()
    }

    pub fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    /// A serialized FMU state of the current instance.
    pub fn serialized_state(&self) -> Vec<std::ffi::c_char> {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let mut size = 0;
        // SAFETY: valid out-pointers and a buffer of the announced size.
        unsafe {
            assert_eq!(fmi2GetFMUstate(self.c, &mut state), 0);
            assert_eq!(fmi2SerializedFMUstateSize(self.c, state, &mut size), 0);
            let mut blob = vec![0; size];
            assert_eq!(
                fmi2SerializeFMUstate(self.c, state, blob.as_mut_ptr(), size),
                0
            );
            assert_eq!(fmi2FreeFMUstate(self.c, &mut state), 0);
            blob
        }
    }
}

/// Replace the checksum at the end of a blob after a deliberate edit.
pub fn reseal(blob: &mut [std::ffi::c_char]) {
    let n = blob.len() - 8;
    let bytes: Vec<u8> = blob[..n].iter().map(|&b| b as u8).collect();
    let checksum = gearpair::core::checksum::fnv1a_64(&bytes).to_le_bytes();
    for (slot, byte) in blob[n..].iter_mut().zip(checksum) {
        *slot = byte as std::ffi::c_char;
    }
}

/// Print how many cases a test checked, for the before/after tables of a rewrite:
/// `cargo test -- --nocapture 2>&1 | grep '^cases '`.
pub fn report(test: &str, what: &str, n: usize) {
    eprintln!("cases {test}: {n} {what}");
}

/// Check `test` on `config.cases` random values of `strategy` (PROPTEST_CASES overrides the
/// count, as in `proptest!`), and report how many values and how many calls (`calls` of each)
/// were checked. A failure panics with the shrunk value.
pub fn property<S: proptest::strategy::Strategy>(
    name: &str,
    config: proptest::test_runner::Config,
    strategy: S,
    calls: impl Fn(&S::Value) -> usize,
    test: impl Fn(S::Value),
) {
    use std::cell::Cell;
    let (cases, total) = (Cell::new(0), Cell::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let result = runner.run(&strategy, |value| {
        cases.set(cases.get() + 1);
        total.set(total.get() + calls(&value));
        test(value);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    report(name, "random cases", cases.get());
    report(name, "calls in them", total.get());
}
