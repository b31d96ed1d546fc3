//! SSP 1.0 system files from `systems`: `SystemStructure.ssd` (serde + quick-xml) with every
//! input and output of each component as a connector, the parameters that differ from the
//! defaults as an inline parameter set named `initialValues`, the connections, and a default
//! experiment whose step size libcosim reads from its annotation; and the `.ssp` archive that
//! holds it with the FMI 2.0 FMUs under `resources/` (the FMI version every SSP master here
//! reads: libcosim has no FMI 3.0).
//!
//! The element names carry the standard prefixes (`ssd:`, `ssc:`, `ssv:`) literally: libcosim
//! and Ecos look the elements up by those names. Two tool annotations say what kind of master
//! runs the system: libcosim's (`com.opensimulationplatform`, the step size) on the default
//! experiment, OMSimulator's (`org.openmodelica`, a fixed-step master) on the system.

use super::systems::{SspComponent, SspSystem};
use crate::core::model::ModelInfo;
use crate::core::variables::{Causality, VarType, Variable};
use crate::core::xml;
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// The name every component's parameter set has (Ecos selects parameter sets by name).
pub const PARAMETER_SET: &str = "initialValues";

#[derive(Serialize)]
struct Ssd {
    #[serde(rename = "@xmlns:ssd")]
    ns_ssd: &'static str,
    #[serde(rename = "@xmlns:ssc")]
    ns_ssc: &'static str,
    #[serde(rename = "@xmlns:ssv")]
    ns_ssv: &'static str,
    #[serde(rename = "@xmlns:osp")]
    ns_osp: &'static str,
    #[serde(rename = "@xmlns:oms")]
    ns_oms: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "ssd:System")]
    system: SystemXml,
    #[serde(rename = "ssd:DefaultExperiment")]
    default_experiment: Experiment,
}

#[derive(Serialize)]
struct SystemXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "ssd:Elements")]
    elements: Elements,
    #[serde(rename = "ssd:Connections")]
    connections: Connections,
    #[serde(rename = "ssd:Annotations")]
    annotations: SystemAnnotations,
}

/// OMSimulator reads the kind of system (a fixed-step co-simulation master and its step) from
/// its own annotation on the system; without it, it does not load the file. Other masters
/// ignore it.
#[derive(Serialize)]
struct SystemAnnotations {
    #[serde(rename = "ssc:Annotation")]
    annotation: OmsAnnotation,
}

#[derive(Serialize)]
struct OmsAnnotation {
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "oms:Annotations")]
    annotations: OmsAnnotations,
}

#[derive(Serialize)]
struct OmsAnnotations {
    #[serde(rename = "oms:SimulationInformation")]
    information: OmsSimulationInformation,
}

#[derive(Serialize)]
struct OmsSimulationInformation {
    #[serde(rename = "oms:FixedStepMaster")]
    master: OmsFixedStepMaster,
}

#[derive(Serialize)]
struct OmsFixedStepMaster {
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@stepSize")]
    step_size: String,
}

#[derive(Serialize)]
struct Elements {
    #[serde(rename = "ssd:Component")]
    components: Vec<ComponentXml>,
}

#[derive(Serialize)]
struct ComponentXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "@source")]
    source: String,
    #[serde(rename = "ssd:Connectors")]
    connectors: Connectors,
    #[serde(
        rename = "ssd:ParameterBindings",
        skip_serializing_if = "Option::is_none"
    )]
    parameter_bindings: Option<ParameterBindings>,
}

#[derive(Serialize)]
struct Connectors {
    #[serde(rename = "ssd:Connector")]
    connectors: Vec<ConnectorXml>,
}

#[derive(Serialize)]
struct ConnectorXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@kind")]
    kind: &'static str,
    #[serde(rename = "$value")]
    ty: ConnectorType,
}

#[derive(Serialize)]
enum ConnectorType {
    #[serde(rename = "ssc:Real")]
    Real {
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<&'static str>,
    },
    #[serde(rename = "ssc:Integer")]
    Integer,
    #[serde(rename = "ssc:Boolean")]
    Boolean,
}

#[derive(Serialize)]
struct ParameterBindings {
    #[serde(rename = "ssd:ParameterBinding")]
    binding: ParameterBinding,
}

