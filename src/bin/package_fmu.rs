//! Writes `modelDescription/<Model>.xml` and `modelDescription/fmi3/<Model>.xml` and packs
//! `target/fmu/<Model>.fmu` (FMI 2.0) and `target/fmu/fmi3/<Model>.fmu` (FMI 3.0) for every
//! model, each with the one release library (it exports both ABIs), as the binary of the target's
//! platform (`binaries/linux64/` and `binaries/x86_64-linux/` for x86_64 Linux). Usage: `package-fmu [--library PATH] [--target TRIPLE] [--out-dir DIR]`;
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
        for info in gearpair::served::MODELS.iter().map(|m| &m.info) {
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
    ExitCode::SUCCESS
}
