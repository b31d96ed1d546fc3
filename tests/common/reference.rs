//! The reference FMI state machines, written from the standards independently of the library:
//! FMI 2.0.4 §3.2.3 (Model Exchange) and §4.2.4 (Co-Simulation), FMI 3.0.2 §2.3 (common states),
//! §3.2 (Model Exchange) and §4.2 (Co-Simulation), as the Modelica Reference FMUs' masks
//! implement them, with the leniencies the FMU documents: values may be read in every state,
//! inputs set in Instantiated, fmi3SetTime in Event Mode and past a defined stop time; a refused
//! call returns fmiXError, changes nothing and keeps the state (no `error` state).
//!
//! The misuse matrices and the random call sequences both ask this one table.

use crate::common::variables::{Kind, Model, Version};
use gearpair::core::variables::{Variability, Variable};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    Instantiated,
    /// FMI 3.0 only, for models with structural parameters.
    Configuration,
    Initialization,
    /// Model Exchange, and FMI 3.0 Co-Simulation with eventModeUsed.
    Event,
    /// Model Exchange only.
    Continuous,
    /// Co-Simulation: FMI 2.0's StepComplete, FMI 3.0's Step Mode.
    Step,
    Terminated,
}
use State::*;

pub const STATES: [State; 7] = [
    Instantiated,
    Configuration,
    Initialization,
    Event,
    Continuous,
    Step,
    Terminated,
];

impl State {
    /// As the standard names it.
    pub fn name(self, version: Version) -> &'static str {
        match (self, version) {
            (Instantiated, _) => "Instantiated",
            (Configuration, _) => "ConfigurationMode",
            (Initialization, _) => "InitializationMode",
            (Event, _) => "EventMode",
            (Continuous, _) => "ContinuousTimeMode",
            (Step, Version::Fmi2) => "StepComplete",
            (Step, Version::Fmi3) => "StepMode",
            (Terminated, _) => "Terminated",
        }
    }

    /// After the end of initialization: the interface runs (also when terminated).
    pub fn running(self) -> bool {
        matches!(self, Event | Continuous | Step | Terminated)
    }

    /// Can an instance of `model` and `interface` be in this state?
    pub fn reachable(self, version: Version, model: Model, interface: Interface) -> bool {
        match self {
            Configuration => version == Version::Fmi3 && model.has_structural_parameters(),
            Event => interface.event_mode(),
            Continuous => interface.is_me(),
            Step => !interface.is_me(),
            _ => true,
        }
    }
}

/// How an instance was instantiated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Interface {
    Me,
    /// FMI 3.0's eventModeUsed and earlyReturnAllowed (both false in FMI 2.0).
    Cs {
        event_mode: bool,
        early_return: bool,
    },
}

pub const CS: Interface = Interface::Cs {
    event_mode: false,
    early_return: false,
};

impl Interface {
    pub fn is_me(self) -> bool {
        self == Interface::Me
    }

    /// Can the instance be in Event Mode?
    pub fn event_mode(self) -> bool {
        match self {
            Interface::Me => true,
            Interface::Cs { event_mode, .. } => event_mode,
        }
    }

    pub fn early_return(self) -> bool {
        matches!(
            self,
            Interface::Cs {
                early_return: true,
                ..
            }
        )
    }

    pub fn name(self) -> &'static str {
        if self.is_me() {
            "Model Exchange"
        } else {
            "Co-Simulation"
        }
    }
}

/// The interfaces an instance of `model` can have: none in a version that does not serve it,
/// Model Exchange where it is served so, and in FMI 3.0 Co-Simulation every combination of
/// eventModeUsed and earlyReturnAllowed, eventModeUsed only with hasEventMode.
pub fn interfaces(version: Version, model: Model) -> Vec<Interface> {
    if !model.served_in(version) {
        return Vec::new();
    }
    let mut all = vec![CS];
    if model.has_model_exchange() {
        all.insert(0, Interface::Me);
    }
    if version == Version::Fmi3 {
        for (event_mode, early_return) in [(false, true), (true, false), (true, true)] {
            if model.has_event_mode() || !event_mode {
                all.push(Interface::Cs {
                    event_mode,
                    early_return,
                });
            }
        }
    }
    all
}

