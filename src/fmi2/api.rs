//! An FMI 2.0 instance of any core, Model Exchange or Co-Simulation: every function checks its
//! call state against the table (`state`), then does what only FMI 2.0 does (its settability
//! rules, fmi2Boolean as a C int, the status kinds) and leaves the rest to the shared
//! `fmi::session`. The C ABI layer holds these and only converts pointers.

use super::state::{Fmi2Function, Fmi2State};
use crate::core::error::{Error, Result};
use crate::core::log::Log;
use crate::core::model::{EventUpdate, Interface, Reached};
use crate::core::variables::{Causality, Initial, VarType, Variability, Variable};
use crate::fmi::calls::{self, CallState};
use crate::fmi::session::{CountNames, ExchangeVector, Session};
use crate::fmi::values::{self, ValueType};
use crate::fmi::Boundary;
use crate::instance::Core;

/// An FMI 2.0 instance: its session (core, interface, call state, GUID) is all it keeps.
pub struct Fmi2 {
    session: Session<Fmi2State>,
}

/// How FMI 2.0 names the counts of fmi2GetDerivatives and fmi2GetEventIndicators.
const COUNTS: CountNames = CountNames {
    states: "nx",
    event_indicators: "ni",
};

/// May this variable be set in `state` (FMI 2.0 §3.2.3 / §4.2.4, plus inputs in Instantiated
/// as fmpy's start_values do)?
fn settable(state: Fmi2State, var: &Variable) -> Result<()> {
    let input = var.causality == Causality::Input;
    let tunable = var.causality == Causality::Parameter && var.variability == Variability::Tunable;
    let allowed = match state {
        Fmi2State::Instantiated | Fmi2State::InitializationMode => {
            var.initial == Some(Initial::Exact) || input
        }
        Fmi2State::EventMode | Fmi2State::StepComplete => input || tunable,
        Fmi2State::ContinuousTimeMode => input && var.variability == Variability::Continuous,
        Fmi2State::Terminated | Fmi2State::Fatal => false,
    };
    if allowed {
        Ok(())
    } else {
        Err(values::not_settable(
            var,
            state.name(),
            "fmi2ExitInitializationMode",
        ))
    }
}

impl Fmi2 {
    /// `guid`: the model's GUID, the token of its serialized FMU states.
    pub fn new(core: Box<dyn Core>, interface: Interface, guid: &'static str) -> Fmi2 {
        Fmi2 {
            session: Session::new(core, interface, guid),
        }
    }

    fn require(&self, function: Fmi2Function) -> Result<()> {
        self.session.require(function.rule())
    }

    /// The rows of these value references; the FMI 3.0-only variables do not exist here.
    fn rows(&self, refs: &[u32], var_type: VarType) -> Result<Vec<usize>> {
        let table = self.session.core.info().variables;
        let fmi3_only = |vr: u32| table.iter().any(|v| v.value_reference == vr && v.fmi3_only);
        refs.iter()
            .map(|&vr| {
                if fmi3_only(vr) {
                    Err(Error::Reference(format!("unknown value reference {vr}")))
                } else {
                    self.session.core.row(vr, var_type)
                }
            })
            .collect()
    }

    fn get<V: ValueType>(&mut self, function: Fmi2Function, refs: &[u32]) -> Result<Vec<V>> {
        self.require(function)?;
        let rows = self.rows(refs, V::TYPE)?;
        Ok(values::typed(self.session.read(&rows)?))
    }

    fn set(
        &mut self,
        function: Fmi2Function,
        refs: &[u32],
        values: impl Iterator<Item = Result<f64>>,
        var_type: VarType,
    ) -> Result<()> {
        self.require(function)?;
        let rows = self.rows(refs, var_type)?;
        let values = self.session.converted(&rows, values)?;
        let state = self.session.state;
        self.session
            .core
            .set(&rows, &values, &|var| settable(state, var))
    }

    /// A call-state change that needs nothing else.
    fn enter(&mut self, function: Fmi2Function, state: Fmi2State) -> Result<()> {
        self.require(function)?;
        self.session.state = state;
        Ok(())
    }
}

impl Boundary for Fmi2 {
    fn log(&self) -> &Log {
        self.session.core.log()
    }

    fn mark_fatal(&mut self) {
        self.session.state = Fmi2State::Fatal;
    }
}

