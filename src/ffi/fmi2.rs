//! The FMI 2.0 C ABI, Model Exchange and Co-Simulation: the 44 exported functions and nothing
//! else. Each one converts its pointers (NULL is an error, never dereferenced) with the bodies
//! shared in `ffi`, calls the safe `fmi2::api::Fmi2` of its instance inside the one panic
//! boundary, and returns the status.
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
    c_string, deserialize_fmu_state, free_fmu_state, get_fmu_state, get_values, get_vector,
    guarded, input_slice, input_str, make_logger, not_provided, refuse, serialize_fmu_state,
    set_values, status_code, with_instance, write_out, ArrayNames, Registry, Sink,
};
use crate::core::error::{Error, Result, Status};
use crate::core::log::Log;
use crate::core::model::Interface;
use crate::fmi::session::ExchangeVector;
use crate::fmi2::api::Fmi2;
use crate::fmi2::state::Fmi2Function;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::sync::LazyLock;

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

/// The live FMI 2.0 instances.
static INSTANCES: LazyLock<Registry<Fmi2>> =
    LazyLock::new(|| Registry::new(crate::core::handles::Kind::Fmi2Instance));

/// The number of live FMI 2.0 instances (for tests of freeing).
pub fn live_instances() -> usize {
    INSTANCES.len()
}

/// The master's logger and environment.
struct Fmi2Sink {
    function: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    name: CString,
}

// SAFETY: the logger and its environment are the master's, valid for the instance's lifetime
// (FMI 2.0); the FMU calls them only from inside calls the master makes on this instance, one at
// a time (the registry refuses concurrent calls), so they are never used from two threads at
// once by this FMU.
unsafe impl Send for Fmi2Sink {}
// SAFETY: as for Send: shared references are used only to make those one-at-a-time calls.
unsafe impl Sync for Fmi2Sink {}

