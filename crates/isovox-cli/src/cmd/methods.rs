//! `isovox methods`: every method on one scene against the CPU reference, one voxel grid for
//! all, with a table of time, samples, grid share and dE.

use crate::args::ImageArgs;
use crate::input::{self, DEFAULT_SCENE};
use crate::output::{grid_percent, hybrid_ratio_image};
use anyhow::{Context, Result};
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::{MarchSettings, View, render_cpu};
use isovox_core::scene::{Method, Scene, TransferFunction};
use isovox_eval::RgbaImage;
use isovox_gpu::raycast::Frame;
use isovox_gpu::{GpuContext, GridRequest, RenderParams, Renderer};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct MethodsArgs {
    /// A scene (`.toml`); default: the embedded default scene.
    pub input: Option<String>,
    #[command(flatten)]
    pub image: ImageArgs,
    /// Output directory.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Grids without the boundary layer: thin and hybrid direct/thin as in the thesis (the
    /// scene's `render.boundary_layer = false`).
    #[arg(long)]
    pub no_boundary_layer: bool,
}

pub fn run(args: &MethodsArgs) -> Result<()> {
    let input = args.input.as_deref().unwrap_or(DEFAULT_SCENE);
    let out = args.out.as_path();
    let (mut scene, model, warnings) = input::scene_for(input, &Default::default())
        .with_context(|| format!("cannot load {input}"))?;
    scene.render.boundary_layer &= !args.no_boundary_layer;
    input::warn(&warnings);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let tf = input::transfer_function(input, &scene, &model)?;
    let [w, h] = args.image.size.unwrap_or(scene.camera.resolution);
    let view = View::with_size(&scene.camera, w, h);
    let size_m = model.size();
    let iopts = IntersectOptions::reference(size_m);
    let reference = render_reference(&scene, &model, &tf, &view, out)?;
    let ctx = GpuContext::headless()?;
    let spec = input::grid_spec(&model, args.image.grid, &scene);
    let mut renderer = Renderer::new(&ctx, Arc::new(model))?;
    let set = MarchSettings::direct(&scene.render, size_m);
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
    let base = RenderParams {
        view,
        method: Method::Direct,
        march: set,
        intersect: iopts,
        transfer_function: tf,
        background: scene.background,
        grid: GridRequest {
            resolution: spec.res,
            boundary_layer: scene.render.boundary_layer,
            // The hierarchy with every level of its grid.
            lod_levels: Some(spec.full_mip_count()),
        },
    };
    // The hierarchy's grid first: it has every level, so the other grid methods without the
    // boundary layer reuse it and each kind of grid is voxelized once.
    renderer.render(&base.clone().with_method(Method::LodHierarchy))?;
    for method in Method::ALL
        .iter()
        .copied()
        .filter(|m| *m != Method::Reference)
    {
        let params = base.clone().with_method(method);
        // The second frame is the one timed: the first builds what frames share (the grid,
        // the pre-integrated table).
        renderer.render(&params)?;
        let frame = renderer.render(&params)?.frame;
        print_row(method, &frame, &reference, out)?;
    }
    let [nx, ny, nz] = spec.res;
    println!(
        "grid {nx}x{ny}x{nz} (V_d {:.5}), voxelized {} time(s); images in {}",
        spec.voxel_diagonal(0),
        renderer.grid_builds(),
        out.display()
    );
    Ok(())
}

/// The CPU f64 reference at half the scene's step, written as `reference.png`.
fn render_reference(
    scene: &Scene,
    model: &isovox_core::Model,
    tf: &TransferFunction,
    view: &View,
    out: &Path,
) -> Result<RgbaImage> {
    let size_m = model.size();
    let iopts = IntersectOptions::reference(size_m);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let t = std::time::Instant::now();
    let rset = MarchSettings::reference(&scene.render, size_m, 0.5 * scene.render.step);
    let reference = RgbaImage {
        width: view.width,
        height: view.height,
        data: render_cpu(model, tf, view, &rset, &iopts, scene.background, threads).rgba,
    };
    reference.write_png(out.join("reference.png"))?;
    println!(
        "reference (CPU f64, step {:.5}, 40 supersampling steps): {:.2} s",
        rset.step,
        t.elapsed().as_secs_f64()
    );
    Ok(reference)
}

/// Writes the method's image, hybrid ratio and dE map, and prints its row of the table.
fn print_row(method: Method, frame: &Frame, reference: &RgbaImage, out: &Path) -> Result<()> {
    let (w, h) = (frame.width, frame.height);
    let img = RgbaImage {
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
    println!(
        "| {} | {:.3} | {} | {:.1} | {:.1}% | {:.3} | {:.2} | {:.3} | {} |",
        method.name(),
        frame.seconds,
        frame.max_samples(),
        frame.mean_samples(),
        grid_percent(&frame.stats),
        de.mean,
        de.max,
        de.variance,
        if de.passes(isovox_eval::MEAN_GATE, isovox_eval::MAX_GATE) {
            "pass"
        } else {
            "-"
        }
    );
    Ok(())
}