/// The FMI 2.0 functions, as the C ABI calls them.
impl Fmi2 {
    pub fn state(&self) -> Fmi2State {
        self.session.state
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()> {
        self.require(Fmi2Function::SetDebugLogging)?;
        self.session.core.log_mut().set(on, categories)
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()> {
        self.require(Fmi2Function::SetupExperiment)?;
        self.session.set_experiment(tolerance, start, stop)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        self.enter(
            Fmi2Function::EnterInitializationMode,
            Fmi2State::InitializationMode,
        )
    }

    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        self.require(Fmi2Function::ExitInitializationMode)?;
        self.session.core.start(self.session.interface)?;
        self.session.state = match self.session.interface {
            Interface::CoSimulation => Fmi2State::StepComplete,
            Interface::ModelExchange => Fmi2State::EventMode,
        };
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<()> {
        self.enter(Fmi2Function::Terminate, Fmi2State::Terminated)
    }

    pub fn reset(&mut self) -> Result<()> {
        self.require(Fmi2Function::Reset)?;
        self.session.reset();
        Ok(())
    }

    /// All values or an error (then the caller's array is left untouched).
    pub fn get_reals(&mut self, refs: &[u32]) -> Result<Vec<f64>> {
        self.get(Fmi2Function::GetReal, refs)
    }

    pub fn get_integers(&mut self, refs: &[u32]) -> Result<Vec<i32>> {
        self.get(Fmi2Function::GetInteger, refs)
    }

    pub fn get_booleans(&mut self, refs: &[u32]) -> Result<Vec<bool>> {
        self.get(Fmi2Function::GetBoolean, refs)
    }

    pub fn set_reals(&mut self, refs: &[u32], values: &[f64]) -> Result<()> {
        let values = values.iter().map(|&x| Ok(x));
        self.set(Fmi2Function::SetReal, refs, values, VarType::Real)
    }

    pub fn set_integers(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        let values = values.iter().map(|&i| Ok(i as f64));
        self.set(Fmi2Function::SetInteger, refs, values, VarType::Integer)
    }

    /// fmi2Boolean is a C int: anything but 0 and 1 is refused.
    pub fn set_booleans(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        let flags = values.iter().map(|&b| {
            values::from_boolean(b.into(), |other| {
                format!("must be fmi2False (0) or fmi2True (1), got {other}")
            })
        });
        self.set(Fmi2Function::SetBoolean, refs, flags, VarType::Boolean)
    }

    /// fmi2GetString / fmi2SetString: these models have no String variables.
    pub fn no_strings(&mut self, function: Fmi2Function, refs: &[u32]) -> Result<()> {
        self.require(function)?;
        values::none_of_type(refs, "String")
    }

    pub fn get_fmu_state(&mut self, existing: u64) -> Result<u64> {
        self.require(Fmi2Function::GetFMUstate)?;
        self.session.save_state(existing)
    }

    pub fn set_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Fmi2Function::SetFMUstate)?;
        self.session.restore_state(handle)
    }

    pub fn free_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Fmi2Function::FreeFMUstate)?;
        self.session.free_state(handle)
    }

    pub fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>> {
        self.require(Fmi2Function::SerializeFMUstate)?;
        self.session.serialize_state(handle)
    }

    pub fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64> {
        self.require(Fmi2Function::DeSerializeFMUstate)?;
        self.session.deserialize_state(blob, existing, |_| Ok(()))
    }

    /// Optional functions this FMU does not provide: refused in every state (the interface is
    /// checked, then the reason given).
    pub fn unsupported(&mut self, function: Fmi2Function, why: &str) -> Result<()> {
        calls::unsupported(self.require(function), why)
    }

    pub fn enter_event_mode(&mut self) -> Result<()> {
        self.enter(Fmi2Function::EnterEventMode, Fmi2State::EventMode)
    }

    pub fn new_discrete_states(&mut self) -> Result<EventUpdate> {
        self.require(Fmi2Function::NewDiscreteStates)?;
        self.session.event_update()
    }

    pub fn enter_continuous_time_mode(&mut self) -> Result<()> {
        self.enter(
            Fmi2Function::EnterContinuousTimeMode,
            Fmi2State::ContinuousTimeMode,
        )
    }

    /// (enterEventMode, terminateSimulation)
    pub fn completed_integrator_step(&mut self) -> Result<(bool, bool)> {
        self.require(Fmi2Function::CompletedIntegratorStep)?;
        Ok((self.session.completed_integrator_step(), false))
    }

    pub fn set_time(&mut self, time: f64) -> Result<()> {
        self.require(Fmi2Function::SetTime)?;
        self.session.core.set_time(time)
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        self.require(Fmi2Function::SetContinuousStates)?;
        self.session.set_continuous_states(x, COUNTS.states)
    }

    /// The derivatives, event indicators, states or nominals; `count` as the importer announced.
    pub fn exchange_vector(&mut self, which: ExchangeVector, count: usize) -> Result<Vec<f64>> {
        self.require(match which {
            ExchangeVector::Derivatives => Fmi2Function::GetDerivatives,
            ExchangeVector::EventIndicators => Fmi2Function::GetEventIndicators,
            ExchangeVector::ContinuousStates => Fmi2Function::GetContinuousStates,
            ExchangeVector::Nominals => Fmi2Function::GetNominalsOfContinuousStates,
        })?;
        self.session.exchange_vector(which, count, COUNTS)
    }

    pub fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<()> {
        self.require(Fmi2Function::DoStep)?;
        match self
            .session
            .core
            .do_step(communication_point, step_size, false)?
        {
            Reached::Target => Ok(()),
            Reached::Event => unreachable!("FMI 2.0 steps never stop at events"),
        }
    }

    /// A status kind that has no value here (fmi2DoStep never returns fmi2Pending).
    pub fn get_status(&mut self, function: Fmi2Function, kind: i32) -> Result<()> {
        self.require(function)?;
        Err(Error::Argument(format!(
            "status kind {kind} is not available from {function:?}: fmi2DoStep never returns \
             fmi2Pending here, so only fmi2LastSuccessfulTime (Real) and fmi2Terminated \
             (Boolean) have values"
        )))
    }

    pub fn last_successful_time(&mut self) -> Result<f64> {
        self.require(Fmi2Function::GetRealStatus)?;
        Ok(self.session.core.time())
    }

    pub fn terminated_status(&mut self) -> Result<bool> {
        self.require(Fmi2Function::GetBooleanStatus)?;
        Ok(false)
    }
}
