//! The FMI 2.0 Co-Simulation C ABI: the 34 exported functions and nothing else. Each one checks
//! its pointers, converts its arguments, calls the safe `Instance` inside one panic boundary
//! (`with_instance`), logs any failure with the function's name and returns the status.
//!
//! All `unsafe` code of the crate is in this file.
//!
//! # Safety
//! Every exported function follows the FMI 2.0 contract: a non-NULL `fmi2Component` is one that
//! `fmi2Instantiate` returned and that has not been freed, and it is not used from two threads at
//! once; array arguments point to at least as many elements as their count says. Within that
//! contract NULL pointers, unknown value references, bad values and calls in the wrong state
//! return fmi2Error with a log message instead of crashing, and a panic becomes fmi2Fatal.

#![allow(
    non_snake_case,
    non_camel_case_types,
    non_upper_case_globals,
    clippy::missing_safety_doc
)]

use crate::instance::{FmiError, FmiResult, Logger, Slave, Status};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
/// `fmi2Boolean` is a C `int` (fmi2TypesPlatform.h), not a Rust `bool`.
pub type fmi2Boolean = c_int;
pub type fmi2String = *const c_char;
pub type fmi2Byte = c_char;
pub type fmi2Status = c_int;
pub type fmi2Type = c_int;
pub type fmi2StatusKind = c_int;

pub const fmi2ModelExchange: fmi2Type = 0;
pub const fmi2CoSimulation: fmi2Type = 1;
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
pub const fmi2PendingStatus: fmi2StatusKind = 1;
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
pub const fmi2Terminated: fmi2StatusKind = 3;

/// The master's logger: C-variadic; always called with the format "%s" and one message.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

#[repr(C)]
pub struct fmi2CallbackFunctions {
    pub logger: Option<fmi2CallbackLogger>,
    pub allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// What an `fmi2Component` points to. `magic` catches most stale or foreign pointers.
struct Component {
    magic: u64,
    instance: Box<dyn Slave>,
}

const MAGIC: u64 = 0x4745_4152_5041_4952; // "GEARPAIR"
const FREED: u64 = 0xdead_dead_dead_dead;

const OK: fmi2Status = Status::Ok as fmi2Status;
const ERROR: fmi2Status = Status::Error as fmi2Status;
const FATAL: fmi2Status = Status::Fatal as fmi2Status;

fn fail<T>(message: impl Into<String>) -> FmiResult<T> {
    Err(FmiError {
        status: Status::Error,
        message: message.into(),
    })
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// The panic boundary of every function that takes an instance: NULL and stale handles are
/// refused, failures are logged as "<function>: <message>", panics become fmi2Fatal.
fn with_instance(
    component: fmi2Component,
    function: &'static str,
    body: impl FnOnce(&mut dyn Slave) -> FmiResult<()>,
) -> fmi2Status {
    if component.is_null() {
        return ERROR; // no instance, so no logger to tell
    }
    // SAFETY: a non-NULL component is a `Box<Component>` from fmi2Instantiate that the master has
    // not freed and does not use concurrently (FMI 2.0 contract, see the module docs); the magic
    // check below refuses most pointers that break that contract before any other field is used.
    let component = unsafe { &mut *(component as *mut Component) };
    if component.magic != MAGIC {
        return ERROR;
    }
    let instance = &mut *component.instance;
    if instance.traces_calls() {
        instance.log(Status::Ok, "logCalls", function);
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        inject_fault(function);
        body(instance)
    }));
    match outcome {
        Ok(Ok(())) => OK,
        Ok(Err(error)) => {
            instance.log(
                error.status,
                "logStatusError",
                &format!("{function}: {}", error.message),
            );
            error.status as fmi2Status
        }
        Err(payload) => {
            instance.mark_fatal();
            instance.log(
                Status::Fatal,
                "logStatusError",
                &format!(
                    "{function}: internal error, the instance is unusable: {}",
                    panic_message(&*payload)
                ),
            );
            FATAL
        }
    }
}

/// Test-only (feature `fault-injection`): panic inside the entry point named by the environment
/// variable GEARPAIR_PANIC_IN, to prove that the panic boundary holds.
#[inline(always)]
fn inject_fault(function: &str) {
    #[cfg(feature = "fault-injection")]
    if std::env::var("GEARPAIR_PANIC_IN").as_deref() == Ok(function) {
        panic!("fault injected into {function}");
    }
    let _ = function;
}

