//! The C ABI: the only module with `unsafe` code. Everything an entry point needs besides its
//! own conversions lives here:
//!
//! * handles: an instance handle is a tagged id in a registry (`core::handles`), never a heap
//!   address, so a freed handle is recognised forever, a second free of a freed handle cannot
//!   free a live instance, and another FMU's or FMI version's handle is refused;
//! * one call at a time per instance: a call that finds its instance busy (another thread, or a
//!   logger callback calling back into the FMU) is refused, never run concurrently; a free while
//!   a call runs is deferred until that call returns;
//! * one panic boundary (`with_instance`): failures are logged as "<function>: <message>",
//!   panics become fmiFatal and are reported through the logger only;
//! * pointer helpers that turn NULL into an error instead of undefined behaviour, and the bodies
//!   that both versions' C shells share: typed getters and setters, Model Exchange vectors, FMU
//!   states, log categories.

pub mod fmi2;
pub mod fmi3;
pub mod isa;

use crate::core::error::{Error, Result, Status};
use crate::core::handles::{self, Kind};
use crate::core::log::{self, Logger};
use crate::fmi::Boundary;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Once, RwLock, TryLockError};

thread_local! {
    /// How deep this thread is inside calls of a master's logger (from this FMU).
    static IN_LOGGER: Cell<u32> = const { Cell::new(0) };
    /// How deep this thread is inside FMI calls: panics there are reported, not printed.
    static IN_CALL: Cell<u32> = const { Cell::new(0) };
    /// The last panic's message and location, caught by the hook for the boundary.
    static PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Panics inside an FMI call go to the master's logger only; others keep the previous hook.
/// (The hook is this library's own: a cdylib has its own copy of std.)
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CALL.with(Cell::get) > 0 {
                let location = info
                    .location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                let payload = info.payload();
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                PANIC.with(|p| *p.borrow_mut() = Some(format!("{message}{location}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// The C side of a logger: calls the master's function, stays silent once the instance is
/// freed (the master's environment may be gone), and marks this thread as inside the logger.
pub trait Sink: Send + Sync {
    /// (NUL bytes in the texts have become spaces.)
    fn send(&self, status: Status, category: &CStr, message: &CStr);
}

struct Guarded<S: Sink> {
    sink: S,
    freed: Arc<AtomicBool>,
}

impl<S: Sink> Guarded<S> {
    fn log(&self, status: Status, category: &str, message: &str) {
        if self.freed.load(Ordering::Acquire) {
            return;
        }
        let (category, message) = (c_string(category), c_string(message));
        IN_LOGGER.with(|depth| depth.set(depth.get() + 1));
        self.sink.send(status, &category, &message);
        IN_LOGGER.with(|depth| depth.set(depth.get() - 1));
    }
}

/// A safe logger for the instance (none if the master gave none), and the flag that silences it
/// when the instance is freed.
pub fn make_logger<S: Sink + 'static>(sink: Option<S>) -> (Option<Logger>, Arc<AtomicBool>) {
    let freed = Arc::new(AtomicBool::new(false));
    let logger = sink.map(|sink| {
        let guarded = Guarded {
            sink,
            freed: freed.clone(),
        };
        let logger: Logger = Arc::new(move |status, category: &str, message: &str| {
            guarded.log(status, category, message)
        });
        logger
    });
    (logger, freed)
}

/// An instantiation refused: told to the master's logger, if any; no instance (NULL).
pub fn refuse(logger: &Option<Logger>, function: &str, message: &str) -> *mut c_void {
    if let Some(log) = logger {
        log(Status::Error, log::ERROR, &format!("{function}: {message}"));
    }
    std::ptr::null_mut()
}

/// The C status of a call (fmi2Status and fmi3Status have the same codes).
pub fn status_code(result: std::result::Result<(), Status>) -> c_int {
    match result {
        Ok(()) => Status::Ok as c_int,
        Err(status) => status as c_int,
    }
}

struct Slot<T: ?Sized> {
    instance: Mutex<Box<T>>,
    /// The instance's logger, usable while the instance is busy (to say so).
    logger: Option<Logger>,
    freed: Arc<AtomicBool>,
}

/// The live instances of one FMI version (`kind`), by handle.
pub struct Registry<T: ?Sized> {
    kind: Kind,
    entries: RwLock<HashMap<usize, Arc<Slot<T>>>>,
}

impl<T: ?Sized + Boundary> Registry<T> {
    pub fn new(kind: Kind) -> Registry<T> {
        Registry {
            kind,
            entries: RwLock::new(HashMap::new()),
        }
    }

    /// A new instance's handle (an error only once this process has run out of handles).
    pub fn insert(&self, instance: Box<T>, freed: Arc<AtomicBool>) -> Result<usize> {
        let handle = handles::new(self.kind)? as usize;
        let logger = instance.log().logger().cloned();
        let entry = Arc::new(Slot {
            instance: Mutex::new(instance),
            logger,
            freed,
        });
        self.entries
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(handle, entry);
        Ok(handle)
    }

    /// The live instance of `handle`: none for another copy's, FMI version's or kind's handle
    /// (refused by its tag before any lookup), nor for a freed one.
    fn get(&self, handle: usize) -> Option<Arc<Slot<T>>> {
        handles::check(handle as u64, self.kind, "the instance").ok()?;
        self.entries
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(&handle)
            .cloned()
    }

    /// Forget a handle. The instance is dropped when the last running call on it returns (at
    /// once if none runs); its logger is silenced now.
    pub fn free(&self, handle: usize, function: &'static str) {
        if handles::check(handle as u64, self.kind, "the instance").is_err() {
            return; // not ours: nothing of ours to free (and no logger to tell)
        }
        let removed = self
            .entries
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&handle);
        let Some(entry) = removed else { return };
        if let Ok(instance) = entry.instance.try_lock() {
            if instance.log().enabled(log::CALLS) {
                instance.log().log(Status::Ok, log::CALLS, function);
            }
        }
        entry.freed.store(true, Ordering::Release);
    }

    /// The number of live instances (for tests).
    pub fn len(&self) -> usize {
        self.entries.read().unwrap_or_else(|e| e.into_inner()).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The panic boundary of every function that takes an instance: unknown, freed and busy handles
/// are refused; failures are logged as "<function>: <message>"; a panic makes the instance Fatal.
pub fn with_instance<T: ?Sized + Boundary, R>(
    registry: &Registry<T>,
    handle: usize,
    function: &'static str,
    body: impl FnOnce(&mut T) -> Result<R>,
) -> std::result::Result<R, Status> {
    install_panic_hook();
    if handle == 0 {
        return Err(Status::Error); // no instance, so no logger to tell
    }
    let Some(entry) = registry.get(handle) else {
        return Err(Status::Error); // not an instance of this library, or freed: no logger
    };
    let mut instance = match entry.instance.try_lock() {
        Ok(guard) => guard,
        Err(TryLockError::WouldBlock) => {
            // Refused; told to the logger unless we are inside it (its call back into us would
            // recurse).
            if IN_LOGGER.with(Cell::get) == 0 {
                if let Some(logger) = &entry.logger {
                    logger(
                        Status::Error,
                        log::ERROR,
                        &format!("{function}: {}", Error::Busy),
                    );
                }
            }
            return Err(Status::Error);
        }
        Err(TryLockError::Poisoned(_)) => return Err(Status::Fatal),
    };
    if instance.log().enabled(log::CALLS) {
        instance.log().log(Status::Ok, log::CALLS, function);
    }
    IN_CALL.with(|depth| depth.set(depth.get() + 1));
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        inject_fault(function);
        body(&mut **instance)
    }));
    IN_CALL.with(|depth| depth.set(depth.get() - 1));
    match outcome {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(error)) => {
            let status = error.status();
            instance
                .log()
                .log(status, log::ERROR, &format!("{function}: {error}"));
            Err(status)
        }
        Err(_) => {
            let message = PANIC
                .with(|p| p.borrow_mut().take())
                .unwrap_or_else(|| "unknown panic".into());
            instance.mark_fatal();
            instance.log().log(
                Status::Fatal,
                log::FATAL,
                &format!("{function}: internal error, the instance is unusable: {message}"),
            );
            Err(Status::Fatal)
        }
    }
}

/// A panic boundary for the functions without an instance (instantiation).
pub fn guarded<R>(function: &'static str, fallback: R, body: impl FnOnce() -> R) -> R {
    install_panic_hook();
    IN_CALL.with(|depth| depth.set(depth.get() + 1));
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        inject_fault(function);
        body()
    }));
    IN_CALL.with(|depth| depth.set(depth.get() - 1));
    PANIC.with(|p| p.borrow_mut().take());
    outcome.unwrap_or(fallback)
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

