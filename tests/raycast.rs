//! End-to-end ray-casting tests on the adapter `GpuContext` finds (lavapipe in CI), small images.
//!
//! - The GPU reference and the independent CPU f64 reference agree to mean dE < 0.1 (CIEDE2000)
//!   on the twisted bar and the multi-block part.
//! - The built-in scenes rendered with the direct method match the committed reference PNGs in
//!   `tests/references/` under the thesis gates (mean dE < 1, max dE < 5); on failure the actual
//!   image and the dE map are written beside the reference; `ISOVOX_BLESS=1` re-generates them.
//! - Sanity: no NaN/Inf pixel; a ray that misses gives the background exactly; an opaque transfer
//!   function makes the first sample dominate; doubling the resolution keeps the (downsampled)
//!   image within the gates.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{TfPoint, TransferFunction};
use isovox_eval::{Gates, RgbaImage, compare_to_reference, delta_e_image};

const SMALL: [u32; 2] = [96, 72];

#[test]
fn gpu_reference_agrees_with_cpu_reference() {
    let Some(gpu) = Gpu::new() else { return };
    for name in ["twisted_bar.toml", "case_d_multiblock.toml"] {
        let (scene, model, tf) = scene(name);
        let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
        let set = MarchSettings::reference(&scene.render, model.size(), 0.5 * scene.render.step);
        let cpu = cpu_render(&model, &view, &set, &tf, scene.background);
        let frame = gpu.render(&model, &view, &set, &tf, scene.background);
        assert_eq!(frame.non_finite(), 0, "{name}: non-finite GPU pixels");
        assert_eq!(frame.overflow_pixels, 0, "{name}: overflowed pixels");
        // GPU timestamps: present exactly when the adapter has them, positive, and within the
        // wall time of the frame (which adds set-up and readback).
        match (gpu.ctx.features.timestamps, frame.gpu_seconds) {
            (true, Some(g)) => assert!(
                g > 0.0 && g <= frame.seconds,
                "{name}: GPU time {g} s, wall time {} s",
                frame.seconds
            ),
            (false, None) => {}
            (has, got) => panic!("{name}: timestamps {has}, GPU time {got:?}"),
        }
        let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
        eprintln!(
            "{name}: GPU vs CPU reference: mean dE {:.4}, max {:.3}, {} unpaired hits",
            de.mean, de.max, frame.unpaired
        );
        assert!(
            de.mean < 0.1,
            "{name}: GPU and CPU references differ: mean dE {} (max {})",
            de.mean,
            de.max
        );
    }
}

