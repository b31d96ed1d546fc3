//! An FMI 3.0 instance of any model, Model Exchange or Co-Simulation: every function checks its
//! call state against the table (`state`), converts FMI 3.0 values (arrays flattened, the
//! independent variable `time` at value reference 0) and calls the version-neutral `Instance`.
//! Co-Simulation adds event mode and early return at the contact changes the driver locates.

use super::state::{Function, State};
use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::Declaration;
use crate::core::model::{Interface, Reached};
use crate::core::variables::{Causality, Initial, VarType, Variability, Variable};
use crate::instance::{check_count, check_tolerance, Instance};

/// The value reference of the independent variable.
pub const TIME: u32 = 0;

/// fmi3UpdateDiscreteStates' outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub discrete_states_need_update: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// fmi3DoStep's outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// What the C ABI layer calls; one implementation for every model (`Fmi3<M>`).
pub trait Api: Send {
    fn log(&self) -> &Log;
    fn interface(&self) -> Interface;
    fn state(&self) -> State;
    fn mark_fatal(&mut self);

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()>;
    fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()>;
    fn exit_initialization_mode(&mut self) -> Result<()>;
    fn enter_event_mode(&mut self) -> Result<()>;
    fn terminate(&mut self) -> Result<()>;
    fn reset(&mut self) -> Result<()>;
    fn enter_configuration_mode(&mut self) -> Result<()>;
    fn exit_configuration_mode(&mut self) -> Result<()>;

    /// All values (arrays flattened) or an error; the ABI checks nValues against the length.
    fn get_float64(&mut self, refs: &[u32]) -> Result<Vec<f64>>;
    fn get_int32(&mut self, refs: &[u32]) -> Result<Vec<i32>>;
    fn get_boolean(&mut self, refs: &[u32]) -> Result<Vec<bool>>;
    fn get_uint64(&mut self, refs: &[u32]) -> Result<Vec<u64>>;
    /// A getter or setter of a type that no variable of these models has.
    fn no_variables_of(&mut self, function: Function, type_name: &str, refs: &[u32]) -> Result<()>;
    fn set_float64(&mut self, refs: &[u32], values: &[f64]) -> Result<()>;
    fn set_int32(&mut self, refs: &[u32], values: &[i32]) -> Result<()>;
    /// Booleans as the bytes the caller passed (anything but 0 and 1 is refused).
    fn set_boolean(&mut self, refs: &[u32], values: &[u8]) -> Result<()>;
    fn set_uint64(&mut self, refs: &[u32], values: &[u64]) -> Result<()>;

    fn get_fmu_state(&mut self, existing: u64) -> Result<u64>;
    fn set_fmu_state(&mut self, handle: u64) -> Result<()>;
    fn free_fmu_state(&mut self, handle: u64) -> Result<()>;
    fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>>;
    fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64>;

    /// Optional functions this FMU does not provide (interface checked, then refused).
    fn unsupported(&mut self, function: Function, why: &str) -> Result<()>;
    fn evaluate_discrete_states(&mut self) -> Result<()>;
    fn update_discrete_states(&mut self) -> Result<EventInfo>;

