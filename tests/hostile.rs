//! A hostile or buggy importer (issue "Trust the boundary"): calls back into the FMU from its
//! logger, calls one instance from two threads at once, reuses freed handles, asks for steps that
//! would take hours or blow up, and chops time where f64 cannot. Every case was reproduced on the
//! FMUs before the registry-and-lock boundary; each must now be refused with fmi2Error and a
//! message (or, for a free during a call, deferred), and never touch freed memory (the same
//! scenarios run under valgrind in tests/c/memcheck_driver.c).
//!
//! SAFETY (every `unsafe` block below): exported functions called with pointers to live locals of
//! at least the announced lengths; the logger environments outlive the instances that use them.

mod common;

use common::*;
use gearpair::ffi::fmi2::*;
use std::ffi::{c_void, CStr, CString};
use std::ptr::null_mut;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};
use std::sync::{Arc, Barrier, Mutex};

// ---- a logger that acts ----------------------------------------------------------------------

/// What the acting logger does when it sees a logCalls trace of `trigger`.
#[derive(Clone, Copy, PartialEq)]
enum Action {
    /// fmi2FreeInstance of the instance being called.
    Free,
    /// fmi2DoStep on the instance being called (a re-entrant call).
    Step,
    /// Wait at the barrier twice (the other thread calls in between).
    Wait,
}

struct Env {
    component: AtomicUsize,
    trigger: &'static str,
    action: Action,
    done: AtomicBool,
    /// The status of the re-entrant call.
    inner_status: AtomicI32,
    barrier: Option<Arc<Barrier>>,
    messages: Mutex<Vec<(i32, String)>>,
}

impl Env {
    fn new(trigger: &'static str, action: Action, barrier: Option<Arc<Barrier>>) -> Box<Env> {
        Box::new(Env {
            component: AtomicUsize::new(0),
            trigger,
            action,
            done: AtomicBool::new(false),
            inner_status: AtomicI32::new(-1),
            barrier,
            messages: Mutex::new(Vec::new()),
        })
    }

    fn messages(&self) -> Vec<(i32, String)> {
        self.messages.lock().unwrap().clone()
    }
}

extern "C" fn acting_logger(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    _format: fmi2String,
    message: fmi2String,
) {
    // SAFETY: env is the &Env given to fmi2Instantiate; the strings are NUL-terminated.
    let (env, category, message) = unsafe {
        (
            &*(env as *const Env),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    env.messages.lock().unwrap().push((status, message.clone()));
    if category != "logCalls" || message != env.trigger || env.done.swap(true, Ordering::SeqCst) {
        return;
    }
    let c = env.component.load(Ordering::SeqCst) as fmi2Component;
    match env.action {
        Action::Free => fmi2FreeInstance(c),
        Action::Step => {
            let status = fmi2DoStep(c, 0.0, 1.0, 1);
            env.inner_status.store(status, Ordering::SeqCst);
        }
        Action::Wait => {
            let barrier = env.barrier.as_ref().expect("a barrier");
            barrier.wait(); // the other thread may call now
            barrier.wait(); // it has called
        }
    }
}

fn logger() -> fmi2CallbackLogger {
    // SAFETY (x86_64 System V and AArch64 Linux): a variadic call passes the first six
    // integer/pointer arguments exactly as a fixed-argument call does (see tests/common).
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
        >(acting_logger)
    }
}

/// A Co-Simulation GearPair instance logging to `env`, with every call traced, initialized.
fn traced(env: &Env) -> (fmi2Component, Box<fmi2CallbackFunctions>) {
    let callbacks = Box::new(fmi2CallbackFunctions {
        logger: Some(logger()),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: env as *const Env as *mut c_void,
    });
    let guid = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            c"hostile".as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &*callbacks,
            0,
            1, // loggingOn: every call traced in logCalls
        )
    };
    assert!(!c.is_null());
    env.component.store(c as usize, Ordering::SeqCst);
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    (c, callbacks)
}

// ---- re-entry from the logger ------------------------------------------------------------------

