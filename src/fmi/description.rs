//! The model description as both FMI versions write it, with serde and quick-xml: the root
//! element and its header, UnitDefinitions (and FMI 3.0's TypeDefinitions from the same units),
//! LogCategories, DefaultExperiment, the attributes of a variable that both versions spell
//! alike, and ModelStructure's unknowns with their dependencies. Each version fills in its
//! interface elements, its variable elements and how its ModelStructure names variables.

use crate::core::log::CATEGORIES;
use crate::core::model::ModelInfo;
use crate::core::units::Unit;
use crate::core::variables::{self, Causality, Initial, Start, VarType, Variability, Variable};
use serde::Serialize;

/// `fmiModelDescription`: `Kind` is the version's ModelExchange / CoSimulation element,
/// `Variables` its ModelVariables, `Structure` its ModelStructure.
#[derive(Serialize)]
pub struct Document<Kind, Variables, Structure> {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    /// FMI 2.0 only.
    #[serde(rename = "@guid", skip_serializing_if = "Option::is_none")]
    guid: Option<String>,
    /// FMI 3.0 only.
    #[serde(
        rename = "@instantiationToken",
        skip_serializing_if = "Option::is_none"
    )]
    instantiation_token: Option<String>,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@author")]
    author: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    variable_naming_convention: &'static str,
    /// FMI 2.0 only.
    #[serde(
        rename = "@numberOfEventIndicators",
        skip_serializing_if = "Option::is_none"
    )]
    pub number_of_event_indicators: Option<usize>,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<Kind>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Kind,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    unit_definitions: Option<UnitDefinitions>,
    /// FMI 3.0 only.
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    pub type_definitions: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperiment,
    #[serde(rename = "ModelVariables")]
    model_variables: Variables,
    #[serde(rename = "ModelStructure")]
    model_structure: Structure,
}

/// The model's id in the header: the FMI 2.0 GUID or the FMI 3.0 instantiation token.
pub enum Id {
    Guid(String),
    InstantiationToken(String),
}

impl<Kind, Variables, Structure> Document<Kind, Variables, Structure> {
    pub fn new(
        info: &ModelInfo,
        fmi_version: &'static str,
        id: Id,
        [model_exchange, co_simulation]: [Kind; 2],
        model_variables: Variables,
        model_structure: Structure,
    ) -> Self {
        let (guid, instantiation_token) = match id {
            Id::Guid(guid) => (Some(guid), None),
            Id::InstantiationToken(token) => (None, Some(token)),
        };
        Document {
            fmi_version,
            model_name: info.identifier,
            guid,
            instantiation_token,
            description: info.description,
            author: "the GearPair FMU project",
            version: env!("CARGO_PKG_VERSION"),
            generation_tool: format!("gearpair package-fmu {}", env!("CARGO_PKG_VERSION")),
            variable_naming_convention: "flat",
            number_of_event_indicators: None,
            model_exchange: info.capabilities.model_exchange.then_some(model_exchange),
            co_simulation,
            unit_definitions: UnitDefinitions::of(&variables::units_of(info.variables)),
            type_definitions: None,
            log_categories: LogCategories {
                categories: CATEGORIES
                    .iter()
                    .map(|&(name, description)| Category { name, description })
                    .collect(),
            },
            default_experiment: DefaultExperiment {
                start_time: "0".into(),
                stop_time: format!("{}", info.default_stop_time),
                step_size: format!("{}", info.default_step_size),
            },
            model_variables,
            model_structure,
        }
    }
}

#[derive(Serialize)]
struct UnitDefinitions {
    #[serde(rename = "Unit")]
    units: Vec<UnitXml>,
}

impl UnitDefinitions {
    fn of(units: &[Unit]) -> Option<UnitDefinitions> {
        (!units.is_empty()).then(|| UnitDefinitions {
            units: units.iter().map(UnitXml::of).collect(),
        })
    }
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base_unit: BaseUnit,
}

impl UnitXml {
    fn of(u: &Unit) -> UnitXml {
        UnitXml {
            name: u.name,
            base_unit: BaseUnit {
                kg: u.kg,
                m: u.m,
                s: u.s,
                rad: u.rad,
            },
        }
    }
}

#[derive(Serialize)]
struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
}

fn is_zero(exponent: &i32) -> bool {
    *exponent == 0
}

/// One Float64Type per unit, named by its quantity: variables refer to it with `declaredType`
/// (as the Reference FMUs do; some importers, fmi-sim among them, read units only there).
#[derive(Serialize)]
pub struct TypeDefinitions {
    #[serde(rename = "Float64Type")]
    types: Vec<Float64Type>,
}

#[derive(Serialize)]
struct Float64Type {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@quantity")]
    quantity: &'static str,
    #[serde(rename = "@unit")]
    unit: &'static str,
}

impl TypeDefinitions {
    pub fn of(units: &[Unit]) -> Option<TypeDefinitions> {
        (!units.is_empty()).then(|| TypeDefinitions {
            types: units
                .iter()
                .map(|u| Float64Type {
                    name: u.quantity,
                    quantity: u.quantity,
                    unit: u.name,
                })
                .collect(),
        })
    }
}

#[derive(Serialize)]
struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<Category>,
}

#[derive(Serialize)]
struct Category {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    start_time: String,
    #[serde(rename = "@stopTime")]
    stop_time: String,
    #[serde(rename = "@stepSize")]
    step_size: String,
}

// ---- the attributes of a variable ------------------------------------------------------------

