//! Every served model (GearPair, GearPairTorsional, Motor, Shaft, Load) through the FMI 2.0 C ABI,
//! in both interfaces: the same misuse rules and the same FMU-state guarantees as the gear pair,
//! written once over the models' tables so that a new component gets them too.
//!
//! * Misuse: calls in the wrong state, unknown references, NULL arrays, non-finite and
//!   out-of-range values, settings the state forbids, bad step sizes. Each is refused with
//!   fmi2Error and a message that starts with the function's name, every readable value is
//!   unchanged bit for bit, and a legal call afterwards succeeds.
//! * States: a state serialized in the middle of a run, with inputs changing every step,
//!   continues bit for bit in another instance (Co-Simulation), or gives the same derivatives and
//!   outputs (Model Exchange); every single-byte corruption of a blob is refused or, if its
//!   checksum happens to pass, gives a usable instance (never fmi2Fatal, never non-finite).
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers that are NULL on purpose or point to live locals of at least the announced lengths.

mod common;

use common::*;
use gearpair::core::model::ModelInfo;
use gearpair::core::variables::{Causality, Initial, VarType, Variability, Variable};
use gearpair::ffi::fmi2::*;
use gearpair::served::{fmi2_guids, MODELS};
use std::ptr::{null, null_mut};

/// The FMI 2.0 rows of a model.
fn rows(info: &'static ModelInfo) -> impl Iterator<Item = &'static Variable> {
    info.variables.iter().filter(|v| !v.fmi3_only)
}

fn of_type(info: &'static ModelInfo, ty: VarType) -> Vec<u32> {
    rows(info)
        .filter(|v| v.start.var_type() == ty)
        .map(|v| v.value_reference)
        .collect()
}

/// Inputs that make each model move: (value reference, value) per step k.
fn drive(info: &'static ModelInfo, k: usize) -> Vec<(u32, f64)> {
    let wave = (0.37 * k as f64).sin();
    let input = |name: &str| {
        rows(info)
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("{} has no {name}", info.identifier))
            .value_reference
    };
    match info.identifier {
        "GearPair" => vec![(input("Fext"), 0.05 * wave)],
        "GearPairTorsional" => vec![(input("T1"), 30.0 + 5.0 * wave), (input("T2"), 40.0)],
        "Motor" => vec![(input("speed"), 100.0 + 50.0 * wave)],
        "Shaft" => vec![(input("speedA"), 10.0 + wave), (input("speedB"), 9.5)],
        "Load" => vec![
            (input("driveTorque"), 5.0 + wave),
            (input("takeOffTorque"), 1.0),
        ],
        other => panic!("add {other} to drive()"),
    }
}

fn step_size(info: &ModelInfo) -> f64 {
    info.default_step_size
}

struct Instance {
    fmu: Fmu,
    info: &'static ModelInfo,
}

impl Instance {
    fn new(index: usize, fmu_type: fmi2Type) -> Instance {
        let fmu = Fmu::instantiate_with(&fmi2_guids()[index], fmu_type);
        assert!(!fmu.c.is_null());
        Instance {
            fmu,
            info: &MODELS[index].info,
        }
    }

    fn initialized(index: usize, fmu_type: fmi2Type) -> Instance {
        let i = Instance::new(index, fmu_type);
        assert_eq!(fmi2SetupExperiment(i.fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(i.fmu.c), 0);
        assert_eq!(
            fmi2ExitInitializationMode(i.fmu.c),
            0,
            "{}",
            i.fmu.last_error_any()
        );
        i
    }

    fn set(&self, changes: &[(u32, f64)]) {
        for &(vr, value) in changes {
            assert_eq!(
                self.fmu.set_real(vr, value),
                0,
                "{}",
                self.fmu.last_error_any()
            );
        }
    }

    /// Every readable FMI 2.0 value, as bits.
    fn values(&self) -> Vec<u64> {
        let reals = of_type(self.info, VarType::Real);
        let ints = of_type(self.info, VarType::Integer);
        let bools = of_type(self.info, VarType::Boolean);
        let mut r = vec![0.0; reals.len()];
        let mut i = vec![0; ints.len()];
        let mut b = vec![0; bools.len()];
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(
                fmi2GetReal(self.fmu.c, reals.as_ptr(), reals.len(), r.as_mut_ptr()),
                0
            );
            assert_eq!(
                fmi2GetInteger(self.fmu.c, ints.as_ptr(), ints.len(), i.as_mut_ptr()),
                0
            );
            assert_eq!(
                fmi2GetBoolean(self.fmu.c, bools.as_ptr(), bools.len(), b.as_mut_ptr()),
                0
            );
        }
        let mut bits: Vec<u64> = r.iter().map(|v| v.to_bits()).collect();
        bits.extend(i.iter().map(|&v| v as u64));
        bits.extend(b.iter().map(|&v| v as u64));
        bits
    }