/// Read `count` elements at `ptr` (NULL is fine for zero elements).
///
/// # Safety
/// For `count > 0`, `ptr` must be NULL or point to `count` readable, initialised elements.
unsafe fn input_slice<'a, T>(ptr: *const T, count: usize, what: &str) -> FmiResult<&'a [T]> {
    if count == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return fail(format!(
            "{what} is NULL but {count} elements were announced"
        ));
    }
    if count > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return fail(format!("{count} elements for {what} cannot be addressed"));
    }
    // SAFETY: non-NULL, `count` elements per the caller's contract, size checked above.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count) })
}

/// Write access to `count` elements at `ptr`.
///
/// # Safety
/// For `count > 0`, `ptr` must be NULL or point to `count` writable elements not aliased elsewhere.
unsafe fn output_slice<'a, T>(ptr: *mut T, count: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if count == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return fail(format!(
            "{what} is NULL but {count} elements were announced"
        ));
    }
    if count > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return fail(format!("{count} elements for {what} cannot be addressed"));
    }
    // SAFETY: non-NULL, `count` writable elements per the caller's contract, size checked above.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, count) })
}

/// A NUL-terminated UTF-8 string argument.
///
/// # Safety
/// `ptr` must be NULL or point to a NUL-terminated string.
unsafe fn input_str<'a>(ptr: fmi2String, what: &str) -> FmiResult<&'a str> {
    if ptr.is_null() {
        return fail(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL and NUL-terminated per the caller's contract.
    let bytes = unsafe { CStr::from_ptr(ptr) };
    bytes
        .to_str()
        .or_else(|_| fail(format!("{what} is not valid UTF-8")))
}

/// Write a value through an out-pointer.
///
/// # Safety
/// `ptr` must be NULL or point to writable memory for one `T`.
unsafe fn write_out<T>(ptr: *mut T, value: T, what: &str) -> FmiResult<()> {
    if ptr.is_null() {
        return fail(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL and writable per the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// Wrap the master's C logger in a safe closure for the instance.
fn make_logger(
    logger: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: &str,
) -> Option<Logger> {
    let logger = logger?;
    let name = c_string(instance_name);
    Some(Box::new(
        move |status: Status, category: &str, message: &str| {
            let category = c_string(category);
            let message = c_string(message);
            // SAFETY: `logger` is the master's function pointer, valid while the instance lives
            // (FMI 2.0); the environment is passed back unchanged; the format "%s" consumes exactly
            // the one NUL-terminated string argument that follows, so no `%` in a message is read
            // as a conversion.
            unsafe {
                logger(
                    environment,
                    name.as_ptr(),
                    status as fmi2Status,
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                )
            }
        },
    ))
}

fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).expect("NUL bytes were replaced")
}

// ---- functions without an instance ---------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    _fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let outcome = catch_unwind(|| {
        inject_fault("fmi2Instantiate");
        if functions.is_null() {
            return std::ptr::null_mut(); // no callbacks, so no logger to tell
        }
        // SAFETY: non-NULL; points to the master's callback struct for the duration of the
        // call (FMI 2.0), which we copy.
        let callbacks = unsafe { &*functions };
        let environment = callbacks.componentEnvironment;
        // SAFETY: instanceName is NULL or a NUL-terminated string (FMI 2.0 contract).
        let name = unsafe { input_str(instanceName, "instanceName") };
        let display_name = name.as_deref().unwrap_or("GearPair").to_string();
        let logger = make_logger(callbacks.logger, environment, &display_name);
        let refuse = |message: String| {
            if let Some(log) = &logger {
                log(
                    Status::Error,
                    "logStatusError",
                    &format!("fmi2Instantiate: {message}"),
                );
            }
            std::ptr::null_mut()
        };
        if let Err(e) = name {
            return refuse(e.message);
        }
        if fmuType != fmi2CoSimulation {
            return refuse(format!(
                "fmuType {fmuType} is not supported: this FMU implements Co-Simulation ({fmi2CoSimulation}) only"
            ));
        }
        // SAFETY: fmuGUID is NULL or a NUL-terminated string (FMI 2.0 contract).
        let guid = match unsafe { input_str(fmuGUID, "fmuGUID") } {
            Ok(guid) => guid,
            Err(e) => return refuse(e.message),
        };
        // The resource location (NULL or a file: URI) is accepted as is: no model has resources.
        let instance = match crate::new_instance(guid, display_name, logger, loggingOn != 0) {
            Ok(instance) => instance,
            Err((message, logger)) => {
                if let Some(log) = &logger {
                    log(
                        Status::Error,
                        "logStatusError",
                        &format!("fmi2Instantiate: {message}"),
                    );
                }
                return std::ptr::null_mut();
            }
        };
        let component = Box::new(Component {
            magic: MAGIC,
            instance,
        });
        Box::into_raw(component) as fmi2Component
    });
    outcome.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        inject_fault("fmi2FreeInstance");
        // SAFETY: see `with_instance`; the magic check refuses double frees in most cases.
        let component = unsafe { &mut *(c as *mut Component) };
        if component.magic != MAGIC {
            return;
        }
        component.magic = FREED;
        // SAFETY: the pointer came from Box::into_raw in fmi2Instantiate and is freed only here.
        drop(unsafe { Box::from_raw(c as *mut Component) });
    });
}

