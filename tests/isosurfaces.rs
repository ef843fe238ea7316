//! Isosurfaces and slices on the adapter `GpuContext` finds (lavapipe in CI), through the render
//! facade:
//!
//! - on the four thesis cases and every file in `../shared/data`, two isosurfaces (one
//!   translucent in its own colour, one opaque in the transfer function's) with and without a
//!   slice through the model's centre: the GPU's direct method against its CPU f64 twin (the
//!   same settings) under the thesis gates (mean dE < 1, max dE < 5; on case C, whose narrow
//!   colour peaks take the volume alone past 5 in one pixel at 96x72, no pixel past 5 that the
//!   volume alone is not), no non-finite pixel, no truncated ray; and on the twisted bar against
//!   the CPU reference;
//! - the analytic sphere of `builtin::analytic` so small that both of a ray's crossings fall
//!   within one step: the GPU finds it in the same pixels as the CPU twin;
//! - a slice on a boundary face (the twisted bar's ends) drawn alike by the GPU and the twin;
//! - an isosurface and a slice that no ray meets leave the image bit for bit.
//!
//! The grid methods' surfaces are held to their CPU twin in tests/grid_twin.rs.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use glam::DVec3;
use isovox::core::Model;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Camera, Isosurface, Scene, Slice, TransferFunction};
use isovox::gpu::GpuError;
use isovox::gpu::raycast::Frame;
use isovox::{RenderParams, Renderer};
use isovox_eval::{DeltaE, delta_e_image};
use std::sync::Arc;

const SMALL: [u32; 2] = [96, 72];

#[test]
fn the_thesis_cases_with_isosurfaces_and_slices_meet_the_gates() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    for file in [
        "case_a_switchover.toml",
        "case_b_far.toml",
        "case_c_artifacts.toml",
        "case_d_multiblock.toml",
    ] {
        let (scene, model, tf) = scene(file);
        let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
        let plain =
            direct_against_twin(&gpu, &model, &view, &tf, &scene, &format!("{file}, plain")).1;
        for slice in [false, true] {
            let s = with_surfaces(&scene, &model, slice);
            let name = format!(
                "{file}, isosurfaces{}",
                if slice { " and a slice" } else { "" }
            );
            let de = direct_against_twin(&gpu, &model, &view, &tf, &s, &name).1;
            assert!(de.mean < 1.0, "{name}: mean dE {:.4}", de.mean);
            // Case C's narrow colour peaks magnify f32 rounding in a few pixels of the volume
            // alone: the surfaces must add no pixel above the gate of their own.
            let above = |d: &DeltaE| -> Vec<usize> {
                (0..d.values.len())
                    .filter(|&i| d.values[i] >= 5.0)
                    .collect()
            };
            let own: Vec<usize> = above(&de)
                .into_iter()
                .filter(|i| !above(&plain).contains(i))
                .collect();
            assert!(
                own.is_empty(),
                "{name}: pixels {own:?} above dE 5 that the volume alone is not"
            );
        }
    }
}

#[test]
fn the_twisted_bar_with_isosurfaces_and_a_slice_meets_the_gates_against_the_reference() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    for slice in [false, true] {
        let s = with_surfaces(&scene, &model, slice);
        let set = MarchSettings::direct(&s.render, model.size());
        let frame = gpu.render(&model, &view, &set, &tf, s.background);
        let reference = MarchSettings::reference(&s.render, model.size(), 0.5 * s.render.step);
        let cpu = cpu_render(&model, &view, &reference, &tf, s.background);
        let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
        let name = format!("twisted bar, slice {slice}, against the CPU reference");
        eprintln!("{name}: mean dE {:.4}, max {:.3}", de.mean, de.max);
        gates(&de, &name);
    }
}

#[test]
fn a_slice_on_a_boundary_face_is_drawn_alike_on_both_sides() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    // The twisted bar's end faces at z = -0.5 and 0.5, and an interior plane: a slice on a face
    // lies in the segments that face ends on either side of the hit's rounding.
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, 64, 48);
    for z in [-0.5, 0.5, 0.3] {
        let mut s = scene.clone();
        s.render.empty_space_skipping = false;
        s.render.slices = vec![Slice {
            origin: [0.0, 0.0, z],
            normal: [0.0, 0.0, 1.0],
        }];
        let de = direct_against_twin(&gpu, &model, &view, &tf, &s, &format!("slice at z = {z}")).1;
        assert!(de.max < 1.0, "slice at z = {z}: max dE {:.3}", de.max);
    }
}

