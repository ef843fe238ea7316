//! Level of detail on the adapter `GpuContext` finds (lavapipe in CI), small images and grids.
//!
//! - Where the geometric criterion never holds (a coarse grid: V_d larger than every pixel
//!   footprint), every hybrid and the hierarchy give the direct method's image; where it always
//!   holds (far away), hybrid direct/thin gives thin and hybrid direct/thick gives thick.
//! - On a trivial geometry (identity map, linear field: thesis 4.4, the control case) every method
//!   agrees with direct within the dE gates.
//! - The thin method's artifact (Case C) is reproduced: thick has a lower max dE than thin against
//!   the CPU reference.
//! - Switching method or transfer function never re-voxelizes; changing the grid resolution does.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::RenderParams;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Camera, Method, Scene};
use isovox::core::voxel::GridSpec;
use isovox::core::{Block, KnotVector, Model, SplineVolume};
use isovox::gpu::raycast::Frame;
use isovox_eval::delta_e_image;

const ALL_GRID: [Method; 7] = [
    Method::Voxelized,
    Method::ThinBoundaryAccurate,
    Method::ThickBoundaryAccurate,
    Method::HybridDirectThin,
    Method::HybridDirectThick,
    Method::HybridDirectVoxelized,
    Method::LodHierarchy,
];

fn de(a: &Frame, b: &Frame) -> isovox_eval::DeltaE {
    delta_e_image(&frame_image(a).to_srgb8(), &frame_image(b).to_srgb8()).unwrap()
}

/// The camera moved `factor` times further from its target (the model shrinks on screen, each
/// pixel's footprint grows `factor` times).
fn far(camera: &Camera, factor: f64) -> Camera {
    let eye = glam::DVec3::from_array(camera.eye);
    let target = glam::DVec3::from_array(camera.target);
    let mut c = camera.clone();
    c.eye = (target + (eye - target) * factor).to_array();
    c.near = camera.near * factor;
    c.far = camera.far * factor;
    c
}

#[test]
fn hybrids_follow_the_criterion_at_its_extremes() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("case_a_switchover.toml");
    let mut s = Setup::new(&gpu.ctx, model);
    // Never: a 6x6x24 grid (V_d about 0.075) against pixel radii below 0.01.
    let view = View::with_size(&scene.camera, 96, 72);
    let direct = s.direct(&scene, &view, &tf);
    // The plan decides "never" for the frame: no grid is built.
    for m in [
        Method::LodHierarchy,
        Method::HybridDirectThin,
        Method::HybridDirectThick,
        Method::HybridDirectVoxelized,
    ] {
        let f = s.grid(&scene, &view, &tf, m, [6, 6, 24]);
        assert_eq!(
            f.stats.iter().map(|st| st[2]).sum::<u32>(),
            0,
            "{m:?}: grid samples where the criterion never holds"
        );
        let d = de(&f, &direct);
        eprintln!("never: {m:?} vs direct: max dE {:.4}", d.max);
        assert!(
            d.max < 0.5,
            "{m:?} differs from direct (max dE {}) though it never used the grid",
            d.max
        );
    }
    // Always: 7.5 times further, about 16 from the bar (the pixel radius grows 7.5 times, above
    // V_d = 0.039 of the 12x12x48 grid).
    let view = View::with_size(&far(&scene.camera, 7.5), 96, 72);
    for (hybrid, plain) in [
        (Method::HybridDirectThin, Method::ThinBoundaryAccurate),
        (Method::HybridDirectThick, Method::ThickBoundaryAccurate),
    ] {
        let h = s.grid(&scene, &view, &tf, hybrid, [12, 12, 48]);
        let p = s.grid(&scene, &view, &tf, plain, [12, 12, 48]);
        assert!(
            h.stats.iter().map(|st| st[2]).sum::<u32>() > 0,
            "{hybrid:?}: no grid samples far away"
        );
        let d = de(&h, &p);
        eprintln!("always: {hybrid:?} vs {plain:?}: max dE {:.4}", d.max);
        assert!(
            d.max < 0.5,
            "{hybrid:?} differs from {plain:?} (max dE {}) though the criterion always held",
            d.max
        );
    }
    // The hierarchy far away climbs to coarser mip levels (level l >= 2 is mip l - 1): 5x
    // further the pixel radius (about 0.06) exceeds V_d of mip 1 of a 24x24x96 grid (0.039).
    let view = View::with_size(&far(&scene.camera, 5.0), 96, 72);
    let lod = s.grid(&scene, &view, &tf, Method::LodHierarchy, [24, 24, 96]);
    let tot = |f: &Frame, k: usize| f.stats.iter().map(|st| st[k] as u64).sum::<u64>();
    eprintln!(
        "far (5x): LOD coarsest level used {}; samples {}, spline {}, grid {}",
        lod.max_level(),
        tot(&lod, 0),
        tot(&lod, 1),
        tot(&lod, 2)
    );
    assert!(
        lod.max_level() >= 2,
        "the hierarchy never left the full grid far away (level {})",
        lod.max_level()
    );
    // Grids built: none at 6x6x24 (the criterion never holds there, so every method is the
    // direct one); 12x12x48 with one level (the hybrids and thin/thick need no more) with the
    // layer (hybrid direct/thin, then thin) and without (direct/thick, then thick); 24x24x96
    // with the levels the far camera can select. No method rebuilt a grid of its kind.
    assert_eq!(s.builds(), 3, "voxelizations");
}

