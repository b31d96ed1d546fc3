//! Call sequences through the C ABI of both FMI versions at once, with arbitrary arguments:
//! instances of every model in any state, values of any bits on any value reference, steps of
//! any size, FMU states saved, restored, freed and serialized, and handles that are live, freed,
//! of the other FMI version, a state where an instance belongs, or invented. Every call must
//! return a status its standard defines, no call may reach the panic boundary, and nothing may
//! touch memory it does not own (AddressSanitizer).
#![no_main]

use gearpair::ffi::fmi2::*;
use gearpair::ffi::fmi3::*;
use gearpair_fuzz::*;
use libfuzzer_sys::fuzz_target;
use std::ffi::c_void;
use std::ptr::{null, null_mut};

/// At most this many calls per input, so that one input stays fast.
const MAX_CALLS: usize = 48;
/// At most this many values per get/set call.
const MAX_VALUES: usize = 8;

#[derive(Default)]
struct World {
    fmi2: Vec<(usize, Model)>,
    fmi3: Vec<(usize, Model)>,
    /// FMU states: (instance handle they came from, state handle).
    states: Vec<(usize, usize)>,
    /// Handles that were freed: the library must refuse them from now on.
    freed: Vec<usize>,
}

impl World {
    /// Any handle the sequence has seen, or an invented one, or NULL.
    fn any(&self, bytes: &mut Bytes) -> usize {
        let seen: Vec<usize> = (self.fmi2.iter().map(|h| h.0))
            .chain(self.fmi3.iter().map(|h| h.0))
            .chain(self.states.iter().map(|s| s.1))
            .chain(self.freed.iter().copied())
            .collect();
        match bytes.byte() % 4 {
            0 => 0,
            1 => bytes.u64() as usize,
            _ if seen.is_empty() => bytes.u64() as usize,
            _ => seen[bytes.below(seen.len())],
        }
    }

    /// Mostly a live instance of the version, sometimes any handle; with the model, if live.
    fn instance(&self, bytes: &mut Bytes, fmi3: bool) -> (usize, Option<Model>) {
        let live = if fmi3 { &self.fmi3 } else { &self.fmi2 };
        if live.is_empty() || bytes.byte().is_multiple_of(8) {
            (self.any(bytes), None)
        } else {
            let (handle, model) = live[bytes.below(live.len())];
            (handle, Some(model))
        }
    }

    fn state(&self, bytes: &mut Bytes) -> usize {
        if self.states.is_empty() || bytes.byte().is_multiple_of(8) {
            self.any(bytes)
        } else {
            self.states[bytes.below(self.states.len())].1
        }
    }

    fn forget(&mut self, handle: usize) {
        let before = self.fmi2.len() + self.fmi3.len() + self.states.len();
        self.fmi2.retain(|h| h.0 != handle);
        self.fmi3.retain(|h| h.0 != handle);
        self.states.retain(|s| s.0 != handle && s.1 != handle);
        if before != self.fmi2.len() + self.fmi3.len() + self.states.len() {
            self.freed.push(handle);
        }
    }
}

/// Value references and values for a get or set call: (references, values).
fn references(bytes: &mut Bytes, model: Option<Model>) -> Vec<u32> {
    let count = bytes.below(MAX_VALUES + 1);
    (0..count)
        .map(|_| match model {
            Some(m) => m.value_reference(bytes),
            None => bytes.u32(),
        })
        .collect()
}

fn reals(bytes: &mut Bytes, count: usize) -> Vec<f64> {
    (0..count).map(|_| bytes.real()).collect()
}

