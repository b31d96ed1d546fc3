//! Writes `modelDescription/<Model>.xml` and `modelDescription/fmi3/<Model>.xml` and packs
//! `target/fmu/<Model>.fmu` (FMI 2.0) and `target/fmu/fmi3/<Model>.fmu` (FMI 3.0) for every
//! model, each with the one release library (it exports both ABIs), as the binary of the target's
//! platform (`binaries/linux64/` and `binaries/x86_64-linux/` for x86_64 Linux); then the SSP
//! systems `target/fmu/ssp/<System>.ssp` and their `modelDescription/ssp/<System>.ssd`. Usage: `package-fmu [--library PATH] [--target TRIPLE] [--out-dir DIR]`;
//! the target defaults to the one this packer was built for.

use gearpair::packaging::{platform, FmiVersion};
use std::env::consts::{ARCH, DLL_PREFIX, DLL_SUFFIX, OS};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut library = root.join(format!("target/release/{DLL_PREFIX}gearpair{DLL_SUFFIX}"));
    let mut target = format!("{ARCH}-{OS}");
    let mut out_dir = root.join("target/fmu");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match (arg.as_str(), args.next()) {
            ("--library", Some(path)) => library = PathBuf::from(path),
            ("--target", Some(triple)) => target = triple,
            ("--out-dir", Some(path)) => out_dir = PathBuf::from(path),
            _ => {
                eprintln!("usage: package-fmu [--library PATH] [--target TRIPLE] [--out-dir DIR]");
                return ExitCode::from(2);
            }
        }
    }
    for (fmi, sub_dir) in [(FmiVersion::V2, ""), (FmiVersion::V3, "fmi3")] {
        let platform = match platform(&target, fmi) {
            Ok(platform) => platform,
            Err(e) => {
                eprintln!("package-fmu: {e}");
                return ExitCode::from(2);
            }
        };
        // The ensembles are FMI 3.0 only.
        let ensembles = gearpair::served::ENSEMBLES
            .iter()
            .filter(|_| fmi == FmiVersion::V3);
        for info in gearpair::served::MODELS
            .iter()
            .chain(ensembles)
            .map(|m| &m.info)
        {
            let fmu = out_dir
                .join(sub_dir)
                .join(format!("{}.fmu", info.identifier));
            let written =
                gearpair::packaging::write_model_description(info, fmi, &root).and_then(|()| {
                    gearpair::packaging::write_fmu(info, fmi, &library, &platform, &fmu)
                });
            match written {
                Ok(()) => println!("wrote {}", fmu.display()),
                Err(e) => {
                    eprintln!("package-fmu: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    }
    // The SSP systems, with the FMI 2.0 FMUs just written; their SystemStructure.ssd is kept in
    // the repository too.
    for system in gearpair::packaging::systems::SYSTEMS {
        let ssp = out_dir.join("ssp").join(format!("{}.ssp", system.name));
        let ssd_dir = root.join("modelDescription").join("ssp");
        let written = gearpair::packaging::ssp::ssd(system)
            .and_then(|xml| {
                std::fs::create_dir_all(&ssd_dir)
                    .and_then(|()| {
                        std::fs::write(ssd_dir.join(format!("{}.ssd", system.name)), xml)
                    })
                    .map_err(|e| format!("{}: {e}", ssd_dir.display()))
            })
            .and_then(|()| gearpair::packaging::ssp::write_ssp(system, &out_dir, &ssp));
        match written {
            Ok(()) => println!("wrote {}", ssp.display()),
            Err(e) => {
                eprintln!("package-fmu: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
