//! An FMI 2.0 instance of any served model, driven through the exported C functions, with a
//! logger that records every message.

use crate::common::reference::{fmi2_rule, Interface, State};
use crate::common::variables::{legal, Kind, Model, Version};
use crate::common::Log;
use gearpair::core::variables::VarType;
use gearpair::ffi::fmi2::*;
use std::ffi::{c_void, CStr, CString};
use std::ptr::null_mut;

/// The logger, defined with the fixed arguments that the FMU passes ("%s" and one string).
extern "C" fn record(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    message: fmi2String,
) {
    // SAFETY: env is the &Log passed to fmi2Instantiate; the strings are NUL-terminated.
    let (log, category, format, message) = unsafe {
        (
            &*(env as *const Log),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(format).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    assert_eq!(
        format, "%s",
        "messages must be passed as an argument, never as the format"
    );
    log.lock().unwrap().push((status, category, message));
}

pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
    pub model: Model,
    pub interface: Interface,
    callbacks: Box<fmi2CallbackFunctions>,
}

impl Fmu {
    /// Instantiate with this GUID (the instance may be NULL; `model` is then the first one).
    pub fn instantiate_with(guid: &str, fmu_type: fmi2Type) -> Fmu {
        let log: Box<Log> = Box::default();
        // SAFETY (x86_64 System V and AArch64 Linux): a variadic call passes the first six
        // integer/pointer arguments exactly as a fixed-argument call does, so a logger defined
        // with those six fixed arguments receives them correctly (fmpy does the same in Python).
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
            >(record)
        };
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const Log as *mut c_void,
        });
        let name = CString::new("test instance").unwrap();
        let c_guid = CString::new(guid).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmu_type,
                c_guid.as_ptr(),
                c"file:///tmp/Gear%20Pair/resources".as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        let model = crate::common::variables::models_of(Version::Fmi2)
            .find(|m| m.guid() == guid)
            .unwrap_or(Model::named("GearPair"));
        let interface = if fmu_type == fmi2ModelExchange {
            Interface::Me
        } else {
            crate::common::reference::CS
        };
        Fmu {
            c,
            log,
            model,
            interface,
            callbacks,
        }
    }

    pub fn of(model: Model, interface: Interface) -> Fmu {
        let fmu_type = if interface.is_me() {
            fmi2ModelExchange
        } else {
            fmi2CoSimulation
        };
        let fmu = Fmu::instantiate_with(model.guid(), fmu_type);
        assert!(!fmu.c.is_null(), "{model:?} {interface:?}");
        fmu
    }

    /// A GearPair Co-Simulation instance.
    pub fn new() -> Fmu {
        Fmu::of(Model::named("GearPair"), crate::common::reference::CS)
    }

    /// A GearPair Co-Simulation instance with these Real values, initialized.
    pub fn stepping(params: &[(u32, f64)]) -> Fmu {
        let fmu = Fmu::new();
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        for &(vr, value) in params {
            assert_eq!(fmu.set_real(vr, value), 0);
        }
        assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
        fmu
    }

    pub fn set_real(&self, vr: u32, value: f64) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { fmi2SetReal(self.c, &vr, 1, &value) }
    }

    pub fn real(&self, vr: u32) -> f64 {
        let mut value = f64::NAN;
        // SAFETY: one value reference and one slot.
        assert_eq!(unsafe { fmi2GetReal(self.c, &vr, 1, &mut value) }, 0);
        value
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        fmi2DoStep(self.c, t, h, 1)
    }

    /// fmi2LastSuccessfulTime.
    pub fn time(&self) -> f64 {
        let mut t = f64::NAN;
        // SAFETY: a valid out-pointer.
        let status = unsafe { fmi2GetRealStatus(self.c, fmi2LastSuccessfulTime, &mut t) };
        assert_eq!(status, 0, "fmi2GetRealStatus: {}", self.last_error_any());
        t
    }

    pub fn last_error(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last()
            .map(|(status, _, message)| {
                assert_eq!(*status, 3, "logged as fmi2Error: {message}");
                message.clone()
            })
            .unwrap_or_default()
    }

    /// The last logged message, whatever its status.
    pub fn last_error_any(&self) -> String {
        let log = self.log.lock().unwrap();
        log.last().map(|(_, _, m)| m.clone()).unwrap_or_default()
    }

    pub fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    pub fn callbacks(&self) -> &fmi2CallbackFunctions {
        &self.callbacks
    }

    /// GearPair's x, v and lyapunov as bits.
    pub fn bits(&self) -> [u64; 3] {
        use crate::common::gear_pair::{LYAPUNOV, V, X};
        [X, V, LYAPUNOV].map(|vr| self.real(vr).to_bits())
    }

    /// Every variable's value as bits (Reals, then Integers, then Booleans): for checking that
    /// a refused call changed nothing.
    pub fn all_values(&self) -> Vec<u64> {
        let [reals, ints, bools] = [VarType::Real, VarType::Integer, VarType::Boolean]
            .map(|ty| self.model.refs(Version::Fmi2, ty));
        let mut r = vec![f64::NAN; reals.len()];
        let mut i = vec![i32::MIN; ints.len()];
        let mut b = vec![i32::MIN; bools.len()];
        // SAFETY: arrays of the announced lengths.
        let statuses = unsafe {
            [
                fmi2GetReal(self.c, reals.as_ptr(), reals.len(), r.as_mut_ptr()),
                fmi2GetInteger(self.c, ints.as_ptr(), ints.len(), i.as_mut_ptr()),
                fmi2GetBoolean(self.c, bools.as_ptr(), bools.len(), b.as_mut_ptr()),
            ]
        };
        assert_eq!(
            statuses,
            [0; 3],
            "reading every value: {}",
            self.last_error_any()
        );
        let mut bits: Vec<u64> = r.iter().map(|v| v.to_bits()).collect();
        bits.extend(i.iter().chain(&b).map(|&v| v as u64));
        bits
    }

    /// Everything that can be read in `state`, as bits: every variable, and in Model Exchange
    /// the continuous states, event indicators, derivatives and nominals where allowed.
    pub fn observe(&self, state: State) -> Vec<u64> {
        let mut bits = self.all_values();
        if !self.interface.is_me() {
            return bits;
        }
        let (nx, ni) = (self.model.nx(), self.model.ni());
        let readable = |function: &str| fmi2_rule(function).states.contains(&state);
        type Get = unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status;
        let vectors: [(&str, usize, Get); 4] = [
            ("fmi2GetContinuousStates", nx, fmi2GetContinuousStates),
            ("fmi2GetEventIndicators", ni, fmi2GetEventIndicators),
            ("fmi2GetDerivatives", nx, fmi2GetDerivatives),
            (
                "fmi2GetNominalsOfContinuousStates",
                nx,
                fmi2GetNominalsOfContinuousStates,
            ),
        ];
        for (function, n, get) in vectors {
            if readable(function) {
                let mut values = vec![f64::NAN; n];
                // SAFETY: an array of the announced length.
                let status = unsafe { get(self.c, values.as_mut_ptr(), n) };
                assert_eq!(status, 0, "{function}: {}", self.last_error_any());
                bits.extend(values.iter().map(|v| v.to_bits()));
            }
        }
        bits
    }

    /// A serialized FMU state of the current instance.
    pub fn serialized_state(&self) -> Vec<std::ffi::c_char> {
        let mut state: fmi2FMUstate = null_mut();
        let mut size = 0;
        // SAFETY: valid out-pointers and a buffer of the announced size.
        unsafe {
            assert_eq!(fmi2GetFMUstate(self.c, &mut state), 0);
            assert_eq!(fmi2SerializedFMUstateSize(self.c, state, &mut size), 0);
            let mut blob = vec![0; size];
            assert_eq!(
                fmi2SerializeFMUstate(self.c, state, blob.as_mut_ptr(), size),
                0
            );
            assert_eq!(fmi2FreeFMUstate(self.c, &mut state), 0);
            blob
        }
    }

    /// fmi2DeSerializeFMUstate of these bytes: the status and the new state.
    pub fn deserialize(&self, blob: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut state = null_mut();
        // SAFETY: a blob of the announced length and a valid out-pointer.
        let status = unsafe {
            fmi2DeSerializeFMUstate(self.c, blob.as_ptr().cast(), blob.len(), &mut state)
        };
        (status, state)
    }

    pub fn continuous_states(&self) -> Vec<f64> {
        let mut x = vec![f64::NAN; self.model.nx()];
        // SAFETY: an array of the announced length.
        let status = unsafe { fmi2GetContinuousStates(self.c, x.as_mut_ptr(), x.len()) };
        assert_eq!(
            status,
            0,
            "fmi2GetContinuousStates: {}",
            self.last_error_any()
        );
        x
    }

    pub fn new_discrete_states(&self) -> (fmi2Status, fmi2EventInfo) {
        let mut info = fmi2EventInfo::default();
        // SAFETY: a valid out-pointer.
        let status = unsafe { fmi2NewDiscreteStates(self.c, &mut info) };
        (status, info)
    }

    /// fmi2CompletedIntegratorStep: the status and enterEventMode.
    pub fn completed_integrator_step(&self) -> (fmi2Status, fmi2Boolean) {
        let (mut enter, mut terminate) = (-1, -1);
        // SAFETY: valid out-pointers.
        let status = unsafe { fmi2CompletedIntegratorStep(self.c, 1, &mut enter, &mut terminate) };
        (status, enter)
    }

    /// An instance of `model` brought into `state` by legal calls, with a non-trivial motion:
    /// the initial conditions (outputs with a start value) set off their start values; in Model
    /// Exchange the states then set off the initial ones at t = step, in Co-Simulation one step
    /// of step/4 taken.
    pub fn prepared(model: Model, interface: Interface, state: State) -> Fmu {
        let fmu = Fmu::of(model, interface);
        let c = fmu.c;
        let ok = |status: fmi2Status, what: &str| {
            assert_eq!(
                status,
                0,
                "preparing {model:?} {interface:?} {state:?}: {what}: {}",
                fmu.last_error_any()
            )
        };
        ok(
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, model.stop()),
            "setup",
        );
        if state == State::Instantiated {
            return fmu;
        }
        ok(
            fmi2EnterInitializationMode(c),
            "fmi2EnterInitializationMode",
        );
        let (refs, values) = initial_conditions(model);
        // SAFETY: arrays of the announced lengths.
        ok(
            unsafe { fmi2SetReal(c, refs.as_ptr(), refs.len(), values.as_ptr()) },
            "the initial conditions",
        );
        if state == State::Initialization {
            return fmu;
        }
        ok(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
        if interface.is_me() {
            ok(fmu.new_discrete_states().0, "fmi2NewDiscreteStates");
            ok(
                fmi2EnterContinuousTimeMode(c),
                "fmi2EnterContinuousTimeMode",
            );
            ok(fmi2SetTime(c, model.step()), "fmi2SetTime");
            let x = moved(&fmu.continuous_states());
            // SAFETY: an array of the announced length.
            let status = unsafe { fmi2SetContinuousStates(c, x.as_ptr(), x.len()) };
            ok(status, "fmi2SetContinuousStates");
            ok(
                fmu.completed_integrator_step().0,
                "fmi2CompletedIntegratorStep",
            );
        } else {
            // A quarter of the default communication step: cheap, and off the models' grids.
            ok(fmu.step(0.0, model.step() / 4.0), "fmi2DoStep");
        }
        match state {
            State::Event => {
                ok(fmi2EnterEventMode(c), "fmi2EnterEventMode");
                ok(fmu.new_discrete_states().0, "fmi2NewDiscreteStates");
            }
            State::Terminated => ok(fmi2Terminate(c), "fmi2Terminate"),
            _ => {}
        }
        fmu
    }

    /// A legal call in `state` succeeds (after a refused one).
    pub fn still_usable(&self, state: State) -> Result<(), String> {
        let c = self.c;
        let statuses = match state {
            State::Instantiated => vec![(
                "fmi2EnterInitializationMode",
                fmi2EnterInitializationMode(c),
            )],
            State::Initialization => {
                vec![("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c))]
            }
            State::Event => vec![
                ("fmi2NewDiscreteStates", self.new_discrete_states().0),
                (
                    "fmi2EnterContinuousTimeMode",
                    fmi2EnterContinuousTimeMode(c),
                ),
            ],
            State::Continuous => vec![
                ("fmi2SetTime", fmi2SetTime(c, 1.5 * self.model.step())),
                (
                    "fmi2CompletedIntegratorStep",
                    self.completed_integrator_step().0,
                ),
            ],
            State::Step => vec![("fmi2DoStep", self.step(self.time(), self.model.step()))],
            State::Terminated => vec![
                ("fmi2Reset", fmi2Reset(c)),
                (
                    "fmi2EnterInitializationMode",
                    fmi2EnterInitializationMode(c),
                ),
            ],
            State::Configuration => unreachable!("FMI 2.0 has no Configuration Mode"),
        };
        match statuses.iter().find(|(_, s)| *s != 0) {
            None => Ok(()),
            Some((what, status)) => Err(format!(
                "not usable afterwards: {what} returned {status}: {}",
                self.last_error_any()
            )),
        }
    }
}

/// The initial conditions (the outputs with a start value) off their start values.
pub fn initial_conditions(model: Model) -> (Vec<u32>, Vec<f64>) {
    model
        .of_kind(Version::Fmi2, Kind::ExactOutput)
        .iter()
        .map(|v| (v.value_reference, legal(v)))
        .unzip()
}

/// Continuous states of the importer's own near `x`.
pub fn moved(x: &[f64]) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, value)| value + 0.01 * (i + 1) as f64)
        .collect()
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // c is NULL or a live instance, freed once.
        fmi2FreeInstance(self.c);
    }
}
