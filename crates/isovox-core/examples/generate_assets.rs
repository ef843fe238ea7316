//! Writes the built-in models as GoTools files plus a README into a folder:
//!
//! ```text
//! cargo run -p isovox-core --example generate_assets -- assets/models
//! ```
//!
//! The test `assets_match_the_generator` (crates/isovox-core/tests/builtin.rs) checks that the
//! committed `assets/models` equal this output byte for byte.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let (Some(dir), None) = (args.next(), args.next()) else {
        eprintln!("usage: generate_assets <output folder>   (e.g. assets/models)");
        return ExitCode::from(2);
    };
    let dir = PathBuf::from(dir);
    match isovox_core::builtin::write_assets(&dir) {
        Ok(paths) => {
            for p in paths {
                println!("{}", p.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}: {e}", dir.display());
            ExitCode::FAILURE
        }
    }
}
