//! The voxel grid's boundary layer (`isovox_core::voxel::boundary_layer_value`) on a case whose
//! answer is known: an affine field on an affine (sheared) block, where the field's first-order
//! extension is the field's own affine formula, so every layer voxel must hold it.
//!
//! Gates: layer voxels equal the affine formula at their centres to 1e-5 of the field range (f32
//! storage); every voxel next to an inside voxel (26-neighbourhood: the voxels a trilinear sample
//! inside the model can touch) has data; the voxels inside are the grid without the layer.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::SplineVolume;
use isovox_core::knots::KnotVector;
use isovox_core::model::{Block, Model};
use isovox_core::voxel::{GridSpec, VoxelNewton, voxelize_cpu};

/// phi(u) = c + A u on [0, 1]^3 (order 2 per direction: the corners are the control points).
fn sheared_block() -> (Model, impl Fn(DVec3) -> f64) {
    let a = [
        DVec3::new(1.0, 0.1, 0.0),
        DVec3::new(0.35, 0.8, 0.05),
        DVec3::new(-0.2, 0.15, 0.6),
    ];
    let c = DVec3::new(0.3, -0.2, 0.1);
    let (g, r0) = (DVec3::new(2.0, -1.5, 3.0), 5.0);
    let field = move |x: DVec3| g.dot(x) + r0;
    let knots = || KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap();
    let (mut geo, mut rho) = (Vec::new(), Vec::new());
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                let x = c + a[0] * i as f64 + a[1] * j as f64 + a[2] * k as f64;
                geo.extend([x.x, x.y, x.z]);
                rho.push(field(x));
            }
        }
    }
    let geometry = SplineVolume::new([knots(), knots(), knots()], 3, geo, None).unwrap();
    let values = SplineVolume::new([knots(), knots(), knots()], 1, rho, None).unwrap();
    let model = Model {
        blocks: vec![Block::new("sheared", geometry, Some(values)).unwrap()],
        field_name: Some("affine".into()),
        vector_name: None,
        derived: None,
    };
    (model, field)
}

#[test]
fn the_boundary_layer_extends_an_affine_field_exactly() {
    let (model, field) = sheared_block();
    let plain_spec = GridSpec::for_model(&model, [24, 20, 16]);
    let newton = VoxelNewton::default();
    let plain = voxelize_cpu(&model, &plain_spec, &newton, 2);
    let layered = voxelize_cpu(&model, &plain_spec.with_boundary_layer(true), &newton, 2);
    let (lo, hi) = model.field_range().unwrap();
    let range = hi - lo;
    let r = plain_spec.res;
    let idx = |i: i64, j: i64, k: i64| (i + r[0] as i64 * (j + r[1] as i64 * k)) as usize;
    let (mut layer, mut worst) = (0u64, 0.0f64);
    for k in 0..r[2] as i64 {
        for j in 0..r[1] as i64 {
            for i in 0..r[0] as i64 {
                let n = idx(i, j, k);
                let (p, l) = (plain.data[n], layered.data[n]);
                if p[1] > 0.5 {
                    assert_eq!(p, l, "inside voxel ({i},{j},{k}) differs with the layer");
                    continue;
                }
                if l[1] > 0.5 {
                    layer += 1;
                    let x = plain_spec.centre(i as u32, j as u32, k as u32);
                    let e = (l[0] as f64 - field(x)).abs() / range;
                    worst = worst.max(e);
                    assert!(
                        e <= 1e-5,
                        "layer voxel ({i},{j},{k}): {} against {} ({e:e} of the range)",
                        l[0],
                        field(x)
                    );
                    continue;
                }
                // No data: then no inside voxel may be a neighbour.
                for (di, dj, dk) in (-1..=1)
                    .flat_map(|a| (-1..=1).flat_map(move |b| (-1..=1).map(move |c| (a, b, c))))
                {
                    let (a, b, c) = (i + di, j + dj, k + dk);
                    if a < 0
                        || b < 0
                        || c < 0
                        || a >= r[0] as i64
                        || b >= r[1] as i64
                        || c >= r[2] as i64
                    {
                        continue;
                    }
                    assert!(
                        plain.data[idx(a, b, c)][1] < 0.5,
                        "voxel ({i},{j},{k}) has no data but its neighbour ({a},{b},{c}) is inside"
                    );
                }
            }
        }
    }
    eprintln!(
        "{} inside, {layer} in the layer (stats {}), worst {worst:.1e} of the range",
        plain.stats.valid, layered.stats.boundary_layer
    );
    assert_eq!(layer, layered.stats.boundary_layer);
    assert_eq!(plain.stats.boundary_layer, 0);
    assert!(layer > 0 && plain.stats.valid > 0);
}
