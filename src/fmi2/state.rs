//! The FMI 2.0 call-state machine in one table: for every function, the states it may be called
//! in (FMI 2.0.4 §3.2.3 for Model Exchange, §4.2.4 for Co-Simulation, as the Reference FMUs'
//! masks), and which interface it belongs to. Deviations, both lenient where importers rely on it
//! and nothing unsafe follows: values may be read in Instantiated (masters read
//! right after setting), and a refused call never moves the instance into the standard's `error`
//! state — it changes nothing and the instance stays usable. A caught panic makes it Fatal.

use crate::core::error::Result;
use crate::core::model::Interface;
use crate::fmi::calls::{self, CallState, Rule, Runs, Scope};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi2State {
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

use Fmi2State::*;

impl CallState for Fmi2State {
    const ALL: &'static [Fmi2State] = &[
        Instantiated,
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepComplete,
        Terminated,
        Fatal,
    ];
    const FATAL: Fmi2State = Fatal;

    fn name(self) -> &'static str {
        match self {
            Instantiated => "Instantiated",
            InitializationMode => "InitializationMode",
            EventMode => "EventMode",
            ContinuousTimeMode => "ContinuousTimeMode",
            StepComplete => "StepComplete",
            Terminated => "Terminated",
            Fatal => "Fatal",
        }
    }

    fn runs(self) -> Runs {
        match self {
            Instantiated | InitializationMode | Fatal => Runs::Nothing,
            EventMode | ContinuousTimeMode => Runs::ModelExchange,
            StepComplete => Runs::CoSimulation,
            Terminated => Runs::Either,
        }
    }
}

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

const USABLE: &[Fmi2State] = &[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepComplete,
    Terminated,
];
const READABLE: &[Fmi2State] = USABLE;
const AFTER_INITIALIZATION: &[Fmi2State] = &[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepComplete,
    Terminated,
];

impl Fmi2Function {
    /// The states this function may be called in, and its interface: the table.
    pub fn rule(self) -> Rule<Fmi2State> {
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
            | DeSerializeFMUstate => (USABLE, Both),
            SetupExperiment | EnterInitializationMode => (&[Instantiated], Both),
            ExitInitializationMode => (&[InitializationMode], Both),
            Terminate => (&[EventMode, ContinuousTimeMode, StepComplete], Both),
            GetReal | GetInteger | GetBoolean | GetString => (READABLE, Both),
            SetReal => (
                &[
                    Instantiated,
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    StepComplete,
                ],
                Both,
            ),
            SetInteger | SetBoolean | SetString => (
                &[Instantiated, InitializationMode, EventMode, StepComplete],
                Both,
            ),
            GetDirectionalDerivative => (AFTER_INITIALIZATION, Both),
            EnterEventMode => (&[EventMode, ContinuousTimeMode], ModelExchange),
            NewDiscreteStates | EnterContinuousTimeMode => (&[EventMode], ModelExchange),
            CompletedIntegratorStep | SetContinuousStates => (&[ContinuousTimeMode], ModelExchange),
            SetTime => (&[EventMode, ContinuousTimeMode], ModelExchange),
            GetDerivatives => (&[EventMode, ContinuousTimeMode, Terminated], ModelExchange),
            GetEventIndicators | GetContinuousStates => (
                &[
                    InitializationMode,
                    EventMode,
                    ContinuousTimeMode,
                    Terminated,
                ],
                ModelExchange,
            ),
            GetNominalsOfContinuousStates => (
                &[Instantiated, EventMode, ContinuousTimeMode, Terminated],
                ModelExchange,
            ),
            SetRealInputDerivatives => (
                &[Instantiated, InitializationMode, StepComplete],
                CoSimulation,
            ),
            GetRealOutputDerivatives => (&[StepComplete, Terminated], CoSimulation),
            DoStep => (&[StepComplete], CoSimulation),
            // No step is ever in progress; refused in every state, with an explanation.
            CancelStep => (&[], CoSimulation),
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                (&[StepComplete, Terminated], CoSimulation)
            }
        }
    }

    /// Is the call allowed for an instance of `interface` in `state`?
    pub fn check(self, interface: Interface, state: Fmi2State) -> Result<()> {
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
        assert!(Fmi2Function::DoStep.check(cs, StepComplete).is_ok());
        assert!(Fmi2Function::DoStep.check(cs, Instantiated).is_err());
        assert!(matches!(
            Fmi2Function::DoStep.check(me, EventMode),
            Err(Error::WrongInterface(_))
        ));
        assert!(Fmi2Function::NewDiscreteStates.check(me, EventMode).is_ok());
        assert!(Fmi2Function::NewDiscreteStates
            .check(me, ContinuousTimeMode)
            .is_err());
        assert!(Fmi2Function::SetContinuousStates
            .check(me, ContinuousTimeMode)
            .is_ok());
        assert!(Fmi2Function::SetInteger
            .check(me, ContinuousTimeMode)
            .is_err());
        assert!(Fmi2Function::SetReal.check(me, ContinuousTimeMode).is_ok());
        assert!(Fmi2Function::GetReal.check(cs, Instantiated).is_ok());
        assert_eq!(Fmi2Function::Reset.check(cs, Fatal), Err(Error::Unusable));
        assert!(Fmi2Function::CancelStep.check(cs, StepComplete).is_err());
        for &state in Fmi2State::ALL {
            assert_eq!(Fmi2State::from_code(state.code()), Some(state));
        }
    }
}
