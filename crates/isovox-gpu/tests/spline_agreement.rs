//! The WGSL spline module against the CPU f64 crate it mirrors.
//!
//! - Evaluation: >= 10,000 random parameters per model, over every built-in model and every file
//!   in `../shared/data`. Bound: |x_gpu - x_cpu| <= 1e-5 of the block's bounding-box diagonal
//!   (f32 has 6e-8 relative precision; sums of up to 125 terms of rebased coordinates stay well
//!   inside); the Jacobian to 1e-4 of its norm; the field to 1e-5 of the block's field range.
//! - Inversion: random interior points, the same seed for both; the GPU must find the point
//!   (residual <= its f32 tolerance, 1e-5 of the model size) and the CPU position of the GPU's
//!   parameter must be within 2e-5 of the model size of the query.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Rng, all_models};
use isovox_core::inversion::{InversionOptions, InversionStatus, SeedGrid, invert_seeded};
use isovox_gpu::probe::{GpuNewton, SplineProbe};
use isovox_gpu::{GpuModel, device::test_context};

const EVALS_PER_MODEL: usize = 10_000;

#[test]
fn gpu_evaluation_matches_cpu() {
    let Some(ctx) = test_context() else { return };
    let mut total = 0;
    for (name, model) in all_models() {
        let gm = GpuModel::upload(&ctx, &model).unwrap();
        let probe = SplineProbe::new(&ctx, &gm).unwrap();
        let mut rng = Rng(0x0015_0708);
        let mut queries = Vec::with_capacity(EVALS_PER_MODEL);
        for i in 0..EVALS_PER_MODEL {
            let b = i % model.blocks.len();
            let dom = model.blocks[b].geometry.domain();
            // Include exact domain ends and interior knots sometimes: span selection edge cases.
            let u = dom.map(|(lo, hi)| match rng.next_u64() % 16 {
                0 => lo,
                1 => hi,
                _ => rng.range(lo, hi),
            });
            queries.push((b, u));
        }
        let out = probe.eval(&ctx, &gm, &queries).unwrap();
        let mut worst = 0.0f64;
        for (&(b, u), g) in queries.iter().zip(&out) {
            let blk = &model.blocks[b];
            let size = blk.bbox().diagonal();
            let (p, j) = blk.geometry.point_jacobian(u);
            let err = (g.point - p).length() / size;
            worst = worst.max(err);
            assert!(
                err <= 1e-5,
                "{name} block {b} at {u:?}: GPU {} CPU {p} (rel. error {err:e})",
                g.point
            );
            let jn = j.x_axis.length() + j.y_axis.length() + j.z_axis.length();
            for c in 0..3 {
                let e = (g.jacobian[c] - j.col(c)).length();
                assert!(
                    e <= 1e-4 * jn + 1e-6 * size,
                    "{name} block {b} at {u:?}: dphi/du{c} GPU {} CPU {}",
                    g.jacobian[c],
                    j.col(c)
                );
            }
            if let (Some(f), Some((lo, hi))) = (&blk.field, blk.field_range) {
                let want = f.eval_scalar(u);
                let e = (g.field - want).abs();
                assert!(
                    e <= 1e-5 * (hi - lo).max(f64::MIN_POSITIVE) + 1e-6 * want.abs(),
                    "{name} block {b} at {u:?}: field GPU {} CPU {want}",
                    g.field
                );
            }
        }
        eprintln!(
            "{name}: {} evaluations, worst position error {worst:.2e} of the block size",
            queries.len()
        );
        total += queries.len();
    }
    assert!(total >= 10 * EVALS_PER_MODEL);
}

