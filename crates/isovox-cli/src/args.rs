//! The flags several subcommands share, as clap `Args` groups flattened into each subcommand's
//! own struct, and the parsers of their values: one help text and one parser per flag, however
//! many subcommands take it.

use isovox_core::derived::DerivedField;
use isovox_core::scene::{
    ClipPlane, Isosurface, MAX_ISOSURFACES, MAX_SLICES, Method, RenderSettings,
    ScalarInterpolation, Slice,
};
use std::path::PathBuf;

/// Where a model file's scalar field comes from, when it is not in the geometry file.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FieldArgs {
    /// A second `.g2` of dim 1 on the same bases: the scalar field.
    #[arg(long)]
    pub field_file: Option<PathBuf>,
    /// Field name in an IFEM HDF5 file (e.g. "von Mises stress"); without it, the fields are
    /// listed. A field with 3 components ("u"), or three scalar fields (X,Y,Z), is a vector
    /// field shown by its magnitude; "u[1]" is one component.
    #[arg(long)]
    pub field: Option<String>,
    /// Time level in an IFEM HDF5 file (default: the first).
    #[arg(long)]
    pub level: Option<usize>,
    /// Show the deformed shape phi + S u, exactly on the spline: u is a vector field of an IFEM
    /// HDF5 result (NAME, 3 components, e.g. "u") or three scalar fields (X,Y,Z), at the
    /// shown field's level; S is `--displacement-scale`. A scene's `model.displacement`.
    #[arg(long, value_name = "NAME[,NAME,NAME]")]
    pub displacement: Option<String>,
    /// The scale S of `--displacement` (default 1; with a scene, replaces its
    /// `model.displacement_scale`).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub displacement_scale: Option<f64>,
    /// Show a field derived from the splines instead of the model's: `det_jacobian`,
    /// `scaled_jacobian` (mesh quality: 1 orthogonal, 0 degenerate, < 0 folded; the default of
    /// a model without a field), `gradient_magnitude` (|J^-T grad rho|) or `magnitude` (|u| of
    /// the vector field: the default of one). A scene's `model.derived`.
    #[arg(long, value_name = "NAME", value_parser = parse_derived)]
    pub derived: Option<DerivedField>,
}

/// A `--derived` name.
pub fn parse_derived(s: &str) -> Result<DerivedField, String> {
    DerivedField::parse(s).ok_or_else(|| {
        let names: Vec<_> = DerivedField::ALL.iter().map(|d| d.name()).collect();
        format!(
            "'{s}' is not a derived field; use one of {}",
            names.join(", ")
        )
    })
}

/// The image size and the voxel grid of a render.
#[derive(clap::Args, Debug, Clone)]
pub struct ImageArgs {
    /// Voxel grid for the grid methods: `N` per axis or `NXxNYxNZ` (default: the scene's).
    #[arg(long, value_parser = parse_res, allow_hyphen_values = true)]
    pub grid: Option<Resolution>,
    /// Image size `WxH` (default: the scene's).
    #[arg(long, value_parser = parse_size, allow_hyphen_values = true)]
    pub size: Option<[u32; 2]>,
}

/// The rendering effects a scene sets and the command line can switch on (or off) for a run.
#[derive(clap::Args, Debug, Clone)]
pub struct EffectArgs {
    /// The scalar between two samples: `linear` (the thesis') or `cubic_hermite` (from the
    /// field's derivative along the ray; the same accuracy at a larger step) (default: the
    /// scene's).
    #[arg(long, value_parser = parse_interpolation)]
    pub interpolation: Option<ScalarInterpolation>,
    /// More supersampling where the scalar crosses the transfer function fast between two
    /// samples (sub-steps of 1/16 of its smallest point spacing, at most 256; never fewer
    /// than the scene's `supersampling`).
    #[arg(long)]
    pub adaptive_supersampling: bool,
    /// Take every sample: no empty-space skipping even where the transfer function makes
    /// bricks of the field transparent (the scene's `render.empty_space_skipping = false`).
    #[arg(long)]
    pub no_empty_space_skipping: bool,
    /// A grid without the boundary layer: thin and hybrid direct/thin skip the samples whose
    /// voxels reach outside the model, as in the thesis (the scene's
    /// `render.boundary_layer = false`).
    #[arg(long)]
    pub no_boundary_layer: bool,
    /// Pre-integrated transfer function: one lookup per interval in a table of the function
    /// integrated over one step between every pair of values, in place of the
    /// supersampling sub-steps (the scene's `render.pre_integration`; linear interpolation
    /// only).
    #[arg(long)]
    pub pre_integration: bool,
}

