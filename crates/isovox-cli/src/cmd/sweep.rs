//! `isovox sweep`: what accuracy costs in time (thesis chapter 5, tables 5.1-5.4, figure 5.8).
//!
//! Per case: a reference render (the CPU f64 reference at half the smallest sampling distance
//! with 40 supersampling steps, cached by a hash of everything it depends on), then for every
//! method rows of halving sampling distance with max/mean #S, dE against the reference and the
//! median frame time (GPU timestamps where the adapter has them, and wall time). One voxel grid
//! per model serves every grid method and every case on that model.
//!
//! `--isosurface` and `--slice` add surfaces to every case (the reference draws them too) and
//! every method draws them: the direct method on the spline, the grid methods on the source
//! they sample (the grid's trilinear field where they sample the grid, the spline where they
//! sample it); the tables, CSV and plots name the surfaces.

use crate::args::{EffectArgs, ImageArgs, Resolution, SurfaceArgs, parse_method};
use crate::input;
use crate::output::{hybrid_ratio_image, progress_bar, sample_counts};
use anyhow::{Context, Result, bail};
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::{MarchSettings, REFERENCE_SUPERSAMPLING, View, render_cpu};
use isovox_core::scene::{
    Method, ModelSource, RenderSettings, Scene, TfDomain, TransferFunction, TransferFunctionSpec,
};
use isovox_eval::image::RgbaImage as Srgb8Image;
use isovox_eval::sweep::{CaseSweep, SweepRow, fmt_step};
use isovox_eval::{RgbaImage, delta_e_image};
use isovox_gpu::voxelize::VoxelSource;
use isovox_gpu::{GpuContext, GridInfo, GridRequest, RenderParams, Renderer, RendererOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Which voxelizer builds the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum VoxelizerChoice {
    /// The CPU twin on a CPU adapter (lavapipe), the compute shader on a GPU.
    Auto,
    /// Always the compute shader.
    Gpu,
    /// Always the CPU twin (uploaded).
    Cpu,
}

/// What to sweep.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Cases: `a b c d` (or their file stems, e.g. `case_a_switchover`) or scene files; default
    /// all four.
    pub cases: Vec<String>,
    /// Output directory: CASE.md, CASE.csv, the plots, CASE/ with the images, summary.md.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Image size (default: each scene's) and voxel grid (default: the scene's) of every case.
    #[command(flatten)]
    pub image: ImageArgs,
    /// Frames timed per row, after one warm-up frame (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub frames: u32,
    /// Rows of halving sampling distance, from 16x the scene's step (thesis: 8 rows,
    /// 0.128 ... 0.001 around the scene step 0.008).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub rows: u32,
    /// Methods, comma-separated (default: all but the reference).
    #[arg(long, value_delimiter = ',', value_parser = parse_method)]
    pub methods: Option<Vec<Method>>,
    /// Which voxelizer builds the grids.
    #[arg(long, value_enum, default_value_t = VoxelizerChoice::Auto)]
    pub voxelizer: VoxelizerChoice,
    /// The effects for every case, replacing the scenes' (the reference keeps its linear scalar
    /// and 40 sub-steps at its fine step, and takes every sample).
    #[command(flatten)]
    pub effects: EffectArgs,
    /// Isosurfaces and slices added to every case's scene (and its reference). Every method
    /// draws them; the grid methods on the grid's trilinear field where they sample the grid.
    #[command(flatten)]
    pub surfaces: SurfaceArgs,
    /// Every case's transfer function fully transparent (as the benches'
    /// `*_isosurface_alone`): the frames draw the surfaces alone, which times an isosurface
    /// without the volume. Needs a surface in every case.
    #[arg(long)]
    pub transparent_volume: bool,
    /// A smoke run for CI: 64x48, 2 rows (2x and 1x the scene's step), 1 frame, a 48-voxel grid
    /// (size, rows and grid unless given).
    #[arg(long)]
    pub quick: bool,
}

/// FNV-1a, 64 bit: a hash that stays the same across Rust versions (cache file names).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100000001b3)
    })
}

/// A case to run: its name for files, one line on it, the scene and the methods of its rows.
struct Case {
    stem: String,
    title: String,
    scene: Scene,
    methods: Vec<Method>,
}