#[test]
fn direct_method_matches_committed_references() {
    let Some(gpu) = Gpu::new() else { return };
    for name in ["twisted_bar", "case_a_switchover", "case_d_multiblock"] {
        let (scene, model, tf) = scene(&format!("{name}.toml"));
        let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
        let set = MarchSettings::direct(&scene.render, model.size());
        let frame = gpu.render(&model, &view, &set, &tf, scene.background);
        assert_eq!(frame.non_finite(), 0, "{name}");
        let reference = repo()
            .join("tests/references")
            .join(format!("{name}_direct.png"));
        // Gates: the thesis' pixel-accuracy thresholds (mean < 1, max < 5); they bound f32
        // differences between adapters (a real GPU vs lavapipe), not the method's error (that is
        // the sweep's job). Up to 0.1% of the pixels (7 of 6912) may exceed the max: rays that
        // graze a silhouette within f32 rounding flip between hit and miss.
        let de = compare_to_reference(
            &frame_image(&frame).to_srgb8(),
            &reference,
            Gates {
                mean: 1.0,
                max: 5.0,
                outliers: 1e-3,
            },
            "ISOVOX_BLESS",
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!(
            "{name}: vs committed reference: mean dE {:.4}, max {:.3}",
            de.mean, de.max
        );
    }
}

#[test]
fn sanity_background_opaque_and_resolution() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let set = MarchSettings::direct(&scene.render, model.size());
    // Rays that miss give the background exactly: a view looking away from the model.
    let mut away = scene.camera.clone();
    let eye = glam::DVec3::from_array(away.eye);
    let target = glam::DVec3::from_array(away.target);
    away.target = (eye + (eye - target)).to_array();
    let bg = [0.25f32, 0.5, 0.75, 1.0];
    let f = gpu.render(&model, &View::with_size(&away, 32, 24), &set, &tf, bg);
    assert!(
        f.rgba.iter().all(|p| *p == bg),
        "a missing ray must give the background exactly"
    );
    // An opaque transfer function: the first sample dominates (alpha 1 after the first interval).
    let opaque = TransferFunction::new(vec![
        TfPoint {
            value: tf.domain().0,
            rgba: [1.0, 0.0, 0.0, 1.0],
        },
        TfPoint {
            value: tf.domain().1,
            rgba: [1.0, 0.0, 0.0, 1.0],
        },
    ])
    .unwrap();
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let f = gpu.render(&model, &view, &set, &opaque, bg);
    let hit: Vec<&[f32; 4]> = f.rgba.iter().filter(|p| **p != bg).collect();
    assert!(!hit.is_empty());
    for (p, st) in f.rgba.iter().zip(&f.stats) {
        if st[0] > 0 {
            assert!(
                (p[0] - 1.0).abs() < 1e-3 && p[1] < 1e-3 && p[2] < 1e-3,
                "opaque red expected, got {p:?}"
            );
            // Early termination: one interval reaches alpha 1, so at most a few samples.
            assert!(st[0] <= 3, "samples {} after an opaque first sample", st[0]);
        }
    }
    // Doubling the resolution keeps the image: 2x2-box downsampled within the gates.
    let small = gpu.render(&model, &view, &set, &tf, scene.background);
    let big = gpu.render(
        &model,
        &View::with_size(&scene.camera, 2 * SMALL[0], 2 * SMALL[1]),
        &set,
        &tf,
        scene.background,
    );
    let down = RgbaImage::from_fn(SMALL[0], SMALL[1], |x, y| {
        let mut acc = [0.0f32; 4];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let p = big.rgba[((2 * y + dy) * 2 * SMALL[0] + 2 * x + dx) as usize];
            for k in 0..4 {
                acc[k] += 0.25 * p[k];
            }
        }
        acc
    });
    let de = delta_e_image(&down.to_srgb8(), &frame_image(&small).to_srgb8()).unwrap();
    eprintln!(
        "resolution doubling: mean dE {:.3}, max {:.3}",
        de.mean, de.max
    );
    assert!(
        de.mean < 1.0,
        "mean dE {} after doubling the resolution",
        de.mean
    );
    for f in [&small, &big] {
        assert_eq!(f.non_finite(), 0);
    }
}

/// Pass 1's cache of a patch's control points (`PATCH_CACHE` in faces.wgsl, on by default on a
/// CPU adapter) changes only where the control points are read from: with and without it pass 1
/// and the direct, hybrid and thick marches give the same pixels and the same sample counts, bit
/// for bit. Case A switches from the spline to the grid inside the bar; case D's rays cross many
/// blocks (the cache must not carry one patch's points into another's Newton run).
#[test]
fn the_patch_cache_changes_no_pixel() {
    use isovox::RendererOptions;
    use isovox::core::scene::Method;
    use isovox::gpu::voxelize::VoxelSource;
    let Some(gpu) = Gpu::new() else { return };
    for name in ["case_a_switchover.toml", "case_d_multiblock.toml"] {
        let (scene, model, tf) = scene(name);
        let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
        let with_cache = |patch_cache| RendererOptions {
            patch_cache: Some(patch_cache),
            voxel_source: Some(VoxelSource::Gpu),
            ..Default::default()
        };
        let mut setups =
            [true, false].map(|c| Setup::with_options(&gpu.ctx, model.clone(), with_cache(c)));
        for method in [
            None,
            Some(Method::HybridDirectThin),
            Some(Method::ThickBoundaryAccurate),
        ] {
            let mut frames = Vec::new();
            for setup in &mut setups {
                frames.push(match method {
                    None => setup.direct(&scene, &view, &tf),
                    Some(m) => setup.grid(&scene, &view, &tf, m, [32, 32, 96]),
                });
            }
            let (cached, uncached) = (&frames[0], &frames[1]);
            let spline_samples: u64 = cached.stats.iter().map(|s| s[1] as u64).sum();
            assert!(spline_samples > 0, "{name} {method:?}: no spline sample");
            assert_eq!(
                cached.stats, uncached.stats,
                "{name} {method:?}: sample counts"
            );
            let differ = (cached.rgba.iter().zip(&uncached.rgba))
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(differ, 0, "{name} {method:?}: pixels that differ");
        }
    }
}
