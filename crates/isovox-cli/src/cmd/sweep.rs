//! `isovox sweep`: what accuracy costs in time (thesis chapter 5, tables 5.1-5.4, figure 5.8).
//!
//! Per case: a reference render (the CPU f64 reference at half the smallest sampling distance
//! with 40 supersampling steps, cached by a hash of everything it depends on), then for every
//! method rows of halving sampling distance with max/mean #S, dE against the reference and the
//! median frame time (GPU timestamps where the adapter has them, and wall time). One voxel grid
//! per model serves every grid method and every case on that model.

use crate::args::{EffectArgs, ImageArgs, Resolution, parse_method};
use crate::input;
use crate::output::{hybrid_ratio_image, progress_bar, sample_counts};
use anyhow::{Context, Result, bail};
use isovox_core::intersect::{IntersectOptions, PatchSet};
use isovox_core::raycast::{MarchSettings, REFERENCE_SUPERSAMPLING, View, render_cpu};
use isovox_core::scene::{Method, ModelSource, Scene, TransferFunction};
use isovox_core::voxel::GridSpec;
use isovox_eval::image::RgbaImage as Srgb8Image;
use isovox_eval::sweep::{CaseSweep, SweepRow, fmt_step};
use isovox_eval::{RgbaImage, delta_e_image};
use isovox_gpu::raycast::{GridMethod, Raycaster, f32_settings};
use isovox_gpu::voxelize::{GridCache, VoxelSource, Voxelizer};
use isovox_gpu::{GpuContext, GpuModel};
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

/// A case to run: its name for files, one line on it, the scene.
struct Case {
    stem: String,
    title: String,
    scene: Scene,
}

fn resolve_case(name: &str) -> Result<Case> {
    if let Some((stem, title, scene)) = isovox_core::scene::case(name) {
        return Ok(Case {
            stem: stem.to_string(),
            title: title.to_string(),
            scene,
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
        });
    }
    bail!("unknown case '{name}': use a, b, c, d, a case's file stem, or a scene file (.toml)")
}

/// What one model's renders share across cases: the device model, pipelines and the grid.
struct ModelState {
    source: ModelSource,
    model: Arc<isovox_core::Model>,
    gm: GpuModel,
    rc: Raycaster,
    vox: Voxelizer,
    cache: GridCache,
}

/// One case's rows: the image size, frames per row, the grid and the sampling distances.
struct RowPlan {
    size: [u32; 2],
    frames: u32,
    grid: Option<Resolution>,
    steps: Vec<f64>,
    smallest: f64,
}