fn fmi2_call(world: &mut World, bytes: &mut Bytes) {
    let (c, model) = world.instance(bytes, false);
    let h = c as fmi2Component;
    let status = match bytes.byte() % 24 {
        0 => {
            let model = Model::fmi2(bytes);
            let fmu_type = (bytes.byte() % 3) as fmi2Type; // 2 is no type at all
            let logging = bytes.byte() % 2 == 1;
            let c = fmi2_instantiate(model, fmu_type, logging);
            if !c.is_null() {
                world.fmi2.push((c as usize, model));
            }
            0
        }
        1 => {
            fmi2FreeInstance(h);
            world.forget(c);
            0
        }
        2 => fmi2SetupExperiment(
            h,
            bytes.byte() as i32 % 3,
            bytes.real(),
            bytes.real(),
            bytes.byte() as i32 % 3,
            bytes.real(),
        ),
        3 => fmi2EnterInitializationMode(h),
        4 => fmi2ExitInitializationMode(h),
        5 => fmi2Terminate(h),
        6 => fmi2Reset(h),
        7 => {
            let vr = references(bytes, model);
            let values = reals(bytes, vr.len());
            // SAFETY: arrays of the announced length.
            unsafe { fmi2SetReal(h, vr.as_ptr(), vr.len(), values.as_ptr()) }
        }
        8 => {
            let vr = references(bytes, model);
            let mut values = vec![0.0; vr.len()];
            // SAFETY: as above.
            unsafe { fmi2GetReal(h, vr.as_ptr(), vr.len(), values.as_mut_ptr()) }
        }
        9 => {
            let vr = references(bytes, model);
            let values: Vec<i32> = vr.iter().map(|_| bytes.u32() as i32).collect();
            // SAFETY: as above.
            unsafe { fmi2SetInteger(h, vr.as_ptr(), vr.len(), values.as_ptr()) }
        }
        10 => {
            let vr = references(bytes, model);
            let mut values = vec![0; vr.len()];
            // SAFETY: as above.
            unsafe { fmi2GetInteger(h, vr.as_ptr(), vr.len(), values.as_mut_ptr()) }
        }
        11 => {
            let vr = references(bytes, model);
            let values: Vec<i32> = vr.iter().map(|_| bytes.byte() as i32 % 3).collect();
            // SAFETY: as above.
            unsafe { fmi2SetBoolean(h, vr.as_ptr(), vr.len(), values.as_ptr()) }
        }
        12 => {
            let vr = references(bytes, model);
            let mut values = vec![0; vr.len()];
            // SAFETY: as above.
            unsafe { fmi2GetBoolean(h, vr.as_ptr(), vr.len(), values.as_mut_ptr()) }
        }
        13 => {
            let vr = references(bytes, model);
            let mut values = vec![null(); vr.len()];
            // SAFETY: as above.
            unsafe { fmi2GetString(h, vr.as_ptr(), vr.len(), values.as_mut_ptr()) }
        }
        14 => fmi2DoStep(h, bytes.real(), bytes.step(), bytes.byte() as i32 % 3),
        15 => {
            let mut state = if bytes.byte().is_multiple_of(2) {
                null_mut()
            } else {
                world.state(bytes) as fmi2FMUstate
            };
            // SAFETY: a live out-variable.
            let status = unsafe { fmi2GetFMUstate(h, &mut state) };
            if status == 0 && !world.states.iter().any(|s| s.1 == state as usize) {
                world.states.push((c, state as usize));
            }
            status
        }
        16 => fmi2SetFMUstate(h, world.state(bytes) as fmi2FMUstate),
        17 => {
            let mut state = world.state(bytes) as fmi2FMUstate;
            let freed = state as usize;
            // SAFETY: a live variable.
            let status = unsafe { fmi2FreeFMUstate(h, &mut state) };
            if status == 0 {
                world.forget(freed);
            }
            status
        }
        18 => {
            let state = world.state(bytes) as fmi2FMUstate;
            let mut size = 0;
            // SAFETY: a live out-variable, then a buffer of the size the library gave.
            unsafe {
                let status = fmi2SerializedFMUstateSize(h, state, &mut size);
                if status != 0 || size > 1 << 20 {
                    return;
                }
                let mut blob = vec![0; size];
                let claimed = size.saturating_sub(bytes.below(2)); // sometimes one short
                fmi2_status(
                    fmi2SerializeFMUstate(h, state, blob.as_mut_ptr(), claimed),
                    "fmi2SerializeFMUstate",
                );
                let mut restored = null_mut();
                let status = fmi2DeSerializeFMUstate(h, blob.as_ptr(), claimed, &mut restored);
                if status == 0 {
                    world.states.push((c, restored as usize));
                }
                status
            }
        }
        19 => fmi2SetTime(h, bytes.real()),
        20 => {
            let count = bytes.below(4);
            let values = reals(bytes, count);
            // SAFETY: an array of the announced length.
            unsafe { fmi2SetContinuousStates(h, values.as_ptr(), values.len()) }
        }
        21 => {
            let mut values = vec![0.0; bytes.below(4)];
            let mut indicators = vec![0.0; bytes.below(4)];
            // SAFETY: arrays of the announced lengths.
            unsafe {
                fmi2GetDerivatives(h, values.as_mut_ptr(), values.len());
                fmi2GetContinuousStates(h, values.as_mut_ptr(), values.len());
                fmi2GetNominalsOfContinuousStates(h, values.as_mut_ptr(), values.len());
                fmi2GetEventIndicators(h, indicators.as_mut_ptr(), indicators.len())
            }
        }
        22 => {
            let mut info = fmi2EventInfo::default();
            let (mut enter, mut terminate) = (0, 0);
            // SAFETY: live out-variables.
            unsafe {
                match bytes.byte() % 4 {
                    0 => fmi2EnterEventMode(h),
                    1 => fmi2NewDiscreteStates(h, &mut info),
                    2 => fmi2EnterContinuousTimeMode(h),
                    _ => fmi2CompletedIntegratorStep(
                        h,
                        bytes.byte() as i32 % 3,
                        &mut enter,
                        &mut terminate,
                    ),
                }
            }
        }
        _ => {
            let (mut time, mut status_value, mut flag) = (0.0, 0, 0);
            let kind = bytes.byte() as i32 % 5;
            // SAFETY: live out-variables.
            unsafe {
                fmi2GetRealStatus(h, kind, &mut time);
                fmi2GetStatus(h, kind, &mut status_value);
                fmi2GetBooleanStatus(h, kind, &mut flag)
            }
        }
    };
    fmi2_status(status, "an FMI 2.0 function");
}

