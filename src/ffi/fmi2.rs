//! The FMI 2.0 C ABI, Model Exchange and Co-Simulation: the 44 exported functions and nothing
//! else. Each one converts its pointers (NULL is an error, never dereferenced), calls the safe
//! `fmi2::api::Api` of its instance inside the one panic boundary, and returns the status.
//!
//! # Safety
//! Every exported function follows the FMI 2.0 contract for its pointer arguments: array
//! arguments point to at least as many elements as their count says, strings are NUL-terminated.
//! Instance and FMU-state handles are ids checked against registries, so a stale, freed or
//! foreign handle is refused, and concurrent or re-entrant calls on one instance are refused
//! rather than run.

#![allow(
    non_snake_case,
    non_camel_case_types,
    non_upper_case_globals,
    clippy::missing_safety_doc
)]

use super::{
    c_string, deliver, get_vector, guarded, input_slice, input_str, make_logger, output_slice,
    with_instance, write_out, Handled, Registry, Sink,
};
use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::Interface;
use crate::fmi2::api::{Api, LAST_SUCCESSFUL_TIME, TERMINATED};
use crate::fmi2::state::Function;
use std::ffi::{c_char, c_int, c_uint, c_void, CString};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, LazyLock};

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
pub const fmi2LastSuccessfulTime: fmi2StatusKind = LAST_SUCCESSFUL_TIME;
pub const fmi2Terminated: fmi2StatusKind = TERMINATED;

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

#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct fmi2EventInfo {
    pub newDiscreteStatesNeeded: fmi2Boolean,
    pub terminateSimulation: fmi2Boolean,
    pub nominalsOfContinuousStatesChanged: fmi2Boolean,
    pub valuesOfContinuousStatesChanged: fmi2Boolean,
    pub nextEventTimeDefined: fmi2Boolean,
    pub nextEventTime: fmi2Real,
}

const OK: fmi2Status = Status::Ok as fmi2Status;

/// The live FMI 2.0 instances.
static INSTANCES: LazyLock<Registry<dyn Api>> = LazyLock::new(Registry::new);

/// The number of live FMI 2.0 instances (for tests of freeing).
pub fn live_instances() -> usize {
    INSTANCES.len()
}

impl Handled for dyn Api {
    fn log(&self) -> &Log {
        Api::log(self)
    }
    fn mark_fatal(&mut self) {
        Api::mark_fatal(self)
    }
}

/// The master's logger and environment.
struct CLogger {
    function: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    name: CString,
}

// SAFETY: the logger and its environment are the master's, valid for the instance's lifetime
// (FMI 2.0); the FMU calls them only from inside calls the master makes on this instance, one at
// a time (the registry refuses concurrent calls), so they are never used from two threads at
// once by this FMU.
unsafe impl Send for CLogger {}
// SAFETY: as for Send: shared references are used only to make those one-at-a-time calls.
unsafe impl Sync for CLogger {}