#[test]
fn every_shared_file_with_isosurfaces_and_a_slice_meets_the_gates() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let Some(files) = shared_files() else { return };
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        // IFEM's result: its pressure field (the file holds 24).
        let opts = isovox::core::formats::LoadOptions {
            field_name: path
                .extension()
                .is_some_and(|e| e == "hdf5")
                .then(|| "p".to_string()),
            ..Default::default()
        };
        let model = isovox::core::formats::load_model(&path, &opts)
            .unwrap()
            .model;
        let mut scene = Scene::default_scene();
        scene.camera = Camera::fit(
            &model.bbox(),
            DVec3::new(0.6, -0.5, -1.0),
            DVec3::Y,
            45.0,
            SMALL,
        );
        let tf = scene.transfer_function(model.field_range()).unwrap();
        let view = View::new(&scene.camera);
        let s = with_surfaces(&scene, &model, true);
        gates(
            &direct_against_twin(&gpu, &model, &view, &tf, &s, &name).1,
            &name,
        );
    }
}

/// The pixels of `frame` that are not the background.
fn covered(rgba: &[[f32; 4]], background: [f32; 4]) -> usize {
    rgba.iter().filter(|c| **c != background).count()
}

#[test]
fn a_sphere_within_one_step_is_found_on_the_gpu() {
    use isovox::core::builtin::analytic::{SPHERE_CENTRE, sphere_level_set};
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let model = sphere_level_set(SPHERE_CENTRE);
    let c = DVec3::from_array(SPHERE_CENTRE);
    let camera = Camera {
        eye: (c + 0.61 * DVec3::new(0.3, 0.4, 1.0).normalize()).to_array(),
        target: SPHERE_CENTRE,
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 3.0,
        resolution: [64, 48],
        near: 0.01,
        far: 10.0,
    };
    let view = View::new(&camera);
    let mut scene = Scene::default_scene();
    scene.render.step = 0.02;
    scene.render.isosurfaces = vec![Isosurface::at(0.004 * 0.004)];
    // Transparent: the isosurface alone.
    let tf =
        TransferFunction::from_pairs(&[(0.0, [0.5, 0.5, 0.5, 0.0]), (1.0, [0.5, 0.5, 0.5, 0.0])])
            .unwrap();
    let set = MarchSettings::direct(&scene.render, model.size());
    let frame = gpu.render(&model, &view, &set, &tf, scene.background);
    let cpu = cpu_render(&model, &view, &set, &tf, scene.background);
    let (g, c) = (
        covered(&frame.rgba, scene.background),
        covered(&cpu.data, scene.background),
    );
    let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
    eprintln!(
        "thin sphere: {g} pixels on the GPU, {c} on the CPU twin; mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(c >= 60, "the CPU twin shows {c} pixels");
    assert!(g.abs_diff(c) <= 2, "GPU {g} pixels, CPU {c}");
    gates(&de, "thin sphere");
}

/// The facade's frame of `s` (direct method) on a renderer of its own.
fn frame(gpu: &Gpu, model: &Model, s: &Scene) -> Result<Frame, GpuError> {
    let mut renderer = Renderer::new(&gpu.ctx, Arc::new(model.clone())).unwrap();
    let params = RenderParams::from_scene(s, model, SMALL).unwrap();
    renderer.render(&params).map(|r| r.frame)
}

#[test]
fn surfaces_no_ray_meets_leave_the_image_bit_for_bit() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let (mut scene, model, _) = scene("twisted_bar.toml");
    // Skipping is off with surfaces (one can lie in a brick the volume leaves empty).
    scene.render.empty_space_skipping = false;
    let plain = frame(&gpu, &model, &scene).unwrap();
    let (_, hi) = model.field_range().unwrap();
    let mut s = scene.clone();
    s.render.isosurfaces = vec![Isosurface::at(hi + 1.0)];
    s.render.slices = vec![Slice {
        origin: [0.0, 0.0, 5.0],
        normal: [0.0, 0.0, 1.0],
    }];
    let with = frame(&gpu, &model, &s).unwrap();
    assert_eq!(with.rgba, plain.rgba);
    // And one that the rays do meet changes it.
    let met = frame(&gpu, &model, &with_surfaces(&scene, &model, true)).unwrap();
    let changed = met
        .rgba
        .iter()
        .zip(&plain.rgba)
        .filter(|(a, b)| a != b)
        .count();
    eprintln!("{changed} pixels change with the isosurfaces and the slice");
    assert!(changed > 300, "{changed} pixels changed");
}
