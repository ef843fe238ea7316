//! WGSL sources and their composition.
//!
//! The shaders live in `shaders/` at the workspace root. A line `//#import NAME` pulls in the
//! module `NAME` (depth first); each module is included once per composed shader, so shared
//! modules (`model`, `spline`) are written and imported once. A CPU-only test composes and
//! validates every shader with naga.

/// Every WGSL module: (name, source).
pub const MODULES: &[(&str, &str)] = &[
    ("model", include_str!("../../../shaders/model.wgsl")),
    ("spline", include_str!("../../../shaders/spline.wgsl")),
    ("derived", include_str!("../../../shaders/derived.wgsl")),
    ("faces", include_str!("../../../shaders/faces.wgsl")),
    ("eval", include_str!("../../../shaders/eval.wgsl")),
    ("voxelize", include_str!("../../../shaders/voxelize.wgsl")),
    ("mip", include_str!("../../../shaders/mip.wgsl")),
    (
        "grid_probe",
        include_str!("../../../shaders/grid_probe.wgsl"),
    ),
    ("raycast", include_str!("../../../shaders/raycast.wgsl")),
    ("clip", include_str!("../../../shaders/clip.wgsl")),
    (
        "interpolation",
        include_str!("../../../shaders/interpolation.wgsl"),
    ),
    ("shading", include_str!("../../../shaders/shading.wgsl")),
    ("composite", include_str!("../../../shaders/composite.wgsl")),
    ("surfaces", include_str!("../../../shaders/surfaces.wgsl")),
    (
        "preintegration",
        include_str!("../../../shaders/preintegration.wgsl"),
    ),
    (
        "empty_space",
        include_str!("../../../shaders/empty_space.wgsl"),
    ),
    (
        "grid_sample",
        include_str!("../../../shaders/grid_sample.wgsl"),
    ),
    ("lod", include_str!("../../../shaders/lod.wgsl")),
    ("intersect", include_str!("../../../shaders/intersect.wgsl")),
    (
        "boundary_fields",
        include_str!("../../../shaders/boundary_fields.wgsl"),
    ),
    ("march", include_str!("../../../shaders/march.wgsl")),
    (
        "grid_march",
        include_str!("../../../shaders/grid_march.wgsl"),
    ),
    (RAYCASTER, RAYCASTER_ROOT),
];

/// The ray-caster's shader module: its kernels, each in its stage's file (`intersect_pixels`,
/// `segment_fields`, `march_pixels` and the plain grid frames' `march_grid_pixels`), composed into one module so that
/// every pipeline shares one set of overrides and bindings.
pub const RAYCASTER: &str = "raycaster";

const RAYCASTER_ROOT: &str =
    "//#import intersect\n//#import boundary_fields\n//#import march\n//#import grid_march\n";

/// A shader composition error (a missing module or an import cycle).
#[derive(Debug, thiserror::Error)]
pub enum ShaderError {
    #[error("WGSL module '{0}' not found (imported from '{1}')")]
    Missing(String, String),
    #[error("WGSL import cycle through '{0}'")]
    Cycle(String),
}

fn source(name: &str) -> Option<&'static str> {
    MODULES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// Composes module `name` with its imports into one WGSL source.
pub fn compose(name: &str) -> Result<String, ShaderError> {
    let mut out = String::new();
    let mut done = Vec::new();
    let mut stack = Vec::new();
    include(name, "<root>", &mut out, &mut done, &mut stack)?;
    Ok(out)
}

fn include<'a>(
    name: &'a str,
    from: &str,
    out: &mut String,
    done: &mut Vec<&'a str>,
    stack: &mut Vec<&'a str>,
) -> Result<(), ShaderError> {
    if done.contains(&name) {
        return Ok(());
    }
    if stack.contains(&name) {
        return Err(ShaderError::Cycle(name.to_string()));
    }
    let src =
        source(name).ok_or_else(|| ShaderError::Missing(name.to_string(), from.to_string()))?;
    stack.push(name);
    for line in src.lines() {
        if let Some(dep) = line.trim().strip_prefix("//#import ") {
            let dep = MODULES.iter().map(|(n, _)| *n).find(|n| *n == dep.trim());
            match dep {
                Some(d) => include(d, name, out, done, stack)?,
                None => {
                    return Err(ShaderError::Missing(
                        line.trim()[10..].trim().to_string(),
                        name.to_string(),
                    ));
                }
            }
        }
    }
    stack.pop();
    out.push_str(&format!("// ---- module {name} ----\n"));
    out.push_str(src);
    out.push('\n');
    done.push(name);
    Ok(())
}

/// The value of a WGSL constant shared with Rust.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SharedValue {
    U32(u32),
    F32(f32),
}

