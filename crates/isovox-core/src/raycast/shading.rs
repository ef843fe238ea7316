//! Local illumination from the field's gradient (twin of the shading functions of the WGSL
//! ray-caster): a headlight, two-sided, so that the lighting does not depend on which way the
//! gradient points, and the world-space gradient through the map's Jacobian.

use glam::DVec3;

/// A sample's lighting `[factor on the colour, specular term]` for the world-space field
/// gradient `grad` seen along the unit ray direction `dir` (a headlight: l = h = -dir,
/// two-sided). A zero or non-finite gradient (a flat field) is lit as facing the light. Twin of
/// `light_of` in shading.wgsl.
pub fn light_of(sh: &crate::scene::Shading, grad: DVec3, dir: DVec3) -> [f64; 2] {
    let g2 = grad.length_squared();
    let c = if g2 > 0.0 && g2.is_finite() {
        (grad.dot(dir).abs() / g2.sqrt()).min(1.0)
    } else {
        1.0
    };
    [
        sh.ambient + sh.diffuse * c,
        sh.specular * c.powf(sh.shininess),
    ]
}

/// The world-space gradient `J^-T g` of a field with parameter gradient `g` where the map's
/// Jacobian is `j` (zero where `j` is singular). Twin of `world_gradient` in shading.wgsl.
pub fn world_gradient(j: glam::DMat3, g: DVec3) -> DVec3 {
    let det = j.determinant();
    if det == 0.0 || !det.is_finite() {
        return DVec3::ZERO;
    }
    j.transpose().inverse() * g
}
