//! The FMI 3.0 call-state machine in one table (FMI 3.0.2 §2.3, §3.2, §4.2; the masks of the
//! Reference FMUs), for the states these FMUs can be in: they serve Model Exchange and
//! Co-Simulation (not Scheduled Execution), have no clocks and no tunable structural parameters
//! (so no Reconfiguration Mode), never return fmi3Discard (no Step Discarded) and offer no
//! intermediate update. As for FMI 2.0, a refused call changes nothing and never moves the
//! instance into an error state; values may be read in every state but Fatal.

use crate::core::error::Error;
use crate::core::model::Interface;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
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

impl State {
    pub const ALL: [State; 8] = [
        State::Instantiated,
        State::ConfigurationMode,
        State::InitializationMode,
        State::EventMode,
        State::ContinuousTimeMode,
        State::StepMode,
        State::Terminated,
        State::Fatal,
    ];

    const fn bit(self) -> u16 {
        1 << self as u16
    }

    /// The code of the state in saved FMU states.
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<State> {
        State::ALL.get(code as usize).copied()
    }

    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::ConfigurationMode => "ConfigurationMode",
            State::InitializationMode => "InitializationMode",
            State::EventMode => "EventMode",
            State::ContinuousTimeMode => "ContinuousTimeMode",
            State::StepMode => "StepMode",
            State::Terminated => "Terminated",
            State::Fatal => "Fatal",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Belongs {
    Both,
    ModelExchange,
    CoSimulation,
}

/// Every FMI 3.0 function that takes an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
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

use State::*;

const fn mask(states: &[State]) -> u16 {
    let mut bits = 0;
    let mut i = 0;
    while i < states.len() {
        bits |= states[i].bit();
        i += 1;
    }
    bits
}

const USABLE: u16 = mask(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
]);

impl Function {
    /// The states this function may be called in, and its interface: the table.
    pub const fn rule(self) -> (u16, Belongs) {
        use Belongs::*;
        use Function::*;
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
            EnterInitializationMode | EnterConfigurationMode => (mask(&[Instantiated]), Both),
            ExitConfigurationMode => (mask(&[ConfigurationMode]), Both),
            ExitInitializationMode => (mask(&[InitializationMode]), Both),
            // From Continuous-Time Mode (ME) or Step Mode (CS); already in Event Mode it is an
            // error (FMI 3.0 §3.2.1, §4.2.1; the Reference FMUs' mask).
            EnterEventMode => (mask(&[ContinuousTimeMode, StepMode]), Both),
            Terminate => (mask(&[EventMode, ContinuousTimeMode, StepMode]), Both),
            SetFloat64 => (
                mask(&[
                    Instantiated,
                    ConfigurationMode,
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepMode,
                ]),
                Both,
            ),
            // Types that cannot be continuous: not in Continuous-Time Mode (the Reference
            // FMUs' MASK_fmi3SetInt8).
            SetOther => (
                mask(&[
                    Instantiated,
                    ConfigurationMode,
                    InitializationMode,
                    EventMode,
                    StepMode,
                ]),
                Both,
            ),
            GetDirectionalDerivative => (
                mask(&[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepMode,
                    Terminated,
                ]),
                Both,
            ),
            EvaluateDiscreteStates | UpdateDiscreteStates => (mask(&[EventMode]), Both),
            EnterContinuousTimeMode => (mask(&[EventMode]), ModelExchange),
            // "can only be called in Model Exchange" (FMI 3.0 §2.3.2)
            GetNumbers => (USABLE, ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => {
                (mask(&[ContinuousTimeMode]), ModelExchange)
            }
            SetTime => (mask(&[EventMode, ContinuousTimeMode]), ModelExchange),
            GetModelExchangeVectors => (
                mask(&[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    Terminated,
                ]),
                ModelExchange,
            ),
            EnterStepMode => (mask(&[EventMode]), CoSimulation),
            GetOutputDerivatives => (mask(&[StepMode, Terminated]), CoSimulation),
            DoStep => (mask(&[StepMode]), CoSimulation),
            // Scheduled Execution is not served.
            ActivateModelPartition => (0, CoSimulation),
        }
    }

    /// Is the call allowed for an instance of `interface` in `state`?
    pub fn check(self, interface: Interface, state: State) -> Result<(), Error> {
        let (allowed, belongs) = self.rule();
        let other = match (belongs, interface) {
            (Belongs::ModelExchange, Interface::CoSimulation) => Some("Model Exchange"),
            (Belongs::CoSimulation, Interface::ModelExchange) => Some("Co-Simulation"),
            _ => None,
        };
        if let Some(kind) = other {
            return Err(Error::WrongInterface(format!(
                "a {kind} function, but this instance was instantiated for the other interface"
            )));
        }
        if state == Fatal {
            return Err(Error::Unusable);
        }
        if allowed & state.bit() != 0 {
            return Ok(());
        }
        Err(Error::NotAllowed {
            state: state.name(),
            allowed: State::ALL
                .iter()
                .filter(|s| allowed & s.bit() != 0)
                .map(|s| s.name())
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_matches_the_standard_where_it_matters() {
        let cs = Interface::CoSimulation;
        let me = Interface::ModelExchange;
        assert!(Function::DoStep.check(cs, StepMode).is_ok());
        assert!(Function::DoStep.check(cs, EventMode).is_err());
        assert!(Function::EnterStepMode.check(cs, EventMode).is_ok());
        assert!(Function::UpdateDiscreteStates.check(cs, EventMode).is_ok());
        assert!(Function::UpdateDiscreteStates.check(cs, StepMode).is_err());
        assert!(Function::SetContinuousStates
            .check(me, ContinuousTimeMode)
            .is_ok());
        assert!(matches!(
            Function::SetTime.check(cs, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(Function::SetOther.check(me, ContinuousTimeMode).is_err());
        assert!(Function::ExitConfigurationMode
            .check(cs, ConfigurationMode)
            .is_ok());
        assert!(Function::ActivateModelPartition
            .check(cs, StepMode)
            .is_err());
        assert_eq!(Function::Reset.check(cs, Fatal), Err(Error::Unusable));
        for state in State::ALL {
            assert_eq!(State::from_code(state.code()), Some(state));
        }
    }
}
