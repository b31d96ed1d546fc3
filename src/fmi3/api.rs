//! An FMI 3.0 instance of any core, Model Exchange or Co-Simulation: every function checks its
//! call state against the table (`state`), then does what only FMI 3.0 does and leaves the rest
//! to the shared `fmi::session`. Its own: the independent variable `time` at value reference 0,
//! arrays (values flattened, their lengths from structural parameters, nValues checked),
//! structural parameters and Configuration Mode, Model Exchange states settable with
//! fmi3SetFloat64, how far back fmi3SetTime may go, and Co-Simulation with event mode and early
//! return at the events the core locates.

use super::state::{Fmi3Function, Fmi3State};
use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::{EventUpdate, Interface, Reached};
use crate::core::variables::{Causality, Initial, VarType, Variability, Variable};
use crate::fmi::calls::{self, CallState};
use crate::fmi::session::{CountNames, ExchangeVector, Session};
use crate::fmi::values::{self, ValueType};
use crate::fmi::Boundary;
use crate::instance::Core;

/// The value reference of the independent variable.
pub const TIME: u32 = 0;

/// fmi3DoStep's outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fmi3StepResult {
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// An FMI 3.0 instance: its session (core, interface, call state, instantiation token) and what
/// FMI 3.0 adds to it.
pub struct Fmi3 {
    session: Session<Fmi3State>,
    /// fmi3InstantiateCoSimulation's eventModeUsed and earlyReturnAllowed.
    event_mode_used: bool,
    early_return_allowed: bool,
    /// Model Exchange: fmi3SetTime may not go before this (the start, the last event, the
    /// second-last completed integrator step: FMI 3.0 §3.2.1), and the last completed step.
    earliest_time: f64,
    last_completed_step: Option<f64>,
}

/// How FMI 3.0 names the counts of the Model Exchange vectors.
const COUNTS: CountNames = CountNames {
    states: "nContinuousStates",
    event_indicators: "nEventIndicators",
};

/// May this variable be set in `state` (FMI 3.0 §2.3; plus structural parameters in
/// Instantiated, as fmpy's start values do)?
fn settable(state: Fmi3State, var: &Variable) -> Result<()> {
    let input = var.causality == Causality::Input;
    let structural = var.causality == Causality::StructuralParameter;
    let tunable = var.causality == Causality::Parameter && var.variability == Variability::Tunable;
    let exact = var.initial == Some(Initial::Exact);
    let allowed = match state {
        Fmi3State::Instantiated => exact || input,
        Fmi3State::ConfigurationMode => structural,
        Fmi3State::InitializationMode => (exact && !structural) || input,
        Fmi3State::EventMode | Fmi3State::StepMode => input || tunable,
        Fmi3State::ContinuousTimeMode => input && var.variability == Variability::Continuous,
        Fmi3State::Terminated | Fmi3State::Fatal => false,
    };
    if allowed {
        return Ok(());
    }
    Err(match var.causality {
        _ if state == Fmi3State::ConfigurationMode => values::refused(
            var,
            "only structural parameters may be set in ConfigurationMode",
        ),
        Causality::StructuralParameter => values::refused(
            var,
            &format!(
                "it is a structural parameter: set it in Instantiated or ConfigurationMode, not \
                 in {}",
                state.name()
            ),
        ),
        _ => values::not_settable(var, state.name(), "fmi3ExitInitializationMode"),
    })
}

impl Fmi3 {
    /// `token`: the model's instantiation token, the token of its serialized FMU states.
    pub fn new(
        core: Box<dyn Core>,
        interface: Interface,
        token: &'static str,
        event_mode_used: bool,
        early_return_allowed: bool,
    ) -> Fmi3 {
        Fmi3 {
            session: Session::new(core, interface, token),
            event_mode_used,
            early_return_allowed,
            earliest_time: f64::NEG_INFINITY,
            last_completed_step: None,
        }
    }

    fn require(&self, function: Fmi3Function) -> Result<()> {
        self.session.require(function.rule())
    }

    /// The history of fmi3SetTime starts again at `earliest`.
    fn restart_history(&mut self, earliest: f64) {
        self.earliest_time = earliest;
        self.last_completed_step = None;
    }

    fn get<V: ValueType>(&mut self, refs: &[u32]) -> Result<Vec<V>> {
        self.require(Fmi3Function::Get)?;
        let core = &mut self.session.core;
        let mut out = Vec::with_capacity(refs.len());
        for &vr in refs {
            if vr == TIME && V::TYPE == VarType::Real {
                out.push(core.time());
            } else {
                let row = core.row(vr, V::TYPE)?;
                core.values(row, &mut out)?;
            }
        }
        Ok(values::typed(out))
    }

