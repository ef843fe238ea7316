//! `isovox`: the command-line front end (the main job where there is no display).
//!
//! Subcommands grow with the renderer; every one reports bad input as an error that names the
//! file, the place and the problem, and exits non-zero.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use isovox_core::Model;
use isovox_core::formats::{self, LoadOptions};
use std::path::PathBuf;

mod sweep;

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
        #[arg(long, value_parser = parse_res, allow_hyphen_values = true)]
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
    /// Render a scene with every method (one voxel grid for all), write each image with its
    /// hybrid-ratio and dE images, and print a table: time, samples, grid share, dE against the
    /// CPU reference.
    Methods {
        /// A scene (`.toml`); default: the embedded default scene.
        input: Option<String>,
        /// Voxel grid: `N` per axis or `NXxNYxNZ` (default: the scene's).
        #[arg(long, value_parser = parse_res, allow_hyphen_values = true)]
        grid: Option<Resolution>,
        /// Image size `WxH` (default: the scene's).
        #[arg(long, value_parser = parse_size, allow_hyphen_values = true)]
        size: Option<[u32; 2]>,
        /// Output directory.
        #[arg(short, long)]
        out: PathBuf,
        /// Grids without the boundary layer: thin and hybrid direct/thin as in the thesis (the
        /// scene's `render.boundary_layer = false`).
        #[arg(long)]
        no_boundary_layer: bool,
    },
    /// CIEDE2000 colour difference of two images of the same size (all pixels): max, mean, variance.
    Diff(DiffArgs),
    /// What accuracy costs in time: per case a reference, then every method at halving sampling
    /// distances with max/mean #S, dE and frame time; tables (Markdown, CSV), images and plots.
    Sweep(sweep::SweepArgs),
    /// Ray-cast a scene (or a model file, with a fitted camera and a default transfer function)
    /// on the GPU and write the image.
    Render {
        /// A scene (`.toml`), a model file (`.g2`, `.xml`, `.hdf5` with --field) or `builtin:NAME`;
        /// without it, the embedded default scene (the twisted bar).
        input: Option<String>,
        /// direct, reference, voxelized, thin_boundary_accurate, thick_boundary_accurate,
        /// hybrid_direct_thin, hybrid_direct_thick, hybrid_direct_voxelized, lod_hierarchy
        /// (default: the scene's).
        #[arg(long, value_parser = parse_method)]
        method: Option<isovox_core::scene::Method>,
        /// Voxel grid for the grid methods: `N` per axis or `NXxNYxNZ` (default: the scene's).
        #[arg(long, value_parser = parse_res, allow_hyphen_values = true)]
        grid: Option<Resolution>,
        /// Write the hybrid ratio image (grey: black = all spline samples, white = all grid).
        #[arg(long)]
        ratio: Option<PathBuf>,
        /// Write the samples-per-pixel image (grey, white = the image's max(#S)).
        #[arg(long)]
        samples: Option<PathBuf>,
        /// A clipping plane `OX,OY,OZ,NX,NY,NZ`: through the origin O, removing the side the
        /// normal N points to; added to the scene's, repeatable (at most 6 in all).
        #[arg(long = "clip", value_parser = parse_clip, allow_hyphen_values = true)]
        clip: Vec<isovox_core::scene::ClipPlane>,
        /// Local illumination from the field's gradient (headlight; the scene's
        /// `[render.shading]` if it has one, else ambient 0.3, diffuse 0.7, specular 0.3,
        /// shininess 24).
        #[arg(long)]
        shading: bool,
        /// The scalar between two samples: `linear` (the thesis') or `cubic_hermite` (from the
        /// field's derivative along the ray; the same accuracy at a larger step) (default: the
        /// scene's).
        #[arg(long, value_parser = parse_interpolation)]
        interpolation: Option<isovox_core::scene::ScalarInterpolation>,
        /// More supersampling where the scalar crosses the transfer function fast between two
        /// samples (sub-steps of 1/16 of its smallest point spacing, at most 256; never fewer
        /// than the scene's `supersampling`).
        #[arg(long)]
        adaptive_supersampling: bool,
        /// Take every sample: no empty-space skipping even where the transfer function makes
        /// bricks of the field transparent (the scene's `render.empty_space_skipping = false`).
        #[arg(long)]
        no_empty_space_skipping: bool,
        /// A grid without the boundary layer: thin and hybrid direct/thin skip the samples whose
        /// voxels reach outside the model, as in the thesis (the scene's
        /// `render.boundary_layer = false`).
        #[arg(long)]
        no_boundary_layer: bool,
        /// Pre-integrated transfer function: one lookup per interval in a table of the function
        /// integrated over one step between every pair of values, in place of the
        /// supersampling sub-steps (the scene's `render.pre_integration`; linear interpolation
        /// only).
        #[arg(long)]
        pre_integration: bool,
        /// Sampling distance ds in model units (default: the scene's).
        #[arg(long, allow_hyphen_values = true)]
        step: Option<f64>,
        /// Image size `WxH` (default: the scene's).
        #[arg(long, value_parser = parse_size, allow_hyphen_values = true)]
        size: Option<[u32; 2]>,
        /// Output PNG (sRGB 8-bit).
        #[arg(short, long)]
        output: PathBuf,
        /// Also write linear float RGBA as OpenEXR.
        #[arg(long)]
        exr: Option<PathBuf>,
        /// Render on the CPU with the f64 reference implementation instead of the GPU.
        #[arg(long)]
        cpu: bool,
        /// GPU: render this many frames after a warm-up frame and report the median frame time.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        frames: u32,
        #[arg(long)]
        field_file: Option<PathBuf>,
        #[arg(long)]
        field: Option<String>,
        #[arg(long)]
        level: Option<usize>,
    },
}

