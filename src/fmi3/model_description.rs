//! FMI 3.0 `modelDescription.xml`, generated from the same variables table as FMI 2.0 with the
//! shared parts of `fmi::description`: both `<ModelExchange>` and `<CoSimulation>` (with event
//! mode and early return where the model locates contact events), typed variables (Float64,
//! Int32, Boolean, UInt64; arrays with one `<Dimension>` per structural parameter that sizes
//! them), the independent variable `time`, TypeDefinitions from the units, and a ModelStructure
//! of Output, ContinuousStateDerivative, InitialUnknown and EventIndicator elements by value
//! reference. The instantiation token is a hash of the document written with an empty token.

use crate::core::checksum::content_uuid;
use crate::core::model::ModelInfo;
use crate::core::units::Unit;
use crate::core::variables::{self, Causality, VarType, Variable};
use crate::core::xml;
use crate::fmi::description::{
    self, Attributes, Document, Id, Naming, TypeDefinitions, Unknown, Unknowns,
};
use serde::Serialize;

/// `<ModelExchange>` or `<CoSimulation>`: the attributes of one interface only are set.
#[derive(Serialize)]
struct Fmi3Capabilities {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@canGetAndSetFMUState")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    can_serialize_fmu_state: bool,
    /// Model Exchange only.
    #[serde(
        rename = "@needsCompletedIntegratorStep",
        skip_serializing_if = "Option::is_none"
    )]
    needs_completed_integrator_step: Option<bool>,
    #[serde(rename = "@providesDirectionalDerivatives")]
    provides_directional_derivatives: bool,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    co_simulation: Option<Fmi3CoSimulationOnly>,
}

