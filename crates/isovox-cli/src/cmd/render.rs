//! `isovox render`: one image of a scene (or of a model file, with a fitted camera and the
//! default transfer function), on the GPU or with the CPU f64 reference.

use crate::args::{
    EffectArgs, FieldArgs, ImageArgs, SurfaceArgs, append, parse_clip, parse_method,
};
use crate::input::{self, DEFAULT_SCENE};
use crate::output::{self, grid_percent, hybrid_ratio_image, samples_image};
use anyhow::{Context, Result, bail};
use isovox_core::Model;
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::{MarchSettings, View, render_cpu};
use isovox_core::scene::{ClipPlane, MAX_CLIP_PLANES, Method, Scene};
use isovox_gpu::raycast::Frame;
use isovox_gpu::voxelize::VoxelSource;
use isovox_gpu::{GpuContext, GridRequest, RenderParams, Rendered, Renderer, Stage};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// A scene (`.toml`), a model file (`.g2`, `.xml`, `.hdf5` with --field) or `builtin:NAME`;
    /// without it, the embedded default scene (the twisted bar).
    pub input: Option<String>,
    /// direct, reference, voxelized, thin_boundary_accurate, thick_boundary_accurate,
    /// hybrid_direct_thin, hybrid_direct_thick, hybrid_direct_voxelized, lod_hierarchy
    /// (default: the scene's).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    #[command(flatten)]
    pub image: ImageArgs,
    /// Write the hybrid ratio image (grey: black = all spline samples, white = all grid).
    #[arg(long)]
    pub ratio: Option<PathBuf>,
    /// Write the samples-per-pixel image (grey, white = the image's max(#S)).
    #[arg(long)]
    pub samples: Option<PathBuf>,
    /// A clipping plane `OX,OY,OZ,NX,NY,NZ`: through the origin O, removing the side the
    /// normal N points to; added to the scene's, repeatable (at most 6 in all).
    #[arg(long = "clip", value_parser = parse_clip, allow_hyphen_values = true)]
    pub clip: Vec<ClipPlane>,
    #[command(flatten)]
    pub surfaces: SurfaceArgs,
    /// Local illumination from the field's gradient (headlight; the scene's
    /// `[render.shading]` if it has one, else ambient 0.3, diffuse 0.7, specular 0.3,
    /// shininess 24).
    #[arg(long)]
    pub shading: bool,
    #[command(flatten)]
    pub effects: EffectArgs,
    /// Sampling distance ds in model units (default: the scene's).
    #[arg(long, allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// Output PNG (sRGB 8-bit).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write linear float RGBA as OpenEXR.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Burn a colour legend into the PNG (the EXR stays data): a vertical bar at the image's
    /// right edge, the transfer function's colours from its low end (bottom) to its high end
    /// (top), with the field's name, nice ticks and, in a thin strip on its left, the opacity
    /// (the scene's `render.legend = true`).
    #[arg(long)]
    pub legend: bool,
    /// Render on the CPU with the f64 reference implementation instead of the GPU.
    #[arg(long)]
    pub cpu: bool,
    /// Pass 1 on every face of every block, segments per block, as if the blocks shared no
    /// interfaces (the direct method; the grid methods always do): for comparisons.
    #[arg(long)]
    pub all_faces: bool,
    /// GPU: render this many frames after a warm-up frame and report the median frame time.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    #[command(flatten)]
    pub field: FieldArgs,
}

/// The smallest GPU sampling distance, relative to the model size (f32 ray marching).
const MIN_GPU_STEP: f64 = 1e-6;

/// What a frame is drawn from: the model and the frame's parameters (the scene as the flags
/// leave it, at the output size).
struct Job {
    model: Arc<Model>,
    params: RenderParams,
    /// Burn the colour legend into the PNG.
    legend: bool,
}

/// A rendered image with its per-pixel statistics and what the report says about it.
struct RenderOutput {
    rgba: Vec<[f32; 4]>,
    /// Per pixel: samples, spline samples, grid samples, capped (bit 0).
    stats: Vec<[u32; 4]>,
    overflow: usize,
    unpaired: u32,
    /// Pixels with an unpaired hit or a full hit list that the facade rendered again on the CPU.
    repaired: u32,
    device: String,
    /// The report's tail: the grid, the criterion, skipping, pre-integration.
    notes: String,
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let job = prepare(args)?;
    let start = std::time::Instant::now();
    let rendered = if args.cpu {
        render_on_cpu(&job)
    } else {
        render_on_gpu(args, &job)?
    };
    let seconds = start.elapsed().as_secs_f64();
    write_and_report(args, &job, &rendered, seconds)
}