// ---- pointer helpers ---------------------------------------------------------------------------

/// `count` (> 0) elements of `T` at a pointer: not NULL, and addressable.
fn check_array<T>(null: bool, count: usize, what: &str) -> Result<()> {
    if null {
        return Err(Error::Argument(format!(
            "{what} is NULL but {count} elements were announced"
        )));
    }
    if count > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Error::Argument(format!(
            "{count} elements for {what} cannot be addressed"
        )));
    }
    Ok(())
}

/// Read `count` elements at `ptr` (NULL is fine for zero elements).
///
/// # Safety
/// For `count > 0`, `ptr` must be NULL or point to `count` readable, initialised elements.
pub unsafe fn input_slice<'a, T>(ptr: *const T, count: usize, what: &str) -> Result<&'a [T]> {
    if count == 0 {
        return Ok(&[]);
    }
    check_array::<T>(ptr.is_null(), count, what)?;
    // SAFETY: non-NULL, `count` elements per the caller's contract, size checked above.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count) })
}

/// Write access to `count` elements at `ptr`.
///
/// # Safety
/// For `count > 0`, `ptr` must be NULL or point to `count` writable elements not aliased elsewhere.
pub unsafe fn output_slice<'a, T>(ptr: *mut T, count: usize, what: &str) -> Result<&'a mut [T]> {
    if count == 0 {
        return Ok(&mut []);
    }
    check_array::<T>(ptr.is_null(), count, what)?;
    // SAFETY: non-NULL, `count` writable elements per the caller's contract, size checked above.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, count) })
}

