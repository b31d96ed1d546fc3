//! The FMI 2.0 call-state machine in one table: for every function, the states it may be called
//! in (FMI 2.0.4 §3.2.3 for Model Exchange, §4.2.4 for Co-Simulation, as the Reference FMUs'
//! masks), and which interface it belongs to. Deviations, both lenient where importers rely on it
//! and nothing unsafe follows: values may be read in Instantiated (masters read
//! right after setting), and a refused call never moves the instance into the standard's `error`
//! state — it changes nothing and the instance stays usable. A caught panic makes it Fatal.

use crate::fmi::calls::{call_states, Allowed, Rule, Scope};

call_states! {
    Fmi2State {
        Instantiated => Nothing,
        InitializationMode => Nothing,
        /// Model Exchange only.
        EventMode => ModelExchange,
        /// Model Exchange only.
        ContinuousTimeMode => ModelExchange,
        /// Co-Simulation only (these FMUs never return fmi2Pending: no StepInProgress).
        StepComplete => CoSimulation,
        Terminated => Either,
        Fatal => Nothing,
    }
}

use Fmi2State::*;

/// Every FMI 2.0 function that takes an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi2Function {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Fmi2Function {
    /// The states this function may be called in, and its interface: the table.
    pub fn rule(self) -> Rule<Fmi2State> {
        use Allowed::*;
        use Fmi2Function::*;
        use Scope::*;
        match self {
            SetDebugLogging
            | Reset
            | GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate
            | GetReal
            | GetInteger
            | GetBoolean
            | GetString => (Except(&[]), Both),
            SetupExperiment | EnterInitializationMode => (In(&[Instantiated]), Both),
            ExitInitializationMode => (In(&[InitializationMode]), Both),
            Terminate => (In(&[EventMode, ContinuousTimeMode, StepComplete]), Both),
            SetReal => (Except(&[Terminated]), Both),
            SetInteger | SetBoolean | SetString => {
                (Except(&[ContinuousTimeMode, Terminated]), Both)
            }
            GetDirectionalDerivative => (Except(&[Instantiated]), Both),
            EnterEventMode => (In(&[EventMode, ContinuousTimeMode]), ModelExchange),
            NewDiscreteStates | EnterContinuousTimeMode => (In(&[EventMode]), ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => {
                (In(&[ContinuousTimeMode]), ModelExchange)
            }
            SetTime => (In(&[EventMode, ContinuousTimeMode]), ModelExchange),
            GetDerivatives => (
                In(&[EventMode, ContinuousTimeMode, Terminated]),
                ModelExchange,
            ),
            GetEventIndicators | GetContinuousStates => {
                (Except(&[Instantiated, StepComplete]), ModelExchange)
            }
            GetNominalsOfContinuousStates => {
                (Except(&[InitializationMode, StepComplete]), ModelExchange)
            }
            SetRealInputDerivatives => (
                In(&[Instantiated, InitializationMode, StepComplete]),
                CoSimulation,
            ),
            GetRealOutputDerivatives => (In(&[StepComplete, Terminated]), CoSimulation),
            DoStep => (In(&[StepComplete]), CoSimulation),
            // No step is ever in progress; refused in every state, with an explanation.
            CancelStep => (In(&[]), CoSimulation),
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                (In(&[StepComplete, Terminated]), CoSimulation)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::error::{Error, Result};
    use crate::core::model::Interface;
    use crate::fmi::calls::{self, CallState};

    fn check(function: Fmi2Function, interface: Interface, state: Fmi2State) -> Result<()> {
        calls::check(function.rule(), interface, state)
    }

    #[test]
    fn the_fmi2_table_matches_the_standard_where_it_matters() {
        let cs = Interface::CoSimulation;
        let me = Interface::ModelExchange;
        assert!(check(Fmi2Function::DoStep, cs, StepComplete).is_ok());
        assert!(check(Fmi2Function::DoStep, cs, Instantiated).is_err());
        assert!(matches!(
            check(Fmi2Function::DoStep, me, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(check(Fmi2Function::NewDiscreteStates, me, EventMode).is_ok());
        assert!(check(Fmi2Function::NewDiscreteStates, me, ContinuousTimeMode).is_err());
        assert!(check(Fmi2Function::SetContinuousStates, me, ContinuousTimeMode).is_ok());
        assert!(check(Fmi2Function::SetInteger, me, ContinuousTimeMode).is_err());
        assert!(check(Fmi2Function::SetReal, me, ContinuousTimeMode).is_ok());
        assert!(check(Fmi2Function::GetReal, cs, Instantiated).is_ok());
        assert_eq!(check(Fmi2Function::Reset, cs, Fatal), Err(Error::Unusable));
        assert!(check(Fmi2Function::CancelStep, cs, StepComplete).is_err());
        for &state in Fmi2State::ALL {
            assert_eq!(Fmi2State::from_code(state.code()), Some(state));
        }
    }
}