/// The logger frees the instance while the logCalls trace of fmi2DoStep is being sent: before,
/// the step then ran on freed memory. Now the free is deferred: the step completes on the live
/// instance, the handle is gone at once, and the instance is dropped when the step returns.
#[test]
fn a_free_from_inside_the_logger_is_deferred_until_the_call_returns() {
    let env = Env::new("fmi2DoStep", Action::Free, None);
    let (c, _callbacks) = traced(&env);
    let status = fmi2DoStep(c, 0.0, 6.0, 1);
    assert_eq!(
        status, 0,
        "the running step completes on the still-live instance"
    );
    // (That the instance is dropped, not leaked, is checked by valgrind on
    // tests/c/memcheck_driver.c: a count of live instances here would race with the other tests.)
    // Freed: the handle is refused from now on, and a second free is harmless.
    assert_eq!(fmi2DoStep(c, 6.0, 1.0, 1), 3);
    fmi2FreeInstance(c);
    // Nothing was logged after the free (the master's environment may be gone).
    let messages = env.messages();
    let free_at = messages
        .iter()
        .position(|(_, m)| m == "fmi2DoStep")
        .unwrap();
    assert_eq!(
        messages.len(),
        free_at + 1,
        "logged after the free: {messages:?}"
    );
}

/// The logger calls fmi2DoStep on the instance while fmi2DoStep is running: the inner call is
/// refused (it would run inside the outer one), the outer completes.
#[test]
fn a_call_from_inside_the_logger_is_refused_and_the_outer_call_completes() {
    let env = Env::new("fmi2DoStep", Action::Step, None);
    let (c, _callbacks) = traced(&env);
    assert_eq!(fmi2DoStep(c, 0.0, 6.0, 1), 0);
    assert_eq!(
        env.inner_status.load(Ordering::SeqCst),
        3,
        "the re-entrant step"
    );
    let mut t = 0.0;
    assert_eq!(
        unsafe { fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut t) },
        0
    );
    assert_eq!(t, 6.0, "only the outer step was taken");
    fmi2FreeInstance(c);
}

/// The same for the logCalls trace of other functions: a free from the logger is deferred until
/// the running call returns (which completes on the live instance), a re-entrant fmi2DoStep is
/// refused, whatever the call; afterwards the freed handle is refused.
#[test]
fn re_entry_from_the_trace_of_any_call_is_deferred_or_refused() {
    type Call = fn(fmi2Component) -> fmi2Status;
    let calls: [(&'static str, Call); 6] = [
        ("fmi2SetReal", |c| unsafe { fmi2SetReal(c, &XI, 1, &0.07) }),
        ("fmi2GetReal", |c| {
            let mut value = f64::NAN;
            unsafe { fmi2GetReal(c, &X, 1, &mut value) }
        }),
        ("fmi2GetFMUstate", |c| {
            let mut state = null_mut();
            let status = unsafe { fmi2GetFMUstate(c, &mut state) };
            if status == 0 {
                unsafe { fmi2FreeFMUstate(c, &mut state) };
            }
            status
        }),
        ("fmi2SetDebugLogging", |c| unsafe {
            fmi2SetDebugLogging(c, 1, 0, std::ptr::null())
        }),
        ("fmi2Terminate", |c| fmi2Terminate(c)),
        ("fmi2Reset", |c| fmi2Reset(c)),
    ];
    for (name, call) in calls {
        let env = Env::new(name, Action::Free, None);
        let (c, _callbacks) = traced(&env);
        assert_eq!(call(c), 0, "{name} completes on the still-live instance");
        assert!(env.done.load(Ordering::SeqCst), "{name}: the logger acted");
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), 3, "{name}: freed, refused");
        fmi2FreeInstance(c);

        let env = Env::new(name, Action::Step, None);
        let (c, _callbacks) = traced(&env);
        assert_eq!(call(c), 0, "{name} with a re-entrant step");
        assert_eq!(
            env.inner_status.load(Ordering::SeqCst),
            3,
            "{name}: the inner step"
        );
        fmi2FreeInstance(c);
    }
}

// ---- two threads on one instance ---------------------------------------------------------------

/// Thread A is inside fmi2DoStep (held in its logCalls trace) when thread B calls fmi2DoStep and
/// fmi2FreeInstance on the same instance: B's step is refused with a message, B's free is
/// deferred, A's step completes. Before, such races ended in "double free" aborts or hangs.
#[test]
fn a_call_from_a_second_thread_while_one_runs_is_refused() {
    let barrier = Arc::new(Barrier::new(2));
    let env: &'static Env = Box::leak(Env::new("fmi2DoStep", Action::Wait, Some(barrier.clone())));
    let (c, callbacks) = traced(env);
    let handle = c as usize;
    let a = std::thread::spawn(move || fmi2DoStep(handle as fmi2Component, 0.0, 6.0, 1));
    barrier.wait(); // A is inside its call
    let refused = fmi2DoStep(c, 0.0, 6.0, 1);
    let busy_message = env
        .messages()
        .iter()
        .any(|(s, m)| *s == 3 && m.starts_with("fmi2DoStep: another call on this instance"));
    fmi2FreeInstance(c); // deferred: A still runs
    barrier.wait(); // let A finish
    assert_eq!(a.join().unwrap(), 0, "A's step completes");
    assert_eq!(refused, 3, "B's concurrent step is refused");
    assert!(busy_message, "{:?}", env.messages());
    assert_eq!(fmi2DoStep(c, 6.0, 1.0, 1), 3, "freed now");
    drop(callbacks);
}

