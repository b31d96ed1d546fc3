//! One FMU instance in safe Rust: the FMI 2.0 call-state machine, the variable values, time,
//! FMU states and logging. The ABI layer converts pointers and calls these methods.

use crate::model::{Params, Region};
use crate::solver::{Settings, Solver, SolverState};
use crate::variables::{self, Causality, Initial, Start, VarId, VarType, Variability};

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

/// The states of the FMI 2.0 co-simulation state machine that this FMU can be in (it never
/// returns fmi2Pending or fmi2Discard, so stepInProgress/stepFailed/stepCanceled do not occur).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
    Fatal,
}

impl Phase {
    pub const ALL: [Phase; 6] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::Terminated,
        Phase::Error,
        Phase::Fatal,
    ];
}

/// Every phase in which the instance can still be used (all but Fatal).
const USABLE: &[Phase] = &[
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::Terminated,
    Phase::Error,
];

/// Log categories declared in the model description.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logStatusError", "errors and fatal errors (always logged)"),
    ("logStatusWarning", "warnings"),
    ("logCalls", "the name of every FMI function called"),
];

/// Receives (status, category, message); built by the ABI layer around the C logger.
pub type Logger = Box<dyn Fn(Status, &str, &str)>;

/// Every settable value: parameters, the input and the initial condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Values {
    pub params: Params,
    pub steps_per_period: i32,
    pub lyapunov_start: f64,
    pub locate_contacts: bool,
    /// Start values of x and v: the initial condition.
    pub x0: f64,
    pub v0: f64,
}

impl Default for Values {
    /// The start values of the variables table.
    fn default() -> Self {
        let real = |id| match variables::get(id).start {
            Start::Real(value) => value,
            other => unreachable!("{id:?} has start {other:?}"),
        };
        let Start::Integer(steps_per_period) = variables::get(VarId::StepsPerPeriod).start else {
            unreachable!("stepsPerPeriod is an Integer")
        };
        let Start::Boolean(locate_contacts) = variables::get(VarId::LocateContacts).start else {
            unreachable!("locateContacts is a Boolean")
        };
        Values {
            params: Params {
                xi: real(VarId::Xi),
                eps: real(VarId::Eps),
                b: real(VarId::B),
                fm: real(VarId::Fm),
                fh: real(VarId::Fh),
                omega: real(VarId::Omega),
                phi: real(VarId::Phi),
                fext: real(VarId::Fext),
            },
            steps_per_period,
            lyapunov_start: real(VarId::LyapunovStart),
            locate_contacts,
            x0: real(VarId::X),
            v0: real(VarId::V),
        }
    }
}

impl Values {
    /// A settable Real (or Integer / Boolean as f64) by id; None for calculated outputs.
    fn settable_slot(&mut self, id: VarId) -> Option<&mut f64> {
        let p = &mut self.params;
        Some(match id {
            VarId::Xi => &mut p.xi,
            VarId::Eps => &mut p.eps,
            VarId::B => &mut p.b,
            VarId::Fm => &mut p.fm,
            VarId::Fh => &mut p.fh,
            VarId::Omega => &mut p.omega,
            VarId::Phi => &mut p.phi,
            VarId::LyapunovStart => &mut self.lyapunov_start,
            VarId::Fext => &mut p.fext,
            VarId::X => &mut self.x0,
            VarId::V => &mut self.v0,
            VarId::StepsPerPeriod
            | VarId::LocateContacts
            | VarId::A
            | VarId::MeshForce
            | VarId::Contact
            | VarId::Lyapunov => return None,
        })
    }

    /// Every value against the table's limits (used for restored and deserialized states).
    pub fn validate(&self) -> Result<(), String> {
        let mut copy = *self;
        for v in variables::VARIABLES {
            if let Some(slot) = copy.settable_slot(v.id) {
                v.check_value(*slot)?;
            }
        }
        variables::get(VarId::StepsPerPeriod).check_value(self.steps_per_period as f64)
    }

