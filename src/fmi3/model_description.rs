//! FMI 3.0 `modelDescription.xml`, generated from the same variables table as FMI 2.0 with serde and
//! quick-xml: both `<ModelExchange>` and `<CoSimulation>` (with event mode and early return
//! where the model locates contact events), typed variables (Float64, Int32, Boolean, UInt64,
//! arrays with a `<Dimension>` from a structural parameter), the independent variable `time`,
//! and a ModelStructure of Output, ContinuousStateDerivative, InitialUnknown and EventIndicator
//! elements by value reference. The instantiation token is a hash of the document written with
//! an empty token.

use crate::core::checksum::content_uuid;
use crate::core::log::CATEGORIES;
use crate::core::model::ModelInfo;
use crate::core::units::Unit;
use crate::core::variables::{self, Causality, Initial, Start, VarType, Variability, Variable};
use crate::core::xml;
use serde::Serialize;

#[derive(Serialize)]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@instantiationToken")]
    instantiation_token: String,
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
    #[serde(rename = "ModelExchange")]
    model_exchange: ModelExchange,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    unit_definitions: Option<UnitDefinitions>,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    type_definitions: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperiment,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructure,
}

#[derive(Serialize)]
struct ModelExchange {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@canGetAndSetFMUState")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@needsCompletedIntegratorStep")]
    needs_completed_integrator_step: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    provides_directional_derivatives: bool,
}

#[derive(Serialize)]
struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@canGetAndSetFMUState")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    provides_directional_derivatives: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@providesIntermediateUpdate")]
    provides_intermediate_update: bool,
    #[serde(rename = "@mightReturnEarlyFromDoStep")]
    might_return_early_from_do_step: bool,
    #[serde(rename = "@canReturnEarlyAfterIntermediateUpdate")]
    can_return_early_after_intermediate_update: bool,
    #[serde(rename = "@hasEventMode")]
    has_event_mode: bool,
}

#[derive(Serialize)]
struct UnitDefinitions {
    #[serde(rename = "Unit")]
    units: Vec<UnitXml>,
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base_unit: BaseUnit,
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
struct TypeDefinitions {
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

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "$value")]
    variables: Vec<VariableXml>,
}

/// One variable element, named by its type.
#[derive(Serialize)]
enum VariableXml {
    Float64(Attributes),
    Int32(Attributes),
    Boolean(Attributes),
    UInt64(Attributes),
}

#[derive(Serialize, Default)]
struct Attributes {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    description: Option<&'static str>,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    declared_type: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<u32>,
    #[serde(rename = "Dimension", skip_serializing_if = "Option::is_none")]
    dimension: Option<Dimension>,
}

#[derive(Serialize)]
struct Dimension {
    #[serde(rename = "@valueReference")]
    value_reference: u32,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Output")]
    outputs: Vec<Unknown>,
    #[serde(rename = "ContinuousStateDerivative")]
    derivatives: Vec<Unknown>,
    #[serde(rename = "InitialUnknown")]
    initial_unknowns: Vec<Unknown>,
    #[serde(rename = "EventIndicator")]
    event_indicators: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    dependencies_kind: Option<String>,
}

fn attributes(v: &Variable, units: &[Unit]) -> VariableXml {
    let number = |x: f64| Some(format!("{x}"));
    let whole = |x: f64| Some(format!("{}", x as i64));
    let start = match v.start {
        Start::Real(x) => number(x),
        Start::Integer(i) => Some(i.to_string()),
        Start::Boolean(b) => Some(b.to_string()),
        Start::UInt64(u) => Some(u.to_string()),
        Start::None(_) => None,
    };
    let limits =
        |format: &dyn Fn(f64) -> Option<String>| (v.min.and_then(format), v.max.and_then(format));
    let (min, max) = match v.start.var_type() {
        VarType::Real => limits(&number),
        VarType::Integer | VarType::UInt64 => limits(&whole),
        VarType::Boolean => (None, None),
    };
    let attributes = Attributes {
        name: v.name,
        value_reference: v.value_reference,
        description: (!v.description.is_empty()).then_some(v.description),
        causality: match v.causality {
            Causality::Parameter => "parameter",
            Causality::StructuralParameter => "structuralParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        },
        variability: match v.variability {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        },
        initial: match (v.causality, v.initial) {
            (Causality::Output, Some(Initial::Exact)) => Some("exact"),
            (Causality::Output | Causality::Local, Some(Initial::Calculated)) => Some("calculated"),
            _ => None,
        },
        declared_type: v.unit.map(|name| {
            units
                .iter()
                .find(|u| u.name == name)
                .map(|u| u.quantity)
                .unwrap_or_else(|| panic!("{}: unit {name} is not in the model's units", v.name))
        }),
        min,
        max,
        start,
        derivative: v.derivative_of,
        dimension: v
            .dimension
            .map(|value_reference| Dimension { value_reference }),
    };
    match v.start.var_type() {
        VarType::Real => VariableXml::Float64(attributes),
        VarType::Integer => VariableXml::Int32(attributes),
        VarType::Boolean => VariableXml::Boolean(attributes),
        VarType::UInt64 => VariableXml::UInt64(attributes),
    }
}

/// The independent variable, value reference 0 (every FMI 3.0 model description has one).
fn time() -> VariableXml {
    VariableXml::Float64(Attributes {
        name: "time",
        value_reference: 0,
        description: Some("simulation time"),
        causality: "independent",
        variability: "continuous",
        ..Default::default()
    })
}

fn unknown(v: &Variable) -> Unknown {
    let references: Vec<String> = v.dependencies.iter().map(u32::to_string).collect();
    Unknown {
        value_reference: v.value_reference,
        dependencies_kind: (!references.is_empty())
            .then(|| vec!["dependent"; references.len()].join(" ")),
        dependencies: Some(references.join(" ")),
    }
}

fn model_structure(info: &ModelInfo) -> ModelStructure {
    let table = info.variables;
    let outputs = table
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(unknown)
        .collect();
    let states = variables::states(table);
    let derivatives = states
        .iter()
        .map(|&(_, derivative)| unknown(&table[derivative]))
        .collect();
    let mut initial: Vec<usize> = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output && v.initial == Some(Initial::Calculated))
        .map(|(row, _)| row)
        .collect();
    for &(state, derivative) in &states {
        for row in [state, derivative] {
            if table[row].initial == Some(Initial::Calculated) && !initial.contains(&row) {
                initial.push(row);
            }
        }
    }
    initial.sort_unstable();
    ModelStructure {
        outputs,
        derivatives,
        initial_unknowns: initial
            .into_iter()
            .map(|row| Unknown {
                value_reference: table[row].value_reference,
                dependencies: None,
                dependencies_kind: None,
            })
            .collect(),
        event_indicators: info
            .event_indicators
            .iter()
            .map(|&value_reference| Unknown {
                value_reference,
                dependencies: None,
                dependencies_kind: None,
            })
            .collect(),
    }
}