/// Loads the input, applies the flags to its scene and checks them.
fn prepare(args: &RenderArgs) -> Result<Job> {
    let input = args.input.as_deref().unwrap_or(DEFAULT_SCENE);
    let (mut scene, model, warnings) =
        input::scene_for(input, &args.field).with_context(|| format!("cannot load {input}"))?;
    input::warn(&warnings);
    if model.blocks.is_empty() {
        bail!("{input}: the model has no blocks");
    }
    apply_flags(args, &mut scene)?;
    check_step(args, input, &scene, &model)?;
    if let Some((lo, hi)) = model.field_range()
        && model.has_field()
        && hi <= lo
    {
        eprintln!(
            "warning: {input}: the field is constant ({lo}); it shows the transfer function's colour at the low end of its range"
        );
    }
    let tf = input::transfer_function(input, &scene, &model)?;
    let [w, h] = args.image.size.unwrap_or(scene.camera.resolution);
    let view = View::with_size(&scene.camera, w, h);
    let size_m = model.size();
    let step = args.step.unwrap_or(scene.render.step);
    let method = args.method.unwrap_or(scene.render.method);
    let set = match method {
        Method::Reference => MarchSettings::reference(&scene.render, size_m, 0.5 * step),
        _ => MarchSettings {
            step,
            ..MarchSettings::direct(&scene.render, size_m)
        },
    };
    if args.cpu && method.samples_grid() {
        bail!(
            "--cpu renders the direct and reference methods only ({} needs the GPU voxel grid)",
            method.name()
        );
    }
    let grid = GridRequest {
        resolution: input::grid_resolution(args.image.grid, &scene),
        boundary_layer: scene.render.boundary_layer,
        lod_levels: None,
    };
    Ok(Job {
        model: Arc::new(model),
        legend: scene.render.legend,
        params: RenderParams {
            view,
            method,
            march: set,
            intersect: IntersectOptions {
                boundary_only: !args.all_faces,
                ..IntersectOptions::reference(size_m)
            },
            transfer_function: tf,
            background: scene.background,
            grid,
        },
    })
}

/// The scene's render settings with the clipping, isosurface, slice, shading, effect and
/// legend flags applied.
fn apply_flags(args: &RenderArgs, scene: &mut Scene) -> Result<()> {
    let r = &mut scene.render;
    append(
        "--clip",
        "clipping planes",
        &mut r.clip_planes,
        &args.clip,
        MAX_CLIP_PLANES,
    )?;
    args.surfaces.apply(r)?;
    r.legend |= args.legend;
    if args.shading && scene.render.shading.is_none() {
        scene.render.shading = Some(Default::default());
    }
    if let Err(e) = args.effects.apply(&mut scene.render) {
        bail!("{e}; drop --pre-integration or use --interpolation linear");
    }
    Ok(())
}

/// Fails on a step that is not positive, or too small for the GPU's f32 ray marching.
fn check_step(args: &RenderArgs, input: &str, scene: &Scene, model: &Model) -> Result<()> {
    if let Some(s) = args.step
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--step {s}: the sampling distance must be a positive number");
    }
    let (step_given, step_name) = match args.step {
        Some(s) => (s, format!("--step {s:?}")),
        None => (
            scene.render.step,
            format!("{input}: render.step {:?}", scene.render.step),
        ),
    };
    // The GPU marches in f32: below 1e-6 of the model size a step no longer advances the ray
    // (and `step 0.00000` would be reported for an image made with some other step).
    let min_step = MIN_GPU_STEP * model.size();
    if !args.cpu && step_given < min_step {
        bail!(
            "{step_name}: the sampling distance is below {min_step:.3e} (1e-6 of the model size {:.4}), where the GPU's f32 ray marching cannot advance; use a larger step or --cpu",
            model.size()
        );
    }
    Ok(())
}

/// The CPU f64 reference implementation on every core.
fn render_on_cpu(job: &Job) -> RenderOutput {
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let p = &job.params;
    let img = render_cpu(
        &job.model,
        &p.transfer_function,
        &p.view,
        &p.march,
        &p.intersect,
        p.background,
        threads,
    );
    let stats: Vec<[u32; 4]> = img
        .stats
        .iter()
        .map(|s| [s.samples, s.spline_samples, s.grid_samples, s.capped as u32])
        .collect();
    let unpaired = img.stats.iter().map(|s| s.unpaired).sum::<u32>();
    RenderOutput {
        rgba: img.rgba,
        stats,
        overflow: 0,
        unpaired,
        repaired: 0,
        device: format!("CPU f64, {threads} threads"),
        notes: String::new(),
    }
}

