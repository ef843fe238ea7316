//! The compute-shader voxelizer against the CPU voxelizer (its f64 twin), the mip chain against
//! the CPU downsample, and the size checks.
//!
//! Gates: validity agrees on >= 99.9% of voxels and exactly on voxels whose 26 neighbours all have
//! the same CPU validity (away from the boundary, where f32 vs f64 cannot flip the answer); the
//! field differs by <= 1e-4 of the field range where both are valid, and by <= LAYER_TOL in the
//! boundary layer (its value is a Taylor extension from Newton's end point on the boundary,
//! which f32 and f64 runs reach differently).
#![allow(clippy::unwrap_used)]

mod common;
#[path = "../../isovox-core/tests/support/offset_vector.rs"]
mod offset_vector;

use isovox_core::derived::DerivedField;
use isovox_core::voxel::{GridSpec, VoxelNewton, downsample, voxelize_cpu};
use isovox_gpu::device::test_context;
use isovox_gpu::voxelize::{VoxelizeOptions, Voxelizer};
use isovox_gpu::{GpuError, GpuModel};

/// The boundary layer's GPU-vs-CPU gate, as a fraction of the field range.
const LAYER_TOL: f64 = 1e-3;

/// The same for a derived field, of the range or the value there, whichever is larger (a layer
/// can leave the range): its layer extrapolates a central-difference gradient from the boundary
/// point the f32 and f64 Newton runs find, and a gradient magnitude varies fast there (measured:
/// 5e-3 at the part's inner corner; 2e-3 for the twisted bar's scaled Jacobian, whose range is
/// narrow).
const DERIVED_LAYER_TOL: f64 = 1e-2;

fn idx(i: u32, j: u32, k: u32, r: [u32; 3]) -> usize {
    (i + r[0] * (j + r[1] * k)) as usize
}

/// Voxels whose 3x3x3 neighbourhood has one CPU validity.
fn interior(valid: &[bool], r: [u32; 3], i: u32, j: u32, k: u32) -> bool {
    let v = valid[idx(i, j, k, r)];
    for dk in -1i64..=1 {
        for dj in -1i64..=1 {
            for di in -1i64..=1 {
                let (a, b, c) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                if a < 0
                    || b < 0
                    || c < 0
                    || a >= r[0] as i64
                    || b >= r[1] as i64
                    || c >= r[2] as i64
                {
                    continue;
                }
                if valid[idx(a as u32, b as u32, c as u32, r)] != v {
                    return false;
                }
            }
        }
    }
    true
}