    fn settings(&self) -> Settings {
        Settings {
            steps_per_period: self.steps_per_period as u32,
            locate_contacts: self.locate_contacts,
            tangent: true,
        }
    }
}

/// Everything an FMU state holds: enough to continue bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    pub phase: Phase,
    pub values: Values,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub solver: Option<SolverState>,
}

/// A communication point this close (relative) to the instance time is that time.
const TIME_TOLERANCE: f64 = 1e-9;
/// A single fmi2DoStep may integrate at most this many sub-steps (about an hour of CPU time).
const MAX_SUB_STEPS_PER_CALL: u64 = 100_000_000_000;

pub struct Instance {
    name: String,
    logger: Option<Logger>,
    /// Debug logging per entry of LOG_CATEGORIES (errors are logged regardless).
    enabled_categories: [bool; LOG_CATEGORIES.len()],
    phase: Phase,
    values: Values,
    start_time: f64,
    stop_time: Option<f64>,
    solver: Option<Solver>,
    /// FMU states handed out by fmi2GetFMUstate / fmi2DeSerializeFMUstate; their addresses are
    /// the handles, checked against this list before use. Boxed so that addresses stay put when
    /// the Vec grows.
    #[allow(clippy::vec_box)]
    saved_states: Vec<Box<Snapshot>>,
}

