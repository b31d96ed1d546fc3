//! The FMI 2.0 call-state machine in one table: for every function, the states it may be called
//! in (FMI 2.0.4 §3.2.3 for Model Exchange, §4.2.4 for Co-Simulation, as the Reference FMUs'
//! masks), and which interface it belongs to. Deviations, both lenient where importers rely on it
//! and nothing unsafe follows: values may be read in Instantiated (masters read
//! right after setting), and a refused call never moves the instance into the standard's `error`
//! state — it changes nothing and the instance stays usable. A caught panic makes it Fatal.

use crate::core::error::Error;
use crate::core::model::Interface;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    /// Model Exchange only.
    EventMode,
    /// Model Exchange only.
    ContinuousTimeMode,
    /// Co-Simulation only (these FMUs never return fmi2Pending: no StepInProgress).
    StepComplete,
    Terminated,
    Fatal,
}

impl State {
    pub const ALL: [State; 7] = [
        State::Instantiated,
        State::InitializationMode,
        State::EventMode,
        State::ContinuousTimeMode,
        State::StepComplete,
        State::Terminated,
        State::Fatal,
    ];

    const fn bit(self) -> u8 {
        1 << self as u8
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
            State::InitializationMode => "InitializationMode",
            State::EventMode => "EventMode",
            State::ContinuousTimeMode => "ContinuousTimeMode",
            State::StepComplete => "StepComplete",
            State::Terminated => "Terminated",
            State::Fatal => "Fatal",
        }
    }
}

/// Which interface a function belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Belongs {
    Both,
    ModelExchange,
    CoSimulation,
}

/// Every FMI 2.0 function that takes an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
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

use State::*;

const fn mask(states: &[State]) -> u8 {
    let mut bits = 0;
    let mut i = 0;
    while i < states.len() {
        bits |= states[i].bit();
        i += 1;
    }
    bits
}

const USABLE: u8 = mask(&[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepComplete,
    Terminated,
]);
const READABLE: u8 = USABLE;
const AFTER_INITIALIZATION: u8 = mask(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepComplete,
    Terminated,
]);

impl Function {
    /// The states this function may be called in, and its interface: the table.
    pub const fn rule(self) -> (u8, Belongs) {
        use Belongs::*;
        use Function::*;
        match self {
            SetDebugLogging
            | Reset
            | GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => (USABLE, Both),
            SetupExperiment | EnterInitializationMode => (mask(&[Instantiated]), Both),
            ExitInitializationMode => (mask(&[InitializationMode]), Both),
            Terminate => (mask(&[EventMode, ContinuousTimeMode, StepComplete]), Both),
            GetReal | GetInteger | GetBoolean | GetString => (READABLE, Both),
            SetReal => (
                mask(&[
                    Instantiated,
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepComplete,
                ]),
                Both,
            ),
            SetInteger | SetBoolean | SetString => (
                mask(&[Instantiated, InitializationMode, EventMode, StepComplete]),
                Both,
            ),
            GetDirectionalDerivative => (AFTER_INITIALIZATION, Both),
            EnterEventMode => (mask(&[EventMode, ContinuousTimeMode]), ModelExchange),
            NewDiscreteStates | EnterContinuousTimeMode => (mask(&[EventMode]), ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => {
                (mask(&[ContinuousTimeMode]), ModelExchange)
            }
            SetTime => (mask(&[EventMode, ContinuousTimeMode]), ModelExchange),
            GetDerivatives => (
                mask(&[EventMode, ContinuousTimeMode, Terminated]),
                ModelExchange,
            ),
            GetEventIndicators | GetContinuousStates => (
                mask(&[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    Terminated,
                ]),
                ModelExchange,
            ),
            GetNominalsOfContinuousStates => (
                mask(&[Instantiated, EventMode, ContinuousTimeMode, Terminated]),
                ModelExchange,
            ),
            SetRealInputDerivatives => (
                mask(&[Instantiated, InitializationMode, StepComplete]),
                CoSimulation,
            ),
            GetRealOutputDerivatives => (mask(&[StepComplete, Terminated]), CoSimulation),
            DoStep => (mask(&[StepComplete]), CoSimulation),
            // No step is ever in progress; refused in every state, with an explanation.
            CancelStep => (0, CoSimulation),
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                (mask(&[StepComplete, Terminated]), CoSimulation)
            }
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
        assert!(Function::DoStep.check(cs, StepComplete).is_ok());
        assert!(Function::DoStep.check(cs, Instantiated).is_err());
        assert!(matches!(
            Function::DoStep.check(me, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(Function::NewDiscreteStates.check(me, EventMode).is_ok());
        assert!(Function::NewDiscreteStates
            .check(me, ContinuousTimeMode)
            .is_err());
        assert!(Function::SetContinuousStates
            .check(me, ContinuousTimeMode)
            .is_ok());
        assert!(Function::SetInteger.check(me, ContinuousTimeMode).is_err());
        assert!(Function::SetReal.check(me, ContinuousTimeMode).is_ok());
        assert!(Function::GetReal.check(cs, Instantiated).is_ok());
        assert_eq!(Function::Reset.check(cs, Fatal), Err(Error::Unusable));
        assert!(Function::CancelStep.check(cs, StepComplete).is_err());
        for state in State::ALL {
            assert_eq!(State::from_code(state.code()), Some(state));
        }
    }
}
