//! An FMI 3.0 instance of any served model, driven through the exported C functions, with a
//! logger that records every message.

use crate::common::fmi2::{initial_conditions, moved};
use crate::common::reference::{fmi3_rule, Interface, State};
use crate::common::variables::{Kind, Model, Version};
use crate::common::Log;
use gearpair::core::variables::VarType;
use gearpair::ffi::fmi3::*;
use std::ffi::{c_void, CStr, CString};
use std::ptr::{null, null_mut};

pub const OK: fmi3Status = 0;
pub const ERROR: fmi3Status = 3;
pub const FATAL: fmi3Status = 4;

pub unsafe extern "C" fn record(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    let text = |p: fmi3String| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings that live during the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    // SAFETY: env is the &Log given at instantiation; it outlives the instance.
    let log = unsafe { &*(env as *const Log) };
    log.lock()
        .unwrap()
        .push((status, text(category), text(message)));
}

/// fmi3DoStep's outputs.
#[derive(Clone, Copy, Debug)]
pub struct StepResult {
    pub status: fmi3Status,
    pub event_handling_needed: u8,
    pub terminate: u8,
    pub early_return: u8,
    pub last_successful_time: f64,
}

pub struct Fmu3 {
    pub c: fmi3Instance,
    pub log: Box<Log>,
    pub model: Model,
    pub interface: Interface,
}

/// An instance that must exist: instantiation did not fail.
fn made(fmu: Fmu3) -> Fmu3 {
    assert!(
        !fmu.c.is_null(),
        "{:?} {:?}: {:?}",
        fmu.model,
        fmu.interface,
        fmu.log.lock().unwrap()
    );
    fmu
}

impl Fmu3 {
    /// Instantiate with these raw flags: (visible, eventModeUsed, earlyReturnAllowed) for
    /// Co-Simulation (the instance may be NULL).
    pub fn raw(model: Model, interface: Interface, flags: [u8; 3]) -> Fmu3 {
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as *mut c_void;
        let token = CString::new(model.token()).unwrap();
        let name = c"test instance".as_ptr();
        // SAFETY: valid strings; the logger's environment outlives the instance.
        let c = unsafe {
            if interface.is_me() {
                fmi3InstantiateModelExchange(
                    name,
                    token.as_ptr(),
                    null(),
                    flags[0],
                    0,
                    env,
                    Some(record),
                )
            } else {
                fmi3InstantiateCoSimulation(
                    name,
                    token.as_ptr(),
                    c"/tmp/Gear Pair/resources/".as_ptr(),
                    flags[0],
                    0,
                    flags[1],
                    flags[2],
                    null(),
                    0,
                    env,
                    Some(record),
                    None,
                )
            }
        };
        Fmu3 {
            c,
            log,
            model,
            interface,
        }
    }

    pub fn new(model: Model, interface: Interface) -> Fmu3 {
        let flags = [
            0,
            interface.event_mode() as u8,
            interface.early_return() as u8,
        ];
        made(Fmu3::raw(model, interface, flags))
    }

    pub fn messages(&self) -> Vec<(fmi3Status, String, String)> {
        self.log.lock().unwrap().clone()
    }

    pub fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    pub fn last_message(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last().map(|(_, _, m)| m.clone()).unwrap_or_default()
    }

    pub fn f64(&self, vr: u32) -> f64 {
        let mut value = f64::NAN;
        // SAFETY: one value reference and one slot.
        let status = unsafe { fmi3GetFloat64(self.c, &vr, 1, &mut value, 1) };
        assert_eq!(status, OK, "reading {vr}: {}", self.last_message());
        value
    }

    pub fn u64(&self, vr: u32) -> u64 {
        let mut value = 0;
        // SAFETY: one value reference and one slot.
        let status = unsafe { fmi3GetUInt64(self.c, &vr, 1, &mut value, 1) };
        assert_eq!(status, OK, "reading {vr}: {}", self.last_message());
        value
    }

    pub fn time(&self) -> f64 {
        self.f64(0)
    }

    pub fn set_f64(&self, vr: u32, value: f64) -> fmi3Status {
        // SAFETY: one value reference and one value.
        unsafe { fmi3SetFloat64(self.c, &vr, 1, &value, 1) }
    }

