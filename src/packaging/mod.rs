//! Packs the `.fmu` files: the generated model description, the shared library and an HTML page
//! that documents the model, all from the model's table; and the SSP system files (`ssp`) of the
//! drivetrains described in `systems`.

pub mod ssp;
pub mod systems;

use crate::core::model::ModelInfo;
use crate::core::variables::Start;
use crate::{fmi2, fmi3};
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// The model description of `info` for one FMI version.
pub fn model_description(info: &ModelInfo, fmi: FmiVersion) -> String {
    match fmi {
        FmiVersion::V2 => fmi2::model_description::xml(info),
        FmiVersion::V3 => fmi3::model_description::xml(info),
    }
}

/// Where the repository keeps the model descriptions of one FMI version, below
/// `modelDescription/` (a test checks they are current).
pub fn model_description_dir(fmi: FmiVersion) -> &'static str {
    match fmi {
        FmiVersion::V2 => "modelDescription",
        FmiVersion::V3 => "modelDescription/fmi3",
    }
}

/// Write a model description where the repository keeps it: `<root>/<model_description_dir>`.
pub fn write_model_description(
    info: &ModelInfo,
    fmi: FmiVersion,
    root: &Path,
) -> Result<(), String> {
    let dir = root.join(model_description_dir(fmi));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.xml", info.identifier));
    std::fs::write(&path, model_description(info, fmi))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The FMI version whose platform names the `binaries/` folders follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    V2,
    V3,
}

/// Where an FMU keeps the shared library of one platform:
/// `binaries/<folder>/<modelIdentifier>.<extension>`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Platform {
    pub folder: String,
    pub extension: &'static str,
}

impl Platform {
    /// The archive path of the library of the model `identifier`.
    pub fn library_path(&self, identifier: &str) -> String {
        format!("binaries/{}/{identifier}.{}", self.folder, self.extension)
    }
}

/// The platform of a Rust target triple (`x86_64-unknown-linux-gnu`, `x86_64-pc-windows-msvc`,
/// `aarch64-apple-darwin`, ...; a cargo-zigbuild glibc suffix such as `.2.17` is ignored, and the
/// `<arch>-<os>` of `std::env::consts` is understood too). FMI 2.0 names the folders `win32`,
/// `win64`, `linux32`, `linux64` and `darwin64` (also for Apple silicon, as FMPy does); FMI 3.0
/// names them `<arch>-<os>`: `x86_64-linux`, `x86_64-windows`, `aarch64-darwin`, ...
pub fn platform(target: &str, fmi: FmiVersion) -> Result<Platform, String> {
    let unknown = || format!("no FMI {fmi:?} platform for the target {target:?}");
    let triple = target.split_once('.').map_or(target, |(t, _)| t);
    let (cpu, rest) = triple.split_once('-').ok_or_else(unknown)?;
    let rest: Vec<&str> = rest.split('-').collect();
    let arch = match cpu {
        "x86_64" => "x86_64",
        "i386" | "i586" | "i686" | "x86" => "x86",
        "aarch64" | "arm64" => "aarch64",
        c if c.starts_with("armv7") || c.starts_with("thumbv7") || c == "arm" => "aarch32",
        c if c.starts_with("riscv64") => "riscv64",
        c if c.starts_with("riscv32") => "riscv32",
        _ => return Err(unknown()),
    };
    let has = |name: &str| rest.contains(&name);
    let (os, extension) = match () {
        _ if has("android") => return Err(unknown()),
        _ if has("linux") => ("linux", "so"),
        _ if has("windows") => ("windows", "dll"),
        _ if has("darwin") || has("macos") => ("darwin", "dylib"),
        _ => return Err(unknown()),
    };
    let folder = match (fmi, arch, os) {
        (FmiVersion::V2, "x86_64", "linux") => "linux64".into(),
        (FmiVersion::V2, "x86", "linux") => "linux32".into(),
        (FmiVersion::V2, "x86_64", "windows") => "win64".into(),
        (FmiVersion::V2, "x86", "windows") => "win32".into(),
        (FmiVersion::V2, "x86_64" | "aarch64", "darwin") => "darwin64".into(),
        (FmiVersion::V2, _, _) => return Err(unknown()),
        (FmiVersion::V3, _, _) => format!("{arch}-{os}"),
    };
    Ok(Platform { folder, extension })
}

