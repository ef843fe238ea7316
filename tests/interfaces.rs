//! Models of many conforming blocks: pass 1 on the boundary alone and the march across
//! interfaces ([`isovox::core::topology`]), on the adapter `GpuContext` finds (lavapipe in CI).
//!
//! - The twisted beam as 128 one-element blocks and as one block with the same elements (the
//!   same functions): no overflowed pixel, no unpaired hit, and their GPU images within the
//!   thesis gates (mean dE < 1, max dE < 5) of each other and of the CPU f64 render of the
//!   blocked beam.
//! - Case D's part with pass 1 on every face (`boundary_only = false`, segments per block) and
//!   on the boundary alone: the same image within the gates.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::intersect::IntersectOptions;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::Scene;
use isovox::gpu::raycast::f32_settings;
use isovox::{RenderParams, Renderer};
use isovox_eval::delta_e_image;
use std::sync::Arc;

const SIZE: [u32; 2] = [96, 72];

/// The direct method's frame of `model` under `scene`'s camera and transfer function.
fn render(
    gpu: &Gpu,
    scene: &Scene,
    model: &isovox::core::Model,
    boundary_only: bool,
) -> isovox::gpu::raycast::Frame {
    let mut renderer = Renderer::new(&gpu.ctx, Arc::new(model.clone())).unwrap();
    let mut params = RenderParams::from_scene(scene, model, SIZE).unwrap();
    params.intersect.boundary_only = boundary_only;
    let frame = renderer.render(&params).unwrap().frame;
    assert_eq!(frame.non_finite(), 0);
    frame
}

#[test]
fn a_blocked_beam_renders_as_its_one_block_twin() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, _, _) = scene("twisted_bar.toml");
    let one = isovox::core::builtin::resolve("twisted_beam_4x4x8").unwrap();
    let blocks = isovox::core::builtin::resolve("twisted_beam_4x4x8_blocks").unwrap();
    assert_eq!((one.blocks.len(), blocks.blocks.len()), (1, 128));
    let a = render(&gpu, &scene, &one, true);
    let b = render(&gpu, &scene, &blocks, true);
    for (name, f) in [("one block", &a), ("128 blocks", &b)] {
        assert_eq!(f.overflow_pixels, 0, "{name}: overflowed pixels");
        assert_eq!(f.unpaired, 0, "{name}: unpaired hits");
        assert_eq!(f.truncated_pixels, 0, "{name}: truncated rays");
    }
    let de = delta_e_image(&frame_image(&a).to_srgb8(), &frame_image(&b).to_srgb8()).unwrap();
    eprintln!(
        "128 blocks vs one block: mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(de.passes(1.0, 5.0), "mean {} max {}", de.mean, de.max);
    // The CPU f64 render of the blocked beam with the same (f32-level) settings.
    let tf = scene.transfer_function(blocks.field_range()).unwrap();
    let view = View::with_size(&scene.camera, SIZE[0], SIZE[1]);
    let size = blocks.size();
    let (set, _) = f32_settings(
        &MarchSettings::direct(&scene.render, size),
        &IntersectOptions::reference(size),
        size,
    );
    let cpu = cpu_render(&blocks, &view, &set, &tf, scene.background);
    let de = delta_e_image(&frame_image(&b).to_srgb8(), &cpu.to_srgb8()).unwrap();
    eprintln!(
        "128 blocks, GPU vs CPU: mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(de.passes(1.0, 5.0), "mean {} max {}", de.mean, de.max);
}

#[test]
fn boundary_only_and_every_face_give_the_same_image() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, _) = scene("case_d_multiblock.toml");
    let all = render(&gpu, &scene, &model, false);
    let boundary = render(&gpu, &scene, &model, true);
    assert_eq!(boundary.overflow_pixels, 0);
    let de = delta_e_image(
        &frame_image(&all).to_srgb8(),
        &frame_image(&boundary).to_srgb8(),
    )
    .unwrap();
    eprintln!(
        "case D, boundary only vs every face: mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(de.passes(1.0, 5.0), "mean {} max {}", de.mean, de.max);
}

/// Set-up follows the boundary: the 128-block beam uploads exactly the sub-patches of its
/// one-block twin (its boundary faces are the twin's, element by element) until a grid frame
/// asks for every face, which adds them as a second face set without a second copy of the model.
#[test]
fn the_direct_method_uploads_the_boundary_faces_alone() {
    use isovox::core::scene::Method;
    let Some(gpu) = Gpu::new() else { return };
    let one = isovox::core::builtin::resolve("twisted_beam_4x4x8").unwrap();
    let blocks = isovox::core::builtin::resolve("twisted_beam_4x4x8_blocks").unwrap();
    let sub_patches = |r: &Renderer| r.gpu_model().faces.as_ref().unwrap().packed.patches.len();
    let twin = Renderer::new(&gpu.ctx, Arc::new(one)).unwrap();
    let mut split = Renderer::new(&gpu.ctx, Arc::new(blocks.clone())).unwrap();
    assert_eq!(sub_patches(&split), sub_patches(&twin));
    let direct = split.model_device_bytes();
    let (scene, _, _) = scene("twisted_bar.toml");
    let params = RenderParams::from_scene(&scene, &blocks, [32, 24])
        .unwrap()
        .with_method(Method::ThinBoundaryAccurate)
        .with_grid_resolution([8, 8, 16]);
    split.render(&params).unwrap();
    let every = split.grid_model().unwrap();
    let every_faces = every.faces.as_ref().unwrap();
    let (all_faces, every_face_bytes) =
        (every_faces.packed.patches.len(), every_faces.device_bytes());
    let after = split.model_device_bytes();
    eprintln!(
        "128 blocks: {} boundary sub-patches, {all_faces} in all; model memory {direct} bytes for the direct method, {after} after a grid frame",
        sub_patches(&split),
    );
    assert!(all_faces > sub_patches(&split));
    assert_eq!(
        after,
        direct + every_face_bytes,
        "the second face set copied more than its faces"
    );
}