fn resolve_case(name: &str) -> Result<Case> {
    if let Some((stem, title, scene)) = isovox_core::scene::case(name) {
        return Ok(Case {
            stem: stem.to_string(),
            title: title.to_string(),
            scene,
            methods: Vec::new(),
        });
    }
    if name.ends_with(".toml") {
        let scene = Scene::load(name)?;
        let stem = Path::new(name)
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
        return Ok(Case {
            stem,
            title: format!("the scene {name}"),
            scene,
            methods: Vec::new(),
        });
    }
    bail!("unknown case '{name}': use a, b, c, d, a case's file stem, or a scene file (.toml)")
}

/// What one model's renders share across cases: the render facade (the device model,
/// pipelines and grids).
struct ModelState {
    source: ModelSource,
    model: Arc<isovox_core::Model>,
    renderer: Renderer,
}

/// One case's rows: the image size, frames per row, the grid and the sampling distances.
struct RowPlan {
    size: [u32; 2],
    frames: u32,
    grid: Option<Resolution>,
    steps: Vec<f64>,
    smallest: f64,
}

/// The cases with the flags applied (effects, surfaces, a transparent volume) and their
/// methods planned: every check of the arguments, before any GPU work.
fn prepare_cases(args: &SweepArgs) -> Result<Vec<Case>> {
    let names: Vec<String> = if args.cases.is_empty() {
        isovox_core::scene::CASES
            .iter()
            .map(|c| c.0.to_string())
            .collect()
    } else {
        args.cases.clone()
    };
    let mut cases: Vec<Case> = names
        .iter()
        .map(|n| resolve_case(n))
        .collect::<Result<_>>()?;
    for c in &mut cases {
        if let Err(e) = args.effects.apply(&mut c.scene.render) {
            bail!("{}: {e}", c.stem);
        }
        args.surfaces
            .apply(&mut c.scene.render)
            .with_context(|| format!("case {}", c.stem))?;
        if args.transparent_volume {
            if !has_surfaces(&c.scene.render) {
                bail!(
                    "--transparent-volume: case {} draws no isosurface or slice, so its frames would be the background alone (add --isosurface or --slice)",
                    c.stem
                );
            }
            c.scene.transfer_function = transparent();
        }
    }
    let methods = plan_methods(args)?;
    for c in &mut cases {
        c.methods = methods.clone();
    }
    Ok(cases)
}

/// Whether the frames of these settings draw isosurfaces or slices.
fn has_surfaces(r: &RenderSettings) -> bool {
    !r.isosurfaces.is_empty() || !r.slices.is_empty()
}

/// The benches' transparent transfer function (`*_isosurface_alone`): grey, zero opacity.
fn transparent() -> TransferFunctionSpec {
    TransferFunctionSpec::Points {
        points: vec![[0.0, 0.5, 0.5, 0.5, 0.0], [1.0, 0.5, 0.5, 0.5, 0.0]],
        domain: TfDomain::Normalized,
        range: None,
    }
}

/// The methods of every case's rows: `--methods` or all but the reference; fails where
/// `--methods` names the reference.
fn plan_methods(args: &SweepArgs) -> Result<Vec<Method>> {
    let methods: Vec<Method> = args.methods.clone().unwrap_or_else(|| {
        Method::ALL
            .into_iter()
            .filter(|m| *m != Method::Reference)
            .collect()
    });
    if methods.contains(&Method::Reference) {
        bail!("--methods: the reference is what every row is compared against, not a row");
    }
    Ok(methods)
}

/// The settings' isosurfaces and slices in words (`None` without either), and whether the
/// volume is transparent around them.
fn describe_surfaces(r: &RenderSettings, tf: &TransferFunction) -> Option<String> {
    let triple = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    let mut parts: Vec<String> = r
        .isosurfaces
        .iter()
        .map(|i| match i.color {
            Some([cr, cg, cb]) => format!(
                "isosurface {} (RGB {cr} {cg} {cb}, opacity {})",
                i.value, i.opacity
            ),
            None if i.opacity == 1.0 => format!("isosurface {} (opaque)", i.value),
            None => format!("isosurface {} (opacity {})", i.value, i.opacity),
        })
        .collect();
    parts.extend(r.slices.iter().map(|s| {
        format!(
            "slice through ({}) normal ({})",
            triple(s.origin),
            triple(s.normal)
        )
    }));
    if parts.is_empty() {
        return None;
    }
    if tf.is_transparent() {
        parts.push("the volume transparent".into());
    }
    Some(parts.join("; "))
}

