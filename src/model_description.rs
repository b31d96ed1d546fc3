//! `modelDescription.xml`, generated from the variables table with serde + quick-xml. The GUID is
//! a hash of the document itself (written with an empty GUID), so it changes exactly when the
//! interface does.

use crate::checksum::fnv1a_128;
use crate::fmu::ModelInfo;
use crate::instance::LOG_CATEGORIES;
use crate::variables::{Causality, Initial, Start, VarType, Variability, Variable};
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
    number_of_event_indicators: u32,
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
    real: Option<TypeAttributes>,
    #[serde(rename = "Integer", skip_serializing_if = "Option::is_none")]
    integer: Option<TypeAttributes>,
    #[serde(rename = "Boolean", skip_serializing_if = "Option::is_none")]
    boolean: Option<TypeAttributes>,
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

fn scalar_variable(v: &Variable) -> ScalarVariable {
    let number = |x: f64| Some(format!("{x}"));
    let integer = |x: f64| Some(format!("{}", x as i64));
    let start = match v.start {
        Start::Real(x) => number(x),
        Start::Integer(i) => Some(i.to_string()),
        Start::Boolean(b) => Some(b.to_string()),
        Start::None(_) => None,
    };
    let limits = |format: &dyn Fn(f64) -> Option<String>| TypeAttributes {
        unit: v.unit,
        start: start.clone(),
        min: v.min.and_then(format),
        max: v.max.and_then(format),
    };
    let (mut real, mut integer_attrs, mut boolean) = (None, None, None);
    match v.start.var_type() {
        VarType::Real => real = Some(limits(&number)),
        VarType::Integer => integer_attrs = Some(limits(&integer)),
        VarType::Boolean => {
            boolean = Some(TypeAttributes {
                start,
                ..Default::default()
            })
        }
    }
    ScalarVariable {
        name: v.name,
        value_reference: v.value_reference,
        description: v.description,
        causality: match v.causality {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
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
            (Causality::Output, Some(Initial::Calculated)) => Some("calculated"),
            _ => None,
        },
        real,
        integer: integer_attrs,
        boolean,
    }
}

fn model_structure(table: &[Variable]) -> ModelStructure {
    let index_of = |vr: u32| {
        table
            .iter()
            .position(|v| v.value_reference == vr)
            .expect("the table lists every referenced variable")
            + 1
    };
    let outputs = table
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| {
            let indices: Vec<String> = v
                .feedthrough
                .iter()
                .map(|&vr| index_of(vr).to_string())
                .collect();
            Unknown {
                index: index_of(v.value_reference),
                // Direct feedthrough from inputs: linear with factor 1 ("constant").
                dependencies_kind: (!indices.is_empty())
                    .then(|| vec!["constant"; indices.len()].join(" ")),
                dependencies: Some(indices.join(" ")),
            }
        })
        .collect();
    let initial_unknowns = table
        .iter()
        .filter(|v| v.causality == Causality::Output && v.initial == Some(Initial::Calculated))
        .map(|v| Unknown {
            index: index_of(v.value_reference),
            dependencies: None,
            dependencies_kind: None,
        })
        .collect();
    ModelStructure {
        outputs: Unknowns { unknowns: outputs },
        initial_unknowns: Unknowns {
            unknowns: initial_unknowns,
        },
    }
}

fn document(info: &ModelInfo, guid: String) -> ModelDescription {
    ModelDescription {
        fmi_version: "2.0",
        model_name: info.identifier,
        guid,
        description: info.description,
        author: "the GearPair FMU project",
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("gearpair package-fmu {}", env!("CARGO_PKG_VERSION")),
        variable_naming_convention: "flat",
        number_of_event_indicators: 0,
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
            categories: LOG_CATEGORIES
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
            variables: info.variables.iter().map(scalar_variable).collect(),
        },
        model_structure: model_structure(info.variables),
    }
}

fn render(info: &ModelInfo, guid: String) -> String {
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut serializer =
        quick_xml::se::Serializer::with_root(&mut xml, Some("fmiModelDescription"))
            .expect("valid root name");
    serializer.indent(' ', 2);
    document(info, guid)
        .serialize(serializer)
        .expect("the model description serializes");
    xml.push('\n');
    xml
}

/// The GUID: FNV-1a-128 of the document rendered with an empty GUID, in UUID layout.
pub fn guid(info: &ModelInfo) -> String {
    let hash = fnv1a_128(render(info, String::new()).as_bytes());
    let hex = format!("{hash:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// The complete `modelDescription.xml`.
pub fn xml(info: &ModelInfo) -> String {
    render(info, guid(info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::Model;
    use crate::gear_pair::GearPair;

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
        for v in INFO.variables {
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
        // Outputs are x, v, a, meshForce, contact, lyapunov = indices 12..=17; a depends on Fext (11).
        assert!(xml
            .contains("<Unknown index=\"14\" dependencies=\"11\" dependenciesKind=\"constant\"/>"));
        assert!(xml.contains("<Unknown index=\"12\" dependencies=\"\"/>"));
        let initial = &xml[xml.find("<InitialUnknowns>").unwrap()..];
        for index in [14, 15, 16, 17] {
            assert!(initial.contains(&format!("<Unknown index=\"{index}\"/>")));
        }
        assert!(!initial.contains("index=\"12\""), "x is initial exact");
    }

    #[test]
    fn the_checked_in_copies_are_current() {
        for info in crate::MODELS.iter().map(|m| &m.info) {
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
