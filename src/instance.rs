//! One FMU instance in safe Rust, for any `Model`: the FMI 2.0 call-state machine, the variable
//! values, time, FMU states and logging. The ABI layer converts pointers and calls the `Slave`
//! methods; this file is the one place where the call-state rules live.

use crate::fmu::Model;
use crate::state_blob;
use crate::stepping::TIME_TOLERANCE;
use crate::variables::{lookup, Causality, Initial, VarType, Variability, Variable};

/// FMI 2.0 status codes (the numeric values of `fmi2Status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// A failed call: its status and a message (the ABI prefixes the function name).
#[derive(Clone, Debug, PartialEq)]
pub struct FmiError {
    pub status: Status,
    pub message: String,
}

pub type FmiResult<T> = Result<T, FmiError>;

fn error<T>(message: impl Into<String>) -> FmiResult<T> {
    Err(FmiError {
        status: Status::Error,
        message: message.into(),
    })
}

/// The states of the FMI 2.0 co-simulation state machine that these FMUs can be in. They never
/// return fmi2Pending or fmi2Discard, so stepInProgress/stepFailed/stepCanceled do not occur; a
/// refused call (fmi2Error) changes nothing, so the instance stays in its state rather than
/// entering the standard's `error` state; a caught panic makes it Fatal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Fatal,
}

impl Phase {
    pub const ALL: [Phase; 5] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::Terminated,
        Phase::Fatal,
    ];
}

/// Every phase in which the instance can still be used (all but Fatal).
const USABLE: &[Phase] = &[
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::Terminated,
];

/// The phases in which values may be set at all.
const SETTABLE: &[Phase] = &[
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
];

/// Log categories declared in every model description.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logStatusError", "errors and fatal errors (always logged)"),
    ("logStatusWarning", "warnings"),
    ("logCalls", "the name of every FMI function called"),
];

/// Receives (status, category, message); built by the ABI layer around the C logger.
pub type Logger = Box<dyn Fn(Status, &str, &str)>;

/// Everything an FMU state holds: enough to continue bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot<S> {
    pub phase: Phase,
    /// One value per table row (calculated rows are 0 and unused).
    pub values: Vec<f64>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub sim: Option<S>,
}

/// A single fmi2DoStep may integrate at most this many sub-steps (about an hour of CPU time).
const MAX_SUB_STEPS_PER_CALL: u64 = 100_000_000_000;

/// What the ABI layer needs of an instance, whatever its model.
pub trait Slave {
    fn log(&self, status: Status, category: &str, message: &str);
    /// Whether a `logCalls` trace would be printed (to skip formatting it otherwise).
    fn traces_calls(&self) -> bool;
    /// The instance became unusable (a panic was caught at the boundary).
    fn mark_fatal(&mut self);
    fn phase(&self) -> Phase;
    fn require_usable(&self) -> FmiResult<()>;
    /// The phases in which the fmi2Get*Status functions may be called.
    fn require_step_status(&self) -> FmiResult<()>;
    fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> FmiResult<()>;
    fn setup_experiment(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
        tolerance: Option<f64>,
    ) -> FmiResult<()>;
    fn enter_initialization_mode(&mut self) -> FmiResult<()>;
    fn exit_initialization_mode(&mut self) -> FmiResult<()>;
    fn terminate(&mut self) -> FmiResult<()>;
    fn reset(&mut self) -> FmiResult<()>;
    fn get_real(&self, value_reference: u32) -> FmiResult<f64>;
    fn get_integer(&self, value_reference: u32) -> FmiResult<i32>;
    fn get_boolean(&self, value_reference: u32) -> FmiResult<bool>;
    fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> FmiResult<()>;
    fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()>;
    fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()>;
    /// No model has String variables: refused in the wrong state, and for any reference.
    fn set_strings(&mut self, refs: &[u32]) -> FmiResult<()>;
    fn do_step(&mut self, communication_point: f64, step_size: f64) -> FmiResult<()>;
    /// The time reached by the last fmi2DoStep (the start time before the first).
    fn time(&self) -> f64;
    fn last_successful_time(&self) -> FmiResult<f64>;
    /// Store the current state as an FMU state; returns its handle. `existing` is overwritten
    /// if it is a handle of this instance.
    fn save_state(&mut self, existing: usize) -> FmiResult<usize>;
    fn restore_state(&mut self, handle: usize) -> FmiResult<()>;
    /// Free a state; false if the handle is not one of this instance's.
    fn free_state(&mut self, handle: usize) -> FmiResult<bool>;
    fn serialize_state(&self, handle: usize) -> FmiResult<Vec<u8>>;
    fn deserialize_state(&mut self, blob: &[u8], existing: usize) -> FmiResult<usize>;
    fn saved_state_count(&self) -> usize;
}

