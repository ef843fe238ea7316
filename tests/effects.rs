//! Scene effects on the adapter `GpuContext` finds (lavapipe in CI), small images: clipping planes
//! (`render.clip_plane`) and shading (`render.shading`).
//!
//! - A cut through the twisted bar, and two cuts at once, rendered on the GPU agree with the CPU
//!   f64 reference of the same clip under the thesis gates (mean dE < 1, max dE < 5), and the cut
//!   changes the image (the cut face shows the field inside).
//! - A plane that keeps everything gives the unclipped image bit for bit; one that removes
//!   everything gives the background exactly.
//! - The grid methods cut the same way: thick boundary accurate and hybrid direct/thick against
//!   the direct method with the same planes.
//! - Shading (exact spline gradient) on the GPU agrees with the CPU f64 reference, alone and on
//!   a cut face, and changes the image; the grid's central-difference gradient (thick boundary
//!   accurate) stays within the gates of the spline's.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::Model;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{ClipPlane, Method, Scene, TransferFunction};
use isovox::gpu::raycast::Frame;
use isovox_eval::delta_e_image;

const SMALL: [u32; 2] = [96, 72];

/// The bar (z in [-0.5, 0.5]) cut at z = 0.1, the top removed: the eye (z = 0.32) looks onto the
/// cut face.
fn top_cut() -> ClipPlane {
    ClipPlane {
        origin: [0.0, 0.0, 0.1],
        normal: [0.0, 0.0, 1.0],
    }
}

/// An oblique cut along the bar, removing the side facing +x (unnormalised normal on purpose).
fn side_cut() -> ClipPlane {
    ClipPlane {
        origin: [0.03, 0.0, 0.0],
        normal: [2.0, 0.4, 0.0],
    }
}

fn with_clip(scene: &Scene, planes: &[ClipPlane]) -> Scene {
    let mut s = scene.clone();
    s.render.clip_planes = planes.to_vec();
    s.validate().unwrap();
    s
}

/// The direct method of scene `s` on the GPU (its clipping planes and shading included).
fn direct(gpu: &Gpu, model: &Model, view: &View, tf: &TransferFunction, s: &Scene) -> Frame {
    let set = MarchSettings::direct(&s.render, model.size());
    gpu.render(model, view, &set, tf, s.background)
}

/// The direct method of scene `s` on the GPU, held to the CPU f64 reference of the same scene
/// (half the step, 40 supersampling steps, tight Newton) under the thesis gates (mean dE < 1,
/// max dE < 5); no non-finite pixel, no truncated ray.
fn gpu_direct_within_the_gates(
    gpu: &Gpu,
    model: &Model,
    view: &View,
    tf: &TransferFunction,
    s: &Scene,
    name: &str,
) -> Frame {
    let size = model.size();
    let frame = direct(gpu, model, view, tf, s);
    assert_eq!(frame.non_finite(), 0, "{name}: non-finite pixels");
    assert_eq!(frame.truncated_pixels, 0, "{name}: truncated rays");
    let reference = MarchSettings::reference(&s.render, size, 0.5 * s.render.step);
    let cpu = cpu_render(model, view, &reference, tf, s.background);
    let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
    eprintln!(
        "{name}: GPU direct vs CPU reference: mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(
        de.mean < 1.0 && de.max < 5.0,
        "{name}: mean dE {}, max {}",
        de.mean,
        de.max
    );
    frame
}

/// Asserts that the effect is visible: `a` and `b` differ by dE > 5 on more than 2% of the
/// pixels.
fn assert_visible(a: &Frame, b: &Frame, name: &str) {
    let d = delta_e_image(&frame_image(a).to_srgb8(), &frame_image(b).to_srgb8()).unwrap();
    let changed = d.values.iter().filter(|v| **v > 5.0).count();
    eprintln!("{name}: {changed} pixels changed by dE > 5");
    assert!(
        changed > d.values.len() / 50,
        "{name}: only {changed} pixels changed"
    );
}