impl Sink for CLogger {
    fn send(&self, status: Status, category: &str, message: &str) {
        let category = c_string(category);
        let message = c_string(message);
        // SAFETY: `function` is the master's logger, valid while the instance lives; the
        // environment is passed back unchanged; the format "%s" consumes exactly the one
        // NUL-terminated string argument that follows, so no `%` in a message is read as a
        // conversion.
        unsafe {
            (self.function)(
                self.environment,
                self.name.as_ptr(),
                status as fmi2Status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

fn status(result: std::result::Result<(), Status>) -> fmi2Status {
    match result {
        Ok(()) => OK,
        Err(status) => status as fmi2Status,
    }
}

/// Run `body` on the instance behind `c`.
fn call(
    c: fmi2Component,
    function: &'static str,
    body: impl FnOnce(&mut (dyn Api + 'static)) -> Result<()>,
) -> fmi2Status {
    status(with_instance(&*INSTANCES, c as usize, function, body))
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
    guarded("fmi2Instantiate", std::ptr::null_mut(), || {
        if functions.is_null() {
            return std::ptr::null_mut(); // no callbacks, so no logger to tell
        }
        // SAFETY: non-NULL; points to the master's callback struct for the duration of the
        // call (FMI 2.0), which we copy.
        let callbacks = unsafe { &*functions };
        // SAFETY: instanceName is NULL or a NUL-terminated string (FMI 2.0 contract).
        let name = unsafe { input_str(instanceName, "instanceName") };
        let display_name = name.as_deref().unwrap_or("GearPair").to_string();
        let (logger, freed) = match callbacks.logger {
            Some(function) => {
                let (logger, freed) = make_logger(CLogger {
                    function,
                    environment: callbacks.componentEnvironment,
                    name: c_string(&display_name),
                });
                (Some(logger), freed)
            }
            None => (None, Arc::new(AtomicBool::new(false))),
        };
        let refuse = |message: String| {
            if let Some(log) = &logger {
                log(
                    Status::Error,
                    log::ERROR,
                    &format!("fmi2Instantiate: {message}"),
                );
            }
            std::ptr::null_mut()
        };
        if let Err(e) = name {
            return refuse(e.to_string());
        }
        let interface = match fmuType {
            fmi2ModelExchange => Interface::ModelExchange,
            fmi2CoSimulation => Interface::CoSimulation,
            other => {
                return refuse(format!(
                    "fmuType {other} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"
                ))
            }
        };
        // SAFETY: fmuGUID is NULL or a NUL-terminated string (FMI 2.0 contract).
        let guid = match unsafe { input_str(fmuGUID, "fmuGUID") } {
            Ok(guid) => guid,
            Err(e) => return refuse(e.to_string()),
        };
        // The resource location (NULL or a file: URI) is accepted as is: no model has resources.
        let log = Log::new(logger.clone(), loggingOn != 0);
        match crate::served::fmi2_instance(guid, display_name, log, interface) {
            Ok(instance) => INSTANCES.insert(instance, freed) as fmi2Component,
            Err(message) => refuse(message),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    guarded("fmi2FreeInstance", (), || {
        INSTANCES.free(c as usize, "fmi2FreeInstance")
    })
}

// ---- life cycle -----------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    call(c, "fmi2SetDebugLogging", |instance| {
        // SAFETY: `categories` points to nCategories strings (FMI 2.0 contract).
        let pointers = unsafe { input_slice(categories, nCategories, "categories")? };
        let names = pointers
            .iter()
            // SAFETY: each entry is NULL or a NUL-terminated string.
            .map(|&p| unsafe { input_str(p, "a category") })
            .collect::<Result<Vec<_>>>()?;
        instance.set_debug_logging(loggingOn != 0, &names)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    call(c, "fmi2SetupExperiment", |instance| {
        instance.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2Terminate", |i| i.terminate())
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2Reset", |i| i.reset())
}

// ---- values -------------------------------------------------------------------------------------

/// Shared body of the fmi2Get* functions: all values are computed before any is written.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn get_values<T: Copy>(
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl FnOnce(&[u32]) -> Result<Vec<T>>,
) -> Result<()> {
    // SAFETY: forwarded contract of this function.
    let refs = unsafe { input_slice(vr, nvr, "vr")? };
    // SAFETY: forwarded contract of this function.
    let out = unsafe { output_slice(value, nvr, "value")? };
    let values = get(refs)?;
    deliver(out, &values);
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetReal", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe { get_values(vr, nvr, value, |refs| instance.get_reals(refs)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    call(c, "fmi2GetInteger", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe { get_values(vr, nvr, value, |refs| instance.get_integers(refs)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    call(c, "fmi2GetBoolean", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        unsafe {
            get_values(vr, nvr, value, |refs| {
                let flags = instance.get_booleans(refs)?;
                Ok(flags.into_iter().map(fmi2Boolean::from).collect())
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
    call(c, "fmi2GetString", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        let refs = unsafe { input_slice(vr, nvr, "vr")? };
        // SAFETY: FMI 2.0 contract on vr/value.
        let _ = unsafe { output_slice(value, nvr, "value")? };
        instance.get_strings(refs)
    })
}

/// The value references and values of an fmi2Set* call.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn set_values<'a, T>(
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
) -> Result<(&'a [u32], &'a [T])> {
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
    call(c, "fmi2SetReal", |instance| {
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
    call(c, "fmi2SetInteger", |instance| {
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
    call(c, "fmi2SetBoolean", |instance| {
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
    call(c, "fmi2SetString", |instance| {
        // SAFETY: FMI 2.0 contract on vr/value.
        let (refs, _) = unsafe { set_values(vr, nvr, value)? };
        instance.set_strings(refs)
    })
}

// ---- FMU states (handles are ids of the instance's own list, never dereferenced) ------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    call(c, "fmi2GetFMUstate", |instance| {
        if FMUstate.is_null() {
            return Err(Error::Argument("FMUstate is NULL".into()));
        }
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let existing = unsafe { FMUstate.read() } as u64;
        let handle = instance.get_fmu_state(existing)?;
        // SAFETY: as above.
        unsafe { write_out(FMUstate, handle as usize as fmi2FMUstate, "FMUstate") }
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    call(c, "fmi2SetFMUstate", |instance| {
        instance.set_fmu_state(FMUstate as u64)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    call(c, "fmi2FreeFMUstate", |instance| {
        if FMUstate.is_null() {
            return Err(Error::Argument("FMUstate is NULL".into()));
        }
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let handle = unsafe { FMUstate.read() };
        if handle.is_null() {
            return Ok(()); // FMI 2.0: freeing a NULL state is ignored
        }
        instance.free_fmu_state(handle as u64)?;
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
    call(c, "fmi2SerializedFMUstateSize", |instance| {
        let blob = instance.serialize_fmu_state(FMUstate as u64)?;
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
    call(c, "fmi2SerializeFMUstate", |instance| {
        let blob = instance.serialize_fmu_state(FMUstate as u64)?;
        if size < blob.len() {
            return Err(Error::Argument(format!(
                "size {size} is smaller than the serialized state ({} bytes, see \
                 fmi2SerializedFMUstateSize)",
                blob.len()
            )));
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
    call(c, "fmi2DeSerializeFMUstate", |instance| {
        if FMUstate.is_null() {
            return Err(Error::Argument("FMUstate is NULL".into()));
        }
        // SAFETY: `serializedState` points to `size` readable bytes (FMI 2.0 contract).
        let blob = unsafe { input_slice(serializedState as *const u8, size, "serializedState")? };
        // SAFETY: non-NULL; points to the master's fmi2FMUstate variable (FMI 2.0 contract).
        let existing = unsafe { FMUstate.read() } as u64;
        let handle = instance.deserialize_fmu_state(blob, existing)?;
        // SAFETY: as above.
        unsafe { write_out(FMUstate, handle as usize as fmi2FMUstate, "FMUstate") }
    })
}

// ---- not provided (the capability flags say so) -----------------------------------------------

#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetDirectionalDerivative", |instance| {
        instance.unsupported(
            Function::GetDirectionalDerivative,
            "not provided by this FMU (providesDirectionalDerivative=\"false\")",
        )
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    call(c, "fmi2SetRealInputDerivatives", |instance| {
        instance.unsupported(
            Function::SetRealInputDerivatives,
            "input derivatives are not used by this FMU (canInterpolateInputs=\"false\")",
        )
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetRealOutputDerivatives", |instance| {
        instance.unsupported(
            Function::GetRealOutputDerivatives,
            "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")",
        )
    })
}

// ---- Model Exchange -------------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterEventMode", |i| i.enter_event_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    call(c, "fmi2NewDiscreteStates", |instance| {
        if eventInfo.is_null() {
            return Err(Error::Argument("eventInfo is NULL".into()));
        }
        let info = instance.new_discrete_states()?;
        let c_info = fmi2EventInfo {
            newDiscreteStatesNeeded: info.new_discrete_states_needed as fmi2Boolean,
            terminateSimulation: info.terminate_simulation as fmi2Boolean,
            nominalsOfContinuousStatesChanged: info.nominals_changed as fmi2Boolean,
            valuesOfContinuousStatesChanged: info.values_changed as fmi2Boolean,
            nextEventTimeDefined: info.next_event_time.is_some() as fmi2Boolean,
            nextEventTime: info.next_event_time.unwrap_or(0.0),
        };
        // SAFETY: non-NULL; points to the master's fmi2EventInfo (FMI 2.0 contract).
        unsafe { write_out(eventInfo, c_info, "eventInfo") }
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterContinuousTimeMode", |i| {
        i.enter_continuous_time_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    call(c, "fmi2CompletedIntegratorStep", |instance| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return Err(Error::Argument(
                "enterEventMode or terminateSimulation is NULL".into(),
            ));
        }
        let (enter, terminate) = instance.completed_integrator_step()?;
        // SAFETY: both non-NULL; they point to the master's fmi2Boolean variables.
        unsafe {
            write_out(enterEventMode, enter as fmi2Boolean, "enterEventMode")?;
            write_out(
                terminateSimulation,
                terminate as fmi2Boolean,
                "terminateSimulation",
            )
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    call(c, "fmi2SetTime", |i| i.set_time(time))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2SetContinuousStates", |instance| {
        // SAFETY: `x` points to nx values (FMI 2.0 contract).
        let states = unsafe { input_slice(x, nx, "x")? };
        instance.set_continuous_states(states)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2GetDerivatives", |instance| {
        // SAFETY: FMI 2.0 contract on derivatives/nx.
        unsafe {
            get_vector(derivatives, nx, "derivatives", |n| {
                instance.get_derivatives(n)
            })
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    call(c, "fmi2GetEventIndicators", |instance| {
        // SAFETY: FMI 2.0 contract on eventIndicators/ni.
        unsafe {
            get_vector(eventIndicators, ni, "eventIndicators", |n| {
                instance.get_event_indicators(n)
            })
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2GetContinuousStates", |instance| {
        // SAFETY: FMI 2.0 contract on x/nx.
        unsafe { get_vector(x, nx, "x", |n| instance.get_continuous_states(n)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2GetNominalsOfContinuousStates", |instance| {
        // SAFETY: FMI 2.0 contract on x_nominal/nx.
        unsafe { get_vector(x_nominal, nx, "x_nominal", |n| instance.get_nominals(n)) }
    })
}

// ---- Co-Simulation --------------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    call(c, "fmi2DoStep", |instance| {
        instance.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2CancelStep", |instance| {
        instance.unsupported(
            Function::CancelStep,
            "no step is in progress: fmi2DoStep always completes before returning \
             (canRunAsynchronuously=\"false\")",
        )
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    call(c, "fmi2GetStatus", |instance| {
        instance.get_status(Function::GetStatus, s)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetRealStatus", |instance| {
        if s != fmi2LastSuccessfulTime {
            return instance.get_status(Function::GetRealStatus, s);
        }
        let time = instance.last_successful_time()?;
        // SAFETY: `value` is NULL or points to an fmi2Real (FMI 2.0 contract).
        unsafe { write_out(value, time, "value") }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    call(c, "fmi2GetIntegerStatus", |instance| {
        instance.get_status(Function::GetIntegerStatus, s)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    call(c, "fmi2GetBooleanStatus", |instance| {
        if s != fmi2Terminated {
            return instance.get_status(Function::GetBooleanStatus, s);
        }
        let terminated = instance.terminated_status()?;
        // SAFETY: `value` is NULL or points to an fmi2Boolean (FMI 2.0 contract).
        unsafe { write_out(value, terminated as fmi2Boolean, "value") }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    call(c, "fmi2GetStringStatus", |instance| {
        instance.get_status(Function::GetStringStatus, s)
    })
}
