//! Writes `modelDescription/modelDescription.xml` and packs `target/fmu/GearPair.fmu` from the
//! release library. Usage: `package-fmu [--library PATH] [--out PATH]`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut library = root.join("target/release/libgearpair.so");
    let mut out = root.join("target/fmu/GearPair.fmu");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match (arg.as_str(), args.next()) {
            ("--library", Some(path)) => library = PathBuf::from(path),
            ("--out", Some(path)) => out = PathBuf::from(path),
            _ => {
                eprintln!("usage: package-fmu [--library PATH] [--out PATH]");
                return ExitCode::from(2);
            }
        }
    }
    let xml_path = root.join("modelDescription/modelDescription.xml");
    match gearpair::packaging::write_model_description(&xml_path)
        .and_then(|()| gearpair::packaging::write_fmu(&library, &out))
    {
        Ok(()) => {
            println!("wrote {} and {}", xml_path.display(), out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("package-fmu: {e}");
            ExitCode::FAILURE
        }
    }
}