/// Every (model, interface, state) an instance can be in.
pub fn instances(version: Version) -> Vec<(Model, Interface, State)> {
    let mut all = Vec::new();
    for model in crate::common::variables::models() {
        for interface in interfaces(version, model) {
            for state in STATES {
                if state.reachable(version, model, interface) {
                    all.push((model, interface, state));
                }
            }
        }
    }
    all
}

// ---- setting variables ------------------------------------------------------------------------

/// May a variable of this kind (and variability) be set in `state`? FMI 2.0 §3.2.3 and §4.2.4,
/// FMI 3.0 §2.3.3–§2.3.6, §3.2.1, §4.2.1; the continuous states of FMI 3.0 Model Exchange in
/// Event and Continuous-Time Mode are not in here (see `me_state_settable`).
pub fn settable(v: &Variable, state: State) -> bool {
    let kind = Kind::of(v);
    let input = kind == Kind::Input;
    match state {
        // initial = "exact" (parameters, initial conditions), and inputs.
        Instantiated => !kind.calculated(),
        Configuration => kind == Kind::StructuralParameter,
        Initialization => !kind.calculated() && kind != Kind::StructuralParameter,
        Event | Step => input || kind == Kind::TunableParameter,
        Continuous => input && v.variability == Variability::Continuous,
        Terminated => false,
    }
}

/// FMI 3.0 §3.2.1: in Model Exchange the continuous states may be set with fmi3SetFloat64 in
/// Event and Continuous-Time Mode, checked as fmi3SetContinuousStates checks them.
pub fn me_state_settable(
    version: Version,
    model: Model,
    vr: u32,
    state: State,
    interface: Interface,
) -> bool {
    version == Version::Fmi3
        && interface.is_me()
        && matches!(state, Event | Continuous)
        && model.state_index(vr).is_some()
}

/// The message of a set that `settable` refuses (after "fmiXSetY: ").
pub fn set_refusal(v: &Variable, state: State, version: Version) -> String {
    let name = state.name(version);
    let exit = format!("{}ExitInitializationMode", version.prefix());
    let why = match Kind::of(v) {
        _ if state == Configuration => {
            "only structural parameters may be set in ConfigurationMode".to_string()
        }
        kind if kind.calculated() => "it is calculated by the model".to_string(),
        Kind::StructuralParameter => format!(
            "it is a structural parameter: set it in Instantiated or ConfigurationMode, not in \
             {name}"
        ),
        Kind::ExactOutput => format!(
            "it is an output whose start value (the initial condition) can only be set before \
             {exit}; now in state {name}"
        ),
        Kind::Input => format!("only continuous inputs may be set in {name}"),
        _ => format!(
            "it is a {:?} parameter and the instance is in state {name}",
            v.variability
        ),
    };
    format!("cannot set {}: {why}", v.name)
}

// ---- the functions ----------------------------------------------------------------------------

/// Which interface a function belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Belongs {
    Both,
    Me,
    Cs,
    /// FMI 3.0 Scheduled Execution, which these FMUs do not serve.
    Se,
}

/// Where a function may be called.
#[derive(Clone, Copy, Debug)]
pub struct Rule {
    pub belongs: Belongs,
    pub states: &'static [State],
    /// An optional function the FMU does not provide: refused with this phrase wherever the
    /// interface is right (`in_states`: only in `states`, else "not allowed in state").
    pub unsupported: Option<&'static str>,
    pub in_states: bool,
}

const ALL: &[State] = &STATES;
const AFTER_INSTANTIATION: &[State] = &[
    Configuration,
    Initialization,
    Event,
    Continuous,
    Step,
    Terminated,
];

const fn rule(belongs: Belongs, states: &'static [State]) -> Rule {
    Rule {
        belongs,
        states,
        unsupported: None,
        in_states: false,
    }
}

const fn unsupported(belongs: Belongs, why: &'static str) -> Rule {
    Rule {
        belongs,
        states: ALL,
        unsupported: Some(why),
        in_states: false,
    }
}