#[test]
fn clipped_gpu_images_agree_with_the_cpu_reference() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let size = model.size();
    let plain = direct(&gpu, &model, &view, &tf, &scene);
    for (name, planes) in [
        ("top cut", vec![top_cut()]),
        ("top and side cuts", vec![top_cut(), side_cut()]),
    ] {
        let s = with_clip(&scene, &planes);
        assert_eq!(
            MarchSettings::direct(&s.render, size).clip.count as usize,
            planes.len()
        );
        let frame = gpu_direct_within_the_gates(&gpu, &model, &view, &tf, &s, name);
        // The cut face shows the inside: the image differs from the whole bar.
        assert_visible(&frame, &plain, name);
    }
}

#[test]
fn planes_keeping_everything_or_nothing() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let plain = direct(&gpu, &model, &view, &tf, &scene);
    // The whole bar lies on the kept side (z <= 3): the same image, bit for bit.
    let keep = with_clip(
        &scene,
        &[ClipPlane {
            origin: [0.0, 0.0, 3.0],
            normal: [0.0, 0.0, 1.0],
        }],
    );
    let kept = direct(&gpu, &model, &view, &tf, &keep);
    assert!(kept.rgba == plain.rgba && kept.stats == plain.stats);
    // Everything removed (z >= -3 is cut away): the background exactly, no samples.
    let none = with_clip(
        &scene,
        &[ClipPlane {
            origin: [0.0, 0.0, -3.0],
            normal: [0.0, 0.0, 1.0],
        }],
    );
    let empty = direct(&gpu, &model, &view, &tf, &none);
    assert!(empty.rgba.iter().all(|c| *c == none.background));
    assert_eq!(empty.stats.iter().map(|s| s[0]).sum::<u32>(), 0);
}

#[test]
fn grid_methods_cut_like_the_direct_method() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let s = with_clip(&scene, &[top_cut(), side_cut()]);
    let view = View::with_size(&s.camera, SMALL[0], SMALL[1]);
    let mut setup = Setup::new(&gpu.ctx, model);
    let direct = setup.direct(&s, &view, &tf);
    for m in [Method::ThickBoundaryAccurate, Method::HybridDirectThick] {
        let f = setup.grid(&s, &view, &tf, m, [48, 48, 160]);
        assert_eq!(f.non_finite(), 0);
        let de = delta_e_image(
            &frame_image(&f).to_srgb8(),
            &frame_image(&direct).to_srgb8(),
        )
        .unwrap();
        eprintln!(
            "{m:?} vs direct, both clipped: mean dE {:.4}, max {:.3}",
            de.mean, de.max
        );
        assert!(
            de.mean < 1.0 && de.max < 5.0,
            "{m:?}: mean dE {}, max {}",
            de.mean,
            de.max
        );
    }
}

fn shaded(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.render.shading = Some(Default::default());
    s.validate().unwrap();
    s
}

#[test]
fn shaded_gpu_images_agree_with_the_cpu_reference() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let plain = direct(&gpu, &model, &view, &tf, &scene);
    for (name, s) in [
        ("shaded", shaded(&scene)),
        ("shaded, cut", shaded(&with_clip(&scene, &[top_cut()]))),
    ] {
        let frame = gpu_direct_within_the_gates(&gpu, &model, &view, &tf, &s, name);
        assert_visible(&frame, &plain, name);
    }
}

#[test]
fn grid_gradients_shade_like_the_spline() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let s = shaded(&scene);
    let view = View::with_size(&s.camera, SMALL[0], SMALL[1]);
    let mut setup = Setup::new(&gpu.ctx, model);
    let direct = setup.direct(&s, &view, &tf);
    let f = setup.grid(&s, &view, &tf, Method::ThickBoundaryAccurate, [64, 64, 224]);
    assert_eq!(f.non_finite(), 0);
    assert!(
        f.stats.iter().map(|st| st[2]).sum::<u32>() > 0,
        "no grid samples"
    );
    let de = delta_e_image(
        &frame_image(&f).to_srgb8(),
        &frame_image(&direct).to_srgb8(),
    )
    .unwrap();
    eprintln!(
        "shaded thick (grid gradients) vs shaded direct (spline gradients): mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(
        de.mean < 1.0 && de.max < 5.0,
        "mean dE {}, max {}",
        de.mean,
        de.max
    );
}