#[test]
fn every_method_agrees_with_direct_on_the_control_case() {
    let Some(gpu) = Gpu::new() else { return };
    // Identity map on [0, 1]^3, linear field rho = x + y + z (trilinear reconstruction is exact).
    let k = || KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap();
    let mut coefs = Vec::new();
    let mut field = Vec::new();
    for kk in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                coefs.extend([i as f64, j as f64, kk as f64]);
                field.push((i + j + kk) as f64);
            }
        }
    }
    let geo = SplineVolume::new([k(), k(), k()], 3, coefs, None).unwrap();
    let f = SplineVolume::new([k(), k(), k()], 1, field, None).unwrap();
    let model = Model {
        blocks: vec![Block::new("cube", geo, Some(f)).unwrap()],
        field_name: Some("x+y+z".into()),
        vector_name: None,
        derived: None,
    };
    let mut scene = Scene::default_scene();
    scene.camera = Camera::fit(
        &model.bbox(),
        glam::DVec3::new(-1.0, -0.7, -0.5),
        glam::DVec3::Z,
        30.0,
        [64, 48],
    );
    scene.render.step = 0.02;
    scene.render.standard_length = 0.1;
    let tf = scene.transfer_function(model.field_range()).unwrap();
    let mut s = Setup::new(&gpu.ctx, model);
    let view = View::new(&scene.camera);
    let direct = s.direct(&scene, &view, &tf);
    check_phases(&gpu, &direct, "direct", true, false);
    for m in ALL_GRID {
        // The voxelized method starts and ends half a voxel inside the boundary (a sample there
        // touches the invalid border), which at grazing corners costs more than the max gate at
        // 64^3: it gets 128^3. The others meet the boundary on the spline.
        let res = if m == Method::Voxelized || m == Method::HybridDirectVoxelized {
            [128; 3]
        } else {
            [64; 3]
        };
        let f = s.grid(&scene, &view, &tf, m, res);
        match m {
            Method::Voxelized => check_phases(&gpu, &f, "voxelized", false, false),
            Method::ThinBoundaryAccurate => check_phases(&gpu, &f, "thin", true, true),
            Method::ThickBoundaryAccurate => check_phases(&gpu, &f, "thick", true, false),
            _ => {}
        }
        let d = de(&f, &direct);
        eprintln!(
            "control case: {m:?} vs direct: mean dE {:.3}, max {:.3}",
            d.mean, d.max
        );
        assert!(
            d.mean < 1.0 && d.max < 5.0,
            "{m:?}: mean dE {}, max {} against direct on the control case",
            d.mean,
            d.max
        );
    }
    // Only thin and hybrid direct/thin take a grid with the boundary layer: with it the voxelized
    // methods' model would grow by a voxel, and thick's spline samples would silently go.
    // The facade never builds such a grid for them, so the ray-caster is asked directly.
    let (set, io) = s.settings(&scene);
    let layered = GridSpec::for_model(s.model(), [16; 3]).with_boundary_layer(true);
    let (ctx, gm, rc) = (
        s.renderer.context(),
        s.renderer.gpu_model(),
        s.renderer.raycaster(),
    );
    let vox = isovox::gpu::voxelize::Voxelizer::new(ctx, gm).unwrap();
    let mut cache = isovox::gpu::voxelize::GridCache::default();
    let g = cache.get(ctx, gm, &vox, &layered, 1, &mut |_| {}).unwrap();
    for m in ALL_GRID {
        let r = rc.render_grid(
            ctx,
            gm,
            g,
            m,
            &view,
            &set,
            &io,
            &tf,
            scene.background,
            &mut |_| {},
        );
        match r {
            Err(e) => assert!(
                !m.takes_boundary_layer() && e.to_string().contains("boundary layer"),
                "{m:?}: {e}"
            ),
            Ok(_) => assert!(
                m.takes_boundary_layer(),
                "{m:?} rendered with a grid with the boundary layer, which it does not take"
            ),
        }
    }
}