pub fn run(args: &SweepArgs) -> Result<()> {
    let cases = prepare_cases(args)?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let ctx = GpuContext::headless()?;
    let adapter = ctx.describe();
    println!("adapter: {adapter}");
    let mut state: Option<ModelState> = None;
    let mut results = Vec::new();
    for case in &cases {
        let r = sweep_case(args, &ctx, &adapter, case, &mut state)
            .with_context(|| format!("case {}", case.stem))?;
        std::fs::write(out.join(format!("{}.md", case.stem)), r.markdown())?;
        std::fs::write(out.join(format!("{}.csv", case.stem)), r.csv())?;
        isovox_eval::plot::plot_de_vs_step(&r, out.join(format!("{}_de_vs_step.png", case.stem)))?;
        isovox_eval::plot::plot_de_vs_time(&r, out.join(format!("{}_de_vs_time.png", case.stem)))?;
        println!("{}", r.markdown());
        results.push(r);
    }
    use isovox_eval::sweep::{Gate, summary_markdown, surfaces_markdown};
    let summary = format!(
        "{}### Strict gates\n\n{}\n### Gates with outlier pixels\n\n{}",
        match surfaces_markdown(&results) {
            head if head.is_empty() => head,
            head => format!("{head}\n"),
        },
        summary_markdown(&results, Gate::Strict),
        summary_markdown(&results, Gate::WithOutliers)
    );
    std::fs::write(out.join("summary.md"), &summary)?;
    println!("## Summary\n\n{summary}");
    println!("written: {}", out.display());
    Ok(())
}

fn sweep_case(
    args: &SweepArgs,
    ctx: &GpuContext,
    adapter: &str,
    case: &Case,
    state: &mut Option<ModelState>,
) -> Result<CaseSweep> {
    let scene = &case.scene;
    let methods = &case.methods;
    let st = model_state(args, ctx, scene, state)?;
    let model = st.model.clone();
    let tf = input::transfer_function(&case.stem, scene, &model)?;
    let plan = row_plan(args, scene);
    let [w, h] = plan.size;
    let view = View::with_size(&scene.camera, w, h);
    let case_dir = args.out.join(&case.stem);
    std::fs::create_dir_all(&case_dir)
        .with_context(|| format!("cannot create {}", case_dir.display()))?;
    let (reference, mut setup) = reference(args, case, &plan, &model, &tf, &view)?;
    isovox_eval::write_png8(&reference, case_dir.join("reference.png"))?;
    // The grids, kept by the renderer across cases on the same model; the hierarchy with
    // every level of its grid.
    let spec = input::grid_spec(&model, plan.grid, scene);
    setup.push(rows_line(scene, &plan, &tf));
    let base = RenderParams {
        view,
        method: Method::Direct,
        march: MarchSettings::direct(&scene.render, model.size()),
        intersect: IntersectOptions::reference(model.size()),
        transfer_function: tf.clone(),
        background: scene.background,
        grid: GridRequest {
            resolution: spec.res,
            boundary_layer: scene.render.boundary_layer,
            lod_levels: Some(spec.full_mip_count()),
        },
    };
    let mut rows = Rows {
        st,
        base: &base,
        reference: &reference,
        case_dir: &case_dir,
        frames: plan.frames,
        grids: Vec::new(),
    };
    let total = (methods.len() * plan.steps.len()) as u64;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{} {{bar:40}} {{pos}}/{{len}} rows {{elapsed}} {{msg}}",
            case.stem
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // The hierarchy's grid first: it has every level, so the other grid methods without the
    // boundary layer reuse it.
    if methods.contains(&Method::LodHierarchy) {
        rows.warm_up(&base.clone().with_method(Method::LodHierarchy))?;
    }
    let mut rows_out = Vec::new();
    for &method in methods {
        for &step in &plan.steps {
            bar.set_message(format!("{} @ {}", method.name(), fmt_step(step)));
            rows_out.push(rows.measure(method, step)?);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    for (grid, built) in &rows.grids {
        setup.push(grid_line(
            ctx,
            grid,
            *built,
            spec.voxel_diagonal(0),
            rows.st.renderer.voxel_source(),
        ));
    }
    Ok(CaseSweep {
        case: case.stem.clone(),
        title: case.title.clone(),
        adapter: adapter.to_string(),
        size: [w, h],
        frames: plan.frames,
        setup,
        surfaces: describe_surfaces(&scene.render, &tf),
        rows: rows_out,
    })
}

/// The model of the case's scene on the device, loaded and uploaded unless the previous case
/// had the same model.
fn model_state<'a>(
    args: &SweepArgs,
    ctx: &GpuContext,
    scene: &Scene,
    state: &'a mut Option<ModelState>,
) -> Result<&'a mut ModelState> {
    let source = scene.resolved_model();
    if state.as_ref().is_none_or(|s| s.source != source) {
        *state = None;
        let loaded = source.load()?;
        input::warn(&loaded.warnings);
        let model = Arc::new(loaded.model);
        let voxel_source = match args.voxelizer {
            VoxelizerChoice::Auto => VoxelSource::auto(ctx, model.clone()),
            VoxelizerChoice::Gpu => VoxelSource::Gpu,
            VoxelizerChoice::Cpu => VoxelSource::CpuTwin {
                model: model.clone(),
                threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
            },
        };
        let options = RendererOptions {
            voxel_source: Some(voxel_source),
            ..Default::default()
        };
        let renderer = Renderer::with_options(ctx, model.clone(), options)?;
        *state = Some(ModelState {
            source,
            model,
            renderer,
        });
    }
    state.as_mut().context("no model state")
}