    /// Step k of a run with inputs changing every step.
    fn step(&self, k: usize) {
        self.set(&drive(self.info, k));
        let h = step_size(self.info);
        assert_eq!(
            self.fmu.step(k as f64 * h, h),
            0,
            "{}: {}",
            self.info.identifier,
            self.fmu.last_error_any()
        );
    }

    fn deserialize(&self, blob: &[std::ffi::c_char]) -> (fmi2Status, fmi2FMUstate) {
        let mut state = null_mut();
        // SAFETY: see the file header.
        let status =
            unsafe { fmi2DeSerializeFMUstate(self.fmu.c, blob.as_ptr(), blob.len(), &mut state) };
        (status, state)
    }

    fn fatal_logged(&self) -> bool {
        self.fmu.log.lock().unwrap().iter().any(|(s, _, _)| *s == 4)
    }
}

fn each_model(test: impl Fn(usize, &'static ModelInfo)) {
    for (index, served) in MODELS.iter().enumerate() {
        test(index, &served.info);
    }
}

// ---- FMU states -------------------------------------------------------------------------------

#[test]
fn a_serialized_co_simulation_state_continues_bit_for_bit_in_another_instance() {
    each_model(|index, info| {
        let original = Instance::initialized(index, fmi2CoSimulation);
        for k in 0..5 {
            original.step(k);
        }
        let blob = original.fmu.serialized_state();
        let mut expected = Vec::new();
        for k in 5..12 {
            original.step(k);
            expected.push(original.values());
        }
        let copy = Instance::initialized(index, fmi2CoSimulation);
        copy.step(0); // somewhere else entirely
        let (status, mut state) = copy.deserialize(&blob);
        assert_eq!(
            status,
            0,
            "{}: {}",
            info.identifier,
            copy.fmu.last_error_any()
        );
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(fmi2SetFMUstate(copy.fmu.c, state), 0);
            assert_eq!(fmi2FreeFMUstate(copy.fmu.c, &mut state), 0);
        }
        for (k, values) in (5..12).zip(&expected) {
            copy.step(k);
            assert_eq!(&copy.values(), values, "{} after step {k}", info.identifier);
        }
    });
}

#[test]
fn a_serialized_model_exchange_state_gives_the_same_derivatives_in_another_instance() {
    each_model(|index, info| {
        let me = Instance::initialized(index, fmi2ModelExchange);
        let mut info_out = fmi2EventInfo::default();
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(fmi2NewDiscreteStates(me.fmu.c, &mut info_out), 0);
        }
        assert_eq!(fmi2EnterContinuousTimeMode(me.fmu.c), 0);
        let n = gearpair::core::variables::states(info.variables).len();
        let mut x = vec![0.0; n];
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(fmi2GetContinuousStates(me.fmu.c, x.as_mut_ptr(), n), 0);
        }
        for (i, value) in x.iter_mut().enumerate() {
            *value += 0.01 * (i + 1) as f64; // a state of the importer's own
        }
        me.set(&drive(info, 3));
        assert_eq!(fmi2SetTime(me.fmu.c, 0.0123), 0);
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(
                fmi2SetContinuousStates(me.fmu.c, x.as_ptr(), n),
                0,
                "{}",
                info.identifier
            );
        }
        let derivatives = |i: &Instance| {
            let mut dx = vec![0.0; n];
            // SAFETY: see the file header.
            unsafe {
                assert_eq!(fmi2GetDerivatives(i.fmu.c, dx.as_mut_ptr(), n), 0);
            }
            dx.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
        };
        let (expected_dx, expected_values) = (derivatives(&me), me.values());
        let blob = me.fmu.serialized_state();
        let copy = Instance::initialized(index, fmi2ModelExchange);
        let (status, mut state) = copy.deserialize(&blob);
        assert_eq!(
            status,
            0,
            "{}: {}",
            info.identifier,
            copy.fmu.last_error_any()
        );
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(fmi2SetFMUstate(copy.fmu.c, state), 0);
            assert_eq!(fmi2FreeFMUstate(copy.fmu.c, &mut state), 0);
        }
        assert_eq!(derivatives(&copy), expected_dx, "{}", info.identifier);
        assert_eq!(copy.values(), expected_values, "{}", info.identifier);
    });
}

