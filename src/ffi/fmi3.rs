//! The FMI 3.0 C ABI, Model Exchange and Co-Simulation: all 75 functions of fmi3Functions.h
//! (Scheduled Execution, clocks, intervals, derivatives and variable dependencies are refused
//! with a message). Each converts its pointers with the bodies shared in `ffi`, calls the safe
//! `fmi3::api::Fmi3` of its instance inside the one panic boundary, and returns the status.
//!
//! `fmi3Boolean` is C `bool`. Arguments and arrays of it are read here as bytes, so a value other
//! than 0 or 1 from a buggy importer is an error, not undefined behaviour; results are written as
//! the bytes 0 and 1.
//!
//! # Safety
//! Every exported function follows the FMI 3.0 contract for its pointer arguments: arrays point to
//! at least as many elements as their count says, strings are NUL-terminated. Instance and
//! FMU-state handles are ids checked against registries (see `ffi`).

#![allow(
    non_snake_case,
    non_camel_case_types,
    non_upper_case_globals,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use super::{
    deserialize_fmu_state, free_fmu_state, get_fmu_state, get_values, get_vector, guarded,
    input_slice, input_str, make_logger, not_provided, output_slice, refuse, serialize_fmu_state,
    set_values, status_code, with_instance, write_out, ArrayNames, Registry, Sink,
};
use crate::core::error::{Error, Result, Status};
use crate::core::log::{Log, Logger};
use crate::core::model::Interface;
use crate::fmi::session::ExchangeVector;
use crate::fmi3::api::Fmi3;
use crate::fmi3::state::Fmi3Function;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, LazyLock};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
/// C `bool`, handled as a byte (see the module docs).
pub type fmi3Boolean = u8;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
pub type fmi3Clock = u8;
pub type fmi3Status = c_int;
pub type fmi3DependencyKind = c_int;
pub type fmi3IntervalQualifier = c_int;

pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
/// Never called: the FMUs provide no intermediate update.
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// The live FMI 3.0 instances.
static INSTANCES: LazyLock<Registry<Fmi3>> =
    LazyLock::new(|| Registry::new(crate::core::handles::Kind::Fmi3Instance));

/// The number of live FMI 3.0 instances (for tests of freeing).
pub fn live_instances() -> usize {
    INSTANCES.len()
}

/// The master's logger and environment.
struct Fmi3Sink {
    function: unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String),
    environment: fmi3InstanceEnvironment,
}

// SAFETY: the callback and its environment are the master's, valid for the instance's lifetime
// (FMI 3.0); this FMU calls them only from inside calls on the instance, one at a time (the
// registry refuses concurrent calls).
unsafe impl Send for Fmi3Sink {}
// SAFETY: as for Send: shared references are used only to make those one-at-a-time calls.
unsafe impl Sync for Fmi3Sink {}