pub fn run(args: &SweepArgs) -> Result<()> {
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
    }
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let methods: Vec<Method> = args.methods.clone().unwrap_or_else(|| {
        Method::ALL
            .into_iter()
            .filter(|m| *m != Method::Reference)
            .collect()
    });
    if methods.contains(&Method::Reference) {
        bail!("--methods: the reference is what every row is compared against, not a row");
    }
    let ctx = GpuContext::headless()?;
    let adapter = ctx.describe();
    println!("adapter: {adapter}");
    let mut state: Option<ModelState> = None;
    let mut results = Vec::new();
    for case in &cases {
        let r = sweep_case(args, &ctx, &adapter, case, &methods, &mut state)
            .with_context(|| format!("case {}", case.stem))?;
        std::fs::write(out.join(format!("{}.md", case.stem)), r.markdown())?;
        std::fs::write(out.join(format!("{}.csv", case.stem)), r.csv())?;
        isovox_eval::plot::plot_de_vs_step(&r, out.join(format!("{}_de_vs_step.png", case.stem)))?;
        isovox_eval::plot::plot_de_vs_time(&r, out.join(format!("{}_de_vs_time.png", case.stem)))?;
        println!("{}", r.markdown());
        results.push(r);
    }
    use isovox_eval::sweep::{Gate, summary_markdown};
    let summary = format!(
        "### Strict gates\n\n{}\n### Gates with outlier pixels\n\n{}",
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
    methods: &[Method],
    state: &mut Option<ModelState>,
) -> Result<CaseSweep> {
    let scene = &case.scene;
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
    // The grid, once per model: every mip level (the hierarchy needs them all).
    let spec = input::grid_spec(&model, plan.grid, scene);
    setup.push(rows_line(scene, &plan, &tf));
    setup.extend(build_grids(ctx, st, case, methods, &spec)?);
    let mut rows = Rows {
        ctx,
        st,
        scene,
        tf: &tf,
        view: &view,
        spec: &spec,
        reference: &reference,
        case_dir: &case_dir,
        frames: plan.frames,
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
    let mut rows_out = Vec::new();
    for &method in methods {
        for &step in &plan.steps {
            bar.set_message(format!("{} @ {}", method.name(), fmt_step(step)));
            rows_out.push(rows.measure(method, step)?);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(CaseSweep {
        case: case.stem.clone(),
        title: case.title.clone(),
        adapter: adapter.to_string(),
        size: [w, h],
        frames: plan.frames,
        setup,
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
        let patches = PatchSet::new(&model, &Default::default());
        let gm = GpuModel::upload_with_faces(ctx, &model, &patches)?;
        let rc = Raycaster::new(ctx, &gm)?;
        let vox = Voxelizer::new(ctx, &gm)?;
        let voxel_source = match args.voxelizer {
            VoxelizerChoice::Auto => VoxelSource::auto(ctx, model.clone()),
            VoxelizerChoice::Gpu => VoxelSource::Gpu,
            VoxelizerChoice::Cpu => VoxelSource::CpuTwin {
                model: model.clone(),
                threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
            },
        };
        *state = Some(ModelState {
            source,
            model,
            gm,
            rc,
            vox,
            cache: GridCache::with_source(voxel_source),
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

/// Builds (or reuses) every kind of grid the methods sample, with or without the boundary
/// layer, each once; one setup line per grid.
fn build_grids(
    ctx: &GpuContext,
    st: &mut ModelState,
    case: &Case,
    methods: &[Method],
    spec: &GridSpec,
) -> Result<Vec<String>> {
    let boundary_layer = case.scene.render.boundary_layer;
    let mut kinds: Vec<bool> = methods
        .iter()
        .filter_map(|m| {
            GridMethod::of(*m).map(|g| g.grid_spec(spec, boundary_layer).boundary_layer)
        })
        .collect();
    kinds.sort_unstable();
    kinds.dedup();
    let mut lines = Vec::new();
    for layer in kinds {
        let spec = spec.with_boundary_layer(layer);
        let bar = progress_bar(&format!("{}: voxelizing", case.stem));
        let builds = st.cache.builds;
        let source = st.cache.source.describe();
        let g = st.cache.get(
            ctx,
            &st.gm,
            &st.vox,
            &spec,
            spec.full_mip_count(),
            &mut |f| bar.set_position((f * 1000.0) as u64),
        )?;
        bar.finish_and_clear();
        let (levels, bytes, seconds) = (g.levels, g.bytes, g.seconds);
        let layer_voxels = g.stats.boundary_layer;
        let built = st.cache.builds > builds;
        let [nx, ny, nz] = spec.res;
        lines.push(format!(
            "grid {}: {nx}x{ny}x{nz} voxels (V_d {:.5}), {} levels, {:.1} MiB, {} by the {}{}",
            if layer {
                format!("with the boundary layer ({layer_voxels} voxels outside the model, for thin and hybrid direct/thin)")
            } else {
                "without the boundary layer (for the other grid methods)".to_string()
            },
            spec.voxel_diagonal(0),
            levels,
            bytes as f64 / (1u64 << 20) as f64,
            if built {
                format!("built in {seconds:.1} s")
            } else {
                "reused".to_string()
            },
            source,
            if ctx.features.float32_filterable {
                "; hardware trilinear filtering"
            } else {
                "; manual trilinear filtering (no FLOAT32_FILTERABLE)"
            }
        ));
    }
    Ok(lines)
}

/// What every row of a case renders with.
struct Rows<'a> {
    ctx: &'a GpuContext,
    st: &'a mut ModelState,
    scene: &'a Scene,
    tf: &'a TransferFunction,
    view: &'a View,
    spec: &'a GridSpec,
    reference: &'a Srgb8Image,
    case_dir: &'a Path,
    frames: u32,
}

impl Rows<'_> {
    /// One row: a warm-up frame, then `frames` timed ones; dE of the last against the
    /// reference. At the scene's own step (the thesis' figures) the images are written.
    fn measure(&mut self, method: Method, step: f64) -> Result<SweepRow> {
        let (scene, ctx) = (self.scene, self.ctx);
        let size_m = self.st.model.size();
        let gmeth = GridMethod::of(method);
        let set = MarchSettings {
            step,
            ..MarchSettings::direct(&scene.render, size_m)
        };
        let iopts = IntersectOptions::reference(size_m);
        let (set_gpu, io_gpu) = f32_settings(&set, &iopts, size_m);
        let st = &mut *self.st;
        let grid = match gmeth {
            Some(m) => Some(st.cache.get(
                ctx,
                &st.gm,
                &st.vox,
                &m.grid_spec(self.spec, scene.render.boundary_layer),
                self.spec.full_mip_count(),
                &mut |_| {},
            )?),
            None => None,
        };
        let render = || match (grid, gmeth) {
            (Some(g), Some(m)) => st.rc.render_grid(
                ctx,
                &st.gm,
                g,
                m,
                self.view,
                &set_gpu,
                &io_gpu,
                self.tf,
                scene.background,
                &mut |_| {},
            ),
            _ => st.rc.render(
                ctx,
                &st.gm,
                self.view,
                &set_gpu,
                &io_gpu,
                self.tf,
                scene.background,
            ),
        };
        let mut frame = render()?;
        let mut walls = Vec::new();
        let mut gpus = Vec::new();
        let mut boundaries = Vec::new();
        for _ in 0..self.frames {
            frame = render()?;
            walls.push(frame.seconds);
            if let Some(p) = frame.gpu_passes {
                gpus.push(p.total());
                boundaries.push(p.boundary());
            }
        }
        let (w, h) = (self.view.width, self.view.height);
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
        let base = scene.render.step;
        if (step - base).abs() <= 1e-12 * base {
            let name = method.name();
            isovox_eval::write_png8(&srgb, self.case_dir.join(format!("{name}.png")))?;
            isovox_eval::write_png8(
                &de.color_map(),
                self.case_dir.join(format!("{name}_dE.png")),
            )?;
            if gmeth.is_some() {
                hybrid_ratio_image(w, h, &frame.stats)
                    .write_png(self.case_dir.join(format!("{name}_ratio.png")))?;
            }
        }
        Ok(row)
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { 0.0 } else { v[v.len() / 2] }
}
