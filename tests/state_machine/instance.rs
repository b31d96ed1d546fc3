//! The two FMI versions behind one set of calls, for the sequence runner: each returns the
//! function's name (for the checks of what it logged) and its status, and what it wrote.

use crate::common::fmi2::Fmu;
use crate::common::fmi3::Fmu3;
use crate::common::known::Observation;
use crate::common::reference::{rule_of, Interface, State};
use crate::common::variables::{Model, Version};
use gearpair::core::variables::VarType;
use gearpair::ffi::{fmi2, fmi3};
use std::ffi::c_void;
use std::ptr::{null, null_mut};

/// An instance handle or an FMU state handle.
pub type Handle = *mut c_void;

pub enum Instance {
    V2(Fmu),
    V3(Fmu3),
}

/// A call's function name and status.
pub type Called = (String, i32);

/// What an event update reported: (discrete states need update, terminate, nominals changed,
/// states changed, next event time defined) and nextEventTime.
#[derive(Clone, Copy, Debug)]
pub struct Update {
    pub flags: [u8; 5],
    pub next: f64,
}

/// fmi3DoStep's outputs (FMI 2.0: none, the time read afterwards).
#[derive(Clone, Copy, Debug)]
pub struct StepOut {
    pub event_handling_needed: u8,
    pub terminate: u8,
    pub early_return: u8,
    pub last_successful_time: f64,
}

/// Which Model Exchange vector.
#[derive(Clone, Copy, Debug)]
pub enum Vector {
    ContinuousStates,
    Derivatives,
    EventIndicators,
    Nominals,
}

fn out<T>(value: &mut T, null: bool) -> *mut T {
    if null {
        null_mut()
    } else {
        value
    }
}

impl Instance {
    pub fn new(version: Version, model: Model, interface: Interface) -> Instance {
        match version {
            Version::Fmi2 => Instance::V2(Fmu::of(model, interface)),
            Version::Fmi3 => Instance::V3(Fmu3::new(model, interface)),
        }
    }

    pub fn version(&self) -> Version {
        match self {
            Instance::V2(_) => Version::Fmi2,
            Instance::V3(_) => Version::Fmi3,
        }
    }

    pub fn c(&self) -> Handle {
        match self {
            Instance::V2(f) => f.c,
            Instance::V3(f) => f.c,
        }
    }

    pub fn model(&self) -> Model {
        match self {
            Instance::V2(f) => f.model,
            Instance::V3(f) => f.model,
        }
    }

    pub fn messages(&self) -> Vec<(i32, String, String)> {
        match self {
            Instance::V2(f) => f.log.lock().unwrap().clone(),
            Instance::V3(f) => f.messages(),
        }
    }

    fn name(&self, fmi2: &str, fmi3: &str) -> String {
        match self {
            Instance::V2(_) => fmi2.to_string(),
            Instance::V3(_) => fmi3.to_string(),
        }
    }

    // ---- values

