//! The scalar between two samples: linear (inline where the sub-steps are composited,
//! [`super::Accum::add_interval`]) or cubic Hermite from the field's derivative along the ray
//! at both ends, which follows a field that curves between samples at the cost of a gradient
//! per sample.

/// The cubic Hermite interpolant at `f` in [0, 1] of an interval from `s0` to `s1` whose end
/// derivatives, scaled by its length, are `d0` and `d1`. Twin of `cubic_hermite` in
/// interpolation.wgsl.
pub fn cubic_hermite(s0: f64, s1: f64, d0: f64, d1: f64, f: f64) -> f64 {
    let f2 = f * f;
    let f3 = f2 * f;
    (2.0 * f3 - 3.0 * f2 + 1.0) * s0
        + (f3 - 2.0 * f2 + f) * d0
        + (3.0 * f2 - 2.0 * f3) * s1
        + (f3 - f2) * d1
}
