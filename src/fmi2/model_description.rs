//! FMI 2.0 `modelDescription.xml`, generated from the variables table with the shared parts of
//! `fmi::description`: both `<ModelExchange>` and `<CoSimulation>`, ScalarVariables, and a
//! ModelStructure with Outputs, Derivatives and InitialUnknowns by index. The GUID is a hash of
//! the document itself (written with an empty GUID), so it changes exactly when the interface
//! does.

use crate::core::checksum::content_uuid;
use crate::core::model::ModelInfo;
use crate::core::variables::{VarType, Variable};
use crate::core::xml;
use crate::fmi::description::{self, Attributes, Document, Id, Naming, Unknown, Unknowns};
use serde::Serialize;

/// `<ModelExchange>` or `<CoSimulation>`: the attributes of one interface only are set.
#[derive(Serialize)]
struct Fmi2Capabilities {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    /// Model Exchange only.
    #[serde(
        rename = "@completedIntegratorStepNotNeeded",
        skip_serializing_if = "Option::is_none"
    )]
    completed_integrator_step_not_needed: Option<bool>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    co_simulation: Option<Fmi2CoSimulationOnly>,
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
struct Fmi2CoSimulationOnly {
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canInterpolateInputs")]
    can_interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    can_run_asynchronuously: bool,
}

impl Fmi2Capabilities {
    fn of(
        info: &ModelInfo,
        completed_integrator_step_not_needed: Option<bool>,
        co_simulation: Option<Fmi2CoSimulationOnly>,
    ) -> Fmi2Capabilities {
        Fmi2Capabilities {
            model_identifier: info.identifier,
            needs_execution_tool: false,
            completed_integrator_step_not_needed,
            co_simulation,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        }
    }
}

#[derive(Serialize)]
struct Fmi2Variables {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(flatten)]
    attributes: Attributes,
    #[serde(rename = "Real", skip_serializing_if = "Option::is_none")]
    real: Option<TypeAttributes>,
    #[serde(rename = "Integer", skip_serializing_if = "Option::is_none")]
    integer: Option<TypeAttributes>,
    #[serde(rename = "Boolean", skip_serializing_if = "Option::is_none")]
    boolean: Option<TypeAttributes>,
}

/// The element of a ScalarVariable's type (`derivative` for Reals only).
#[derive(Serialize, Default)]
struct TypeAttributes {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<u64>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
}

#[derive(Serialize)]
struct Fmi2Structure {
    #[serde(rename = "Outputs")]
    outputs: UnknownList,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<UnknownList>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: UnknownList,
}

#[derive(Serialize)]
struct UnknownList {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

fn scalar_variable(table: &[Variable], v: &Variable) -> ScalarVariable {
    let (min, max) = description::limits(v);
    let mut typed = TypeAttributes {
        unit: v.unit,
        derivative: v
            .derivative_of
            .map(|state| Naming::Index(table).number(state)),
        start: description::start(v),
        min,
        max,
    };
    let (mut real, mut integer, mut boolean) = (None, None, None);
    match v.start.var_type() {
        VarType::Real => real = Some(typed),
        VarType::Integer => integer = Some(typed),
        VarType::Boolean => {
            typed.unit = None;
            boolean = Some(typed)
        }
        VarType::UInt64 => unreachable!("FMI 3.0 only"),
    }
    ScalarVariable {
        attributes: Attributes::of(v, Some(v.description)),
        real,
        integer,
        boolean,
    }
}

fn model_structure(table: &[Variable]) -> Fmi2Structure {
    let naming = Naming::Index(table);
    let unknowns = Unknowns::of(table);
    let list = |rows: &[usize], depending: bool| UnknownList {
        unknowns: rows
            .iter()
            .map(|&row| match depending {
                true => Unknown::depending(&table[row], naming),
                false => Unknown::new(table[row].value_reference, naming),
            })
            .collect(),
    };
    Fmi2Structure {
        outputs: list(&unknowns.outputs, true),
        derivatives: (!unknowns.derivatives.is_empty()).then(|| list(&unknowns.derivatives, true)),
        initial_unknowns: list(&unknowns.initial, false),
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

fn render(info: &ModelInfo, guid: String) -> String {
    let table = variables(info);
    let not_needed = !info.capabilities.needs_completed_integrator_step;
    let model_exchange = Fmi2Capabilities::of(info, Some(not_needed), None);
    let co_simulation_only = Fmi2CoSimulationOnly {
        can_handle_variable_communication_step_size: true,
        can_interpolate_inputs: false,
        max_output_derivative_order: 0,
        can_run_asynchronuously: false,
    };
    let co_simulation = Fmi2Capabilities::of(info, None, Some(co_simulation_only));
    let mut document = Document::new(
        info,
        "2.0",
        Id::Guid(guid),
        [model_exchange, co_simulation],
        Fmi2Variables {
            variables: table.iter().map(|v| scalar_variable(&table, v)).collect(),
        },
        model_structure(&table),
    );
    document.number_of_event_indicators = Some(info.event_indicators.len());
    xml::render("fmiModelDescription", &document).expect("the model description serializes")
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
}
