//! The C ABI: the only module with `unsafe` code. Everything an entry point needs besides its
//! own conversions lives here:
//!
//! * handles: an instance handle is an id in a registry, never a heap address, so a freed handle
//!   is recognised forever and a second free of a freed handle cannot free a live instance;
//! * one call at a time per instance: a call that finds its instance busy (another thread, or a
//!   logger callback calling back into the FMU) is refused, never run concurrently; a free while
//!   a call runs is deferred until that call returns;
//! * one panic boundary (`with_instance`): failures are logged as "<function>: <message>",
//!   panics become fmiFatal and are reported through the logger only;
//! * pointer helpers that turn NULL into an error instead of undefined behaviour.

pub mod fmi2;
pub mod fmi3;

use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log, Logger};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, Once, RwLock, TryLockError};

/// Instance handles of both FMI versions come from one counter; a handle is `id << 4`, never 0.
static NEXT_ID: AtomicUsize = AtomicUsize::new(1);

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
    fn send(&self, status: Status, category: &str, message: &str);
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
        IN_LOGGER.with(|depth| depth.set(depth.get() + 1));
        self.sink.send(status, category, message);
        IN_LOGGER.with(|depth| depth.set(depth.get() - 1));
    }
}

/// A safe logger for the instance, and the flag that silences it when the instance is freed.
pub fn make_logger<S: Sink + 'static>(sink: S) -> (Logger, Arc<AtomicBool>) {
    let freed = Arc::new(AtomicBool::new(false));
    let guarded = Guarded {
        sink,
        freed: freed.clone(),
    };
    let logger: Logger = Arc::new(move |status, category: &str, message: &str| {
        guarded.log(status, category, message)
    });
    (logger, freed)
}

/// What the boundary needs of an instance of either FMI version.
pub trait Handled {
    fn log(&self) -> &Log;
    fn mark_fatal(&mut self);
}

struct Entry<T: ?Sized> {
    instance: Mutex<Box<T>>,
    /// The instance's logger, usable while the instance is busy (to say so).
    logger: Option<Logger>,
    freed: Arc<AtomicBool>,
}

/// The live instances of one FMI version, by handle.
pub struct Registry<T: ?Sized> {
    entries: RwLock<HashMap<usize, Arc<Entry<T>>>>,
}

impl<T: ?Sized + Handled> Registry<T> {
    pub fn new() -> Registry<T> {
        Registry {
            entries: RwLock::new(HashMap::new()),
        }
    }

    pub fn insert(&self, instance: Box<T>, freed: Arc<AtomicBool>) -> usize {
        let handle = NEXT_ID.fetch_add(1, Ordering::Relaxed) << 4;
        let logger = instance.log().logger().cloned();
        let entry = Arc::new(Entry {
            instance: Mutex::new(instance),
            logger,
            freed,
        });
        self.entries
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(handle, entry);
        handle
    }

    fn get(&self, handle: usize) -> Option<Arc<Entry<T>>> {
        self.entries
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(&handle)
            .cloned()
    }

    /// Forget a handle. The instance is dropped when the last running call on it returns (at
    /// once if none runs); its logger is silenced now.
    pub fn free(&self, handle: usize, function: &'static str) {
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

impl<T: ?Sized + Handled> Default for Registry<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// The panic boundary of every function that takes an instance: unknown, freed and busy handles
/// are refused; failures are logged as "<function>: <message>"; a panic makes the instance Fatal.
pub fn with_instance<T: ?Sized + Handled, R>(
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

/// Read `count` elements at `ptr` (NULL is fine for zero elements).
///
/// # Safety
/// For `count > 0`, `ptr` must be NULL or point to `count` readable, initialised elements.
pub unsafe fn input_slice<'a, T>(ptr: *const T, count: usize, what: &str) -> Result<&'a [T]> {
    if count == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Error::Argument(format!(
            "{what} is NULL but {count} elements were announced"
        )));
    }
    if count > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Error::Argument(format!(
            "{count} elements for {what} cannot be addressed"
        )));
    }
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
    if ptr.is_null() {
        return Err(Error::Argument(format!(
            "{what} is NULL but {count} elements were announced"
        )));
    }
    if count > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Error::Argument(format!(
            "{count} elements for {what} cannot be addressed"
        )));
    }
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

/// Copy computed values into the caller's array only when all of them were computed: a refused
/// call writes nothing.
pub fn deliver<T: Copy>(out: &mut [T], values: &[T]) {
    out.copy_from_slice(values);
}

/// Shared body of the Model Exchange getters of n values (states, derivatives, event
/// indicators, nominals) of both FMI versions: the caller's array is checked first and written
/// only when `get` succeeded.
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
    deliver(out, &values);
    Ok(())
}

pub fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).expect("NUL bytes were replaced")
}