    // Model Exchange
    fn enter_continuous_time_mode(&mut self) -> Result<()>;
    fn completed_integrator_step(&mut self) -> Result<(bool, bool)>;
    fn set_time(&mut self, time: f64) -> Result<()>;
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()>;
    fn get_derivatives(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_event_indicators(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_continuous_states(&mut self, count: usize) -> Result<Vec<f64>>;
    fn get_nominals(&mut self, count: usize) -> Result<Vec<f64>>;
    fn number_of_continuous_states(&mut self) -> Result<usize>;
    fn number_of_event_indicators(&mut self) -> Result<usize>;

    // Co-Simulation
    fn enter_step_mode(&mut self) -> Result<()>;
    fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<StepResult>;
}

pub struct Fmi3<M: Declaration> {
    core: Instance<M>,
    interface: Interface,
    state: State,
    token: &'static str,
    /// fmi3InstantiateCoSimulation's eventModeUsed and earlyReturnAllowed.
    event_mode_used: bool,
    early_return_allowed: bool,
    /// Model Exchange: fmi3SetTime may not go before this (the start, the last event, the
    /// second-last completed integrator step: FMI 3.0 §3.2.1), and the last completed step.
    earliest_time: f64,
    last_completed_step: Option<f64>,
}

/// May this variable be set in `state` (FMI 3.0 §2.3; plus structural parameters in
/// Instantiated, as fmpy's start values do)?
fn settable(state: State, var: &Variable) -> Result<()> {
    let input = var.causality == Causality::Input;
    let structural = var.causality == Causality::StructuralParameter;
    let tunable = var.causality == Causality::Parameter && var.variability == Variability::Tunable;
    let exact = var.initial == Some(Initial::Exact);
    let allowed = match state {
        State::Instantiated => exact || input,
        State::ConfigurationMode => structural,
        State::InitializationMode => (exact && !structural) || input,
        State::EventMode | State::StepMode => input || tunable,
        State::ContinuousTimeMode => input && var.variability == Variability::Continuous,
        State::Terminated | State::Fatal => false,
    };
    if allowed {
        return Ok(());
    }
    let why = match (var.causality, var.initial) {
        _ if state == State::ConfigurationMode => {
            "only structural parameters may be set in ConfigurationMode".to_string()
        }
        (Causality::Output | Causality::Local, Some(Initial::Calculated)) => {
            "it is calculated by the model".to_string()
        }
        (Causality::StructuralParameter, _) => format!(
            "it is a structural parameter: set it in Instantiated or ConfigurationMode, not in {}",
            state.name()
        ),
        (Causality::Output, _) => format!(
            "it is an output whose start value (the initial condition) can only be set before \
             fmi3ExitInitializationMode; now in state {}",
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

impl<M: Declaration> Fmi3<M> {
    pub fn new(
        name: String,
        log: Log,
        interface: Interface,
        token: &'static str,
        event_mode_used: bool,
        early_return_allowed: bool,
    ) -> Fmi3<M> {
        Fmi3 {
            core: Instance::new(name, log),
            interface,
            state: State::Instantiated,
            token,
            event_mode_used,
            early_return_allowed,
            earliest_time: f64::NEG_INFINITY,
            last_completed_step: None,
        }
    }

    pub fn core(&self) -> &Instance<M> {
        &self.core
    }

    fn require(&self, function: Function) -> Result<()> {
        function.check(self.interface, self.state)
    }

    /// The rows of these value references, all of this type (the independent variable at 0 is
    /// handled by the Float64 getter).
    fn rows(&self, refs: &[u32], var_type: VarType) -> Result<Vec<usize>> {
        refs.iter().map(|&vr| self.core.row(vr, var_type)).collect()
    }

    fn get(&mut self, refs: &[u32], var_type: VarType) -> Result<Vec<f64>> {
        self.require(Function::Get)?;
        let mut out = Vec::with_capacity(refs.len());
        for &vr in refs {
            if vr == TIME && var_type == VarType::Real {
                out.push(self.core.time());
                continue;
            }
            let row = self.core.row(vr, var_type)?;
            out.push(self.core.value(row)?);
        }
        Ok(out)
    }

    fn set(
        &mut self,
        function: Function,
        refs: &[u32],
        values: Vec<Result<f64>>,
        var_type: VarType,
    ) -> Result<()> {
        self.require(function)?;
        if refs.contains(&TIME) && var_type == VarType::Real {
            return Err(Error::Value(
                "cannot set time (value reference 0): it is the independent variable".into(),
            ));
        }
        if values.len() != refs.len() {
            return Err(Error::Argument(format!(
                "nValues = {} for {} scalar variables",
                values.len(),
                refs.len()
            )));
        }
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
        // Model Exchange states may be set with fmi3SetFloat64 in Event and Continuous-Time
        // Mode (FMI 3.0 §3.2.1), like fmi3SetContinuousStates: checked as a whole vector first.
        let states_settable = self.interface == Interface::ModelExchange
            && matches!(state, State::EventMode | State::ContinuousTimeMode);
        let (state_changes, others): (Vec<_>, Vec<_>) = changes
            .into_iter()
            .partition(|&(row, _)| states_settable && self.core.state_index(row).is_some());
        let mut x = self.core.continuous_states();
        for &(row, value) in &state_changes {
            // every value against its limits, also one that a later value replaces in the call
            M::INFO.variables[row].check_value(value)?;
            x[self.core.state_index(row).expect("partitioned on it")] = value;
        }
        if !state_changes.is_empty() {
            // then the vector as a whole (the model's own conditions, e.g. the tangent vector)
            self.core.check_continuous_states(&x)?;
        }
        self.core.set(&others, |var| settable(state, var))?;
        if !state_changes.is_empty() {
            self.core.set_continuous_states(&x)?;
        }
        Ok(())
    }
}

impl<M: Declaration> Api for Fmi3<M> {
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

    fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()> {
        self.require(Function::EnterInitializationMode)?;
        check_tolerance(tolerance)?;
        self.core.set_times(start, stop)?;
        self.state = State::InitializationMode;
        Ok(())
    }

    fn exit_initialization_mode(&mut self) -> Result<()> {
        self.require(Function::ExitInitializationMode)?;
        self.core.start(self.interface)?;
        self.earliest_time = self.core.time();
        self.last_completed_step = None;
        self.state = match self.interface {
            Interface::ModelExchange => State::EventMode,
            Interface::CoSimulation if self.event_mode_used => State::EventMode,
            Interface::CoSimulation => State::StepMode,
        };
        Ok(())
    }

    fn enter_event_mode(&mut self) -> Result<()> {
        self.require(Function::EnterEventMode)?;
        if self.interface == Interface::CoSimulation && !self.event_mode_used {
            return Err(Error::WrongInterface(
                "event mode was not asked for (eventModeUsed = false in \
                 fmi3InstantiateCoSimulation)"
                    .into(),
            ));
        }
        self.state = State::EventMode;
        self.earliest_time = self.core.time();
        self.last_completed_step = None;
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
        self.earliest_time = f64::NEG_INFINITY;
        self.last_completed_step = None;
        Ok(())
    }

    fn enter_configuration_mode(&mut self) -> Result<()> {
        self.require(Function::EnterConfigurationMode)?;
        if !M::INFO
            .variables
            .iter()
            .any(|v| v.causality == Causality::StructuralParameter)
        {
            return Err(Error::Unsupported(format!(
                "{} has no structural parameters (FMI 3.0 §2.3.2: then it must not be called)",
                M::INFO.identifier
            )));
        }
        self.state = State::ConfigurationMode;
        Ok(())
    }

    fn exit_configuration_mode(&mut self) -> Result<()> {
        self.require(Function::ExitConfigurationMode)?;
        self.state = State::Instantiated;
        Ok(())
    }

    fn get_float64(&mut self, refs: &[u32]) -> Result<Vec<f64>> {
        self.get(refs, VarType::Real)
    }

    fn get_int32(&mut self, refs: &[u32]) -> Result<Vec<i32>> {
        Ok(self
            .get(refs, VarType::Integer)?
            .into_iter()
            .map(|v| v as i32)
            .collect())
    }

    fn get_boolean(&mut self, refs: &[u32]) -> Result<Vec<bool>> {
        Ok(self
            .get(refs, VarType::Boolean)?
            .into_iter()
            .map(|v| v != 0.0)
            .collect())
    }

    fn get_uint64(&mut self, refs: &[u32]) -> Result<Vec<u64>> {
        Ok(self
            .get(refs, VarType::UInt64)?
            .into_iter()
            .map(|v| v as u64)
            .collect())
    }

    fn no_variables_of(&mut self, function: Function, type_name: &str, refs: &[u32]) -> Result<()> {
        self.require(function)?;
        match refs.first() {
            Some(r) => Err(Error::Reference(format!(
                "value reference {r}: this model has no {type_name} variables"
            ))),
            None => Ok(()),
        }
    }

    fn set_float64(&mut self, refs: &[u32], values: &[f64]) -> Result<()> {
        let values = values.iter().map(|&x| Ok(x)).collect();
        self.set(Function::SetFloat64, refs, values, VarType::Real)
    }

    fn set_int32(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        let values = values.iter().map(|&i| Ok(i as f64)).collect();
        self.set(Function::SetOther, refs, values, VarType::Integer)
    }

    fn set_boolean(&mut self, refs: &[u32], values: &[u8]) -> Result<()> {
        let values = values
            .iter()
            .map(|&b| match b {
                0 | 1 => Ok(b as f64),
                other => Err(Error::Value(format!(
                    "must be fmi3False (0) or fmi3True (1), got the byte {other}"
                ))),
            })
            .collect();
        self.set(Function::SetOther, refs, values, VarType::Boolean)
    }

    fn set_uint64(&mut self, refs: &[u32], values: &[u64]) -> Result<()> {
        let values = values
            .iter()
            .map(|&u| {
                if u <= 1 << 53 {
                    Ok(u as f64)
                } else {
                    Err(Error::Value(format!("{u} is beyond 2^53")))
                }
            })
            .collect();
        self.set(Function::SetOther, refs, values, VarType::UInt64)
    }

    fn get_fmu_state(&mut self, existing: u64) -> Result<u64> {
        self.require(Function::GetFMUState)?;
        Ok(self.core.save_state(self.state.code(), existing))
    }

    fn set_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Function::SetFMUState)?;
        let phase = self.core.saved_call_state(handle)?;
        let state = State::from_code(phase).expect("saved by this layer");
        self.core.restore_state(handle)?;
        self.state = state;
        // the history starts again at the restored time
        self.earliest_time = self.core.time();
        self.last_completed_step = None;
        Ok(())
    }

    fn free_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Function::FreeFMUState)?;
        if self.core.free_state(handle) {
            Ok(())
        } else {
            Err(Error::FmuState(
                "FMUState was not created by this instance, or was already freed".into(),
            ))
        }
    }

    fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>> {
        self.require(Function::SerializeFMUState)?;
        self.core.serialize_state(handle, self.token)
    }

    fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64> {
        self.require(Function::DeserializeFMUState)?;
        let interface = self.interface;
        let event_mode = self.event_mode_used;
        let phase_ok = |code: u8, running: Option<Interface>| {
            let state = State::from_code(code)
                .filter(|s| *s != State::Fatal)
                .ok_or_else(|| format!("the serialized state has state code {code}"))?;
            let expected = match state {
                State::Instantiated | State::ConfigurationMode | State::InitializationMode => None,
                State::ContinuousTimeMode => Some(Interface::ModelExchange),
                State::StepMode => Some(Interface::CoSimulation),
                State::EventMode | State::Terminated => running,
                State::Fatal => unreachable!("filtered"),
            };
            let idle_in_running_state =
                matches!(state, State::EventMode | State::Terminated) && running.is_none();
            if running != expected || idle_in_running_state {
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
            if state == State::EventMode && interface == Interface::CoSimulation && !event_mode {
                return Err(
                    "the serialized state is in EventMode, but this instance was \
                            instantiated with eventModeUsed = false"
                        .into(),
                );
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
            .deserialize_state(blob, self.token, existing, phase_ok)
    }

    fn unsupported(&mut self, function: Function, why: &str) -> Result<()> {
        match self.require(function) {
            Err(e @ (Error::WrongInterface(_) | Error::Unusable)) => Err(e),
            _ => Err(Error::Unsupported(why.to_string())),
        }
    }

    fn evaluate_discrete_states(&mut self) -> Result<()> {
        self.require(Function::EvaluateDiscreteStates)?;
        Err(Error::Unsupported(
            "providesEvaluateDiscreteStates is not declared: these models have no clocked \
             partitions (the contact branch changes at events only)"
                .into(),
        ))
    }

    fn update_discrete_states(&mut self) -> Result<EventInfo> {
        self.require(Function::UpdateDiscreteStates)?;
        match self.interface {
            Interface::ModelExchange => {
                let update = self.core.event_update()?;
                Ok(EventInfo {
                    values_changed: update.states_changed,
                    next_event_time: update.next_time_event,
                    ..EventInfo::default()
                })
            }
            // The simulator switched the branch at the located contact already.
            Interface::CoSimulation => Ok(EventInfo::default()),
        }
    }

    fn enter_continuous_time_mode(&mut self) -> Result<()> {
        self.require(Function::EnterContinuousTimeMode)?;
        self.state = State::ContinuousTimeMode;
        Ok(())
    }

    fn completed_integrator_step(&mut self) -> Result<(bool, bool)> {
        self.require(Function::CompletedIntegratorStep)?;
        let enter = self.core.step_completed();
        if let Some(previous) = self.last_completed_step {
            self.earliest_time = self.earliest_time.max(previous);
        }
        self.last_completed_step = Some(self.core.time());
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
        // non-finite times and times before the start: the instance's own message
        self.core.check_time(time)?;
        if time < self.earliest_time {
            return Err(Error::Value(format!(
                "time {time} is before {}, the last event or the second-last completed \
                 integrator step: FMI 3.0 allows going back in time only to there",
                self.earliest_time
            )));
        }
        self.core.set_time(time)
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        self.require(Function::SetContinuousStates)?;
        check_count("nContinuousStates", x.len(), self.core.state_count())?;
        self.core.set_continuous_states(x)
    }

    fn get_derivatives(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetModelExchangeVectors)?;
        check_count("nContinuousStates", count, self.core.state_count())?;
        let mut dx = vec![0.0; count];
        self.core.derivatives(&mut dx)?;
        Ok(dx)
    }

    fn get_event_indicators(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetModelExchangeVectors)?;
        check_count("nEventIndicators", count, M::INFO.event_indicators.len())?;
        let mut z = vec![0.0; count];
        self.core.event_indicators(&mut z)?;
        Ok(z)
    }

    fn get_continuous_states(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetModelExchangeVectors)?;
        check_count("nContinuousStates", count, self.core.state_count())?;
        Ok(self.core.continuous_states())
    }

    fn get_nominals(&mut self, count: usize) -> Result<Vec<f64>> {
        self.require(Function::GetModelExchangeVectors)?;
        check_count("nContinuousStates", count, self.core.state_count())?;
        Ok(vec![1.0; count])
    }

    fn number_of_continuous_states(&mut self) -> Result<usize> {
        self.require(Function::GetNumbers)?;
        Ok(self.core.state_count())
    }

    fn number_of_event_indicators(&mut self) -> Result<usize> {
        self.require(Function::GetNumbers)?;
        Ok(M::INFO.event_indicators.len())
    }

    fn enter_step_mode(&mut self) -> Result<()> {
        self.require(Function::EnterStepMode)?;
        self.state = State::StepMode;
        Ok(())
    }

    /// With earlyReturnAllowed the step ends at the first located contact change inside it
    /// (earlyReturn, lastSuccessfulTime = the crossing); with eventModeUsed as well, the master
    /// is asked to go through event mode there. Without early return the step always reaches
    /// its end: the contact changes are handled inside it and no event is reported.
    fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<StepResult> {
        self.require(Function::DoStep)?;
        let stop = self.early_return_allowed && M::INFO.capabilities.step_events;
        let target = communication_point + step_size;
        let reached = self.core.do_step(communication_point, step_size, stop)?;
        let t = self.core.time();
        Ok(match reached {
            Reached::Target => StepResult {
                event_handling_needed: false,
                terminate_simulation: false,
                early_return: false,
                last_successful_time: t,
            },
            Reached::Event => {
                if self.core.log.enabled(log::EVENTS) {
                    self.core.log(
                        Status::Ok,
                        log::EVENTS,
                        &format!("contact change at t = {t}: early return"),
                    );
                }
                StepResult {
                    event_handling_needed: self.event_mode_used,
                    terminate_simulation: false,
                    early_return: t < target,
                    last_successful_time: t,
                }
            }
        })
    }
}
