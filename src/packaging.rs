//! Packs the `.fmu`: the generated model description, the shared library and an HTML page that
//! documents the model, all from the variables table.

use crate::model_description::{self, MODEL_IDENTIFIER};
use crate::variables::{Start, VARIABLES};
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// Write the model description where the repository keeps it (a test checks it is current).
pub fn write_model_description(path: &Path) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(path, model_description::xml()).map_err(|e| format!("{}: {e}", path.display()))
}

/// Zip `library` with the model description and documentation into `out`.
pub fn write_fmu(library: &Path, out: &Path) -> Result<(), String> {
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
    let deflated = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let entries: [(String, Vec<u8>, u32); 3] = [
        (
            "modelDescription.xml".into(),
            model_description::xml().into_bytes(),
            0o644,
        ),
        (
            format!("binaries/linux64/{MODEL_IDENTIFIER}.so"),
            binary,
            0o755,
        ),
        (
            "documentation/index.html".into(),
            documentation().into_bytes(),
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

/// `documentation/index.html`: equation, variables, solver and capabilities.
pub fn documentation() -> String {
    let rows: String = VARIABLES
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
                "<tr><td><code>{}</code></td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                v.name,
                v.value_reference,
                v.causality,
                v.variability,
                v.start.var_type(),
                start,
                limits,
                escape(v.description)
            )
        })
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>GearPair FMU</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}} table{{border-collapse:collapse}} td,th{{border:1px solid #aaa;padding:.2em .5em}}</style>
</head><body>
<h1>GearPair {version}</h1>
<p>A spur-gear pair with backlash, time-varying mesh stiffness and transmission error: the
dimensionless single-degree-of-freedom model of Wang, Shan &amp; Chen, Front. Phys. 10:838008 (2022),
eq. 17. FMI 2.0 Co-Simulation, GUID <code>{guid}</code>.</p>
<h2>Equation</h2>
<pre>
x'' + 2 xi x' + (1 + eps cos(omega t)) f(x) = Fm + Fext + Fh omega^2 sin(omega t + phi)

f(x) = x - b   (x &gt; b)
       0       (|x| &lt;= b)
       x + b   (x &lt; -b)
</pre>
<p>All quantities are dimensionless (time t = omega_n * physical time, displacement in units of the
nominal scale b_c of the paper's eq. 16). The mesh force output is
(1 + eps cos omega t) f(x) + 2 xi v, so that a + meshForce = Fm + Fext + Fh omega^2 sin(omega t + phi).</p>
<h2>Variables</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>start</th><th>limits</th><th>meaning</th></tr>
{rows}</table>
<p>The start values of <code>x</code> and <code>v</code> are the initial condition (settable until
fmi2ExitInitializationMode). Tunable parameters may change between fmi2DoStep calls; the state is kept.</p>
<h2>Solver</h2>
<ul>
<li>Classical 4th-order Runge-Kutta with fixed sub-steps h = 2 pi / (omega stepsPerPeriod) on the grid
t_k = t_start + k h. An fmi2DoStep of any size is covered by sub-steps; a communication point off the
grid gets a partial step and the next step returns to the grid. Results at grid-aligned communication
points do not depend on how the master chops the interval. Time is kept as whole periods + sub-steps +
offset, so t = k T is exact.</li>
<li><code>locateContacts = true</code> (default): each sub-step is integrated with one smooth branch
of f; when it leaves that branch's region the crossing of x = +-b is located and the sub-step is split
there, which keeps 4th order. <code>false</code>: plain RK4 across the kinks (about 2nd order), as the
paper did.</li>
<li>The tangent (variational) equation is integrated in the same stages (f' = 1 in contact, 0 inside
the clearance) and renormalised by exact powers of two; <code>lyapunov</code> is
(ln|delta(t)| - ln|delta(t0)|) / (t - t0) with t0 the first grid point at or after lyapunovStart.</li>
<li>cos(omega t) and sin(omega t + phi) come from a table at half-step resolution; no trigonometric
call per sub-step.</li>
</ul>
<h2>Capabilities</h2>
<ul>
<li>canHandleVariableCommunicationStepSize, canGetAndSetFMUstate, canSerializeFMUstate: yes. The
serialized state is versioned, pointer-free and checksummed; restored in another process it
continues bit for bit.</li>
<li>canInterpolateInputs, providesDirectionalDerivative, canRunAsynchronuously: no
(maxOutputDerivativeOrder 0). Those functions return fmi2Error with a log message.</li>
<li>Any number of instances, in any threads; no global mutable state.</li>
<li>Log categories: logStatusError (always on), logStatusWarning, logCalls.</li>
</ul>
</body></html>
"#,
        version = env!("CARGO_PKG_VERSION"),
        guid = model_description::guid(),
        rows = rows
    )
}
