//! `isovox`: the command-line front end (the main job where there is no display).
//!
//! Subcommands grow with the renderer; every one reports bad input as an error that names the
//! file, the place and the problem, and exits non-zero.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use isovox_core::Model;
use isovox_core::formats::{self, LoadOptions};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "isovox",
    version,
    about = "GPU ray-casting of isogeometric volumes (multi-block trivariate B-splines)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print blocks, degrees, control-point counts, parameter domains, bounding box and field range.
    Info {
        /// A model file (`.g2`, G+Smo `.xml`, IFEM `.hdf5`), a scene (`.toml`) or `builtin:NAME`.
        input: String,
        /// A second `.g2` of dim 1 on the same bases: the scalar field.
        #[arg(long)]
        field_file: Option<PathBuf>,
        /// Field name in an IFEM HDF5 file (e.g. "von Mises stress"); without it, the fields are listed.
        #[arg(long)]
        field: Option<String>,
        /// Time level in an IFEM HDF5 file (default: the first).
        #[arg(long)]
        level: Option<usize>,
    },
    /// Voxelize rho(phi^-1(x)) on the GPU and write the grid as VTK ImageData (`.vti`).
    Voxelize {
        /// A model file, a scene (`.toml`) or `builtin:NAME`.
        input: String,
        /// Resolution: `N` (cubic voxels, N along the longest axis) or `NXxNYxNZ`.
        #[arg(long, value_parser = parse_res)]
        res: Resolution,
        /// Output `.vti` file.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        field_file: Option<PathBuf>,
        #[arg(long)]
        field: Option<String>,
        #[arg(long)]
        level: Option<usize>,
    },
}

/// A grid resolution from the command line.
#[derive(Clone, Copy, Debug)]
enum Resolution {
    Cubic(u32),
    PerAxis([u32; 3]),
}

fn parse_res(s: &str) -> Result<Resolution, String> {
    let parse = |t: &str| -> Result<u32, String> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a positive whole number"))?;
        if v == 0 {
            Err("a resolution must be at least 1".into())
        } else {
            Ok(v)
        }
    };
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    match parts.as_slice() {
        [n] => Ok(Resolution::Cubic(parse(n)?)),
        [a, b, c] => Ok(Resolution::PerAxis([parse(a)?, parse(b)?, parse(c)?])),
        _ => Err(format!("'{s}' is neither N nor NXxNYxNZ")),
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info {
            input,
            field_file,
            field,
            level,
        } => info(&input, field_file, field, level),
        Command::Voxelize {
            input,
            res,
            output,
            field_file,
            field,
            level,
        } => voxelize(&input, res, &output, field_file, field, level),
    }
}

/// Loads a model named on the command line: `builtin:NAME`, a scene file, or a model file.
fn load(
    input: &str,
    field_file: Option<PathBuf>,
    field: Option<String>,
    level: Option<usize>,
) -> Result<(Model, Vec<String>)> {
    if let Some(name) = input.strip_prefix("builtin:") {
        let Some(model) = isovox_core::builtin::by_name(name) else {
            bail!(
                "unknown built-in model '{name}' (known: {})",
                isovox_core::builtin::names().join(", ")
            );
        };
        return Ok((model, Vec::new()));
    }
    let path = PathBuf::from(input);
    if path.extension().is_some_and(|e| e == "toml") {
        let scene = isovox_core::scene::Scene::load(&path)?;
        let loaded = scene.load_model()?;
        return Ok((loaded.model, loaded.warnings));
    }
    if path.extension().is_some_and(|e| e == "hdf5" || e == "h5") && field.is_none() {
        let fields = formats::ifem::list_fields(&path)?;
        let mut s = format!(
            "{}: choose a field with --field NAME; the file has:",
            path.display()
        );
        for f in fields {
            s.push_str(&format!("\n  {f}"));
        }
        bail!(s);
    }
    let loaded = formats::load_model(
        &path,
        &LoadOptions {
            field_path: field_file,
            field_name: field,
            level,
        },
    )?;
    Ok((loaded.model, loaded.warnings))
}

fn info(
    input: &str,
    field_file: Option<PathBuf>,
    field: Option<String>,
    level: Option<usize>,
) -> Result<()> {
    let (model, warnings) =
        load(input, field_file, field, level).with_context(|| format!("cannot load {input}"))?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", describe(input, &model));
    Ok(())
}