    /// `values`: nValues of them, converted from the caller's type.
    fn set(
        &mut self,
        function: Fmi3Function,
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
        let core = &self.session.core;
        let rows: Vec<Result<usize>> = refs.iter().map(|&vr| core.row(vr, var_type)).collect();
        // (an unknown reference counts as a scalar here and is refused below)
        let lengths = rows
            .iter()
            .map(|r| r.as_ref().map_or(1, |&row| core.length(row)));
        let expected: usize = lengths.clone().sum();
        if values.len() != expected {
            return Err(Error::Argument(if lengths.clone().all(|n| n == 1) {
                format!(
                    "nValues = {} for {} scalar variables",
                    values.len(),
                    refs.len()
                )
            } else {
                format!(
                    "nValues = {}, but these value references hold {expected} values",
                    values.len()
                )
            }));
        }
        let rows = rows.into_iter().collect::<Result<Vec<_>>>()?;
        let values = self.session.converted(&rows, values)?;
        self.set_rows(&rows, &values)
    }

    /// Set converted values. Model Exchange states may be set with fmi3SetFloat64 in Event and
    /// Continuous-Time Mode (FMI 3.0 §3.2.1), like fmi3SetContinuousStates: checked first,
    /// each value and then the vector as a whole.
    fn set_rows(&mut self, rows: &[usize], values: &[f64]) -> Result<()> {
        let state = self.session.state;
        let core = &mut self.session.core;
        let states_settable = self.session.interface == Interface::ModelExchange
            && matches!(state, Fmi3State::EventMode | Fmi3State::ContinuousTimeMode);
        let (mut other_rows, mut other_values, mut states) = (vec![], vec![], vec![]);
        let mut at = 0;
        for &row in rows {
            let n = core.length(row);
            match states_settable.then(|| core.state_index(row)).flatten() {
                Some(i) => states.push((row, i, values[at])),
                None => {
                    other_rows.push(row);
                    other_values.extend_from_slice(&values[at..at + n]);
                }
            }
            at += n;
        }
        let rule = |var: &Variable| settable(state, var);
        if states.is_empty() {
            return core.set(&other_rows, &other_values, &rule);
        }
        let table = core.info().variables;
        let mut x = core.continuous_states();
        for &(row, i, value) in &states {
            // every value against its limits, also one that a later value replaces in the call
            table[row].check_value(value)?;
            x[i] = value;
        }
        // then the vector as a whole (the model's own conditions, e.g. the tangent vector)
        core.check_continuous_states(&x)?;
        core.set(&other_rows, &other_values, &rule)?;
        core.set_continuous_states(&x)
    }
}

impl Boundary for Fmi3 {
    fn log(&self) -> &Log {
        self.session.core.log()
    }

    fn mark_fatal(&mut self) {
        self.session.state = Fmi3State::Fatal;
    }
}

/// The FMI 3.0 functions, as the C ABI calls them.
impl Fmi3 {
    pub fn state(&self) -> Fmi3State {
        self.session.state
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()> {
        self.require(Fmi3Function::SetDebugLogging)?;
        self.session.core.log_mut().set(on, categories)
    }

    pub fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()> {
        self.require(Fmi3Function::EnterInitializationMode)?;
        self.session.set_experiment(tolerance, start, stop)?;
        self.session.state = Fmi3State::InitializationMode;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::ExitInitializationMode)?;
        self.session.core.start(self.session.interface)?;
        self.restart_history(self.session.core.time());
        self.session.state = match self.session.interface {
            Interface::ModelExchange => Fmi3State::EventMode,
            Interface::CoSimulation if self.event_mode_used => Fmi3State::EventMode,
            Interface::CoSimulation => Fmi3State::StepMode,
        };
        Ok(())
    }

