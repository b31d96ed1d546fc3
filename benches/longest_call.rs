//! The longest call each model accepts, on this machine: for each case, a step far too long is
//! refused with the longest step that fits ("take steps of at most …"); that step is then made
//! and timed (this thread's CPU time, median of 3). A step that runs out of its work budget
//! inside is undone and names a shorter step: its time counts too, since the caller waited for
//! it. This is the bound of the misuse table in docs/FMU.md. Run with
//! `cargo bench --bench longest_call`.
//!
//! SAFETY (every `unsafe` block): exported FMI functions called on a live instance with buffers
//! of the announced lengths.

use gearpair::ffi::fmi2::*;
use gearpair::ffi::fmi3::*;
use gearpair::served::{ensemble_tokens, fmi2_guids, ENSEMBLES, MODELS};
use std::cell::RefCell;
use std::ffi::{c_void, CStr, CString};

const REPEATS: usize = 3;

thread_local! {
    static LAST_MESSAGE: RefCell<String> = const { RefCell::new(String::new()) };
}

fn remember(message: *const std::ffi::c_char) {
    // SAFETY: the library passes a NUL-terminated message.
    let text = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    LAST_MESSAGE.with(|m| *m.borrow_mut() = text);
}

extern "C" fn fmi2_log(
    _: fmi2ComponentEnvironment,
    _: fmi2String,
    _: fmi2Status,
    _: fmi2String,
    _: fmi2String,
    message: fmi2String,
) {
    remember(message);
}

unsafe extern "C" fn fmi3_log(_: *mut c_void, _: fmi3Status, _: fmi3String, message: fmi3String) {
    remember(message);
}

/// The step the last refusal named.
fn advised_step() -> Option<f64> {
    LAST_MESSAGE.with(|m| {
        let text = m.borrow();
        let rest = &text[text.find("take steps of at most ")? + 22..];
        let number: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || "+-.eE".contains(*c))
            .collect();
        number.trim_end_matches('.').parse().ok()
    })
}

/// After a refusal: the step it names, or (a refusal for another reason: the time's resolution
/// at a far end) a step 100 times shorter.
fn next_step(refused: f64) -> f64 {
    advised_step().unwrap_or(refused / 100.0)
}

/// (seconds of CPU, the step, status) of the longest call among: a step far too long, then each
/// step the refusals name, until one is accepted.
fn longest_step(mut do_step: impl FnMut(f64) -> i32) -> (f64, f64, i32) {
    let mut longest = (0.0, 0.0, 0);
    let mut step = 1e12;
    for _ in 0..16 {
        let start = cpu_ns();
        let status = do_step(step);
        let seconds = (cpu_ns() - start) * 1e-9;
        if seconds >= longest.0 {
            longest = (seconds, step, status);
        }
        if status == 0 {
            break;
        }
        step = next_step(step);
    }
    longest
}

fn cpu_ns() -> f64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").expect("Linux schedstat");
    text.split_whitespace()
        .next()
        .unwrap_or_default()
        .parse()
        .expect("nanoseconds")
}

/// A case: a model, its values (set in initialization mode), and a warm-up before the call.
struct Case {
    title: &'static str,
    model: &'static str,
    values: &'static [(&'static str, f64)],
    warm_up: (u32, f64),
}

