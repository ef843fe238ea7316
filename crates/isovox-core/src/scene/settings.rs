//! How a scene renders: method, sampling, Newton inversion, voxel grid, clipping planes,
//! shading, scalar interpolation and the optional effects.

use super::Method;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The most clipping planes a scene may have (the ray-caster's view parameters hold this many).
pub const MAX_CLIP_PLANES: usize = 6;

/// A clipping plane through `origin` (world coordinates): it keeps the points `x` with
/// `dot(x - origin, normal) <= 0` and removes the side `normal` points to (ParaView's Clip).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipPlane {
    pub origin: [f64; 3],
    /// Any length but zero.
    pub normal: [f64; 3],
}

impl ClipPlane {
    /// The unit normal `n` and offset `c`: kept where `dot(n, x) <= c`.
    pub fn unit(&self) -> (DVec3, f64) {
        let n = DVec3::from_array(self.normal);
        let n = n / n.abs().max_element();
        let n = n.normalize();
        (n, n.dot(DVec3::from_array(self.origin)))
    }
}

/// The most isosurfaces a scene may have (the ray-caster's view parameters hold this many).
pub const MAX_ISOSURFACES: usize = 8;
/// The most slices a scene may have.
pub const MAX_SLICES: usize = 6;

/// An isosurface of the shown field (`[[render.isosurface]]`): the level set `rho = value`
/// (field units), found exactly on the spline along every ray, shaded with the field's gradient
/// (a headlight, two-sided) and composited in depth order with the volume.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Isosurface {
    pub value: f64,
    /// Linear RGB in [0, 1]; by default the transfer function's colour at `value`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<[f32; 3]>,
    /// In [0, 1] (default 1: opaque).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub opacity: f32,
}

impl Isosurface {
    /// An opaque isosurface at `value` in the transfer function's colour.
    pub fn at(value: f64) -> Self {
        Self {
            value,
            color: None,
            opacity: 1.0,
        }
    }
}

fn one() -> f32 {
    1.0
}

fn is_one(x: &f32) -> bool {
    *x == 1.0
}

/// A slice (`[[render.slice]]`, ParaView's Slice): the plane through `origin` (world
/// coordinates) with normal `normal`, drawn opaque where it cuts the model, in the transfer
/// function's colour of the field there (the colour map, not the opacity).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slice {
    pub origin: [f64; 3],
    /// Any length but zero.
    pub normal: [f64; 3],
}

impl Slice {
    /// The unit normal `n` and offset `c` of the plane `dot(n, x) = c`.
    pub fn unit(&self) -> (DVec3, f64) {
        ClipPlane {
            origin: self.origin,
            normal: self.normal,
        }
        .unit()
    }
}

/// The voxel grid's resolution: `N` voxels along every axis, or `[nx, ny, nz]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a voxel count N or [nx, ny, nz]")]
pub enum VoxelResolution {
    Uniform(u32),
    PerAxis([u32; 3]),
}

impl VoxelResolution {
    pub fn dims(self) -> [u32; 3] {
        match self {
            Self::Uniform(n) => [n; 3],
            Self::PerAxis(d) => d,
        }
    }
}

impl Default for VoxelResolution {
    fn default() -> Self {
        Self::Uniform(512)
    }
}