    pub fn step(&self, t: f64, h: f64) -> StepResult {
        let (mut event, mut terminate, mut early) = (7, 7, 7);
        let mut last = f64::NAN;
        // SAFETY: valid out-pointers.
        let status = unsafe {
            fmi3DoStep(
                self.c,
                t,
                h,
                0,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        StepResult {
            status,
            event_handling_needed: event,
            terminate,
            early_return: early,
            last_successful_time: last,
        }
    }

    /// fmi3UpdateDiscreteStates: the status, the five flags and nextEventTime.
    pub fn update(&self) -> (fmi3Status, [u8; 5], f64) {
        let mut flags = [7u8; 5];
        let mut next = f64::NAN;
        let [a, b, c, d, e] = &mut flags;
        // SAFETY: valid out-pointers.
        let status = unsafe { fmi3UpdateDiscreteStates(self.c, a, b, c, d, e, &mut next) };
        (status, flags, next)
    }

    pub fn continuous_states(&self) -> Vec<f64> {
        let mut x = vec![f64::NAN; self.model.nx()];
        // SAFETY: an array of the announced length.
        let status = unsafe { fmi3GetContinuousStates(self.c, x.as_mut_ptr(), x.len()) };
        assert_eq!(status, OK, "{}", self.last_message());
        x
    }

    pub fn completed_integrator_step(&self) -> fmi3Status {
        let (mut enter, mut terminate) = (7, 7);
        // SAFETY: valid out-pointers.
        unsafe { fmi3CompletedIntegratorStep(self.c, 1, &mut enter, &mut terminate) }
    }

    /// A new FMU state of this instance.
    pub fn state(&self) -> fmi3FMUState {
        let mut state = null_mut();
        // SAFETY: a valid out-pointer.
        assert_eq!(unsafe { fmi3GetFMUState(self.c, &mut state) }, OK);
        state
    }

    /// An FMU state, serialized.
    pub fn serialized_of(&self, state: fmi3FMUState) -> Vec<u8> {
        let mut size = 0;
        // SAFETY: a valid out-pointer and a buffer of the announced size.
        unsafe {
            assert_eq!(fmi3SerializedFMUStateSize(self.c, state, &mut size), OK);
            let mut blob = vec![0u8; size];
            assert_eq!(
                fmi3SerializeFMUState(self.c, state, blob.as_mut_ptr(), size),
                OK
            );
            blob
        }
    }

    /// The current state, serialized.
    pub fn serialized(&self) -> Vec<u8> {
        let mut state = self.state();
        let blob = self.serialized_of(state);
        // SAFETY: a state of this instance.
        assert_eq!(unsafe { fmi3FreeFMUState(self.c, &mut state) }, OK);
        blob
    }

    /// `blob` deserialized into a state of this instance and restored (the state then freed):
    /// the first status that is not OK, or OK.
    pub fn restore_serialized(&self, blob: &[u8]) -> fmi3Status {
        let mut state = null_mut();
        // SAFETY: a blob of the announced length, a valid out-pointer, and then a state of this
        // instance.
        unsafe {
            let status = fmi3DeserializeFMUState(self.c, blob.as_ptr(), blob.len(), &mut state);
            if status != OK {
                return status;
            }
            let status = fmi3SetFMUState(self.c, state);
            assert_eq!(fmi3FreeFMUState(self.c, &mut state), OK);
            status
        }
    }

    /// The number of values these value references hold (arrays count their elements).
    pub fn values_in(&self, refs: &[u32]) -> usize {
        refs.iter()
            .map(|&vr| match self.model.var(vr) {
                Some(v) => v
                    .dimensions
                    .iter()
                    .map(|&size| self.u64(size) as usize)
                    .product(),
                None => 1,
            })
            .sum()
    }

    /// Everything that can be read in `state`, as bits: every variable of every type (`time`
    /// and arrays with all their elements), and in Model Exchange the numbers of states and
    /// indicators and, where the standard allows reading them, the states, indicators,
    /// derivatives and nominals.
    pub fn observe(&self, state: State) -> Vec<u64> {
        let c = self.c;
        // The scalars of each type, then the arrays of that type.
        let with_arrays = |ty: VarType| {
            let mut refs = self.model.refs(Version::Fmi3, ty);
            refs.extend(
                self.model
                    .arrays()
                    .iter()
                    .filter(|v| v.start.var_type() == ty)
                    .map(|v| v.value_reference),
            );
            refs
        };
        let mut reals = vec![0u32];
        reals.extend(with_arrays(VarType::Real));
        let [ints, bools, u64s] =
            [VarType::Integer, VarType::Boolean, VarType::UInt64].map(with_arrays);
        let n_reals = self.values_in(&reals);
        let mut real_values = vec![f64::NAN; n_reals];
        let mut int_values = vec![i32::MIN; self.values_in(&ints)];
        let mut bool_values = vec![7u8; self.values_in(&bools)];
        let mut u64_values = vec![u64::MAX; self.values_in(&u64s)];
        // SAFETY: arrays of the announced lengths.
        let statuses = unsafe {
            [
                fmi3GetFloat64(
                    c,
                    reals.as_ptr(),
                    reals.len(),
                    real_values.as_mut_ptr(),
                    n_reals,
                ),
                fmi3GetInt32(
                    c,
                    ints.as_ptr(),
                    ints.len(),
                    int_values.as_mut_ptr(),
                    int_values.len(),
                ),
                fmi3GetBoolean(
                    c,
                    bools.as_ptr(),
                    bools.len(),
                    bool_values.as_mut_ptr(),
                    bool_values.len(),
                ),
                fmi3GetUInt64(
                    c,
                    u64s.as_ptr(),
                    u64s.len(),
                    u64_values.as_mut_ptr(),
                    u64_values.len(),
                ),
            ]
        };
        assert_eq!(
            statuses,
            [OK; 4],
            "reading every variable in {state:?}: {}",
            self.last_message()
        );
        let mut bits: Vec<u64> = real_values.iter().map(|v| v.to_bits()).collect();
        bits.extend(int_values.iter().map(|&i| i as u64));
        bits.extend(bool_values.iter().map(|&b| b as u64));
        bits.extend(u64_values);
        if !self.interface.is_me() {
            return bits;
        }
        let (mut nx, mut ni) = (usize::MAX, usize::MAX);
        // SAFETY: valid out-pointers.
        unsafe {
            assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut nx), OK);
            assert_eq!(fmi3GetNumberOfEventIndicators(c, &mut ni), OK);
        }
        assert_eq!((nx, ni), (self.model.nx(), self.model.ni()));
        bits.extend([nx as u64, ni as u64]);
        if fmi3_rule("fmi3GetContinuousStates").states.contains(&state) {
            let vectors: [(
                usize,
                unsafe extern "C" fn(fmi3Instance, *mut f64, usize) -> fmi3Status,
            ); 4] = [
                (nx, fmi3GetContinuousStates),
                (nx, fmi3GetContinuousStateDerivatives),
                (ni, fmi3GetEventIndicators),
                (nx, fmi3GetNominalsOfContinuousStates),
            ];
            for (n, get) in vectors {
                let mut values = vec![f64::NAN; n];
                // SAFETY: an array of the announced length.
                let status = unsafe { get(c, values.as_mut_ptr(), n) };
                assert_eq!(
                    status,
                    OK,
                    "reading the vectors in {state:?}: {}",
                    self.last_message()
                );
                bits.extend(values.iter().map(|v| v.to_bits()));
            }
        }
        bits
    }