impl Sink for Fmi2Sink {
    fn send(&self, status: Status, category: &CStr, message: &CStr) {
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

/// Run `body` on the instance behind `c`.
fn call(
    c: fmi2Component,
    function: &'static str,
    body: impl FnOnce(&mut Fmi2) -> Result<()>,
) -> fmi2Status {
    status_code(with_instance(&*INSTANCES, c as usize, function, body))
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
    const FUNCTION: &str = "fmi2Instantiate";
    guarded(FUNCTION, std::ptr::null_mut(), || {
        if functions.is_null() {
            return std::ptr::null_mut(); // no callbacks, so no logger to tell
        }
        // SAFETY: non-NULL; points to the master's callback struct for the duration of the
        // call (FMI 2.0), which we copy.
        let callbacks = unsafe { &*functions };
        // SAFETY: instanceName is NULL or a NUL-terminated string (FMI 2.0 contract).
        let name = unsafe { input_str(instanceName, "instanceName") };
        let display_name = name.as_deref().unwrap_or("GearPair").to_string();
        let (logger, freed) = make_logger(callbacks.logger.map(|function| Fmi2Sink {
            function,
            environment: callbacks.componentEnvironment,
            name: c_string(&display_name),
        }));
        if let Err(e) = name {
            return refuse(&logger, FUNCTION, &e.to_string());
        }
        let interface = match fmuType {
            fmi2ModelExchange => Interface::ModelExchange,
            fmi2CoSimulation => Interface::CoSimulation,
            other => {
                let message = format!(
                    "fmuType {other} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"
                );
                return refuse(&logger, FUNCTION, &message);
            }
        };
        // SAFETY: fmuGUID is NULL or a NUL-terminated string (FMI 2.0 contract).
        let guid = match unsafe { input_str(fmuGUID, "fmuGUID") } {
            Ok(guid) => guid,
            Err(e) => return refuse(&logger, FUNCTION, &e.to_string()),
        };
        // The resource location (NULL or a file: URI) is accepted as is: no model has resources.
        let log = Log::new(logger.clone(), loggingOn != 0);
        match crate::served::fmi2_instance(guid, display_name, log, interface) {
            Ok(instance) => match INSTANCES.insert(instance, freed) {
                Ok(handle) => handle as fmi2Component,
                Err(e) => refuse(&logger, FUNCTION, &e.to_string()),
            },
            Err(message) => refuse(&logger, FUNCTION, &message),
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
        let names = unsafe { super::categories(categories, nCategories)? };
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

const ARRAYS: ArrayNames = ["vr", "value"];

/// The body of the fmi2Get* functions: `read` gets the values of the references.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn get<T: Copy>(
    c: fmi2Component,
    function: &'static str,
    (vr, nvr, value): (*const fmi2ValueReference, usize, *mut T),
    read: impl FnOnce(&mut Fmi2, &[u32]) -> Result<Vec<T>>,
) -> fmi2Status {
    call(c, function, |instance| {
        // SAFETY: forwarded contract of this function.
        unsafe { get_values(vr, nvr, value, nvr, ARRAYS, |refs| read(instance, refs)) }
    })
}

/// The body of the fmi2Set* functions: `write` sets the references to their values.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements (FMI 2.0 contract).
unsafe fn set<T>(
    c: fmi2Component,
    function: &'static str,
    (vr, nvr, value): (*const fmi2ValueReference, usize, *const T),
    write: impl FnOnce(&mut Fmi2, &[u32], &[T]) -> Result<()>,
) -> fmi2Status {
    call(c, function, |instance| {
        // SAFETY: forwarded contract of this function.
        let (refs, values) = unsafe { set_values(vr, nvr, value, nvr, ARRAYS)? };
        write(instance, refs, values)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe { get(c, "fmi2GetReal", (vr, nvr, value), |i, r| i.get_reals(r)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe {
        get(c, "fmi2GetInteger", (vr, nvr, value), |i, r| {
            i.get_integers(r)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    let get_booleans = |i: &mut Fmi2, refs: &[u32]| {
        let flags = i.get_booleans(refs)?;
        Ok(flags.into_iter().map(fmi2Boolean::from).collect())
    };
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe { get(c, "fmi2GetBoolean", (vr, nvr, value), get_booleans) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let no_strings = |i: &mut Fmi2, refs: &[u32]| {
        i.no_strings(Fmi2Function::GetString, refs)?;
        Ok(Vec::new())
    };
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe { get(c, "fmi2GetString", (vr, nvr, value), no_strings) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe {
        set(c, "fmi2SetReal", (vr, nvr, value), |i, r, v| {
            i.set_reals(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe {
        set(c, "fmi2SetInteger", (vr, nvr, value), |i, r, v| {
            i.set_integers(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe {
        set(c, "fmi2SetBoolean", (vr, nvr, value), |i, r, v| {
            i.set_booleans(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let no_strings =
        |i: &mut Fmi2, refs: &[u32], _: &[fmi2String]| i.no_strings(Fmi2Function::SetString, refs);
    // SAFETY: FMI 2.0 contract on vr/value.
    unsafe { set(c, "fmi2SetString", (vr, nvr, value), no_strings) }
}

// ---- FMU states -----------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    call(c, "fmi2GetFMUstate", |instance| {
        // SAFETY: NULL or the master's fmi2FMUstate variable (FMI 2.0 contract).
        unsafe { get_fmu_state(FMUstate, "FMUstate", |h| instance.get_fmu_state(h)) }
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
        // SAFETY: NULL or the master's fmi2FMUstate variable (FMI 2.0 contract).
        unsafe { free_fmu_state(FMUstate, "FMUstate", |h| instance.free_fmu_state(h)) }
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
        let out = serializedState as *mut u8;
        // SAFETY: `serializedState` points to `size` writable bytes (FMI 2.0 contract).
        unsafe { serialize_fmu_state(blob, out, size, "fmi2SerializedFMUstateSize") }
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
        let bytes = serializedState as *const u8;
        let deserialize = |blob: &[u8], h| instance.deserialize_fmu_state(blob, h);
        // SAFETY: `serializedState` points to `size` readable bytes, FMUstate is NULL or the
        // master's fmi2FMUstate variable (FMI 2.0 contract).
        unsafe { deserialize_fmu_state(bytes, size, FMUstate, "FMUstate", deserialize) }
    })
}

// ---- not provided (the capability flags say so) -----------------------------------------------

not_provided! {
    fmi2Component, fmi2Status;
    (Fmi2Function::GetDirectionalDerivative, "not provided by this FMU (providesDirectionalDerivative=\"false\")") {
        fmi2GetDirectionalDerivative(_vUnknown_ref: *const fmi2ValueReference, _nUnknown: usize, _vKnown_ref: *const fmi2ValueReference, _nKnown: usize, _dvKnown: *const fmi2Real, _dvUnknown: *mut fmi2Real);
    }
    (Fmi2Function::SetRealInputDerivatives, "input derivatives are not used by this FMU (canInterpolateInputs=\"false\")") {
        fmi2SetRealInputDerivatives(_vr: *const fmi2ValueReference, _nvr: usize, _order: *const fmi2Integer, _value: *const fmi2Real);
    }
    (Fmi2Function::GetRealOutputDerivatives, "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")") {
        fmi2GetRealOutputDerivatives(_vr: *const fmi2ValueReference, _nvr: usize, _order: *const fmi2Integer, _value: *mut fmi2Real);
    }
    (Fmi2Function::CancelStep, "no step is in progress: fmi2DoStep always completes before returning (canRunAsynchronuously=\"false\")") {
        fmi2CancelStep();
    }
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
        let update = instance.new_discrete_states()?;
        // One pass settles the event: no further update is needed; these models never
        // terminate a simulation or change the nominals.
        let c_info = fmi2EventInfo {
            newDiscreteStatesNeeded: 0,
            terminateSimulation: 0,
            nominalsOfContinuousStatesChanged: 0,
            valuesOfContinuousStatesChanged: update.states_changed.into(),
            nextEventTimeDefined: update.next_time_event.is_some().into(),
            nextEventTime: update.next_time_event.unwrap_or(0.0),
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
            write_out(enterEventMode, enter.into(), "enterEventMode")?;
            write_out(terminateSimulation, terminate.into(), "terminateSimulation")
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

/// The body of the Model Exchange getters of n values; `what`: the array's name.
///
/// # Safety
/// `out` points to `n` writable values (FMI 2.0 contract).
unsafe fn exchange_vector(
    c: fmi2Component,
    function: &'static str,
    which: ExchangeVector,
    (out, n, what): (*mut fmi2Real, usize, &str),
) -> fmi2Status {
    call(c, function, |instance| {
        // SAFETY: forwarded contract of this function.
        unsafe { get_vector(out, n, what, |n| instance.exchange_vector(which, n)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    let which = ExchangeVector::Derivatives;
    // SAFETY: FMI 2.0 contract on derivatives/nx.
    unsafe {
        exchange_vector(
            c,
            "fmi2GetDerivatives",
            which,
            (derivatives, nx, "derivatives"),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    let which = ExchangeVector::EventIndicators;
    let out = (eventIndicators, ni, "eventIndicators");
    // SAFETY: FMI 2.0 contract on eventIndicators/ni.
    unsafe { exchange_vector(c, "fmi2GetEventIndicators", which, out) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    let which = ExchangeVector::ContinuousStates;
    // SAFETY: FMI 2.0 contract on x/nx.
    unsafe { exchange_vector(c, "fmi2GetContinuousStates", which, (x, nx, "x")) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    let function = "fmi2GetNominalsOfContinuousStates";
    let which = ExchangeVector::Nominals;
    // SAFETY: FMI 2.0 contract on x_nominal/nx.
    unsafe { exchange_vector(c, function, which, (x_nominal, nx, "x_nominal")) }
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
pub extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    call(c, "fmi2GetStatus", |instance| {
        instance.get_status(Fmi2Function::GetStatus, s)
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
            return instance.get_status(Fmi2Function::GetRealStatus, s);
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
        instance.get_status(Fmi2Function::GetIntegerStatus, s)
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
            return instance.get_status(Fmi2Function::GetBooleanStatus, s);
        }
        let terminated = instance.terminated_status()?;
        // SAFETY: `value` is NULL or points to an fmi2Boolean (FMI 2.0 contract).
        unsafe { write_out(value, terminated.into(), "value") }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    call(c, "fmi2GetStringStatus", |instance| {
        instance.get_status(Fmi2Function::GetStringStatus, s)
    })
}
