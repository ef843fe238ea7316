//! The geometric criterion's pixel footprint (thesis eq. 5.6/5.7) at its edges: the image centre
//! (x_es = 0), points right in front of the eye, points 1e4 model sizes away, and behind the eye.
//! It must be finite everywhere and match the exact width of a pixel's frustum.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::raycast::View;
use isovox_core::scene::Camera;

fn view() -> View {
    let cam = Camera {
        eye: [0.0, 0.0, 5.0],
        target: [0.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 45.0,
        resolution: [256, 192],
        near: 0.01,
        far: 100.0,
    };
    View::new(&cam)
}

/// The exact width and height of pixel footprints at depth `d` on the view axis.
fn exact(v: &View, d: f64) -> (f64, f64) {
    (
        2.0 * d * v.tan_half_fov_y * v.aspect / v.width as f64,
        2.0 * d * v.tan_half_fov_y / v.height as f64,
    )
}

#[test]
fn footprint_at_the_image_centre_is_finite_and_exact() {
    let v = view();
    for d in [1e-6, 1e-3, 0.5, 5.0, 1e4 * 2.0] {
        let x = v.eye + d * v.forward;
        let (w, h) = v.pixel_footprint(x);
        let (ew, eh) = exact(&v, d);
        assert!(
            w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0,
            "d = {d}: ({w}, {h})"
        );
        // eq. 5.6 at x = 0 is p d / (A + p): the exact width to O(p / A) (0.4% at 256 pixels).
        assert!(
            (w / ew - 1.0).abs() < 5e-3 && (h / eh - 1.0).abs() < 5e-3,
            "d = {d}: {w} vs {ew}, {h} vs {eh}"
        );
        assert!((v.pixel_radius(x) - 0.5 * w.min(h)).abs() <= 1e-15 * d.max(1.0));
    }
}

#[test]
fn footprint_grows_linearly_with_depth_and_vanishes_at_the_eye() {
    let v = view();
    let off = 0.3 * v.right + 0.2 * v.up;
    let r1 = v.pixel_radius(v.eye + 1.0 * (v.forward + off));
    let r2 = v.pixel_radius(v.eye + 2.0 * (v.forward + off));
    assert!((r2 / r1 - 2.0).abs() < 1e-9, "{r1} {r2}");
    // Right in front of the near plane and at the eye.
    let r = v.pixel_radius(v.eye + 1e-9 * v.forward);
    assert!((0.0..1e-10).contains(&r));
    assert_eq!(v.pixel_radius(v.eye), 0.0);
    // Behind the eye: never good enough for the grid.
    assert_eq!(v.pixel_radius(v.eye - v.forward), 0.0);
    // 1e4 model sizes away: finite, and large.
    let far = v.pixel_radius(v.eye + 1e4 * v.forward);
    assert!(far.is_finite() && far > 10.0, "{far}");
    // NaN input gives 0, not NaN.
    assert_eq!(v.pixel_radius(DVec3::NAN), 0.0);
}

#[test]
fn off_axis_pixels_have_a_smaller_radius() {
    // The frustum of an off-axis pixel, measured perpendicular to z, is no wider than on axis at
    // the same depth (eq. 5.6 with |x| > 0 has a larger denominator).
    let v = view();
    let on = v.pixel_radius(v.eye + 3.0 * v.forward);
    let off = v.pixel_radius(v.eye + 3.0 * v.forward + 1.0 * v.right);
    assert!(off < on && off > 0.5 * on, "{off} vs {on}");
}

/// `View::pixel_radius_bounds` holds every point of a box, and is tight at the box's extreme
/// corners: boxes in front, beside, across the view axis and reaching behind the eye.
#[test]
fn radius_bounds_contain_every_point_of_the_box() {
    use isovox_core::volume::Aabb;
    let v = view();
    let boxes = [
        (DVec3::new(-0.5, -0.5, -0.5), DVec3::new(0.5, 0.5, 0.5)),
        (DVec3::new(1.0, 0.2, -3.0), DVec3::new(1.5, 0.9, -1.0)),
        (DVec3::new(-2.0, -1.0, 4.0), DVec3::new(-1.0, 1.0, 4.9)),
        (DVec3::new(-1.0, -1.0, 3.0), DVec3::new(1.0, 1.0, 7.0)),
    ];
    for (k, (lo, hi)) in boxes.into_iter().enumerate() {
        let b = Aabb { min: lo, max: hi };
        let (rmin, rmax) = v.pixel_radius_bounds(&b);
        assert!(
            rmin.is_finite() && rmax.is_finite() && rmin <= rmax,
            "box {k}: {rmin} {rmax}"
        );
        let (mut seen_lo, mut seen_hi) = (f64::INFINITY, 0.0f64);
        let n = 24;
        for i in 0..=n {
            for j in 0..=n {
                for l in 0..=n {
                    let t = DVec3::new(i as f64, j as f64, l as f64) / n as f64;
                    let r = v.pixel_radius(lo + (hi - lo) * t);
                    assert!(
                        r >= rmin * (1.0 - 1e-12) && r <= rmax * (1.0 + 1e-12),
                        "box {k}: r {r} outside [{rmin}, {rmax}] at {t}"
                    );
                    seen_lo = seen_lo.min(r);
                    seen_hi = seen_hi.max(r);
                }
            }
        }
        // Not vacuous: within 25% of what the points reach (the box of the eye-space corners is
        // larger than the box itself when the view is oblique).
        assert!(
            seen_hi >= 0.75 * rmax,
            "box {k}: max {rmax}, points reach {seen_hi}"
        );
        assert!(
            rmin >= 0.75 * seen_lo,
            "box {k}: min {rmin}, points reach {seen_lo}"
        );
    }
    // A box reaching the eye plane: the criterion can fail there (min 0).
    let b = Aabb {
        min: DVec3::new(-1.0, -1.0, 4.0),
        max: DVec3::new(1.0, 1.0, 6.0),
    };
    assert_eq!(v.pixel_radius_bounds(&b).0, 0.0);
}