    /// An instance of `model` brought into `state` by legal calls, with a non-trivial motion:
    /// structural parameters set in Configuration Mode (to `configured`), the initial
    /// conditions set off their start values; in Model Exchange the states then set off the
    /// initial ones at t = step, in Co-Simulation one step of step/4 taken.
    pub fn prepared(model: Model, interface: Interface, state: State) -> Fmu3 {
        assert!(
            state.reachable(Version::Fmi3, model, interface),
            "{model:?} {interface:?} {state:?}"
        );
        let f = Fmu3::new(model, interface);
        let c = f.c;
        let ok = |status: fmi3Status, what: &str| {
            assert_eq!(
                status,
                OK,
                "preparing {model:?} {interface:?} {state:?}: {what}: {}",
                f.last_message()
            );
        };
        if state == State::Instantiated {
            return f;
        }
        if model.has_structural_parameters() {
            ok(fmi3EnterConfigurationMode(c), "fmi3EnterConfigurationMode");
            if state == State::Configuration {
                return f;
            }
            for v in model.of_kind(Version::Fmi3, Kind::StructuralParameter) {
                let value = configured(v);
                // SAFETY: one value reference and one value.
                ok(
                    unsafe { fmi3SetUInt64(c, &v.value_reference, 1, &value, 1) },
                    v.name,
                );
            }
            ok(fmi3ExitConfigurationMode(c), "fmi3ExitConfigurationMode");
        }
        ok(
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, model.stop()),
            "fmi3EnterInitializationMode",
        );
        let (refs, values) = initial_conditions(model);
        // SAFETY: arrays of the announced lengths.
        ok(
            unsafe { fmi3SetFloat64(c, refs.as_ptr(), refs.len(), values.as_ptr(), values.len()) },
            "the initial conditions",
        );
        if state == State::Initialization {
            return f;
        }
        ok(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");
        if interface.is_me() {
            ok(f.update().0, "fmi3UpdateDiscreteStates");
            ok(
                fmi3EnterContinuousTimeMode(c),
                "fmi3EnterContinuousTimeMode",
            );
            ok(fmi3SetTime(c, model.step()), "fmi3SetTime");
            let x = moved(&f.continuous_states());
            // SAFETY: an array of the announced length.
            ok(
                unsafe { fmi3SetContinuousStates(c, x.as_ptr(), x.len()) },
                "fmi3SetContinuousStates",
            );
            ok(f.completed_integrator_step(), "fmi3CompletedIntegratorStep");
        } else {
            if interface.event_mode() {
                ok(f.update().0, "fmi3UpdateDiscreteStates");
                ok(fmi3EnterStepMode(c), "fmi3EnterStepMode");
            }
            // A quarter of the default communication step: cheap, and off the models' grids.
            ok(f.step(0.0, model.step() / 4.0).status, "fmi3DoStep");
        }
        match state {
            State::Event => {
                ok(fmi3EnterEventMode(c), "fmi3EnterEventMode");
                ok(f.update().0, "fmi3UpdateDiscreteStates");
            }
            State::Terminated => ok(fmi3Terminate(c), "fmi3Terminate"),
            _ => {}
        }
        f
    }