impl Sink for Fmi3Sink {
    fn send(&self, status: Status, category: &CStr, message: &CStr) {
        // SAFETY: the master's callback with its own environment and two NUL-terminated strings
        // that live until it returns (fmi3LogMessageCallback is not variadic).
        unsafe {
            (self.function)(
                self.environment,
                status as fmi3Status,
                category.as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

fn call(
    instance: fmi3Instance,
    function: &'static str,
    body: impl FnOnce(&mut Fmi3) -> Result<()>,
) -> fmi3Status {
    status_code(with_instance(
        &*INSTANCES,
        instance as usize,
        function,
        body,
    ))
}

fn flag(value: fmi3Boolean, what: &str) -> Result<bool> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        other => Err(Error::Argument(format!(
            "{what} must be fmi3False or fmi3True, got the byte {other}"
        ))),
    }
}

// ---- instantiation ----------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// The instance's logger: the master's callback, if it gave one.
fn logger(
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> (Option<Logger>, Arc<AtomicBool>) {
    make_logger(log_message.map(|function| Fmi3Sink {
        function,
        environment,
    }))
}

/// The arguments that fmi3InstantiateModelExchange and fmi3InstantiateCoSimulation share:
/// (instanceName, instantiationToken), (visible, loggingOn), (instanceEnvironment, logMessage).
type Arguments = (
    (fmi3String, fmi3String),
    (fmi3Boolean, fmi3Boolean),
    (fmi3InstanceEnvironment, fmi3LogMessageCallback),
);

/// Shared body of the instantiation functions, inside the panic boundary; `options`:
/// Co-Simulation's (eventModeUsed, earlyReturnAllowed).
///
/// # Safety
/// The strings are NULL or NUL-terminated (FMI 3.0 contract).
unsafe fn instantiate(
    function: &'static str,
    interface: Interface,
    options: (fmi3Boolean, fmi3Boolean),
    arguments: Arguments,
) -> fmi3Instance {
    let ((instanceName, instantiationToken), (visible, loggingOn), callback) = arguments;
    guarded(function, std::ptr::null_mut(), || {
        let (logger, freed) = logger(callback.0, callback.1);
        let refuse = |message: String| refuse(&logger, function, &message);
        // SAFETY: forwarded contract of this function.
        let name = match unsafe { input_str(instanceName, "instanceName") } {
            Ok(name) => name.to_string(),
            Err(e) => return refuse(e.to_string()),
        };
        // SAFETY: forwarded contract of this function.
        let token = match unsafe { input_str(instantiationToken, "instantiationToken") } {
            Ok(token) => token,
            Err(e) => return refuse(e.to_string()),
        };
        // (visible has no meaning here, but a byte other than 0/1 is not a C bool)
        let flags = flag(visible, "visible")
            .and_then(|_| flag(loggingOn, "loggingOn"))
            .and_then(|on| {
                Ok((
                    on,
                    flag(options.0, "eventModeUsed")?,
                    flag(options.1, "earlyReturnAllowed")?,
                ))
            });
        let (logging_on, event_mode_used, early_return_allowed) = match flags {
            Ok(flags) => flags,
            Err(e) => return refuse(e.to_string()),
        };
        // The resource path is accepted as is: no model has resources.
        let log = Log::new(logger.clone(), logging_on);
        let options = (event_mode_used, early_return_allowed);
        let hot_loops = super::isa::hot_loops();
        match crate::served::fmi3_instance(token, name, log, interface, options, hot_loops) {
            Ok(instance) => match INSTANCES.insert(instance, freed) {
                Ok(handle) => handle as fmi3Instance,
                Err(e) => refuse(e.to_string()),
            },
            Err(message) => refuse(message),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    let strings = (instanceName, instantiationToken);
    let flags = (visible, loggingOn);
    let callback = (instanceEnvironment, logMessage);
    // SAFETY: FMI 3.0 contract on the strings.
    unsafe {
        instantiate(
            "fmi3InstantiateModelExchange",
            Interface::ModelExchange,
            (0, 0),
            (strings, flags, callback),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let options = (eventModeUsed, earlyReturnAllowed);
    let strings = (instanceName, instantiationToken);
    let flags = (visible, loggingOn);
    let callback = (instanceEnvironment, logMessage);
    // SAFETY: FMI 3.0 contract on the strings.
    unsafe {
        instantiate(
            "fmi3InstantiateCoSimulation",
            Interface::CoSimulation,
            options,
            (strings, flags, callback),
        )
    }
}

/// Refused (only its logger is used, to say so).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    const FUNCTION: &str = "fmi3InstantiateScheduledExecution";
    guarded(FUNCTION, std::ptr::null_mut(), || {
        let (logger, _) = logger(instanceEnvironment, logMessage);
        let why = "Scheduled Execution is not provided by this FMU (only Model Exchange and \
                   Co-Simulation)";
        refuse(&logger, FUNCTION, why)
    })
}

#[no_mangle]
pub extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    guarded("fmi3FreeInstance", (), || {
        INSTANCES.free(instance as usize, "fmi3FreeInstance")
    })
}

// ---- life cycle -------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    call(instance, "fmi3SetDebugLogging", |i| {
        let on = flag(loggingOn, "loggingOn")?;
        // SAFETY: `categories` points to nCategories strings (FMI 3.0 contract).
        let names = unsafe { super::categories(categories, nCategories)? };
        i.set_debug_logging(on, &names)
    })
}

#[no_mangle]
pub extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    call(instance, "fmi3EnterInitializationMode", |i| {
        let tolerance = flag(toleranceDefined, "toleranceDefined")?.then_some(tolerance);
        let stop = flag(stopTimeDefined, "stopTimeDefined")?.then_some(stopTime);
        i.enter_initialization_mode(tolerance, startTime, stop)
    })
}

#[no_mangle]
pub extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

#[no_mangle]
pub extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3EnterEventMode", |i| i.enter_event_mode())
}

#[no_mangle]
pub extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3Terminate", |i| i.terminate())
}

