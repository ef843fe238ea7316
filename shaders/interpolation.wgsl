// Scalar interpolation between samples.

// The scalar between two samples (raycast.rs `ScalarInterpolation`): linear unless the scene
// asks for cubic Hermite, which needs the field's derivative along the ray at every sample.
override HERMITE: bool = false;

// raycast.rs `cubic_hermite`: at f in [0, 1], end derivatives d0, d1 scaled by the length.
fn cubic_hermite(s0: f32, s1: f32, d0: f32, d1: f32, f: f32) -> f32 {
    let f2 = f * f;
    let f3 = f2 * f;
    return (2.0 * f3 - 3.0 * f2 + 1.0) * s0 + (f3 - 2.0 * f2 + f) * d0 + (3.0 * f2 - 2.0 * f3) * s1
        + (f3 - f2) * d1;
}