#[test]
fn gpu_grid_matches_cpu_voxelization() {
    let Some(ctx) = test_context() else { return };
    let mut models: Vec<(String, isovox_core::Model)> = [
        "twisted_bar",
        "multi_block_part",
        "collapsed_cylinder",
        "rational_annulus",
        "left_handed_block",
    ]
    .iter()
    .map(|n| (n.to_string(), isovox_core::builtin::by_name(n).unwrap()))
    .collect();
    models.extend(
        common::all_models()
            .into_iter()
            .filter(|(n, _)| n.contains("cylinder.g2") || n.contains("3d_uneven")),
    );
    // Derived fields: computed from the splines at each voxel on both sides (the boundary
    // layer's gradient by central differences).
    for (name, d) in [
        ("twisted_bar", DerivedField::ScaledJacobian),
        ("collapsed_cylinder", DerivedField::DetJacobian),
        ("multi_block_part", DerivedField::GradientMagnitude),
        ("rational_annulus", DerivedField::Magnitude),
    ] {
        let model = isovox_core::builtin::by_name(name).unwrap();
        let model = match d {
            DerivedField::Magnitude => offset_vector::with_offset_vector(&model, [0.2, 0.1, 0.3]),
            _ => model,
        };
        let model = model.with_derived(Some(d)).unwrap();
        models.push((format!("{name}, {}", d.name()), model));
    }
    for ((name, model), layer) in models.iter().flat_map(|m| [(m, false), (m, true)]) {
        let name = format!("{name}{}", if layer { " (boundary layer)" } else { "" });
        let gm = GpuModel::upload(&ctx, model).unwrap();
        let vox = Voxelizer::new(&ctx, &gm).unwrap();
        let layer_tol = if model.derived.is_some() {
            DERIVED_LAYER_TOL
        } else {
            LAYER_TOL
        };
        let spec = GridSpec::for_model(model, [40, 36, 32]).with_boundary_layer(layer);
        let newton = VoxelNewton::default();
        let grid = vox
            .voxelize(
                &ctx,
                &gm,
                &spec,
                &VoxelizeOptions {
                    newton,
                    levels: Some(3),
                    memory_budget: None,
                },
                &mut |_| {},
            )
            .unwrap();
        let gpu = grid.read_level(&ctx, 0).unwrap();
        let cpu = voxelize_cpu(model, &spec, &newton, 2);
        // Inside the model: the grid without the layer.
        let inside = voxelize_cpu(model, &spec.with_boundary_layer(false), &newton, 2);
        assert_eq!(gpu.len(), cpu.data.len());
        let (lo, hi) = model.field_range().unwrap_or((0.0, 1.0));
        let range = (hi - lo).max(f64::MIN_POSITIVE);
        let cpu_valid: Vec<bool> = cpu.data.iter().map(|v| v[1] > 0.5).collect();
        let r = spec.res;
        let (mut disagree, mut worst, mut worst_layer) = (0usize, 0.0f64, 0.0f64);
        for k in 0..r[2] {
            for j in 0..r[1] {
                for i in 0..r[0] {
                    let n = idx(i, j, k, r);
                    let (g, c) = (gpu[n], cpu.data[n]);
                    assert!(
                        g[0].is_finite() && g[1].is_finite(),
                        "{name}: non-finite voxel {n}"
                    );
                    if (g[1] > 0.5) != cpu_valid[n] {
                        disagree += 1;
                        assert!(
                            !interior(&cpu_valid, r, i, j, k),
                            "{name}: validity differs away from the boundary at ({i},{j},{k}): GPU {g:?} CPU {c:?}"
                        );
                    } else if cpu_valid[n] && inside.data[n][1] < 0.5 {
                        // (A derived field's layer can leave its range: measured against the
                        // value there too.)
                        let scale = match model.derived {
                            Some(_) => range.max(c[0].abs() as f64),
                            None => range,
                        };
                        let e = (g[0] as f64 - c[0] as f64).abs() / scale;
                        worst_layer = worst_layer.max(e);
                        assert!(
                            e <= layer_tol,
                            "{name}: boundary layer at ({i},{j},{k}) GPU {} CPU {} ({e:e} of the range)",
                            g[0],
                            c[0]
                        );
                    } else if cpu_valid[n] {
                        let e = (g[0] as f64 - c[0] as f64).abs() / range;
                        worst = worst.max(e);
                        assert!(
                            e <= 1e-4,
                            "{name}: field at ({i},{j},{k}) GPU {} CPU {} ({e:e} of the range)",
                            g[0],
                            c[0]
                        );
                    }
                }
            }
        }
        let total = gpu.len();
        eprintln!(
            "{name}: {total} voxels, {} valid (CPU {}), {} in the layer (CPU {}), {disagree} validity differences, worst field error {worst:.1e} of the range, {worst_layer:.1e} in the layer; GPU Newton mean {:.2} max {} iterations/voxel, {} failed; CPU mean {:.2}",
            grid.stats.valid,
            cpu.stats.valid,
            grid.stats.boundary_layer,
            cpu.stats.boundary_layer,
            grid.stats.mean_iterations(),
            grid.stats.max_iterations,
            grid.stats.failed,
            cpu.stats.mean_iterations()
        );
        assert!(
            disagree * 1000 <= total,
            "{name}: validity differs on {disagree} of {total} voxels"
        );
        assert!(grid.stats.valid > 0 && grid.stats.voxels == total as u64);
        assert_eq!(layer, grid.stats.boundary_layer > 0, "{name}: layer voxels");
        // The mip chain is the CPU downsample of the level above (twins; f32 on both sides).
        let mut above = gpu;
        for l in 1..grid.levels {
            let want = downsample(&above, spec.level_res(l - 1), spec.level_res(l));
            let got = grid.read_level(&ctx, l).unwrap();
            for (n, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (g[0] - w[0]).abs() <= 1e-5 * (1.0 + w[0].abs()) && (g[1] - w[1]).abs() <= 1e-6,
                    "{name}: level {l} voxel {n}: GPU {g:?} CPU {w:?}"
                );
            }
            above = got;
        }
    }
}