/// Extra subcommand: CIEDE2000 between two images.
#[derive(clap::Args, Debug)]
struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Write the colour-coded dE map (thesis table 3.1: grey <= 1, blue <= 5, green <= 10, red).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

fn parse_method(s: &str) -> Result<isovox_core::scene::Method, String> {
    isovox_core::scene::Method::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = isovox_core::scene::Method::ALL
            .iter()
            .map(|m| m.name())
            .collect();
        format!("unknown method '{s}' (one of: {})", names.join(", "))
    })
}

pub(crate) fn parse_interpolation(
    s: &str,
) -> Result<isovox_core::scene::ScalarInterpolation, String> {
    use isovox_core::scene::ScalarInterpolation;
    ScalarInterpolation::parse(s).ok_or_else(|| {
        let names: Vec<&str> = ScalarInterpolation::ALL.iter().map(|m| m.name()).collect();
        format!("unknown interpolation '{s}' (one of: {})", names.join(", "))
    })
}

fn parse_clip(s: &str) -> Result<isovox_core::scene::ClipPlane, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("'{t}' is not a finite number"))
        })
        .collect::<Result<_, _>>()?;
    let [ox, oy, oz, nx, ny, nz] = v[..] else {
        return Err(format!(
            "'{s}' is not OX,OY,OZ,NX,NY,NZ (six numbers: the plane's origin and normal)"
        ));
    };
    if [nx, ny, nz] == [0.0; 3] {
        return Err(format!("'{s}': the normal is zero"));
    }
    Ok(isovox_core::scene::ClipPlane {
        origin: [ox, oy, oz],
        normal: [nx, ny, nz],
    })
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not WxH (e.g. 256x192)"))?;
    let p = |t: &str| -> Result<u32, String> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a positive whole number"))?;
        if (1..=16384).contains(&v) {
            Ok(v)
        } else {
            Err(format!("{v} is outside 1..=16384"))
        }
    };
    Ok([p(w)?, p(h)?])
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
        Command::Diff(d) => diff(&d),
        Command::Sweep(a) => sweep::sweep(&a),
        Command::Methods {
            input,
            grid,
            size,
            out,
            no_boundary_layer,
        } => methods(
            input.as_deref().unwrap_or(DEFAULT_SCENE),
            grid,
            size,
            &out,
            no_boundary_layer,
        ),
        Command::Render {
            input,
            method,
            grid,
            ratio,
            samples,
            clip,
            shading,
            interpolation,
            adaptive_supersampling,
            no_empty_space_skipping,
            no_boundary_layer,
            pre_integration,
            step,
            size,
            output,
            exr,
            cpu,
            frames,
            field_file,
            field,
            level,
        } => render(
            input.as_deref().unwrap_or(DEFAULT_SCENE),
            RenderOptions {
                method,
                grid,
                ratio,
                samples,
                clip,
                shading,
                interpolation,
                adaptive_supersampling,
                no_empty_space_skipping,
                no_boundary_layer,
                pre_integration,
            },
            step,
            size,
            &output,
            exr.as_deref(),
            cpu,
            frames,
            field_file,
            field,
            level,
        ),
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

