//! Every served model through the FMI 2.0 C ABI, in both interfaces: the FMU-state guarantees
//! of the gear pair, written once over the models' tables so that a new component gets them too
//! (the misuse rules are in tests/misuse). A state serialized in the middle of a run, with inputs
//! changing every step, continues bit for bit in another instance (Co-Simulation), or gives the
//! same derivatives and outputs (Model Exchange); every single-byte corruption of a blob is
//! refused or, if its checksum happens to pass, gives a usable instance (never fmi2Fatal, never
//! non-finite).
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers to live locals of at least the announced lengths.

mod common;

use common::blob::bytes;
use common::fmi2::{moved, Fmu};
use common::reference::{Interface, CS};
use common::variables::{models_of, Model, Version};
use gearpair::ffi::fmi2::*;

/// Initialized, at the start.
fn initialized(model: Model, interface: Interface) -> Fmu {
    let fmu = Fmu::of(model, interface);
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(
        fmi2ExitInitializationMode(fmu.c),
        0,
        "{}",
        fmu.last_error_any()
    );
    fmu
}

fn set(fmu: &Fmu, changes: &[(u32, f64)]) {
    for &(vr, value) in changes {
        assert_eq!(fmu.set_real(vr, value), 0, "{}", fmu.last_error_any());
    }
}

/// Step k of a run with inputs changing every step.
fn step(fmu: &Fmu, k: usize) {
    set(fmu, &fmu.model.drive(k));
    let h = fmu.model.step();
    assert_eq!(
        fmu.step(k as f64 * h, h),
        0,
        "{:?}: {}",
        fmu.model,
        fmu.last_error_any()
    );
}

/// fmi2SetFMUstate of a deserialized blob.
fn restore(fmu: &Fmu, blob: &[u8]) {
    let (status, mut state) = fmu.deserialize(blob);
    assert_eq!(status, 0, "{:?}: {}", fmu.model, fmu.last_error_any());
    // SAFETY: a state of this instance, freed once.
    unsafe {
        assert_eq!(fmi2SetFMUstate(fmu.c, state), 0);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), 0);
    }
}

#[test]
fn a_serialized_co_simulation_state_continues_bit_for_bit_in_another_instance() {
    for model in models_of(Version::Fmi2) {
        let original = initialized(model, CS);
        for k in 0..5 {
            step(&original, k);
        }
        let blob = bytes(&original.serialized_state());
        let expected: Vec<Vec<u64>> = (5..12)
            .map(|k| {
                step(&original, k);
                original.all_values()
            })
            .collect();
        let copy = initialized(model, CS);
        step(&copy, 0); // somewhere else entirely
        restore(&copy, &blob);
        for (k, values) in (5..12).zip(&expected) {
            step(&copy, k);
            assert_eq!(&copy.all_values(), values, "{model:?} after step {k}");
        }
    }
}

#[test]
fn a_serialized_model_exchange_state_gives_the_same_derivatives_in_another_instance() {
    for model in models_of(Version::Fmi2) {
        let me = initialized(model, Interface::Me);
        assert_eq!(me.new_discrete_states().0, 0);
        assert_eq!(fmi2EnterContinuousTimeMode(me.c), 0);
        let x = moved(&me.continuous_states()); // a state of the importer's own
        set(&me, &model.drive(3));
        assert_eq!(fmi2SetTime(me.c, 0.0123), 0);
        // SAFETY: an array of the announced length.
        assert_eq!(
            unsafe { fmi2SetContinuousStates(me.c, x.as_ptr(), x.len()) },
            0,
            "{model:?}"
        );
        let derivatives = |fmu: &Fmu| {
            let mut dx = vec![0.0; model.nx()];
            // SAFETY: an array of the announced length.
            assert_eq!(
                unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), dx.len()) },
                0
            );
            dx.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
        };
        let (expected_dx, expected_values) = (derivatives(&me), me.all_values());
        let blob = bytes(&me.serialized_state());
        let copy = initialized(model, Interface::Me);
        restore(&copy, &blob);
        assert_eq!(derivatives(&copy), expected_dx, "{model:?}");
        assert_eq!(copy.all_values(), expected_values, "{model:?}");
    }
}

#[test]
fn every_corrupted_byte_of_a_blob_is_refused_or_harmless() {
    let mut corrupted = 0;
    for model in models_of(Version::Fmi2) {
        let original = initialized(model, CS);
        for k in 0..3 {
            step(&original, k);
        }
        let blob = bytes(&original.serialized_state());
        let target = initialized(model, CS);
        let before = target.all_values();
        corrupted += blob.len();
        for position in 0..blob.len() {
            let mut bad = blob.clone();
            bad[position] ^= 0x55;
            let (status, _) = target.deserialize(&bad);
            // A checksum over every byte: no single-byte change passes it.
            assert_eq!(status, 3, "{model:?} byte {position}");
            let message = target.last_error_any();
            assert!(
                message.starts_with("fmi2DeSerializeFMUstate: "),
                "{message}"
            );
            assert_eq!(target.all_values(), before, "{model:?} byte {position}");
        }
        assert!(
            target.log.lock().unwrap().iter().all(|(s, _, _)| *s != 4),
            "{model:?}"
        );
    }
    common::report("components", "corrupted blob bytes", corrupted);
}