#[derive(Serialize)]
struct Fmi3CoSimulationOnly {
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
struct Fmi3Variables {
    #[serde(rename = "$value")]
    variables: Vec<TypedVariable>,
}

/// One variable element, named by its type.
#[derive(Serialize)]
enum TypedVariable {
    Float64(TypedAttributes),
    Int32(TypedAttributes),
    Boolean(TypedAttributes),
    UInt64(TypedAttributes),
}

#[derive(Serialize, Default)]
struct TypedAttributes {
    #[serde(flatten)]
    attributes: Attributes,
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
    #[serde(rename = "Dimension", skip_serializing_if = "Vec::is_empty")]
    dimensions: Vec<Dimension>,
}

/// One dimension of an array: its length is the structural parameter with this value reference.
#[derive(Serialize)]
struct Dimension {
    #[serde(rename = "@valueReference")]
    value_reference: u32,
}

#[derive(Serialize)]
struct Fmi3Structure {
    #[serde(rename = "Output")]
    outputs: Vec<Unknown>,
    #[serde(rename = "ContinuousStateDerivative")]
    derivatives: Vec<Unknown>,
    #[serde(rename = "InitialUnknown")]
    initial_unknowns: Vec<Unknown>,
    #[serde(rename = "EventIndicator")]
    event_indicators: Vec<Unknown>,
}

fn typed_variable(v: &Variable, units: &[Unit]) -> TypedVariable {
    let (min, max) = description::limits(v);
    let description = (!v.description.is_empty()).then_some(v.description);
    let attributes = TypedAttributes {
        attributes: Attributes::of(v, description),
        declared_type: v.unit.map(|name| {
            units
                .iter()
                .find(|u| u.name == name)
                .map(|u| u.quantity)
                .unwrap_or_else(|| panic!("{}: unit {name} is not in the model's units", v.name))
        }),
        min,
        max,
        start: description::start(v),
        derivative: v.derivative_of,
        dimensions: v
            .dimensions
            .iter()
            .map(|&value_reference| Dimension { value_reference })
            .collect(),
    };
    match v.start.var_type() {
        VarType::Real => TypedVariable::Float64(attributes),
        VarType::Integer => TypedVariable::Int32(attributes),
        VarType::Boolean => TypedVariable::Boolean(attributes),
        VarType::UInt64 => TypedVariable::UInt64(attributes),
    }
}

/// The independent variable, value reference 0 (every FMI 3.0 model description has one).
fn time() -> TypedVariable {
    TypedVariable::Float64(TypedAttributes {
        attributes: Attributes::time(),
        ..Default::default()
    })
}

fn model_structure(info: &ModelInfo) -> Fmi3Structure {
    let table = info.variables;
    let naming = Naming::ValueReference;
    let unknowns = Unknowns::of(table);
    let depending = |rows: &[usize]| {
        rows.iter()
            .map(|&row| Unknown::depending(&table[row], naming))
            .collect()
    };
    let plain =
        |refs: &mut dyn Iterator<Item = u32>| refs.map(|vr| Unknown::new(vr, naming)).collect();
    Fmi3Structure {
        outputs: depending(&unknowns.outputs),
        derivatives: depending(&unknowns.derivatives),
        initial_unknowns: plain(
            &mut unknowns
                .initial
                .iter()
                .map(|&row| table[row].value_reference),
        ),
        event_indicators: plain(&mut info.event_indicators.iter().copied()),
    }
}

fn render(info: &ModelInfo, token: String) -> String {
    let capabilities = info.capabilities;
    let common = || Fmi3Capabilities {
        model_identifier: info.identifier,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        needs_completed_integrator_step: None,
        provides_directional_derivatives: false,
        co_simulation: None,
    };
    let model_exchange = Fmi3Capabilities {
        needs_completed_integrator_step: Some(capabilities.needs_completed_integrator_step),
        ..common()
    };
    let co_simulation = Fmi3Capabilities {
        co_simulation: Some(Fmi3CoSimulationOnly {
            can_handle_variable_communication_step_size: true,
            max_output_derivative_order: 0,
            provides_intermediate_update: false,
            might_return_early_from_do_step: capabilities.step_events,
            can_return_early_after_intermediate_update: false,
            has_event_mode: capabilities.step_events,
        }),
        ..common()
    };
    // Structural parameters first: an array's Dimension names one by value reference, and
    // importers that resolve it while reading (the Reference FMUs' fmusim) need it declared
    // before (ModelStructure refers to value references, so the order is free otherwise).
    let (structural, others): (Vec<&Variable>, Vec<&Variable>) = info
        .variables
        .iter()
        .partition(|v| v.causality == Causality::StructuralParameter);
    let units = variables::units_of(info.variables);
    let variables = std::iter::once(time())
        .chain(
            structural
                .into_iter()
                .chain(others)
                .map(|v| typed_variable(v, &units)),
        )
        .collect();
    let mut document = Document::new(
        info,
        "3.0",
        Id::InstantiationToken(token),
        [model_exchange, co_simulation],
        Fmi3Variables { variables },
        model_structure(info),
    );
    document.type_definitions = TypeDefinitions::of(&units);
    xml::render("fmiModelDescription", &document).expect("the model description serializes")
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

    /// An array of K lanes by a capacity, both structural parameters (no served model has one).
    const ARRAYS: &[Variable] = &[
        Variable::structural("lanes", 1, 4, (1.0, 1024.0), "lanes"),
        Variable::structural("capacity", 2, 8, (1.0, 1024.0), "points per lane"),
        Variable::array_local("points", 3, &[1, 2], None, "the points of every lane"),
    ];

    const INFO: ModelInfo = GearPair::INFO;

    #[test]
    fn an_array_has_one_dimension_per_structural_parameter() {
        crate::core::variables::check_table(ARRAYS);
        let xml = xml(&ModelInfo {
            variables: ARRAYS,
            event_indicators: &[],
            ..INFO
        });
        assert!(xml.contains("<UInt64 name=\"lanes\" valueReference=\"1\""));
        assert!(xml.contains("causality=\"structuralParameter\" variability=\"fixed\""));
        let points = &xml[xml.find("<Float64 name=\"points\"").unwrap()..];
        let points = &points[..points.find("</Float64>").unwrap()];
        let lanes = points.find("<Dimension valueReference=\"1\"/>").unwrap();
        let capacity = points.find("<Dimension valueReference=\"2\"/>").unwrap();
        assert!(lanes < capacity, "outermost first: {points}");
    }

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
}
