//! Voxel-grid sampling and the grid methods' CPU march (`raycast::grid_sample`,
//! `raycast::grid_march`), in f64 on the CPU grid.
//!
//! - Trilinear interpolation of an affine field is exact (voxel values chosen exactly
//!   representable in f32), at level 0 and at a mip level (averages of an affine field are
//!   affine); so is the gradient by differences, central and one-sided.
//! - Validity: a sample is valid only where every voxel it touches is (weights of invalid voxels
//!   below 1e-4 are tolerated, the GPU's threshold); outside the grid box and within half a voxel
//!   of its faces (the stencil reaches the invalid border) there is no sample.
//! - The mip level of the hierarchy follows the criterion `r > V_d(l)` and never goes back.
//! - On the control case (identity map, linear field) every grid method renders the direct
//!   method's image; where the criterion never holds the hybrids and the hierarchy take no grid
//!   sample and give the direct method's image.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::{
    GRID_VALID, GridLevels, MarchSettings, View, render_cpu, render_cpu_grid,
};
use isovox_core::scene::{Camera, Method, Scene};
use isovox_core::volume::Aabb;
use isovox_core::voxel::{CpuGrid, GridSpec, VoxelNewton, voxelize_cpu};
use isovox_core::{Block, KnotVector, Model, SplineVolume};

/// rho(x) = 1 + x + 2 y + 4 z.
fn affine(x: DVec3) -> f64 {
    1.0 + x.x + 2.0 * x.y + 4.0 * x.z
}

/// A grid over [0, 8] x [0, 4] x [0, 16] with unit voxels (centres at half-integers, where the
/// affine field is a multiple of 1/2: exact in f32), valid wherever `valid(i, j, k)`.
fn unit_grid(valid: impl Fn(u32, u32, u32) -> bool) -> CpuGrid {
    let spec = GridSpec {
        bbox: Aabb {
            min: DVec3::ZERO,
            max: DVec3::new(8.0, 4.0, 16.0),
        },
        res: [8, 4, 16],
        boundary_layer: false,
    };
    let mut data = Vec::new();
    for k in 0..16 {
        for j in 0..4 {
            for i in 0..8 {
                let v = if valid(i, j, k) { 1.0 } else { 0.0 };
                data.push([(affine(spec.centre(i, j, k)) * v) as f32, v as f32]);
            }
        }
    }
    CpuGrid {
        spec,
        data,
        stats: Default::default(),
    }
}

#[test]
fn trilinear_reproduces_an_affine_field() {
    let grid = GridLevels::new(&unit_grid(|_, _, _| true), 3);
    assert_eq!(grid.level_count(), 3);
    // Points at least half a voxel of each level inside the box (the stencil stays on data).
    for level in 0..3u32 {
        let half = 0.5 * f64::from(1u32 << level);
        let lo = DVec3::splat(half);
        let hi = DVec3::new(8.0, 4.0, 16.0) - half;
        for n in 0..50 {
            let t = DVec3::new(
                (n as f64 * 0.37).fract(),
                (n as f64 * 0.61).fract(),
                (n as f64 * 0.13).fract(),
            );
            let x = lo + t * (hi - lo);
            let s = grid.grid_sample(x, level).unwrap();
            assert!(
                (s - affine(x)).abs() < 1e-12,
                "level {level} at {x}: {s} against {}",
                affine(x)
            );
            // The gradient: central differences of an affine field are exact, as are the
            // one-sided ones where a neighbour has no data; 0 on an axis where neither has
            // (the 2 voxels across y at level 1).
            let g = grid.grid_gradient(x, s, level);
            let h = f64::from(1u32 << level);
            for (axis, coef) in [1.0, 2.0, 4.0].into_iter().enumerate() {
                let mut e = DVec3::ZERO;
                e[axis] = h;
                let data = grid.grid_sample(x + e, level).is_some()
                    || grid.grid_sample(x - e, level).is_some();
                let expected = if data { coef } else { 0.0 };
                assert!(
                    (g[axis] - expected).abs() < 1e-9,
                    "level {level} at {x}: gradient {g}"
                );
            }
        }
    }
}