#[test]
fn every_corrupted_byte_of_a_blob_is_refused_or_harmless() {
    let bytes = std::sync::atomic::AtomicUsize::new(0);
    each_model(|index, info| {
        let original = Instance::initialized(index, fmi2CoSimulation);
        for k in 0..3 {
            original.step(k);
        }
        let blob = original.fmu.serialized_state();
        let target = Instance::initialized(index, fmi2CoSimulation);
        let before = target.values();
        let mut accepted = 0;
        bytes.fetch_add(blob.len(), std::sync::atomic::Ordering::Relaxed);
        for position in 0..blob.len() {
            let mut bad = blob.clone();
            bad[position] ^= 0x55;
            let (status, mut state) = target.deserialize(&bad);
            if status == 0 {
                // the checksum caught nothing: the state must still be usable
                accepted += 1;
                // SAFETY: see the file header.
                unsafe {
                    assert_eq!(fmi2FreeFMUstate(target.fmu.c, &mut state), 0);
                }
            } else {
                assert_eq!(status, 3, "{} byte {position}", info.identifier);
                assert!(
                    target
                        .fmu
                        .last_error_any()
                        .starts_with("fmi2DeSerializeFMUstate: "),
                    "{}",
                    target.fmu.last_error_any()
                );
            }
            assert_eq!(
                target.values(),
                before,
                "{} byte {position}",
                info.identifier
            );
        }
        // a checksum over every byte: no single-byte change passes it
        assert_eq!(accepted, 0, "{}", info.identifier);
        assert!(!target.fatal_logged());
    });
    common::report("components", "corrupted blob bytes", bytes.into_inner());
}

// ---- misuse -----------------------------------------------------------------------------------