/// Zip `library`, as the binary of `platform`, with the model description of FMI version `fmi`
/// and documentation into `out`.
pub fn write_fmu(
    info: &ModelInfo,
    fmi: FmiVersion,
    library: &Path,
    platform: &Platform,
    out: &Path,
) -> Result<(), String> {
    let binary = std::fs::read(library).map_err(|e| {
        format!(
            "{}: {e} (build it first: ./scripts/build-fmu)",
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
            model_description(info, fmi).into_bytes(),
            0o644,
        ),
        (platform.library_path(info.identifier), binary, 0o755),
        (
            "documentation/index.html".into(),
            documentation(info, fmi).into_bytes(),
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
pub fn documentation(info: &ModelInfo, fmi: FmiVersion) -> String {
    let rows: String = info
        .variables
        .iter()
        .filter(|v| fmi == FmiVersion::V3 || !v.fmi3_only)
        .map(|v| {
            let start = match v.start {
                Start::Real(x) => x.to_string(),
                Start::Integer(i) => i.to_string(),
                Start::Boolean(b) => b.to_string(),
                Start::UInt64(u) => u.to_string(),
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
    let (standard, key, token, interfaces) = match fmi {
        FmiVersion::V2 => (
            "FMI 2.0",
            "GUID",
            fmi2::model_description::guid(info),
            FMI2_CAPABILITIES,
        ),
        FmiVersion::V3 => (
            "FMI 3.0",
            "instantiation token",
            fmi3::model_description::instantiation_token(info),
            FMI3_CAPABILITIES,
        ),
    };
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name} FMU</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}} table{{border-collapse:collapse}} td,th{{border:1px solid #aaa;padding:.2em .5em}}</style>
</head><body>
<h1>{name} {version}</h1>
<p>{description}. {standard} Model Exchange and Co-Simulation, {key} <code>{token}</code>.</p>
{notes}
<h2>Variables</h2>
<table><tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>start</th><th>unit</th><th>limits</th><th>meaning</th></tr>
{rows}</table>
<h2>Capabilities</h2>
<ul>
<li>Model Exchange: {states} continuous states, {indicators} event indicators.</li>
{interfaces}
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
        notes = info.documentation,
        rows = rows,
        states = crate::core::variables::states(info.variables).len(),
        indicators = info.event_indicators.len()
    )
}

const FMI2_CAPABILITIES: &str = "<li>canHandleVariableCommunicationStepSize, canGetAndSetFMUstate, \
canSerializeFMUstate: yes. The serialized state is versioned, pointer-free and checksummed; restored \
in another process it continues bit for bit.</li>
<li>canInterpolateInputs, providesDirectionalDerivative, canRunAsynchronuously: no \
(maxOutputDerivativeOrder 0). Those functions return fmi2Error with a log message.</li>";

const FMI3_CAPABILITIES: &str = "<li>canHandleVariableCommunicationStepSize, canGetAndSetFMUState, \
canSerializeFMUState: yes. The serialized state is versioned, pointer-free and checksummed; restored \
in another process it continues bit for bit.</li>
<li>Co-Simulation with event mode and early return where the model has contact events: with \
earlyReturnAllowed, fmi3DoStep stops at the located contact, and with eventModeUsed it asks for \
event mode there.</li>
<li>Arrays: with the structural parameter poincareCapacity, one fmi3DoStep over many forcing \
periods returns every Poincar&eacute; point and the Lyapunov sums at them.</li>
<li>Directional and adjoint derivatives, intermediate update, clocks, scheduled execution: no. \
Those functions return fmi3Error with a log message.</li>";

#[cfg(test)]
mod tests {
    use super::{model_description, model_description_dir, platform, FmiVersion};

    #[test]
    fn the_checked_in_model_descriptions_are_current() {
        for fmi in [FmiVersion::V2, FmiVersion::V3] {
            let ensembles = crate::served::ENSEMBLES
                .iter()
                .filter(|_| fmi == FmiVersion::V3);
            for info in crate::served::MODELS
                .iter()
                .chain(ensembles)
                .map(|m| &m.info)
            {
                let path = format!(
                    "{}/{}/{}.xml",
                    env!("CARGO_MANIFEST_DIR"),
                    model_description_dir(fmi),
                    info.identifier
                );
                let stored = std::fs::read_to_string(&path).unwrap_or_default();
                assert!(
                    stored == model_description(info, fmi),
                    "{path} is stale: run ./scripts/build-fmu and commit it"
                );
            }
        }
    }

    #[test]
    fn platform_folders_and_extensions() {
        let (v2, v3) = (FmiVersion::V2, FmiVersion::V3);
        let cases = [
            ("x86_64-unknown-linux-gnu", v2, "linux64", "so"),
            ("x86_64-unknown-linux-gnu.2.17", v2, "linux64", "so"),
            ("x86_64-unknown-linux-musl", v2, "linux64", "so"),
            ("x86_64-linux", v2, "linux64", "so"), // std::env::consts, the packer's default
            ("i686-unknown-linux-gnu", v2, "linux32", "so"),
            ("x86_64-pc-windows-msvc", v2, "win64", "dll"),
            ("x86_64-pc-windows-gnu", v2, "win64", "dll"),
            ("i686-pc-windows-msvc", v2, "win32", "dll"),
            ("x86_64-apple-darwin", v2, "darwin64", "dylib"),
            ("aarch64-apple-darwin", v2, "darwin64", "dylib"),
            ("aarch64-macos", v2, "darwin64", "dylib"),
            ("x86_64-unknown-linux-gnu.2.17", v3, "x86_64-linux", "so"),
            ("aarch64-unknown-linux-gnu", v3, "aarch64-linux", "so"),
            ("armv7-unknown-linux-gnueabihf", v3, "aarch32-linux", "so"),
            ("riscv64gc-unknown-linux-gnu", v3, "riscv64-linux", "so"),
            ("i686-unknown-linux-gnu", v3, "x86-linux", "so"),
            ("x86_64-pc-windows-msvc", v3, "x86_64-windows", "dll"),
            ("aarch64-pc-windows-msvc", v3, "aarch64-windows", "dll"),
            ("x86_64-apple-darwin", v3, "x86_64-darwin", "dylib"),
            ("aarch64-apple-darwin", v3, "aarch64-darwin", "dylib"),
        ];
        for (target, fmi, folder, extension) in cases {
            let p = platform(target, fmi).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                (p.folder.as_str(), p.extension),
                (folder, extension),
                "{target}"
            );
        }
    }

    #[test]
    fn targets_without_a_platform_are_refused() {
        // FMI 2.0 has no folder for ARM Linux or Windows, nor for RISC-V
        let fmi2_only = [
            "aarch64-unknown-linux-gnu",
            "aarch64-pc-windows-msvc",
            "riscv64gc-unknown-linux-gnu",
        ];
        for target in fmi2_only {
            assert!(platform(target, FmiVersion::V2).is_err(), "{target}");
        }
        let neither = [
            "aarch64-linux-android",
            "aarch64-apple-ios",
            "wasm32-unknown-unknown",
            "x86_64-unknown-freebsd",
            "powerpc64le-unknown-linux-gnu",
            "x86_64",
            "",
        ];
        for target in neither {
            for fmi in [FmiVersion::V2, FmiVersion::V3] {
                let err = platform(target, fmi).unwrap_err();
                assert!(err.contains(&format!("{target:?}")), "{err}");
            }
        }
    }

    #[test]
    fn library_path_in_the_archive() {
        let win = platform("x86_64-pc-windows-msvc", FmiVersion::V2).unwrap();
        assert_eq!(win.library_path("GearPair"), "binaries/win64/GearPair.dll");
        let mac = platform("aarch64-apple-darwin", FmiVersion::V3).unwrap();
        assert_eq!(
            mac.library_path("Motor"),
            "binaries/aarch64-darwin/Motor.dylib"
        );
    }
}