fn fmi3_call(world: &mut World, bytes: &mut Bytes) {
    let (c, model) = world.instance(bytes, true);
    let i = c as fmi3Instance;
    let status = match bytes.byte() % 22 {
        0 => {
            let model = Model::fmi3(bytes);
            let co_simulation = !bytes.byte().is_multiple_of(3);
            let i = fmi3_instantiate(model, co_simulation, bytes.byte() % 2 == 1);
            if !i.is_null() {
                world.fmi3.push((i as usize, model));
            }
            0
        }
        1 => {
            fmi3FreeInstance(i);
            world.forget(c);
            0
        }
        2 => fmi3EnterInitializationMode(
            i,
            bytes.byte() % 3,
            bytes.real(),
            bytes.real(),
            bytes.byte() % 3,
            bytes.real(),
        ),
        3 => fmi3ExitInitializationMode(i),
        4 => match bytes.byte() % 5 {
            0 => fmi3EnterConfigurationMode(i),
            1 => fmi3ExitConfigurationMode(i),
            2 => fmi3EnterStepMode(i),
            3 => fmi3EnterEventMode(i),
            _ => fmi3EvaluateDiscreteStates(i),
        },
        5 => fmi3Terminate(i),
        6 => fmi3Reset(i),
        7 => {
            let vr = references(bytes, model);
            // arrays: a value count that is any small number, not the references' count
            let count = bytes.below(4 * MAX_VALUES);
            let values = reals(bytes, count);
            // SAFETY: arrays of the announced lengths.
            unsafe { fmi3SetFloat64(i, vr.as_ptr(), vr.len(), values.as_ptr(), values.len()) }
        }
        8 => {
            let vr = references(bytes, model);
            let mut values = vec![0.0; bytes.below(4 * MAX_VALUES)];
            // SAFETY: as above.
            unsafe { fmi3GetFloat64(i, vr.as_ptr(), vr.len(), values.as_mut_ptr(), values.len()) }
        }
        9 => {
            let vr = references(bytes, model);
            let values: Vec<u64> = (0..bytes.below(MAX_VALUES))
                .map(|_| match bytes.byte() % 3 {
                    0 => bytes.u64(),
                    _ => bytes.byte() as u64,
                })
                .collect();
            // SAFETY: as above.
            unsafe { fmi3SetUInt64(i, vr.as_ptr(), vr.len(), values.as_ptr(), values.len()) }
        }
        10 => {
            let vr = references(bytes, model);
            let mut values = vec![0; bytes.below(MAX_VALUES)];
            // SAFETY: as above.
            unsafe { fmi3GetUInt64(i, vr.as_ptr(), vr.len(), values.as_mut_ptr(), values.len()) }
        }
        11 => {
            let vr = references(bytes, model);
            let values: Vec<u8> = (0..bytes.below(4 * MAX_VALUES))
                .map(|_| bytes.byte() % 3)
                .collect();
            // SAFETY: as above.
            unsafe { fmi3SetBoolean(i, vr.as_ptr(), vr.len(), values.as_ptr(), values.len()) }
        }
        12 => {
            let vr = references(bytes, model);
            let mut values = vec![0; bytes.below(4 * MAX_VALUES)];
            let mut ints = vec![0; bytes.below(MAX_VALUES)];
            // SAFETY: as above.
            unsafe {
                fmi3GetInt32(i, vr.as_ptr(), vr.len(), ints.as_mut_ptr(), ints.len());
                fmi3GetBoolean(i, vr.as_ptr(), vr.len(), values.as_mut_ptr(), values.len())
            }
        }
        13 => {
            let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
            // SAFETY: live out-variables.
            unsafe {
                fmi3DoStep(
                    i,
                    bytes.real(),
                    bytes.step(),
                    bytes.byte() % 3,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
            }
        }
        14 => {
            let mut state = if bytes.byte().is_multiple_of(2) {
                null_mut()
            } else {
                world.state(bytes) as fmi3FMUState
            };
            // SAFETY: a live out-variable.
            let status = unsafe { fmi3GetFMUState(i, &mut state) };
            if status == 0 && !world.states.iter().any(|s| s.1 == state as usize) {
                world.states.push((c, state as usize));
            }
            status
        }
        15 => fmi3SetFMUState(i, world.state(bytes) as fmi3FMUState),
        16 => {
            let mut state = world.state(bytes) as fmi3FMUState;
            let freed = state as usize;
            // SAFETY: a live variable.
            let status = unsafe { fmi3FreeFMUState(i, &mut state) };
            if status == 0 {
                world.forget(freed);
            }
            status
        }
        17 => {
            let state = world.state(bytes) as fmi3FMUState;
            let mut size = 0;
            // SAFETY: a live out-variable, then a buffer of the size the library gave.
            unsafe {
                let status = fmi3SerializedFMUStateSize(i, state, &mut size);
                if status != 0 || size > 1 << 20 {
                    return;
                }
                let mut blob = vec![0; size];
                let claimed = size.saturating_sub(bytes.below(2));
                fmi3_status(
                    fmi3SerializeFMUState(i, state, blob.as_mut_ptr(), claimed),
                    "fmi3SerializeFMUState",
                );
                let mut restored = null_mut();
                let status = fmi3DeserializeFMUState(i, blob.as_ptr(), claimed, &mut restored);
                if status == 0 {
                    world.states.push((c, restored as usize));
                }
                status
            }
        }
        18 => fmi3SetTime(i, bytes.real()),
        19 => {
            let count = bytes.below(4);
            let values = reals(bytes, count);
            // SAFETY: an array of the announced length.
            unsafe { fmi3SetContinuousStates(i, values.as_ptr(), values.len()) }
        }
        20 => {
            let mut values = vec![0.0; bytes.below(4)];
            let mut indicators = vec![0.0; bytes.below(4)];
            let mut count = 0;
            // SAFETY: arrays of the announced lengths and live out-variables.
            unsafe {
                fmi3GetContinuousStateDerivatives(i, values.as_mut_ptr(), values.len());
                fmi3GetContinuousStates(i, values.as_mut_ptr(), values.len());
                fmi3GetNominalsOfContinuousStates(i, values.as_mut_ptr(), values.len());
                fmi3GetNumberOfContinuousStates(i, &mut count);
                fmi3GetNumberOfEventIndicators(i, &mut count);
                fmi3GetEventIndicators(i, indicators.as_mut_ptr(), indicators.len())
            }
        }
        _ => {
            let mut flags = [0u8; 6];
            let mut next = 0.0;
            let [a, b, c2, d, e, f] = &mut flags;
            // SAFETY: live out-variables.
            unsafe {
                match bytes.byte() % 2 {
                    0 => fmi3UpdateDiscreteStates(i, a, b, c2, d, e, &mut next),
                    _ => fmi3CompletedIntegratorStep(i, bytes.byte() % 3, f, a),
                }
            }
        }
    };
    fmi3_status(status, "an FMI 3.0 function");
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes::new(data);
    let mut world = World::default();
    let mut calls = 0;
    while !bytes.is_empty() && calls < MAX_CALLS {
        if bytes.byte().is_multiple_of(2) {
            fmi2_call(&mut world, &mut bytes);
        } else {
            fmi3_call(&mut world, &mut bytes);
        }
        calls += 1;
    }
    // Free whatever is left, through the version it belongs to (a leak would be reported).
    for (handle, _) in std::mem::take(&mut world.fmi2) {
        fmi2FreeInstance(handle as fmi2Component);
    }
    for (handle, _) in std::mem::take(&mut world.fmi3) {
        fmi3FreeInstance(handle as *mut c_void);
    }
});
