//! `isovox voxelize`: rho(phi^-1(x)) on a voxel grid, written as VTK ImageData.

use crate::args::{FieldArgs, Resolution, parse_res};
use crate::{input, output};
use anyhow::{Context, Result, bail};
use isovox_core::Model;
use isovox_core::formats::vti::{VtiData, write_vti};
use isovox_core::voxel::GridSpec;
use isovox_gpu::voxelize::{VoxelGrid, VoxelizeOptions, Voxelizer};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct VoxelizeArgs {
    /// A model file, a scene (`.toml`) or `builtin:NAME`.
    pub input: String,
    /// Resolution: `N` (cubic voxels, N along the longest axis) or `NXxNYxNZ`.
    #[arg(long, value_parser = parse_res, allow_hyphen_values = true)]
    pub res: Resolution,
    /// Output `.vti` file.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub field: FieldArgs,
}

pub fn run(args: &VoxelizeArgs) -> Result<()> {
    let input = &args.input;
    let (model, warnings) =
        input::load(input, &args.field).with_context(|| format!("cannot load {input}"))?;
    input::warn(&warnings);
    if model.blocks.is_empty() {
        bail!("{input}: the model has no blocks");
    }
    let spec = match args.res {
        Resolution::Cubic(n) => GridSpec::cubic(&model, n),
        Resolution::PerAxis(r) => GridSpec::for_model(&model, r),
    };
    let ctx = isovox_gpu::GpuContext::headless()?;
    eprintln!("adapter: {}", ctx.describe());
    let gm = isovox_gpu::GpuModel::upload(&ctx, &model)?;
    let vox = Voxelizer::new(&ctx, &gm)?;
    let bar = output::progress_bar("voxelizing");
    let opts = VoxelizeOptions {
        levels: Some(1),
        ..Default::default()
    };
    let grid = vox.voxelize(&ctx, &gm, &spec, &opts, &mut |f| {
        bar.set_position((f * 1000.0) as u64)
    })?;
    bar.finish_and_clear();
    let data = grid.read_level(&ctx, 0)?;
    write(&args.output, &model, &spec, &data)?;
    report(&args.output, &spec, &grid);
    Ok(())
}

/// Writes level 0 of the grid (`data`: field times validity, validity per voxel) as `.vti`:
/// the field (NaN where invalid) and the validity.
fn write(output: &Path, model: &Model, spec: &GridSpec, data: &[[f32; 2]]) -> Result<()> {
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
    .with_context(|| format!("cannot write {}", output.display()))
}

/// The grid's size, spacing and voxelization statistics on stdout.
fn report(output: &Path, spec: &GridSpec, grid: &VoxelGrid) {
    let st = &grid.stats;
    let sp = spec.spacing();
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
}
