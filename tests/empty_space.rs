//! Empty-space skipping (`render.empty_space_skipping`, `isovox_core::empty_space`) on the adapter
//! `GpuContext` finds (lavapipe in CI), on case D's part with a transfer function transparent
//! below 45% of the field range (`assets/scenes/case_d_hot_spots.toml`):
//!
//! - The direct, voxelized and thin boundary-accurate methods give the same 8-bit image with and
//!   without skipping, with at most 45% of the samples (measured here at 96x72: direct and thin
//!   0.28, voxelized 0.18, direct with a clipping plane 0.37).
//! - The GPU's skipping direct method agrees with the CPU twin's (the same rule in f64) under the
//!   thesis gates, with mean samples per ray within 5% of the CPU's.
//! - No skipping code runs where nothing can be skipped: a transfer function transparent over no
//!   interval of the field (case D's rainbow), cubic Hermite interpolation, a step over two
//!   bricks, or the option off.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Method, ScalarInterpolation, Scene};
use isovox::gpu::raycast::Frame;
use isovox_eval::delta_e_image;

const SIZE: [u32; 2] = [96, 72];
/// Voxel diagonal 0.030 on the part: under the bricks' margin (half a brick, 0.034), so grid
/// samples jump.
const GRID: [u32; 3] = [128, 64, 96];

fn without_skipping(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.render.empty_space_skipping = false;
    s
}

/// Asserts the same 8-bit image and at most 45% of the samples; returns the ratio.
fn assert_same_with_fewer_samples(on: &Frame, off: &Frame, name: &str) -> f64 {
    assert_eq!(
        on.non_finite() + off.non_finite(),
        0,
        "{name}: non-finite pixels"
    );
    assert_eq!(
        on.truncated_pixels + off.truncated_pixels,
        0,
        "{name}: truncated rays"
    );
    let [transparent, occupied] = on.empty_bricks.expect("the hot-spot scene skips");
    assert!(
        off.empty_bricks.is_none(),
        "{name}: skipping off still skipped"
    );
    let de = delta_e_image(&frame_image(on).to_srgb8(), &frame_image(off).to_srgb8()).unwrap();
    let ratio = on.mean_samples() / off.mean_samples();
    eprintln!(
        "{name}: {transparent} of {occupied} bricks transparent; samples per ray {:.2} -> {:.2} \
         ({ratio:.2}); dE between the images: mean {:.5}, max {:.4}",
        off.mean_samples(),
        on.mean_samples(),
        de.mean,
        de.max
    );
    // The skipped intervals composite with alpha 0 exactly (see empty_space.rs), so the 8-bit
    // images are equal; Newton's warm start after a jump may move a spline sample within its
    // tolerance, far below one 8-bit step.
    assert_eq!(de.max, 0.0, "{name}: skipping changed the image");
    assert!(ratio <= 0.45, "{name}: {ratio:.2} of the samples");
    ratio
}

#[test]
fn skipping_keeps_the_image_with_fewer_samples() {
    let (scene, model, tf) = scene("case_d_hot_spots.toml");
    let Some(gpu) = Gpu::new() else { return };
    // The voxelizer the app and the CLI use (the CPU twin on a CPU adapter).
    let mut s = Setup::with_options(&gpu.ctx, model, Default::default());
    let view = View::with_size(&scene.camera, SIZE[0], SIZE[1]);
    let off_scene = without_skipping(&scene);
    let on = s.direct(&scene, &view, &tf);
    let off = s.direct(&off_scene, &view, &tf);
    assert_same_with_fewer_samples(&on, &off, "direct");
    for m in [Method::Voxelized, Method::ThinBoundaryAccurate] {
        let on = s.grid(&scene, &view, &tf, m, GRID);
        let off = s.grid(&off_scene, &view, &tf, m, GRID);
        assert_same_with_fewer_samples(&on, &off, &format!("{m:?}"));
    }
    // A clipping plane moves where segments start (the lattice starts on the cut face, with a
    // Newton sample there): still the same image.
    let cut = |sc: &Scene| {
        let mut c = sc.clone();
        c.render.clip_planes = vec![isovox::core::scene::ClipPlane {
            origin: [0.3, 0.0, 0.0],
            normal: [1.0, 0.3, 0.2],
        }];
        c.validate().unwrap();
        c
    };
    let on = s.direct(&cut(&scene), &view, &tf);
    let off = s.direct(&cut(&off_scene), &view, &tf);
    assert_same_with_fewer_samples(&on, &off, "direct, clipped");
}