/// Every WGSL `const` whose value comes from Rust, with the Rust value (f64 values as the f32
/// the shader computes with): `tests/layouts.rs` compares them with naga's values.
#[doc(hidden)]
pub fn shared_constants() -> Vec<(&'static str, SharedValue)> {
    use crate::raycast::{BlockCriterion, kernel_id};
    use SharedValue::{F32, U32};
    use isovox_core::derived::DerivedField;
    use isovox_core::scene::Method;
    use isovox_core::{empty_space, gpu_types, intersect, inversion, raycast};
    let method = |m: Method| U32(kernel_id(m));
    vec![
        ("MAX_SEGMENTS", U32(crate::raycast::MAX_SEGMENTS as u32)),
        ("MAX_STARTS", U32(crate::raycast::MAX_STARTS as u32)),
        (
            "MAX_CLIP_PLANES",
            U32(isovox_core::scene::MAX_CLIP_PLANES as u32),
        ),
        (
            "MAX_ISOSURFACES",
            U32(isovox_core::scene::MAX_ISOSURFACES as u32),
        ),
        ("MAX_SLICES", U32(isovox_core::scene::MAX_SLICES as u32)),
        ("MAX_PROBES", U32(raycast::surfaces::MAX_PROBES)),
        (
            "DERIVED_DET_JACOBIAN",
            U32(DerivedField::DetJacobian.kernel_id()),
        ),
        (
            "DERIVED_SCALED_JACOBIAN",
            U32(DerivedField::ScaledJacobian.kernel_id()),
        ),
        (
            "DERIVED_GRADIENT_MAGNITUDE",
            U32(DerivedField::GradientMagnitude.kernel_id()),
        ),
        (
            "DERIVED_MAGNITUDE",
            U32(DerivedField::Magnitude.kernel_id()),
        ),
        (
            "DERIVED_STEP",
            F32(isovox_core::derived::DERIVED_STEP as f32),
        ),
        ("TILE", U32(raycast::TILE)),
        ("STATS_TRUNCATED", U32(crate::raycast::params::TRUNCATED)),
        ("CUT_NEWTON_ITERS", U32(raycast::CUT_NEWTON_ITERS)),
        ("MAX_CROSSINGS", U32(raycast::march::MAX_CROSSINGS)),
        ("NO_NEIGHBOUR", U32(gpu_types::NO_NEIGHBOUR)),
        (
            "ADAPTIVE_MAX_STEPS",
            F32(raycast::ADAPTIVE_MAX_STEPS as f32),
        ),
        ("POLISH_ITERS", U32(intersect::POLISH_ITERS)),
        ("MAX_HALVINGS", U32(intersect::MAX_HALVINGS)),
        (
            "RESIDUAL_FLOOR_ULPS",
            F32(intersect::RESIDUAL_FLOOR_ULPS as f32),
        ),
        ("TANGENT_COS", F32(intersect::TANGENT_COS as f32)),
        (
            "DEGENERATE_NORMAL",
            F32(intersect::DEGENERATE_NORMAL as f32),
        ),
        ("F32_EPSILON", F32(f32::EPSILON)),
        (
            "PRE_MIN_ALPHA",
            F32(isovox_core::preintegration::MIN_ALPHA as f32),
        ),
        (
            "EMPTY_MARGIN_CELLS",
            F32(empty_space::EMPTY_MARGIN_CELLS as f32),
        ),
        ("EMPTY_NO_MATERIAL", U32(empty_space::FLAG_NO_MATERIAL)),
        ("EMPTY_TRANSPARENT", U32(empty_space::FLAG_TRANSPARENT)),
        ("EMPTY_RUN_BRICKS", U32(empty_space::MAX_RUN_BRICKS)),
        ("M_DIRECT", method(Method::Direct)),
        ("M_VOXELIZED", method(Method::Voxelized)),
        ("M_THIN", method(Method::ThinBoundaryAccurate)),
        ("M_THICK", method(Method::ThickBoundaryAccurate)),
        ("M_HYBRID_THIN", method(Method::HybridDirectThin)),
        ("M_HYBRID_THICK", method(Method::HybridDirectThick)),
        ("M_HYBRID_VOXELIZED", method(Method::HybridDirectVoxelized)),
        ("M_LOD", method(Method::LodHierarchy)),
        (
            "CRITERION_PER_SAMPLE",
            U32(BlockCriterion::PerSample as u32),
        ),
        ("CRITERION_GRID", U32(BlockCriterion::Grid as u32)),
        ("INV_INSIDE", U32(inversion::InversionStatus::Inside as u32)),
        (
            "INV_OUTSIDE",
            U32(inversion::InversionStatus::Outside as u32),
        ),
        (
            "INV_NOT_CONVERGED",
            U32(inversion::InversionStatus::NotConverged as u32),
        ),
        ("STATIONARY_RATIO", F32(inversion::STATIONARY_RATIO as f32)),
        ("MAX_ORDER", U32(isovox_core::knots::MAX_ORDER as u32)),
        (
            "COEF_TEXELS_WIDTH",
            U32(gpu_types::COEF_TEXELS_WIDTH as u32),
        ),
        (
            "FACE_TEXELS_WIDTH",
            U32(gpu_types::FACE_TEXELS_WIDTH as u32),
        ),
        ("PATCH_TEXELS", U32(gpu_types::PATCH_TEXELS as u32)),
    ]
}