    /// fmiXSet<ty>: `values` (n of them, which may differ from the references for FMI 3.0).
    pub fn set(&self, ty: VarType, refs: &[u32], values: &[f64]) -> Called {
        let (c, n) = (self.c(), refs.len());
        let ints: Vec<i32> = values.iter().map(|&v| v as i32).collect();
        // SAFETY: arrays of at least the announced lengths.
        unsafe {
            match (self, ty) {
                (Instance::V2(_), VarType::Real) => (
                    "fmi2SetReal".into(),
                    fmi2::fmi2SetReal(c, refs.as_ptr(), n, values.as_ptr()),
                ),
                (Instance::V2(_), VarType::Integer) => (
                    "fmi2SetInteger".into(),
                    fmi2::fmi2SetInteger(c, refs.as_ptr(), n, ints.as_ptr()),
                ),
                (Instance::V2(_), _) => (
                    "fmi2SetBoolean".into(),
                    fmi2::fmi2SetBoolean(c, refs.as_ptr(), n, ints.as_ptr()),
                ),
                (Instance::V3(_), VarType::Real) => (
                    "fmi3SetFloat64".into(),
                    fmi3::fmi3SetFloat64(c, refs.as_ptr(), n, values.as_ptr(), values.len()),
                ),
                (Instance::V3(_), VarType::Integer) => (
                    "fmi3SetInt32".into(),
                    fmi3::fmi3SetInt32(c, refs.as_ptr(), n, ints.as_ptr(), ints.len()),
                ),
                (Instance::V3(_), VarType::Boolean) => {
                    let bytes: Vec<u8> = values.iter().map(|&v| v as u8).collect();
                    (
                        "fmi3SetBoolean".into(),
                        fmi3::fmi3SetBoolean(c, refs.as_ptr(), n, bytes.as_ptr(), bytes.len()),
                    )
                }
                (Instance::V3(_), VarType::UInt64) => {
                    let wide: Vec<u64> = values
                        .iter()
                        .map(|&v| if v.is_nan() { u64::MAX } else { v as u64 })
                        .collect();
                    (
                        "fmi3SetUInt64".into(),
                        fmi3::fmi3SetUInt64(c, refs.as_ptr(), n, wide.as_ptr(), wide.len()),
                    )
                }
            }
        }
    }

    /// fmiXGet<ty> of `refs` into n values.
    pub fn get(&self, ty: VarType, refs: &[u32], n: usize) -> (String, i32, Vec<f64>) {
        let c = self.c();
        let mut reals = vec![f64::NAN; n.max(1)];
        let mut ints = vec![i32::MIN; n.max(1)];
        let mut bytes = vec![7u8; n.max(1)];
        let mut wide = vec![u64::MAX; n.max(1)];
        let (r, k) = (refs.as_ptr(), refs.len());
        // SAFETY: arrays of at least the announced lengths.
        let (name, status, values): (&str, i32, Vec<f64>) = unsafe {
            match (self, ty) {
                (Instance::V2(_), VarType::Real) => (
                    "fmi2GetReal",
                    fmi2::fmi2GetReal(c, r, k, reals.as_mut_ptr()),
                    reals,
                ),
                (Instance::V2(_), VarType::Integer) => {
                    let s = fmi2::fmi2GetInteger(c, r, k, ints.as_mut_ptr());
                    (
                        "fmi2GetInteger",
                        s,
                        ints.iter().map(|&i| i as f64).collect(),
                    )
                }
                (Instance::V2(_), _) => {
                    let s = fmi2::fmi2GetBoolean(c, r, k, ints.as_mut_ptr());
                    (
                        "fmi2GetBoolean",
                        s,
                        ints.iter().map(|&i| i as f64).collect(),
                    )
                }
                (Instance::V3(_), VarType::Real) => (
                    "fmi3GetFloat64",
                    fmi3::fmi3GetFloat64(c, r, k, reals.as_mut_ptr(), n),
                    reals,
                ),
                (Instance::V3(_), VarType::Integer) => {
                    let s = fmi3::fmi3GetInt32(c, r, k, ints.as_mut_ptr(), n);
                    ("fmi3GetInt32", s, ints.iter().map(|&i| i as f64).collect())
                }
                (Instance::V3(_), VarType::Boolean) => {
                    let s = fmi3::fmi3GetBoolean(c, r, k, bytes.as_mut_ptr(), n);
                    (
                        "fmi3GetBoolean",
                        s,
                        bytes.iter().map(|&b| b as f64).collect(),
                    )
                }
                (Instance::V3(_), VarType::UInt64) => {
                    let s = fmi3::fmi3GetUInt64(c, r, k, wide.as_mut_ptr(), n);
                    ("fmi3GetUInt64", s, wide.iter().map(|&u| u as f64).collect())
                }
            }
        };
        (name.into(), status, values[..n].to_vec())
    }