    /// A legal call in `state` succeeds (after a refused one).
    pub fn still_usable(&self, state: State) -> Result<(), String> {
        let c = self.c;
        let step = self.model.step();
        let enter = || fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, self.model.stop());
        let statuses: Vec<(&str, fmi3Status)> = match state {
            State::Instantiated => vec![("fmi3EnterInitializationMode", enter())],
            State::Configuration => {
                vec![("fmi3ExitConfigurationMode", fmi3ExitConfigurationMode(c))]
            }
            State::Initialization => {
                vec![("fmi3ExitInitializationMode", fmi3ExitInitializationMode(c))]
            }
            State::Event => {
                let update = self.update().0;
                let leave = if self.interface.is_me() {
                    fmi3EnterContinuousTimeMode(c)
                } else {
                    fmi3EnterStepMode(c)
                };
                vec![
                    ("fmi3UpdateDiscreteStates", update),
                    ("leaving Event Mode", leave),
                ]
            }
            State::Continuous => {
                let t = fmi3SetTime(c, self.time() + step / 2.0);
                let mut dx = vec![0.0; self.model.nx()];
                // SAFETY: an array of the announced length.
                let d = unsafe { fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), dx.len()) };
                vec![
                    ("fmi3SetTime", t),
                    ("fmi3GetContinuousStateDerivatives", d),
                    (
                        "fmi3CompletedIntegratorStep",
                        self.completed_integrator_step(),
                    ),
                ]
            }
            // Half a step: `prepared` stepped a quarter, and the stop time may be one step
            // (GearPairEnsemble's default experiment is one step).
            State::Step => vec![("fmi3DoStep", self.step(self.time(), step / 2.0).status)],
            State::Terminated => vec![
                ("fmi3Reset", fmi3Reset(c)),
                ("fmi3EnterInitializationMode", enter()),
            ],
        };
        match statuses.iter().find(|(_, s)| *s != OK) {
            None => Ok(()),
            Some((what, status)) => Err(format!(
                "not usable afterwards: {what} returned {status}: {}",
                self.last_message()
            )),
        }
    }
}

/// The value `prepared` gives a structural parameter in Configuration Mode: small (arrays of a
/// few elements), other than its start value, and a divisor of the default stepsPerPeriod (200:
/// GearPairEnsemble's samplesPerPeriod must divide it).
pub fn configured(v: &gearpair::core::variables::Variable) -> u64 {
    let value = v.min.unwrap_or(0.0).max(1.0) + 4.0;
    assert_eq!(
        200.0 % value,
        0.0,
        "{}: a divisor of the default stepsPerPeriod",
        v.name
    );
    assert!(
        v.check_value(value).is_ok() && value != v.start_value(),
        "{}",
        v.name
    );
    value as u64
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        fmi3FreeInstance(self.c);
    }
}