#[test]
fn grid_requests_past_the_limits_are_errors_before_allocation() {
    let Some(ctx) = test_context() else { return };
    let model = isovox_core::builtin::by_name("twisted_bar").unwrap();
    let max = ctx.limits.max_texture_dimension_3d;
    let e = Voxelizer::check(
        &ctx,
        &GridSpec::for_model(&model, [max + 1, 8, 8]),
        1,
        u64::MAX,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            GpuError::Limit {
                limit_name: "max_texture_dimension_3d",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("max_texture_dimension_3d"), "{e}");
    let e =
        Voxelizer::check(&ctx, &GridSpec::for_model(&model, [0, 8, 8]), 1, u64::MAX).unwrap_err();
    assert!(e.to_string().contains("axis 0 is empty"), "{e}");
    // 512^3 * 8 bytes = 1 GiB needed > a 1 GiB - 1 budget.
    let e = Voxelizer::check(
        &ctx,
        &GridSpec::for_model(&model, [512, 512, 512]),
        1,
        (1 << 30) - 1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("needs 1073741824 bytes"), "{e}");
    assert_eq!(
        Voxelizer::check(
            &ctx,
            &GridSpec::for_model(&model, [64, 64, 64]),
            1,
            u64::MAX
        )
        .unwrap(),
        64 * 64 * 64 * 8
    );
}

#[test]
fn grid_sampling_marks_invalid_neighbours_and_the_border() {
    let Some(ctx) = test_context() else { return };
    let model = isovox_core::builtin::by_name("twisted_bar").unwrap();
    let gm = GpuModel::upload(&ctx, &model).unwrap();
    let vox = Voxelizer::new(&ctx, &gm).unwrap();
    let spec = GridSpec::for_model(&model, [12, 12, 24]);
    let grid = vox
        .voxelize(
            &ctx,
            &gm,
            &spec,
            &VoxelizeOptions {
                levels: Some(2),
                ..Default::default()
            },
            &mut |_| {},
        )
        .unwrap();
    let data = grid.read_level(&ctx, 0).unwrap();
    let r = spec.res;
    let tc = |i: f32, j: f32, k: f32| {
        [
            (i + 0.5) / r[0] as f32,
            (j + 0.5) / r[1] as f32,
            (k + 0.5) / r[2] as f32,
            0.0,
        ]
    };
    // Voxel centres return the voxel; outside the grid the border is invalid (0, 0).
    let mut q = Vec::new();
    for k in 0..r[2] {
        for j in 0..r[1] {
            for i in 0..r[0] {
                q.push(tc(i as f32, j as f32, k as f32));
            }
        }
    }
    let n_centres = q.len();
    q.push([-0.3, 0.5, 0.5, 0.0]);
    q.push([0.5, 1.4, 0.5, 0.0]);
    // Half-way between a valid voxel and an invalid neighbour along x.
    let mut pairs = Vec::new();
    for k in 0..r[2] {
        for j in 0..r[1] {
            for i in 0..r[0] - 1 {
                let (a, b) = (idx(i, j, k, r), idx(i + 1, j, k, r));
                if data[a][1] == 1.0 && data[b][1] == 0.0 {
                    pairs.push((a, b));
                    q.push(tc(i as f32 + 0.5, j as f32, k as f32));
                }
            }
        }
    }
    assert!(!pairs.is_empty());
    let s = grid.sample(&ctx, &q).unwrap();
    for n in 0..n_centres {
        assert!(
            (s[n][0] - data[n][0]).abs() <= 1e-4 * (1.0 + data[n][0].abs())
                && (s[n][1] - data[n][1]).abs() < 1e-6,
            "voxel {n}: sampled {:?} stored {:?}",
            s[n],
            data[n]
        );
    }
    if ctx.features.clamp_to_border {
        assert_eq!(s[n_centres], [0.0, 0.0], "the border must read as invalid");
        assert_eq!(s[n_centres + 1], [0.0, 0.0]);
    }
    if ctx.features.float32_filterable {
        for (m, (a, _)) in pairs.iter().enumerate() {
            let v = s[n_centres + 2 + m];
            assert!(
                (v[1] - 0.5).abs() < 1e-3,
                "between valid and invalid: validity {} (want 0.5)",
                v[1]
            );
            assert!(
                (v[0] - 0.5 * data[*a][0]).abs() <= 1e-3 * (1.0 + data[*a][0].abs()),
                "premultiplied field {}",
                v[0]
            );
        }
    }
}

/// The CPU twin's grid, uploaded (the voxelizer lavapipe uses), holds exactly the CPU values in
/// level 0 and the CPU downsample in every mip (bit-equal: the mip kernel averages in f32 like
/// `downsample`); through the cache it is built once.
#[test]
fn uploaded_cpu_twin_grid_equals_the_cpu_grid_and_its_mips() {
    let Some(ctx) = test_context() else { return };
    let model = std::sync::Arc::new(isovox_core::builtin::by_name("twisted_bar").unwrap());
    let spec = GridSpec::for_model(&model, [20, 18, 33]);
    let gm = GpuModel::upload(&ctx, &model).unwrap();
    let vox = Voxelizer::new(&ctx, &gm).unwrap();
    let cpu = voxelize_cpu(&model, &spec, &VoxelNewton::default(), 2);
    let mut cache =
        isovox_gpu::voxelize::GridCache::with_source(isovox_gpu::voxelize::VoxelSource::CpuTwin {
            model: model.clone(),
            threads: 2,
        });
    let levels = spec.full_mip_count();
    let grid = cache
        .get(&ctx, &gm, &vox, &spec, levels, &mut |_| {})
        .unwrap();
    assert_eq!(grid.levels, levels);
    assert_eq!(grid.read_level(&ctx, 0).unwrap(), cpu.data);
    let mut expect = cpu.data.clone();
    for l in 1..levels {
        expect = downsample(&expect, spec.level_res(l - 1), spec.level_res(l));
        let got = grid.read_level(&ctx, l).unwrap();
        let worst = got
            .iter()
            .zip(&expect)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-6, "level {l}: worst difference {worst}");
    }
    cache
        .get(&ctx, &gm, &vox, &spec, levels, &mut |_| {})
        .unwrap();
    assert_eq!(cache.builds, 1);
}