pub struct Instance<M: Model> {
    name: String,
    logger: Option<Logger>,
    /// Debug logging per entry of LOG_CATEGORIES (errors are logged regardless).
    enabled_categories: [bool; LOG_CATEGORIES.len()],
    phase: Phase,
    /// One value per table row: parameters, inputs and the start values of states.
    values: Vec<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    sim: Option<M::Sim>,
    /// FMU states handed out by fmi2GetFMUstate / fmi2DeSerializeFMUstate; their addresses are
    /// the handles, checked against this list before use. Boxed so that addresses stay put when
    /// the Vec grows.
    #[allow(clippy::vec_box)]
    saved_states: Vec<Box<Snapshot<M::State>>>,
}

fn start_values(table: &[Variable]) -> Vec<f64> {
    table.iter().map(Variable::start_value).collect()
}

/// Every stored value against the table's limits, then the model's own checks.
fn validate<M: Model>(values: &[f64]) -> Result<(), String> {
    for (v, &value) in M::INFO.variables.iter().zip(values) {
        if v.is_stored() {
            v.check_value(value)?;
        }
    }
    M::check(values)
}

/// Every output finite for these values and this simulator (None: before initialization)?
fn check_outputs<M: Model>(
    values: &[f64],
    sim: Option<&M::Sim>,
    start_time: f64,
) -> Result<(), String> {
    for (index, v) in M::INFO.variables.iter().enumerate() {
        if v.causality == Causality::Output {
            let value = M::output(sim, values, start_time, index);
            if !value.is_finite() {
                return Err(format!("output {} would be {value}", v.name));
            }
        }
    }
    Ok(())
}