/// A frame's GPU time by phase: present exactly when the adapter has timestamps, with pass 1 only where the method intersects the boundary and
/// `segment_fields` only where its march takes nothing else from the spline (thin).
fn check_phases(gpu: &Gpu, f: &Frame, what: &str, intersects: bool, boundary_fields: bool) {
    let Some(p) = f.gpu_passes else {
        assert!(
            !gpu.ctx.features.timestamps && f.gpu_seconds.is_none(),
            "{what}: no phases though the adapter has timestamps"
        );
        return;
    };
    // Together within the frame's wall time (which adds set-up and readback).
    assert!(
        p.total() <= f.seconds,
        "{what}: phases {p:?} past the frame's wall time {} s",
        f.seconds
    );
    assert!(p.march > 0.0, "{what}: {p:?}");
    assert_eq!(p.intersections > 0.0, intersects, "{what}: {p:?}");
    assert_eq!(p.boundary_fields > 0.0, boundary_fields, "{what}: {p:?}");
}

/// Thesis 5.2.1 and what the boundary layer changes. Without the layer (the thesis' grid) thin
/// skips the samples whose voxels reach outside the model and thick takes the spline there, so
/// thick beats thin on case C. With the layer those samples of thin have grid data (the field's
/// first-order extension), and most of thin's artifact is gone; thick does not take the layer
/// (the spline is the more accurate of the two), so the setting leaves its image as it was.
#[test]
fn thick_reduces_the_thin_artifact_of_case_c_and_the_boundary_layer_removes_most_of_it() {
    let Some(gpu) = Gpu::new() else { return };
    let (mut scene, model, tf) = scene("case_c_artifacts.toml");
    let view = View::with_size(&scene.camera, 96, 72);
    let mut s = Setup::new(&gpu.ctx, model);
    // The GPU reference (thesis 5.3: half the step, 40 supersampling steps, tight Newton): a
    // silhouette pixel that f32 decides differently from f64 then counts against neither method.
    let size = s.model().size();
    let reference_params = RenderParams::new(
        s.model(),
        view,
        MarchSettings::reference(&scene.render, size, 0.5 * scene.render.step),
        tf.clone(),
        scene.background,
    );
    let reference = frame_image(&s.renderer.render(&reference_params).unwrap().frame);
    let r = reference.to_srgb8();
    let mut run = |scene: &Scene, m: Method| {
        let f = s.grid(scene, &view, &tf, m, [24, 24, 96]);
        let img = frame_image(&f).to_srgb8();
        (delta_e_image(&img, &r).unwrap(), img)
    };
    assert!(scene.render.boundary_layer, "the layer is the default");
    let (thin_layer, _) = run(&scene, Method::ThinBoundaryAccurate);
    let (_, thick_layer_setting) = run(&scene, Method::ThickBoundaryAccurate);
    scene.render.boundary_layer = false;
    let (thin, _) = run(&scene, Method::ThinBoundaryAccurate);
    let (thick, thick_img) = run(&scene, Method::ThickBoundaryAccurate);
    eprintln!(
        "case C vs reference, max / mean dE: thin {:.2} / {:.3}, thick {:.2} / {:.3}; thin with the layer {:.2} / {:.3}",
        thin.max, thin.mean, thick.max, thick.mean, thin_layer.max, thin_layer.mean
    );
    assert!(
        thick.max < thin.max,
        "without the layer thick (max dE {}) should beat thin (max dE {}) on case C",
        thick.max,
        thin.max
    );
    // Measured: max 37.7 -> 11.9, mean 0.737 -> 0.375 (thick: 8.0, 0.341).
    assert!(
        thin_layer.max < 0.5 * thin.max && thin_layer.mean < 0.75 * thin.mean,
        "the layer should remove most of thin's artifact: max dE {} -> {}, mean {} -> {}",
        thin.max,
        thin_layer.max,
        thin.mean,
        thin_layer.mean
    );
    assert!(
        thick_layer_setting == thick_img,
        "thick's image depends on the boundary-layer setting, which it does not take"
    );
    assert_eq!(
        s.builds(),
        2,
        "one grid with the layer (thin) and one without (thick, then thin and thick again)"
    );
}

