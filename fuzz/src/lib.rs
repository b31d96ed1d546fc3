//! What the fuzz targets share: a reader of the fuzzer's bytes, the models to choose from, and
//! loggers for both FMI versions that turn a panic caught by the library's boundary into a crash
//! the fuzzer sees (the boundary reports it as "internal error", which is always a bug).
//!
//! SAFETY (every `unsafe` block in this crate): exported FMI functions called with pointers that
//! are NULL on purpose or point to live buffers of at least the announced lengths; handles may be
//! anything (freed, foreign, invented): the library must refuse them without touching memory.

#![allow(
    clippy::not_unsafe_ptr_arg_deref,
    reason = "instance handles are opaque ids to this library, never dereferenced"
)]

use gearpair::ffi::fmi2::*;
use gearpair::ffi::fmi3::*;
use gearpair::served::{ensemble_tokens, fmi2_guids, fmi3_tokens, ENSEMBLES, MODELS};
use std::ffi::{c_void, CStr, CString};

/// The fuzzer's bytes, read front to back; past the end every read gives zeros.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data }
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.data)
    }

    pub fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        let n = N.min(self.data.len());
        out[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        out
    }

    pub fn byte(&mut self) -> u8 {
        self.take::<1>()[0]
    }

    pub fn below(&mut self, n: usize) -> usize {
        u16::from_le_bytes(self.take()) as usize % n.max(1)
    }

    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }

    pub fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    /// A value that is mostly one the models meet (zero, signs, limits, non-finite), sometimes
    /// any bit pattern.
    pub fn real(&mut self) -> f64 {
        const SPECIAL: [f64; 12] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-12,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
        ];
        match self.byte() % 4 {
            0 => SPECIAL[self.below(SPECIAL.len())],
            1 => f64::from_bits(self.u64()),
            _ => (i16::from_le_bytes(self.take()) as f64) / 64.0,
        }
    }

    /// A communication step: mostly short, so that the fuzzer keeps its speed; sometimes any.
    pub fn step(&mut self) -> f64 {
        match self.byte() % 8 {
            0 => self.real(),
            k => 10f64.powi(-(k as i32)) * (1 + self.byte() % 9) as f64,
        }
    }

    /// An index into `n` things, or `n` (meaning: something that is none of them).
    pub fn pick(&mut self, n: usize) -> usize {
        self.below(n + 1)
    }
}

/// A model to instantiate: FMI 2.0 or 3.0 served models, or (FMI 3.0 only) the ensemble.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    pub index: usize,
    pub ensemble: bool,
}

impl Model {
    pub fn fmi2(bytes: &mut Bytes) -> Model {
        Model {
            index: bytes.below(MODELS.len()),
            ensemble: false,
        }
    }

    pub fn fmi3(bytes: &mut Bytes) -> Model {
        let n = MODELS.len() + ENSEMBLES.len();
        let index = bytes.below(n);
        if index < MODELS.len() {
            Model {
                index,
                ensemble: false,
            }
        } else {
            Model {
                index: index - MODELS.len(),
                ensemble: true,
            }
        }
    }

    pub fn info(&self) -> &'static gearpair::core::model::ModelInfo {
        if self.ensemble {
            &ENSEMBLES[self.index].info
        } else {
            &MODELS[self.index].info
        }
    }

    /// Value references: mostly the model's own, sometimes any.
    pub fn value_reference(&self, bytes: &mut Bytes) -> u32 {
        let variables = self.info().variables;
        match bytes.pick(variables.len()) {
            i if i < variables.len() => variables[i].value_reference,
            _ => bytes.u32(),
        }
    }

    pub fn fmi2_guid(&self) -> CString {
        CString::new(fmi2_guids()[self.index].clone()).expect("no NUL")
    }

    pub fn fmi3_token(&self) -> CString {
        let tokens = if self.ensemble {
            ensemble_tokens()
        } else {
            fmi3_tokens()
        };
        CString::new(tokens[self.index].clone()).expect("no NUL")
    }
}