    pub fn enter_event_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::EnterEventMode)?;
        if self.session.interface == Interface::CoSimulation && !self.event_mode_used {
            return Err(Error::WrongInterface(
                "event mode was not asked for (eventModeUsed = false in \
                 fmi3InstantiateCoSimulation)"
                    .into(),
            ));
        }
        self.session.state = Fmi3State::EventMode;
        self.restart_history(self.session.core.time());
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<()> {
        self.require(Fmi3Function::Terminate)?;
        self.session.state = Fmi3State::Terminated;
        Ok(())
    }

    pub fn reset(&mut self) -> Result<()> {
        self.require(Fmi3Function::Reset)?;
        self.session.reset();
        self.restart_history(f64::NEG_INFINITY);
        Ok(())
    }

    pub fn enter_configuration_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::EnterConfigurationMode)?;
        let info = self.session.core.info();
        let structural = |v: &Variable| v.causality == Causality::StructuralParameter;
        if !info.variables.iter().any(structural) {
            return Err(Error::Unsupported(format!(
                "{} has no structural parameters (FMI 3.0 §2.3.2: then it must not be called)",
                info.identifier
            )));
        }
        self.session.state = Fmi3State::ConfigurationMode;
        Ok(())
    }

    pub fn exit_configuration_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::ExitConfigurationMode)?;
        self.session.state = Fmi3State::Instantiated;
        Ok(())
    }

    /// All values (arrays flattened) or an error; the ABI checks nValues against their number.
    pub fn get_float64(&mut self, refs: &[u32]) -> Result<Vec<f64>> {
        self.get(refs)
    }

    pub fn get_int32(&mut self, refs: &[u32]) -> Result<Vec<i32>> {
        self.get(refs)
    }

    pub fn get_boolean(&mut self, refs: &[u32]) -> Result<Vec<bool>> {
        self.get(refs)
    }

    pub fn get_uint64(&mut self, refs: &[u32]) -> Result<Vec<u64>> {
        self.get(refs)
    }

    /// A getter or setter of a type that no variable of these models has.
    pub fn no_variables_of(
        &mut self,
        function: Fmi3Function,
        type_name: &str,
        refs: &[u32],
    ) -> Result<()> {
        self.require(function)?;
        values::none_of_type(refs, type_name)
    }

    /// The values of the references in turn (arrays flattened).
    pub fn set_float64(&mut self, refs: &[u32], values: &[f64]) -> Result<()> {
        let values = values.iter().map(|&x| Ok(x)).collect();
        self.set(Fmi3Function::SetFloat64, refs, values, VarType::Real)
    }

    pub fn set_int32(&mut self, refs: &[u32], values: &[i32]) -> Result<()> {
        let values = values.iter().map(|&i| Ok(i as f64)).collect();
        self.set(Fmi3Function::SetOther, refs, values, VarType::Integer)
    }

    /// Booleans as the bytes the caller passed (anything but 0 and 1 is refused).
    pub fn set_boolean(&mut self, refs: &[u32], values: &[u8]) -> Result<()> {
        let values = values
            .iter()
            .map(|&b| {
                values::from_boolean(b.into(), |other| {
                    format!("must be fmi3False (0) or fmi3True (1), got the byte {other}")
                })
            })
            .collect();
        self.set(Fmi3Function::SetOther, refs, values, VarType::Boolean)
    }

    pub fn set_uint64(&mut self, refs: &[u32], values: &[u64]) -> Result<()> {
        let values = values.iter().map(|&u| values::from_u64(u)).collect();
        self.set(Fmi3Function::SetOther, refs, values, VarType::UInt64)
    }

    pub fn get_fmu_state(&mut self, existing: u64) -> Result<u64> {
        self.require(Fmi3Function::GetFMUState)?;
        self.session.save_state(existing)
    }

    pub fn set_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Fmi3Function::SetFMUState)?;
        self.session.restore_state(handle)?;
        self.restart_history(self.session.core.time());
        Ok(())
    }

    pub fn free_fmu_state(&mut self, handle: u64) -> Result<()> {
        self.require(Fmi3Function::FreeFMUState)?;
        self.session.free_state(handle)
    }

    pub fn serialize_fmu_state(&mut self, handle: u64) -> Result<Vec<u8>> {
        self.require(Fmi3Function::SerializeFMUState)?;
        self.session.serialize_state(handle)
    }

    pub fn deserialize_fmu_state(&mut self, blob: &[u8], existing: u64) -> Result<u64> {
        self.require(Fmi3Function::DeserializeFMUState)?;
        let without_event_mode =
            self.session.interface == Interface::CoSimulation && !self.event_mode_used;
        self.session.deserialize_state(blob, existing, |state| {
            if state == Fmi3State::EventMode && without_event_mode {
                return Err(
                    "the serialized state is in EventMode, but this instance was \
                            instantiated with eventModeUsed = false"
                        .into(),
                );
            }
            Ok(())
        })
    }

    /// Optional functions this FMU does not provide (interface checked, then refused).
    pub fn unsupported(&mut self, function: Fmi3Function, why: &str) -> Result<()> {
        calls::unsupported(self.require(function), why)
    }

    pub fn evaluate_discrete_states(&mut self) -> Result<()> {
        self.require(Fmi3Function::EvaluateDiscreteStates)?;
        Err(Error::Unsupported(
            "providesEvaluateDiscreteStates is not declared: these models have no clocked \
             partitions (the contact branch changes at events only)"
                .into(),
        ))
    }

    pub fn update_discrete_states(&mut self) -> Result<EventUpdate> {
        self.require(Fmi3Function::UpdateDiscreteStates)?;
        match self.session.interface {
            Interface::ModelExchange => self.session.event_update(),
            // The simulator switched the branch at the located contact already.
            Interface::CoSimulation => Ok(EventUpdate::default()),
        }
    }

    pub fn enter_continuous_time_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::EnterContinuousTimeMode)?;
        self.session.state = Fmi3State::ContinuousTimeMode;
        Ok(())
    }

    pub fn completed_integrator_step(&mut self) -> Result<(bool, bool)> {
        self.require(Fmi3Function::CompletedIntegratorStep)?;
        if let Some(previous) = self.last_completed_step {
            self.earliest_time = self.earliest_time.max(previous);
        }
        self.last_completed_step = Some(self.session.core.time());
        Ok((self.session.completed_integrator_step(), false))
    }

    pub fn set_time(&mut self, time: f64) -> Result<()> {
        self.require(Fmi3Function::SetTime)?;
        // non-finite times and times before the start: the instance's own message
        self.session.core.check_time(time)?;
        if time < self.earliest_time {
            return Err(Error::Value(format!(
                "time {time} is before {}, the last event or the second-last completed \
                 integrator step: FMI 3.0 allows going back in time only to there",
                self.earliest_time
            )));
        }
        self.session.core.set_time(time)
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        self.require(Fmi3Function::SetContinuousStates)?;
        self.session.set_continuous_states(x, COUNTS.states)
    }

    /// The derivatives, event indicators, states or nominals; `count` as the importer announced.
    pub fn exchange_vector(&mut self, which: ExchangeVector, count: usize) -> Result<Vec<f64>> {
        self.require(Fmi3Function::GetModelExchangeVectors)?;
        self.session.exchange_vector(which, count, COUNTS)
    }

    pub fn number_of_continuous_states(&mut self) -> Result<usize> {
        self.require(Fmi3Function::GetNumbers)?;
        Ok(self.session.core.state_count())
    }

    pub fn number_of_event_indicators(&mut self) -> Result<usize> {
        self.require(Fmi3Function::GetNumbers)?;
        Ok(self.session.core.event_indicator_count())
    }

    pub fn enter_step_mode(&mut self) -> Result<()> {
        self.require(Fmi3Function::EnterStepMode)?;
        self.session.state = Fmi3State::StepMode;
        Ok(())
    }

    /// With earlyReturnAllowed the step ends at the first located contact change inside it
    /// (earlyReturn, lastSuccessfulTime = the crossing); with eventModeUsed as well, the master
    /// is asked to go through event mode there. Without early return the step always reaches
    /// its end: the contact changes are handled inside it and no event is reported.
    pub fn do_step(&mut self, communication_point: f64, step_size: f64) -> Result<Fmi3StepResult> {
        self.require(Fmi3Function::DoStep)?;
        let core = &mut self.session.core;
        let stop = self.early_return_allowed && core.info().capabilities.step_events;
        let target = communication_point + step_size;
        let reached = core.do_step(communication_point, step_size, stop)?;
        let t = core.time();
        if reached == Reached::Event && core.log().enabled(log::EVENTS) {
            core.log().log(
                Status::Ok,
                log::EVENTS,
                &format!("contact change at t = {t}: early return"),
            );
        }
        let event = reached == Reached::Event;
        Ok(Fmi3StepResult {
            event_handling_needed: event && self.event_mode_used,
            terminate_simulation: false,
            early_return: event && t < target,
            last_successful_time: t,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{Declaration, ModelInfo};
    use crate::core::variables::{Index, Start};
    use crate::instance::{CallStateCheck, Settable};
    use crate::models::gear_pair::GearPair;

    /// A core with arrays whose length is a structural parameter: `k`, a parameter per lane,
    /// and `twice`, 2·k.
    const TABLE: &[Variable] = &[
        Variable::structural("lanes", 1, 3, (1.0, 64.0), "lanes"),
        Variable {
            dimensions: &[1],
            fmi3_only: true,
            ..Variable::parameter(
                "k",
                2,
                Variability::Fixed,
                Start::Real(1.0),
                (Some(0.0), None),
                None,
                "",
            )
        },
        Variable::array_local("twice", 3, &[1], None, "2 k"),
    ];

    struct ArrayCore {
        log: Log,
        k: Vec<f64>,
    }

    /// Methods the array tests never reach.
    macro_rules! unreached {
        ($(fn $name:ident($($parameters:tt)*) -> $ret:ty;)*) => {$(
            fn $name($($parameters)*) -> $ret {
                unreachable!("not called by the array tests")
            }
        )*};
    }

    impl Core for ArrayCore {
        fn info(&self) -> ModelInfo {
            ModelInfo {
                variables: TABLE,
                ..GearPair::INFO
            }
        }
        fn log(&self) -> &Log {
            &self.log
        }
        fn log_mut(&mut self) -> &mut Log {
            &mut self.log
        }
        fn row(&self, value_reference: u32, var_type: VarType) -> Result<usize> {
            Index::new(TABLE).row(TABLE, value_reference, var_type)
        }
        fn length(&self, row: usize) -> usize {
            if row == 0 {
                1
            } else {
                self.k.len()
            }
        }
        fn values(&mut self, row: usize, out: &mut Vec<f64>) -> Result<()> {
            match row {
                0 => out.push(self.k.len() as f64),
                1 => out.extend(&self.k),
                _ => out.extend(self.k.iter().map(|k| 2.0 * k)),
            }
            Ok(())
        }
        fn set(&mut self, rows: &[usize], values: &[f64], settable: Settable) -> Result<()> {
            let mut values = values.iter().copied();
            for &row in rows {
                settable(&TABLE[row])?;
                let mine: Vec<f64> = values.by_ref().take(self.length(row)).collect();
                match row {
                    0 => self.k.resize(mine[0] as usize, 1.0),
                    _ => self.k = mine,
                }
            }
            Ok(())
        }
        fn time(&self) -> f64 {
            0.0
        }
        unreached! {
            fn set_times(&mut self, _: f64, _: Option<f64>) -> Result<()>;
            fn start(&mut self, _: Interface) -> Result<()>;
            fn reset(&mut self) -> ();
            fn do_step(&mut self, _: f64, _: f64, _: bool) -> Result<Reached>;
            fn check_time(&self, _: f64) -> Result<()>;
            fn set_time(&mut self, _: f64) -> Result<()>;
            fn state_count(&self) -> usize;
            fn event_indicator_count(&self) -> usize;
            fn continuous_states(&self) -> Vec<f64>;
            fn nominals(&self) -> Vec<f64>;
            fn state_index(&self, _: usize) -> Option<usize>;
            fn check_continuous_states(&self, _: &[f64]) -> Result<()>;
            fn set_continuous_states(&mut self, _: &[f64]) -> Result<()>;
            fn derivatives(&self, _: &mut [f64]) -> Result<()>;
            fn event_indicators(&self, _: &mut [f64]) -> Result<()>;
            fn event_update(&mut self) -> Result<EventUpdate>;
            fn step_completed(&mut self) -> bool;
            fn save_state(&mut self, _: u8, _: u64) -> Result<u64>;
            fn saved_call_state(&self, _: u64) -> Result<u8>;
            fn restore_state(&mut self, _: u64) -> Result<u8>;
            fn free_state(&mut self, _: u64) -> Result<()>;
            fn serialize_state(&self, _: u64, _: &str) -> Result<Vec<u8>>;
            fn deserialize_state(&mut self, _: &[u8], _: &str, _: u64, _: CallStateCheck) -> Result<u64>;
        }
    }

    #[test]
    fn arrays_are_flattened_and_sized_by_their_structural_parameter() {
        let lanes = ArrayCore {
            log: Log::new(None, false),
            k: vec![1.0; 3],
        };
        let mut fmi3 = Fmi3::new(Box::new(lanes), Interface::CoSimulation, "", false, false);
        assert_eq!(
            fmi3.get_float64(&[2, 3]),
            Ok(vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
        );
        fmi3.set_uint64(&[1], &[4]).unwrap();
        assert_eq!(fmi3.get_float64(&[3]).unwrap().len(), 4);
        let refused = fmi3.set_float64(&[2], &[0.5; 3]).unwrap_err().to_string();
        assert_eq!(
            refused,
            "nValues = 3, but these value references hold 4 values"
        );
        fmi3.set_float64(&[2], &[0.5, 1.5, 2.5, 3.5]).unwrap();
        assert_eq!(fmi3.get_float64(&[0, 3]), Ok(vec![0.0, 1.0, 3.0, 5.0, 7.0]));
        // An unknown reference counts as one value, and is refused as unknown.
        let unknown = fmi3.set_float64(&[2, 9], &[0.0; 5]).unwrap_err();
        assert!(matches!(unknown, Error::Reference(_)), "{unknown:?}");
        let scalars = fmi3.set_uint64(&[1], &[]).unwrap_err().to_string();
        assert_eq!(scalars, "nValues = 0 for 1 scalar variables");
    }
}