/// Many threads hammering one instance with steps, reads and saves: every call returns fmi2OK
/// or a refusal, never a crash, and the results of the accepted steps are those of a serial run.
#[test]
fn hammering_one_instance_from_threads_refuses_but_never_corrupts() {
    let fmu = Fmu::stepping(&[]);
    let handle = fmu.c as usize;
    let refused = Arc::new(AtomicUsize::new(0));
    let threads: Vec<_> = (0..4)
        .map(|i| {
            let refused = refused.clone();
            std::thread::spawn(move || {
                let c = handle as fmi2Component;
                for _ in 0..2000 {
                    let mut x = 0.0;
                    let status = match i {
                        // SAFETY (all three): one valid value reference and value; the
                        // handle is live until the threads are joined.
                        0 => unsafe { fmi2GetReal(c, &X, 1, &mut x) },
                        1 => {
                            let mut state = null_mut();
                            let s = unsafe { fmi2GetFMUstate(c, &mut state) };
                            if s == 0 {
                                unsafe { fmi2FreeFMUstate(c, &mut state) }
                            } else {
                                s
                            }
                        }
                        2 => unsafe { fmi2SetReal(c, &XI, 1, &0.05) },
                        _ => fmi2Reset(c),
                    };
                    assert!(status == 0 || status == 3, "status {status}");
                    if status == 3 {
                        refused.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
    // The instance is intact: initialize and step as any fresh one.
    assert_eq!(fmi2Reset(fmu.c), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    assert_eq!(fmu.step(0.0, 10.0 * PERIOD), 0);
    let serial = Fmu::stepping(&[]);
    assert_eq!(serial.step(0.0, 10.0 * PERIOD), 0);
    assert_eq!(fmu.bits(), serial.bits());
    let logged_busy = fmu
        .log
        .lock()
        .unwrap()
        .iter()
        .filter(|(_, _, m)| m.contains("another call on this instance"))
        .count();
    assert_eq!(
        logged_busy,
        refused.load(Ordering::Relaxed),
        "every refusal is logged"
    );
}

// ---- handles that cannot be confused ---------------------------------------------------------

/// A freed FMU state whose handle value comes back for a new state was accepted again (the
/// handle was the heap address): now handles are never reused, so the stale one is refused.
#[test]
fn a_freed_state_handle_is_refused_forever() {
    let fmu = Fmu::stepping(&[]);
    let mut handles = Vec::new();
    for _ in 0..100 {
        let mut state = null_mut();
        assert_eq!(unsafe { fmi2GetFMUstate(fmu.c, &mut state) }, 0);
        let stale = state;
        assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut state) }, 0);
        let mut fresh = null_mut();
        assert_eq!(unsafe { fmi2GetFMUstate(fmu.c, &mut fresh) }, 0);
        assert_ne!(fresh, stale, "a freed handle came back");
        assert_eq!(fmi2SetFMUstate(fmu.c, stale), 3);
        assert!(fmu
            .last_error()
            .contains("not created by this instance, or was already freed"));
        let mut again = stale;
        assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut again) }, 3);
        handles.push(fresh);
    }
    // The live ones still work.
    for handle in handles {
        assert_eq!(fmi2SetFMUstate(fmu.c, handle), 0);
    }
}

/// fmi2FreeInstance of a freed instance whose address was reused by a new one freed the live
/// one: now instance handles are ids that are never reused.
#[test]
fn freeing_a_freed_instance_again_leaves_the_others_alone() {
    let first = Fmu::new();
    let stale = first.c;
    fmi2FreeInstance(stale);
    let second = Fmu::stepping(&[]);
    assert_ne!(second.c, stale, "a freed handle came back");
    fmi2FreeInstance(stale); // the importer's bug: a second free
    assert_eq!(second.step(0.0, 1.0), 0, "the live instance is untouched");
    assert_eq!(fmi2DoStep(stale, 0.0, 1.0, 1), 3);
    std::mem::forget(first); // already freed above
}

// ---- every accepted call finishes, with finite outputs ---------------------------------------

fn refused_with(fmu: &Fmu, status: fmi2Status, words: &str) {
    assert_eq!(status, 3);
    let message = fmu.last_error();
    assert!(message.contains(words), "{message}");
}

/// omega = 1e6 with stepsPerPeriod = 100000 and a step of 2π needed 10^11 sub-steps (about 1.5 h)
/// and was accepted; a step of 1e9 at the defaults (3.2e10 sub-steps, about 30 min) too. Now one
/// call integrates at most 2e7 sub-steps (a few seconds at most) and says how long a step may be.
#[test]
fn steps_that_would_take_minutes_are_refused_with_the_allowed_length() {
    let fmu = Fmu::new();
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmu.set_real(OMEGA, 1e6), 0);
    assert_eq!(
        unsafe { fmi2SetInteger(fmu.c, &STEPS_PER_PERIOD, 1, &100_000) },
        0
    );
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    refused_with(&fmu, fmu.step(0.0, PERIOD), "at most 20000000");
    assert!(fmu.last_error().contains("take steps of at most"));
    assert_eq!(fmu.step(0.0, 1e-3), 0, "a shorter step is fine");
    let defaults = Fmu::stepping(&[]);
    refused_with(&defaults, defaults.step(0.0, 1e9), "sub-steps");
    assert_eq!(defaults.step(0.0, 1e4), 0, "3.2e5 sub-steps: accepted");
}

