//! Packs the `.fmu` files: the generated model description, the shared library and an HTML page
//! that documents the model, all from the model's table.

use crate::core::model::ModelInfo;
use crate::core::variables::Start;
use crate::fmi2::model_description;
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// Write a model description where the repository keeps it (a test checks it is current).
pub fn write_model_description(info: &ModelInfo, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.xml", info.identifier));
    std::fs::write(&path, model_description::xml(info))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Zip `library` with the model description and documentation into `out`.
pub fn write_fmu(info: &ModelInfo, library: &Path, out: &Path) -> Result<(), String> {
    let binary = std::fs::read(library).map_err(|e| {
        format!(
            "{}: {e} (build it first: cargo build --release --lib)",
            library.display()
        )
    })?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflated =
        SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let entries: [(String, Vec<u8>, u32); 3] = [
        (
            "modelDescription.xml".into(),
            model_description::xml(info).into_bytes(),
            0o644,
        ),
        (
            format!("binaries/linux64/{}.so", info.identifier),
            binary,
            0o755,
        ),
        (
            "documentation/index.html".into(),
            documentation(info).into_bytes(),
            0o644,
        ),
    ];
    for (name, bytes, mode) in entries {
        zip.start_file(name.as_str(), deflated.unix_permissions(mode))
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(&bytes).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// `documentation/index.html`: the model's notes, its variables and the FMI capabilities.
pub fn documentation(info: &ModelInfo) -> String {
    let rows: String = info
        .variables
        .iter()
        .map(|v| {
            let start = match v.start {
                Start::Real(x) => x.to_string(),
                Start::Integer(i) => i.to_string(),
                Start::Boolean(b) => b.to_string(),
                Start::None(_) => "calculated".into(),
            };
            let limits = match (v.min, v.max) {
                (None, None) => String::new(),
                (min, max) => format!(
                    "[{}, {}]",
                    min.map_or("-inf".into(), |m| m.to_string()),
                    max.map_or("inf".into(), |m| m.to_string())
                ),
            };
            format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                v.name,
                v.value_reference,
                v.causality,
                v.variability,
                v.start.var_type(),
                start,
                v.unit.unwrap_or(""),
                limits,
                escape(v.description)
            )
        })
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name} FMU</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}} table{{border-collapse:collapse}} td,th{{border:1px solid #aaa;padding:.2em .5em}}</style>
</head><body>
<h1>{name} {version}</h1>
<p>{description}. FMI 2.0 Model Exchange and Co-Simulation, GUID <code>{guid}</code>.</p>
{notes}
<h2>Variables</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>start</th><th>unit</th><th>limits</th><th>meaning</th></tr>
{rows}</table>
<h2>Capabilities</h2>
<ul>
<li>Model Exchange: {states} continuous states, {indicators} event indicators.</li>
<li>canHandleVariableCommunicationStepSize, canGetAndSetFMUstate, canSerializeFMUstate: yes. The
serialized state is versioned, pointer-free and checksummed; restored in another process it
continues bit for bit.</li>
<li>canInterpolateInputs, providesDirectionalDerivative, canRunAsynchronuously: no
(maxOutputDerivativeOrder 0). Those functions return fmi2Error with a log message.</li>
<li>Any number of instances, in any threads; calls on one instance from two threads at once, or
from inside a logger callback, are refused with an error.</li>
<li>Log categories: logEvents, logStatusWarning, logStatusDiscard, logStatusError and
logStatusFatal (always on), logCalls, logAll.</li>
</ul>
</body></html>
"#,
        name = info.identifier,
        version = env!("CARGO_PKG_VERSION"),
        description = escape(info.description),
        guid = model_description::guid(info),
        notes = info.documentation,
        rows = rows,
        states = crate::core::variables::states(info.variables).len(),
        indicators = info.event_indicators
    )
}