/// A caught panic is a bug: crash, so that the fuzzer records the input.
fn check_message(message: &CStr) {
    let text = message.to_string_lossy();
    if text.contains("internal error") {
        eprintln!("the panic boundary caught: {text}");
        std::process::abort();
    }
}

extern "C" fn fmi2_log(
    _env: fmi2ComponentEnvironment,
    _name: fmi2String,
    _status: fmi2Status,
    _category: fmi2String,
    _format: fmi2String,
    message: fmi2String,
) {
    // SAFETY: the library passes a NUL-terminated message (its format is "%s").
    check_message(unsafe { CStr::from_ptr(message) });
}

unsafe extern "C" fn fmi3_log(
    _env: fmi3InstanceEnvironment,
    _status: fmi3Status,
    _category: fmi3String,
    message: fmi3String,
) {
    // SAFETY: the library passes a NUL-terminated message.
    check_message(unsafe { CStr::from_ptr(message) });
}

thread_local! {
    /// FMI 2.0 callbacks with the checking logger, made once per thread (FMI 2.0 lets the
    /// library keep the pointer for the instance's life, so they must outlive every instance).
    static FMI2_CALLBACKS: &'static fmi2CallbackFunctions = Box::leak(Box::new(fmi2CallbackFunctions {
        logger: Some(fmi2_logger()),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut::<c_void>(),
    }));
}

fn fmi2_logger() -> fmi2CallbackLogger {
    // SAFETY (x86_64 System V, AArch64 Linux): a variadic call passes its first six
    // integer/pointer arguments as a fixed-argument call does, so this six-argument function
    // receives them correctly (the library always calls it with "%s" and one string).
    unsafe {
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
        >(fmi2_log)
    }
}

pub fn fmi2_callbacks() -> &'static fmi2CallbackFunctions {
    FMI2_CALLBACKS.with(|callbacks| *callbacks)
}

pub fn fmi2_instantiate(model: Model, fmu_type: fmi2Type, logging: bool) -> fmi2Component {
    let guid = model.fmi2_guid();
    // SAFETY: valid strings and callbacks that outlive the instance.
    unsafe {
        fmi2Instantiate(
            c"fuzz".as_ptr(),
            fmu_type,
            guid.as_ptr(),
            std::ptr::null(),
            fmi2_callbacks(),
            0,
            logging as fmi2Boolean,
        )
    }
}

/// `interface`: 0 Model Exchange, otherwise Co-Simulation (with `early_return`).
pub fn fmi3_instantiate(model: Model, co_simulation: bool, early_return: bool) -> fmi3Instance {
    let token = model.fmi3_token();
    // SAFETY: valid strings; the logger is a plain function; no environment.
    unsafe {
        if co_simulation {
            fmi3InstantiateCoSimulation(
                c"fuzz".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                0,
                1,
                early_return as fmi3Boolean,
                early_return as fmi3Boolean,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                Some(fmi3_log),
                None,
            )
        } else {
            fmi3InstantiateModelExchange(
                c"fuzz".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                0,
                1,
                std::ptr::null_mut(),
                Some(fmi3_log),
            )
        }
    }
}

/// Status codes FMI 2.0 defines (OK .. Pending); anything else returned is a bug.
pub fn fmi2_status(status: fmi2Status, function: &str) -> fmi2Status {
    assert!(
        (0..=5).contains(&status),
        "{function} returned status {status}"
    );
    status
}

/// Status codes FMI 3.0 defines (OK .. Fatal).
pub fn fmi3_status(status: fmi3Status, function: &str) -> fmi3Status {
    assert!(
        (0..=4).contains(&status),
        "{function} returned status {status}"
    );
    status
}

const OK: i32 = 0;
const FATAL: i32 = 4;