// ---- life cycle -----------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetDebugLogging", |instance| {
        // SAFETY: `categories` points to nCategories strings (FMI 2.0 contract).
        let pointers = unsafe { input_slice(categories, nCategories, "categories")? };
        let names = pointers
            .iter()
            // SAFETY: each entry is NULL or a NUL-terminated string.
            .map(|&p| unsafe { input_str(p, "a category") })
            .collect::<FmiResult<Vec<_>>>()?;
        instance.set_debug_logging(loggingOn != 0, &names)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetupExperiment", |instance| {
        instance.setup_experiment(
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
            (toleranceDefined != 0).then_some(tolerance),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Terminate", |i| i.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Reset", |i| i.reset())
}

// ---- values -------------------------------------------------------------------------------------

/// Shared body of the fmi2Get* functions.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn get_values<T>(
    instance: &mut dyn Slave,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl Fn(&dyn Slave, u32) -> FmiResult<T>,
) -> FmiResult<()> {
    instance.require_usable()?;
    // SAFETY: forwarded contract of this function.
    let refs = unsafe { input_slice(vr, nvr, "vr")? };
    // SAFETY: forwarded contract of this function.
    let out = unsafe { output_slice(value, nvr, "value")? };
    for (slot, &reference) in out.iter_mut().zip(refs) {
        *slot = get(instance, reference)?;
    }
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetReal", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe { get_values(instance, vr, nvr, value, |i, r| i.get_real(r)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetInteger", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe { get_values(instance, vr, nvr, value, |i, r| i.get_integer(r)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBoolean", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe {
            get_values(instance, vr, nvr, value, |i, r| {
                i.get_boolean(r).map(fmi2Boolean::from)
            })
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetString", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe {
            get_values(instance, vr, nvr, value, |_, r| {
                fail(format!(
                    "value reference {r}: this model has no String variables"
                ))
            })
        }
    })
}

/// Shared body of the fmi2Set* functions.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn set_values<'a, T>(
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
) -> FmiResult<(&'a [u32], &'a [T])> {
    // SAFETY: forwarded contract of this function.
    let refs = unsafe { input_slice(vr, nvr, "vr")? };
    // SAFETY: forwarded contract of this function.
    let values = unsafe { input_slice(value, nvr, "value")? };
    Ok((refs, values))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetReal", |instance| {
        instance.require_usable()?;
        // SAFETY: FMI 2.0 contract on vr/value.
        let (refs, values) = unsafe { set_values(vr, nvr, value)? };
        instance.set_reals(refs, values)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2SetInteger", |instance| {
        instance.require_usable()?;
        // SAFETY: FMI 2.0 contract on vr/value.
        let (refs, values) = unsafe { set_values(vr, nvr, value)? };
        instance.set_integers(refs, values)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2SetBoolean", |instance| {
        instance.require_usable()?;
        // SAFETY: FMI 2.0 contract on vr/value.
        let (refs, values) = unsafe { set_values(vr, nvr, value)? };
        instance.set_booleans(refs, values)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetString", |instance| {
        instance.require_usable()?;
        // SAFETY: FMI 2.0 contract on vr/value.
        let (refs, _) = unsafe { set_values(vr, nvr, value)? };
        instance.set_strings(refs)
    })
}

// ---- FMU states ---------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2GetFMUstate", |instance| {
        if FMUstate.is_null() {
            return fail("FMUstate is NULL");
        }
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let existing = unsafe { FMUstate.read() } as usize;
        let handle = instance.save_state(existing)?;
        // SAFETY: as above.
        unsafe { write_out(FMUstate, handle as fmi2FMUstate, "FMUstate") }
    })
}