#[test]
fn a_sample_is_valid_only_where_all_its_voxels_are() {
    // Voxel (3, 1, 5) invalid.
    let grid = GridLevels::new(&unit_grid(|i, j, k| (i, j, k) != (3, 1, 5)), 1);
    let centre = DVec3::new(3.5, 1.5, 5.5);
    // At the invalid voxel's centre and anywhere its weight is noticeable: no sample.
    assert_eq!(grid.grid_sample(centre, 0), None);
    assert_eq!(
        grid.grid_sample(centre + DVec3::new(0.9, 0.0, 0.0), 0),
        None
    );
    // One voxel away along an axis, at the neighbour's centre: weight 0, valid, exact.
    let next = centre + DVec3::new(1.0, 0.0, 0.0);
    assert_eq!(grid.grid_sample(next, 0), Some(affine(next)));
    // A weight under 1 - GRID_VALID is tolerated and renormalised away: x at 0.99995 of the way
    // to the neighbour leaves the invalid voxel weight 5e-5.
    let w = 0.5 * (1.0 - GRID_VALID);
    let near = centre + DVec3::new(1.0 - w, 0.0, 0.0);
    let s = grid.grid_sample(near, 0).unwrap();
    // The valid voxels' own interpolation: the neighbour's value exactly (its weight is all the
    // remaining weight along x at that point of the stencil).
    assert!((s - affine(next)).abs() < 1e-9, "{s}");
    // Twice that weight is not.
    let far = centre + DVec3::new(1.0 - 4.0 * w, 0.0, 0.0);
    assert_eq!(grid.grid_sample(far, 0), None);
    // The border: within half a voxel of a face the stencil reads outside (invalid), outside
    // the box nothing.
    let all = GridLevels::new(&unit_grid(|_, _, _| true), 1);
    assert_eq!(all.grid_sample(DVec3::new(0.25, 2.0, 8.0), 0), None);
    assert!(all.grid_sample(DVec3::new(0.5, 2.0, 8.0), 0).is_some());
    assert_eq!(all.grid_sample(DVec3::new(-0.1, 2.0, 8.0), 0), None);
    assert_eq!(all.grid_sample(DVec3::new(4.0, 2.0, 16.1), 0), None);
    // A mip voxel over a partly invalid block of fine voxels holds the valid fraction.
    let coarse = GridLevels::new(&unit_grid(|i, _, _| i < 3), 2);
    assert_eq!(coarse.levels[1][1], [coarse.levels[1][1][0], 0.5]);
    assert_eq!(coarse.grid_sample(DVec3::new(3.0, 1.0, 1.0), 1), None);
    assert!(coarse.grid_sample(DVec3::new(1.0, 1.0, 1.0), 1).is_some());
}

#[test]
fn the_ray_enters_the_grid_box_from_the_eye() {
    let grid = GridLevels::new(&unit_grid(|_, _, _| true), 1);
    let (i, o) = grid.ray_grid_box(DVec3::new(-2.0, 2.0, 8.0), DVec3::X);
    assert!(
        (i - 2.0).abs() < 1e-12 && (o - 10.0).abs() < 1e-12,
        "{i} {o}"
    );
    // From inside: lambda in is 0.
    let (i, o) = grid.ray_grid_box(DVec3::new(1.0, 2.0, 8.0), DVec3::X);
    assert!(i == 0.0 && (o - 7.0).abs() < 1e-12);
    // A miss: in > out.
    let (i, o) = grid.ray_grid_box(DVec3::new(-2.0, 5.0, 8.0), DVec3::X);
    assert!(i > o);
}

#[test]
fn the_hierarchy_level_follows_the_criterion_and_never_goes_back() {
    let grid = GridLevels::new(&unit_grid(|_, _, _| true), 4);
    let camera = Camera::fit(
        &Aabb {
            min: DVec3::ZERO,
            max: DVec3::new(8.0, 4.0, 16.0),
        },
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::Y,
        30.0,
        [16, 12],
    );
    let view = View::new(&camera);
    for depth in [1.0, 10.0, 40.0, 100.0, 400.0, 1e4] {
        let x = view.eye + depth * view.forward;
        let r = view.pixel_radius(x);
        let expected = (0..4)
            .filter(|&l| r > grid.voxel_diagonal(l))
            .max()
            .map_or(0, |l| l + 1);
        assert_eq!(
            grid.lod_level(&view, x, 0),
            expected,
            "depth {depth}, r {r}"
        );
        // Never below the level the ray reached.
        assert_eq!(grid.lod_level(&view, x, 3), expected.max(3));
    }
}

/// The control case: identity map on [0, 1]^3, linear field rho = x + y + z.
fn control_model() -> Model {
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
    Model {
        blocks: vec![Block::new("cube", geo, Some(f)).unwrap()],
        field_name: Some("x+y+z".into()),
        vector_name: None,
        derived: None,
    }
}

/// Largest per-channel difference of two images and how many pixels exceed `bound`.
fn max_diff(a: &[[f32; 4]], b: &[[f32; 4]], bound: f32) -> (f32, usize) {
    let mut max = 0.0f32;
    let mut over = 0;
    for (p, q) in a.iter().zip(b) {
        let d = (0..4).map(|k| (p[k] - q[k]).abs()).fold(0.0, f32::max);
        max = max.max(d);
        over += (d > bound) as usize;
    }
    (max, over)
}