/// The case's rows from the flags (`--quick` lowering the defaults) and the scene's step.
fn row_plan(args: &SweepArgs, scene: &Scene) -> RowPlan {
    let size = args.image.size.unwrap_or(if args.quick {
        [64, 48]
    } else {
        scene.camera.resolution
    });
    let rows = if args.quick && args.rows == 8 {
        2
    } else {
        args.rows
    };
    let frames = if args.quick { 1 } else { args.frames };
    let grid = args
        .image
        .grid
        .or(args.quick.then_some(Resolution::Cubic(48)));
    let base = scene.render.step;
    // Thesis rows: 16x the scene's step, halving (0.128 ... 0.001 around 0.008); the smoke run
    // takes the last two rows that still include the scene's step (2x and 1x).
    let first = if args.quick { 2.0 } else { 16.0 };
    let steps: Vec<f64> = (0..rows)
        .map(|i| base * first / f64::powi(2.0, i as i32))
        .collect();
    let smallest = steps.iter().copied().fold(f64::INFINITY, f64::min);
    RowPlan {
        size,
        frames,
        grid,
        steps,
        smallest,
    }
}

/// The reference image (sRGB 8-bit), read from the cache or rendered and cached, keyed by a
/// hash of the scene, the size and the reference settings; with the setup line saying which.
fn reference(
    args: &SweepArgs,
    case: &Case,
    plan: &RowPlan,
    model: &isovox_core::Model,
    tf: &TransferFunction,
    view: &View,
) -> Result<(Srgb8Image, Vec<String>)> {
    let scene = &case.scene;
    let [w, h] = plan.size;
    let size_m = model.size();
    let iopts = IntersectOptions::reference(size_m);
    let rset = MarchSettings::reference(&scene.render, size_m, 0.5 * plan.smallest);
    // Skipping does not change the reference (it takes every sample): one key for both.
    let mut keyed = scene.clone();
    keyed.render.empty_space_skipping = true;
    // Nor does pre-integration (the reference supersamples).
    keyed.render.pre_integration = false;
    let key = format!(
        "{}|{w}x{h}|{:?}|{:?}|{}|{}",
        keyed.to_toml(),
        rset,
        iopts,
        env!("CARGO_PKG_VERSION"),
        isovox_core::raycast::REFERENCE_REVISION
    );
    let cache_dir = args.out.join(".reference-cache");
    std::fs::create_dir_all(&cache_dir)?;
    let cached = cache_dir.join(format!("{}-{:016x}.png", case.stem, fnv1a(key.as_bytes())));
    let t = std::time::Instant::now();
    let (reference, ref_note) = if cached.exists() {
        (
            isovox_eval::read_png(&cached)?,
            format!("cached ({})", cached.display()),
        )
    } else {
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
        let bar = progress_bar(&format!("{}: reference", case.stem));
        let img = render_cpu(model, tf, view, &rset, &iopts, scene.background, threads);
        bar.finish_and_clear();
        let non_finite = img.rgba.iter().flatten().filter(|c| !c.is_finite()).count();
        if non_finite > 0 {
            bail!("the reference has {non_finite} non-finite channels");
        }
        let srgb = RgbaImage::from_data(w, h, img.rgba)?.to_srgb8();
        isovox_eval::write_png8(&srgb, &cached)?;
        (
            srgb,
            format!(
                "rendered in {:.1} s on the CPU ({threads} threads)",
                t.elapsed().as_secs_f64()
            ),
        )
    };
    let line = format!(
        "reference: CPU f64, step {} (half the smallest row), {REFERENCE_SUPERSAMPLING} supersampling steps, Newton tolerance 1e-9 of the model size, no frustum stop; {ref_note}",
        fmt_step(rset.step)
    );
    Ok((reference, vec![line]))
}