/// GearPairTorsional with stepSize = 1e-12 and a step of 0.1 s asked for 10^11 sub-steps
/// (about 5 h) and was accepted; now it is refused with the longest step allowed, and a step of
/// that length is taken.
#[test]
fn a_torsional_step_of_hours_is_refused_with_the_allowed_length() {
    use gearpair::models::torsional::table::{vr, STEP_SIZE};
    let torsional = &gearpair::served::fmi2_guids()[1];
    let fmu = Fmu::instantiate_with(torsional, fmi2CoSimulation);
    assert!(!fmu.c.is_null());
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmu.set_real(vr(STEP_SIZE), 1e-12), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    // Its RK4 evaluations cost about 4 of GearPair's (five sin_cos per step).
    use gearpair::core::model::Declaration;
    use gearpair::models::torsional::GearPairTorsional;
    let bound = gearpair::instance::MAX_WORK_PER_CALL / GearPairTorsional::RK4_COST;
    refused_with(&fmu, fmu.step(0.0, 0.1), &format!("at most {bound}"));
    assert!(fmu.last_error().contains("take steps of at most"));
    assert_eq!(fmu.step(0.0, 1e-6), 0, "10^6 sub-steps: accepted");
}

/// With no damping and the stiffness pumped at twice the natural frequency (parametric
/// resonance), x grows like e^(0.25 t) and overflows within 1000 periods: the step that gets
/// there is refused and undone, and the instance goes on from where it was.
#[test]
fn a_step_whose_results_overflow_is_undone() {
    let fmu = Fmu::stepping(&[(XI, 0.0), (2, 0.999), (OMEGA, 2.0), (X, 1.0)]);
    let before = fmu.all_values();
    let long = 1000.0 * std::f64::consts::PI;
    refused_with(&fmu, fmu.step(0.0, long), "undone");
    assert_eq!(fmu.all_values(), before, "the refused step changed nothing");
    assert_eq!(
        fmu.step(0.0, 10.0 * std::f64::consts::PI),
        0,
        "still usable"
    );
    assert!(fmu.real(X).is_finite());
}

/// Values for which the fixed-step scheme is unstable are refused when initialization ends, with
/// the stability limit and a value that works: stepsPerPeriod = 1, omega = 2e-5 (a period of
/// 3e5), xi = 1e6.
#[test]
fn unstable_sub_steps_are_refused_at_the_end_of_initialization() {
    type Case<'a> = (&'a [(u32, f64)], i32, &'a str);
    let cases: [Case; 3] = [
        (&[], 1, "use stepsPerPeriod >= 3"),
        (
            &[(OMEGA, 2e-5)],
            200,
            "no stepsPerPeriod up to 100000 is stable",
        ),
        (
            &[(XI, 1e6)],
            200,
            "no stepsPerPeriod up to 100000 is stable",
        ),
    ];
    for (reals, steps, words) in cases {
        let fmu = Fmu::new();
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        for &(vr, value) in reals {
            assert_eq!(fmu.set_real(vr, value), 0);
        }
        assert_eq!(
            unsafe { fmi2SetInteger(fmu.c, &STEPS_PER_PERIOD, 1, &steps) },
            0
        );
        refused_with(&fmu, fmi2ExitInitializationMode(fmu.c), words);
        assert!(fmu.last_error().contains("RK4 is stable up to h ="));
    }
    // A tunable change in step mode that would make it unstable is refused too.
    let fmu = Fmu::stepping(&[]);
    refused_with(&fmu, fmu.set_real(XI, 1e3), "unstable");
    assert_eq!(fmu.real(XI), 0.05);
}