// FMU state handles are only compared with the instance's own list, never dereferenced.

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2SetFMUstate", |instance| {
        instance.restore_state(FMUstate as usize)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2FreeFMUstate", |instance| {
        instance.require_usable()?;
        if FMUstate.is_null() {
            return fail("FMUstate is NULL");
        }
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let handle = unsafe { FMUstate.read() };
        if handle.is_null() {
            return Ok(()); // FMI 2.0: freeing a NULL state is ignored
        }
        if !instance.free_state(handle as usize)? {
            return fail("FMUstate was not created by this instance, or was already freed");
        }
        // SAFETY: as above.
        unsafe { write_out(FMUstate, std::ptr::null_mut(), "FMUstate") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializedFMUstateSize", |instance| {
        let blob = instance.serialize_state(FMUstate as usize)?;
        // SAFETY: `size` is NULL or points to a size_t (FMI 2.0 contract).
        unsafe { write_out(size, blob.len(), "size") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializeFMUstate", |instance| {
        let blob = instance.serialize_state(FMUstate as usize)?;
        if size < blob.len() {
            return fail(format!(
                "size {size} is smaller than the serialized state ({} bytes, see fmi2SerializedFMUstateSize)",
                blob.len()
            ));
        }
        // SAFETY: `serializedState` points to `size` writable bytes (FMI 2.0 contract).
        let out =
            unsafe { output_slice(serializedState as *mut u8, blob.len(), "serializedState")? };
        out.copy_from_slice(&blob);
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2DeSerializeFMUstate", |instance| {
        instance.require_usable()?;
        if FMUstate.is_null() {
            return fail("FMUstate is NULL");
        }
        // SAFETY: `serializedState` points to `size` readable bytes (FMI 2.0 contract).
        let blob = unsafe { input_slice(serializedState as *const u8, size, "serializedState")? };
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let existing = unsafe { FMUstate.read() } as usize;
        let handle = instance.deserialize_state(blob, existing)?;
        // SAFETY: as above.
        unsafe { write_out(FMUstate, handle as fmi2FMUstate, "FMUstate") }
    })
}

// ---- not provided (capability flags say so) -------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetDirectionalDerivative", |instance| {
        instance.require_usable()?;
        fail("not provided by this FMU (providesDirectionalDerivative=\"false\")")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetRealInputDerivatives", |instance| {
        instance.require_usable()?;
        fail("input derivatives are not used by this FMU (canInterpolateInputs=\"false\")")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealOutputDerivatives", |instance| {
        instance.require_usable()?;
        fail("output derivatives are not provided (maxOutputDerivativeOrder=\"0\")")
    })
}

// ---- stepping -------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2DoStep", |instance| {
        instance.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2CancelStep", |instance| {
        instance.require_usable()?;
        fail("no step is in progress: fmi2DoStep always completes before returning (canRunAsynchronuously=\"false\")")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    with_instance(c, "fmi2GetStatus", |instance| {
        instance.require_step_status()?;
        fail(format!(
            "status kind {s} is not available: it is defined only after fmi2DoStep returned fmi2Pending, which this FMU never does"
        ))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealStatus", |instance| {
        if s != fmi2LastSuccessfulTime {
            instance.require_step_status()?;
            return fail(format!(
                "status kind {s} has no Real value (only fmi2LastSuccessfulTime = {fmi2LastSuccessfulTime})"
            ));
        }
        let time = instance.last_successful_time()?;
        // SAFETY: `value` is NULL or points to an fmi2Real (FMI 2.0 contract).
        unsafe { write_out(value, time, "value") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetIntegerStatus", |instance| {
        instance.require_step_status()?;
        fail(format!("status kind {s} has no Integer value in FMI 2.0"))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBooleanStatus", |instance| {
        instance.require_step_status()?;
        if s != fmi2Terminated {
            return fail(format!(
                "status kind {s} has no Boolean value (only fmi2Terminated = {fmi2Terminated})"
            ));
        }
        // The FMU never asks to end the simulation.
        // SAFETY: `value` is NULL or points to an fmi2Boolean (FMI 2.0 contract).
        unsafe { write_out(value, 0, "value") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetStringStatus", |instance| {
        instance.require_step_status()?;
        fail(format!(
            "status kind {s} is not available: fmi2PendingStatus is defined only while fmi2DoStep is pending, which never happens here"
        ))
    })
}
