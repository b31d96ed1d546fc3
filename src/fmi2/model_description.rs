//! FMI 2.0 `modelDescription.xml`, generated from the variables table with serde + quick-xml:
//! both `<ModelExchange>` and `<CoSimulation>`, the variables, and a ModelStructure with
//! Outputs, Derivatives and InitialUnknowns. The GUID is a hash of the document itself (written
//! with an empty GUID), so it changes exactly when the interface does.

use crate::core::checksum::content_uuid;
use crate::core::log::CATEGORIES;
use crate::core::model::ModelInfo;
use crate::core::variables::{self, Causality, Initial, Start, VarType, Variability, Variable};
use crate::core::xml;
use serde::Serialize;

#[derive(Serialize)]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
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
    #[serde(rename = "@numberOfEventIndicators")]
    number_of_event_indicators: usize,
    #[serde(rename = "ModelExchange")]
    model_exchange: ModelExchange,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    unit_definitions: Option<UnitDefinitions>,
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
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    completed_integrator_step_not_needed: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: bool,
}

#[derive(Serialize)]
struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canInterpolateInputs")]
    can_interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    can_run_asynchronuously: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: bool,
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
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "Real", skip_serializing_if = "Option::is_none")]
    real: Option<RealAttributes>,
    #[serde(rename = "Integer", skip_serializing_if = "Option::is_none")]
    integer: Option<TypeAttributes>,
    #[serde(rename = "Boolean", skip_serializing_if = "Option::is_none")]
    boolean: Option<TypeAttributes>,
}

#[derive(Serialize, Default)]
struct RealAttributes {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
}

#[derive(Serialize, Default)]
struct TypeAttributes {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    dependencies_kind: Option<String>,
}

fn index_of(table: &[Variable], vr: u32) -> usize {
    table
        .iter()
        .position(|v| v.value_reference == vr)
        .expect("the table lists every referenced variable")
        + 1
}

fn scalar_variable(table: &[Variable], v: &Variable) -> ScalarVariable {
    let number = |x: f64| Some(format!("{x}"));
    let integer = |x: f64| Some(format!("{}", x as i64));
    let start = match v.start {
        Start::Real(x) => number(x),
        Start::Integer(i) => Some(i.to_string()),
        Start::Boolean(b) => Some(b.to_string()),
        Start::UInt64(_) => unreachable!("FMI 3.0 only"),
        Start::None(_) => None,
    };
    let (mut real, mut integer_attrs, mut boolean) = (None, None, None);
    match v.start.var_type() {
        VarType::Real => {
            real = Some(RealAttributes {
                unit: v.unit,
                derivative: v.derivative_of.map(|state| index_of(table, state)),
                start,
                min: v.min.and_then(number),
                max: v.max.and_then(number),
            })
        }
        VarType::Integer => {
            integer_attrs = Some(TypeAttributes {
                unit: v.unit,
                start,
                min: v.min.and_then(integer),
                max: v.max.and_then(integer),
            })
        }
        VarType::Boolean => {
            boolean = Some(TypeAttributes {
                start,
                ..Default::default()
            })
        }
        VarType::UInt64 => unreachable!("FMI 3.0 only"),
    }
    ScalarVariable {
        name: v.name,
        value_reference: v.value_reference,
        description: v.description,
        causality: match v.causality {
            Causality::StructuralParameter => unreachable!("FMI 3.0 only"),
            Causality::Parameter => "parameter",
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
        // Parameters are always "exact"; written only where the attribute carries information.
        initial: match (v.causality, v.initial) {
            (Causality::Output, Some(Initial::Exact)) => Some("exact"),
            (Causality::Output | Causality::Local, Some(Initial::Calculated)) => Some("calculated"),
            _ => None,
        },
        real,
        integer: integer_attrs,
        boolean,
    }
}

/// An unknown with its dependencies on inputs and states (all "dependent": no claim of
/// linearity is made).
fn unknown(table: &[Variable], v: &Variable) -> Unknown {
    let indices: Vec<String> = v
        .dependencies
        .iter()
        .map(|&vr| index_of(table, vr).to_string())
        .collect();
    Unknown {
        index: index_of(table, v.value_reference),
        dependencies_kind: (!indices.is_empty())
            .then(|| vec!["dependent"; indices.len()].join(" ")),
        dependencies: Some(indices.join(" ")),
    }
}

fn model_structure(table: &[Variable]) -> ModelStructure {
    let outputs = table
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| unknown(table, v))
        .collect();
    let states = variables::states(table);
    let derivatives: Vec<Unknown> = states
        .iter()
        .map(|&(_, derivative)| unknown(table, &table[derivative]))
        .collect();
    // Outputs, states and derivatives that are calculated at initialization (FMI 2.0 §2.2.8);
    // without a dependency list, i.e. depending on every known.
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
        outputs: Unknowns { unknowns: outputs },
        derivatives: (!derivatives.is_empty()).then_some(Unknowns {
            unknowns: derivatives,
        }),
        initial_unknowns: Unknowns {
            unknowns: initial
                .into_iter()
                .map(|row| Unknown {
                    index: row + 1,
                    dependencies: None,
                    dependencies_kind: None,
                })
                .collect(),
        },
    }
}