const CASES: &[Case] = &[
    Case {
        title: "GearPair, light load (chaos), 200 sub-steps per period",
        model: "GearPair",
        values: &[("xi", 0.05), ("Fh", 0.3)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "GearPair, heavy rattle, 8 sub-steps per period (contacts in most sub-steps)",
        model: "GearPair",
        values: &[("xi", 0.05), ("Fh", 0.3), ("stepsPerPeriod", 8.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "GearPairTorsional, T1 = 10 N.m spinning up",
        model: "GearPairTorsional",
        values: &[("T1", 10.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "GearPairTorsional, T1 = 10 N.m spun up (0.1 s steps until refused)",
        model: "GearPairTorsional",
        values: &[("T1", 10.0)],
        warm_up: (200, 0.1),
    },
    Case {
        title: "Motor",
        model: "Motor",
        values: &[("speed", 100.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "Shaft",
        model: "Shaft",
        values: &[("speedA", 10.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "Load, driveTorque 40 N.m",
        model: "Load",
        values: &[("driveTorque", 40.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "Clutch, slipping (T1 80 N.m, normalForce 1000 N)",
        model: "Clutch",
        values: &[("T1", 80.0), ("normalForce", 1000.0)],
        warm_up: (0, 0.0),
    },
    Case {
        title: "Clutch, stick-slip (T1 20 N.m, T2 19 N.m, normalForce 50 N)",
        model: "Clutch",
        values: &[("T1", 20.0), ("T2", 19.0), ("normalForce", 50.0)],
        warm_up: (0, 0.0),
    },
];

fn reference(model: usize, name: &str) -> u32 {
    let variables = MODELS[model].info.variables;
    variables
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

/// (seconds of CPU, the step, status) of the longest accepted call of a case.
fn fmi2_longest(case: &Case) -> (f64, f64, i32) {
    let model = MODELS
        .iter()
        .position(|m| m.info.identifier == case.model)
        .expect("a model");
    // SAFETY (x86_64 System V, AArch64 Linux): a variadic call passes its first six arguments
    // as a fixed-argument call does; the library calls the logger with "%s" and one string.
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
        >(fmi2_log)
    };
    let callbacks = fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let guid = CString::new(fmi2_guids()[model].clone()).expect("no NUL");
    // SAFETY: valid strings and callbacks that outlive the instance.
    let c = unsafe {
        fmi2Instantiate(
            c"bench".as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    for &(name, value) in case.values {
        let vr = reference(model, name);
        let integer = MODELS[model].info.variables.iter().any(|v| {
            v.name == name && v.start.var_type() == gearpair::core::variables::VarType::Integer
        });
        // SAFETY: one reference, one value.
        let status = unsafe {
            if integer {
                fmi2SetInteger(c, &vr, 1, &(value as i32))
            } else {
                fmi2SetReal(c, &vr, 1, &value)
            }
        };
        assert_eq!(status, 0, "{name}");
    }
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    let mut time = 0.0;
    // The warm-up ends early where the model refuses to go on (GearPairTorsional: the step no
    // longer resolves the mesh period at the speed reached).
    for _ in 0..case.warm_up.0 {
        if fmi2DoStep(c, time, case.warm_up.1, 1) != 0 {
            break;
        }
        time += case.warm_up.1;
    }
    let longest = longest_step(|step| fmi2DoStep(c, time, step, 1));
    fmi2FreeInstance(c);
    longest
}

/// The same for GearPairEnsemble (FMI 3.0), its 64 lanes at the light-load point.
fn ensemble_longest() -> (f64, f64, i32) {
    let token = CString::new(ensemble_tokens()[0].clone()).expect("no NUL");
    // SAFETY: valid strings, a plain logger function, no environment.
    let i = unsafe {
        fmi3InstantiateCoSimulation(
            c"bench".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            0,
            0,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            Some(fmi3_log),
            None,
        )
    };
    assert!(!i.is_null());
    assert_eq!(fmi3EnterInitializationMode(i, 0, 0.0, 0.0, 0, 0.0), 0);
    let variables = ENSEMBLES[0].info.variables;
    let vr = |name: &str| {
        variables
            .iter()
            .find(|v| v.name == name)
            .expect("a variable")
            .value_reference
    };
    for (name, value) in [("xi", 0.05), ("Fh", 0.3)] {
        let values = [value; 64];
        // SAFETY: one reference, 64 values (the default lanes).
        assert_eq!(
            unsafe { fmi3SetFloat64(i, &vr(name), 1, values.as_ptr(), 64) },
            0,
            "{name}"
        );
    }
    assert_eq!(fmi3ExitInitializationMode(i), 0);
    let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
    // SAFETY: live out-variables.
    let longest = longest_step(|step| unsafe {
        fmi3DoStep(
            i,
            0.0,
            step,
            1,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    });
    fmi3FreeInstance(i);
    longest
}

fn median(mut samples: Vec<(f64, f64, i32)>) -> (f64, f64, i32) {
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples[samples.len() / 2]
}

fn main() {
    println!(
        "{:<78} {:>12} {:>9} {:>7}",
        "case", "step (s)", "CPU (s)", "status"
    );
    let report = |title: &str, (seconds, step, status): (f64, f64, i32)| {
        println!("{title:<78} {step:>12.4e} {seconds:>9.3} {status:>7}");
    };
    for case in CASES {
        report(
            case.title,
            median((0..REPEATS).map(|_| fmi2_longest(case)).collect()),
        );
    }
    report(
        "GearPairEnsemble, 64 lanes at light load (FMI 3.0)",
        median((0..REPEATS).map(|_| ensemble_longest()).collect()),
    );
}
