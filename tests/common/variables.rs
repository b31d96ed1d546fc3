//! What the tests know of a served model, all of it read from its entry in
//! `gearpair::served::MODELS` (served in both FMI versions and both interfaces) or
//! `gearpair::served::ENSEMBLES` (FMI 3.0 Co-Simulation only): the identifier, the variables
//! table, the event indicators and the capabilities. A model added to either registry is covered
//! by every suite with no test edit, in the versions and interfaces it is served in.

use gearpair::core::model::ModelInfo;
use gearpair::core::variables::{Causality, Initial, Start, VarType, Variability, Variable};
use gearpair::served::{ensemble_tokens, fmi2_guids, fmi3_tokens, ENSEMBLES, MODELS};
use std::fmt;
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Version {
    Fmi2,
    Fmi3,
}

impl Version {
    /// The prefix of the function names: "fmi2" or "fmi3".
    pub fn prefix(self) -> &'static str {
        match self {
            Version::Fmi2 => "fmi2",
            Version::Fmi3 => "fmi3",
        }
    }
}

/// A served model.
#[derive(Clone, Copy)]
pub struct Model {
    /// In `MODELS`, then `ENSEMBLES` (index `MODELS.len()` on).
    pub index: usize,
    pub info: &'static ModelInfo,
}

impl PartialEq for Model {
    fn eq(&self, other: &Model) -> bool {
        self.index == other.index
    }
}

impl fmt::Debug for Model {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.info.identifier)
    }
}

/// Every served model, in registry order: `MODELS`, then `ENSEMBLES`.
pub fn models() -> impl Iterator<Item = Model> {
    MODELS
        .iter()
        .chain(ENSEMBLES)
        .enumerate()
        .map(|(index, served)| Model {
            index,
            info: &served.info,
        })
}

/// The served models of a version (FMI 2.0 serves no ensemble).
pub fn models_of(version: Version) -> impl Iterator<Item = Model> {
    models().filter(move |m| m.served_in(version))
}

struct Facts {
    states: Vec<&'static Variable>,
    derivatives: Vec<&'static Variable>,
    /// By version and type (Real, Integer, Boolean, UInt64).
    refs: [[Vec<u32>; 4]; 2],
}

impl Facts {
    fn of(model: Model) -> Facts {
        let table = model.info.variables;
        let pairs = gearpair::core::variables::states(table);
        let refs = [Version::Fmi2, Version::Fmi3].map(|version| {
            [
                VarType::Real,
                VarType::Integer,
                VarType::Boolean,
                VarType::UInt64,
            ]
            .map(|ty| {
                model
                    .rows(version)
                    .filter(|v| v.start.var_type() == ty && v.dimensions.is_empty())
                    .map(|v| v.value_reference)
                    .collect()
            })
        });
        Facts {
            states: pairs.iter().map(|&(state, _)| &table[state]).collect(),
            derivatives: pairs
                .iter()
                .map(|&(_, derivative)| &table[derivative])
                .collect(),
            refs,
        }
    }
}

/// causality × variability × initial, as far as the state machines care.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    FixedParameter,
    TunableParameter,
    /// FMI 3.0: sizes arrays; set in Instantiated or Configuration Mode only.
    StructuralParameter,
    Input,
    /// An output with initial = "exact": its start value is the initial condition.
    ExactOutput,
    CalculatedOutput,
    CalculatedLocal,
}

impl Kind {
    pub fn of(v: &Variable) -> Kind {
        match (v.causality, v.variability, v.initial) {
            (Causality::Parameter, Variability::Fixed, _) => Kind::FixedParameter,
            (Causality::Parameter, _, _) => Kind::TunableParameter,
            (Causality::StructuralParameter, _, _) => Kind::StructuralParameter,
            (Causality::Input, _, _) => Kind::Input,
            (Causality::Output, _, Some(Initial::Exact)) => Kind::ExactOutput,
            (Causality::Output, _, _) => Kind::CalculatedOutput,
            (Causality::Local, _, _) => Kind::CalculatedLocal,
        }
    }

    pub fn calculated(self) -> bool {
        matches!(self, Kind::CalculatedOutput | Kind::CalculatedLocal)
    }
}

impl Model {
    pub fn named(identifier: &str) -> Model {
        models()
            .find(|m| m.info.identifier == identifier)
            .unwrap_or_else(|| panic!("no served model {identifier}"))
    }