thread_local! {
    /// How many calls `refused` checked in this test (each test runs on a thread of its own).
    static REFUSED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// A refused call: fmi2Error, a message naming the function, nothing changed, still usable.
fn refused(i: &Instance, function: &str, call: impl FnOnce() -> fmi2Status) {
    REFUSED.set(REFUSED.get() + 1);
    let before = i.values();
    let status = call();
    let message = i.fmu.last_error_any();
    assert_eq!(status, 3, "{} {function}: {message}", i.info.identifier);
    assert!(
        message.starts_with(&format!("{function}: ")),
        "{}: {message}",
        i.info.identifier
    );
    assert_eq!(
        i.values(),
        before,
        "{} {function} changed values",
        i.info.identifier
    );
    assert!(!i.fatal_logged(), "{}", i.info.identifier);
}

#[test]
fn misuse_in_co_simulation_is_refused_and_changes_nothing() {
    each_model(|index, info| {
        let fresh = Instance::new(index, fmi2CoSimulation);
        refused(&fresh, "fmi2DoStep", || fresh.fmu.step(0.0, 0.1));
        let i = Instance::initialized(index, fmi2CoSimulation);
        i.step(0);
        let h = step_size(info);
        refused(&i, "fmi2DoStep", || i.fmu.step(h, -h));
        refused(&i, "fmi2DoStep", || i.fmu.step(h, f64::NAN));
        refused(&i, "fmi2DoStep", || i.fmu.step(h + 1.0, h)); // not the current time
        refused(&i, "fmi2SetReal", || i.fmu.set_real(10_000, 1.0));
        // SAFETY: see the file header.
        refused(&i, "fmi2GetReal", || unsafe {
            fmi2GetReal(i.fmu.c, &1, 1, null_mut())
        });
        refused(&i, "fmi2SetReal", || unsafe {
            fmi2SetReal(i.fmu.c, null(), 1, &1.0)
        });
        refused(&i, "fmi2ExitInitializationMode", || {
            fmi2ExitInitializationMode(i.fmu.c)
        });
        refused(&i, "fmi2GetDerivatives", || unsafe {
            fmi2GetDerivatives(i.fmu.c, [0.0; 8].as_mut_ptr(), 0)
        });
        for v in rows(info) {
            if v.start.var_type() != VarType::Real {
                continue;
            }
            let vr = v.value_reference;
            let settable_now = v.causality == Causality::Input
                || (v.causality == Causality::Parameter && v.variability == Variability::Tunable);
            if settable_now {
                refused(&i, "fmi2SetReal", || i.fmu.set_real(vr, f64::NAN));
                refused(&i, "fmi2SetReal", || i.fmu.set_real(vr, f64::INFINITY));
                if let Some(max) = v.max {
                    refused(&i, "fmi2SetReal", || i.fmu.set_real(vr, max * 2.0 + 1.0));
                }
                if let Some(min) = v.min {
                    refused(&i, "fmi2SetReal", || {
                        i.fmu.set_real(vr, min - min.abs() - 1.0)
                    });
                }
            } else {
                // fixed parameters, initial conditions, calculated values: not after init
                let value = i.fmu.real(vr);
                refused(&i, "fmi2SetReal", || i.fmu.set_real(vr, value));
            }
            if v.initial == Some(Initial::Calculated) {
                refused(&fresh, "fmi2SetReal", || fresh.fmu.set_real(vr, 0.0));
            }
        }
        i.step(1); // still usable
    });
    let n = REFUSED.get();
    common::report("components CS", "misuse cases refused", n);
}

#[test]
fn misuse_in_model_exchange_is_refused_and_changes_nothing() {
    each_model(|index, info| {
        let i = Instance::initialized(index, fmi2ModelExchange);
        let n = gearpair::core::variables::states(info.variables).len();
        let mut x = vec![0.0; n + 1];
        // in event mode: no integrator steps to complete
        let (mut enter, mut terminate) = (0, 0);
        refused(&i, "fmi2CompletedIntegratorStep", || unsafe {
            fmi2CompletedIntegratorStep(i.fmu.c, 1, &mut enter, &mut terminate)
        });
        refused(&i, "fmi2DoStep", || i.fmu.step(0.0, 0.1));
        let mut event = fmi2EventInfo::default();
        // SAFETY: see the file header.
        unsafe {
            assert_eq!(fmi2NewDiscreteStates(i.fmu.c, &mut event), 0);
        }
        assert_eq!(fmi2EnterContinuousTimeMode(i.fmu.c), 0);
        refused(&i, "fmi2SetTime", || fmi2SetTime(i.fmu.c, f64::NAN));
        refused(&i, "fmi2SetTime", || fmi2SetTime(i.fmu.c, -1.0));
        // SAFETY: see the file header.
        refused(&i, "fmi2GetContinuousStates", || unsafe {
            fmi2GetContinuousStates(i.fmu.c, x.as_mut_ptr(), n + 1)
        });
        refused(&i, "fmi2GetEventIndicators", || unsafe {
            fmi2GetEventIndicators(i.fmu.c, x.as_mut_ptr(), info.event_indicators.len() + 1)
        });
        if n > 0 {
            refused(&i, "fmi2SetContinuousStates", || unsafe {
                fmi2SetContinuousStates(i.fmu.c, null(), n)
            });
            let bad = vec![f64::NAN; n];
            refused(&i, "fmi2SetContinuousStates", || unsafe {
                fmi2SetContinuousStates(i.fmu.c, bad.as_ptr(), n)
            });
        }
        // SAFETY: see the file header.
        let status = unsafe { fmi2CompletedIntegratorStep(i.fmu.c, 1, &mut enter, &mut terminate) };
        assert_eq!(status, 0, "{}: still usable", info.identifier);
    });
    let n = REFUSED.get();
    common::report("components ME", "misuse cases refused", n);
}

/// Load: a resistance that makes its RK4 sub-step unstable is refused at the end of
/// initialization, and when set while running, naming a step size that works.
#[test]
fn an_unstable_load_is_refused_with_a_step_size_that_works() {
    let index = MODELS
        .iter()
        .position(|m| m.info.identifier == "Load")
        .unwrap();
    let viscous = rows(&MODELS[index].info)
        .find(|v| v.name == "viscousCoefficient")
        .unwrap()
        .value_reference;
    let i = Instance::new(index, fmi2CoSimulation);
    assert_eq!(fmi2SetupExperiment(i.fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(i.fmu.c), 0);
    assert_eq!(i.fmu.set_real(viscous, 1e4), 0);
    refused(&i, "fmi2ExitInitializationMode", || {
        fmi2ExitInitializationMode(i.fmu.c)
    });
    assert!(i.fmu.last_error_any().contains("use stepSize <="));
    assert_eq!(i.fmu.set_real(viscous, 0.0), 0);
    assert_eq!(fmi2ExitInitializationMode(i.fmu.c), 0);
    refused(&i, "fmi2SetReal", || i.fmu.set_real(viscous, 1e4));
    assert!(i.fmu.last_error_any().contains("use stepSize <="));
    i.step(0);
}