/// How to render. Lengths are in model units; defaults are the thesis' row 5 (tables 5.1-5.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    pub method: Method,
    /// Sampling distance ds along a ray (default 0.008). Must be finite and > 0.
    pub step: f64,
    /// Extra linearly interpolated samples between two samples (thesis 2.4, default 20).
    pub supersampling: u32,
    /// More supersampling where the scalar crosses the transfer function fast between two
    /// samples: as many sub-steps as keep its change per sub-step within 1/16 of the function's
    /// smallest point spacing (at most 256), `supersampling` where that is fewer (default off).
    pub adaptive_supersampling: bool,
    /// Accumulated opacity at which a ray stops (default 0.99), in (0, 1]: the sample that
    /// reaches it takes all the transparency left, so no background shows through a stopped ray
    /// at any sampling distance.
    pub early_termination_alpha: f64,
    /// Newton iteration cap per sample (default 8, thesis 5.2.1), 1..=256.
    pub newton_max_iters: u32,
    /// Newton stops when `|x - phi(u)|` is below this times the model size (default 1e-5), in (0, 1).
    pub newton_tolerance: f64,
    /// Voxel grid size for the grid methods (default 512 per axis).
    pub voxel_resolution: VoxelResolution,
    /// Standard length l of eq. 2.8 (default 0.008, the default step, so that at the default step
    /// a sample's opacity is the transfer function's alpha). Fixed while `step` changes.
    pub standard_length: f64,
    /// Clipping planes (`[[render.clip_plane]]`, at most [`MAX_CLIP_PLANES`]): each removes the
    /// half space its normal points into, exactly against the spline boundary, so that a cut
    /// face shows the field inside. None by default (and then no clipping code runs).
    #[serde(rename = "clip_plane", skip_serializing_if = "Vec::is_empty")]
    pub clip_planes: Vec<ClipPlane>,
    /// Isosurfaces (`[[render.isosurface]]`, at most [`MAX_ISOSURFACES`]); none by default (and
    /// then no isosurface code runs).
    #[serde(rename = "isosurface", skip_serializing_if = "Vec::is_empty")]
    pub isosurfaces: Vec<Isosurface>,
    /// Slices (`[[render.slice]]`, at most [`MAX_SLICES`]); none by default.
    #[serde(rename = "slice", skip_serializing_if = "Vec::is_empty")]
    pub slices: Vec<Slice>,
    /// Local illumination from the field's gradient (`[render.shading]`); off by default (and
    /// then no shading code runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shading: Option<Shading>,
    /// How the scalar runs between two samples, for the supersampling steps (default `linear`,
    /// the thesis'; `cubic_hermite` also uses the field's derivative along the ray).
    pub interpolation: ScalarInterpolation,
    /// Empty-space skipping (default on): rays jump over the bricks of a coarse grid where the
    /// transfer function is transparent over every value the spline can take
    /// ([`crate::empty_space`]). It takes effect only where the transfer function is transparent
    /// over a range of values the field has, and only with `linear` interpolation (a cubic can
    /// leave the range its two ends bound); elsewhere no skipping code runs. Written to a scene
    /// file only when off (so files and the sweep's reference keys stay as they were).
    #[serde(skip_serializing_if = "is_true")]
    pub empty_space_skipping: bool,
    /// Pre-integrated classification (thesis 2.3, default off): each interval between two
    /// samples is one lookup in a table of the transfer function integrated over one step for
    /// every pair of end values ([`crate::preintegration`]), in place of the supersampling
    /// sub-steps. Needs `linear` interpolation. Written to a scene file only when on.
    #[serde(skip_serializing_if = "is_false")]
    pub pre_integration: bool,
    /// The voxel grid's boundary layer (default on): voxels just outside the model hold the
    /// field's first-order extension ([`crate::voxel::boundary_layer_value`]), so that a grid
    /// sample inside the model near its boundary has data for all eight voxels it touches. For
    /// the methods whose boundary is the spline's (thin, thick, their hybrids, the hierarchy);
    /// off, those methods are the thesis' (thin skips such samples, thick takes the spline
    /// there). Never for the voxelized methods, whose boundary is the grid's. Written to a
    /// scene file only when off.
    #[serde(skip_serializing_if = "is_true")]
    pub boundary_layer: bool,
    /// A colour legend (default off): the transfer function's colours over its range with nice
    /// ticks and the field's name, burnt into the PNG by `isovox render` and drawn over the
    /// app's view. It is no part of the ray-cast image: the EXR and every pixel outside the
    /// legend stay as they are. Written to a scene file only when on.
    #[serde(skip_serializing_if = "is_false")]
    pub legend: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_true(b: &bool) -> bool {
    *b
}

/// The scalar between two samples, where the supersampling steps classify it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalarInterpolation {
    /// Linear between the two samples' values (thesis 2.4).
    #[default]
    Linear,
    /// Cubic Hermite from the two values and the field's derivatives along the ray, `grad rho .
    /// d`: exact from the spline (`J^-T grad_u rho`) where the spline is sampled, from the grid
    /// (central differences) where the grid is. Its error is O(ds^4) against linear's O(ds^2),
    /// so a scene's gates hold at a larger step; it costs the field's gradient at each sample.
    CubicHermite,
}

impl ScalarInterpolation {
    pub const ALL: [Self; 2] = [Self::Linear, Self::CubicHermite];

    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::CubicHermite => "cubic_hermite",
        }
    }

    /// The interpolation of a name (`linear`, `cubic_hermite`).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Local illumination of each sample from the field's gradient (a headlight at the eye,
/// two-sided, Blinn-Phong): the transfer function's colour times `ambient + diffuse |n . l|`,
/// plus `specular |n . l|^shininess`, clamped to [0, 1]; opacity unchanged. The gradient is the
/// spline's (exact, `J^-T grad_u rho`) where the spline is sampled, the grid's (central
/// differences) where the grid is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Shading {
    pub ambient: f64,
    pub diffuse: f64,
    pub specular: f64,
    pub shininess: f64,
}

impl Default for Shading {
    fn default() -> Self {
        Self {
            ambient: 0.3,
            diffuse: 0.7,
            specular: 0.3,
            shininess: 24.0,
        }
    }
}

impl RenderSettings {
    /// The settings a frame runs: [`Method::Auto`] as [`Method::AUTO`], pre-integrated (where
    /// the interpolation is linear, `MarchSettings::pre_integrated`); every other method's as
    /// given.
    pub fn resolved(&self) -> RenderSettings {
        match self.method {
            Method::Auto => RenderSettings {
                method: Method::AUTO,
                pre_integration: true,
                ..self.clone()
            },
            _ => self.clone(),
        }
    }
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            method: Method::Direct,
            step: 0.008,
            supersampling: 20,
            adaptive_supersampling: false,
            early_termination_alpha: 0.99,
            newton_max_iters: 8,
            newton_tolerance: 1e-5,
            voxel_resolution: VoxelResolution::default(),
            standard_length: 0.008,
            clip_planes: Vec::new(),
            isosurfaces: Vec::new(),
            slices: Vec::new(),
            shading: None,
            interpolation: ScalarInterpolation::Linear,
            empty_space_skipping: true,
            pre_integration: false,
            boundary_layer: true,
            legend: false,
        }
    }
}
