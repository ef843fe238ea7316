//! The flags several subcommands share, as clap `Args` groups flattened into each subcommand's
//! own struct, and the parsers of their values: one help text and one parser per flag, however
//! many subcommands take it.

use isovox_core::scene::{
    ClipPlane, Isosurface, Method, RenderSettings, ScalarInterpolation, Slice,
};
use std::path::PathBuf;

/// Where a model file's scalar field comes from, when it is not in the geometry file.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FieldArgs {
    /// A second `.g2` of dim 1 on the same bases: the scalar field.
    #[arg(long)]
    pub field_file: Option<PathBuf>,
    /// Field name in an IFEM HDF5 file (e.g. "von Mises stress"); without it, the fields are
    /// listed.
    #[arg(long)]
    pub field: Option<String>,
    /// Time level in an IFEM HDF5 file (default: the first).
    #[arg(long)]
    pub level: Option<usize>,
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
