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
