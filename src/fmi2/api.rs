//! An FMI 2.0 instance of any model, Model Exchange or Co-Simulation: every function checks its
//! call state against the table (`state`), converts FMI 2.0 values and calls the version-neutral
//! `Instance`. The C ABI layer holds these as `Box<dyn Api>` and only converts pointers.

use super::state::{Function, State};
use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::Declaration;
use crate::core::model::{Interface, Reached};
use crate::core::variables::{Causality, Initial, VarType, Variability, Variable};
use crate::instance::{check_count, check_tolerance, Instance};

/// fmi2EventInfo's fields.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// The fmi2StatusKind values.
pub const DO_STEP_STATUS: i32 = 0;
pub const PENDING_STATUS: i32 = 1;
pub const LAST_SUCCESSFUL_TIME: i32 = 2;
pub const TERMINATED: i32 = 3;

/// What the ABI layer calls; one implementation for every model (`Fmi2<M>`).
pub trait Api: Send {
    fn log(&self) -> &Log;
    fn interface(&self) -> Interface;
    fn state(&self) -> State;
    /// A panic was caught at the boundary: only fmi2FreeInstance is allowed from now on.
    fn mark_fatal(&mut self);

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()>;
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()>;
    fn enter_initialization_mode(&mut self) -> Result<()>;
    fn exit_initialization_mode(&mut self) -> Result<()>;
    fn terminate(&mut self) -> Result<()>;
    fn reset(&mut self) -> Result<()>;

    /// All values or an error (then the caller's array is left untouched).
    fn get_reals(&mut self, refs: &[u32]) -> Result<Vec<f64>>;
    fn get_integers(&mut self, refs: &[u32]) -> Result<Vec<i32>>;
    fn get_booleans(&mut self, refs: &[u32]) -> Result<Vec<bool>>;
    fn get_strings(&mut self, refs: &[u32]) -> Result<()>;
    fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> Result<()>;
    fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> Result<()>;
    fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> Result<()>;
    fn set_strings(&mut self, refs: &[u32]) -> Result<()>;

    fn get_fmu_state(&mut self, existing: u64) -> Result<u64>;
    fn set_fmu_state(&mut self, handle: u64) -> Result<()>;
    fn free_fmu_state(&mut self, handle: u64) -> Result<()>;
    fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>>;
    fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64>;
    fn saved_state_count(&self) -> usize;

    /// Optional functions this FMU does not provide (state checked, then refused).
    fn unsupported(&mut self, function: Function, why: &str) -> Result<()>;

