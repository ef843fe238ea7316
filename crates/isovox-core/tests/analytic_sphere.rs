//! The analytic test model of `isovox_core::builtin::analytic`: the field is exactly
//! `|phi(u) - c|^2` (value and parameter gradient), the bent bar is a valid map, the spheres the
//! isosurface tests use (radius up to 0.3 about the centre) lie inside it, and `ray_sphere`
//! finds the exact intersections.
#![allow(clippy::unwrap_used)]

use glam::{DMat3, DVec3};
use isovox_core::builtin::analytic::{
    SPHERE_CENTRE, SPHERE_INSCRIBED_RADIUS, SPHERE_MAX_RADIUS, ray_sphere, sphere_centre,
    sphere_level_set, sphere_level_set_geometry, squared_distance_field,
};
use isovox_core::inversion::{InversionOptions, InversionStatus, invert};
use isovox_core::{Aabb, Block, SplineVolume, builtin};

/// A deterministic stream of numbers in [0, 1) (xorshift64*).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uvw(&mut self) -> [f64; 3] {
        [self.next(), self.next(), self.next()]
    }
}

// The tests' spheres keep a margin from the boundary.
const _: () = assert!(SPHERE_INSCRIBED_RADIUS > SPHERE_MAX_RADIUS + 0.05);

fn centre() -> DVec3 {
    DVec3::from_array(SPHERE_CENTRE)
}

/// `(geometry, field)` of the model's only block.
fn parts(c: [f64; 3]) -> (SplineVolume, SplineVolume, (f64, f64)) {
    let model = sphere_level_set(c);
    assert_eq!(model.blocks.len(), 1);
    let b = model.blocks.into_iter().next().unwrap();
    (b.geometry, b.field.unwrap(), b.field_range.unwrap())
}

#[test]
fn the_model_is_one_bezier_block_of_degree_2_with_a_degree_4_field() {
    let model = sphere_level_set(SPHERE_CENTRE);
    assert_eq!(model.blocks.len(), 1);
    let b = &model.blocks[0];
    assert_eq!(b.name, "bent bar");
    assert_eq!(model.field_name.as_deref(), Some("squared distance"));
    let field = b.field.as_ref().unwrap();
    assert_eq!(b.geometry.orders(), [3, 3, 3]);
    assert_eq!(field.orders(), [5, 5, 5]);
    assert!(!b.geometry.is_rational() && !field.is_rational());
    for d in 0..3 {
        assert_eq!(
            b.geometry.knots()[d].knots(),
            &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
        );
        assert_eq!(
            field.knots()[d].knots(),
            &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        );
    }
    // Block::new accepts it as it stands (dims, domains).
    Block::new("again", b.geometry.clone(), Some(field.clone())).unwrap();
    // The field is >= 0 and 0 at the centre.
    let (lo, hi) = b.field_range.unwrap();
    assert!(lo >= -1e-15 && hi > 0.3, "field range {lo}..{hi}");
    assert!(field.eval_scalar([0.5; 3]).abs() < 1e-14);
}

#[test]
fn the_centre_is_phi_of_the_middle() {
    let c = sphere_centre();
    for d in 0..3 {
        assert!(
            (c[d] - SPHERE_CENTRE[d]).abs() < 1e-14,
            "{c:?} vs {SPHERE_CENTRE:?}"
        );
    }
}

#[test]
fn the_field_is_the_squared_distance_to_the_centre() {
    // The tests' centre and one outside the block (the formula holds for any centre).
    for c in [SPHERE_CENTRE, [2.0, -1.0, 0.3]] {
        let (geometry, field, (lo, hi)) = parts(c);
        let tol = 1e-12 * (hi - lo);
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut worst: f64 = 0.0;
        for _ in 0..1000 {
            let uvw = rng.uvw();
            let exact = (geometry.point(uvw) - DVec3::from_array(c)).length_squared();
            // The Bezier fast path and the B-spline definition.
            let fast = field.eval_scalar(uvw);
            let def = field.eval_derivs(uvw, 0).value[0];
            worst = worst.max((fast - exact).abs()).max((def - exact).abs());
        }
        assert!(worst <= tol, "centre {c:?}: worst {worst:e} > {tol:e}");
    }
}