/// The FMI 2.0 table, by function name.
pub fn fmi2_rule(function: &str) -> Rule {
    use Belongs::*;
    let status: &'static [State] = &[Step, Terminated];
    match function {
        "fmi2SetDebugLogging"
        | "fmi2Reset"
        | "fmi2GetReal"
        | "fmi2GetInteger"
        | "fmi2GetBoolean"
        | "fmi2GetString"
        | "fmi2GetFMUstate"
        | "fmi2SetFMUstate"
        | "fmi2FreeFMUstate"
        | "fmi2SerializedFMUstateSize"
        | "fmi2SerializeFMUstate"
        | "fmi2DeSerializeFMUstate" => rule(Both, ALL),
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => rule(Both, &[Instantiated]),
        "fmi2ExitInitializationMode" => rule(Both, &[Initialization]),
        "fmi2Terminate" => rule(Both, &[Event, Continuous, Step]),
        "fmi2SetReal" => rule(
            Both,
            &[Instantiated, Initialization, Event, Continuous, Step],
        ),
        "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" => {
            rule(Both, &[Instantiated, Initialization, Event, Step])
        }
        "fmi2GetDirectionalDerivative" => unsupported(Both, "providesDirectionalDerivative"),
        "fmi2EnterEventMode" | "fmi2SetTime" => rule(Me, &[Event, Continuous]),
        "fmi2NewDiscreteStates" | "fmi2EnterContinuousTimeMode" => rule(Me, &[Event]),
        "fmi2CompletedIntegratorStep" | "fmi2SetContinuousStates" => rule(Me, &[Continuous]),
        "fmi2GetDerivatives" => rule(Me, &[Event, Continuous, Terminated]),
        "fmi2GetEventIndicators" | "fmi2GetContinuousStates" => {
            rule(Me, &[Initialization, Event, Continuous, Terminated])
        }
        "fmi2GetNominalsOfContinuousStates" => {
            rule(Me, &[Instantiated, Event, Continuous, Terminated])
        }
        "fmi2SetRealInputDerivatives" => unsupported(Cs, "canInterpolateInputs"),
        "fmi2GetRealOutputDerivatives" => unsupported(Cs, "maxOutputDerivativeOrder"),
        "fmi2DoStep" => rule(Cs, &[Step]),
        "fmi2CancelStep" => unsupported(Cs, "no step is in progress"),
        "fmi2GetRealStatus" | "fmi2GetBooleanStatus" => rule(Cs, status),
        // No status kind but fmi2LastSuccessfulTime (Real) and fmi2Terminated has a value.
        "fmi2GetStatus" | "fmi2GetIntegerStatus" | "fmi2GetStringStatus" => Rule {
            belongs: Cs,
            states: status,
            unsupported: Some(
                "never returns fmi2Pending here, so only fmi2LastSuccessfulTime (Real)",
            ),
            in_states: true,
        },
        other => panic!("{other} is not an FMI 2.0 function"),
    }
}

