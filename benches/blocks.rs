//! Frame time against block count: the twisted beam (`builtin:twisted_beam_NXxNYxNZ`, one block
//! of trilinear elements) against the same beam as one block per element
//! (`..._blocks`), direct method, through the render facade. The two describe the same function,
//! so what a frame costs beyond the one-block twin is what the renderer pays per block: pass 1's
//! intersections with every block's faces, the per-pixel hit lists (overflowed pixels), the
//! pairing of hits (unpaired hits). Each row prints the wall-clock frame (median), the GPU time
//! of pass 1 and of the march (timestamps, where the adapter has them), the frame's overflowed
//! pixels, unpaired hits, the pixels rendered again by the CPU twin for either, truncated pixels,
//! and the image's dE against the one-block twin.
//!
//! Each row also prints the device memory of the model (tables, control values, faces), and the
//! CPU twin's voxelization of the model (`voxelize_cpu`, 2 threads, a 32x32x128 grid; 16x16x64 in
//! the smoke run). `ISOVOX_BENCH_BLOCKS_REFERENCE=1` adds the CPU f64 reference (half the step,
//! 2 threads): its time and the GPU image's dE against it.
//!
//! It reports and never fails on the numbers (only on a frame that is not finite or a model
//! that does not build): it measures what issue 27's targets ask for, whatever they read today.
//!
//! `cargo bench --bench blocks` renders 16, 128 and 1024 blocks (and their one-block twins) at
//! 128x96, 5 frames each; `ISOVOX_BENCH_BLOCKS_LARGE=1` adds 2048 (8x8x32) and 10,000
//! (10x10x100) blocks; `ISOVOX_BENCH_SIZE=640x480` sets the image size; `ISOVOX_BENCH_SMALL=1`
//! (CI's smoke run, through `cargo test --benches`) times one frame per model;
//! `ISOVOX_BENCH_FRAMES=N` N frames.

use isovox::core::scene::{Method, ModelSource, Scene};
use isovox::{RenderParams, Renderer};
use isovox_eval::{RgbaImage, delta_e_image};
use std::sync::Arc;
use std::time::Instant;

/// Elements per axis of the beams: 16, 128, 1024 blocks; then the opt-in 2048 and 10,000.
const SHAPES: [[usize; 3]; 3] = [[2, 2, 4], [4, 4, 8], [8, 8, 16]];
const LARGE_SHAPES: [[usize; 3]; 2] = [[8, 8, 32], [10, 10, 100]];

/// One rendered model: its frame statistics and image.
struct Row {
    name: String,
    blocks: usize,
    build_s: f64,
    setup_s: f64,
    frame_s: f64,
    frame: isovox::gpu::Frame,
    model_bytes: u64,
    voxelize_s: f64,
    /// The CPU f64 reference's time and image, where asked for.
    reference: Option<(f64, isovox_eval::image::RgbaImage)>,
}

/// What the rows measure besides the frame.
#[derive(Clone, Copy)]
struct Extras {
    voxel_res: [u32; 3],
    reference: bool,
}

fn main() {
    // The one device helper of the tests: prints the adapter; no adapter fails under CI.
    let Some(ctx) = isovox::gpu::device::test_context() else {
        return;
    };
    let small = std::env::var_os("ISOVOX_BENCH_SMALL").is_some();
    let large = std::env::var_os("ISOVOX_BENCH_BLOCKS_LARGE").is_some();
    let size = std::env::var("ISOVOX_BENCH_SIZE")
        .ok()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some([w.parse().ok()?, h.parse().ok()?])
        })
        .unwrap_or([128u32, 96]);
    let frames = std::env::var("ISOVOX_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if small { 1 } else { 5 });
    let extras = Extras {
        voxel_res: if small { [16, 16, 64] } else { [32, 32, 128] },
        reference: std::env::var_os("ISOVOX_BENCH_BLOCKS_REFERENCE").is_some(),
    };
    let mut shapes = SHAPES.to_vec();
    if large {
        shapes.extend(LARGE_SHAPES);
    }
    println!(
        "twisted beam, direct method, {}x{}, median of {frames} frame(s) after one warm-up",
        size[0], size[1]
    );
    let [vx, vy, vz] = extras.voxel_res;
    println!(
        "| model | blocks | build | set-up | frame | GPU | pass 1 | march | overflowed px | unpaired | rendered again | truncated px | dE vs 1 block (max / mean) | model memory | voxelize {vx}x{vy}x{vz} | CPU reference | dE vs reference (max / mean) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|");
    for [nx, ny, nz] in shapes {
        let one = format!("twisted_beam_{nx}x{ny}x{nz}");
        let twin = render(&ctx, &one, size, frames, extras);
        print_row(&twin, None);
        let split = render(&ctx, &format!("{one}_blocks"), size, frames, extras);
        print_row(&split, Some(&twin.frame));
    }
}