/// A NUL-terminated UTF-8 string argument.
///
/// # Safety
/// `ptr` must be NULL or point to a NUL-terminated string.
pub unsafe fn input_str<'a>(ptr: *const c_char, what: &str) -> Result<&'a str> {
    if ptr.is_null() {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL and NUL-terminated per the caller's contract.
    let bytes = unsafe { CStr::from_ptr(ptr) };
    bytes
        .to_str()
        .map_err(|_| Error::Argument(format!("{what} is not valid UTF-8")))
}

/// Write a value through an out-pointer.
///
/// # Safety
/// `ptr` must be NULL or point to writable memory for one `T`.
pub unsafe fn write_out<T>(ptr: *mut T, value: T, what: &str) -> Result<()> {
    if ptr.is_null() {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL and writable per the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// Exported functions refused whatever their arguments (declared by the version as a table:
/// `$instance` and `$status` are its C types, and `call` its boundary): refused in every state,
/// the interface and a Fatal instance told first.
macro_rules! not_provided {
    ($instance:ty, $status:ty; $(($function:expr, $why:expr) { $($name:ident($($arg:ident: $ty:ty),*);)* })*) => {$($(
        #[no_mangle]
        pub extern "C" fn $name(instance: $instance, $($arg: $ty),*) -> $status {
            $(let _ = $arg;)*
            call(instance, stringify!($name), |i| i.unsupported($function, $why))
        }
    )*)*};
}
pub(crate) use not_provided;

// ---- bodies the C shells of both versions share ------------------------------------------------

/// How a version names the array arguments of its getters and setters (in NULL messages).
pub type ArrayNames = [&'static str; 2];

/// Shared body of the typed getters: every value is computed before any is written (a refused
/// call writes nothing), and `n_values` must be the number of values the references hold
/// (arrays count their elements; FMI 2.0 passes `n_refs`).
///
/// # Safety
/// `refs` points to `n_refs` elements, `values` to `n_values` (the FMI contract).
pub unsafe fn get_values<T: Copy>(
    refs: *const u32,
    n_refs: usize,
    values: *mut T,
    n_values: usize,
    [refs_name, values_name]: ArrayNames,
    get: impl FnOnce(&[u32]) -> Result<Vec<T>>,
) -> Result<()> {
    // SAFETY: forwarded contract of this function.
    let refs = unsafe { input_slice(refs, n_refs, refs_name)? };
    // SAFETY: forwarded contract of this function.
    let out = unsafe { output_slice(values, n_values, values_name)? };
    let got = get(refs)?;
    if got.len() != n_values {
        return Err(Error::Argument(format!(
            "nValues = {n_values}, but these value references hold {} values",
            got.len()
        )));
    }
    out.copy_from_slice(&got);
    Ok(())
}

/// The references and values of a typed setter (the version layer checks the counts).
///
/// # Safety
/// `refs` points to `n_refs` elements, `values` to `n_values` (the FMI contract).
pub unsafe fn set_values<'a, T>(
    refs: *const u32,
    n_refs: usize,
    values: *const T,
    n_values: usize,
    [refs_name, values_name]: ArrayNames,
) -> Result<(&'a [u32], &'a [T])> {
    // SAFETY: forwarded contract of this function.
    let refs = unsafe { input_slice(refs, n_refs, refs_name)? };
    // SAFETY: forwarded contract of this function.
    let values = unsafe { input_slice(values, n_values, values_name)? };
    Ok((refs, values))
}

/// Shared body of the Model Exchange getters of n values (states, derivatives, event
/// indicators, nominals): the caller's array is checked first and written only when `get`
/// succeeded.
///
/// # Safety
/// `out` points to `count` writable values (the FMI contract of the calling function).
pub unsafe fn get_vector(
    out: *mut f64,
    count: usize,
    what: &str,
    get: impl FnOnce(usize) -> Result<Vec<f64>>,
) -> Result<()> {
    // SAFETY: forwarded contract of this function.
    let out = unsafe { output_slice(out, count, what)? };
    let values = get(count)?;
    out.copy_from_slice(&values);
    Ok(())
}

/// The log categories of fmiXSetDebugLogging.
///
/// # Safety
/// `categories` points to `count` NULL or NUL-terminated strings (the FMI contract).
pub unsafe fn categories<'a>(
    categories: *const *const c_char,
    count: usize,
) -> Result<Vec<&'a str>> {
    // SAFETY: forwarded contract of this function.
    let pointers = unsafe { input_slice(categories, count, "categories")? };
    pointers
        .iter()
        // SAFETY: each entry is NULL or a NUL-terminated string (forwarded contract).
        .map(|&p| unsafe { input_str(p, "a category") })
        .collect()
}

// FMU-state handles are ids of the instance's own list, carried in the master's pointer-sized
// variables and never dereferenced.

/// fmiXGetFMUstate: the master's variable holds a handle to overwrite (or NULL), and receives
/// the handle. `what`: the argument's name.
///
/// # Safety
/// `state` is NULL or points to the master's FMU-state variable (the FMI contract).
pub unsafe fn get_fmu_state(
    state: *mut *mut c_void,
    what: &str,
    get: impl FnOnce(u64) -> Result<u64>,
) -> Result<()> {
    if state.is_null() {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL; the master's variable (forwarded contract).
    let existing = unsafe { state.read() } as u64;
    let handle = get(existing)?;
    // SAFETY: as above.
    unsafe { write_out(state, handle as usize as *mut c_void, what) }
}

/// fmiXFreeFMUstate: a NULL state is ignored; the master's variable is set to NULL.
///
/// # Safety
/// `state` is NULL or points to the master's FMU-state variable (the FMI contract).
pub unsafe fn free_fmu_state(
    state: *mut *mut c_void,
    what: &str,
    free: impl FnOnce(u64) -> Result<()>,
) -> Result<()> {
    if state.is_null() {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL; the master's variable (forwarded contract).
    let handle = unsafe { state.read() };
    if handle.is_null() {
        return Ok(()); // freeing a NULL state is ignored
    }
    free(handle as u64)?;
    // SAFETY: as above.
    unsafe { write_out(state, std::ptr::null_mut(), what) }
}

/// fmiXSerializeFMUstate: `blob` into the caller's `size` bytes; `size_function` names the
/// function that tells the size.
///
/// # Safety
/// `out` points to `size` writable bytes (the FMI contract).
pub unsafe fn serialize_fmu_state(
    blob: Vec<u8>,
    out: *mut u8,
    size: usize,
    size_function: &str,
) -> Result<()> {
    if size < blob.len() {
        return Err(Error::Argument(format!(
            "size {size} is smaller than the serialized state ({} bytes, see {size_function})",
            blob.len()
        )));
    }
    // SAFETY: `size` ≥ blob.len() writable bytes (forwarded contract).
    let out = unsafe { output_slice(out, blob.len(), "serializedState")? };
    out.copy_from_slice(&blob);
    Ok(())
}

/// fmiXDeSerializeFMUstate: the blob's `size` bytes in, the handle out (the master's variable
/// may hold one to overwrite).
///
/// # Safety
/// `bytes` points to `size` readable bytes, `state` is NULL or points to the master's
/// FMU-state variable (the FMI contract).
pub unsafe fn deserialize_fmu_state(
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
    what: &str,
    deserialize: impl FnOnce(&[u8], u64) -> Result<u64>,
) -> Result<()> {
    if state.is_null() {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    // SAFETY: forwarded contract of this function.
    let blob = unsafe { input_slice(bytes, size, "serializedState")? };
    // SAFETY: non-NULL; the master's variable (forwarded contract).
    let existing = unsafe { state.read() } as u64;
    let handle = deserialize(blob, existing)?;
    // SAFETY: as above.
    unsafe { write_out(state, handle as usize as *mut c_void, what) }
}

pub fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).expect("NUL bytes were replaced")
}