/// The smallest GPU sampling distance, relative to the model size (f32 ray marching).
const MIN_GPU_STEP: f64 = 1e-6;

/// The name standing for the embedded default scene.
const DEFAULT_SCENE: &str = "default-scene";

/// A scene for `input`: the embedded default scene, the scene file itself, or a model with a fitted camera and the default
/// transfer function over its field range.
fn scene_for(
    input: &str,
    field_file: Option<PathBuf>,
    field: Option<String>,
    level: Option<usize>,
) -> Result<(isovox_core::scene::Scene, Model, Vec<String>)> {
    use isovox_core::scene::{Camera, Scene};
    if input == DEFAULT_SCENE {
        let scene = Scene::default_scene();
        let loaded = scene.load_model()?;
        return Ok((scene, loaded.model, loaded.warnings));
    }
    if input.ends_with(".toml") {
        let scene = Scene::load(input)?;
        let loaded = scene.load_model()?;
        return Ok((scene, loaded.model, loaded.warnings));
    }
    let (model, mut warnings) = load(input, field_file, field, level)?;
    let mut scene = Scene::default_scene();
    let res = scene.camera.resolution;
    scene.camera = Camera::fit(
        &model.bbox(),
        glam::DVec3::new(-1.0, -0.6, -0.8),
        glam::DVec3::Z,
        35.0,
        res,
    );
    // The default step: 1/200 of the model size (the scene default is for the unit-length bar).
    scene.render.step = model.size() / 200.0;
    scene.render.standard_length = scene.render.step;
    if !model.has_field() {
        warnings.push("the model has no field: showing the parameter w of each block".into());
    }
    Ok((scene, model, warnings))
}

/// The level-of-detail options of `render`.
struct RenderOptions {
    method: Option<isovox_core::scene::Method>,
    grid: Option<Resolution>,
    ratio: Option<PathBuf>,
    samples: Option<PathBuf>,
    /// Clipping planes added to the scene's.
    clip: Vec<isovox_core::scene::ClipPlane>,
    /// Shading on (the scene's, or the default).
    shading: bool,
    /// The scalar interpolation, replacing the scene's.
    interpolation: Option<isovox_core::scene::ScalarInterpolation>,
    /// Adaptive supersampling on.
    adaptive_supersampling: bool,
    /// Empty-space skipping off.
    no_empty_space_skipping: bool,
    /// The grid's boundary layer off.
    no_boundary_layer: bool,
    /// Pre-integration on.
    pre_integration: bool,
}

