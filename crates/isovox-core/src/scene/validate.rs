//! Semantic checks of a parsed scene ([`Scene::validate`]): each names the key path of the first
//! problem it finds.

use super::{
    MAX_CLIP_PLANES, MAX_ISOSURFACES, MAX_SLICES, ModelSource, ScalarInterpolation, Scene,
    TfDomain, TransferFunctionSpec, VoxelResolution, preset, preset_names,
};
use crate::builtin;
use crate::deform::{Displacement, VectorFields};

/// Largest image side accepted.
pub const MAX_RESOLUTION: u32 = 16384;
/// Largest voxel-grid side accepted.
pub const MAX_VOXEL_RESOLUTION: u32 = 4096;
/// Largest number of supersampling steps accepted.
pub const MAX_SUPERSAMPLING: u32 = 1000;
/// Largest Newton iteration cap accepted.
pub const MAX_NEWTON_ITERS: u32 = 256;

/// A semantic error in a scene: the key path (as serde_path_to_error writes it) and the problem.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ValidationError {
    pub key: String,
    pub message: String,
}

fn fail(key: impl Into<String>, message: impl Into<String>) -> Result<(), ValidationError> {
    Err(ValidationError {
        key: key.into(),
        message: message.into(),
    })
}

fn check(
    ok: bool,
    key: impl Into<String>,
    message: impl FnOnce() -> String,
) -> Result<(), ValidationError> {
    if ok { Ok(()) } else { fail(key, message()) }
}

impl Scene {
    /// Semantic checks; the first problem found, with its key path.
    pub fn validate(&self) -> Result<(), ValidationError> {
        for (i, c) in self.background.iter().enumerate() {
            check((0.0..=1.0).contains(c), format!("background[{i}]"), || {
                format!("colour channel {c} is outside [0, 1]")
            })?;
        }
        self.validate_model()?;
        self.validate_camera()?;
        self.validate_transfer_function()?;
        self.validate_render()?;
        self.validate_clip_planes()?;
        self.validate_isosurfaces()?;
        self.validate_slices()?;
        self.validate_shading()
    }

    fn validate_shading(&self) -> Result<(), ValidationError> {
        let Some(sh) = &self.render.shading else {
            return Ok(());
        };
        for (key, v, max) in [
            ("ambient", sh.ambient, 10.0),
            ("diffuse", sh.diffuse, 10.0),
            ("specular", sh.specular, 10.0),
        ] {
            check(
                v.is_finite() && (0.0..=max).contains(&v),
                format!("render.shading.{key}"),
                || format!("{v} must be in [0, {max}]"),
            )?;
        }
        check(
            sh.shininess.is_finite() && sh.shininess > 0.0 && sh.shininess <= 1000.0,
            "render.shading.shininess",
            || format!("{} must be in (0, 1000]", sh.shininess),
        )
    }

    fn validate_clip_planes(&self) -> Result<(), ValidationError> {
        let planes: Vec<_> = self
            .render
            .clip_planes
            .iter()
            .map(|c| (c.origin, c.normal))
            .collect();
        validate_planes(
            &planes,
            "render.clip_plane",
            "clipping planes",
            MAX_CLIP_PLANES,
        )
    }

    /// Isosurfaces: how many (the ray-caster's view parameters hold [`MAX_ISOSURFACES`]), a
    /// finite level, and colour and opacity in [0, 1] (the compositing assumes both).
    fn validate_isosurfaces(&self) -> Result<(), ValidationError> {
        let surfaces = &self.render.isosurfaces;
        check(
            surfaces.len() <= MAX_ISOSURFACES,
            "render.isosurface",
            || {
                format!(
                    "{} isosurfaces; at most {MAX_ISOSURFACES} are supported",
                    surfaces.len()
                )
            },
        )?;
        for (k, s) in surfaces.iter().enumerate() {
            check(
                s.value.is_finite(),
                format!("render.isosurface[{k}].value"),
                || format!("{} is not finite", s.value),
            )?;
            for (i, c) in s.color.iter().flatten().enumerate() {
                check(
                    c.is_finite() && (0.0..=1.0).contains(c),
                    format!("render.isosurface[{k}].color[{i}]"),
                    || format!("colour channel {c} is outside [0, 1]"),
                )?;
            }
            check(
                s.opacity.is_finite() && (0.0..=1.0).contains(&s.opacity),
                format!("render.isosurface[{k}].opacity"),
                || format!("opacity {} is outside [0, 1]", s.opacity),
            )?;
        }
        Ok(())
    }

    /// Slices: how many (at most [`MAX_SLICES`]), a finite origin and a finite nonzero normal,
    /// as the clipping planes.
    fn validate_slices(&self) -> Result<(), ValidationError> {
        let planes: Vec<_> = self
            .render
            .slices
            .iter()
            .map(|s| (s.origin, s.normal))
            .collect();
        validate_planes(&planes, "render.slice", "slices", MAX_SLICES)
    }