// ---- time -------------------------------------------------------------------------------------

/// At t = 1e9 a communication point 0.5 off was accepted (the tolerance was 1e-9 relative, i.e.
/// 1.0): now it is at most a thousandth of a sub-step (or the time's own resolution).
#[test]
fn a_communication_point_half_a_unit_off_is_refused_far_from_zero() {
    let fmu = Fmu::new();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e9, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    refused_with(
        &fmu,
        fmu.step(1e9 + 0.5, 1.0),
        "does not match the instance time",
    );
    assert_eq!(fmu.step(1e9, 1.0), 0);
    assert_eq!(
        fmu.step(1e9 + 1.0 + 1e-7, 1.0),
        0,
        "rounding of the master's clock is fine"
    );
}

/// With start time 1e300 a step returned fmi2OK and time never moved: refused now.
#[test]
fn a_start_time_where_steps_cannot_move_time_is_refused() {
    let fmu = Fmu::new();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e300, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    refused_with(
        &fmu,
        fmi2ExitInitializationMode(fmu.c),
        "cannot resolve the sub-step",
    );
}

/// The stop time could be exceeded by up to 1e-7 relative (at stopTime 100: 1e-5, a third of a
/// sub-step); now by at most a thousandth of a sub-step.
#[test]
fn the_stop_time_is_kept_to_a_fraction_of_a_sub_step() {
    let fmu = Fmu::new();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, 100.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    refused_with(
        &fmu,
        fmu.step(0.0, 100.0 * (1.0 + 1e-7)),
        "after stopTime 100",
    );
    assert_eq!(fmu.step(0.0, 100.0 * (1.0 + 1e-12)), 0, "rounding is fine");
}

// ---- smaller items ----------------------------------------------------------------------------

/// A refused fmi2GetReal with one bad reference wrote the values before it: now nothing.
#[test]
fn a_refused_get_writes_nothing() {
    let fmu = Fmu::stepping(&[]);
    let refs = [XI, X, 999, V];
    let mut values = [-7.0; 4];
    assert_eq!(
        unsafe { fmi2GetReal(fmu.c, refs.as_ptr(), 4, values.as_mut_ptr()) },
        3
    );
    assert_eq!(values, [-7.0; 4]);
    let int_refs = [8u32, 999];
    let mut ints = [-7; 2];
    assert_eq!(
        unsafe { fmi2GetInteger(fmu.c, int_refs.as_ptr(), 2, ints.as_mut_ptr()) },
        3
    );
    assert_eq!(ints, [-7; 2]);
}

/// The standard categories are declared (logEvents, logStatus*, logAll) or accepted without
/// effect (logNonlinearSystems and the others these models never log to).
#[test]
fn standard_log_categories_are_declared_or_accepted() {
    let fmu = Fmu::new();
    for category in [
        c"logAll",
        c"logEvents",
        c"logStatusWarning",
        c"logStatusDiscard",
        c"logStatusError",
        c"logStatusFatal",
        c"logStatusPending",
        c"logSingularLinearSystems",
        c"logNonlinearSystems",
        c"logDynamicStateSelection",
        c"logCalls",
    ] {
        let status = unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, &category.as_ptr()) };
        assert_eq!(status, 0, "{category:?}");
    }
    let unknown = c"logEverything";
    assert_eq!(
        unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, &unknown.as_ptr()) },
        3
    );
    let xml = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/modelDescription/GearPair.xml"
    ))
    .unwrap();
    for declared in [
        "logEvents",
        "logStatusWarning",
        "logStatusDiscard",
        "logStatusError",
        "logStatusFatal",
        "logAll",
    ] {
        assert!(
            xml.contains(&format!("<Category name=\"{declared}\"")),
            "{declared}"
        );
    }
}