/// The FMI 3.0 table, by function name (the masks of the Reference FMUs' fmi3Functions.c,
/// without fmi3Set* in Terminated, where the standard allows none).
pub fn fmi3_rule(function: &str) -> Rule {
    use Belongs::*;
    const SET_FLOAT: &[State] = &[
        Instantiated,
        Configuration,
        Initialization,
        Event,
        Continuous,
        Step,
    ];
    const SET_OTHER: &[State] = &[Instantiated, Configuration, Initialization, Event, Step];
    const VECTORS: &[State] = &[Initialization, Event, Continuous, Terminated];
    const NO_DEPENDENCIES: &str = "variable dependencies are given in the model description only";
    const NO_DERIVATIVES: &str = "providesDirectionalDerivatives=\"false\"";
    match function {
        "fmi3SetDebugLogging"
        | "fmi3Reset"
        | "fmi3GetFMUState"
        | "fmi3SetFMUState"
        | "fmi3FreeFMUState"
        | "fmi3SerializedFMUStateSize"
        | "fmi3SerializeFMUState"
        | "fmi3DeserializeFMUState" => rule(Both, ALL),
        name if name.starts_with("fmi3Get") && is_value_type(&name[7..]) => rule(Both, ALL),
        "fmi3SetFloat64" | "fmi3SetFloat32" => rule(Both, SET_FLOAT),
        name if name.starts_with("fmi3Set") && is_value_type(&name[7..]) => rule(Both, SET_OTHER),
        "fmi3EnterInitializationMode" | "fmi3EnterConfigurationMode" => rule(Both, &[Instantiated]),
        "fmi3ExitInitializationMode" => rule(Both, &[Initialization]),
        "fmi3ExitConfigurationMode" => rule(Both, &[Configuration]),
        "fmi3EnterEventMode" => rule(Both, &[Continuous, Step]),
        "fmi3Terminate" => rule(Both, &[Event, Continuous, Step]),
        "fmi3GetClock" | "fmi3SetClock" => unsupported(Both, "this model has no Clock variables"),
        "fmi3GetNumberOfVariableDependencies" | "fmi3GetVariableDependencies" => {
            unsupported(Both, NO_DEPENDENCIES)
        }
        "fmi3GetDirectionalDerivative" | "fmi3GetAdjointDerivative" => Rule {
            belongs: Both,
            states: AFTER_INSTANTIATION,
            unsupported: Some(NO_DERIVATIVES),
            in_states: false,
        },
        name if name.contains("Interval") || name.contains("Shift") => {
            unsupported(Both, "this model has no clocks")
        }
        "fmi3EvaluateDiscreteStates" => Rule {
            belongs: Both,
            states: &[Event],
            unsupported: Some("providesEvaluateDiscreteStates"),
            in_states: true,
        },
        "fmi3UpdateDiscreteStates" => rule(Both, &[Event]),
        "fmi3EnterContinuousTimeMode" => rule(Me, &[Event]),
        "fmi3CompletedIntegratorStep" | "fmi3SetContinuousStates" => rule(Me, &[Continuous]),
        "fmi3SetTime" => rule(Me, &[Event, Continuous]),
        "fmi3GetContinuousStateDerivatives"
        | "fmi3GetEventIndicators"
        | "fmi3GetContinuousStates"
        | "fmi3GetNominalsOfContinuousStates" => rule(Me, VECTORS),
        "fmi3GetNumberOfEventIndicators" | "fmi3GetNumberOfContinuousStates" => rule(Me, ALL),
        "fmi3EnterStepMode" => rule(Cs, &[Event]),
        "fmi3GetOutputDerivatives" => Rule {
            belongs: Cs,
            states: &[Step, Terminated],
            unsupported: Some("output derivatives are not provided"),
            in_states: false,
        },
        "fmi3DoStep" => rule(Cs, &[Step]),
        "fmi3ActivateModelPartition" => unsupported(Se, "Scheduled Execution is not provided"),
        other => panic!("{other} is not an FMI 3.0 function"),
    }
}

fn is_value_type(name: &str) -> bool {
    [
        "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
        "UInt64", "Boolean", "String", "Binary",
    ]
    .contains(&name)
}

pub fn rule_of(version: Version, function: &str) -> Rule {
    match version {
        Version::Fmi2 => fmi2_rule(function),
        Version::Fmi3 => fmi3_rule(function),
    }
}

pub fn other_interface(belongs: &str) -> String {
    format!("a {belongs} function, but this instance was instantiated for the other interface")
}

/// Where the standard (or the FMU's capabilities) refuse `function` with legal arguments: the
/// phrases the refusal may name (any of them). None: allowed.
pub fn refusal(
    function: &str,
    version: Version,
    model: Model,
    interface: Interface,
    state: State,
) -> Option<Vec<String>> {
    let rule = rule_of(version, function);
    match rule.belongs {
        Belongs::Me if !interface.is_me() => return Some(vec![other_interface("Model Exchange")]),
        Belongs::Cs if interface.is_me() => return Some(vec![other_interface("Co-Simulation")]),
        Belongs::Se => {
            return Some(vec![
                rule.unsupported.unwrap().into(),
                "instantiated for the other interface".into(),
            ])
        }
        _ => {}
    }
    let allowed = rule.states.contains(&state);
    if let Some(why) = rule.unsupported {
        if allowed || !rule.in_states {
            return Some(vec![why.into()]);
        }
    }
    if !allowed {
        return Some(vec![format!(
            "not allowed in state {}",
            state.name(version)
        )]);
    }
    match function {
        // FMI 3.0 §2.3.6: in Configuration Mode only structural parameters may be set.
        "fmi3SetFloat64" if state == Configuration => Some(vec![
            "only structural parameters may be set in ConfigurationMode".into(),
        ]),
        // §4.2.1: must not be called with eventModeUsed = false.
        "fmi3EnterEventMode" if !interface.event_mode() => {
            Some(vec!["eventModeUsed = false".into()])
        }
        // §2.3.2: must not be called if the FMU has no structural parameters.
        "fmi3EnterConfigurationMode" if !model.has_structural_parameters() => {
            Some(vec!["has no structural parameters".into()])
        }
        _ => None,
    }
}