/// The per-frame decision of the criterion (`Method::plan` / `specialised`: the bounds of the
/// pixel radius over the model's box) gives exactly the image and statistics of the per-sample
/// test, where it decides "never" (the direct method's kernel, no grid) and "always" (thin or
/// thick), and it leaves the switchover case to the per-sample test.
#[test]
fn per_frame_criterion_decisions_match_the_per_sample_test() {
    use isovox::core::voxel::GridSpec;
    let (scene, model, tf) = scene("case_a_switchover.toml");
    let Some(gpu) = Gpu::new() else { return };
    let mut s = Setup::new(&gpu.ctx, model);
    let radius = |s: &Setup, v: &View| {
        s.renderer
            .gpu_model()
            .faces
            .as_ref()
            .unwrap()
            .radius_bounds(v)
    };
    // The switchover camera with the scene's 256^3 grid: decided per sample.
    let full = View::new(&scene.camera);
    let spec = GridSpec::for_model(s.model(), [256; 3]);
    for m in [Method::HybridDirectThin, Method::LodHierarchy] {
        assert_eq!(
            m.plan(radius(&s, &full), &spec).0,
            m,
            "{m:?} at the switchover"
        );
    }
    let never = View::with_size(&scene.camera, 96, 72);
    let always = View::with_size(&far(&scene.camera, 7.5), 96, 72);
    let cases = [
        (&never, Method::HybridDirectThin, [6, 6, 24], Method::Direct),
        (
            &never,
            Method::HybridDirectThick,
            [6, 6, 24],
            Method::Direct,
        ),
        (
            &never,
            Method::HybridDirectVoxelized,
            [6, 6, 24],
            Method::Direct,
        ),
        (&never, Method::LodHierarchy, [6, 6, 24], Method::Direct),
        (
            &always,
            Method::HybridDirectThin,
            [12, 12, 48],
            Method::ThinBoundaryAccurate,
        ),
        (
            &always,
            Method::HybridDirectThick,
            [12, 12, 48],
            Method::ThickBoundaryAccurate,
        ),
    ];
    for (view, m, res, expect) in cases {
        let spec = GridSpec::for_model(s.model(), res);
        let (run, levels) = m.plan(radius(&s, view), &spec);
        assert_eq!(run, expect, "{m:?} at {res:?}");
        assert_eq!(
            levels == 0,
            expect == Method::Direct,
            "{m:?}: {levels} levels planned"
        );
        s.renderer.set_specialise(true);
        let fast = s.grid(&scene, view, &tf, m, res);
        s.renderer.set_specialise(false);
        let per_sample = s.grid(&scene, view, &tf, m, res);
        s.renderer.set_specialise(true);
        assert!(
            fast.rgba == per_sample.rgba && fast.stats == per_sample.stats,
            "{m:?} at {res:?}: the specialised frame ({expect:?}) differs from the per-sample test"
        );
        assert_eq!(fast.truncated_pixels + fast.unpaired, 0);
    }
}