    fn validate_model(&self) -> Result<(), ValidationError> {
        match &self.model {
            ModelSource::Builtin { name, .. } => match builtin::check(name) {
                Ok(()) => Ok(()),
                Err(e) => fail("model.builtin", e.to_string()),
            },
            ModelSource::File {
                path,
                field_path,
                field_name,
                displacement,
                ..
            } => {
                check(!path.as_os_str().is_empty(), "model.path", || {
                    "the path is empty".into()
                })?;
                if let Some(f) = field_path {
                    check(!f.as_os_str().is_empty(), "model.field_path", || {
                        "the path is empty".into()
                    })?;
                }
                if let Some(n) = field_name {
                    check(!n.is_empty(), "model.field_name", || {
                        "the field name is empty".into()
                    })?;
                }
                match displacement {
                    Some(d) => validate_displacement(d),
                    None => Ok(()),
                }
            }
        }
    }

    fn validate_camera(&self) -> Result<(), ValidationError> {
        let c = &self.camera;
        for (key, v) in [("eye", c.eye), ("target", c.target), ("up", c.up)] {
            for (i, x) in v.iter().enumerate() {
                check(x.is_finite(), format!("camera.{key}[{i}]"), || {
                    format!("{x} is not finite")
                })?;
            }
        }
        let dir = c.target() - c.eye();
        // Largest coordinates, not lengths: `length()` overflows for coordinates near 1e308.
        let scale = c
            .eye()
            .abs()
            .max_element()
            .max(c.target().abs().max_element())
            .max(1.0);
        check(dir.length().is_finite(), "camera.target", || {
            format!(
                "the distance from the eye {:?} to the target {:?} is not finite: the coordinates are too large",
                c.eye, c.target
            )
        })?;
        check(dir.length() > 1e-12 * scale, "camera.target", || {
            format!(
                "the target {:?} equals the eye: no view direction",
                c.target
            )
        })?;
        let up = c.up();
        let up_scale = up.abs().max_element();
        check(up_scale > 0.0, "camera.up", || {
            "the up vector is zero".into()
        })?;
        // Scaled first, so that an up vector like [1e308, 1e308, 0] normalizes.
        let sin = (up / up_scale).normalize().cross(dir.normalize()).length();
        check(sin > 1e-6, "camera.up", || {
            format!(
                "the up vector {:?} is parallel to the view direction {:?}",
                c.up,
                dir.normalize().to_array()
            )
        })?;
        check(
            c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0,
            "camera.fov_y_deg",
            || {
                format!(
                    "the field of view {} must be in (0, 180) degrees",
                    c.fov_y_deg
                )
            },
        )?;
        for (i, r) in c.resolution.iter().enumerate() {
            check(
                (1..=MAX_RESOLUTION).contains(r),
                format!("camera.resolution[{i}]"),
                || format!("{r} pixels is outside 1..={MAX_RESOLUTION}"),
            )?;
        }
        check(c.near.is_finite() && c.near > 0.0, "camera.near", || {
            format!("near {} must be finite and > 0", c.near)
        })?;
        check(c.far.is_finite() && c.far > c.near, "camera.far", || {
            format!("far {} must be finite and > near {}", c.far, c.near)
        })
    }

    fn validate_transfer_function(&self) -> Result<(), ValidationError> {
        let key = "transfer_function";
        let (points, domain, range) = match &self.transfer_function {
            TransferFunctionSpec::Preset { name, range } => match preset(name) {
                Some(p) => (p, TfDomain::Normalized, *range),
                None => {
                    return fail(
                        format!("{key}.preset"),
                        format!(
                            "unknown preset '{name}' (known: {})",
                            preset_names().join(", ")
                        ),
                    );
                }
            },
            TransferFunctionSpec::Points {
                points,
                domain,
                range,
            } => (points.as_slice(), *domain, *range),
        };
        check(points.len() >= 2, format!("{key}.points"), || {
            format!("needs at least 2 points, got {}", points.len())
        })?;
        for (i, p) in points.iter().enumerate() {
            let at = |c: usize| format!("{key}.points[{i}][{c}]");
            check(p[0].is_finite(), at(0), || {
                format!("value {} is not finite", p[0])
            })?;
            if domain == TfDomain::Normalized {
                check((0.0..=1.0).contains(&p[0]), at(0), || {
                    format!("value {} is outside [0, 1] (domain = \"normalized\")", p[0])
                })?;
            }
            if i > 0 {
                check(p[0] >= points[i - 1][0], at(0), || {
                    format!(
                        "value {} is below the previous {}: points must be sorted by value",
                        p[0],
                        points[i - 1][0]
                    )
                })?;
            }
            for c in 1..5 {
                check((0.0..=1.0).contains(&p[c]), at(c), || {
                    let what = if c == 4 { "alpha" } else { "colour channel" };
                    format!("{what} {} is outside [0, 1]", p[c])
                })?;
            }
        }
        let (first, last) = (points[0][0], points[points.len() - 1][0]);
        check(last > first, format!("{key}.points"), || {
            format!("the values span nothing ({first} .. {last})")
        })?;
        if let Some([lo, hi]) = range {
            check(
                domain == TfDomain::Normalized,
                format!("{key}.range"),
                || {
                    "`range` applies to normalized points only (domain = \"field\" values are already field values)".into()
                },
            )?;
            check(
                lo.is_finite() && hi.is_finite() && hi > lo,
                format!("{key}.range"),
                || format!("range [{lo}, {hi}] must be finite with lo < hi"),
            )?;
        }
        Ok(())
    }