    pub fn identifier(self) -> &'static str {
        self.info.identifier
    }

    /// Is the model served in this FMI version (an ensemble only in FMI 3.0)?
    pub fn served_in(self, version: Version) -> bool {
        version == Version::Fmi3 || self.index < MODELS.len()
    }

    /// Is the model served as Model Exchange too (an ensemble is Co-Simulation only)?
    pub fn has_model_exchange(self) -> bool {
        self.info.capabilities.model_exchange
    }

    pub fn guid(self) -> &'static str {
        assert!(
            self.served_in(Version::Fmi2),
            "{self:?} is not served in FMI 2.0"
        );
        &fmi2_guids()[self.index]
    }

    pub fn token(self) -> &'static str {
        match self.index.checked_sub(MODELS.len()) {
            None => &fmi3_tokens()[self.index],
            Some(ensemble) => &ensemble_tokens()[ensemble],
        }
    }

    /// Another served model of `MODELS` (the next one), for states of "another model": served
    /// in both versions and interfaces.
    pub fn other(self) -> Model {
        models().nth((self.index + 1) % MODELS.len()).unwrap()
    }

    /// The rows this version serves (FMI 2.0 has no structural parameters and no arrays).
    pub fn rows(self, version: Version) -> impl Iterator<Item = &'static Variable> {
        self.info
            .variables
            .iter()
            .filter(move |v| version == Version::Fmi3 || !v.fmi3_only)
    }

    pub fn var(self, vr: u32) -> Option<&'static Variable> {
        self.info.variables.iter().find(|v| v.value_reference == vr)
    }

    pub fn var_named(self, name: &str) -> &'static Variable {
        self.info
            .variables
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("{} has no variable {name}", self.identifier()))
    }

    /// The value references of the scalar rows of this type.
    pub fn refs(self, version: Version, ty: VarType) -> Vec<u32> {
        let types = [
            VarType::Real,
            VarType::Integer,
            VarType::Boolean,
            VarType::UInt64,
        ];
        let t = types.iter().position(|&t| t == ty).unwrap();
        self.facts().refs[version as usize][t].clone()
    }

    /// What the tests read of the table most often, worked out once.
    fn facts(self) -> &'static Facts {
        static FACTS: OnceLock<Vec<Facts>> = OnceLock::new();
        &FACTS.get_or_init(|| models().map(Facts::of).collect())[self.index]
    }

    /// FMI 3.0 arrays (their lengths are structural parameters).
    pub fn arrays(self) -> Vec<&'static Variable> {
        self.info
            .variables
            .iter()
            .filter(|v| !v.dimensions.is_empty())
            .collect()
    }

    pub fn of_kind(self, version: Version, kind: Kind) -> Vec<&'static Variable> {
        self.rows(version)
            .filter(|v| Kind::of(v) == kind && v.dimensions.is_empty())
            .collect()
    }

    /// The Model Exchange continuous states, in the order of the state vector.
    pub fn states(self) -> Vec<&'static Variable> {
        self.facts().states.clone()
    }

    /// The derivatives of the continuous states, in the same order.
    pub fn derivatives(self) -> Vec<&'static Variable> {
        self.facts().derivatives.clone()
    }

    /// The index of a continuous state in the state vector.
    pub fn state_index(self, vr: u32) -> Option<usize> {
        self.facts()
            .states
            .iter()
            .position(|s| s.value_reference == vr)
    }

    pub fn nx(self) -> usize {
        self.facts().states.len()
    }

    pub fn ni(self) -> usize {
        self.info.event_indicators.len()
    }

    /// hasEventMode (FMI 3.0 Co-Simulation): events inside a step, early return.
    pub fn has_event_mode(self) -> bool {
        self.info.capabilities.step_events
    }

    pub fn has_structural_parameters(self) -> bool {
        !self
            .of_kind(Version::Fmi3, Kind::StructuralParameter)
            .is_empty()
    }

    /// A communication step (Co-Simulation) or a time increment (Model Exchange).
    pub fn step(self) -> f64 {
        self.info.default_step_size
    }

    pub fn stop(self) -> f64 {
        self.info.default_stop_time
    }

    /// The first Real input (every served model has one: they are all driven).
    pub fn input(self) -> &'static Variable {
        self.of_kind(Version::Fmi2, Kind::Input)
            .into_iter()
            .find(|v| v.start.var_type() == VarType::Real)
            .unwrap_or_else(|| panic!("{} has no Real input", self.identifier()))
    }

    /// The first tunable Real parameter, if the model has one.
    pub fn tunable(self) -> Option<&'static Variable> {
        self.of_kind(Version::Fmi2, Kind::TunableParameter)
            .into_iter()
            .find(|v| v.start.var_type() == VarType::Real)
    }

    /// The first calculated Real output.
    pub fn calculated(self) -> &'static Variable {
        self.of_kind(Version::Fmi2, Kind::CalculatedOutput)
            .into_iter()
            .find(|v| v.start.var_type() == VarType::Real)
            .unwrap_or_else(|| panic!("{} has no calculated output", self.identifier()))
    }

    /// Inputs that make the model move at step k: each Real input waves around its start value.
    pub fn drive(self, k: usize) -> Vec<(u32, f64)> {
        self.of_kind(Version::Fmi2, Kind::Input)
            .iter()
            .filter(|v| v.start.var_type() == VarType::Real)
            .enumerate()
            .map(|(i, v)| {
                let wave = (0.37 * k as f64 + i as f64).sin();
                let scale = 0.1 * v.start_value().abs().max(1.0);
                (v.value_reference, clamp(v, v.start_value() + scale * wave))
            })
            .collect()
    }
}