impl Instance {
    pub fn new(name: String, logger: Option<Logger>, logging_on: bool) -> Instance {
        Instance {
            name,
            logger,
            enabled_categories: [logging_on; LOG_CATEGORIES.len()],
            phase: Phase::Instantiated,
            values: Values::default(),
            start_time: 0.0,
            stop_time: None,
            solver: None,
            saved_states: Vec::new(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn values(&self) -> &Values {
        &self.values
    }

    /// Log a message; errors always, the rest only with debug logging on for its category.
    pub fn log(&self, status: Status, category: &str, message: &str) {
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

    /// Whether a `logCalls` trace would be printed (to skip formatting it otherwise).
    pub fn traces_calls(&self) -> bool {
        self.logger.is_some() && self.enabled_categories[2]
    }

    /// The instance became unusable (a panic was caught at the boundary).
    pub fn mark_fatal(&mut self) {
        self.phase = Phase::Fatal;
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

    /// FMI 2.0: with no categories, `logging_on` applies to all of them; otherwise to those listed.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> FmiResult<()> {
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

    pub fn setup_experiment(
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
            // The sub-step is fixed (stepsPerPeriod); a tolerance does not change it.
        }
        self.start_time = start_time;
        self.stop_time = stop_time.filter(|s| s.is_finite());
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> FmiResult<()> {
        self.require(&[Phase::Instantiated])?;
        self.phase = Phase::InitializationMode;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> FmiResult<()> {
        self.require(&[Phase::InitializationMode])?;
        self.values.validate().or_else(error)?;
        let v = &self.values;
        self.solver = Some(Solver::new(
            v.params,
            v.settings(),
            self.start_time,
            v.x0,
            v.v0,
            v.lyapunov_start,
        ));
        self.phase = Phase::StepComplete;
        Ok(())
    }

    pub fn terminate(&mut self) -> FmiResult<()> {
        self.require(&[Phase::StepComplete])?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// Back to the just-instantiated state: start values, time, no solver. Logging settings and
    /// FMU states handed out earlier survive (they belong to the master).
    pub fn reset(&mut self) -> FmiResult<()> {
        self.require(USABLE)?;
        self.phase = Phase::Instantiated;
        self.values = Values::default();
        self.start_time = 0.0;
        self.stop_time = None;
        self.solver = None;
        Ok(())
    }

    // ---- values -------------------------------------------------------------------------------

    /// Reading is allowed in every usable state, also Instantiated (masters read right after
    /// setting, DESIGN §4.13).
    fn require_readable(&self) -> FmiResult<()> {
        self.require(USABLE)
    }

    pub fn get_real(&self, value_reference: u32) -> FmiResult<f64> {
        self.require_readable()?;
        let var = variables::lookup(value_reference, VarType::Real).or_else(error)?;
        Ok(self.real_value(var.id))
    }

    pub fn get_integer(&self, value_reference: u32) -> FmiResult<i32> {
        self.require_readable()?;
        let var = variables::lookup(value_reference, VarType::Integer).or_else(error)?;
        Ok(match var.id {
            VarId::StepsPerPeriod => self.values.steps_per_period,
            VarId::Contact => Region::of(self.x(), self.values.params.b).contact_code(),
            other => unreachable!("{other:?} is not an Integer"),
        })
    }

    pub fn get_boolean(&self, value_reference: u32) -> FmiResult<bool> {
        self.require_readable()?;
        let var = variables::lookup(value_reference, VarType::Boolean).or_else(error)?;
        Ok(match var.id {
            VarId::LocateContacts => self.values.locate_contacts,
            other => unreachable!("{other:?} is not a Boolean"),
        })
    }

    fn x(&self) -> f64 {
        self.solver.as_ref().map_or(self.values.x0, |s| s.state().x)
    }

    fn v(&self) -> f64 {
        self.solver.as_ref().map_or(self.values.v0, |s| s.state().v)
    }

    fn real_value(&self, id: VarId) -> f64 {
        let p = &self.values.params;
        let forcing = || match &self.solver {
            Some(solver) => solver.forcing_now(),
            None => {
                let angle = p.omega * self.start_time;
                p.forcing(angle.cos(), (angle + p.phi).sin())
            }
        };
        match id {
            VarId::X => self.x(),
            VarId::V => self.v(),
            VarId::A => p.acceleration(forcing(), self.x(), self.v()),
            VarId::MeshForce => p.mesh_force(forcing(), self.x(), self.v()),
            VarId::Lyapunov => self.solver.as_ref().map_or(0.0, Solver::lyapunov),
            other => {
                let mut values = self.values;
                *values
                    .settable_slot(other)
                    .expect("every Real variable but the calculated ones has a slot")
            }
        }
    }

    /// May this variable be set in the current phase (FMI 2.0 §4.2.4 state table, plus inputs in
    /// Instantiated as fmpy's start_values do, DESIGN §4.13)?
    fn check_settable(&self, var: &variables::Variable) -> FmiResult<()> {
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
            Ok(())
        } else {
            let why = match (var.causality, var.initial) {
                (Causality::Output, Some(Initial::Calculated)) => {
                    "it is a calculated output".to_string()
                }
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
    }

    /// Set several Reals at once: all are checked first, so a refused call changes nothing.
    pub fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> FmiResult<()> {
        let mut next = self.values;
        for (&vr, &value) in refs.iter().zip(values) {
            let var = variables::lookup(vr, VarType::Real).or_else(error)?;
            self.check_settable(var)?;
            var.check_value(value).or_else(error)?;
            *next
                .settable_slot(var.id)
                .expect("settable Real variables have slots") = value;
        }
        self.commit_values(next);
        Ok(())
    }

    pub fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()> {
        let mut next = self.values;
        for (&vr, &value) in refs.iter().zip(values) {
            let var = variables::lookup(vr, VarType::Integer).or_else(error)?;
            self.check_settable(var)?;
            var.check_value(value as f64).or_else(error)?;
            match var.id {
                VarId::StepsPerPeriod => next.steps_per_period = value,
                other => unreachable!("{other:?}: only stepsPerPeriod is a settable Integer"),
            }
        }
        self.commit_values(next);
        Ok(())
    }

    pub fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> FmiResult<()> {
        let mut next = self.values;
        for (&vr, &value) in refs.iter().zip(values) {
            let var = variables::lookup(vr, VarType::Boolean).or_else(error)?;
            self.check_settable(var)?;
            let flag = match value {
                0 => false,
                1 => true,
                other => {
                    return error(format!(
                        "{} must be fmi2False (0) or fmi2True (1), got {other}",
                        var.name
                    ))
                }
            };
            match var.id {
                VarId::LocateContacts => next.locate_contacts = flag,
                other => unreachable!("{other:?}: only locateContacts is a Boolean"),
            }
        }
        self.commit_values(next);
        Ok(())
    }

    fn commit_values(&mut self, next: Values) {
        if let Some(solver) = &mut self.solver {
            if next.params != *solver.params() {
                solver.set_params(next.params);
            }
            if next.lyapunov_start != self.values.lyapunov_start {
                solver.set_lyapunov_start(next.lyapunov_start);
            }
        }
        self.values = next;
    }

    // ---- stepping -----------------------------------------------------------------------------

    pub fn do_step(&mut self, communication_point: f64, step_size: f64) -> FmiResult<()> {
        self.require(&[Phase::StepComplete])?;
        let solver = self.solver.as_mut().expect("StepComplete has a solver");
        let now = solver.time();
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
        let target = solver.grid_point_of(target_time);
        let sub_steps = target.steps.saturating_sub(solver.grid_point().steps);
        if sub_steps > MAX_SUB_STEPS_PER_CALL {
            return error(format!(
                "communicationStepSize {step_size} needs {sub_steps} sub-steps; at most {MAX_SUB_STEPS_PER_CALL} per call"
            ));
        }
        let before = *solver.state();
        solver.advance_to(target);
        if !solver.is_finite() {
            solver.set_state(before);
            return error(format!(
                "the state became non-finite between t = {now} and t = {target_time}; the instance keeps the state at t = {now}"
            ));
        }
        Ok(())
    }

    /// The time reached by the last fmi2DoStep (the start time before the first).
    pub fn time(&self) -> f64 {
        self.solver.as_ref().map_or(self.start_time, Solver::time)
    }

    pub fn last_successful_time(&self) -> FmiResult<f64> {
        self.require(&[Phase::StepComplete, Phase::Terminated, Phase::Error])?;
        Ok(self.time())
    }

    pub fn require_step_status(&self) -> FmiResult<()> {
        self.require(&[Phase::StepComplete, Phase::Terminated, Phase::Error])
    }

    pub fn require_usable(&self) -> FmiResult<()> {
        self.require(USABLE)
    }

    /// Check the call state for the functions this FMU does not implement, so that their
    /// error message names the right cause.
    pub fn require_any(&self, allowed: &[Phase]) -> FmiResult<()> {
        self.require(allowed)
    }

    // ---- FMU states ---------------------------------------------------------------------------

    pub fn snapshot(&self) -> FmiResult<Snapshot> {
        self.require(USABLE)?;
        Ok(Snapshot {
            phase: self.phase,
            values: self.values,
            start_time: self.start_time,
            stop_time: self.stop_time,
            solver: self.solver.as_ref().map(|s| *s.state()),
        })
    }

    pub fn restore(&mut self, snapshot: &Snapshot) -> FmiResult<()> {
        self.require(USABLE)?;
        snapshot.values.validate().or_else(error)?;
        let v = &snapshot.values;
        self.solver = snapshot.solver.map(|state| {
            let reusable = self.solver.take().filter(|s| {
                s.t_start() == snapshot.start_time
                    && *s.settings() == v.settings()
                    && s.params().omega == v.params.omega
                    && s.params().phi == v.params.phi
            });
            let mut solver = reusable.unwrap_or_else(|| {
                Solver::new(
                    v.params,
                    v.settings(),
                    snapshot.start_time,
                    v.x0,
                    v.v0,
                    v.lyapunov_start,
                )
            });
            solver.set_params(v.params);
            solver.set_lyapunov_start(v.lyapunov_start);
            solver.set_state(state);
            solver
        });
        self.phase = snapshot.phase;
        self.values = snapshot.values;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        Ok(())
    }

    /// Store a snapshot; returns its handle (the address of the boxed snapshot).
    pub fn store_state(&mut self, existing: usize, snapshot: Snapshot) -> usize {
        if let Some(slot) = self.find_state_mut(existing) {
            *slot = snapshot;
            return existing;
        }
        let boxed = Box::new(snapshot);
        let handle = &*boxed as *const Snapshot as usize;
        self.saved_states.push(boxed);
        handle
    }

    pub fn find_state(&self, handle: usize) -> Option<&Snapshot> {
        self.saved_states
            .iter()
            .map(|b| &**b)
            .find(|s| *s as *const Snapshot as usize == handle)
    }

    fn find_state_mut(&mut self, handle: usize) -> Option<&mut Snapshot> {
        self.saved_states
            .iter_mut()
            .map(|b| &mut **b)
            .find(|s| *s as *const Snapshot as usize == handle)
    }

    pub fn free_state(&mut self, handle: usize) -> bool {
        let before = self.saved_states.len();
        self.saved_states
            .retain(|s| &**s as *const Snapshot as usize != handle);
        self.saved_states.len() != before
    }

    pub fn saved_state_count(&self) -> usize {
        self.saved_states.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stepping() -> Instance {
        let mut instance = Instance::new("test".into(), None, false);
        instance.setup_experiment(0.0, None, None).unwrap();
        instance.enter_initialization_mode().unwrap();
        instance.exit_initialization_mode().unwrap();
        instance
    }

    #[test]
    fn the_state_machine_refuses_out_of_order_calls() {
        let mut instance = Instance::new("test".into(), None, false);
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
        let before = *instance.values();
        // xi (tunable) is fine, omega (fixed) is not: the whole call is refused.
        let err = instance.set_reals(&[1, 6], &[0.2, 2.0]).unwrap_err();
        assert!(err.message.contains("omega"), "{}", err.message);
        assert_eq!(*instance.values(), before);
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
        assert_eq!(*instance.values(), before);
        instance.set_reals(&[1], &[0.2]).unwrap();
        assert_eq!(instance.values().params.xi, 0.2);
    }

    #[test]
    fn outputs_satisfy_the_equation_of_motion() {
        let mut instance = stepping();
        instance.do_step(0.0, 3.7).unwrap();
        let get = |vr| instance.get_real(vr).unwrap();
        let (a, mesh_force) = (get(14), get(15));
        let p = instance.values().params;
        let t = instance.time();
        let load = p.fm + p.fext + p.fh * p.omega.powi(2) * (p.omega * t + p.phi).sin();
        assert!(
            (a + mesh_force - load).abs() < 1e-12,
            "{a} + {mesh_force} != {load}"
        );
    }

    #[test]
    fn snapshots_restore_exactly() {
        let mut instance = stepping();
        instance.do_step(0.0, 10.0).unwrap();
        let snapshot = instance.snapshot().unwrap();
        instance.do_step(10.0, 5.0).unwrap();
        let x_after = instance.get_real(12).unwrap();
        instance.restore(&snapshot).unwrap();
        assert_eq!(instance.time(), 10.0);
        instance.do_step(10.0, 5.0).unwrap();
        assert_eq!(instance.get_real(12).unwrap().to_bits(), x_after.to_bits());
    }

    #[test]
    fn state_handles_are_checked() {
        let mut instance = stepping();
        let snapshot = instance.snapshot().unwrap();
        let handle = instance.store_state(0, snapshot);
        assert!(instance.find_state(handle).is_some());
        assert!(instance.find_state(handle + 8).is_none());
        assert_eq!(instance.store_state(handle, snapshot), handle);
        assert_eq!(instance.saved_state_count(), 1);
        assert!(instance.free_state(handle));
        assert!(!instance.free_state(handle));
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