/// The variables FMI 2.0 serves (not the FMI 3.0 structural parameters and arrays), in table
/// order: ModelStructure indices are 1-based into this list.
pub fn variables(info: &ModelInfo) -> Vec<Variable> {
    info.variables
        .iter()
        .filter(|v| !v.fmi3_only)
        .copied()
        .collect()
}

fn document(info: &ModelInfo, guid: String) -> ModelDescription {
    let table = variables(info);
    ModelDescription {
        fmi_version: "2.0",
        model_name: info.identifier,
        guid,
        description: info.description,
        author: "the GearPair FMU project",
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("gearpair package-fmu {}", env!("CARGO_PKG_VERSION")),
        variable_naming_convention: "flat",
        number_of_event_indicators: info.event_indicators.len(),
        model_exchange: ModelExchange {
            model_identifier: info.identifier,
            needs_execution_tool: false,
            completed_integrator_step_not_needed: !info
                .capabilities
                .needs_completed_integrator_step,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        },
        co_simulation: CoSimulation {
            model_identifier: info.identifier,
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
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
            variables: table.iter().map(|v| scalar_variable(&table, v)).collect(),
        },
        model_structure: model_structure(&table),
    }
}

fn render(info: &ModelInfo, guid: String) -> String {
    xml::render("fmiModelDescription", &document(info, guid))
        .expect("the model description serializes")
}

/// The GUID: FNV-1a-128 of the document rendered with an empty GUID, in UUID layout.
pub fn guid(info: &ModelInfo) -> String {
    content_uuid(render(info, String::new()).as_bytes())
}

/// The complete `modelDescription.xml`.
pub fn xml(info: &ModelInfo) -> String {
    render(info, guid(info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::Declaration;
    use crate::models::gear_pair::GearPair;

    const INFO: ModelInfo = GearPair::INFO;

    #[test]
    fn guid_is_stable_and_embedded() {
        assert_eq!(guid(&INFO), guid(&INFO));
        let xml = xml(&INFO);
        assert!(xml.contains(&format!("guid=\"{}\"", guid(&INFO))));
        assert_eq!(guid(&INFO).len(), 38);
    }

    #[test]
    fn every_variable_is_listed_once_in_order() {
        let xml = xml(&INFO);
        let mut position = 0;
        for v in variables(&INFO).iter() {
            let needle = format!(
                "name=\"{}\" valueReference=\"{}\"",
                v.name, v.value_reference
            );
            let found = xml[position..]
                .find(&needle)
                .unwrap_or_else(|| panic!("{needle} missing or out of order"));
            position += found + needle.len();
            assert_eq!(xml.matches(&needle).count(), 1);
        }
    }

    #[test]
    fn model_structure_indices() {
        let xml = xml(&INFO);
        // a (14) depends on Fext (11), x (12), v (13); x is a state and an output.
        assert!(xml.contains(
            "<Unknown index=\"14\" dependencies=\"11 12 13\" dependenciesKind=\"dependent dependent dependent\"/>"
        ));
        assert!(xml.contains("<Unknown index=\"12\" dependencies=\"\"/>"));
        // der(x) (18) is the derivative of x (12) and depends on v (13).
        assert!(xml.contains("derivative=\"12\""));
        let derivatives =
            &xml[xml.find("<Derivatives>").unwrap()..xml.find("</Derivatives>").unwrap()];
        assert!(derivatives.contains("<Unknown index=\"18\" dependencies=\"13\""));
        assert_eq!(derivatives.matches("<Unknown").count(), 4);
        let initial = &xml[xml.find("<InitialUnknowns>").unwrap()..];
        for index in [14, 15, 16, 17, 18, 19, 20, 21, 22, 23] {
            assert!(
                initial.contains(&format!("<Unknown index=\"{index}\"/>")),
                "{index}"
            );
        }
        assert!(!initial.contains("index=\"12\""), "x is initial exact");
        assert!(
            !initial.contains("index=\"24\""),
            "stmXX is no initial unknown"
        );
        assert!(xml.contains("numberOfEventIndicators=\"2\""));
        assert!(xml.contains("<ModelExchange modelIdentifier=\"GearPair\""));
    }

    #[test]
    fn the_checked_in_copies_are_current() {
        for info in crate::served::MODELS.iter().map(|m| &m.info) {
            let path = format!(
                "{}/modelDescription/{}.xml",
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