    // Model Exchange
    fn enter_event_mode(&mut self) -> Result<()>;
    fn new_discrete_states(&mut self) -> Result<EventInfo>;
    fn enter_continuous_time_mode(&mut self) -> Result<()>;
    /// (enterEventMode, terminateSimulation)
    fn completed_integrator_step(&mut self) -> Result<(bool, bool)>;
    fn set_time(&mut self, time: f64) -> Result<()>;
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()>;
    fn get_derivatives(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_event_indicators(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_continuous_states(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_nominals(&mut self, count: usize) -> Result<Vec<f64>>;

    // Co-Simulation
    fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<()>;
    fn get_status(&mut self, function: Function, kind: i32) -> Result<()>;
    fn last_successful_time(&mut self) -> Result<f64>;
    fn terminated_status(&mut self) -> Result<bool>;
}

pub struct Fmi2<M: Declaration> {
    core: Instance<M>,
    interface: Interface,
    state: State,
    guid: &'static str,
}

/// May this variable be set in `state` (FMI 2.0 §3.2.3 / §4.2.4, plus inputs in Instantiated
/// as fmpy's start_values do)?
fn settable(state: State, var: &Variable) -> Result<()> {
    let input = var.causality == Causality::Input;
    let tunable = var.causality == Causality::Parameter && var.variability == Variability::Tunable;
    let allowed = match state {
        State::Instantiated | State::InitializationMode => {
            var.initial == Some(Initial::Exact) || input
        }
        State::EventMode | State::StepComplete => input || tunable,
        State::ContinuousTimeMode => input && var.variability == Variability::Continuous,
        State::Terminated | State::Fatal => false,
    };
    if allowed {
        return Ok(());
    }
    let why = match (var.causality, var.initial) {
        (Causality::Output | Causality::Local, Some(Initial::Calculated)) => {
            "it is calculated by the model".to_string()
        }
        (Causality::Output, _) => format!(
            "it is an output whose start value (the initial condition) can only be set before \
             fmi2ExitInitializationMode; now in state {}",
            state.name()
        ),
        (Causality::Input, _) => format!("only continuous inputs may be set in {}", state.name()),
        _ => format!(
            "it is a {:?} parameter and the instance is in state {}",
            var.variability,
            state.name()
        ),
    };
    Err(Error::Value(format!("cannot set {}: {why}", var.name)))
}

impl<M: Declaration> Fmi2<M> {
    pub fn new(name: String, log: Log, interface: Interface, guid: &'static str) -> Fmi2<M> {
        Fmi2 {
            core: Instance::new(name, log),
            interface,
            state: State::Instantiated,
            guid,
        }
    }

    pub fn core(&self) -> &Instance<M> {
        &self.core
    }

    fn require(&self, function: Function) -> Result<()> {
        function.check(self.interface, self.state)
    }

    /// The rows of these value references; the FMI 3.0-only variables do not exist here.
    fn rows(&self, refs: &[u32], var_type: VarType) -> Result<Vec<usize>> {
        let fmi3_only = |vr: u32| {
            M::INFO
                .variables
                .iter()
                .any(|v| v.value_reference == vr && v.fmi3_only)
        };
        refs.iter()
            .map(|&vr| {
                if fmi3_only(vr) {
                    Err(Error::Reference(format!("unknown value reference {vr}")))
                } else {
                    self.core.row(vr, var_type)
                }
            })
            .collect()
    }

    fn get(&mut self, function: Function, refs: &[u32], var_type: VarType) -> Result<Vec<f64>> {
        self.require(function)?;
        let rows = self.rows(refs, var_type)?;
        rows.into_iter().map(|row| self.core.value(row)).collect()
    }

    fn set(
        &mut self,
        function: Function,
        refs: &[u32],
        values: impl Iterator<Item = Result<f64>>,
        var_type: VarType,
    ) -> Result<()> {
        self.require(function)?;
        let rows = self.rows(refs, var_type)?;
        let changes = rows
            .into_iter()
            .zip(values)
            .map(|(row, value)| {
                value
                    .map(|v| (row, v))
                    .map_err(|e| Error::Value(format!("{} {e}", M::INFO.variables[row].name)))
            })
            .collect::<Result<Vec<_>>>()?;
        let state = self.state;
        self.core.set(&changes, |var| settable(state, var))
    }
}

impl<M: Declaration> Api for Fmi2<M> {
    fn log(&self) -> &Log {
        &self.core.log
    }

    fn interface(&self) -> Interface {
        self.interface
    }

    fn state(&self) -> State {
        self.state
    }

    fn mark_fatal(&mut self) {
        self.state = State::Fatal;
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()> {
        self.require(Function::SetDebugLogging)?;
        self.core.log.set(on, categories)
    }

    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()> {
        self.require(Function::SetupExperiment)?;
        check_tolerance(tolerance)?;
        self.core.set_times(start, stop)
    }

    fn enter_initialization_mode(&mut self) -> Result<()> {
        self.require(Function::EnterInitializationMode)?;
        self.state = State::InitializationMode;
        Ok(())
    }

    fn exit_initialization_mode(&mut self) -> Result<()> {
        self.require(Function::ExitInitializationMode)?;
        self.core.start(self.interface)?;
        self.state = match self.interface {
            Interface::CoSimulation => State::StepComplete,
            Interface::ModelExchange => State::EventMode,
        };
        Ok(())
    }

    fn terminate(&mut self) -> Result<()> {
        self.require(Function::Terminate)?;
        self.state = State::Terminated;
        Ok(())
    }

    fn reset(&mut self) -> Result<()> {
        self.require(Function::Reset)?;
        self.core.reset();
        self.state = State::Instantiated;
        Ok(())
    }

    fn get_reals(&mut self, refs: &[u32]) -> Result<Vec<f64>> {
        self.get(Function::GetReal, refs, VarType::Real)
    }

    fn get_integers(&mut self, refs: &[u32]) -> Result<Vec<i32>> {
        let values = self.get(Function::GetInteger, refs, VarType::Integer)?;
        Ok(values.into_iter().map(|v| v as i32).collect())
    }

    fn get_booleans(&mut self, refs: &[u32]) -> Result<Vec<bool>> {
        let values = self.get(Function::GetBoolean, refs, VarType::Boolean)?;
        Ok(values.into_iter().map(|v| v != 0.0).collect())
    }

    fn get_strings(&mut self, refs: &[u32]) -> Result<()> {
        self.require(Function::GetString)?;
        match refs.first() {
            Some(r) => Err(Error::Reference(format!(
                "value reference {r}: this model has no String variables"
            ))),
            None => Ok(()),
        }
    }

    fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> Result<()> {
        self.set(
            Function::SetReal,
            refs,
            values.iter().map(|&x| Ok(x)),
            VarType::Real,
        )
    }

    fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        self.set(
            Function::SetInteger,
            refs,
            values.iter().map(|&i| Ok(i as f64)),
            VarType::Integer,
        )
    }

    fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        let flags = values.iter().map(|&value| match value {
            0 | 1 => Ok(value as f64),
            other => Err(Error::Value(format!(
                "must be fmi2False (0) or fmi2True (1), got {other}"
            ))),
        });
        self.set(Function::SetBoolean, refs, flags, VarType::Boolean)
    }

    fn set_strings(&mut self, refs: &[u32]) -> Result<()> {
        self.require(Function::SetString)?;
        match refs.first() {
            Some(r) => Err(Error::Reference(format!(
                "value reference {r}: this model has no String variables"
            ))),
            None => Ok(()),
        }
    }

    fn get_fmu_state(&mut self, existing: u64) -> Result<u64> {
        self.require(Function::GetFMUstate)?;
        Ok(self.core.save_state(self.state.code(), existing))
    }

    fn set_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Function::SetFMUstate)?;
        let phase = self.core.saved_call_state(handle)?;
        let state = State::from_code(phase).expect("saved by this layer");
        self.core.restore_state(handle)?;
        self.state = state;
        Ok(())
    }