#[no_mangle]
pub extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3Reset", |i| i.reset())
}

#[no_mangle]
pub extern "C" fn fmi3EnterConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3EnterConfigurationMode", |i| {
        i.enter_configuration_mode()
    })
}

#[no_mangle]
pub extern "C" fn fmi3ExitConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3ExitConfigurationMode", |i| {
        i.exit_configuration_mode()
    })
}

// ---- values -----------------------------------------------------------------------------------

const ARRAYS: ArrayNames = ["valueReferences", "values"];

/// The array arguments of a getter or setter: the references, the values and their counts.
type Arrays<P> = (*const fmi3ValueReference, usize, P, usize);

/// The body of the fmi3Get* functions: `read` gets the values of the references (arrays
/// flattened; nValues must be their number).
///
/// # Safety
/// The arrays hold as many elements as their counts say (FMI 3.0 contract).
unsafe fn get<T: Copy>(
    instance: fmi3Instance,
    function: &'static str,
    (refs, n_refs, values, n_values): Arrays<*mut T>,
    read: impl FnOnce(&mut Fmi3, &[u32]) -> Result<Vec<T>>,
) -> fmi3Status {
    call(instance, function, |i| {
        // SAFETY: forwarded contract of this function.
        unsafe { get_values(refs, n_refs, values, n_values, ARRAYS, |r| read(i, r)) }
    })
}