/// The attributes both versions give a variable first (flattened into the version's element).
#[derive(Serialize, Default)]
pub struct Attributes {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    /// FMI 3.0 leaves out an empty description, FMI 2.0 writes it.
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    description: Option<&'static str>,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
}

impl Attributes {
    /// `description`: the variable's, as the version writes it.
    pub fn of(v: &Variable, description: Option<&'static str>) -> Attributes {
        Attributes {
            name: v.name,
            value_reference: v.value_reference,
            description,
            causality: causality(v),
            variability: variability(v),
            initial: initial(v),
        }
    }

    /// FMI 3.0's independent variable `time`, value reference 0.
    pub fn time() -> Attributes {
        Attributes {
            name: "time",
            value_reference: 0,
            description: Some("simulation time"),
            causality: "independent",
            variability: "continuous",
            initial: None,
        }
    }
}

fn causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Parameter => "parameter",
        Causality::StructuralParameter => "structuralParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

fn variability(v: &Variable) -> &'static str {
    match v.variability {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// Written only where the attribute carries information (parameters are always "exact").
fn initial(v: &Variable) -> Option<&'static str> {
    match (v.causality, v.initial) {
        (Causality::Output, Some(Initial::Exact)) => Some("exact"),
        (Causality::Output | Causality::Local, Some(Initial::Calculated)) => Some("calculated"),
        _ => None,
    }
}

pub fn start(v: &Variable) -> Option<String> {
    match v.start {
        Start::Real(x) => Some(format!("{x}")),
        Start::Integer(i) => Some(i.to_string()),
        Start::Boolean(b) => Some(b.to_string()),
        Start::UInt64(u) => Some(u.to_string()),
        Start::None(_) => None,
    }
}

/// (min, max), in the variable's type (none for Booleans).
pub fn limits(v: &Variable) -> (Option<String>, Option<String>) {
    let format = |x: f64| match v.start.var_type() {
        VarType::Real => Some(format!("{x}")),
        VarType::Integer | VarType::UInt64 => Some(format!("{}", x as i64)),
        VarType::Boolean => None,
    };
    (v.min.and_then(format), v.max.and_then(format))
}

// ---- ModelStructure --------------------------------------------------------------------------

/// The unknowns of ModelStructure, as rows of the variables the version serves.
pub struct Unknowns {
    pub outputs: Vec<usize>,
    /// The state derivatives, in the order of the continuous-state vector.
    pub derivatives: Vec<usize>,
    /// Outputs, states and derivatives calculated at initialization (FMI 2.0 §2.2.8, FMI 3.0
    /// §2.4.8), in table order.
    pub initial: Vec<usize>,
}

impl Unknowns {
    pub fn of(table: &[Variable]) -> Unknowns {
        let calculated = |row: &usize| table[*row].initial == Some(Initial::Calculated);
        let outputs: Vec<usize> = (0..table.len())
            .filter(|&row| table[row].causality == Causality::Output)
            .collect();
        let states = variables::states(table);
        let mut initial: Vec<usize> = outputs.iter().copied().filter(calculated).collect();
        for &(state, derivative) in &states {
            for row in [state, derivative] {
                if calculated(&row) && !initial.contains(&row) {
                    initial.push(row);
                }
            }
        }
        initial.sort_unstable();
        Unknowns {
            outputs,
            derivatives: states.iter().map(|&(_, derivative)| derivative).collect(),
            initial,
        }
    }
}

/// How a version refers to variables in ModelStructure.
#[derive(Clone, Copy)]
pub enum Naming<'a> {
    /// FMI 2.0: by the 1-based index into ModelVariables (these variables).
    Index(&'a [Variable]),
    /// FMI 3.0: by value reference.
    ValueReference,
}

impl Naming<'_> {
    /// The number that names the variable with this value reference.
    pub fn number(self, value_reference: u32) -> u64 {
        match self {
            Naming::Index(table) => {
                table
                    .iter()
                    .position(|v| v.value_reference == value_reference)
                    .expect("the table lists every referenced variable") as u64
                    + 1
            }
            Naming::ValueReference => value_reference.into(),
        }
    }
}

/// An unknown of ModelStructure (FMI 2.0's `Unknown`, FMI 3.0's `Output`, `InitialUnknown`, ...).
#[derive(Serialize)]
pub struct Unknown {
    #[serde(rename = "@index", skip_serializing_if = "Option::is_none")]
    index: Option<u64>,
    #[serde(rename = "@valueReference", skip_serializing_if = "Option::is_none")]
    value_reference: Option<u64>,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    dependencies_kind: Option<String>,
}

impl Unknown {
    /// An unknown without a dependency list: it depends on every known.
    pub fn new(value_reference: u32, naming: Naming) -> Unknown {
        let number = naming.number(value_reference);
        let (index, value_reference) = match naming {
            Naming::Index(_) => (Some(number), None),
            Naming::ValueReference => (None, Some(number)),
        };
        Unknown {
            index,
            value_reference,
            dependencies: None,
            dependencies_kind: None,
        }
    }

    /// An output or derivative with its dependencies on inputs and states (all "dependent": no
    /// claim of linearity is made).
    pub fn depending(v: &Variable, naming: Naming) -> Unknown {
        let knowns: Vec<String> = v
            .dependencies
            .iter()
            .map(|&vr| naming.number(vr).to_string())
            .collect();
        Unknown {
            dependencies_kind: (!knowns.is_empty())
                .then(|| vec!["dependent"; knowns.len()].join(" ")),
            dependencies: Some(knowns.join(" ")),
            ..Unknown::new(v.value_reference, naming)
        }
    }
}