#[test]
fn gpu_skipping_agrees_with_the_cpu_twin() {
    let (scene, model, tf) = scene("case_d_hot_spots.toml");
    let Some(gpu) = Gpu::new() else { return };
    let view = View::with_size(&scene.camera, 64, 48);
    let set = MarchSettings::direct(&scene.render, model.size());
    let frame = gpu.render(&model, &view, &set, &tf, scene.background);
    assert!(frame.empty_bricks.is_some());
    let cpu = isovox::core::raycast::render_cpu(
        &model,
        &tf,
        &view,
        &set,
        &isovox::core::intersect::IntersectOptions::reference(model.size()),
        scene.background,
        2,
    );
    let cpu_image = isovox_eval::RgbaImage {
        width: cpu.width,
        height: cpu.height,
        data: cpu.rgba.clone(),
    };
    let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu_image.to_srgb8()).unwrap();
    let cpu_mean = cpu.stats.iter().map(|s| s.samples as f64).sum::<f64>() / cpu.stats.len() as f64;
    eprintln!(
        "GPU vs CPU, both skipping: mean dE {:.4}, max {:.3}; samples per ray GPU {:.3}, CPU {cpu_mean:.3}",
        de.mean,
        de.max,
        frame.mean_samples()
    );
    assert!(
        de.mean < 1.0 && de.max < 5.0,
        "mean dE {}, max {}",
        de.mean,
        de.max
    );
    let rel = (frame.mean_samples() - cpu_mean).abs() / cpu_mean;
    assert!(
        rel < 0.05,
        "GPU and CPU samples differ by {:.1}%",
        100.0 * rel
    );
}

#[test]
fn no_skipping_where_nothing_can_be_skipped() {
    let Some(gpu) = Gpu::new() else { return };
    // Case D's rainbow is transparent only at the lowest value.
    let (rainbow, model, tf) = scene("case_d_multiblock.toml");
    let view = View::with_size(&rainbow.camera, 32, 24);
    let set = MarchSettings::direct(&rainbow.render, model.size());
    assert!(set.empty_space_skipping, "on by default");
    let f = gpu.render(&model, &view, &set, &tf, rainbow.background);
    assert_eq!(f.empty_bricks, None, "rainbow");
    // A cubic between two samples can leave their interval: no jumps.
    let (scene, model, tf) = scene("case_d_hot_spots.toml");
    let mut hermite = scene.clone();
    hermite.render.interpolation = ScalarInterpolation::CubicHermite;
    let set = MarchSettings::direct(&hermite.render, model.size());
    let f = gpu.render(&model, &view, &set, &tf, scene.background);
    assert_eq!(f.empty_bricks, None, "cubic Hermite");
    let set = MarchSettings::direct(&without_skipping(&scene).render, model.size());
    let f = gpu.render(&model, &view, &set, &tf, scene.background);
    assert_eq!(f.empty_bricks, None, "off");
    // A step over two bricks (0.069 here) leaves too little to jump over.
    let mut coarse = scene.clone();
    coarse.render.step = 0.25;
    let set = MarchSettings::direct(&coarse.render, model.size());
    let f = gpu.render(&model, &view, &set, &tf, scene.background);
    assert_eq!(f.empty_bricks, None, "step 0.25");
    coarse.render.step = 0.128;
    let set = MarchSettings::direct(&coarse.render, model.size());
    let f = gpu.render(&model, &view, &set, &tf, scene.background);
    assert!(f.empty_bricks.is_some(), "step 0.128");
}