fn document(info: &ModelInfo, token: String) -> ModelDescription {
    let capabilities = info.capabilities;
    ModelDescription {
        fmi_version: "3.0",
        model_name: info.identifier,
        instantiation_token: token,
        description: info.description,
        author: "the GearPair FMU project",
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("gearpair package-fmu {}", env!("CARGO_PKG_VERSION")),
        variable_naming_convention: "flat",
        model_exchange: ModelExchange {
            model_identifier: info.identifier,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            needs_completed_integrator_step: capabilities.needs_completed_integrator_step,
            provides_directional_derivatives: false,
        },
        co_simulation: CoSimulation {
            model_identifier: info.identifier,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivatives: false,
            can_handle_variable_communication_step_size: true,
            max_output_derivative_order: 0,
            provides_intermediate_update: false,
            might_return_early_from_do_step: capabilities.step_events,
            can_return_early_after_intermediate_update: false,
            has_event_mode: capabilities.step_events,
        },
        unit_definitions: (!info.units.is_empty()).then(|| UnitDefinitions {
            units: info
                .units
                .iter()
                .map(|u| UnitXml {
                    name: u.name,
                    base_unit: BaseUnit {
                        kg: u.kg,
                        m: u.m,
                        s: u.s,
                        rad: u.rad,
                    },
                })
                .collect(),
        }),
        type_definitions: (!info.units.is_empty()).then(|| TypeDefinitions {
            types: info
                .units
                .iter()
                .map(|u| Float64Type {
                    name: u.quantity,
                    quantity: u.quantity,
                    unit: u.name,
                })
                .collect(),
        }),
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
        model_variables: ModelVariables {
            variables: std::iter::once(time())
                .chain(info.variables.iter().map(|v| attributes(v, info.units)))
                .collect(),
        },
        model_structure: model_structure(info),
    }
}

fn render(info: &ModelInfo, token: String) -> String {
    xml::render("fmiModelDescription", &document(info, token))
        .expect("the model description serializes")
}

/// The instantiation token: FNV-1a-128 of the document rendered with an empty token, in UUID
/// layout (it differs from the FMI 2.0 GUID: the documents differ).
pub fn instantiation_token(info: &ModelInfo) -> String {
    content_uuid(render(info, String::new()).as_bytes())
}

/// The complete `modelDescription.xml`.
pub fn xml(info: &ModelInfo) -> String {
    render(info, instantiation_token(info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::Declaration;
    use crate::models::gear_pair::GearPair;

    const INFO: ModelInfo = GearPair::INFO;

    #[test]
    fn the_document_has_what_fmi_3_requires() {
        let xml = xml(&INFO);
        assert!(xml.contains("fmiVersion=\"3.0\""));
        assert!(xml.contains(&format!(
            "instantiationToken=\"{}\"",
            instantiation_token(&INFO)
        )));
        assert!(xml.contains(
            "<Float64 name=\"time\" valueReference=\"0\" description=\"simulation time\" causality=\"independent\" variability=\"continuous\"/>"
        ));
        assert!(xml.contains("hasEventMode=\"true\""));
        assert!(xml.contains("mightReturnEarlyFromDoStep=\"true\""));
        // Scalars only: OMSimulator and fmi-sim read every variable as a scalar.
        assert!(!xml.contains("<Dimension") && !xml.contains("structuralParameter"));
        assert!(xml.contains("<EventIndicator valueReference=\"29\"/>"));
        assert!(
            xml.contains("<ContinuousStateDerivative valueReference=\"18\" dependencies=\"13\"")
        );
        assert!(xml.contains("<Float64 name=\"der(x)\" valueReference=\"18\""));
        assert!(xml.contains("derivative=\"12\""));
        assert!(xml.contains("<Int32 name=\"stepsPerPeriod\""));
        assert!(xml.contains("<Boolean name=\"locateContacts\""));
    }

    #[test]
    fn the_checked_in_copies_are_current() {
        for info in crate::served::MODELS.iter().map(|m| &m.info) {
            let path = format!(
                "{}/modelDescription/fmi3/{}.xml",
                env!("CARGO_MANIFEST_DIR"),
                info.identifier
            );
            let stored = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                stored == xml(info),
                "{path} is stale: run ./scripts/build-fmu and commit it"
            );
        }
    }
}