impl EffectArgs {
    /// The scene's settings with these flags applied. Fails where pre-integration meets a
    /// scalar that is not linear (a cubic Hermite scalar is not a function of the two end
    /// values); the caller names the place in its message.
    pub fn apply(&self, render: &mut RenderSettings) -> Result<(), PreIntegrationNeedsLinear> {
        if let Some(i) = self.interpolation {
            render.interpolation = i;
        }
        render.adaptive_supersampling |= self.adaptive_supersampling;
        render.empty_space_skipping &= !self.no_empty_space_skipping;
        render.boundary_layer &= !self.no_boundary_layer;
        render.pre_integration |= self.pre_integration;
        if render.pre_integration && render.interpolation != ScalarInterpolation::Linear {
            return Err(PreIntegrationNeedsLinear);
        }
        Ok(())
    }
}

/// Pre-integration was asked for with a scalar interpolation other than linear.
#[derive(Debug)]
pub struct PreIntegrationNeedsLinear;

impl std::fmt::Display for PreIntegrationNeedsLinear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(
            "pre-integration needs linear interpolation (a cubic Hermite scalar is not a function of the two end values)",
        )
    }
}

impl std::error::Error for PreIntegrationNeedsLinear {}

/// The isosurfaces and slices a run adds to its scene (`render`, and every case of `sweep`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SurfaceArgs {
    /// An isosurface at the field value VALUE, in the transfer function's colour there and
    /// opaque; with R,G,B,A (each in [0, 1]): in linear RGB R,G,B with opacity A. Added to the
    /// scene's `[[render.isosurface]]`, repeatable (at most 8 in all).
    #[arg(
        long = "isosurface",
        value_name = "VALUE[,R,G,B,A]",
        value_parser = parse_isosurface,
        allow_hyphen_values = true
    )]
    pub isosurfaces: Vec<Isosurface>,
    /// A slice `OX,OY,OZ,NX,NY,NZ`: the plane through the origin O with normal N, drawn opaque
    /// in the transfer function's colours where it cuts the model. Added to the scene's
    /// `[[render.slice]]`, repeatable (at most 6 in all).
    #[arg(
        long = "slice",
        value_name = "OX,OY,OZ,NX,NY,NZ",
        value_parser = parse_slice,
        allow_hyphen_values = true
    )]
    pub slices: Vec<Slice>,
}

impl SurfaceArgs {
    /// Appends the flags' surfaces to the scene's; fails where they make more than the
    /// ray-caster holds.
    pub fn apply(&self, render: &mut RenderSettings) -> anyhow::Result<()> {
        append(
            "--isosurface",
            "isosurfaces",
            &mut render.isosurfaces,
            &self.isosurfaces,
            MAX_ISOSURFACES,
        )?;
        append(
            "--slice",
            "slices",
            &mut render.slices,
            &self.slices,
            MAX_SLICES,
        )
    }
}

/// Appends the `flag`'s values to the scene's list; fails where they make more than `max`
/// (the ray-caster's view parameters hold that many), saying how many came from where.
pub fn append<T: Copy>(
    flag: &str,
    what: &str,
    list: &mut Vec<T>,
    given: &[T],
    max: usize,
) -> anyhow::Result<()> {
    let in_scene = list.len();
    list.extend_from_slice(given);
    if list.len() > max {
        anyhow::bail!(
            "{flag}: {} {what} ({in_scene} in the scene, {} given); at most {max} are supported",
            list.len(),
            given.len()
        );
    }
    Ok(())
}