#[allow(clippy::too_many_arguments)]
fn render(
    input: &str,
    lod: RenderOptions,
    step: Option<f64>,
    size: Option<[u32; 2]>,
    output: &std::path::Path,
    exr: Option<&std::path::Path>,
    cpu: bool,
    frames: u32,
    field_file: Option<PathBuf>,
    field: Option<String>,
    level: Option<usize>,
) -> Result<()> {
    use isovox_core::intersect::{IntersectOptions, PatchSet};
    use isovox_core::raycast::{MarchSettings, View, render_cpu};
    use isovox_core::scene::Method;
    use isovox_gpu::raycast::GridMethod;
    let (mut scene, model, warnings) = scene_for(input, field_file, field, level)
        .with_context(|| format!("cannot load {input}"))?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if model.blocks.is_empty() {
        bail!("{input}: the model has no blocks");
    }
    if !lod.clip.is_empty() {
        let given = scene.render.clip_planes.len();
        scene.render.clip_planes.extend(lod.clip.iter().copied());
        if scene.render.clip_planes.len() > isovox_core::scene::MAX_CLIP_PLANES {
            bail!(
                "--clip: {} clipping planes ({given} in the scene, {} given); at most {} are supported",
                scene.render.clip_planes.len(),
                lod.clip.len(),
                isovox_core::scene::MAX_CLIP_PLANES
            );
        }
    }
    if lod.shading && scene.render.shading.is_none() {
        scene.render.shading = Some(Default::default());
    }
    if let Some(i) = lod.interpolation {
        scene.render.interpolation = i;
    }
    scene.render.adaptive_supersampling |= lod.adaptive_supersampling;
    scene.render.empty_space_skipping &= !lod.no_empty_space_skipping;
    scene.render.boundary_layer &= !lod.no_boundary_layer;
    scene.render.pre_integration |= lod.pre_integration;
    if scene.render.pre_integration
        && scene.render.interpolation != isovox_core::scene::ScalarInterpolation::Linear
    {
        bail!(
            "pre-integration needs linear interpolation (a cubic Hermite scalar is not a function of the two end values); drop --pre-integration or use --interpolation linear"
        );
    }
    if let Some(s) = step
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--step {s}: the sampling distance must be a positive number");
    }
    let (step_given, step_name) = match step {
        Some(s) => (s, format!("--step {s:?}")),
        None => (
            scene.render.step,
            format!("{input}: render.step {:?}", scene.render.step),
        ),
    };
    // The GPU marches in f32: below 1e-6 of the model size a step no longer advances the ray
    // (and `step 0.00000` would be reported for an image made with some other step).
    let min_step = MIN_GPU_STEP * model.size();
    if !cpu && step_given < min_step {
        bail!(
            "{step_name}: the sampling distance is below {min_step:.3e} (1e-6 of the model size {:.4}), where the GPU's f32 ray marching cannot advance; use a larger step or --cpu",
            model.size()
        );
    }
    if let Some((lo, hi)) = model.field_range()
        && model.has_field()
        && hi <= lo
    {
        eprintln!(
            "warning: {input}: the field is constant ({lo}); it shows the transfer function's colour at the low end of its range"
        );
    }
    let tf = transfer_function(input, &scene, &model)?;
    let [w, h] = size.unwrap_or(scene.camera.resolution);
    let view = View::with_size(&scene.camera, w, h);
    let size_m = model.size();
    let step = step.unwrap_or(scene.render.step);
    let method = lod.method.unwrap_or(scene.render.method);
    let set = match method {
        Method::Reference => MarchSettings::reference(&scene.render, size_m, 0.5 * step),
        _ => MarchSettings {
            step,
            ..MarchSettings::direct(&scene.render, size_m)
        },
    };
    let grid_method = GridMethod::of(method);
    if cpu && grid_method.is_some() {
        bail!(
            "--cpu renders the direct and reference methods only ({} needs the GPU voxel grid)",
            method.name()
        );
    }
    let iopts = IntersectOptions::reference(size_m);
    let start = std::time::Instant::now();
    let mut grid_note = String::new();
    let mut criterion_note = String::new();
    let (rgba, stats, overflow, unpaired, device) = if cpu {
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
        let img = render_cpu(&model, &tf, &view, &set, &iopts, scene.background, threads);
        let stats: Vec<[u32; 4]> = img
            .stats
            .iter()
            .map(|s| [s.samples, s.spline_samples, s.grid_samples, s.capped as u32])
            .collect();
        let unpaired = img.stats.iter().map(|s| s.unpaired).sum::<u32>();
        (
            img.rgba,
            stats,
            0,
            unpaired,
            format!("CPU f64, {threads} threads"),
        )
    } else {
        let ctx = isovox_gpu::GpuContext::headless()?;
        let patches = PatchSet::new(&model, &Default::default());
        let gm = isovox_gpu::GpuModel::upload_with_faces(&ctx, &model, &patches)?;
        let rc = isovox_gpu::raycast::Raycaster::new(&ctx, &gm)?;
        let (set_gpu, iopts_gpu) = isovox_gpu::raycast::f32_settings(&set, &iopts, size_m);
        // The grid only for a method that samples it, with only the mip levels it can select:
        // none where the criterion's bounds say that no sample of this camera can use it.
        let radius = gm
            .faces
            .as_ref()
            .map_or((0.0, 0.0), |f| f.radius_bounds(&view));
        let planned = grid_method.map(|gmeth| {
            let spec = gmeth.grid_spec(
                &grid_spec(&model, lod.grid, &scene),
                scene.render.boundary_layer,
            );
            let (run, levels) = gmeth.plan(radius, &spec);
            (gmeth, spec, run, levels)
        });
        match &planned {
            Some((_, spec, None, _)) => {
                let r_max = radius.1;
                grid_note = format!(
                    "; no grid built: {} never meets the criterion for this camera (pixel radius <= {r_max:.3e} < V_d {:.3e}), so it is the direct method",
                    method.name(),
                    spec.voxel_diagonal(0)
                );
            }
            Some((gmeth, spec, Some(run), _)) if method.is_hybrid() => {
                criterion_note = format!(
                    "; criterion: pixel radius {:.3e} to {:.3e} against V_d {:.3e}{}",
                    radius.0,
                    radius.1,
                    spec.voxel_diagonal(0),
                    if run != gmeth {
                        format!(", always met: the {run:?} kernel")
                    } else {
                        String::new()
                    }
                );
            }
            _ => {}
        }
        let grid = match planned {
            Some((gmeth, spec, Some(_), levels)) => {
                let vox = isovox_gpu::voxelize::Voxelizer::new(&ctx, &gm)?;
                let opts = isovox_gpu::voxelize::VoxelizeOptions {
                    levels: Some(levels),
                    ..Default::default()
                };
                // On a CPU adapter (lavapipe) the CPU twin is the faster voxelizer.
                let source = isovox_gpu::voxelize::VoxelSource::auto(
                    &ctx,
                    std::sync::Arc::new(model.clone()),
                );
                let bar = progress_bar("voxelizing");
                let g = source.build(&ctx, &gm, &vox, &spec, &opts, &mut |f| {
                    bar.set_position((f * 1000.0) as u64)
                })?;
                bar.finish_and_clear();
                let [nx, ny, nz] = spec.res;
                grid_note = format!(
                    "; grid {nx}x{ny}x{nz}, {} level(s), {:.1} MiB, {}, voxelized in {:.2} s by the {}",
                    g.levels,
                    g.bytes as f64 / (1 << 20) as f64,
                    if spec.boundary_layer {
                        format!("boundary layer of {} voxels", g.stats.boundary_layer)
                    } else {
                        "no boundary layer".to_string()
                    },
                    g.seconds,
                    source.describe()
                );
                Some((g, gmeth))
            }
            _ => None,
        };
        let bar = progress_bar("ray-casting");
        let once = |progress: &mut dyn FnMut(f32)| match &grid {
            Some((g, m)) => rc.render_grid(
                &ctx,
                &gm,
                g,
                *m,
                &view,
                &set_gpu,
                &iopts_gpu,
                &tf,
                scene.background,
                progress,
            ),
            None => rc.render_with_progress(
                &ctx,
                &gm,
                &view,
                &set_gpu,
                &iopts_gpu,
                &tf,
                scene.background,
                progress,
            ),
        };
        let mut frame = once(&mut |f| bar.set_position((f * 1000.0) as u64))?;
        bar.finish_and_clear();
        // The first frame builds the pre-integrated table, later ones reuse it.
        let pre_integrated = frame.pre_integrated;
        if frames > 1 {
            let mut times = Vec::new();
            let mut gpu_times = Vec::new();
            for _ in 0..frames {
                frame = once(&mut |_| {})?;
                times.push(frame.seconds);
                gpu_times.extend(frame.gpu_passes);
            }
            times.sort_by(f64::total_cmp);
            // The median frame's phases (they sum to its time).
            gpu_times.sort_by(|a, b| a.total().total_cmp(&b.total()));
            let gpu = gpu_times
                .get(gpu_times.len() / 2)
                .map_or(String::new(), |p| {
                    format!("GPU {:.4} s (timestamps: {p}), ", p.total())
                });
            eprintln!(
                "frame time: median {gpu}wall {:.4} s over {frames} frames (after a warm-up frame)",
                times[times.len() / 2]
            );
        }
        grid_note.push_str(&criterion_note);
        if let [per_sample, grid, spline] = frame.block_criteria
            && grid + spline > 0
        {
            grid_note.push_str(&format!(
                "; criterion per block: {grid} grid, {spline} spline, {per_sample} per sample"
            ));
        }
        if let Some([transparent, occupied]) = frame.empty_bricks {
            grid_note.push_str(&format!(
                "; empty-space skipping: {transparent} of {occupied} bricks transparent"
            ));
        }
        if let Some((n, seconds)) = pre_integrated {
            grid_note.push_str(&format!(
                "; pre-integrated: {n}x{n} table built in {:.0} ms",
                seconds * 1e3
            ));
        }
        if frame.truncated_pixels > 0 {
            eprintln!(
                "warning: {} pixels were cut short by the driver's loop limit ({}); their colour is wrong",
                frame.truncated_pixels,
                ctx.describe()
            );
        }
        (
            frame.rgba.clone(),
            frame.stats.clone(),
            frame.overflow_pixels as usize,
            frame.unpaired,
            ctx.describe(),
        )
    };
    let seconds = start.elapsed().as_secs_f64();
    let image = isovox_eval::RgbaImage {
        width: w,
        height: h,
        data: rgba,
    };
    let non_finite = image.non_finite_count();
    image.write_png(output)?;
    if let Some(e) = exr {
        image.write_exr(e)?;
    }
    let max_s = stats.iter().map(|s| s[0]).max().unwrap_or(0);
    let mean_s = stats.iter().map(|s| s[0] as f64).sum::<f64>() / stats.len().max(1) as f64;
    let spline: u64 = stats.iter().map(|s| s[1] as u64).sum();
    let gridn: u64 = stats.iter().map(|s| s[2] as u64).sum();
    let capped = stats.iter().filter(|s| s[3] & 1 != 0).count();
    if let Some(p) = &lod.ratio {
        hybrid_ratio_image(w, h, &stats).write_png(p)?;
    }
    if let Some(p) = &lod.samples {
        let img = isovox_eval::RgbaImage::from_fn(w, h, |x, y| {
            let t = stats[(x + w * y) as usize][0] as f32 / max_s.max(1) as f32;
            let l = isovox_eval::srgb_to_linear(t as f64) as f32;
            [l, l, l, 1.0]
        });
        img.write_png(p)?;
    }
    println!(
        "{}: {w}x{h}, {} (step {:.5}), {seconds:.2} s on {device}; samples per ray max {max_s}, mean {mean_s:.1}; spline {spline}, grid {gridn} samples ({:.1}% grid); {non_finite} non-finite pixels; {overflow} overflowed pixels; {unpaired} unpaired hits; {capped} capped rays{grid_note}",
        output.display(),
        method.name(),
        set.step,
        100.0 * gridn as f64 / (spline + gridn).max(1) as f64,
    );
    Ok(())
}