#[test]
fn every_grid_method_renders_the_control_case_as_direct() {
    let model = control_model();
    let mut scene = Scene::default_scene();
    scene.camera = Camera::fit(
        &model.bbox(),
        DVec3::new(-1.0, -0.7, -0.5),
        DVec3::Z,
        30.0,
        [32, 24],
    );
    scene.render.step = 0.02;
    scene.render.standard_length = 0.1;
    let tf = scene.transfer_function(model.field_range()).unwrap();
    let view = View::new(&scene.camera);
    let set = MarchSettings::direct(&scene.render, model.size());
    let io = IntersectOptions::reference(model.size());
    let bg = scene.background;
    let direct = render_cpu(&model, &tf, &view, &set, &io, bg, 2);
    // 32^3; thin and hybrid direct/thin take the grid with the boundary layer (the field's
    // extension, exact for a linear field), which their samples next to the boundary need.
    let spec = GridSpec::for_model(&model, [32; 3]);
    let grids = [false, true].map(|layer| {
        let g = voxelize_cpu(
            &model,
            &spec.with_boundary_layer(layer),
            &VoxelNewton::default(),
            2,
        );
        GridLevels::new(&g, 6)
    });
    for method in Method::ALL {
        let layer = method.takes_boundary_layer();
        let grid = &grids[layer as usize];
        let img = render_cpu_grid(&model, grid, method, &tf, &view, &set, &io, bg, 2);
        let grid_samples: u32 = img.stats.iter().map(|s| s.grid_samples).sum();
        let (max, _) = max_diff(&img.rgba, &direct.rgba, 1.0);
        eprintln!("control case: {method:?}: {grid_samples} grid samples, max difference {max:.4}");
        // Trilinear reconstruction of a linear field is exact, so where the methods take the
        // same samples they give direct's image up to the f32 rounding of the voxels (rho <= 3:
        // 2e-7) through the transfer function. The grid covers just the model, so a sample
        // within half a voxel of a face touches the invalid border: thick takes the spline
        // there, thin skips it, and the interval joined over it is composited with half the
        // sub-steps per length. The voxelized method's boundary is the grid's validity: its
        // first and last valid samples lie up to half a voxel and a step inside (1/64 + 0.02
        // at each end, against the standard length 0.1), which a grazing ray sees as a fifth of
        // its opacity.
        let bound = match method.resolved() {
            Method::Voxelized => 0.25,
            Method::ThinBoundaryAccurate | Method::HybridDirectThin => 2e-3,
            _ => 1e-5,
        };
        assert!(
            max <= bound,
            "{method:?}: max difference {max} against direct"
        );
    }
}

#[test]
fn where_the_criterion_never_holds_hybrids_are_direct() {
    let s = Scene::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/scenes/case_a_switchover.toml"),
    )
    .unwrap();
    let model = s.load_model().unwrap().model;
    let tf = s.transfer_function(model.field_range()).unwrap();
    let view = View::with_size(&s.camera, 32, 24);
    let set = MarchSettings::direct(&s.render, model.size());
    let io = IntersectOptions::reference(model.size());
    // A 2x2x8 grid: V_d about 0.2 against pixel radii below 0.04.
    let cpu = voxelize_cpu(
        &model,
        &GridSpec::for_model(&model, [2, 2, 8]),
        &VoxelNewton::default(),
        2,
    );
    let grid = GridLevels::new(&cpu, 4);
    let direct = render_cpu(&model, &tf, &view, &set, &io, s.background, 2);
    for method in [
        Method::HybridDirectThin,
        Method::HybridDirectThick,
        Method::HybridDirectVoxelized,
        Method::LodHierarchy,
    ] {
        let img = render_cpu_grid(
            &model,
            &grid,
            method,
            &tf,
            &view,
            &set,
            &io,
            s.background,
            2,
        );
        assert_eq!(
            img.stats.iter().map(|s| s.grid_samples).sum::<u32>(),
            0,
            "{method:?}: grid samples"
        );
        let samples = |im: &isovox_core::raycast::CpuImage| {
            im.stats.iter().map(|s| s.samples).collect::<Vec<_>>()
        };
        assert_eq!(
            samples(&img),
            samples(&direct),
            "{method:?}: samples per pixel"
        );
        // The same samples and the same Newton runs; the ideal points are computed as the GPU
        // kernel does (eye + lambda d, not g_in + along d): f64 rounding.
        let (max, _) = max_diff(&img.rgba, &direct.rgba, 1.0);
        assert!(
            max < 1e-9,
            "{method:?}: max difference {max} against direct"
        );
    }
}