/// The `info` report.
fn describe(input: &str, model: &Model) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let bb = model.bbox();
    let _ = writeln!(
        s,
        "{input}: {} block(s), {} control points",
        model.blocks.len(),
        model.num_control_points()
    );
    let _ = writeln!(
        s,
        "  bounding box [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}] (diagonal {:.6})",
        bb.min.x,
        bb.max.x,
        bb.min.y,
        bb.max.y,
        bb.min.z,
        bb.max.z,
        bb.diagonal()
    );
    match (model.field_name.as_deref(), model.field_range()) {
        (name, Some((lo, hi))) => {
            let _ = writeln!(
                s,
                "  field '{}': range [{lo:.6e}, {hi:.6e}]",
                name.unwrap_or("field")
            );
        }
        _ => {
            let _ = writeln!(s, "  field: none (renders show the parameter w)");
        }
    }
    for (i, b) in model.blocks.iter().enumerate() {
        let g = &b.geometry;
        let deg = g.orders().map(|o| o - 1);
        let n = g.n_ctrl();
        let dom = g.domain();
        let elems = g.knots().each_ref().map(|k| k.elements().len());
        let bb = g.bbox();
        let _ = writeln!(
            s,
            "  block {i} '{}': degrees {}x{}x{}, control points {}x{}x{} = {}, elements {}x{}x{}{}",
            b.name,
            deg[0],
            deg[1],
            deg[2],
            n[0],
            n[1],
            n[2],
            g.num_ctrl(),
            elems[0],
            elems[1],
            elems[2],
            if g.is_rational() { ", rational" } else { "" }
        );
        let _ = writeln!(
            s,
            "    domain [{}, {}] x [{}, {}] x [{}, {}]; bbox [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}]",
            dom[0].0,
            dom[0].1,
            dom[1].0,
            dom[1].1,
            dom[2].0,
            dom[2].1,
            bb.min.x,
            bb.max.x,
            bb.min.y,
            bb.max.y,
            bb.min.z,
            bb.max.z
        );
        if let (Some(f), Some((lo, hi))) = (&b.field, b.field_range) {
            let fd = f.orders().map(|o| o - 1);
            let fnc = f.n_ctrl();
            let _ = writeln!(
                s,
                "    field: degrees {}x{}x{}, control points {}x{}x{}, range [{lo:.6e}, {hi:.6e}]",
                fd[0], fd[1], fd[2], fnc[0], fnc[1], fnc[2]
            );
        }
    }
    s
}

fn voxelize(
    input: &str,
    res: Resolution,
    output: &std::path::Path,
    field_file: Option<PathBuf>,
    field: Option<String>,
    level: Option<usize>,
) -> Result<()> {
    use isovox_core::formats::vti::{VtiData, write_vti};
    use isovox_core::voxel::GridSpec;
    use isovox_gpu::voxelize::{VoxelizeOptions, Voxelizer};
    let (model, warnings) =
        load(input, field_file, field, level).with_context(|| format!("cannot load {input}"))?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if model.blocks.is_empty() {
        bail!("{input}: the model has no blocks");
    }
    let spec = match res {
        Resolution::Cubic(n) => GridSpec::cubic(&model, n),
        Resolution::PerAxis(r) => GridSpec::for_model(&model, r),
    };
    let ctx = isovox_gpu::GpuContext::headless()?;
    eprintln!("adapter: {}", ctx.describe());
    let gm = isovox_gpu::GpuModel::upload(&ctx, &model)?;
    let vox = Voxelizer::new(&ctx, &gm)?;
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template("voxelizing {bar:40} {percent:>3}% {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let opts = VoxelizeOptions {
        levels: Some(1),
        ..Default::default()
    };
    let grid = vox.voxelize(&ctx, &gm, &spec, &opts, &mut |f| {
        bar.set_position((f * 1000.0) as u64)
    })?;
    bar.finish_and_clear();
    let data = grid.read_level(&ctx, 0)?;
    let field: Vec<f32> = data
        .iter()
        .map(|v| if v[1] > 0.5 { v[0] / v[1] } else { f32::NAN })
        .collect();
    let valid: Vec<u8> = data.iter().map(|v| (v[1] > 0.5) as u8).collect();
    let sp = spec.spacing();
    let o = spec.bbox.min + 0.5 * sp;
    let file = std::fs::File::create(output)
        .with_context(|| format!("cannot create {}", output.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let name = model
        .field_name
        .clone()
        .unwrap_or_else(|| "parameter w".into());
    write_vti(
        &mut w,
        o.to_array(),
        sp.to_array(),
        spec.res,
        &[
            (&name, VtiData::Float32(&field)),
            ("valid", VtiData::UInt8(&valid)),
        ],
    )
    .with_context(|| format!("cannot write {}", output.display()))?;
    let st = grid.stats;
    let [nx, ny, nz] = spec.res;
    println!(
        "{}: {nx}x{ny}x{nz} voxels ({:.1} MiB on the GPU), spacing {:.4e} x {:.4e} x {:.4e}, voxelized in {:.3} s",
        output.display(),
        grid.bytes as f64 / (1 << 20) as f64,
        sp.x,
        sp.y,
        sp.z,
        grid.seconds
    );
    println!(
        "  valid {} of {} voxels ({:.1}%); Newton iterations per voxel mean {:.2}, max {}; {} runs; {} voxels failed (iteration cap, left invalid)",
        st.valid,
        st.voxels,
        100.0 * st.valid as f64 / st.voxels.max(1) as f64,
        st.mean_iterations(),
        st.max_iterations,
        st.runs,
        st.failed
    );
    Ok(())
}