/// Builds `name`, renders it `frames + 1` times with the direct method, and keeps the median
/// frame's wall-clock time and the last frame.
fn render(
    ctx: &isovox::gpu::GpuContext,
    name: &str,
    size: [u32; 2],
    frames: usize,
    extras: Extras,
) -> Row {
    let t = Instant::now();
    let model = Arc::new(isovox::core::builtin::resolve(name).expect("the beam builds"));
    let build_s = t.elapsed().as_secs_f64();
    let scene = Scene::for_model(
        ModelSource::Builtin {
            name: name.into(),
            derived: None,
        },
        &model,
    );
    let params = RenderParams::from_scene(&scene, &model, size)
        .expect("frame parameters")
        .with_method(Method::Direct);
    let t = Instant::now();
    let mut renderer = Renderer::new(ctx, model.clone()).expect("pipelines");
    // The first frame includes the driver's shader compilation: set-up, not frame time.
    let mut frame = renderer.render(&params).expect("frame").frame;
    let setup_s = t.elapsed().as_secs_f64();
    let mut times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        frame = renderer.render(&params).expect("frame").frame;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    assert_eq!(frame.non_finite(), 0, "{name}: non-finite pixels");
    let spec = isovox::core::voxel::GridSpec::for_model(&model, extras.voxel_res);
    let t = Instant::now();
    let grid = isovox::core::voxel::voxelize_cpu(&model, &spec, &Default::default(), 2);
    let voxelize_s = t.elapsed().as_secs_f64();
    drop(grid);
    let reference = extras.reference.then(|| {
        let march = isovox::core::raycast::MarchSettings::reference(
            &scene.render,
            model.size(),
            0.5 * params.march.step,
        );
        let t = Instant::now();
        let img = isovox::core::raycast::render_cpu(
            &model,
            &params.transfer_function,
            &params.view,
            &march,
            &isovox::core::intersect::IntersectOptions::reference(model.size()),
            params.background,
            2,
        );
        let seconds = t.elapsed().as_secs_f64();
        let img = RgbaImage {
            width: img.width,
            height: img.height,
            data: img.rgba,
        };
        (seconds, img.to_srgb8())
    });
    Row {
        name: name.into(),
        blocks: model.blocks.len(),
        build_s,
        setup_s,
        frame_s: times[times.len() / 2],
        model_bytes: renderer.model_device_bytes(),
        frame,
        voxelize_s,
        reference,
    }
}

/// `max / mean (n px above 5)` of `a` against `b`.
fn de_text(a: &isovox_eval::image::RgbaImage, b: &isovox_eval::image::RgbaImage) -> String {
    match delta_e_image(a, b) {
        Ok(d) => format!(
            "{:.2} / {:.3} ({} px above 5)",
            d.max,
            d.mean,
            d.count_above(5.0)
        ),
        Err(e) => format!("({e})"),
    }
}

fn image(f: &isovox::gpu::Frame) -> isovox_eval::image::RgbaImage {
    RgbaImage {
        width: f.width,
        height: f.height,
        data: f.rgba.clone(),
    }
    .to_srgb8()
}

fn print_row(r: &Row, twin: Option<&isovox::gpu::Frame>) {
    let ms = |s: f64| format!("{:.0} ms", 1e3 * s);
    let gpu = r.frame.gpu_seconds.map_or("-".into(), ms);
    let (pass1, march) = r.frame.gpu_passes.map_or(("-".into(), "-".into()), |p| {
        (ms(p.intersections), ms(p.march))
    });
    let de = twin.map_or("-".into(), |t| de_text(&image(&r.frame), &image(t)));
    let (reference_s, de_reference) = r
        .reference
        .as_ref()
        .map_or(("-".into(), "-".into()), |(s, img)| {
            (format!("{s:.1} s"), de_text(&image(&r.frame), img))
        });
    println!(
        "| {} | {} | {} | {} | {} | {gpu} | {pass1} | {march} | {} | {} | {} | {} | {de} | {:.1} MB | {} | {reference_s} | {de_reference} |",
        r.name,
        r.blocks,
        ms(r.build_s),
        ms(r.setup_s),
        ms(r.frame_s),
        r.frame.overflow_pixels,
        r.frame.unpaired,
        r.frame.repaired_pixels,
        r.frame.truncated_pixels,
        r.model_bytes as f64 / 1e6,
        ms(r.voxelize_s),
    );
}