#[derive(Serialize)]
struct ParameterBinding {
    #[serde(rename = "ssd:ParameterValues")]
    values: ParameterValues,
}

#[derive(Serialize)]
struct ParameterValues {
    #[serde(rename = "ssv:ParameterSet")]
    set: ParameterSet,
}

#[derive(Serialize)]
struct ParameterSet {
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "ssv:Parameters")]
    parameters: Parameters,
}

#[derive(Serialize)]
struct Parameters {
    #[serde(rename = "ssv:Parameter")]
    parameters: Vec<ParameterXml>,
}

#[derive(Serialize)]
struct ParameterXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "$value")]
    value: ParameterValue,
}

#[derive(Serialize)]
enum ParameterValue {
    #[serde(rename = "ssv:Real")]
    Real {
        #[serde(rename = "@value")]
        value: String,
    },
    #[serde(rename = "ssv:Integer")]
    Integer {
        #[serde(rename = "@value")]
        value: i64,
    },
    #[serde(rename = "ssv:Boolean")]
    Boolean {
        #[serde(rename = "@value")]
        value: bool,
    },
}

#[derive(Serialize)]
struct Connections {
    #[serde(rename = "ssd:Connection")]
    connections: Vec<ConnectionXml>,
}

#[derive(Serialize)]
struct ConnectionXml {
    #[serde(rename = "@startElement")]
    start_element: &'static str,
    #[serde(rename = "@startConnector")]
    start_connector: &'static str,
    #[serde(rename = "@endElement")]
    end_element: &'static str,
    #[serde(rename = "@endConnector")]
    end_connector: &'static str,
}

#[derive(Serialize)]
struct Experiment {
    #[serde(rename = "@startTime")]
    start_time: &'static str,
    #[serde(rename = "@stopTime")]
    stop_time: String,
    #[serde(rename = "ssd:Annotations")]
    annotations: Annotations,
}

#[derive(Serialize)]
struct Annotations {
    #[serde(rename = "ssc:Annotation")]
    annotation: Annotation,
}

/// libcosim's fixed-step algorithm and its step size (other masters ignore the annotation).
#[derive(Serialize)]
struct Annotation {
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "osp:Algorithm")]
    algorithm: Algorithm,
}

#[derive(Serialize)]
struct Algorithm {
    #[serde(rename = "osp:FixedStepAlgorithm")]
    fixed_step: FixedStep,
}

#[derive(Serialize)]
struct FixedStep {
    #[serde(rename = "@baseStepSize")]
    base_step_size: String,
}

/// The served model of an identifier.
fn model(identifier: &str) -> Result<&'static ModelInfo, String> {
    crate::served::MODELS
        .iter()
        .map(|m| &m.info)
        .find(|info| info.identifier == identifier)
        .ok_or_else(|| format!("no model {identifier:?} in this library"))
}