/// The setup line on the rows: their steps, supersampling or pre-integration, Newton and early
/// termination.
fn rows_line(scene: &Scene, plan: &RowPlan, tf: &TransferFunction) -> String {
    format!(
        "rows: step {} ... {} (halving), {}, Newton at most {} iterations, early termination at alpha {}",
        fmt_step(plan.steps[0]),
        fmt_step(plan.smallest),
        if scene.render.pre_integration {
            format!(
                "a pre-integrated {n}x{n} table per interval ({} scalar)",
                scene.render.interpolation.name(),
                n = isovox_core::preintegration::PreIntegrated::entries_for(tf)
            )
        } else {
            format!(
                "{} supersampling steps ({} scalar)",
                if scene.render.adaptive_supersampling {
                    "adaptive".to_string()
                } else {
                    scene.render.supersampling.to_string()
                },
                scene.render.interpolation.name()
            )
        },
        scene.render.newton_max_iters,
        scene.render.early_termination_alpha
    )
}

/// The setup line on a grid the rows sampled: its kind, size, levels, memory, and whether this
/// case built it or found it built.
fn grid_line(
    ctx: &GpuContext,
    g: &GridInfo,
    built: bool,
    voxel_diagonal: f64,
    source: &VoxelSource,
) -> String {
    let [nx, ny, nz] = g.res;
    format!(
        "grid {}: {nx}x{ny}x{nz} voxels (V_d {:.5}), {} levels, {:.1} MiB, {} by the {}{}",
        if g.boundary_layer {
            format!(
                "with the boundary layer ({} voxels outside the model, for thin and hybrid direct/thin)",
                g.stats.boundary_layer
            )
        } else {
            "without the boundary layer (for the other grid methods)".to_string()
        },
        voxel_diagonal,
        g.levels,
        g.bytes as f64 / (1u64 << 20) as f64,
        if built {
            format!("built in {:.1} s", g.seconds)
        } else {
            "reused".to_string()
        },
        source.describe(),
        if ctx.features.float32_filterable {
            "; hardware trilinear filtering"
        } else {
            "; manual trilinear filtering (no FLOAT32_FILTERABLE)"
        }
    )
}

/// What every row of a case renders with.
struct Rows<'a> {
    st: &'a mut ModelState,
    /// The case's frame at the scene's step with the direct method.
    base: &'a RenderParams,
    reference: &'a Srgb8Image,
    case_dir: &'a Path,
    frames: u32,
    /// The grids the rows sampled, in order of first use, and whether this case built them.
    grids: Vec<(GridInfo, bool)>,
}

impl Rows<'_> {
    /// Renders `params` once, recording the grid it sampled (the first time it is seen).
    fn warm_up(&mut self, params: &RenderParams) -> Result<isovox_gpu::raycast::Frame> {
        let renderer = &mut self.st.renderer;
        let builds = renderer.grid_builds();
        let rendered = renderer.render(params)?;
        if let Some(g) = rendered.grid
            && !self.grids.iter().any(|(seen, _)| same_grid(seen, &g))
        {
            self.grids.push((g, renderer.grid_builds() > builds));
        }
        Ok(rendered.frame)
    }

    /// One row: a warm-up frame (it builds the grid where none fits), then `frames` timed ones;
    /// dE of the last against the reference. At the scene's own step (the thesis' figures) the
    /// images are written.
    fn measure(&mut self, method: Method, step: f64) -> Result<SweepRow> {
        let mut params = self.base.clone().with_method(method);
        params.march.step = step;
        let mut frame = self.warm_up(&params)?;
        let renderer = &mut self.st.renderer;
        let mut walls = Vec::new();
        let mut gpus = Vec::new();
        let mut boundaries = Vec::new();
        for _ in 0..self.frames {
            frame = renderer.render(&params)?.frame;
            walls.push(frame.seconds);
            if let Some(p) = frame.gpu_passes {
                gpus.push(p.total());
                boundaries.push(p.boundary());
            }
        }
        let (w, h) = (params.view.width, params.view.height);
        let img = RgbaImage::from_data(w, h, frame.rgba.clone())?;
        let srgb = img.to_srgb8();
        let de = delta_e_image(&srgb, self.reference)?;
        let (spline, gridn) = sample_counts(&frame.stats);
        let row = SweepRow {
            method: method.name().to_string(),
            step,
            max_samples: frame.max_samples(),
            mean_samples: frame.mean_samples(),
            grid_share: gridn as f64 / (spline + gridn).max(1) as f64,
            de_max: 0.0,
            de_mean: 0.0,
            de_var: 0.0,
            de_above_max: 0,
            pixels: 0,
            gpu_seconds: (gpus.len() == walls.len()).then(|| median(&mut gpus)),
            boundary_seconds: (boundaries.len() == walls.len()).then(|| median(&mut boundaries)),
            wall_seconds: median(&mut walls),
            capped: frame.capped(),
            non_finite: frame.non_finite(),
        }
        .with_delta_e(&de);
        // The thesis' figures show the scene's own step (row 5): its images.
        let base = self.base.march.step;
        if (step - base).abs() <= 1e-12 * base {
            let name = method.name();
            isovox_eval::write_png8(&srgb, self.case_dir.join(format!("{name}.png")))?;
            isovox_eval::write_png8(
                &de.color_map(),
                self.case_dir.join(format!("{name}_dE.png")),
            )?;
            if method.samples_grid() {
                hybrid_ratio_image(w, h, &frame.stats)
                    .write_png(self.case_dir.join(format!("{name}_ratio.png")))?;
            }
        }
        Ok(row)
    }
}