#[test]
fn the_field_gradient_is_2_jt_times_phi_minus_c() {
    let (geometry, field, _) = parts(SPHERE_CENTRE);
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let uvw = rng.uvw();
        let (x, j) = geometry.point_jacobian(uvw);
        let expected = 2.0 * j.transpose() * (x - centre());
        let d = field.eval_d1(uvw).d1;
        let got = DVec3::new(d[0][0], d[1][0], d[2][0]);
        worst = worst.max((got - expected).abs().max_element());
    }
    assert!(worst <= 1e-10, "worst gradient error {worst:e}");
}

#[test]
fn the_bent_bar_has_det_j_positive() {
    let geometry = sphere_level_set_geometry();
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    let mut min = f64::INFINITY;
    // Random parameters, and the 8 corners (where a quadratic map's det J is often smallest).
    let corners = (0..8).map(|c| [c & 1, (c >> 1) & 1, (c >> 2) & 1].map(|b| b as f64));
    for uvw in (0..1000).map(|_| rng.uvw()).chain(corners) {
        let (_, j): (DVec3, DMat3) = geometry.point_jacobian(uvw);
        min = min.min(j.determinant());
    }
    assert!(min > 0.1, "min det J {min}");
}

/// The smallest distance from the centre to the block's boundary, over a 201 x 201 grid on each
/// of the six faces, and the bounding box of those samples (the block's extent).
fn boundary_distance(geometry: &SplineVolume) -> (f64, Aabb) {
    let n = 200;
    let mut min = f64::INFINITY;
    let mut extent = Aabb::EMPTY;
    for axis in 0..3 {
        for side in [0.0, 1.0] {
            for a in 0..=n {
                for b in 0..=n {
                    let (s, t) = (a as f64 / n as f64, b as f64 / n as f64);
                    let uvw = match axis {
                        0 => [side, s, t],
                        1 => [s, side, t],
                        _ => [s, t, side],
                    };
                    let x = geometry.point(uvw);
                    extent.include(x);
                    min = min.min((x - centre()).length());
                }
            }
        }
    }
    (min, extent)
}

#[test]
fn spheres_up_to_radius_0_3_lie_inside_the_block() {
    let geometry = sphere_level_set_geometry();
    let (_, field, _) = parts(SPHERE_CENTRE);
    // 1. The boundary keeps its distance.
    let (dist, extent) = boundary_distance(&geometry);
    println!("boundary distance from the centre: {dist:.4}");
    let bb = geometry.bbox();
    println!("control-point bounding box: {:.3} .. {:.3}", bb.min, bb.max);
    println!("block extent: {:.3} .. {:.3}", extent.min, extent.max);
    // The sphere's box lies in the block's.
    let (lo, hi) = (centre() - SPHERE_MAX_RADIUS, centre() + SPHERE_MAX_RADIUS);
    assert!(extent.contains(lo) && extent.contains(hi));
    assert!(dist >= SPHERE_INSCRIBED_RADIUS, "boundary at {dist}");
    // 2. Points on the spheres invert to parameters well inside the domain, where the field is
    // the squared radius.
    let opts = InversionOptions::tight(bb.diagonal());
    let mut closest_to_boundary: f64 = 1.0;
    for radius in [0.05, 0.15, SPHERE_MAX_RADIUS] {
        let count = 400;
        for i in 0..count {
            // A Fibonacci sphere.
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
            let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let r = (1.0 - z * z).sqrt();
            let x = centre() + radius * DVec3::new(r * phi.cos(), r * phi.sin(), z);
            let inv = invert(&geometry, x, [0.5; 3], &opts);
            assert_eq!(inv.status, InversionStatus::Inside, "{x} (radius {radius})");
            for t in inv.uvw {
                closest_to_boundary = closest_to_boundary.min(t.min(1.0 - t));
            }
            let rho = field.eval_scalar(inv.uvw);
            assert!(
                (rho - radius * radius).abs() <= 1e-10,
                "rho {rho} at radius {radius}"
            );
        }
    }
    assert!(
        closest_to_boundary > 0.05,
        "a sphere point at parameter distance {closest_to_boundary} from the boundary"
    );
}

