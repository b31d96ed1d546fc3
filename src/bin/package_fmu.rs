//! Writes `modelDescription/<Model>.xml` and packs `target/fmu/<Model>.fmu` for every model,
//! each with the one release library. Usage: `package-fmu [--library PATH] [--out-dir DIR]`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut library = root.join("target/release/libgearpair.so");
    let mut out_dir = root.join("target/fmu");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match (arg.as_str(), args.next()) {
            ("--library", Some(path)) => library = PathBuf::from(path),
            ("--out-dir", Some(path)) => out_dir = PathBuf::from(path),
            _ => {
                eprintln!("usage: package-fmu [--library PATH] [--out-dir DIR]");
                return ExitCode::from(2);
            }
        }
    }
    let xml_dir = root.join("modelDescription");
    for info in gearpair::served::MODELS.iter().map(|m| &m.info) {
        let fmu = out_dir.join(format!("{}.fmu", info.identifier));
        let written = gearpair::packaging::write_model_description(info, &xml_dir)
            .and_then(|()| gearpair::packaging::write_fmu(info, &library, &fmu));
        match written {
            Ok(()) => println!("wrote {}", fmu.display()),
            Err(e) => {
                eprintln!("package-fmu: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