/// Whether two frames sampled the same grid (kind, size and levels).
fn same_grid(a: &GridInfo, b: &GridInfo) -> bool {
    a.res == b.res && a.boundary_layer == b.boundary_layer && a.levels == b.levels
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { 0.0 } else { v[v.len() / 2] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        sweep: SweepArgs,
    }

    fn parse(extra: &[&str]) -> Result<SweepArgs, clap::Error> {
        let argv = ["isovox-sweep", "-o", "out"]
            .into_iter()
            .chain(extra.iter().copied());
        Cli::try_parse_from(argv).map(|c| c.sweep)
    }

    /// A bad `--isosurface` or `--slice` is a usage error that names the flag and says what it
    /// takes, as `render`'s.
    #[test]
    fn a_bad_surface_is_a_usage_error_naming_the_flag() {
        let e = parse(&["a", "--isosurface", "1,2"]).err().unwrap();
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation);
        let text = e.to_string();
        for part in [
            "'1,2' for '--isosurface <VALUE[,R,G,B,A]>'",
            "'1,2' is not VALUE or VALUE,R,G,B,A",
        ] {
            assert!(text.contains(part), "lacks {part:?}: {text}");
        }
        let text = parse(&["--isosurface", "55,1,0,0,2"])
            .err()
            .unwrap()
            .to_string();
        assert!(
            text.contains("'55,1,0,0,2': A 2 is outside [0, 1]"),
            "{text}"
        );
        let text = parse(&["--isosurface", "high"]).err().unwrap().to_string();
        assert!(text.contains("'high' is not a finite number"), "{text}");
        let text = parse(&["--slice", "0,0,0,0,0,0"])
            .err()
            .unwrap()
            .to_string();
        assert!(text.contains("the normal is zero"), "{text}");
        let ok = parse(&["--isosurface", "-0.5", "--slice", "0,0,-1,0,0,1"]).unwrap();
        assert_eq!(ok.surfaces.isosurfaces.len(), 1);
        assert_eq!(ok.surfaces.slices[0].origin, [0.0, 0.0, -1.0]);
    }

    /// Surfaces leave every case's methods as asked (all but the reference by default); a
    /// transparent volume needs a surface, and makes every case's transfer function the
    /// benches' transparent one.
    #[test]
    fn surfaces_keep_the_methods_and_a_transparent_volume_needs_one() {
        let cases = prepare_cases(&parse(&["a", "--isosurface", "55"]).unwrap()).unwrap();
        assert_eq!(cases[0].methods.len(), Method::ALL.len() - 1);
        let asked = parse(&[
            "a",
            "--slice",
            "0,0,0,0,0,1",
            "--methods",
            "direct,voxelized",
        ]);
        let cases = prepare_cases(&asked.unwrap()).unwrap();
        assert_eq!(cases[0].methods, [Method::Direct, Method::Voxelized]);
        let e = prepare_cases(&parse(&["a", "--transparent-volume"]).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("--transparent-volume: case case_a_switchover"),
            "{e}"
        );
        let alone = parse(&["a", "--transparent-volume", "--isosurface", "55"]).unwrap();
        let cases = prepare_cases(&alone).unwrap();
        assert_eq!(cases[0].scene.transfer_function, transparent());
    }
}