impl<M: Model> Instance<M> {
    pub fn new(name: String, logger: Option<Logger>, logging_on: bool) -> Instance<M> {
        Instance {
            name,
            logger,
            enabled_categories: [logging_on; LOG_CATEGORIES.len()],
            phase: Phase::Instantiated,
            values: start_values(M::INFO.variables),
            start_time: 0.0,
            stop_time: None,
            sim: None,
            saved_states: Vec::new(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn values(&self) -> &[f64] {
        &self.values
    }

    fn require(&self, allowed: &[Phase]) -> FmiResult<()> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else if self.phase == Phase::Fatal {
            Err(FmiError {
                status: Status::Fatal,
                message: "the instance is in state Fatal after an earlier fatal error; only fmi2FreeInstance is allowed".into(),
            })
        } else {
            error(format!(
                "not allowed in state {:?} (allowed in: {})",
                self.phase,
                allowed
                    .iter()
                    .map(|p| format!("{p:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        }
    }

    /// The value at table row `index`.
    fn value(&self, index: usize) -> f64 {
        let v = &M::INFO.variables[index];
        let is_state = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        if v.causality == Causality::Output && (!is_state || self.sim.is_some()) {
            M::output(self.sim.as_ref(), &self.values, self.start_time, index)
        } else {
            self.values[index]
        }
    }

    fn row(&self, value_reference: u32, var_type: VarType) -> FmiResult<usize> {
        self.require(USABLE)?;
        lookup(M::INFO.variables, value_reference, var_type).or_else(error)
    }

    /// May this variable be set in the current phase (FMI 2.0 §4.2.4 state table, plus inputs in
    /// Instantiated as fmpy's start_values do, DESIGN §4.13)?
    fn check_settable(&self, var: &Variable) -> FmiResult<()> {
        let settable = match self.phase {
            Phase::Instantiated | Phase::InitializationMode => {
                var.initial == Some(Initial::Exact) || var.causality == Causality::Input
            }
            Phase::StepComplete => {
                var.causality == Causality::Input
                    || (var.causality == Causality::Parameter
                        && var.variability == Variability::Tunable)
            }
            _ => {
                self.require(&[
                    Phase::Instantiated,
                    Phase::InitializationMode,
                    Phase::StepComplete,
                ])?;
                false
            }
        };
        if settable {
            return Ok(());
        }
        let why = match (var.causality, var.initial) {
            (Causality::Output, Some(Initial::Calculated)) => "it is a calculated output".to_string(),
            (Causality::Output, _) => format!(
                "it is an output whose start value (the initial condition) can only be set before fmi2ExitInitializationMode; now in state {:?}",
                self.phase
            ),
            _ => format!(
                "it is a {:?} parameter and the instance is in state {:?}",
                var.variability, self.phase
            ),
        };
        error(format!("cannot set {}: {why}", var.name))
    }

    /// Set several values at once: all are checked first, so a refused call changes nothing.
    fn set_values(
        &mut self,
        refs: &[u32],
        values: impl Iterator<Item = Result<f64, String>>,
        var_type: VarType,
    ) -> FmiResult<()> {
        self.require(SETTABLE)?;
        let mut next = self.values.clone();
        for (&vr, value) in refs.iter().zip(values) {
            let index = self.row(vr, var_type)?;
            let var = &M::INFO.variables[index];
            self.check_settable(var)?;
            let value = value
                .map_err(|e| format!("{} {e}", var.name))
                .or_else(error)?;
            var.check_value(value).or_else(error)?;
            next[index] = value;
        }
        // Values that pass their limits can still overflow together (e.g. damping times speed).
        check_outputs::<M>(&next, self.sim.as_ref(), self.start_time)
            .map_err(|e| format!("refused: {e} with these values"))
            .or_else(error)?;
        let changed = next
            .iter()
            .zip(&self.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        if changed {
            if let Some(sim) = &mut self.sim {
                M::update(sim, &next);
            }
            self.values = next;
        }
        Ok(())
    }

    fn snapshot(&self) -> FmiResult<Snapshot<M::State>> {
        self.require(USABLE)?;
        Ok(Snapshot {
            phase: self.phase,
            values: self.values.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            sim: self.sim.as_ref().map(M::state),
        })
    }

    fn restore(&mut self, snapshot: &Snapshot<M::State>) -> FmiResult<()> {
        self.require(USABLE)?;
        validate::<M>(&snapshot.values).or_else(error)?;
        self.sim = snapshot.sim.map(|state| {
            M::restore(
                self.sim.take(),
                &snapshot.values,
                snapshot.start_time,
                state,
            )
        });
        self.phase = snapshot.phase;
        self.values.clone_from(&snapshot.values);
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        Ok(())
    }

    fn store(&mut self, existing: usize, snapshot: Snapshot<M::State>) -> usize {
        if let Some(slot) = self.find_mut(existing) {
            *slot = snapshot;
            return existing;
        }
        let boxed = Box::new(snapshot);
        let handle = &*boxed as *const Snapshot<M::State> as usize;
        self.saved_states.push(boxed);
        handle
    }

    fn find(&self, handle: usize) -> FmiResult<&Snapshot<M::State>> {
        self.require(USABLE)?;
        if handle == 0 {
            return error("FMUstate is NULL");
        }
        self.saved_states
            .iter()
            .map(|b| &**b)
            .find(|s| *s as *const Snapshot<M::State> as usize == handle)
            .map_or_else(
                || error("FMUstate was not created by this instance, or was already freed"),
                Ok,
            )
    }

    fn find_mut(&mut self, handle: usize) -> Option<&mut Snapshot<M::State>> {
        self.saved_states
            .iter_mut()
            .map(|b| &mut **b)
            .find(|s| *s as *const Snapshot<M::State> as usize == handle)
    }
}

impl<M: Model> Slave for Instance<M> {
    /// Log a message; errors always, the rest only with debug logging on for its category.
    fn log(&self, status: Status, category: &str, message: &str) {
        let Some(logger) = &self.logger else { return };
        let always = matches!(status, Status::Error | Status::Fatal);
        let enabled = LOG_CATEGORIES
            .iter()
            .position(|(name, _)| *name == category)
            .is_some_and(|i| self.enabled_categories[i]);
        if always || enabled {
            logger(status, category, message);
        }
    }

    fn traces_calls(&self) -> bool {
        self.logger.is_some() && self.enabled_categories[2]
    }

    fn mark_fatal(&mut self) {
        self.phase = Phase::Fatal;
    }

    fn phase(&self) -> Phase {
        self.phase
    }

    fn require_usable(&self) -> FmiResult<()> {
        self.require(USABLE)
    }

    fn require_step_status(&self) -> FmiResult<()> {
        self.require(&[Phase::StepComplete, Phase::Terminated])
    }

    /// FMI 2.0: with no categories, `logging_on` applies to all of them; otherwise to those listed.
    fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> FmiResult<()> {
        self.require(USABLE)?;
        let mut enabled = self.enabled_categories;
        if categories.is_empty() {
            enabled = [logging_on; LOG_CATEGORIES.len()];
        }
        for category in categories {
            match LOG_CATEGORIES.iter().position(|(name, _)| name == category) {
                Some(i) => enabled[i] = logging_on,
                None => {
                    let known: Vec<_> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return error(format!(
                        "unknown log category \"{category}\" (known: {})",
                        known.join(", ")
                    ));
                }
            }
        }
        self.enabled_categories = enabled;
        Ok(())
    }

    fn setup_experiment(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
        tolerance: Option<f64>,
    ) -> FmiResult<()> {
        self.require(&[Phase::Instantiated])?;
        if !start_time.is_finite() {
            return error(format!("startTime must be finite, got {start_time}"));
        }
        if let Some(stop) = stop_time {
            if stop.is_nan() || stop < start_time {
                return error(format!(
                    "stopTime {stop} must be finite and not before startTime {start_time}"
                ));
            }
        }
        if let Some(tolerance) = tolerance {
            if tolerance.is_nan() || tolerance <= 0.0 {
                return error(format!("tolerance must be positive, got {tolerance}"));
            }
            // The sub-step is fixed by a parameter; a tolerance does not change it.
        }
        self.start_time = start_time;
        self.stop_time = stop_time.filter(|s| s.is_finite());
        Ok(())
    }

    fn enter_initialization_mode(&mut self) -> FmiResult<()> {
        self.require(&[Phase::Instantiated])?;
        self.phase = Phase::InitializationMode;
        Ok(())
    }

    fn exit_initialization_mode(&mut self) -> FmiResult<()> {
        self.require(&[Phase::InitializationMode])?;
        validate::<M>(&self.values).or_else(error)?;
        let sim = M::start(&self.values, self.start_time);
        check_outputs::<M>(&self.values, Some(&sim), self.start_time)
            .map_err(|e| format!("{e} with these values and start time"))
            .or_else(error)?;
        self.sim = Some(sim);
        self.phase = Phase::StepComplete;
        Ok(())
    }

    fn terminate(&mut self) -> FmiResult<()> {
        self.require(&[Phase::StepComplete])?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// Back to the just-instantiated state: start values, time, no solver. Logging settings and
    /// FMU states handed out earlier survive (they belong to the master).
    fn reset(&mut self) -> FmiResult<()> {
        self.require(USABLE)?;
        self.phase = Phase::Instantiated;
        self.values = start_values(M::INFO.variables);
        self.start_time = 0.0;
        self.stop_time = None;
        self.sim = None;
        Ok(())
    }

    /// Reading is allowed in every usable state, also Instantiated (masters read right after
    /// setting, DESIGN §4.13).
    fn get_real(&self, value_reference: u32) -> FmiResult<f64> {
        Ok(self.value(self.row(value_reference, VarType::Real)?))
    }

    fn get_integer(&self, value_reference: u32) -> FmiResult<i32> {
        Ok(self.value(self.row(value_reference, VarType::Integer)?) as i32)
    }

    fn get_boolean(&self, value_reference: u32) -> FmiResult<bool> {
        Ok(self.value(self.row(value_reference, VarType::Boolean)?) != 0.0)
    }

    fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> FmiResult<()> {
        self.set_values(refs, values.iter().map(|&x| Ok(x)), VarType::Real)
    }

    fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()> {
        self.set_values(refs, values.iter().map(|&i| Ok(i as f64)), VarType::Integer)
    }

    fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()> {
        let flags = values.iter().map(|&value| match value {
            0 | 1 => Ok(value as f64),
            other => Err(format!(
                "must be fmi2False (0) or fmi2True (1), got {other}"
            )),
        });
        self.set_values(refs, flags, VarType::Boolean)
    }

    fn set_strings(&mut self, refs: &[u32]) -> FmiResult<()> {
        self.require(SETTABLE)?;
        match refs.first() {
            Some(r) => error(format!(
                "value reference {r}: this model has no String variables"
            )),
            None => Ok(()),
        }
    }

    fn do_step(&mut self, communication_point: f64, step_size: f64) -> FmiResult<()> {
        self.require(&[Phase::StepComplete])?;
        let sim = self.sim.as_mut().expect("StepComplete has a simulator");
        let now = M::time(sim);
        if !step_size.is_finite() || step_size <= 0.0 {
            return error(format!(
                "communicationStepSize must be positive and finite, got {step_size}"
            ));
        }
        if !communication_point.is_finite()
            || (communication_point - now).abs() > TIME_TOLERANCE * now.abs().max(1.0)
        {
            return error(format!(
                "currentCommunicationPoint {communication_point} does not match the instance time {now}"
            ));
        }
        let target_time = communication_point + step_size;
        if let Some(stop) = self.stop_time {
            if target_time > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                return error(format!(
                    "the step would end at {target_time}, after stopTime {stop} set in fmi2SetupExperiment"
                ));
            }
        }
        let sub_steps = M::sub_steps_to(sim, target_time);
        if sub_steps > MAX_SUB_STEPS_PER_CALL {
            return error(format!(
                "communicationStepSize {step_size} needs {sub_steps} sub-steps; at most {MAX_SUB_STEPS_PER_CALL} per call"
            ));
        }
        let before = M::state(sim);
        M::advance(sim, target_time);
        if !M::is_finite(sim) {
            let values = &self.values;
            let start_time = self.start_time;
            self.sim = self
                .sim
                .take()
                .map(|s| M::restore(Some(s), values, start_time, before));
            return error(format!(
                "the state became non-finite between t = {now} and t = {target_time}; the instance keeps the state at t = {now}"
            ));
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.sim.as_ref().map_or(self.start_time, M::time)
    }

    fn last_successful_time(&self) -> FmiResult<f64> {
        self.require(&[Phase::StepComplete, Phase::Terminated])?;
        Ok(self.time())
    }

    fn save_state(&mut self, existing: usize) -> FmiResult<usize> {
        let snapshot = self.snapshot()?;
        Ok(self.store(existing, snapshot))
    }

    fn restore_state(&mut self, handle: usize) -> FmiResult<()> {
        let snapshot = self.find(handle)?.clone();
        self.restore(&snapshot)
    }

    fn free_state(&mut self, handle: usize) -> FmiResult<bool> {
        self.require(USABLE)?;
        let before = self.saved_states.len();
        self.saved_states
            .retain(|s| &**s as *const Snapshot<M::State> as usize != handle);
        Ok(self.saved_states.len() != before)
    }

    fn serialize_state(&self, handle: usize) -> FmiResult<Vec<u8>> {
        Ok(state_blob::serialize::<M>(self.find(handle)?))
    }

    fn deserialize_state(&mut self, blob: &[u8], existing: usize) -> FmiResult<usize> {
        self.require(USABLE)?;
        let snapshot = state_blob::deserialize::<M>(blob).or_else(error)?;
        validate::<M>(&snapshot.values).or_else(error)?;
        // Build what the state would be, to refuse one that cannot go on.
        let sim = snapshot
            .sim
            .map(|state| M::restore(None, &snapshot.values, snapshot.start_time, state));
        check_outputs::<M>(&snapshot.values, sim.as_ref(), snapshot.start_time)
            .map_err(|e| format!("the serialized state is unusable: {e}"))
            .or_else(error)?;
        if let (Some(sim), Some(stop)) = (&sim, snapshot.stop_time) {
            if M::time(sim) > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                return error(format!(
                    "the serialized state's time {} is after its stop time {stop}",
                    M::time(sim)
                ));
            }
        }
        Ok(self.store(existing, snapshot))
    }

    fn saved_state_count(&self) -> usize {
        self.saved_states.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear_pair::{GearPair, XI};

    fn stepping() -> Instance<GearPair> {
        let mut instance = Instance::new("test".into(), None, false);
        instance.setup_experiment(0.0, None, None).unwrap();
        instance.enter_initialization_mode().unwrap();
        instance.exit_initialization_mode().unwrap();
        instance
    }

    #[test]
    fn the_state_machine_refuses_out_of_order_calls() {
        let mut instance = Instance::<GearPair>::new("test".into(), None, false);
        assert!(instance.do_step(0.0, 1.0).is_err());
        assert!(instance.exit_initialization_mode().is_err());
        instance.enter_initialization_mode().unwrap();
        assert!(instance.setup_experiment(0.0, None, None).is_err());
        instance.exit_initialization_mode().unwrap();
        assert!(instance.enter_initialization_mode().is_err());
        instance.do_step(0.0, 1.0).unwrap();
        instance.terminate().unwrap();
        assert!(instance.terminate().is_err());
        assert!(instance.do_step(1.0, 1.0).is_err());
        instance.reset().unwrap();
        assert_eq!(instance.phase(), Phase::Instantiated);
    }

    #[test]
    fn refused_sets_change_nothing() {
        let mut instance = stepping();
        let before = instance.values().to_vec();
        // xi (tunable) is fine, omega (fixed) is not: the whole call is refused.
        let err = instance.set_reals(&[1, 6], &[0.2, 2.0]).unwrap_err();
        assert!(err.message.contains("omega"), "{}", err.message);
        assert_eq!(instance.values(), before);
        assert!(instance.set_reals(&[1], &[f64::NAN]).is_err());
        assert!(instance.set_reals(&[3], &[-0.1]).is_err());
        assert!(
            instance.set_reals(&[14], &[1.0]).is_err(),
            "a is calculated"
        );
        assert!(
            instance.set_reals(&[12], &[1.0]).is_err(),
            "x only before init"
        );
        assert_eq!(instance.values(), before);
        instance.set_reals(&[1], &[0.2]).unwrap();
        assert_eq!(instance.values()[XI], 0.2);
    }

    #[test]
    fn outputs_satisfy_the_equation_of_motion() {
        let mut instance = stepping();
        instance.do_step(0.0, 3.7).unwrap();
        let get = |vr| instance.get_real(vr).unwrap();
        let (a, mesh_force) = (get(14), get(15));
        let (fm, fh, omega, phi) = (get(4), get(5), get(6), get(7));
        let t = instance.time();
        let load = fm + fh * omega.powi(2) * (omega * t + phi).sin();
        assert!(
            (a + mesh_force - load).abs() < 1e-12,
            "{a} + {mesh_force} != {load}"
        );
    }

    #[test]
    fn states_restore_exactly_and_handles_are_checked() {
        let mut instance = stepping();
        instance.do_step(0.0, 10.0).unwrap();
        let handle = instance.save_state(0).unwrap();
        instance.do_step(10.0, 5.0).unwrap();
        let x_after = instance.get_real(12).unwrap();
        instance.restore_state(handle).unwrap();
        assert_eq!(instance.time(), 10.0);
        instance.do_step(10.0, 5.0).unwrap();
        assert_eq!(instance.get_real(12).unwrap().to_bits(), x_after.to_bits());
        assert!(instance.restore_state(handle + 8).is_err());
        assert_eq!(instance.save_state(handle).unwrap(), handle);
        assert_eq!(instance.saved_state_count(), 1);
        assert!(instance.free_state(handle).unwrap());
        assert!(!instance.free_state(handle).unwrap());
    }

    #[test]
    fn step_size_and_time_are_checked() {
        let mut instance = stepping();
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(instance.do_step(0.0, bad).is_err(), "{bad}");
        }
        assert!(instance.do_step(0.5, 1.0).is_err());
        instance.do_step(0.0, 1.0).unwrap();
        assert!(instance.do_step(0.0, 1.0).is_err());
        instance.do_step(1.0 + 1e-12, 1.0).unwrap();
    }
}