#[test]
fn ray_sphere_hand_cases() {
    let z = DVec3::Z;
    let o = DVec3::ZERO;
    assert_eq!(
        ray_sphere(DVec3::new(0.0, 0.0, -5.0), z, o, 1.0),
        Some((4.0, 6.0))
    );
    assert_eq!(ray_sphere(DVec3::new(0.0, 2.0, -5.0), z, o, 1.0), None);
    // Tangent: one double root (to rounding).
    let (t0, t1) = ray_sphere(DVec3::new(0.0, 1.0, -5.0), z, o, 1.0).unwrap();
    assert!(
        (t0 - 5.0).abs() < 1e-14 && (t1 - 5.0).abs() < 1e-14,
        "{t0} {t1}"
    );
    assert_eq!(ray_sphere(o, z, o, 1.0), Some((-1.0, 1.0)));
    assert_eq!(
        ray_sphere(DVec3::new(0.0, 0.0, 5.0), z, o, 1.0),
        Some((-6.0, -4.0))
    );
    // Not unit: the parameters of origin + t dir.
    assert_eq!(
        ray_sphere(DVec3::new(0.0, 0.0, -5.0), 2.0 * z, o, 1.0),
        Some((2.0, 3.0))
    );
    assert_eq!(ray_sphere(o, DVec3::ZERO, o, 1.0), None);
    assert_eq!(ray_sphere(o, z, o, f64::NAN), None);
    // Off axis: 0.3 from the centre's line, half chord 0.4 on a sphere of radius 0.5.
    let (t0, t1) =
        ray_sphere(DVec3::new(1.0, 2.3, 0.0), z, DVec3::new(1.0, 2.0, 3.0), 0.5).unwrap();
    assert!(
        (t0 - 2.6).abs() < 1e-14 && (t1 - 3.4).abs() < 1e-14,
        "{t0} {t1}"
    );
    // Oblique: the hits are on the sphere.
    let dir = DVec3::new(0.3, -0.4, 0.866).normalize();
    let (c, r) = (DVec3::new(0.2, -0.1, 0.7), 0.35);
    let origin = DVec3::new(-0.1, 0.5, -0.5);
    let (t0, t1) = ray_sphere(origin, dir, c, r).unwrap();
    for t in [t0, t1] {
        assert!(((origin + t * dir - c).length() - r).abs() < 1e-14);
    }
    assert!(t0 < t1);
}

#[test]
fn the_level_set_along_a_ray_is_where_ray_sphere_says() {
    // Rays through the block towards points near the centre: at ray_sphere's hits the field,
    // located by inversion, is r^2.
    let geometry = sphere_level_set_geometry();
    let (_, field, _) = parts(SPHERE_CENTRE);
    let opts = InversionOptions::tight(geometry.bbox().diagonal());
    let mut rng = Rng(0x5555_aaaa_3333_cccc);
    for _ in 0..50 {
        let target =
            centre() + 0.1 * DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let from = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
        let origin = centre() + 3.0 * from;
        let dir = (target - origin).normalize();
        let r = 0.1 + 0.2 * rng.next();
        let (t0, t1) = ray_sphere(origin, dir, centre(), r).unwrap();
        for t in [t0, t1] {
            let x = origin + t * dir;
            let inv = invert(&geometry, x, [0.5; 3], &opts);
            assert_eq!(inv.status, InversionStatus::Inside);
            let rho = field.eval_scalar(inv.uvw);
            assert!((rho - r * r).abs() <= 1e-10, "rho {rho} vs {}", r * r);
        }
    }
}

#[test]
fn the_product_formula_rejects_what_it_cannot_represent() {
    // Many elements (the twisted bar).
    let bar = builtin::twisted_bar();
    assert!(squared_distance_field(&bar.blocks[0].geometry, [0.0; 3]).is_err());
    // Rational (the collapsed cylinder).
    let cyl = builtin::collapsed_cylinder();
    assert!(squared_distance_field(&cyl.blocks[0].geometry, [0.0; 3]).is_err());
    // A scalar volume.
    let (_, field, _) = parts(SPHERE_CENTRE);
    assert!(squared_distance_field(&field, [0.0; 3]).is_err());
}
