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