fn clamp(v: &Variable, value: f64) -> f64 {
    value
        .max(v.min.unwrap_or(f64::NEG_INFINITY))
        .min(v.max.unwrap_or(f64::INFINITY))
}

/// The start value (Booleans as 0/1); NaN for calculated variables.
pub fn start(v: &Variable) -> f64 {
    match v.start {
        Start::None(_) => f64::NAN,
        _ => v.start_value(),
    }
}

/// A value within the limits, other than the start value: half-way to a limit or 10 % off.
pub fn legal(v: &Variable) -> f64 {
    let s = v.start_value();
    let value = match (v.start.var_type(), v.max) {
        (VarType::Boolean, _) => 1.0 - s,
        (VarType::Integer | VarType::UInt64, Some(max)) if max > s => s + 1.0,
        (VarType::Integer | VarType::UInt64, _) => s - 1.0,
        (_, Some(max)) if s.abs() * 1.1 > max => (s + max) / 2.0,
        _ if s == 0.0 => 0.5 * v.max.unwrap_or(1.0).min(1.0),
        _ => 1.1 * s,
    };
    assert!(
        v.check_value(value).is_ok() && value != s,
        "{}: no legal value",
        v.name
    );
    value
}

/// Values the variable refuses, with the phrase of the refusal (after "fmiXSet...: ").
pub fn bad_values(v: &Variable, version: Version) -> Vec<(f64, String)> {
    let name = v.name;
    if v.start.var_type() == VarType::Boolean {
        let byte = match version {
            Version::Fmi2 => "",
            Version::Fmi3 => "the byte ",
        };
        let prefix = version.prefix();
        return vec![(
            2.0,
            format!("{name} must be {prefix}False (0) or {prefix}True (1), got {byte}2"),
        )];
    }
    let whole = matches!(v.start.var_type(), VarType::Integer | VarType::UInt64);
    let mut bad = Vec::new();
    if !whole {
        bad.push((f64::NAN, format!("{name} must be finite, got NaN")));
        bad.push((f64::INFINITY, format!("{name} must be finite, got inf")));
        bad.push((
            f64::NEG_INFINITY,
            format!("{name} must be finite, got -inf"),
        ));
    }
    if let Some(min) = v.min {
        let value = if whole {
            min - 1.0
        } else {
            min - min.abs() - 1.0
        };
        if !(whole && value < 0.0 && v.start.var_type() == VarType::UInt64) {
            bad.push((
                value,
                format!("{name} = {value} is below its minimum {min}"),
            ));
        }
    }
    if let Some(max) = v.max {
        let value = if whole { max + 1.0 } else { 2.0 * max + 1.0 };
        if !whole || value <= i32::MAX as f64 {
            bad.push((
                value,
                format!("{name} = {value} is above its maximum {max}"),
            ));
        }
    }
    bad
}

/// The message of a value reference of the wrong type.
pub fn wrong_type(v: &Variable, asked: VarType) -> String {
    format!(
        "value reference {} is {} ({:?}), not a {asked:?} variable",
        v.value_reference,
        v.name,
        v.start.var_type()
    )
}
