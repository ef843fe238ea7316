//! `isovox generate`: a built-in model (fixed or parametrised, e.g. `twisted_beam_8x8x32_blocks`)
//! written as GoTools files, so that other tools (ParaView, GoTools, IFEM) and other runs read
//! the same model: the geometry, one volume per block, and the field beside it, in the layout of
//! `assets/models` (byte for byte for the fixed names).

use anyhow::{Context, Result, bail};
use isovox_core::formats::g2;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct GenerateArgs {
    /// A built-in model: one of `isovox_core::builtin::names()` or a parametrised name
    /// (`twisted_beam_NXxNYxNZ`, `NAME_splitK`, `NAME_blocks`); `builtin:` in front is allowed.
    pub name: String,
    /// The geometry's `.g2` file.
    pub output: PathBuf,
    /// The field's `.g2` file (default: the output with `.field.g2` for `.g2`).
    #[arg(long)]
    pub field_output: Option<PathBuf>,
}

pub fn run(args: &GenerateArgs) -> Result<()> {
    let name = args.name.strip_prefix("builtin:").unwrap_or(&args.name);
    let model = isovox_core::builtin::resolve(name)?;
    let field_path = args
        .field_output
        .clone()
        .unwrap_or_else(|| field_path_for(&args.output));
    if field_path == args.output {
        bail!(
            "{}: the field would overwrite the geometry; give --field-output",
            args.output.display()
        );
    }
    write(
        &args.output,
        &g2::write_volumes(model.blocks.iter().map(|b| &b.geometry)),
    )?;
    let fields: Vec<_> = model
        .blocks
        .iter()
        .filter_map(|b| b.field.as_ref())
        .collect();
    println!(
        "{}: {} block(s), {} control points",
        args.output.display(),
        model.blocks.len(),
        model.num_control_points()
    );
    if fields.len() == model.blocks.len() {
        write(&field_path, &g2::write_volumes(fields))?;
        println!(
            "{}: the field '{}' (read it with --field-file)",
            field_path.display(),
            model.field_name.as_deref().unwrap_or("field")
        );
    }
    Ok(())
}

/// `beam.g2` -> `beam.field.g2`; any other name gets `.field.g2` appended.
fn field_path_for(output: &Path) -> PathBuf {
    let s = output.to_string_lossy();
    match s.strip_suffix(".g2") {
        Some(stem) => PathBuf::from(format!("{stem}.field.g2")),
        None => PathBuf::from(format!("{s}.field.g2")),
    }
}

fn write(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
    }
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}