fn variable(info: &'static ModelInfo, name: &str) -> Result<&'static Variable, String> {
    info.variables
        .iter()
        .find(|v| v.name == name && !v.fmi3_only)
        .ok_or_else(|| format!("{} has no variable {name:?}", info.identifier))
}

fn connectors(info: &'static ModelInfo) -> Connectors {
    let connectors = info
        .variables
        .iter()
        .filter(|v| !v.fmi3_only)
        .filter_map(|v| {
            let kind = match v.causality {
                Causality::Input => "input",
                Causality::Output => "output",
                _ => return None,
            };
            let ty = match v.start.var_type() {
                VarType::Real => ConnectorType::Real { unit: v.unit },
                VarType::Integer => ConnectorType::Integer,
                VarType::Boolean => ConnectorType::Boolean,
                VarType::UInt64 => return None,
            };
            Some(ConnectorXml {
                name: v.name,
                kind,
                ty,
            })
        })
        .collect();
    Connectors { connectors }
}

fn parameters(
    component: &SspComponent,
    info: &'static ModelInfo,
) -> Result<Option<ParameterBindings>, String> {
    if component.parameters.is_empty() {
        return Ok(None);
    }
    let parameters = component
        .parameters
        .iter()
        .map(|&(name, value)| {
            let v = variable(info, name)?;
            // Parameters, the start values of inputs (a held normal force) and of states (an
            // initial speed): what an SSP master sets before initialization ends.
            let settable = v.causality == Causality::Parameter
                || v.causality == Causality::Input
                || (v.causality == Causality::Output && v.is_stored());
            if !settable {
                return Err(format!(
                    "{}.{name} is calculated: SSP parameter sets give parameters, inputs and \
                     initial states only",
                    component.name
                ));
            }
            v.check_value(value)
                .map_err(|e| format!("{}.{name}: {e}", component.name))?;
            let value = match v.start.var_type() {
                VarType::Real => ParameterValue::Real {
                    value: format!("{value:?}"),
                },
                VarType::Integer => ParameterValue::Integer {
                    value: value as i64,
                },
                VarType::Boolean => ParameterValue::Boolean {
                    value: value != 0.0,
                },
                VarType::UInt64 => unreachable!("FMI 3.0-only rows are filtered"),
            };
            Ok(ParameterXml { name, value })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(Some(ParameterBindings {
        binding: ParameterBinding {
            values: ParameterValues {
                set: ParameterSet {
                    version: "1.0",
                    name: PARAMETER_SET,
                    parameters: Parameters { parameters },
                },
            },
        },
    }))
}

/// The archive path of a model's FMU.
pub fn resource(model: &str) -> String {
    format!("resources/{model}.fmu")
}

/// Check the system against the models (every connection from an output to an input of the
/// same type, every input fed at most once) and render its `SystemStructure.ssd`.
pub fn ssd(system: &SspSystem) -> Result<String, String> {
    let find = |name: &str| {
        system
            .components
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| format!("{}: no component {name:?}", system.name))
    };
    let mut fed = std::collections::HashSet::new();
    for c in system.connections {
        let from = variable(model(find(c.from.0)?.model)?, c.from.1)?;
        let to = variable(model(find(c.to.0)?.model)?, c.to.1)?;
        let what = format!("{}.{} -> {}.{}", c.from.0, c.from.1, c.to.0, c.to.1);
        if from.causality != Causality::Output || to.causality != Causality::Input {
            return Err(format!("{what}: connect an output to an input"));
        }
        if from.start.var_type() != to.start.var_type() || from.unit != to.unit {
            return Err(format!("{what}: types or units differ"));
        }
        if !fed.insert(c.to) {
            return Err(format!("{what}: that input is already connected"));
        }
    }
    let components = system
        .components
        .iter()
        .map(|c| {
            let info = model(c.model)?;
            Ok(ComponentXml {
                name: c.name,
                kind: "application/x-fmu-sharedlibrary",
                source: resource(c.model),
                connectors: connectors(info),
                parameter_bindings: parameters(c, info)?,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let document = Ssd {
        ns_ssd: "http://ssp-standard.org/SSP1/SystemStructureDescription",
        ns_ssc: "http://ssp-standard.org/SSP1/SystemStructureCommon",
        ns_ssv: "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
        ns_osp: "http://opensimulationplatform.com/SSP/OSPAnnotations",
        ns_oms: "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
        version: "1.0",
        name: system.name,
        description: system.description,
        generation_tool: format!("gearpair package-fmu {}", env!("CARGO_PKG_VERSION")),
        system: SystemXml {
            name: system.name,
            description: system.description,
            elements: Elements { components },
            connections: Connections {
                connections: system
                    .connections
                    .iter()
                    .map(|c| ConnectionXml {
                        start_element: c.from.0,
                        start_connector: c.from.1,
                        end_element: c.to.0,
                        end_connector: c.to.1,
                    })
                    .collect(),
            },
            annotations: SystemAnnotations {
                annotation: OmsAnnotation {
                    kind: "org.openmodelica",
                    annotations: OmsAnnotations {
                        information: OmsSimulationInformation {
                            master: OmsFixedStepMaster {
                                description: "oms-ma",
                                step_size: format!("{:?}", system.step_size),
                            },
                        },
                    },
                },
            },
        },
        default_experiment: Experiment {
            start_time: "0",
            stop_time: format!("{:?}", system.stop_time),
            annotations: Annotations {
                annotation: Annotation {
                    kind: "com.opensimulationplatform",
                    algorithm: Algorithm {
                        fixed_step: FixedStep {
                            base_step_size: format!("{:?}", system.step_size),
                        },
                    },
                },
            },
        },
    };
    xml::render("ssd:SystemStructureDescription", &document)
        .map_err(|e| format!("{}: {e}", system.name))
}

/// Zip `SystemStructure.ssd` with the FMI 2.0 FMUs it uses (read from `fmu_dir`) into `out`.
pub fn write_ssp(system: &SspSystem, fmu_dir: &Path, out: &Path) -> Result<(), String> {
    let ssd = ssd(system)?;
    let mut models: Vec<&str> = system.components.iter().map(|c| c.model).collect();
    models.sort_unstable();
    models.dedup();
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflated =
        SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("SystemStructure.ssd", deflated)
        .and_then(|()| zip.write_all(ssd.as_bytes()).map_err(Into::into))
        .map_err(|e| format!("SystemStructure.ssd: {e}"))?;
    for model in models {
        let path = fmu_dir.join(format!("{model}.fmu"));
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        // an FMU is a zip already: store it
        let stored =
            SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        zip.start_file(resource(model), stored)
            .and_then(|()| zip.write_all(&bytes).map_err(Into::into))
            .map_err(|e| format!("{}: {e}", resource(model)))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packaging::systems::{Connection, SYSTEMS};

    #[test]
    fn every_system_renders_and_the_checked_in_copies_are_current() {
        for system in SYSTEMS {
            let xml = ssd(system).unwrap_or_else(|e| panic!("{e}"));
            let path = format!(
                "{}/modelDescription/ssp/{}.ssd",
                env!("CARGO_MANIFEST_DIR"),
                system.name
            );
            let stored = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                stored == xml,
                "{path} is stale: run ./scripts/build-fmu and commit it"
            );
        }
    }

    #[test]
    fn the_document_has_what_libcosim_and_ecos_look_up() {
        let xml = ssd(&SYSTEMS[0]).unwrap();
        for needle in [
            "<ssd:SystemStructureDescription ",
            "version=\"1.0\"",
            "<ssd:Component name=\"motor\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/Motor.fmu\">",
            "<ssd:Connector name=\"speed\" kind=\"input\">",
            "<ssc:Real unit=\"rad/s\"/>",
            "<ssv:ParameterSet version=\"1.0\" name=\"initialValues\">",
            "<ssv:Parameter name=\"inertia\">",
            "<ssv:Real value=\"0.01\"/>",
            "<ssd:Connection startElement=\"motor\" startConnector=\"torque\" endElement=\"rotor\" endConnector=\"driveTorque\"/>",
            "<osp:FixedStepAlgorithm baseStepSize=\"0.0001\"/>",
        ] {
            assert!(xml.contains(needle), "missing {needle}\n{xml}");
        }
    }

    #[test]
    fn bad_systems_are_refused() {
        let cases: [(&[Connection], &str); 3] = [
            (
                &[Connection {
                    from: ("motor", "speed"),
                    to: ("gear", "T1"),
                }],
                "connect an output to an input",
            ),
            (
                &[Connection {
                    from: ("motor", "torque"),
                    to: ("gear", "omega1"),
                }],
                "connect an output to an input",
            ),
            (
                &[
                    Connection {
                        from: ("motor", "torque"),
                        to: ("gear", "T1"),
                    },
                    Connection {
                        from: ("motor", "torque"),
                        to: ("gear", "T1"),
                    },
                ],
                "already connected",
            ),
        ];
        for (connections, expected) in cases {
            let system = SspSystem {
                connections,
                ..SYSTEMS[0]
            };
            let e = ssd(&system).unwrap_err();
            assert!(e.contains(expected), "{e}");
        }
        const UNITS_DIFFER: &[Connection] = &[Connection {
            from: ("gear", "omega1"),
            to: ("gear", "T1"),
        }];
        let e = ssd(&SspSystem {
            connections: UNITS_DIFFER,
            ..SYSTEMS[0]
        })
        .unwrap_err();
        assert!(e.contains("types or units differ"), "{e}");
    }
}
