//! FMU-state blobs of every model, both FMI versions and both interfaces: raw bytes, real blobs
//! with edits (resealed or not, so that edits reach the field checks behind the checksum), and
//! real blobs of another model or version. A blob the library accepts must give an instance
//! that keeps working (no Fatal, no caught panic), and its state must serialize again and
//! restore again.
#![no_main]

use gearpair::ffi::fmi2::*;
use gearpair::ffi::fmi3::*;
use gearpair_fuzz::*;
use libfuzzer_sys::fuzz_target;

const OK: i32 = 0;
const FATAL: i32 = 4;

/// Where the blob comes from.
enum Source {
    Raw,
    Edited { resealed: bool },
    Foreign,
}

/// The number of Model Exchange states.
fn states(model: Model) -> usize {
    model
        .info()
        .variables
        .iter()
        .filter(|v| v.derivative_of.is_some())
        .count()
}

/// A real blob of `model` in the given version and interface.
fn real_blob(model: Model, fmi3: bool, co_simulation: bool, steps: u8) -> Vec<u8> {
    if fmi3 {
        let i = fmi3_running(model, co_simulation, steps);
        let blob = fmi3_blob(i);
        fmi3FreeInstance(i);
        blob
    } else {
        let fmu_type = if co_simulation {
            fmi2CoSimulation
        } else {
            fmi2ModelExchange
        };
        let c = fmi2_running(model, fmu_type, steps);
        let blob = fmi2_blob(c);
        fmi2FreeInstance(c);
        blob
    }
}

fn blob(bytes: &mut Bytes, model: Model, fmi3: bool, co_simulation: bool) -> Vec<u8> {
    let source = match bytes.byte() % 4 {
        0 => Source::Raw,
        1 => Source::Edited { resealed: false },
        2 => Source::Edited { resealed: true },
        _ => Source::Foreign,
    };
    let steps = bytes.byte() % 4;
    match source {
        Source::Raw => bytes.rest().to_vec(),
        Source::Edited { resealed } => {
            let mut blob = real_blob(model, fmi3, co_simulation, steps);
            for _ in 0..1 + bytes.byte() % 8 {
                let at = bytes.below(blob.len() + 1);
                match bytes.byte() % 4 {
                    0 if at < blob.len() => blob[at] ^= bytes.byte().max(1),
                    1 => blob.truncate(at),
                    2 => blob.insert(at.min(blob.len()), bytes.byte()),
                    _ if at + 8 <= blob.len() => {
                        blob[at..at + 8].copy_from_slice(&bytes.take::<8>())
                    }
                    _ => {}
                }
            }
            if resealed {
                reseal(&mut blob);
            }
            blob
        }
        Source::Foreign => {
            let other_fmi3 = bytes.byte() % 2 == 1;
            let other = if other_fmi3 {
                Model::fmi3(bytes)
            } else {
                Model::fmi2(bytes)
            };
            let other_co_simulation = other.ensemble || bytes.byte() % 2 == 1;
            real_blob(other, other_fmi3, other_co_simulation, steps)
        }
    }
}

fn fmi2_case(bytes: &mut Bytes) {
    let model = Model::fmi2(bytes);
    let co_simulation = bytes.byte() % 2 == 1;
    let fmu_type = if co_simulation {
        fmi2CoSimulation
    } else {
        fmi2ModelExchange
    };
    let blob = blob(bytes, model, false, co_simulation);
    let c = fmi2_running(model, fmu_type, 0);
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: a buffer of the announced size and a live out-variable.
    let status =
        unsafe { fmi2DeSerializeFMUstate(c, blob.as_ptr().cast(), blob.len(), &mut state) };
    assert_ne!(fmi2_status(status, "fmi2DeSerializeFMUstate"), FATAL);
    if status == OK {
        assert_eq!(
            fmi2SetFMUstate(c, state),
            OK,
            "an accepted blob is refused by SetFMUstate"
        );
        let again = fmi2_blob(c);
        let mut restored: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: as above.
        let status = unsafe {
            fmi2DeSerializeFMUstate(c, again.as_ptr().cast(), again.len(), &mut restored)
        };
        assert_eq!(status, OK, "a restored state does not restore again");
        let references: Vec<u32> = model
            .info()
            .variables
            .iter()
            .filter(|v| {
                !v.fmi3_only && v.start.var_type() == gearpair::core::variables::VarType::Real
            })
            .map(|v| v.value_reference)
            .collect();
        let mut values = vec![0.0; references.len()];
        // SAFETY: arrays of the announced lengths.
        let status = unsafe {
            fmi2GetReal(
                c,
                references.as_ptr(),
                references.len(),
                values.as_mut_ptr(),
            )
        };
        assert_ne!(status, FATAL);
        if co_simulation {
            let mut time = 0.0;
            // SAFETY: a live out-variable.
            unsafe { fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut time) };
            let h = model.info().default_step_size;
            assert_ne!(fmi2_status(fmi2DoStep(c, time, h, 1), "fmi2DoStep"), FATAL);
        } else {
            let mut derivatives = vec![0.0; states(model)];
            // SAFETY: a buffer of the announced length.
            let status =
                unsafe { fmi2GetDerivatives(c, derivatives.as_mut_ptr(), derivatives.len()) };
            assert_ne!(status, FATAL);
        }
    }
    fmi2FreeInstance(c);
}

fn fmi3_case(bytes: &mut Bytes) {
    let model = Model::fmi3(bytes);
    let co_simulation = model.ensemble || bytes.byte() % 2 == 1;
    let blob = blob(bytes, model, true, co_simulation);
    let i = fmi3_running(model, co_simulation, 0);
    let mut state: fmi3FMUState = std::ptr::null_mut();
    // SAFETY: a buffer of the announced size and a live out-variable.
    let status = unsafe { fmi3DeserializeFMUState(i, blob.as_ptr(), blob.len(), &mut state) };
    assert_ne!(fmi3_status(status, "fmi3DeserializeFMUState"), FATAL);
    if status == OK {
        assert_eq!(
            fmi3SetFMUState(i, state),
            OK,
            "an accepted blob is refused by SetFMUState"
        );
        let again = fmi3_blob(i);
        let mut restored: fmi3FMUState = std::ptr::null_mut();
        // SAFETY: as above.
        let status =
            unsafe { fmi3DeserializeFMUState(i, again.as_ptr(), again.len(), &mut restored) };
        assert_eq!(status, OK, "a restored state does not restore again");
        if co_simulation {
            let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
            let mut time = 0.0;
            let time_reference = 0;
            // SAFETY: one value reference (time is 0 in every model) and one value.
            unsafe { fmi3GetFloat64(i, &time_reference, 1, &mut time, 1) };
            let h = model.info().default_step_size;
            // SAFETY: live out-variables.
            let status = unsafe {
                fmi3DoStep(
                    i,
                    time,
                    h,
                    1,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
            };
            assert_ne!(fmi3_status(status, "fmi3DoStep"), FATAL);
        } else {
            let mut derivatives = vec![0.0; states(model)];
            // SAFETY: a buffer of the announced length.
            let status = unsafe {
                fmi3GetContinuousStateDerivatives(i, derivatives.as_mut_ptr(), derivatives.len())
            };
            assert_ne!(status, FATAL);
        }
    }
    fmi3FreeInstance(i);
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes::new(data);
    if bytes.byte().is_multiple_of(2) {
        fmi2_case(&mut bytes);
    } else {
        fmi3_case(&mut bytes);
    }
});
