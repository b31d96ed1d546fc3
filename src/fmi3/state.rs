//! The FMI 3.0 call-state machine in one table (FMI 3.0.2 §2.3, §3.2, §4.2; the masks of the
//! Reference FMUs), for the states these FMUs can be in: they serve Model Exchange and
//! Co-Simulation (not Scheduled Execution), have no clocks and no tunable structural parameters
//! (so no Reconfiguration Mode), never return fmi3Discard (no Step Discarded) and offer no
//! intermediate update. As for FMI 2.0, a refused call changes nothing and never moves the
//! instance into an error state; values may be read in every state but Fatal.

use crate::core::error::Result;
use crate::core::model::Interface;
use crate::fmi::calls::{self, CallState, Rule, Runs, Scope};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi3State {
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    /// Model Exchange only.
    ContinuousTimeMode,
    /// Co-Simulation only.
    StepMode,
    Terminated,
    Fatal,
}

use Fmi3State::*;

impl CallState for Fmi3State {
    const ALL: &'static [Fmi3State] = &[
        Instantiated,
        ConfigurationMode,
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepMode,
        Terminated,
        Fatal,
    ];
    const FATAL: Fmi3State = Fatal;

    fn name(self) -> &'static str {
        match self {
            Instantiated => "Instantiated",
            ConfigurationMode => "ConfigurationMode",
            InitializationMode => "InitializationMode",
            EventMode => "EventMode",
            ContinuousTimeMode => "ContinuousTimeMode",
            StepMode => "StepMode",
            Terminated => "Terminated",
            Fatal => "Fatal",
        }
    }

    /// Event Mode follows initialization in both interfaces (Co-Simulation with eventModeUsed).
    fn runs(self) -> Runs {
        match self {
            Instantiated | ConfigurationMode | InitializationMode | Fatal => Runs::Nothing,
            ContinuousTimeMode => Runs::ModelExchange,
            StepMode => Runs::CoSimulation,
            EventMode | Terminated => Runs::Either,
        }
    }
}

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

const USABLE: &[Fmi3State] = &[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
];

impl Fmi3Function {
    /// The states this function may be called in, and its interface: the table.
    pub fn rule(self) -> Rule<Fmi3State> {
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
            | Clocks => (USABLE, Both),
            EnterInitializationMode | EnterConfigurationMode => (&[Instantiated], Both),
            ExitConfigurationMode => (&[ConfigurationMode], Both),
            ExitInitializationMode => (&[InitializationMode], Both),
            // From Continuous-Time Mode (ME) or Step Mode (CS); already in Event Mode it is an
            // error (FMI 3.0 §3.2.1, §4.2.1; the Reference FMUs' mask).
            EnterEventMode => (&[ContinuousTimeMode, StepMode], Both),
            Terminate => (&[EventMode, ContinuousTimeMode, StepMode], Both),
            SetFloat64 => (
                &[
                    Instantiated,
                    ConfigurationMode,
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepMode,
                ],
                Both,
            ),
            // Types that cannot be continuous: not in Continuous-Time Mode (the Reference
            // FMUs' MASK_fmi3SetInt8).
            SetOther => (
                &[
                    Instantiated,
                    ConfigurationMode,
                    InitializationMode,
                    EventMode,
                    StepMode,
                ],
                Both,
            ),
            GetDirectionalDerivative => (
                &[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepMode,
                    Terminated,
                ],
                Both,
            ),
            EvaluateDiscreteStates | UpdateDiscreteStates => (&[EventMode], Both),
            EnterContinuousTimeMode => (&[EventMode], ModelExchange),
            // "can only be called in Model Exchange" (FMI 3.0 §2.3.2)
            GetNumbers => (USABLE, ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => (&[ContinuousTimeMode], ModelExchange),
            SetTime => (&[EventMode, ContinuousTimeMode], ModelExchange),
            GetModelExchangeVectors => (
                &[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    Terminated,
                ],
                ModelExchange,
            ),
            EnterStepMode => (&[EventMode], CoSimulation),
            GetOutputDerivatives => (&[StepMode, Terminated], CoSimulation),
            DoStep => (&[StepMode], CoSimulation),
            // Scheduled Execution is not served.
            ActivateModelPartition => (&[], CoSimulation),
        }
    }

    /// Is the call allowed for an instance of `interface` in `state`?
    pub fn check(self, interface: Interface, state: Fmi3State) -> Result<()> {
        calls::check(self.rule(), interface, state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::error::Error;

    #[test]
    fn the_table_matches_the_standard_where_it_matters() {
        let cs = Interface::CoSimulation;
        let me = Interface::ModelExchange;
        assert!(Fmi3Function::DoStep.check(cs, StepMode).is_ok());
        assert!(Fmi3Function::DoStep.check(cs, EventMode).is_err());
        assert!(Fmi3Function::EnterStepMode.check(cs, EventMode).is_ok());
        assert!(Fmi3Function::UpdateDiscreteStates
            .check(cs, EventMode)
            .is_ok());
        assert!(Fmi3Function::UpdateDiscreteStates
            .check(cs, StepMode)
            .is_err());
        assert!(Fmi3Function::SetContinuousStates
            .check(me, ContinuousTimeMode)
            .is_ok());
        assert!(matches!(
            Fmi3Function::SetTime.check(cs, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(Fmi3Function::SetOther
            .check(me, ContinuousTimeMode)
            .is_err());
        assert!(Fmi3Function::ExitConfigurationMode
            .check(cs, ConfigurationMode)
            .is_ok());
        assert!(Fmi3Function::ActivateModelPartition
            .check(cs, StepMode)
            .is_err());
        assert_eq!(Fmi3Function::Reset.check(cs, Fatal), Err(Error::Unusable));
        for &state in Fmi3State::ALL {
            assert_eq!(Fmi3State::from_code(state.code()), Some(state));
        }
    }
}
