#![allow(clippy::unwrap_used)]

use super::*;
use crate::builtin;
use crate::knots::KnotVector;
use glam::{DMat3, DVec3};

/// Deterministic parameters in the unit cube (a linear congruential generator).
fn params(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

/// A parameter of the unit cube mapped into `v`'s domain.
fn in_domain(v: &SplineVolume, x: [f64; 3]) -> [f64; 3] {
    let d = v.domain();
    [0, 1, 2].map(|i| d[i].0 + x[i] * (d[i].1 - d[i].0))
}

/// A dim-3 volume on `geometry`'s basis (knots and weights) with control values `f(P_i)`.
fn on_basis(geometry: &SplineVolume, f: impl Fn(DVec3) -> DVec3) -> SplineVolume {
    let coefs = (0..geometry.num_ctrl())
        .flat_map(|i| f(geometry.control_point(i)).to_array())
        .collect();
    SplineVolume::new(
        geometry.knots().clone(),
        3,
        coefs,
        geometry.weights().map(<[f64]>::to_vec),
    )
    .unwrap()
}

/// `phi + s u` against the deformed volume at `n` parameters: the largest distance relative
/// to the geometry's size.
fn pointwise_error(g: &SplineVolume, u: &SplineVolume, s: f64, d: &SplineVolume, n: usize) -> f64 {
    let size = g.bbox().diagonal();
    params(n, 7)
        .into_iter()
        .map(|x| {
            let x = in_domain(g, x);
            let want = g.eval_derivs(x, 0);
            let du = u.eval_derivs(x, 0);
            let got = d.eval_derivs(x, 0);
            (0..3)
                .map(|c| (got.value[c] - want.value[c] - s * du.value[c]).abs())
                .fold(0.0, f64::max)
                / size
        })
        .fold(0.0, f64::max)
}

fn identity_cube(order: usize) -> SplineVolume {
    let kv = KnotVector::open_uniform(order, order, 0.0, 1.0).unwrap();
    let g: Vec<f64> = (0..order).map(|i| i as f64 / (order - 1) as f64).collect();
    let mut coefs = Vec::new();
    for k in 0..order {
        for j in 0..order {
            for i in 0..order {
                coefs.extend([g[i], g[j], g[k]]);
            }
        }
    }
    SplineVolume::new([kv.clone(), kv.clone(), kv], 3, coefs, None).unwrap()
}

fn bar() -> Block {
    builtin::twisted_bar().blocks.remove(0)
}

#[test]
fn a_constant_displacement_translates_the_block() {
    let g = bar().geometry;
    let c = DVec3::new(0.3, -1.25, 2.0);
    // Order 1 on one element: another degree and no knots in common with the bar's.
    let one = KnotVector::new(vec![0.0, 1.0], 1).unwrap();
    let u = SplineVolume::new(
        [one.clone(), one.clone(), one],
        3,
        c.to_array().to_vec(),
        None,
    )
    .unwrap();
    for s in [1.0, -0.5, 3.0] {
        let d = deformed_geometry(&g, &u, s).unwrap();
        let err = pointwise_error(&g, &u, s, &d, 2000);
        assert!(err < 1e-12, "scale {s}: {err:e}");
        check_folding(&g, &d).unwrap();
    }
    // The same constant on the bar's own basis: the control points move by s c, knots kept.
    let u = on_basis(&g, |_| c);
    let d = deformed_geometry(&g, &u, 2.0).unwrap();
    assert_eq!(d.knots(), g.knots());
    for i in 0..g.num_ctrl() {
        assert!((d.control_point(i) - g.control_point(i) - 2.0 * c).length() < 1e-14);
    }
}

#[test]
fn a_linear_displacement_maps_the_control_points_affinely() {
    let a = DMat3::from_cols_array(&[0.2, -0.1, 0.05, 0.3, 0.1, -0.2, 0.0, 0.15, 0.25]);
    for model in [builtin::twisted_bar(), builtin::left_handed_block()] {
        let b = &model.blocks[0];
        let g = &b.geometry;
        let u = on_basis(g, |p| a * p);
        let s = 0.7;
        let out = displace_block(b, &u, s).unwrap();
        let m = DMat3::IDENTITY + s * a;
        assert_eq!(out.geometry.knots(), g.knots());
        for i in 0..g.num_ctrl() {
            let want = m * g.control_point(i);
            assert!(
                (out.geometry.control_point(i) - want).length() < 1e-12,
                "{}",
                b.name
            );
        }
        assert_eq!(out.field, b.field, "the field stays as it is");
    }
}

#[test]
fn a_displacement_on_another_basis_is_exact_pointwise() {
    let g = bar().geometry;
    // Another order per direction, other (non-uniform, one C0) knots.
    let kvs = [
        KnotVector::new(vec![0., 0., 0., 0., 0.3, 0.7, 1., 1., 1., 1.], 4).unwrap(),
        KnotVector::new(vec![0., 0., 0.45, 1., 1.], 2).unwrap(),
        KnotVector::new(vec![0., 0., 0., 0.2, 0.2, 0.55, 1., 1., 1.], 3).unwrap(),
    ];
    let n = kvs.iter().map(KnotVector::n).product::<usize>();
    let coefs: Vec<f64> = params(n, 3)
        .into_iter()
        .flat_map(|x| x.map(|c| 0.05 * (c - 0.5)))
        .collect();
    let u = SplineVolume::new(kvs, 3, coefs, None).unwrap();
    let d = deformed_geometry(&g, &u, 1.5).unwrap();
    let err = pointwise_error(&g, &u, 1.5, &d, 3000);
    assert!(err < 1e-10, "{err:e}");
    // The bar's orders on other knots: knot insertion alone.
    let kvs = [
        KnotVector::new(vec![0., 0., 0., 0.4, 0.4, 1., 1., 1.], 3).unwrap(),
        KnotVector::new(vec![0., 0., 0., 0.3, 1., 1., 1.], 3).unwrap(),
        KnotVector::open_uniform(7, 4, 0.0, 1.0).unwrap(),
    ];
    let n = kvs.iter().map(KnotVector::n).product::<usize>();
    let coefs: Vec<f64> = params(n, 5)
        .into_iter()
        .flat_map(|x| x.map(|c| 0.05 * (c - 0.5)))
        .collect();
    let u = SplineVolume::new(kvs, 3, coefs, None).unwrap();
    let d = deformed_geometry(&g, &u, -2.0).unwrap();
    assert_eq!(d.orders(), g.orders());
    assert!(pointwise_error(&g, &u, -2.0, &d, 3000) < 1e-10);
    // The bar's own field basis (order 4, 3 x 2 x 8 elements) as the displacement's.
    let f = bar().field.unwrap();
    let u = on_basis(&f, |p| DVec3::new(p.x, 0.5 * p.x, -p.x) * 0.01);
    let d = deformed_geometry(&g, &u, 1.0).unwrap();
    assert!(pointwise_error(&g, &u, 1.0, &d, 3000) < 1e-10);
}

#[test]
fn components_on_different_bases_make_one_vector() {
    let f = bar().field.unwrap();
    let g = bar().geometry;
    let gx = SplineVolume::new(
        g.knots().clone(),
        1,
        (0..g.num_ctrl()).map(|i| g.control_point(i).z).collect(),
        None,
    )
    .unwrap();
    let v = vector_from_components([&f, &gx, &f]).unwrap();
    for x in params(500, 11) {
        let p = v.eval_derivs(x, 0).value;
        let (a, b) = (f.eval_derivs(x, 0).value[0], gx.eval_derivs(x, 0).value[0]);
        assert!((p[0] - a).abs() < 1e-10 && (p[1] - b).abs() < 1e-10 && (p[2] - a).abs() < 1e-10);
    }
}

#[test]
fn a_folding_displacement_is_refused_naming_the_block() {
    let g = identity_cube(2);
    let block = Block::new("cube", g.clone(), None).unwrap();
    let model = Model {
        blocks: vec![block.clone(), block],
        field_name: None,
        vector_name: None,
        derived: None,
    };
    // u = (-2x, 0, 0): phi + u = (-x, y, z), mirrored everywhere.
    let u = on_basis(&g, |p| DVec3::new(-2.0 * p.x, 0.0, 0.0));
    let ok = on_basis(&g, |p| DVec3::new(-0.5 * p.x, 0.0, 0.0));
    let e = displace_model(&model, &[ok, u], "'u'", 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("block 1 'cube': the displacement 'u' at scale 1 folds the geometry (det J <= 0 at element (0, 0, 0)"),
        "{e}"
    );
    // Folding inside an element only: u_x = -x^2 at scale 2 gives det J = 1 - 4x, negative
    // for x > 1/4; the check finds a point there.
    let g3 = identity_cube(3);
    // Control values 0, 0, -1 along x: the Bernstein form of -x^2.
    let u = on_basis(&g3, |p| DVec3::new(p.x - 2.0 * p.x * p.x, 0.0, 0.0));
    let d = deformed_geometry(&g3, &u, 2.0).unwrap();
    match check_folding(&g3, &d) {
        Err(DeformError::Folds(Fold { param: Some(p), .. })) => assert!(p[0] >= 0.25, "{p:?}"),
        other => panic!("{other:?}"),
    }
    // At scale 0.4 det J = 1 - 0.8 x stays positive: accepted.
    let d = deformed_geometry(&g3, &u, 0.4).unwrap();
    check_folding(&g3, &d).unwrap();
}

#[test]
fn a_left_handed_block_keeps_its_orientation() {
    let b = builtin::left_handed_block().blocks.remove(0);
    let g = &b.geometry;
    let size = g.bbox().diagonal();
    // A small smooth displacement on the block's field basis.
    let f = b.field.clone().unwrap();
    let u = on_basis(&f, |p| {
        DVec3::new(p.y.sin(), p.x * p.z, p.x.cos()) * (0.02 * size)
    });
    let out = displace_block(&b, &u, 1.0).unwrap();
    assert!(pointwise_error(g, &u, 1.0, &out.geometry, 1000) < 1e-10);
    // Mirroring it along x (u = -2x) makes it right-handed: a fold of the orientation.
    let mirror = on_basis(g, |p| DVec3::new(-2.0 * p.x, 0.0, 0.0));
    assert!(matches!(
        displace_block(&b, &mirror, 1.0),
        Err(DeformError::Folds(_))
    ));
}

#[test]
fn rational_geometry_takes_displacements_on_its_weighted_basis_only() {
    for model in [builtin::rational_annulus(), builtin::collapsed_cylinder()] {
        let b = &model.blocks[0];
        let g = &b.geometry;
        assert!(g.is_rational());
        let c = DVec3::new(0.1, -0.2, 0.3);
        let u = on_basis(g, |_| c);
        let out = displace_block(b, &u, 1.0).unwrap();
        assert_eq!(out.geometry.weights(), g.weights());
        assert!(
            pointwise_error(g, &u, 1.0, &out.geometry, 1000) < 1e-12,
            "{}",
            b.name
        );
        // An affine displacement keeps a collapsed face collapsed: accepted; a mirror folds.
        let a = DMat3::from_cols_array(&[0.1, 0.05, 0.0, -0.05, 0.2, 0.1, 0.0, 0.1, -0.1]);
        let out = displace_block(b, &on_basis(g, |p| a * p), 1.0).unwrap();
        assert!(pointwise_error(g, &on_basis(g, |p| a * p), 1.0, &out.geometry, 500) < 1e-12);
        let mirror = on_basis(g, |p| DVec3::new(0.0, -2.0 * p.y, 0.0));
        assert!(matches!(
            displace_block(b, &mirror, 1.0),
            Err(DeformError::Folds(_))
        ));
        // The same displacement on the knots without the weights is another function.
        let plain = SplineVolume::new(g.knots().clone(), 3, u.coefs().to_vec(), None).unwrap();
        assert_eq!(
            deformed_geometry(g, &plain, 1.0),
            Err(DeformError::RationalGeometry)
        );
    }
}

#[test]
fn bad_scales_dims_and_domains_are_errors() {
    let g = identity_cube(2);
    let u = on_basis(&g, |p| p);
    for s in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            deformed_geometry(&g, &u, s),
            Err(DeformError::Scale(_))
        ));
    }
    assert_eq!(deformed_geometry(&g, &u, 0.0).unwrap(), g);
    let scalar = SplineVolume::new(g.knots().clone(), 1, vec![0.0; 8], None).unwrap();
    assert!(matches!(
        deformed_geometry(&g, &scalar, 1.0),
        Err(DeformError::Dim {
            got: 1,
            want: 3,
            ..
        })
    ));
    let kv = KnotVector::open_uniform(2, 2, 0.0, 2.0).unwrap();
    let other =
        SplineVolume::new([kv.clone(), kv.clone(), kv], 3, u.coefs().to_vec(), None).unwrap();
    let e = deformed_geometry(&g, &other, 1.0).unwrap_err();
    assert!(matches!(e, DeformError::Domain { .. }), "{e}");
    assert!(e.to_string().contains("differs from the geometry's"), "{e}");
}