#[test]
fn per_block_criterion_decisions_match_the_per_sample_test() {
    // Case D's 22-block part at 48x36 with a 112x56x80 grid (V_d 0.034): the nearest blocks never
    // meet the criterion, the farthest always do, the rest straddle it. A hybrid takes the
    // spline or the grid for a whole block where its bounds decide it and tests per sample only
    // in the straddling blocks: the same image, bit for bit, as testing every sample.
    use isovox::gpu::raycast::BlockCriterion;
    let (scene, model, tf) = scene("case_d_multiblock.toml");
    let Some(gpu) = Gpu::new() else { return };
    // The voxelizer the app and the CLI use (the CPU twin on a CPU adapter).
    let mut s = Setup::with_options(&gpu.ctx, model, Default::default());
    let view = View::with_size(&scene.camera, 48, 36);
    let res = [112, 56, 80];
    let spec = GridSpec::for_model(s.model(), res);
    let faces = s.renderer.grid_model().unwrap().faces.as_ref().unwrap();
    let m = Method::HybridDirectThin;
    // Mixed for the frame, so the frame is no specialised method.
    assert_eq!(m.plan(faces.radius_bounds(&view), &spec).0, m);
    let decided = m.block_criteria(&faces.block_radius_bounds(&view), spec.voxel_diagonal(0));
    let count = |k| decided.iter().filter(|&&c| c == k).count() as u32;
    let expect = [
        count(BlockCriterion::PerSample),
        count(BlockCriterion::Grid),
        count(BlockCriterion::Spline),
    ];
    assert!(
        expect.iter().all(|&c| c > 0),
        "per sample, grid, spline blocks: {expect:?}"
    );
    for m in [Method::HybridDirectThin, Method::HybridDirectThick] {
        s.renderer.set_specialise(true);
        let per_block = s.grid(&scene, &view, &tf, m, res);
        s.renderer.set_specialise(false);
        let per_sample = s.grid(&scene, &view, &tf, m, res);
        s.renderer.set_specialise(true);
        eprintln!(
            "{m:?}: blocks per sample/grid/spline {:?}; {} grid samples of {}",
            per_block.block_criteria,
            per_block.stats.iter().map(|s| s[2]).sum::<u32>(),
            per_block.stats.iter().map(|s| s[0]).sum::<u32>()
        );
        assert_eq!(per_block.block_criteria, expect, "{m:?}");
        assert_eq!(per_sample.block_criteria, [22, 0, 0], "{m:?}");
        assert!(
            per_block.rgba == per_sample.rgba && per_block.stats == per_sample.stats,
            "{m:?}: deciding per block changed the image"
        );
        // Both sources are used, so the test sees the decision at work.
        assert!(per_block.stats.iter().any(|s| s[2] > 0));
        assert_eq!(per_block.truncated_pixels + per_block.unpaired, 0);
    }
}

#[test]
fn trilinear_by_hand_matches_the_sampler() {
    // The fallback for adapters without FLOAT32_FILTERABLE: eight texel loads with the same
    // weights as the sampler's trilinear filter (and the border as invalid).
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, 64, 48);
    let mut s = Setup::new(&gpu.ctx, model);
    let hw = s.grid(
        &scene,
        &view,
        &tf,
        Method::ThinBoundaryAccurate,
        [16, 16, 64],
    );
    s.renderer.set_manual_filtering(true);
    let by_hand = s.grid(
        &scene,
        &view,
        &tf,
        Method::ThinBoundaryAccurate,
        [16, 16, 64],
    );
    let d = de(&hw, &by_hand);
    eprintln!(
        "trilinear by hand vs sampler: mean dE {:.4}, max {:.4}",
        d.mean, d.max
    );
    assert!(
        d.mean < 0.05 && d.max < 1.0,
        "mean dE {}, max {}",
        d.mean,
        d.max
    );
    assert_eq!(s.builds(), 1);
}