fn progress_bar(what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{percent:>3}}% {{elapsed}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

fn diff(d: &DiffArgs) -> Result<()> {
    let a = isovox_eval::read_png(&d.a)?;
    let b = isovox_eval::read_png(&d.b)?;
    let de = isovox_eval::delta_e_image(&a, &b)?;
    if let Some(o) = &d.output {
        isovox_eval::write_png8(&de.color_map(), o)?;
    }
    let pass = de.passes(isovox_eval::MEAN_GATE, isovox_eval::MAX_GATE);
    let worst = de
        .argmax()
        .map_or(String::new(), |(x, y)| format!(" at pixel ({x}, {y})"));
    println!(
        "dE (CIEDE2000, {} pixels): max {:.4}{worst}, mean {:.4}, variance {:.4}; {} pixels above {}; gates mean < {} and max < {}: {}",
        de.count,
        de.max,
        de.mean,
        de.variance,
        de.count_above(isovox_eval::MAX_GATE),
        isovox_eval::MAX_GATE,
        isovox_eval::MEAN_GATE,
        isovox_eval::MAX_GATE,
        if pass { "pass" } else { "fail" }
    );
    Ok(())
}

fn methods(
    input: &str,
    grid: Option<Resolution>,
    size: Option<[u32; 2]>,
    out: &std::path::Path,
    no_boundary_layer: bool,
) -> Result<()> {
    use isovox_core::intersect::{IntersectOptions, PatchSet};
    use isovox_core::raycast::{MarchSettings, View, render_cpu};
    use isovox_core::scene::Method;
    use isovox_gpu::raycast::{GridMethod, f32_settings};
    let (mut scene, model, warnings) =
        scene_for(input, None, None, None).with_context(|| format!("cannot load {input}"))?;
    scene.render.boundary_layer &= !no_boundary_layer;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let tf = transfer_function(input, &scene, &model)?;
    let [w, h] = size.unwrap_or(scene.camera.resolution);
    let view = View::with_size(&scene.camera, w, h);
    let size_m = model.size();
    let iopts = IntersectOptions::reference(size_m);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let t = std::time::Instant::now();
    let rset = MarchSettings::reference(&scene.render, size_m, 0.5 * scene.render.step);
    let reference = isovox_eval::RgbaImage {
        width: w,
        height: h,
        data: render_cpu(&model, &tf, &view, &rset, &iopts, scene.background, threads).rgba,
    };
    reference.write_png(out.join("reference.png"))?;
    println!(
        "reference (CPU f64, step {:.5}, 40 supersampling steps): {:.2} s",
        rset.step,
        t.elapsed().as_secs_f64()
    );
    let ctx = isovox_gpu::GpuContext::headless()?;
    let patches = PatchSet::new(&model, &Default::default());
    let gm = isovox_gpu::GpuModel::upload_with_faces(&ctx, &model, &patches)?;
    let rc = isovox_gpu::raycast::Raycaster::new(&ctx, &gm)?;
    let vox = isovox_gpu::voxelize::Voxelizer::new(&ctx, &gm)?;
    let spec = grid_spec(&model, grid, &scene);
    let mut cache = isovox_gpu::voxelize::GridCache::with_source(
        isovox_gpu::voxelize::VoxelSource::auto(&ctx, std::sync::Arc::new(model.clone())),
    );
    let set = MarchSettings::direct(&scene.render, size_m);
    let (set_gpu, io_gpu) = f32_settings(&set, &iopts, size_m);
    println!(
        "{} on {w}x{h}, step {:.5}, adapter {}",
        input,
        set.step,
        ctx.describe()
    );
    println!(
        "| method | frame s | max #S | mean #S | grid share | mean dE | max dE | var dE | gates |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for method in Method::ALL
        .iter()
        .copied()
        .filter(|m| *m != Method::Reference)
    {
        let frame = match GridMethod::of(method) {
            None => {
                rc.render(&ctx, &gm, &view, &set_gpu, &io_gpu, &tf, scene.background)?;
                rc.render(&ctx, &gm, &view, &set_gpu, &io_gpu, &tf, scene.background)?
            }
            Some(gmeth) => {
                // All levels at once: the hierarchy needs them, and one grid of each kind (with
                // the boundary layer and without) serves every method.
                let g = cache.get(
                    &ctx,
                    &gm,
                    &vox,
                    &gmeth.grid_spec(&spec, scene.render.boundary_layer),
                    spec.full_mip_count(),
                    &mut |_| {},
                )?;
                rc.render_grid(
                    &ctx,
                    &gm,
                    g,
                    gmeth,
                    &view,
                    &set_gpu,
                    &io_gpu,
                    &tf,
                    scene.background,
                    &mut |_| {},
                )?;
                rc.render_grid(
                    &ctx,
                    &gm,
                    g,
                    gmeth,
                    &view,
                    &set_gpu,
                    &io_gpu,
                    &tf,
                    scene.background,
                    &mut |_| {},
                )?
            }
        };
        let img = isovox_eval::RgbaImage {
            width: w,
            height: h,
            data: frame.rgba.clone(),
        };
        img.write_png(out.join(format!("{}.png", method.name())))?;
        hybrid_ratio_image(w, h, &frame.stats)
            .write_png(out.join(format!("{}_ratio.png", method.name())))?;
        let de = isovox_eval::delta_e_image(&img.to_srgb8(), &reference.to_srgb8())?;
        isovox_eval::write_png8(
            &de.color_map(),
            out.join(format!("{}_dE.png", method.name())),
        )?;
        let spline: u64 = frame.stats.iter().map(|s| s[1] as u64).sum();
        let gridn: u64 = frame.stats.iter().map(|s| s[2] as u64).sum();
        println!(
            "| {} | {:.3} | {} | {:.1} | {:.1}% | {:.3} | {:.2} | {:.3} | {} |",
            method.name(),
            frame.seconds,
            frame.max_samples(),
            frame.mean_samples(),
            100.0 * gridn as f64 / (spline + gridn).max(1) as f64,
            de.mean,
            de.max,
            de.variance,
            if de.passes(isovox_eval::MEAN_GATE, isovox_eval::MAX_GATE) {
                "pass"
            } else {
                "-"
            }
        );
    }
    let [nx, ny, nz] = spec.res;
    println!(
        "grid {nx}x{ny}x{nz} (V_d {:.5}), voxelized {} time(s); images in {}",
        spec.voxel_diagonal(0),
        cache.builds,
        out.display()
    );
    Ok(())
}

/// The scene's transfer function over the model's field range (over [0, 1] for the parameter w
/// a model without field shows).
fn transfer_function(
    input: &str,
    scene: &isovox_core::scene::Scene,
    model: &Model,
) -> Result<isovox_core::scene::TransferFunction> {
    let range = if model.has_field() {
        model.field_range().unwrap_or((0.0, 1.0))
    } else {
        (0.0, 1.0)
    };
    scene
        .transfer_function(Some(range))
        .map_err(|e| anyhow::anyhow!("{input}: transfer_function: {e}"))
}

/// The voxel grid a render uses: `--grid` (N per axis or NXxNYxNZ), else the scene's.
fn grid_spec(
    model: &Model,
    grid: Option<Resolution>,
    scene: &isovox_core::scene::Scene,
) -> isovox_core::voxel::GridSpec {
    use isovox_core::voxel::GridSpec;
    match grid {
        Some(Resolution::Cubic(n)) => GridSpec::for_model(model, [n; 3]),
        Some(Resolution::PerAxis(r)) => GridSpec::for_model(model, r),
        None => GridSpec::for_model(model, scene.render.voxel_resolution.dims()),
    }
}

/// Thesis fig. 5.6/5.9b: the share of grid samples per pixel as grey (white = all grid); pixels
/// without samples black. `stats` as in `Frame::stats`, row-major `w` x `h`.
fn hybrid_ratio_image(w: u32, h: u32, stats: &[[u32; 4]]) -> isovox_eval::RgbaImage {
    isovox_eval::RgbaImage::from_fn(w, h, |x, y| {
        let s = stats[(x + w * y) as usize];
        let t = if s[1] + s[2] == 0 {
            0.0
        } else {
            s[2] as f64 / (s[1] + s[2]) as f64
        };
        let l = isovox_eval::srgb_to_linear(t) as f32;
        [l, l, l, 1.0]
    })
}