/// A grid resolution from the command line.
#[derive(Clone, Copy, Debug)]
pub enum Resolution {
    Cubic(u32),
    PerAxis([u32; 3]),
}

pub fn parse_method(s: &str) -> Result<Method, String> {
    Method::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown method '{s}' (one of: {})", names.join(", "))
    })
}

pub fn parse_interpolation(s: &str) -> Result<ScalarInterpolation, String> {
    ScalarInterpolation::parse(s).ok_or_else(|| {
        let names: Vec<&str> = ScalarInterpolation::ALL.iter().map(|m| m.name()).collect();
        format!("unknown interpolation '{s}' (one of: {})", names.join(", "))
    })
}

/// Comma-separated finite numbers (a plane, an isosurface).
fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("'{t}' is not a finite number"))
        })
        .collect()
}

/// A plane `OX,OY,OZ,NX,NY,NZ` (origin, nonzero normal), as `--clip` and `--slice` take it.
fn parse_plane(s: &str) -> Result<([f64; 3], [f64; 3]), String> {
    let v = numbers(s)?;
    let [ox, oy, oz, nx, ny, nz] = v[..] else {
        return Err(format!(
            "'{s}' is not OX,OY,OZ,NX,NY,NZ (six numbers: the plane's origin and normal)"
        ));
    };
    if [nx, ny, nz] == [0.0; 3] {
        return Err(format!("'{s}': the normal is zero"));
    }
    Ok(([ox, oy, oz], [nx, ny, nz]))
}

pub fn parse_clip(s: &str) -> Result<ClipPlane, String> {
    let (origin, normal) = parse_plane(s)?;
    Ok(ClipPlane { origin, normal })
}

pub fn parse_slice(s: &str) -> Result<Slice, String> {
    let (origin, normal) = parse_plane(s)?;
    Ok(Slice { origin, normal })
}

/// `VALUE` (the transfer function's colour, opaque) or `VALUE,R,G,B,A` (linear RGB and
/// opacity, each in [0, 1]), the checks of the scene's `[[render.isosurface]]`.
pub fn parse_isosurface(s: &str) -> Result<Isosurface, String> {
    let v = numbers(s)?;
    match v[..] {
        [value] => Ok(Isosurface::at(value)),
        [value, r, g, b, a] => {
            for (name, x) in [("R", r), ("G", g), ("B", b), ("A", a)] {
                if !(0.0..=1.0).contains(&x) {
                    return Err(format!("'{s}': {name} {x} is outside [0, 1]"));
                }
            }
            Ok(Isosurface {
                value,
                color: Some([r as f32, g as f32, b as f32]),
                opacity: a as f32,
            })
        }
        _ => Err(format!(
            "'{s}' is not VALUE or VALUE,R,G,B,A (the level alone, in the transfer function's \
             colour and opaque; or the level, a colour and an opacity, each in [0, 1])"
        )),
    }
}

pub fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not WxH (e.g. 256x192)"))?;
    let p = |t: &str| -> Result<u32, String> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a positive whole number"))?;
        if (1..=16384).contains(&v) {
            Ok(v)
        } else {
            Err(format!("{v} is outside 1..=16384"))
        }
    };
    Ok([p(w)?, p(h)?])
}

pub fn parse_res(s: &str) -> Result<Resolution, String> {
    let parse = |t: &str| -> Result<u32, String> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a positive whole number"))?;
        if v == 0 {
            Err("a resolution must be at least 1".into())
        } else {
            Ok(v)
        }
    };
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    match parts.as_slice() {
        [n] => Ok(Resolution::Cubic(parse(n)?)),
        [a, b, c] => Ok(Resolution::PerAxis([parse(a)?, parse(b)?, parse(c)?])),
        _ => Err(format!("'{s}' is neither N nor NXxNYxNZ")),
    }
}