/// The GPU ray-caster through the render facade, which builds the voxel grid a grid method
/// samples (only where the criterion can hold for this camera).
fn render_on_gpu(args: &RenderArgs, job: &Job) -> Result<RenderOutput> {
    let ctx = GpuContext::headless()?;
    let mut renderer = Renderer::new(&ctx, job.model.clone())?;
    let mut bars = StageBars::default();
    let first = renderer.render_with_progress(&job.params, &mut |stage, f| bars.set(stage, f))?;
    bars.finish();
    let mut notes = grid_note(&job.params, &first, renderer.voxel_source());
    // The first frame builds the pre-integrated table, later ones reuse it.
    let pre_integrated = first.frame.pre_integrated;
    let last = if args.frames > 1 {
        time_frames(args.frames, || renderer.render(&job.params))?
    } else {
        first
    };
    notes.push_str(&criterion_note(&job.params, &last));
    notes.push_str(&surfaces_note(&job.params, &last));
    let frame = &last.frame;
    notes.push_str(&frame_notes(frame, pre_integrated));
    if frame.truncated_pixels > 0 {
        eprintln!(
            "warning: {} pixels were cut short by the driver's loop limit ({}); their colour is wrong",
            frame.truncated_pixels,
            ctx.describe()
        );
    }
    Ok(RenderOutput {
        rgba: frame.rgba.clone(),
        stats: frame.stats.clone(),
        overflow: frame.overflow_pixels as usize,
        unpaired: frame.unpaired,
        repaired: frame.repaired_pixels,
        device: ctx.describe(),
        notes,
    })
}

/// The progress bars of a frame: voxelizing (where a grid is built), then ray-casting.
#[derive(Default)]
pub(crate) struct StageBars {
    bar: Option<(Stage, indicatif::ProgressBar)>,
}

impl StageBars {
    pub(crate) fn set(&mut self, stage: Stage, fraction: f32) {
        if self.bar.as_ref().is_none_or(|(s, _)| *s != stage) {
            self.finish();
            let what = match stage {
                Stage::Voxelizing => "voxelizing",
                Stage::RayCasting => "ray-casting",
            };
            self.bar = Some((stage, output::progress_bar(what)));
        }
        if let Some((_, bar)) = &self.bar {
            bar.set_position((fraction * 1000.0) as u64);
        }
    }