    /// fmiXSetString of n strings (these models have none).
    pub fn set_strings(&self, n: usize) -> Called {
        let (refs, strings) = (vec![1u32; n], vec![c"text".as_ptr(); n]);
        // SAFETY: arrays of the announced lengths.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2SetString".into(),
                    fmi2::fmi2SetString(f.c, refs.as_ptr(), n, strings.as_ptr()),
                ),
                Instance::V3(f) => (
                    "fmi3SetString".into(),
                    fmi3::fmi3SetString(f.c, refs.as_ptr(), n, strings.as_ptr(), n),
                ),
            }
        }
    }

    pub fn get_strings(&self, refs: &[u32]) -> Called {
        let mut strings = vec![null(); refs.len()];
        let (r, n) = (refs.as_ptr(), refs.len());
        // SAFETY: arrays of the announced lengths.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2GetString".into(),
                    fmi2::fmi2GetString(f.c, r, n, strings.as_mut_ptr()),
                ),
                Instance::V3(f) => (
                    "fmi3GetString".into(),
                    fmi3::fmi3GetString(f.c, r, n, strings.as_mut_ptr(), n),
                ),
            }
        }
    }

    // ---- the run

    /// FMI 3.0: fmi3EnterInitializationMode with the experiment; FMI 2.0: fmi2SetupExperiment.
    pub fn experiment(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Called {
        let (t, s) = (tolerance.unwrap_or(f64::NAN), stop.unwrap_or(f64::NAN));
        match self {
            Instance::V2(f) => (
                "fmi2SetupExperiment".into(),
                fmi2::fmi2SetupExperiment(
                    f.c,
                    tolerance.is_some() as i32,
                    t,
                    start,
                    stop.is_some() as i32,
                    s,
                ),
            ),
            Instance::V3(f) => (
                "fmi3EnterInitializationMode".into(),
                fmi3::fmi3EnterInitializationMode(
                    f.c,
                    tolerance.is_some() as u8,
                    t,
                    start,
                    stop.is_some() as u8,
                    s,
                ),
            ),
        }
    }

    pub fn simple(&self, function: &str) -> Called {
        let c = self.c();
        let status = match (self, function) {
            (Instance::V2(_), "EnterInitializationMode") => fmi2::fmi2EnterInitializationMode(c),
            (Instance::V2(_), "ExitInitializationMode") => fmi2::fmi2ExitInitializationMode(c),
            (Instance::V2(_), "Terminate") => fmi2::fmi2Terminate(c),
            (Instance::V2(_), "Reset") => fmi2::fmi2Reset(c),
            (Instance::V2(_), "EnterEventMode") => fmi2::fmi2EnterEventMode(c),
            (Instance::V2(_), "EnterContinuousTimeMode") => fmi2::fmi2EnterContinuousTimeMode(c),
            (Instance::V3(_), "ExitInitializationMode") => fmi3::fmi3ExitInitializationMode(c),
            (Instance::V3(_), "Terminate") => fmi3::fmi3Terminate(c),
            (Instance::V3(_), "Reset") => fmi3::fmi3Reset(c),
            (Instance::V3(_), "EnterEventMode") => fmi3::fmi3EnterEventMode(c),
            (Instance::V3(_), "EnterContinuousTimeMode") => fmi3::fmi3EnterContinuousTimeMode(c),
            (Instance::V3(_), "EnterStepMode") => fmi3::fmi3EnterStepMode(c),
            (Instance::V3(_), "EnterConfigurationMode") => fmi3::fmi3EnterConfigurationMode(c),
            (Instance::V3(_), "ExitConfigurationMode") => fmi3::fmi3ExitConfigurationMode(c),
            (Instance::V3(_), "EvaluateDiscreteStates") => fmi3::fmi3EvaluateDiscreteStates(c),
            (_, other) => panic!("no call {other} in FMI {:?}", self.version()),
        };
        (format!("{}{function}", self.version().prefix()), status)
    }

    /// fmi2NewDiscreteStates / fmi3UpdateDiscreteStates, with NULL out-pointers if `null`.
    pub fn update(&self, null: bool) -> (String, i32, Update) {
        let mut update = Update {
            flags: [7; 5],
            next: f64::NAN,
        };
        let status = match self {
            Instance::V2(f) => {
                let mut info = fmi2::fmi2EventInfo::default();
                // SAFETY: NULL or a valid out-pointer.
                let status = unsafe { fmi2::fmi2NewDiscreteStates(f.c, out(&mut info, null)) };
                if !null {
                    update.flags = [
                        info.newDiscreteStatesNeeded,
                        info.terminateSimulation,
                        info.nominalsOfContinuousStatesChanged,
                        info.valuesOfContinuousStatesChanged,
                        info.nextEventTimeDefined,
                    ]
                    .map(|b| b as u8);
                    update.next = info.nextEventTime;
                }
                status
            }
            Instance::V3(f) => {
                let [a, b, c, d, e] = &mut update.flags;
                // SAFETY: NULL or valid out-pointers.
                unsafe {
                    fmi3::fmi3UpdateDiscreteStates(
                        f.c,
                        out(a, null),
                        out(b, null),
                        out(c, null),
                        out(d, null),
                        out(e, null),
                        out(&mut update.next, null),
                    )
                }
            }
        };
        (
            self.name("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
            status,
            update,
        )
    }

    /// fmiXCompletedIntegratorStep: the status, enterEventMode and terminateSimulation.
    pub fn completed_step(&self, null: bool, no_prior: u8) -> (String, i32, [u8; 2]) {
        let (mut enter, mut terminate) = (7u8, 7u8);
        let status = match self {
            Instance::V2(f) => {
                let (mut e, mut t) = (7, 7);
                // SAFETY: NULL or valid out-pointers.
                let status = unsafe {
                    fmi2::fmi2CompletedIntegratorStep(
                        f.c,
                        no_prior as i32,
                        out(&mut e, null),
                        &mut t,
                    )
                };
                (enter, terminate) = (e as u8, t as u8);
                status
            }
            // SAFETY: NULL or valid out-pointers.
            Instance::V3(f) => unsafe {
                fmi3::fmi3CompletedIntegratorStep(
                    f.c,
                    no_prior,
                    out(&mut enter, null),
                    &mut terminate,
                )
            },
        };
        (
            self.name("fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep"),
            status,
            [enter, terminate],
        )
    }

    pub fn set_time(&self, t: f64) -> Called {
        match self {
            Instance::V2(f) => ("fmi2SetTime".into(), fmi2::fmi2SetTime(f.c, t)),
            Instance::V3(f) => ("fmi3SetTime".into(), fmi3::fmi3SetTime(f.c, t)),
        }
    }

    /// fmiXSetContinuousStates of the first n of `x` (NULL if `null`).
    pub fn set_states(&self, x: &[f64], n: usize, is_null: bool) -> Called {
        let pointer = if is_null { null() } else { x.as_ptr() };
        // SAFETY: NULL or an array of at least n values.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2SetContinuousStates".into(),
                    fmi2::fmi2SetContinuousStates(f.c, pointer, n),
                ),
                Instance::V3(f) => (
                    "fmi3SetContinuousStates".into(),
                    fmi3::fmi3SetContinuousStates(f.c, pointer, n),
                ),
            }
        }
    }

    /// A Model Exchange vector of n values (NULL if `null`).
    pub fn get_vector(&self, which: Vector, n: usize, null: bool) -> (String, i32, Vec<f64>) {
        let mut values = vec![f64::NAN; n.max(1)];
        let pointer = if null {
            null_mut()
        } else {
            values.as_mut_ptr()
        };
        let c = self.c();
        // SAFETY: NULL or an array of at least n values.
        let (name, status) = unsafe {
            match (self, which) {
                (Instance::V2(_), Vector::ContinuousStates) => (
                    "fmi2GetContinuousStates",
                    fmi2::fmi2GetContinuousStates(c, pointer, n),
                ),
                (Instance::V2(_), Vector::Derivatives) => (
                    "fmi2GetDerivatives",
                    fmi2::fmi2GetDerivatives(c, pointer, n),
                ),
                (Instance::V2(_), Vector::EventIndicators) => (
                    "fmi2GetEventIndicators",
                    fmi2::fmi2GetEventIndicators(c, pointer, n),
                ),
                (Instance::V2(_), Vector::Nominals) => (
                    "fmi2GetNominalsOfContinuousStates",
                    fmi2::fmi2GetNominalsOfContinuousStates(c, pointer, n),
                ),
                (Instance::V3(_), Vector::ContinuousStates) => (
                    "fmi3GetContinuousStates",
                    fmi3::fmi3GetContinuousStates(c, pointer, n),
                ),
                (Instance::V3(_), Vector::Derivatives) => (
                    "fmi3GetContinuousStateDerivatives",
                    fmi3::fmi3GetContinuousStateDerivatives(c, pointer, n),
                ),
                (Instance::V3(_), Vector::EventIndicators) => (
                    "fmi3GetEventIndicators",
                    fmi3::fmi3GetEventIndicators(c, pointer, n),
                ),
                (Instance::V3(_), Vector::Nominals) => (
                    "fmi3GetNominalsOfContinuousStates",
                    fmi3::fmi3GetNominalsOfContinuousStates(c, pointer, n),
                ),
            }
        };
        values.truncate(n);
        (name.into(), status, values)
    }

    /// fmiXDoStep(point, h); FMI 2.0 has no outputs but its time.
    pub fn do_step(&self, point: f64, h: f64, no_prior: u8) -> (String, i32, StepOut) {
        let mut step = StepOut {
            event_handling_needed: 7,
            terminate: 7,
            early_return: 7,
            last_successful_time: f64::NAN,
        };
        let status = match self {
            Instance::V2(f) => fmi2::fmi2DoStep(f.c, point, h, no_prior as i32),
            Instance::V3(f) => {
                let s = &mut step;
                // SAFETY: valid out-pointers.
                unsafe {
                    fmi3::fmi3DoStep(
                        f.c,
                        point,
                        h,
                        no_prior,
                        &mut s.event_handling_needed,
                        &mut s.terminate,
                        &mut s.early_return,
                        &mut s.last_successful_time,
                    )
                }
            }
        };
        (self.name("fmi2DoStep", "fmi3DoStep"), status, step)
    }

    // ---- FMU states

    pub fn get_state(&self, handle: &mut Handle) -> Called {
        // SAFETY: a valid out-pointer.
        unsafe {
            match self {
                Instance::V2(f) => ("fmi2GetFMUstate".into(), fmi2::fmi2GetFMUstate(f.c, handle)),
                Instance::V3(f) => ("fmi3GetFMUState".into(), fmi3::fmi3GetFMUState(f.c, handle)),
            }
        }
    }

    pub fn set_state(&self, handle: Handle) -> Called {
        match self {
            Instance::V2(f) => ("fmi2SetFMUstate".into(), fmi2::fmi2SetFMUstate(f.c, handle)),
            Instance::V3(f) => ("fmi3SetFMUState".into(), fmi3::fmi3SetFMUState(f.c, handle)),
        }
    }

    pub fn free_state(&self, handle: &mut Handle) -> Called {
        // SAFETY: a valid pointer to a handle.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2FreeFMUstate".into(),
                    fmi2::fmi2FreeFMUstate(f.c, handle),
                ),
                Instance::V3(f) => (
                    "fmi3FreeFMUState".into(),
                    fmi3::fmi3FreeFMUState(f.c, handle),
                ),
            }
        }
    }

    pub fn state_size(&self, handle: Handle, size: &mut usize) -> Called {
        // SAFETY: a valid out-pointer.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2SerializedFMUstateSize".into(),
                    fmi2::fmi2SerializedFMUstateSize(f.c, handle, size),
                ),
                Instance::V3(f) => (
                    "fmi3SerializedFMUStateSize".into(),
                    fmi3::fmi3SerializedFMUStateSize(f.c, handle, size),
                ),
            }
        }
    }

    pub fn serialize(&self, handle: Handle, buffer: &mut [u8]) -> Called {
        let (p, n) = (buffer.as_mut_ptr(), buffer.len());
        // SAFETY: a buffer of the announced length.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2SerializeFMUstate".into(),
                    fmi2::fmi2SerializeFMUstate(f.c, handle, p.cast(), n),
                ),
                Instance::V3(f) => (
                    "fmi3SerializeFMUState".into(),
                    fmi3::fmi3SerializeFMUState(f.c, handle, p, n),
                ),
            }
        }
    }

    pub fn deserialize(&self, bytes: &[u8], handle: &mut Handle) -> Called {
        let (p, n) = (bytes.as_ptr(), bytes.len());
        // SAFETY: a blob of the announced length and a valid out-pointer.
        unsafe {
            match self {
                Instance::V2(f) => (
                    "fmi2DeSerializeFMUstate".into(),
                    fmi2::fmi2DeSerializeFMUstate(f.c, p.cast(), n, handle),
                ),
                Instance::V3(f) => (
                    "fmi3DeserializeFMUState".into(),
                    fmi3::fmi3DeserializeFMUState(f.c, p, n, handle),
                ),
            }
        }
    }

    /// A new FMU state, serialized (for blobs of other instances).
    pub fn serialized(&self) -> Vec<u8> {
        match self {
            Instance::V2(f) => crate::common::blob::bytes(&f.serialized_state()),
            Instance::V3(f) => f.serialized(),
        }
    }

    // ---- reading everything

    /// Every scalar variable by row, the arrays, and the Model Exchange vectors where `state`
    /// allows reading them.
    pub fn observe(&self, state: State, interface: Interface) -> Observation {
        let (model, version) = (self.model(), self.version());
        let mut rows = vec![f64::NAN; model.info.variables.len()];
        for ty in [
            VarType::Real,
            VarType::Integer,
            VarType::Boolean,
            VarType::UInt64,
        ] {
            let refs = model.refs(version, ty);
            if refs.is_empty() {
                continue;
            }
            let (name, status, values) = self.get(ty, &refs, refs.len());
            assert_eq!(
                status,
                0,
                "{name}: reading every value: {:?}",
                self.messages().last()
            );
            for (vr, value) in refs.iter().zip(values) {
                rows[model
                    .info
                    .variables
                    .iter()
                    .position(|v| v.value_reference == *vr)
                    .unwrap()] = value;
            }
        }
        let arrays = match self {
            Instance::V2(_) => Vec::new(),
            Instance::V3(f) => model
                .arrays()
                .iter()
                .map(|a| {
                    let n = f.values_in(&[a.value_reference]);
                    let ty = a.start.var_type();
                    let (name, status, values) = self.get(ty, &[a.value_reference], n);
                    assert_eq!(status, 0, "{name} {}", a.name);
                    values
                })
                .collect(),
        };
        let time = match self {
            Instance::V3(f) => f.time(),
            Instance::V2(_)
                if !interface.is_me() && matches!(state, State::Step | State::Terminated) =>
            {
                let mut t = f64::NAN;
                // SAFETY: a valid out-pointer.
                assert_eq!(
                    unsafe {
                        fmi2::fmi2GetRealStatus(self.c(), fmi2::fmi2LastSuccessfulTime, &mut t)
                    },
                    0
                );
                t
            }
            Instance::V2(_) => f64::NAN,
        };
        let read = |which: Vector, function: &str, n: usize| {
            let allowed = interface.is_me()
                && rule_of(version, &format!("{}{function}", version.prefix()))
                    .states
                    .contains(&state);
            allowed.then(|| {
                let (name, status, values) = self.get_vector(which, n, false);
                assert_eq!(status, 0, "{name}: {:?}", self.messages().last());
                values
            })
        };
        let (nx, ni) = (model.nx(), model.ni());
        let derivatives = if version == Version::Fmi2 {
            "GetDerivatives"
        } else {
            "GetContinuousStateDerivatives"
        };
        Observation {
            model,
            time,
            rows,
            arrays,
            x: read(Vector::ContinuousStates, "GetContinuousStates", nx),
            z: read(Vector::EventIndicators, "GetEventIndicators", ni),
            dx: read(Vector::Derivatives, derivatives, nx),
            nominal: read(Vector::Nominals, "GetNominalsOfContinuousStates", nx),
        }
    }
}