    fn validate_render(&self) -> Result<(), ValidationError> {
        let r = &self.render;
        check(r.step.is_finite() && r.step > 0.0, "render.step", || {
            format!("step {} must be finite and > 0", r.step)
        })?;
        check(
            r.supersampling <= MAX_SUPERSAMPLING,
            "render.supersampling",
            || {
                format!(
                    "{} steps is above the limit of {MAX_SUPERSAMPLING}",
                    r.supersampling
                )
            },
        )?;
        check(
            r.early_termination_alpha > 0.0 && r.early_termination_alpha <= 1.0,
            "render.early_termination_alpha",
            || format!("{} must be in (0, 1]", r.early_termination_alpha),
        )?;
        check(
            (1..=MAX_NEWTON_ITERS).contains(&r.newton_max_iters),
            "render.newton_max_iters",
            || format!("{} is outside 1..={MAX_NEWTON_ITERS}", r.newton_max_iters),
        )?;
        check(
            r.newton_tolerance > 0.0 && r.newton_tolerance < 1.0,
            "render.newton_tolerance",
            || {
                format!(
                    "{} must be in (0, 1) (relative to the model size)",
                    r.newton_tolerance
                )
            },
        )?;
        let dims = r.voxel_resolution.dims();
        for (i, n) in dims.iter().enumerate() {
            let key = match r.voxel_resolution {
                VoxelResolution::Uniform(_) => "render.voxel_resolution".to_string(),
                VoxelResolution::PerAxis(_) => format!("render.voxel_resolution[{i}]"),
            };
            check((1..=MAX_VOXEL_RESOLUTION).contains(n), key, || {
                format!("{n} voxels is outside 1..={MAX_VOXEL_RESOLUTION}")
            })?;
        }
        check(
            !r.pre_integration || r.interpolation == ScalarInterpolation::Linear,
            "render.pre_integration",
            || {
                format!(
                    "pre-integration needs interpolation = \"linear\" (a cubic Hermite scalar \
                     is not a function of the two end values), not \"{}\"",
                    r.interpolation.name()
                )
            },
        )?;
        check(
            r.standard_length.is_finite() && r.standard_length > 0.0,
            "render.standard_length",
            || {
                format!(
                    "standard length {} must be finite and > 0",
                    r.standard_length
                )
            },
        )
    }
}

/// A displacement's names are not empty and its scale is finite (`model.displacement`,
/// `model.displacement_scale`).
fn validate_displacement(d: &Displacement) -> Result<(), ValidationError> {
    match &d.fields {
        VectorFields::Named(n) => check(!n.is_empty(), "model.displacement", || {
            "the field name is empty".into()
        })?,
        VectorFields::Components(c) => {
            for (i, n) in c.iter().enumerate() {
                check(!n.is_empty(), format!("model.displacement[{i}]"), || {
                    "the field name is empty".into()
                })?;
            }
        }
    }
    check(d.scale.is_finite(), "model.displacement_scale", || {
        format!("{} is not finite", d.scale)
    })
}

/// Planes `(origin, normal)` at `key` (`render.clip_plane`, `render.slice`): at most `max` (the
/// ray-caster's view parameters hold that many `what`), finite coordinates, a nonzero normal.
fn validate_planes(
    planes: &[([f64; 3], [f64; 3])],
    key: &str,
    what: &str,
    max: usize,
) -> Result<(), ValidationError> {
    check(planes.len() <= max, key, || {
        format!("{} {what}; at most {max} are supported", planes.len())
    })?;
    for (k, (origin, normal)) in planes.iter().enumerate() {
        for (name, v) in [("origin", origin), ("normal", normal)] {
            for (i, x) in v.iter().enumerate() {
                check(x.is_finite(), format!("{key}[{k}].{name}[{i}]"), || {
                    format!("{x} is not finite")
                })?;
            }
        }
        check(
            normal.iter().any(|x| *x != 0.0),
            format!("{key}[{k}].normal"),
            || "the normal is zero".into(),
        )?;
    }
    Ok(())
}