    pub(crate) fn finish(&mut self) {
        if let Some((_, bar)) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// For a grid method: the grid the frame sampled, or why none was built (the criterion never
/// holds for this camera, so the method is the direct one).
fn grid_note(params: &RenderParams, rendered: &Rendered, source: &VoxelSource) -> String {
    match (&rendered.grid, &rendered.criterion) {
        (Some(g), _) => {
            let [nx, ny, nz] = g.res;
            format!(
                "; grid {nx}x{ny}x{nz}, {} level(s), {:.1} MiB, {}, voxelized in {:.2} s by the {}",
                g.levels,
                g.bytes as f64 / (1 << 20) as f64,
                if g.boundary_layer {
                    format!("boundary layer of {} voxels", g.stats.boundary_layer)
                } else {
                    "no boundary layer".to_string()
                },
                g.seconds,
                source.describe()
            )
        }
        (None, Some(c)) => format!(
            "; no grid built: {} never meets the criterion for this camera (pixel radius <= {:.3e} < V_d {:.3e}), so it is the direct method",
            params.method.name(),
            c.radius.1,
            c.voxel_diagonal
        ),
        (None, None) => String::new(),
    }
}

/// For a hybrid whose grid is built: the criterion's pixel radius range against the voxel
/// diagonal, and the kernel that runs where the criterion always holds.
fn criterion_note(params: &RenderParams, rendered: &Rendered) -> String {
    match (&rendered.grid, &rendered.criterion) {
        (Some(_), Some(c)) if params.method.is_hybrid() => format!(
            "; criterion: pixel radius {:.3e} to {:.3e} against V_d {:.3e}{}",
            c.radius.0,
            c.radius.1,
            c.voxel_diagonal,
            if rendered.method != params.method {
                format!(", always met: the {:?} kernel", rendered.method)
            } else {
                String::new()
            }
        ),
        _ => String::new(),
    }
}

/// Where a frame with isosurfaces or slices sampled a grid: which field they show there.
fn surfaces_note(params: &RenderParams, rendered: &Rendered) -> String {
    if params.march.surfaces.is_empty() || rendered.grid.is_none() {
        return String::new();
    }
    match rendered.method {
        Method::Voxelized => {
            "; isosurfaces and slices of the grid's trilinear field, not the spline's".to_string()
        }
        m => format!(
            "; isosurfaces and slices on the spline where {} samples it, of the grid's trilinear \
             field where it samples the grid",
            m.name()
        ),
    }
}

/// Renders `frames` frames with `once` and prints the median frame time (GPU timestamps and
/// their phases where the adapter has them, and wall time); returns the last frame.
fn time_frames(
    frames: u32,
    mut once: impl FnMut() -> Result<Rendered, isovox_gpu::GpuError>,
) -> Result<Rendered> {
    let mut times = Vec::new();
    let mut gpu_times = Vec::new();
    let mut frame = None;
    for _ in 0..frames {
        let f = once()?;
        times.push(f.frame.seconds);
        gpu_times.extend(f.frame.gpu_passes);
        frame = Some(f);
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
    frame.context("no frame rendered")
}

/// The report's notes on one GPU frame: the per-block criterion, empty-space skipping and the
/// pre-integrated table (built by the first frame).
fn frame_notes(frame: &Frame, pre_integrated: Option<(u32, f64)>) -> String {
    let mut notes = String::new();
    if let [per_sample, grid, spline] = frame.block_criteria
        && grid + spline > 0
    {
        notes.push_str(&format!(
            "; criterion per block: {grid} grid, {spline} spline, {per_sample} per sample"
        ));
    }
    if let Some([transparent, occupied]) = frame.empty_bricks {
        notes.push_str(&format!(
            "; empty-space skipping: {transparent} of {occupied} bricks transparent"
        ));
    }
    if let Some((n, seconds)) = pre_integrated {
        notes.push_str(&format!(
            "; pre-integrated: {n}x{n} table built in {:.0} ms",
            seconds * 1e3
        ));
    }
    if frame.one_pass {
        notes.push_str("; marched in one pass");
    }
    notes
}

/// The method's name in the report; `auto` with what it runs.
fn method_label(method: Method) -> String {
    match method {
        Method::Auto => format!("auto ({}, pre-integrated)", Method::AUTO),
        m => m.name().to_string(),
    }
}

/// Writes the image (PNG, optionally EXR), the ratio and samples images, and prints the
/// one-line report.
fn write_and_report(args: &RenderArgs, job: &Job, r: &RenderOutput, seconds: f64) -> Result<()> {
    let (w, h) = (job.params.view.width, job.params.view.height);
    let image = isovox_eval::RgbaImage {
        width: w,
        height: h,
        data: r.rgba.clone(),
    };
    let non_finite = image.non_finite_count();
    if job.legend {
        let p = &job.params;
        output::write_png_with_legend(
            &image,
            &job.model,
            &p.transfer_function,
            p.background,
            &args.output,
        )?;
    } else {
        image.write_png(&args.output)?;
    }
    if let Some(e) = &args.exr {
        image.write_exr(e)?;
    }
    let stats = &r.stats;
    let max_s = stats.iter().map(|s| s[0]).max().unwrap_or(0);
    let mean_s = stats.iter().map(|s| s[0] as f64).sum::<f64>() / stats.len().max(1) as f64;
    let (spline, gridn) = output::sample_counts(stats);
    let capped = stats.iter().filter(|s| s[3] & 1 != 0).count();
    if let Some(p) = &args.ratio {
        hybrid_ratio_image(w, h, stats).write_png(p)?;
    }
    if let Some(p) = &args.samples {
        samples_image(w, h, stats, max_s).write_png(p)?;
    }
    println!(
        "{}: {w}x{h}, {} (step {:.5}), {seconds:.2} s on {}; samples per ray max {max_s}, mean {mean_s:.1}; spline {spline}, grid {gridn} samples ({:.1}% grid); {non_finite} non-finite pixels; {} overflowed pixels; {} unpaired hits{}; {capped} capped rays{}",
        args.output.display(),
        method_label(job.params.method),
        job.params.march.step,
        r.device,
        grid_percent(stats),
        r.overflow,
        r.unpaired,
        if r.repaired > 0 {
            format!(
                "; {} pixels with an unpaired hit or a full hit list rendered again by the CPU f64 twin",
                r.repaired
            )
        } else {
            String::new()
        },
        r.notes,
    );
    Ok(())
}
