//! The FMI 3.0 call-state machine in one table (FMI 3.0.2 §2.3, §3.2, §4.2; the masks of the
//! Reference FMUs), for the states these FMUs can be in: they serve Model Exchange and
//! Co-Simulation (not Scheduled Execution), have no clocks and no tunable structural parameters
//! (so no Reconfiguration Mode), never return fmi3Discard (no Step Discarded) and offer no
//! intermediate update. As for FMI 2.0, a refused call changes nothing and never moves the
//! instance into an error state; values may be read in every state but Fatal.

use crate::fmi::calls::{call_states, Allowed, Rule, Scope};

call_states! {
    /// Event Mode follows initialization in both interfaces (Co-Simulation with eventModeUsed).
    Fmi3State {
        Instantiated => Nothing,
        ConfigurationMode => Nothing,
        InitializationMode => Nothing,
        EventMode => Either,
        /// Model Exchange only.
        ContinuousTimeMode => ModelExchange,
        /// Co-Simulation only.
        StepMode => CoSimulation,
        Terminated => Either,
        Fatal => Nothing,
    }
}

use Fmi3State::*;

/// Every FMI 3.0 function that takes an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi3Function {
    SetDebugLogging,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterEventMode,
    Terminate,
    Reset,
    /// fmi3Get{Float64, Int32, Boolean, UInt64, and the types no variable has}.
    Get,
    /// fmi3SetFloat64.
    SetFloat64,
    /// fmi3Set of every other type.
    SetOther,
    GetVariableDependencies,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    GetDirectionalDerivative,
    EnterConfigurationMode,
    ExitConfigurationMode,
    /// The clock functions (fmi3Get/SetClock, intervals, shifts): no clocks here.
    Clocks,
    EvaluateDiscreteStates,
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    /// fmi3GetContinuousStateDerivatives, GetEventIndicators, GetContinuousStates,
    /// GetNominalsOfContinuousStates.
    GetModelExchangeVectors,
    GetNumbers,
    EnterStepMode,
    GetOutputDerivatives,
    DoStep,
    ActivateModelPartition,
}

impl Fmi3Function {
    /// The states this function may be called in, and its interface: the table.
    pub fn rule(self) -> Rule<Fmi3State> {
        use Allowed::*;
        use Fmi3Function::*;
        use Scope::*;
        match self {
            SetDebugLogging
            | Reset
            | GetFMUState
            | SetFMUState
            | FreeFMUState
            | SerializedFMUStateSize
            | SerializeFMUState
            | DeserializeFMUState
            | Get
            | GetVariableDependencies
            | Clocks => (Except(&[]), Both),
            EnterInitializationMode | EnterConfigurationMode => (In(&[Instantiated]), Both),
            ExitConfigurationMode => (In(&[ConfigurationMode]), Both),
            ExitInitializationMode => (In(&[InitializationMode]), Both),
            // From Continuous-Time Mode (ME) or Step Mode (CS); already in Event Mode it is an
            // error (FMI 3.0 §3.2.1, §4.2.1; the Reference FMUs' mask).
            EnterEventMode => (In(&[ContinuousTimeMode, StepMode]), Both),
            Terminate => (In(&[EventMode, ContinuousTimeMode, StepMode]), Both),
            SetFloat64 => (Except(&[Terminated]), Both),
            // Types that cannot be continuous: not in Continuous-Time Mode (the Reference
            // FMUs' MASK_fmi3SetInt8).
            SetOther => (Except(&[ContinuousTimeMode, Terminated]), Both),
            GetDirectionalDerivative => (Except(&[Instantiated, ConfigurationMode]), Both),
            EvaluateDiscreteStates | UpdateDiscreteStates => (In(&[EventMode]), Both),
            EnterContinuousTimeMode => (In(&[EventMode]), ModelExchange),
            // "can only be called in Model Exchange" (FMI 3.0 §2.3.2)
            GetNumbers => (Except(&[]), ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => {
                (In(&[ContinuousTimeMode]), ModelExchange)
            }
            SetTime => (In(&[EventMode, ContinuousTimeMode]), ModelExchange),
            GetModelExchangeVectors => (
                Except(&[Instantiated, ConfigurationMode, StepMode]),
                ModelExchange,
            ),
            EnterStepMode => (In(&[EventMode]), CoSimulation),
            GetOutputDerivatives => (In(&[StepMode, Terminated]), CoSimulation),
            DoStep => (In(&[StepMode]), CoSimulation),
            // Scheduled Execution is not served.
            ActivateModelPartition => (In(&[]), CoSimulation),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::error::{Error, Result};
    use crate::core::model::Interface;
    use crate::fmi::calls::{self, CallState};

    fn check(function: Fmi3Function, interface: Interface, state: Fmi3State) -> Result<()> {
        calls::check(function.rule(), interface, state)
    }

    #[test]
    fn the_fmi3_table_matches_the_standard_where_it_matters() {
        let cs = Interface::CoSimulation;
        let me = Interface::ModelExchange;
        assert!(check(Fmi3Function::DoStep, cs, StepMode).is_ok());
        assert!(check(Fmi3Function::DoStep, cs, EventMode).is_err());
        assert!(check(Fmi3Function::EnterStepMode, cs, EventMode).is_ok());
        assert!(check(Fmi3Function::UpdateDiscreteStates, cs, EventMode).is_ok());
        assert!(check(Fmi3Function::UpdateDiscreteStates, cs, StepMode).is_err());
        assert!(check(Fmi3Function::SetContinuousStates, me, ContinuousTimeMode).is_ok());
        assert!(matches!(
            check(Fmi3Function::SetTime, cs, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(check(Fmi3Function::SetOther, me, ContinuousTimeMode).is_err());
        assert!(check(Fmi3Function::ExitConfigurationMode, cs, ConfigurationMode).is_ok());
        assert!(check(Fmi3Function::ActivateModelPartition, cs, StepMode).is_err());
        assert_eq!(check(Fmi3Function::Reset, cs, Fatal), Err(Error::Unusable));
        for &state in Fmi3State::ALL {
            assert_eq!(Fmi3State::from_code(state.code()), Some(state));
        }
    }
}