#[test]
fn gpu_inversion_matches_cpu() {
    let Some(ctx) = test_context() else { return };
    for (name, model) in all_models() {
        let gm = GpuModel::upload(&ctx, &model).unwrap();
        let probe = SplineProbe::new(&ctx, &gm).unwrap();
        let size = model.size();
        let cpu_opts = InversionOptions::tight(size);
        let newton = GpuNewton {
            max_iters: 30,
            max_halvings: 10,
            tol: (1e-5 * size) as f32,
        };
        let seeds: Vec<SeedGrid> = model
            .blocks
            .iter()
            .map(|b| SeedGrid::new(&b.geometry))
            .collect();
        let mut rng = Rng(42);
        let mut queries = Vec::new();
        for i in 0..512 {
            let b = i % model.blocks.len();
            let g = &model.blocks[b].geometry;
            // Interior points (5% margin), seeds from the CPU's own seed grid.
            let u = g
                .domain()
                .map(|(lo, hi)| rng.range(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo)));
            let x = g.point(u);
            let cpu = invert_seeded(g, &seeds[b], x, None, &cpu_opts, 8);
            assert_eq!(
                cpu.status,
                InversionStatus::Inside,
                "{name}: CPU failed at {u:?}"
            );
            queries.push((b, x, cpu.uvw));
        }
        // Like `invert_seeded`: the nearest seed first, then the next ones for the points not
        // found yet (a collapsed axis puts the nearest seed on the far side of the axis).
        let mut result = vec![None; queries.len()];
        let mut iters = 0;
        for round in 0..8 {
            let todo: Vec<usize> = (0..queries.len())
                .filter(|&i| result[i].is_none())
                .collect();
            if todo.is_empty() {
                break;
            }
            let q: Vec<_> = todo
                .iter()
                .map(|&i| {
                    let (b, x, _) = queries[i];
                    let near = seeds[b].nearest(x, round + 1);
                    (b, x, seeds[b].params[near[round.min(near.len() - 1)]])
                })
                .collect();
            let out = probe.invert(&ctx, &gm, &q, newton).unwrap();
            for (k, (&i, g)) in todo.iter().zip(&out).enumerate() {
                let (b, x, _) = queries[i];
                let geo = &model.blocks[b].geometry;
                let cpu_same = isovox_core::inversion::invert(geo, x, q[k].2, &cpu_opts);
                if g.status == InversionStatus::Inside {
                    iters += g.iterations;
                    result[i] = Some(*g);
                    let back = geo.point(g.uvw);
                    assert!(
                        (back - x).length() <= 2e-5 * size,
                        "{name}: GPU parameter maps to {back}, query {x}"
                    );
                } else {
                    // The mirror property: from the same seed the CPU fails as well.
                    assert_ne!(
                        cpu_same.status,
                        InversionStatus::Inside,
                        "{name}: GPU failed where CPU from the same seed succeeded: {g:?}"
                    );
                }
            }
        }
        let found = result.iter().filter(|r| r.is_some()).count();
        let out = &result;
        eprintln!(
            "{name}: GPU found {found}/{} points, mean {:.2} iterations",
            out.len(),
            iters as f64 / found.max(1) as f64
        );
        assert_eq!(
            found,
            out.len(),
            "{name}: the CPU found every point, the GPU only {found}"
        );
    }
}

/// The Bezier form takes up to 64 control values per cubic element, in texture rows of
/// `COEF_TEXELS_WIDTH`: a model whose form needs more rows than the device allows is refused
/// with an error that names the elements and the limit, before anything is packed (the model
/// here: one cubic block with just enough elements).
#[test]
fn a_bezier_form_past_the_texture_limit_is_refused_before_packing() {
    use isovox_core::gpu_types::COEF_TEXELS_WIDTH;
    use isovox_core::{Block, KnotVector, Model, SplineVolume};
    let Some(ctx) = test_context() else { return };
    let limit = ctx.limits.max_texture_dimension_2d as u64;
    // 64 values per element: the smallest cube of elements past the limit.
    let per_axis = ((limit * COEF_TEXELS_WIDTH as u64 / 64) as f64)
        .cbrt()
        .ceil() as usize
        + 1;
    let n = per_axis + 3;
    let kv = KnotVector::open_uniform(n, 4, 0.0, 1.0).unwrap();
    let mut coefs = Vec::with_capacity(n * n * n * 3);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                coefs.extend([i, j, k].map(|x| x as f64 / (n - 1) as f64));
            }
        }
    }
    let geometry = SplineVolume::new([kv.clone(), kv.clone(), kv], 3, coefs, None).unwrap();
    let model = Model {
        blocks: vec![Block::new("big", geometry, None).unwrap()],
        field_name: None,
        vector_name: None,
        derived: None,
    };
    let elements = per_axis.pow(3);
    let err = GpuModel::upload(&ctx, &model).unwrap_err().to_string();
    let want = format!("the Bezier control values of 1 block(s) with {elements} elements");
    assert!(err.contains(&want), "{err}");
    assert!(err.contains("(max_texture_dimension_2d)"), "{err}");
    let rows = (elements as u64 * 64).div_ceil(COEF_TEXELS_WIDTH as u64);
    assert!(err.contains(&format!("takes {rows} texture rows")), "{err}");
    assert!(rows > limit, "the model must need more rows than {limit}");
}