/// The body of the fmi3Set* functions: `write` sets the references to the values.
///
/// # Safety
/// The arrays hold as many elements as their counts say (FMI 3.0 contract).
unsafe fn set<T>(
    instance: fmi3Instance,
    function: &'static str,
    (refs, n_refs, values, n_values): Arrays<*const T>,
    write: impl FnOnce(&mut Fmi3, &[u32], &[T]) -> Result<()>,
) -> fmi3Status {
    call(instance, function, |i| {
        // SAFETY: forwarded contract of this function.
        let (refs, values) = unsafe { set_values(refs, n_refs, values, n_values, ARRAYS)? };
        write(i, refs, values)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { get(instance, "fmi3GetFloat64", arrays, |i, r| i.get_float64(r)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { get(instance, "fmi3GetInt32", arrays, |i, r| i.get_int32(r)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    let get_boolean =
        |i: &mut Fmi3, r: &[u32]| Ok(i.get_boolean(r)?.into_iter().map(u8::from).collect());
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { get(instance, "fmi3GetBoolean", arrays, get_boolean) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt64,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { get(instance, "fmi3GetUInt64", arrays, |i, r| i.get_uint64(r)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe {
        set(instance, "fmi3SetFloat64", arrays, |i, r, v| {
            i.set_float64(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe {
        set(instance, "fmi3SetInt32", arrays, |i, r, v| {
            i.set_int32(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays (read as bytes: see the module docs).
    unsafe {
        set(instance, "fmi3SetBoolean", arrays, |i, r, v| {
            i.set_boolean(r, v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt64,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe {
        set(instance, "fmi3SetUInt64", arrays, |i, r, v| {
            i.set_uint64(r, v)
        })
    }
}

/// The getters and setters of the types no variable of these models has: fine for no value
/// references, an error naming the type otherwise (nValues is not checked: nothing is read or
/// written).
macro_rules! no_variables {
    ($($get:ident, $set:ident, $ty:ty, $name:literal, $set_rule:expr;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $ty,
            nValues: usize,
        ) -> fmi3Status {
            call(instance, stringify!($get), |i| {
                // SAFETY: FMI 3.0 contract on the arrays.
                let refs =
                    unsafe { input_slice(valueReferences, nValueReferences, "valueReferences")? };
                // SAFETY: FMI 3.0 contract on the arrays.
                let _ = unsafe { output_slice(values, nValues, "values")? };
                i.no_variables_of(Fmi3Function::Get, $name, refs)
            })
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const $ty,
            nValues: usize,
        ) -> fmi3Status {
            let arrays = (valueReferences, nValueReferences, values, nValues);
            let no_variables = |i: &mut Fmi3, refs: &[u32], _: &[$ty]| {
                i.no_variables_of($set_rule, $name, refs)
            };
            // SAFETY: FMI 3.0 contract on the arrays.
            unsafe { set(instance, stringify!($set), arrays, no_variables) }
        }
    )*};
}

// Float32 can be continuous: its setter is allowed where fmi3SetFloat64 is.
no_variables! {
    fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32", Fmi3Function::SetFloat64;
    fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8", Fmi3Function::SetOther;
    fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8", Fmi3Function::SetOther;
    fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16", Fmi3Function::SetOther;
    fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16", Fmi3Function::SetOther;
    fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32", Fmi3Function::SetOther;
    fmi3GetInt64, fmi3SetInt64, fmi3Int64, "Int64", Fmi3Function::SetOther;
    fmi3GetString, fmi3SetString, fmi3String, "String", Fmi3Function::SetOther;
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    call(instance, "fmi3GetBinary", |i| {
        // SAFETY: FMI 3.0 contract on the arrays.
        let refs = unsafe { input_slice(valueReferences, nValueReferences, "valueReferences")? };
        // SAFETY: FMI 3.0 contract on the arrays.
        let _ = unsafe { output_slice(values, nValues, "values")? };
        i.no_variables_of(Fmi3Function::Get, "Binary", refs)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    let arrays = (valueReferences, nValueReferences, values, nValues);
    let no_variables = |i: &mut Fmi3, refs: &[u32], _: &[fmi3Binary]| {
        i.no_variables_of(Fmi3Function::SetOther, "Binary", refs)
    };
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { set(instance, "fmi3SetBinary", arrays, no_variables) }
}

/// fmi3GetClock and fmi3SetClock: no clocks (and no count of values to check).
///
/// # Safety
/// `refs` points to `n_refs` elements (FMI 3.0 contract).
unsafe fn no_clocks(
    instance: fmi3Instance,
    function: &'static str,
    refs: *const fmi3ValueReference,
    n_refs: usize,
) -> fmi3Status {
    call(instance, function, |i| {
        // SAFETY: forwarded contract of this function.
        let refs = unsafe { input_slice(refs, n_refs, "valueReferences")? };
        i.no_variables_of(Fmi3Function::Clocks, "Clock", refs)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { no_clocks(instance, "fmi3GetClock", valueReferences, nValueReferences) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    // SAFETY: FMI 3.0 contract on the arrays.
    unsafe { no_clocks(instance, "fmi3SetClock", valueReferences, nValueReferences) }
}

// ---- not provided: dependencies, derivatives, clocks, Scheduled Execution ---------------------

const NO_DEPENDENCIES: &str =
    "variable dependencies are given in the model description only (providesPerElementDependencies=\"false\")";
const NO_DERIVATIVES: &str =
    "not provided by this FMU (providesDirectionalDerivatives=\"false\", providesAdjointDerivatives=\"false\")";
const NO_CLOCKS: &str = "this model has no clocks";
const NO_OUTPUT_DERIVATIVES: &str =
    "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")";

not_provided! {
    fmi3Instance, fmi3Status;
    (Fmi3Function::GetVariableDependencies, NO_DEPENDENCIES) {
        fmi3GetNumberOfVariableDependencies(_valueReference: fmi3ValueReference, _nDependencies: *mut usize);
        fmi3GetVariableDependencies(_dependent: fmi3ValueReference, _elementIndicesOfDependent: *mut usize, _independents: *mut fmi3ValueReference, _elementIndicesOfIndependents: *mut usize, _dependencyKinds: *mut fmi3DependencyKind, _nDependencies: usize);
    }
    (Fmi3Function::GetDirectionalDerivative, NO_DERIVATIVES) {
        fmi3GetDirectionalDerivative(_unknowns: *const fmi3ValueReference, _nUnknowns: usize, _knowns: *const fmi3ValueReference, _nKnowns: usize, _seed: *const fmi3Float64, _nSeed: usize, _sensitivity: *mut fmi3Float64, _nSensitivity: usize);
        fmi3GetAdjointDerivative(_unknowns: *const fmi3ValueReference, _nUnknowns: usize, _knowns: *const fmi3ValueReference, _nKnowns: usize, _seed: *const fmi3Float64, _nSeed: usize, _sensitivity: *mut fmi3Float64, _nSensitivity: usize);
    }
    (Fmi3Function::Clocks, NO_CLOCKS) {
        fmi3GetIntervalDecimal(_r: *const fmi3ValueReference, _n: usize, _intervals: *mut fmi3Float64, _q: *mut fmi3IntervalQualifier);
        fmi3GetIntervalFraction(_r: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64, _q: *mut fmi3IntervalQualifier);
        fmi3GetShiftDecimal(_r: *const fmi3ValueReference, _n: usize, _shifts: *mut fmi3Float64);
        fmi3GetShiftFraction(_r: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64);
        fmi3SetIntervalDecimal(_r: *const fmi3ValueReference, _n: usize, _intervals: *const fmi3Float64);
        fmi3SetIntervalFraction(_r: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
        fmi3SetShiftDecimal(_r: *const fmi3ValueReference, _n: usize, _shifts: *const fmi3Float64);
        fmi3SetShiftFraction(_r: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
    }
    (Fmi3Function::ActivateModelPartition, "Scheduled Execution is not provided by this FMU") {
        fmi3ActivateModelPartition(_clockReference: fmi3ValueReference, _activationTime: fmi3Float64);
    }
    (Fmi3Function::GetOutputDerivatives, NO_OUTPUT_DERIVATIVES) {
        fmi3GetOutputDerivatives(_valueReferences: *const fmi3ValueReference, _nValueReferences: usize, _orders: *const fmi3Int32, _values: *mut fmi3Float64, _nValues: usize);
    }
}

// ---- FMU states ---------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    call(instance, "fmi3GetFMUState", |i| {
        // SAFETY: NULL or the master's fmi3FMUState variable (FMI 3.0 contract).
        unsafe { get_fmu_state(FMUState, "FMUState", |h| i.get_fmu_state(h)) }
    })
}

#[no_mangle]
pub extern "C" fn fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status {
    call(instance, "fmi3SetFMUState", |i| {
        i.set_fmu_state(FMUState as u64)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    call(instance, "fmi3FreeFMUState", |i| {
        // SAFETY: NULL or the master's fmi3FMUState variable (FMI 3.0 contract).
        unsafe { free_fmu_state(FMUState, "FMUState", |h| i.free_fmu_state(h)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    call(instance, "fmi3SerializedFMUStateSize", |i| {
        let blob = i.serialize_fmu_state(FMUState as u64)?;
        // SAFETY: `size` is NULL or points to a size_t (FMI 3.0 contract).
        unsafe { write_out(size, blob.len(), "size") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    call(instance, "fmi3SerializeFMUState", |i| {
        let blob = i.serialize_fmu_state(FMUState as u64)?;
        // SAFETY: `serializedState` points to `size` writable bytes (FMI 3.0 contract).
        unsafe { serialize_fmu_state(blob, serializedState, size, "fmi3SerializedFMUStateSize") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    call(instance, "fmi3DeserializeFMUState", |i| {
        let deserialize = |blob: &[u8], h| i.deserialize_fmu_state(blob, h);
        // SAFETY: `serializedState` points to `size` readable bytes, FMUState is NULL or the
        // master's fmi3FMUState variable (FMI 3.0 contract).
        unsafe { deserialize_fmu_state(serializedState, size, FMUState, "FMUState", deserialize) }
    })
}

// ---- events -------------------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3EvaluateDiscreteStates", |i| {
        i.evaluate_discrete_states()
    })
}

/// Write a flag through an optional out-pointer (NULL: the importer does not want it).
///
/// # Safety
/// `ptr` is NULL or points to a writable fmi3Boolean.
unsafe fn write_flag(ptr: *mut fmi3Boolean, value: bool) {
    if !ptr.is_null() {
        // SAFETY: non-NULL and writable per the caller's contract.
        unsafe { ptr.write(value as fmi3Boolean) };
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    call(instance, "fmi3UpdateDiscreteStates", |i| {
        let update = i.update_discrete_states()?;
        // One pass settles the event: no further update is needed; these models never
        // terminate a simulation or change the nominals.
        // SAFETY: each out-pointer is NULL or points to the master's variable (FMI 3.0).
        unsafe {
            write_flag(discreteStatesNeedUpdate, false);
            write_flag(terminateSimulation, false);
            write_flag(nominalsOfContinuousStatesChanged, false);
            write_flag(valuesOfContinuousStatesChanged, update.states_changed);
            write_flag(nextEventTimeDefined, update.next_time_event.is_some());
            if !nextEventTime.is_null() {
                nextEventTime.write(update.next_time_event.unwrap_or(0.0));
            }
        }
        Ok(())
    })
}

// ---- Model Exchange ---------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3EnterContinuousTimeMode", |i| {
        i.enter_continuous_time_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    call(instance, "fmi3CompletedIntegratorStep", |i| {
        flag(
            noSetFMUStatePriorToCurrentPoint,
            "noSetFMUStatePriorToCurrentPoint",
        )?;
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return Err(Error::Argument(
                "enterEventMode or terminateSimulation is NULL".into(),
            ));
        }
        let (enter, terminate) = i.completed_integrator_step()?;
        // SAFETY: both non-NULL; they point to the master's fmi3Boolean variables.
        unsafe {
            write_flag(enterEventMode, enter);
            write_flag(terminateSimulation, terminate);
        }
        Ok(())
    })
}

#[no_mangle]
pub extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    call(instance, "fmi3SetTime", |i| i.set_time(time))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    call(instance, "fmi3SetContinuousStates", |i| {
        // SAFETY: `continuousStates` points to nContinuousStates values (FMI 3.0 contract).
        let x = unsafe { input_slice(continuousStates, nContinuousStates, "continuousStates")? };
        i.set_continuous_states(x)
    })
}

/// The body of the Model Exchange getters of n values; `what`: the array's name.
///
/// # Safety
/// `out` points to `n` writable values (FMI 3.0 contract).
unsafe fn exchange_vector(
    instance: fmi3Instance,
    function: &'static str,
    which: ExchangeVector,
    (out, n, what): (*mut fmi3Float64, usize, &str),
) -> fmi3Status {
    call(instance, function, |i| {
        // SAFETY: forwarded contract of this function.
        unsafe { get_vector(out, n, what, |n| i.exchange_vector(which, n)) }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let function = "fmi3GetContinuousStateDerivatives";
    let out = (derivatives, nContinuousStates, "derivatives");
    // SAFETY: FMI 3.0 contract on the array.
    unsafe { exchange_vector(instance, function, ExchangeVector::Derivatives, out) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    let which = ExchangeVector::EventIndicators;
    let out = (eventIndicators, nEventIndicators, "eventIndicators");
    // SAFETY: FMI 3.0 contract on the array.
    unsafe { exchange_vector(instance, "fmi3GetEventIndicators", which, out) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let which = ExchangeVector::ContinuousStates;
    let out = (continuousStates, nContinuousStates, "continuousStates");
    // SAFETY: FMI 3.0 contract on the array.
    unsafe { exchange_vector(instance, "fmi3GetContinuousStates", which, out) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let function = "fmi3GetNominalsOfContinuousStates";
    let out = (nominals, nContinuousStates, "nominals");
    // SAFETY: FMI 3.0 contract on the array.
    unsafe { exchange_vector(instance, function, ExchangeVector::Nominals, out) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    call(instance, "fmi3GetNumberOfEventIndicators", |i| {
        let n = i.number_of_event_indicators()?;
        // SAFETY: NULL or a writable size_t (FMI 3.0 contract).
        unsafe { write_out(nEventIndicators, n, "nEventIndicators") }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    call(instance, "fmi3GetNumberOfContinuousStates", |i| {
        let n = i.number_of_continuous_states()?;
        // SAFETY: NULL or a writable size_t (FMI 3.0 contract).
        unsafe { write_out(nContinuousStates, n, "nContinuousStates") }
    })
}

// ---- Co-Simulation ----------------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    call(instance, "fmi3EnterStepMode", |i| i.enter_step_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    call(instance, "fmi3DoStep", |i| {
        flag(
            noSetFMUStatePriorToCurrentPoint,
            "noSetFMUStatePriorToCurrentPoint",
        )?;
        if eventHandlingNeeded.is_null()
            || terminateSimulation.is_null()
            || earlyReturn.is_null()
            || lastSuccessfulTime.is_null()
        {
            return Err(Error::Argument(
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is \
                 NULL"
                    .into(),
            ));
        }
        let result = i.do_step(currentCommunicationPoint, communicationStepSize)?;
        // SAFETY: all four are non-NULL and point to the master's variables (FMI 3.0).
        unsafe {
            write_flag(eventHandlingNeeded, result.event_handling_needed);
            write_flag(terminateSimulation, result.terminate_simulation);
            write_flag(earlyReturn, result.early_return);
            lastSuccessfulTime.write(result.last_successful_time);
        }
        Ok(())
    })
}