    fn free_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Function::FreeFMUstate)?;
        if self.core.free_state(handle) {
            Ok(())
        } else {
            Err(Error::FmuState(
                "FMUstate was not created by this instance, or was already freed".into(),
            ))
        }
    }

    fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>> {
        self.require(Function::SerializeFMUstate)?;
        self.core.serialize_state(handle, self.guid)
    }

    fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64> {
        self.require(Function::DeSerializeFMUstate)?;
        let interface = self.interface;
        let phase_ok = |code: u8, running: Option<Interface>| {
            let state = State::from_code(code)
                .filter(|s| *s != State::Fatal)
                .ok_or_else(|| format!("the serialized state has state code {code}"))?;
            let expected = match state {
                State::Instantiated | State::InitializationMode => None,
                State::EventMode | State::ContinuousTimeMode => Some(Interface::ModelExchange),
                State::StepComplete => Some(Interface::CoSimulation),
                State::Terminated => running,
                State::Fatal => unreachable!("filtered"),
            };
            if running != expected || (state == State::Terminated && running.is_none()) {
                return Err(format!(
                    "the serialized state is in {} but has {} running",
                    state.name(),
                    match running {
                        None => "no interface",
                        Some(Interface::CoSimulation) => "a Co-Simulation simulator",
                        Some(Interface::ModelExchange) => "Model Exchange states",
                    }
                ));
            }
            if running.is_some_and(|r| r != interface) {
                return Err(
                    "the serialized state is of the other interface (Model Exchange vs \
                            Co-Simulation) than this instance"
                        .into(),
                );
            }
            Ok(())
        };
        self.core
            .deserialize_state(blob, self.guid, existing, phase_ok)
    }

    fn saved_state_count(&self) -> usize {
        self.core.saved_state_count()
    }

    /// Refused in every state: the interface is checked, then the reason given.
    fn unsupported(&mut self, function: Function, why: &str) -> Result<()> {
        match self.require(function) {
            Err(e @ (Error::WrongInterface(_) | Error::Unusable)) => Err(e),
            _ => Err(Error::Unsupported(why.to_string())),
        }
    }

    fn enter_event_mode(&mut self) -> Result<()> {
        self.require(Function::EnterEventMode)?;
        self.state = State::EventMode;
        Ok(())
    }

    fn new_discrete_states(&mut self) -> Result<EventInfo> {
        self.require(Function::NewDiscreteStates)?;
        let update = self.core.event_update()?;
        Ok(EventInfo {
            new_discrete_states_needed: false,
            terminate_simulation: false,
            nominals_changed: false,
            values_changed: update.states_changed,
            next_event_time: update.next_time_event,
        })
    }

    fn enter_continuous_time_mode(&mut self) -> Result<()> {
        self.require(Function::EnterContinuousTimeMode)?;
        self.state = State::ContinuousTimeMode;
        Ok(())
    }

    fn completed_integrator_step(&mut self) -> Result<(bool, bool)> {
        self.require(Function::CompletedIntegratorStep)?;
        let enter = self.core.step_completed();
        if enter && self.core.log.enabled(log::EVENTS) {
            let t = self.core.time();
            self.core.log(
                Status::Ok,
                log::EVENTS,
                &format!("step event at t = {t}: the branch or the tangent scale needs an update"),
            );
        }
        Ok((enter, false))
    }

    fn set_time(&mut self, time: f64) -> Result<()> {
        self.require(Function::SetTime)?;
        self.core.set_time(time)
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        self.require(Function::SetContinuousStates)?;
        check_count("nx", x.len(), self.core.state_count())?;
        self.core.set_continuous_states(x)
    }

    fn get_derivatives(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetDerivatives)?;
        check_count("nx", count, self.core.state_count())?;
        let mut dx = vec![0.0; count];
        self.core.derivatives(&mut dx)?;
        Ok(dx)
    }

    fn get_event_indicators(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetEventIndicators)?;
        check_count("ni", count, M::INFO.event_indicators.len())?;
        let mut z = vec![0.0; count];
        self.core.event_indicators(&mut z)?;
        Ok(z)
    }

    fn get_continuous_states(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetContinuousStates)?;
        check_count("nx", count, self.core.state_count())?;
        Ok(self.core.continuous_states())
    }

    fn get_nominals(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetNominalsOfContinuousStates)?;
        check_count("nx", count, self.core.state_count())?;
        Ok(vec![1.0; count])
    }

    fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<()> {
        self.require(Function::DoStep)?;
        match self.core.do_step(communication_point, step_size, false)? {
            Reached::Target => Ok(()),
            Reached::Event => unreachable!("FMI 2.0 steps never stop at events"),
        }
    }

    fn get_status(&mut self, function: Function, kind: i32) -> Result<()> {
        self.require(function)?;
        Err(Error::Argument(format!(
            "status kind {kind} is not available from {function:?}: fmi2DoStep never returns \
             fmi2Pending here, so only fmi2LastSuccessfulTime (Real) and fmi2Terminated \
             (Boolean) have values"
        )))
    }

    fn last_successful_time(&mut self) -> Result<f64> {
        self.require(Function::GetRealStatus)?;
        Ok(self.core.time())
    }

    fn terminated_status(&mut self) -> Result<bool> {
        self.require(Function::GetBooleanStatus)?;
        Ok(false)
    }
}