/// An FMI 2.0 instance past initialization, after `steps` default steps (Co-Simulation).
pub fn fmi2_running(model: Model, fmu_type: fmi2Type, steps: u8) -> fmi2Component {
    let c = fmi2_instantiate(model, fmu_type, false);
    assert!(
        !c.is_null(),
        "{} does not instantiate",
        model.info().identifier
    );
    let h = model.info().default_step_size;
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(c), OK);
    assert_eq!(fmi2ExitInitializationMode(c), OK);
    if fmu_type == fmi2CoSimulation {
        for k in 0..steps {
            assert_ne!(fmi2DoStep(c, k as f64 * h, h, 1), FATAL);
        }
    }
    c
}

/// An FMI 3.0 instance past initialization (in step mode for Co-Simulation, continuous-time
/// mode for Model Exchange), after `steps` default steps (Co-Simulation).
pub fn fmi3_running(model: Model, co_simulation: bool, steps: u8) -> fmi3Instance {
    let i = fmi3_instantiate(model, co_simulation, false);
    assert!(
        !i.is_null(),
        "{} does not instantiate",
        model.info().identifier
    );
    if model.ensemble {
        // Two lanes, not 64: the blobs' structure is the same, the fuzzer 30 times faster.
        let lanes = model.info().variables.iter().find(|v| v.name == "lanes");
        let vr = lanes.expect("an ensemble has lanes").value_reference;
        // SAFETY: one value reference, one value.
        assert_eq!(unsafe { fmi3SetUInt64(i, &vr, 1, &2, 1) }, OK);
    }
    let h = model.info().default_step_size;
    assert_eq!(fmi3EnterInitializationMode(i, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi3ExitInitializationMode(i), OK);
    if co_simulation {
        let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
        for k in 0..steps {
            // SAFETY: live out-variables.
            let status = unsafe {
                fmi3DoStep(
                    i,
                    k as f64 * h,
                    h,
                    1,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
            };
            assert_ne!(status, FATAL);
        }
    } else {
        assert_eq!(fmi3EnterContinuousTimeMode(i), OK);
    }
    i
}

/// The serialized current state of an FMI 2.0 instance.
pub fn fmi2_blob(c: fmi2Component) -> Vec<u8> {
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let mut size = 0;
    // SAFETY: live out-variables and a buffer of the announced size.
    unsafe {
        assert_eq!(fmi2GetFMUstate(c, &mut state), OK);
        assert_eq!(fmi2SerializedFMUstateSize(c, state, &mut size), OK);
        let mut blob = vec![0u8; size];
        assert_eq!(
            fmi2SerializeFMUstate(c, state, blob.as_mut_ptr().cast(), size),
            OK
        );
        assert_eq!(fmi2FreeFMUstate(c, &mut state), OK);
        blob
    }
}

/// The serialized current state of an FMI 3.0 instance.
pub fn fmi3_blob(i: fmi3Instance) -> Vec<u8> {
    let mut state: fmi3FMUState = std::ptr::null_mut();
    let mut size = 0;
    // SAFETY: live out-variables and a buffer of the announced size.
    unsafe {
        assert_eq!(fmi3GetFMUState(i, &mut state), OK);
        assert_eq!(fmi3SerializedFMUStateSize(i, state, &mut size), OK);
        let mut blob = vec![0u8; size];
        assert_eq!(fmi3SerializeFMUState(i, state, blob.as_mut_ptr(), size), OK);
        assert_eq!(fmi3FreeFMUState(i, &mut state), OK);
        blob
    }
}

/// Replaces the checksum at the end of a blob, so that an edit reaches the field checks.
pub fn reseal(blob: &mut [u8]) {
    if let Some(n) = blob.len().checked_sub(8) {
        let checksum = gearpair::core::checksum::fnv1a_64(&blob[..n]).to_le_bytes();
        blob[n..].copy_from_slice(&checksum);
    }
}
