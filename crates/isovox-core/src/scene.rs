//! TOML scene files: which model, the camera, the transfer function, the background and the
//! rendering method with its settings. One file describes one image; the thesis' four cases are
//! `assets/scenes/case_*.toml`, and [`Scene::default_scene`] is `assets/scenes/twisted_bar.toml`.
//!
//! ```toml
//! background = [1.0, 1.0, 1.0, 1.0]     # linear RGBA, default opaque white
//!
//! [model]
//! builtin = "twisted_bar"                # or: path = "bar.g2", field_path = "bar.field.g2"
//!
//! [camera]
//! eye = [0.96, 0.2, 0.0]
//! target = [0.0, 0.0, 0.0]               # default origin
//! up = [0.0, 1.0, 0.0]                   # default +y
//! fov_y_deg = 45.0                       # default 45
//! resolution = [256, 192]                # default 256 x 192
//!
//! [transfer_function]
//! preset = "case_a_sparse"               # or: points = [[value, r, g, b, a], ...]
//!
//! [render]
//! method = "hybrid_direct_thin"
//! step = 0.008
//! interpolation = "cubic_hermite"        # default "linear" (the scalar between two samples)
//! adaptive_supersampling = true          # default false (more sub-steps where the TF changes fast)
//! empty_space_skipping = false           # default true (jump over bricks the TF makes transparent)
//! pre_integration = true                 # default false (one 2D table lookup per interval)
//! ```
//!
//! Reading is strict and every error names the file and the key path:
//! 1. TOML syntax and types, through `serde_path_to_error`: every table denies unknown keys, so a
//!    typo is an error (`scenes/a.toml: line 9, token 'camera.fovy': unknown field ...`).
//! 2. [`Scene::validate`]: semantic checks (field of view in (0, 180), resolutions, finite
//!    positive steps, eye != target, up not parallel to the view direction, transfer-function
//!    points sorted with colours in [0, 1], known presets and built-in names, ...), each naming
//!    its key (`camera.fov_y_deg`, `transfer_function.points[3][0]`).
//!
//! Relative model paths are relative to the scene file's directory ([`Scene::base_dir`]); they
//! are kept as written (so [`Scene::to_toml`] round-trips) and resolved by
//! [`Scene::resolved_model`].
//!
//! Compositing (thesis eq. 2.8): a transfer-function alpha is the opacity of one *standard
//! length* `l` ([`RenderSettings::standard_length`]); a step of length `ds` has transparency
//! `(1 - alpha)^(ds / l)`. Keeping `l` fixed while `ds` changes is what lets images at different
//! sampling distances converge to the same reference image.

// `LoadError` is large (path, location and a `SplineError` inline), which clippy flags on every
// function returning it; boxing belongs in `error.rs` (as in `formats`).

use crate::builtin;
use crate::error::{LoadError, Location};
use crate::formats::{self, LoadOptions, Loaded};
use crate::volume::Aabb;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The default scene file's text (the twisted bar with a fitted camera).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../../assets/scenes/twisted_bar.toml");
/// The name the default scene's messages use, relative to the repository root.
pub const DEFAULT_SCENE_PATH: &str = "assets/scenes/twisted_bar.toml";

/// The thesis' four experiment cases (chapter 5), embedded from `assets/scenes/`:
/// (short name, file stem, one line on the case, TOML). `isovox sweep a b c d` runs them.
pub const CASES: [(&str, &str, &str, &str); 4] = [
    (
        "a",
        "case_a_switchover",
        "hybrid switchover: the twisted bar where the geometric criterion switches inside the volume (thesis 5.4, table 5.1)",
        include_str!("../../../assets/scenes/case_a_switchover.toml"),
    ),
    (
        "b",
        "case_b_far",
        "far: the twisted bar far enough that the criterion holds everywhere (thesis 5.5, table 5.2)",
        include_str!("../../../assets/scenes/case_b_far.toml"),
    ),
    (
        "c",
        "case_c_artifacts",
        "visual artifacts: near camera, largely opaque black transfer function with narrow colour peaks (thesis 5.6, table 5.3)",
        include_str!("../../../assets/scenes/case_c_artifacts.toml"),
    ),
    (
        "d",
        "case_d_multiblock",
        "multiple volume blocks: the 22-block part with its von Mises-like field (thesis 5.7, table 5.4)",
        include_str!("../../../assets/scenes/case_d_multiblock.toml"),
    ),
];

/// An embedded case by its short name (`a`) or file stem (`case_a_switchover`): (stem, title,
/// scene).
pub fn case(name: &str) -> Option<(&'static str, &'static str, Scene)> {
    let (_, stem, title, text) = CASES
        .iter()
        .find(|(short, stem, _, _)| *short == name || *stem == name)?;
    let scene = Scene::from_str(text, format!("assets/scenes/{stem}.toml")).ok()?;
    Some((stem, title, scene))
}

/// Largest image side accepted.
pub const MAX_RESOLUTION: u32 = 16384;
/// Largest voxel-grid side accepted.
pub const MAX_VOXEL_RESOLUTION: u32 = 4096;
/// Largest number of supersampling steps accepted.
pub const MAX_SUPERSAMPLING: u32 = 1000;
/// Largest Newton iteration cap accepted.
pub const MAX_NEWTON_ITERS: u32 = 256;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Background colour, linear RGBA in [0, 1] (default opaque white).
    #[serde(default = "default_background")]
    pub background: [f32; 4],
    pub model: ModelSource,
    pub camera: Camera,
    /// Default: the `rainbow` preset over the field range.
    #[serde(default)]
    pub transfer_function: TransferFunctionSpec,
    #[serde(default)]
    pub render: RenderSettings,
    /// The directory relative model paths are resolved against: the scene file's directory (set
    /// by [`Scene::from_str`] and [`Scene::load`]; not part of the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// Clipping planes a scene may have (keep in sync with `MAX_CLIP_PLANES` in raycast.wgsl).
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

fn default_background() -> [f32; 4] {
    [1.0, 1.0, 1.0, 1.0]
}

/// Where the model comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawModelSource", into = "RawModelSource")]
pub enum ModelSource {
    /// `builtin = "twisted_bar"`: one of [`builtin::names`].
    Builtin { name: String },
    /// `path = "part.g2"` (`.g2`, G+Smo `.xml` or IFEM `.hdf5`), relative to the scene file.
    File {
        path: PathBuf,
        /// A separate field file (e.g. `part.field.g2`), relative to the scene file.
        field_path: Option<PathBuf>,
        /// The field's name inside an HDF5 result (e.g. `von Mises`).
        field_name: Option<String>,
        /// The time level inside an HDF5 result (default: the first).
        level: Option<usize>,
    },
}

/// The table as written; [`ModelSource`] checks that exactly one of `builtin`/`path` is given.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModelSource {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    builtin: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    path: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    field_path: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    field_name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    level: Option<usize>,
}

impl TryFrom<RawModelSource> for ModelSource {
    type Error = String;
    fn try_from(r: RawModelSource) -> Result<Self, String> {
        match (r.builtin, r.path) {
            (Some(_), Some(_)) => Err("give either `builtin` or `path`, not both".into()),
            (None, None) => Err("needs `builtin = \"name\"` or `path = \"file\"`".into()),
            (Some(name), None) => {
                let extra = [
                    ("field_path", r.field_path.is_some()),
                    ("field_name", r.field_name.is_some()),
                    ("level", r.level.is_some()),
                ];
                match extra.iter().find(|e| e.1) {
                    Some((key, _)) => Err(format!(
                        "`{key}` applies to `path` models only, not to `builtin`"
                    )),
                    None => Ok(Self::Builtin { name }),
                }
            }
            (None, Some(path)) => Ok(Self::File {
                path,
                field_path: r.field_path,
                field_name: r.field_name,
                level: r.level,
            }),
        }
    }
}

impl From<ModelSource> for RawModelSource {
    fn from(m: ModelSource) -> Self {
        match m {
            ModelSource::Builtin { name } => Self {
                builtin: Some(name),
                ..Self::default()
            },
            ModelSource::File {
                path,
                field_path,
                field_name,
                level,
            } => Self {
                builtin: None,
                path: Some(path),
                field_path,
                field_name,
                level,
            },
        }
    }
}

impl ModelSource {
    /// Loads the model: a built-in by name, or a file through [`formats::load_model`] with its
    /// paths as they are (call [`ModelSource::resolved`] or [`Scene::load_model`] first for paths
    /// relative to a scene file).
    pub fn load(&self) -> Result<Loaded, LoadError> {
        match self {
            Self::Builtin { name } => match builtin::by_name(name) {
                Some(model) => Ok(Loaded {
                    model,
                    warnings: Vec::new(),
                }),
                None => Err(LoadError::parse(
                    format!("builtin:{name}"),
                    Location {
                        token: Some("model.builtin".into()),
                        ..Location::default()
                    },
                    format!(
                        "unknown built-in model '{name}' (known: {})",
                        builtin::names().join(", ")
                    ),
                )),
            },
            Self::File {
                path,
                field_path,
                field_name,
                level,
            } => formats::load_model(
                path,
                &LoadOptions {
                    field_path: field_path.clone(),
                    field_name: field_name.clone(),
                    level: *level,
                },
            ),
        }
    }

    /// The same source with relative paths joined to `base` (absolute paths stay).
    pub fn resolved(&self, base: &Path) -> ModelSource {
        let join = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        match self {
            Self::Builtin { .. } => self.clone(),
            Self::File {
                path,
                field_path,
                field_name,
                level,
            } => Self::File {
                path: join(path),
                field_path: field_path.as_deref().map(join),
                field_name: field_name.clone(),
                level: *level,
            },
        }
    }
}

/// A perspective pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub eye: [f64; 3],
    /// Default: the origin.
    #[serde(default)]
    pub target: [f64; 3],
    /// Default: +y. Must not be parallel to the view direction.
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view in degrees, in (0, 180). Default 45.
    #[serde(default = "default_fov")]
    pub fov_y_deg: f64,
    /// Image width and height in pixels, each 1..=16384. Default 256 x 192.
    #[serde(default = "default_resolution")]
    pub resolution: [u32; 2],
    /// Near and far clipping distances along the view direction, 0 < near < far.
    #[serde(default = "default_near")]
    pub near: f64,
    #[serde(default = "default_far")]
    pub far: f64,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    45.0
}
/// The default image size (4:3, small enough for CPU reference renders).
pub const DEFAULT_RESOLUTION: [u32; 2] = [256, 192];
fn default_resolution() -> [u32; 2] {
    DEFAULT_RESOLUTION
}
fn default_near() -> f64 {
    0.01
}
fn default_far() -> f64 {
    100.0
}

impl Camera {
    pub fn eye(&self) -> DVec3 {
        DVec3::from_array(self.eye)
    }
    pub fn target(&self) -> DVec3 {
        DVec3::from_array(self.target)
    }
    pub fn up(&self) -> DVec3 {
        DVec3::from_array(self.up)
    }
    /// Unit view direction (target - eye), or zero if they coincide.
    pub fn direction(&self) -> DVec3 {
        (self.target() - self.eye()).normalize_or_zero()
    }
    /// Width / height.
    pub fn aspect(&self) -> f64 {
        self.resolution[0] as f64 / self.resolution[1].max(1) as f64
    }

    /// A camera looking along `view_dir` at the centre of `bbox`, far enough that the bounding
    /// sphere fits the narrower field of view, with near/far bracketing the sphere.
    pub fn fit(
        bbox: &Aabb,
        view_dir: DVec3,
        up: DVec3,
        fov_y_deg: f64,
        resolution: [u32; 2],
    ) -> Camera {
        let center = bbox.center();
        let radius = (0.5 * bbox.diagonal()).max(1e-12);
        let aspect = resolution[0] as f64 / resolution[1].max(1) as f64;
        let half_y = 0.5 * fov_y_deg.to_radians();
        let half_x = (half_y.tan() * aspect).atan();
        let half = half_y.min(half_x);
        let distance = radius / half.sin();
        let dir = view_dir.normalize_or(DVec3::NEG_Z);
        let eye = center - dir * distance;
        Camera {
            eye: eye.to_array(),
            target: center.to_array(),
            up: up.to_array(),
            fov_y_deg,
            resolution,
            near: (0.5 * (distance - radius)).max(1e-3 * distance),
            far: 2.0 * (distance + radius),
        }
    }
}

/// How transfer-function point values are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TfDomain {
    /// Values in [0, 1], mapped onto `range` (default: the model's field range).
    #[default]
    Normalized,
    /// Values in field units.
    Field,
}

/// The transfer function of a scene: a named preset or explicit points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTransferFunction", into = "RawTransferFunction")]
pub enum TransferFunctionSpec {
    /// `preset = "rainbow"` (see [`preset_names`]); presets are normalized, mapped onto `range`
    /// or the field range.
    Preset {
        name: String,
        range: Option<[f64; 2]>,
    },
    /// `points = [[value, r, g, b, a], ...]`, sorted by value, colours and alpha in [0, 1] (alpha
    /// is the opacity of one standard length).
    Points {
        points: Vec<[f64; 5]>,
        domain: TfDomain,
        range: Option<[f64; 2]>,
    },
}

impl Default for TransferFunctionSpec {
    fn default() -> Self {
        Self::Preset {
            name: "rainbow".into(),
            range: None,
        }
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransferFunction {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    domain: Option<TfDomain>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    range: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    points: Option<Vec<[f64; 5]>>,
}

impl TryFrom<RawTransferFunction> for TransferFunctionSpec {
    type Error = String;
    fn try_from(r: RawTransferFunction) -> Result<Self, String> {
        match (r.preset, r.points) {
            (Some(_), Some(_)) => Err("give either `preset` or `points`, not both".into()),
            (None, None) => {
                Err("needs `preset = \"name\"` or `points = [[value, r, g, b, a], ...]`".into())
            }
            (Some(name), None) => match r.domain {
                Some(_) => Err("`domain` applies to `points` only (presets are normalized)".into()),
                None => Ok(Self::Preset {
                    name,
                    range: r.range,
                }),
            },
            (None, Some(points)) => Ok(Self::Points {
                points,
                domain: r.domain.unwrap_or_default(),
                range: r.range,
            }),
        }
    }
}

impl From<TransferFunctionSpec> for RawTransferFunction {
    fn from(t: TransferFunctionSpec) -> Self {
        match t {
            TransferFunctionSpec::Preset { name, range } => Self {
                preset: Some(name),
                range,
                ..Self::default()
            },
            TransferFunctionSpec::Points {
                points,
                domain,
                range,
            } => Self {
                preset: None,
                domain: Some(domain),
                range,
                points: Some(points),
            },
        }
    }
}

/// The transfer-function presets, `[value, r, g, b, a]` with normalized values.
const PRESETS: [(&str, &[[f64; 5]]); 5] = [
    // Blue to red through cyan, green, yellow; opacity rising with the value.
    (
        "rainbow",
        &[
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.25, 0.0, 1.0, 1.0, 0.05],
            [0.5, 0.0, 1.0, 0.0, 0.1],
            [0.75, 1.0, 1.0, 0.0, 0.2],
            [1.0, 1.0, 0.0, 0.0, 0.4],
        ],
    ),
    // Black and transparent to white and half opaque.
    (
        "grey",
        &[[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 0.5]],
    ),
    // Moreland's diverging cool-warm map; the middle is nearly transparent.
    (
        "cool_warm",
        &[
            [0.0, 0.230, 0.299, 0.754, 0.3],
            [0.5, 0.865, 0.865, 0.865, 0.02],
            [1.0, 0.706, 0.016, 0.150, 0.3],
        ],
    ),
    // Thesis 5.3 / 4.1 (cases A and B, after Fuchs & Hjelmervik): highly transparent almost
    // everywhere, linear in some intervals, with sharp transitions into two narrow opaque bands
    // (a yellow plateau at 0.35-0.38 and a red peak at 0.72), hard for discretised models.
    (
        "case_a_sparse",
        &[
            [0.0, 0.0, 0.0, 0.6, 0.0],
            [0.2, 0.0, 0.3, 1.0, 0.02],
            [0.3, 0.0, 0.8, 0.8, 0.04],
            [0.34, 0.0, 0.8, 0.8, 0.04],
            [0.35, 1.0, 1.0, 0.0, 0.6],
            [0.38, 1.0, 1.0, 0.0, 0.6],
            [0.39, 0.0, 0.8, 0.2, 0.03],
            [0.6, 0.2, 0.9, 0.2, 0.03],
            [0.7, 0.9, 0.5, 0.0, 0.06],
            [0.72, 1.0, 0.0, 0.0, 0.9],
            [0.74, 0.9, 0.5, 0.0, 0.06],
            [1.0, 1.0, 1.0, 1.0, 0.1],
        ],
    ),
    // Thesis 5.6 / fig. 5.1 (case C): largely opaque and black, with three narrow colour peaks
    // (0.02 wide) that large sampling distances skip; rays mostly end by early termination.
    (
        "case_c_black_peaks",
        &[
            [0.0, 0.0, 0.0, 0.0, 0.8],
            [0.24, 0.0, 0.0, 0.0, 0.8],
            [0.25, 1.0, 0.2, 0.1, 1.0],
            [0.26, 0.0, 0.0, 0.0, 0.8],
            [0.49, 0.0, 0.0, 0.0, 0.8],
            [0.5, 0.2, 1.0, 0.2, 1.0],
            [0.51, 0.0, 0.0, 0.0, 0.8],
            [0.74, 0.0, 0.0, 0.0, 0.8],
            [0.75, 0.2, 0.4, 1.0, 1.0],
            [0.76, 0.0, 0.0, 0.0, 0.8],
            [1.0, 0.0, 0.0, 0.0, 0.8],
        ],
    ),
];

const PRESET_NAMES: [&str; 5] = [
    "rainbow",
    "grey",
    "cool_warm",
    "case_a_sparse",
    "case_c_black_peaks",
];

/// Names of the transfer-function presets.
pub fn preset_names() -> &'static [&'static str] {
    &PRESET_NAMES
}

/// The points `[value, r, g, b, a]` (normalized values) of preset `name`.
pub fn preset(name: &str) -> Option<&'static [[f64; 5]]> {
    PRESETS.iter().find(|p| p.0 == name).map(|p| p.1)
}

/// A transfer function's points `[value, r, g, b, a]`, their domain and the explicit range.
pub type TfParts<'a> = (&'a [[f64; 5]], TfDomain, Option<[f64; 2]>);

impl TransferFunctionSpec {
    /// The points, their domain and the explicit range (presets: normalized).
    pub fn parts(&self) -> Option<TfParts<'_>> {
        match self {
            Self::Preset { name, range } => preset(name).map(|p| (p, TfDomain::Normalized, *range)),
            Self::Points {
                points,
                domain,
                range,
            } => Some((points.as_slice(), *domain, *range)),
        }
    }

    /// The transfer function in field units. Normalized values map onto `range` if given, else
    /// onto `field_range`, else onto [0, 1].
    ///
    /// An empty (or, relative to its magnitude, vanishing) range `[lo, lo]`, a constant field, is
    /// widened upwards to `[lo, lo + w]` with `w = 1e-5 max(|lo|, |hi|)` (1e-5 for a field that is
    /// 0 everywhere), as ParaView does: the field then shows the transfer function's colour at
    /// its low end, and the domain stays finite and non-empty in f32 on the GPU. A non-finite
    /// range is an error.
    pub fn resolve(&self, field_range: Option<(f64, f64)>) -> Result<TransferFunction, String> {
        let (points, domain, range) = self
            .parts()
            .ok_or_else(|| "unknown transfer-function preset".to_string())?;
        let map: Box<dyn Fn(f64) -> f64> = match domain {
            TfDomain::Field => Box::new(|v| v),
            TfDomain::Normalized => {
                let (lo, hi) = range
                    .map(|r| (r[0], r[1]))
                    .or(field_range)
                    .unwrap_or((0.0, 1.0));
                let (lo, hi) = widen_range(lo, hi)?;
                // Not `lo + v (hi - lo)`: `hi - lo` overflows for a range like [-1e308, 1e308].
                Box::new(move |v| {
                    if v >= 1.0 {
                        hi
                    } else {
                        lo * (1.0 - v) + hi * v
                    }
                })
            }
        };
        TransferFunction::new(
            points
                .iter()
                .map(|p| TfPoint {
                    value: map(p[0]),
                    rgba: [p[1] as f32, p[2] as f32, p[3] as f32, p[4] as f32],
                })
                .collect(),
        )
    }
}

/// `[lo, hi]` as the transfer function's domain: an error where not finite or reversed, and
/// widened upwards where empty or too narrow for f32 (see [`TransferFunctionSpec::resolve`]).
pub fn widen_range(lo: f64, hi: f64) -> Result<(f64, f64), String> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(format!("the value range [{lo}, {hi}] is not finite"));
    }
    if hi < lo {
        return Err(format!(
            "the value range [{lo}, {hi}] is reversed (lo > hi)"
        ));
    }
    let scale = lo.abs().max(hi.abs());
    let min_width = if scale > 0.0 { 1e-5 * scale } else { 1e-5 };
    // Half the width is accepted, so that a widened range passes unchanged (the app saves it
    // as the scene's explicit range).
    if hi - lo >= 0.5 * min_width {
        return Ok((lo, hi));
    }
    let hi = lo + min_width;
    if hi.is_finite() {
        Ok((lo, hi))
    } else {
        // At the top of the f64 range: widen downwards instead.
        Ok((lo - min_width, lo))
    }
}

/// One transfer-function control point in field units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TfPoint {
    pub value: f64,
    /// Colour (linear RGB, the space of the background) and the opacity of one standard length.
    pub rgba: [f32; 4],
}

/// Sub-steps of adaptive supersampling across the transfer function's narrowest linear piece.
pub const FEATURE_SUB_STEPS: f64 = 16.0;

/// A piecewise-linear RGBA transfer function over field values, constant beyond its end points.
/// Equal consecutive values make a step (right-continuous).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    points: Vec<TfPoint>,
}

/// Entries of the transfer-function table the GPU interpolates ([`TransferFunction::bake`]).
pub const TF_TABLE_ENTRIES: usize = 4096;

impl TransferFunction {
    /// At least 2 points, finite, sorted by value (non-decreasing) with last > first, and every
    /// channel in [0, 1].
    pub fn new(points: Vec<TfPoint>) -> Result<Self, String> {
        if points.len() < 2 {
            return Err(format!("needs at least 2 points, got {}", points.len()));
        }
        for (i, p) in points.iter().enumerate() {
            if !p.value.is_finite() {
                return Err(format!("point {i}: value {} is not finite", p.value));
            }
            if let Some(c) = p.rgba.iter().find(|c| !(0.0..=1.0).contains(*c)) {
                return Err(format!("point {i}: channel {c} is outside [0, 1]"));
            }
            if i > 0 && p.value < points[i - 1].value {
                return Err(format!(
                    "point {i}: value {} is below the previous {}",
                    p.value,
                    points[i - 1].value
                ));
            }
        }
        let (lo, hi) = (points[0].value, points[points.len() - 1].value);
        if hi <= lo {
            return Err(format!("the values span nothing ({lo} .. {hi})"));
        }
        Ok(Self { points })
    }

    /// [`Self::new`] from `(value, rgba)` pairs.
    pub fn from_pairs(points: &[(f64, [f32; 4])]) -> Result<Self, String> {
        Self::new(
            points
                .iter()
                .map(|&(value, rgba)| TfPoint { value, rgba })
                .collect(),
        )
    }

    pub fn points(&self) -> &[TfPoint] {
        &self.points
    }

    /// The smallest gap between two points with different values over [`FEATURE_SUB_STEPS`]:
    /// a scalar that moves by at most this between two sub-steps resolves every linear piece
    /// of the function (adaptive supersampling's sub-step; the right-endpoint sum of the
    /// compositing is then as accurate across the narrowest piece as the thesis' 20 steps
    /// across one sampling interval). Steps (equal values) have no width to resolve.
    pub fn feature_size(&self) -> f64 {
        let gap = self
            .points
            .windows(2)
            .map(|w| w[1].value - w[0].value)
            .filter(|g| *g > 0.0)
            .fold(f64::INFINITY, f64::min);
        let (lo, hi) = self.domain();
        gap.min(hi - lo) / FEATURE_SUB_STEPS
    }

    /// The value interval the points span (first, last).
    pub fn domain(&self) -> (f64, f64) {
        (
            self.points[0].value,
            self.points[self.points.len() - 1].value,
        )
    }

    /// RGBA at `value`: linear between neighbouring points, clamped beyond the ends (NaN gives the
    /// first point's colour).
    pub fn eval(&self, value: f64) -> [f32; 4] {
        let p = &self.points;
        let i = p.partition_point(|q| q.value <= value);
        if i == 0 {
            return p[0].rgba;
        }
        if i == p.len() {
            return p[p.len() - 1].rgba;
        }
        let (a, b) = (&p[i - 1], &p[i]);
        let t = (value - a.value) / (b.value - a.value);
        let mut out = [0.0f32; 4];
        for c in 0..4 {
            out[c] = (a.rgba[c] as f64 + t * (b.rgba[c] as f64 - a.rgba[c] as f64)) as f32;
        }
        out
    }

    /// `n` (>= 2) entries sampled at `lo + (hi - lo) i / (n - 1)` over [`Self::domain`]: a lookup
    /// table for the GPU (index with `(value - lo) / (hi - lo) * (n - 1)`). Narrow peaks need an
    /// `n` well above `(hi - lo) / peak width`.
    pub fn bake(&self, n: usize) -> Vec<[f32; 4]> {
        let n = n.max(2);
        let (lo, hi) = self.domain();
        (0..n)
            .map(|i| self.eval(lo + (hi - lo) * i as f64 / (n - 1) as f64))
            .collect()
    }
}

/// The ray-casting methods (thesis chapters 3 and 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Sample the spline model at every step (Newton inversion per sample).
    #[default]
    Direct,
    /// Sample only the voxel grid, boundaries included.
    Voxelized,
    /// Spline boundaries, voxel grid inside (thesis: the thin boundary accurate method).
    ThinBoundaryAccurate,
    /// Like thin, but spline samples also where the grid has no data near the boundary (5.2.1).
    ThickBoundaryAccurate,
    /// Direct where the geometric criterion (eq. 5.6, 5.7) fails, thin where it holds.
    HybridDirectThin,
    /// Direct where the criterion fails, thick where it holds.
    HybridDirectThick,
    /// Direct where the criterion fails, voxelized where it holds (2D prototype only in the thesis).
    HybridDirectVoxelized,
    /// A hierarchy of voxel grids picked per sample by the same criterion.
    LodHierarchy,
    /// The reference: direct with a tight Newton tolerance (thesis: step 0.0005, 40 supersampling
    /// steps; the scene's own step and supersampling are used as given).
    Reference,
}

impl Method {
    pub const ALL: [Method; 9] = [
        Method::Direct,
        Method::Voxelized,
        Method::ThinBoundaryAccurate,
        Method::ThickBoundaryAccurate,
        Method::HybridDirectThin,
        Method::HybridDirectThick,
        Method::HybridDirectVoxelized,
        Method::LodHierarchy,
        Method::Reference,
    ];

    /// The name used in scene files (snake_case).
    pub fn name(self) -> &'static str {
        match self {
            Method::Direct => "direct",
            Method::Voxelized => "voxelized",
            Method::ThinBoundaryAccurate => "thin_boundary_accurate",
            Method::ThickBoundaryAccurate => "thick_boundary_accurate",
            Method::HybridDirectThin => "hybrid_direct_thin",
            Method::HybridDirectThick => "hybrid_direct_thick",
            Method::HybridDirectVoxelized => "hybrid_direct_voxelized",
            Method::LodHierarchy => "lod_hierarchy",
            Method::Reference => "reference",
        }
    }

    /// The method called `name` (as in scene files).
    pub fn from_name(name: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method needs a voxel grid.
    pub fn uses_voxel_grid(self) -> bool {
        !matches!(self, Method::Direct | Method::Reference)
    }

    /// Whether the method switches per sample by the geometric criterion.
    pub fn is_hybrid(self) -> bool {
        matches!(
            self,
            Method::HybridDirectThin
                | Method::HybridDirectThick
                | Method::HybridDirectVoxelized
                | Method::LodHierarchy
        )
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Voxel-grid size: `voxel_resolution = 512` (the same count on every axis, as in the thesis,
/// so the spacing follows the bounding box) or `[nx, ny, nz]`.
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
            shading: None,
            interpolation: ScalarInterpolation::Linear,
            empty_space_skipping: true,
            pre_integration: false,
            boundary_layer: true,
        }
    }
}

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
    /// Reads and validates a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, LoadError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| LoadError::Io {
            path: path.to_path_buf(),
            error: source,
        })?;
        Self::from_str(&text, path)
    }

    /// Parses and validates scene text; `path` names the file in messages and its directory
    /// becomes [`Scene::base_dir`]. Errors are [`LoadError::Parse`] with the key path as
    /// `location.token` (and the line where the TOML parser knows it).
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<Scene, LoadError> {
        let path = path.as_ref();
        let de = toml::Deserializer::parse(text).map_err(|e| toml_error(path, text, &e, None))?;
        let mut scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            toml_error(path, text, e.inner(), Some(key))
        })?;
        scene.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        scene.validate().map_err(|v| {
            let line = key_line(text, &v.key);
            LoadError::parse(
                path,
                Location {
                    object: None,
                    line,
                    token: Some(v.key),
                },
                v.message,
            )
        })?;
        Ok(scene)
    }

    /// The scene as TOML; [`Scene::from_str`] of it (with the same path) gives an equal scene.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scene types always serialise to TOML")
    }

    /// The built-in default scene: the twisted bar with a fitted camera
    /// (`assets/scenes/twisted_bar.toml`, embedded).
    pub fn default_scene() -> Scene {
        Self::from_str(DEFAULT_SCENE_TOML, DEFAULT_SCENE_PATH)
            .expect("the embedded default scene is valid")
    }

    /// `p` resolved against [`Scene::base_dir`] (absolute paths stay).
    pub fn resolve_path(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// Loads the scene's model (built-in, or files relative to the scene's directory).
    pub fn load_model(&self) -> Result<Loaded, LoadError> {
        self.resolved_model().load()
    }

    /// The model source with its paths resolved against [`Scene::base_dir`].
    pub fn resolved_model(&self) -> ModelSource {
        self.model.resolved(&self.base_dir)
    }

    /// The transfer function in field units for a model with the given field range.
    pub fn transfer_function(
        &self,
        field_range: Option<(f64, f64)>,
    ) -> Result<TransferFunction, String> {
        self.transfer_function.resolve(field_range)
    }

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
        let planes = &self.render.clip_planes;
        check(planes.len() <= MAX_CLIP_PLANES, "render.clip_plane", || {
            format!(
                "{} clipping planes; at most {MAX_CLIP_PLANES} are supported",
                planes.len()
            )
        })?;
        for (k, c) in planes.iter().enumerate() {
            for (key, v) in [("origin", c.origin), ("normal", c.normal)] {
                for (i, x) in v.iter().enumerate() {
                    check(
                        x.is_finite(),
                        format!("render.clip_plane[{k}].{key}[{i}]"),
                        || format!("{x} is not finite"),
                    )?;
                }
            }
            check(
                c.normal.iter().any(|x| *x != 0.0),
                format!("render.clip_plane[{k}].normal"),
                || "the normal is zero".into(),
            )?;
        }
        Ok(())
    }

    fn validate_model(&self) -> Result<(), ValidationError> {
        match &self.model {
            ModelSource::Builtin { name } => check(
                builtin::names().contains(&name.as_str()),
                "model.builtin",
                || {
                    format!(
                        "unknown built-in model '{name}' (known: {})",
                        builtin::names().join(", ")
                    )
                },
            ),
            ModelSource::File {
                path,
                field_path,
                field_name,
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
                Ok(())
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
                            PRESET_NAMES.join(", ")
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

/// A TOML/serde error as a [`LoadError::Parse`]: the key path as token (`None` for the root),
/// the line from the error's span, and the bare message (no source snippet).
fn toml_error(path: &Path, text: &str, e: &toml::de::Error, key: Option<String>) -> LoadError {
    let line = e.span().map(|s| {
        text.as_bytes()[..s.start.min(text.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    });
    let token = key.filter(|k| k != ".");
    LoadError::parse(
        path,
        Location {
            object: None,
            line,
            token,
        },
        e.message().trim().to_string(),
    )
}

/// The 1-based line where `key` (a path like `camera.fov_y_deg` or `transfer_function.points[3][0]`)
/// is set in `text`, for tables written as `[table]` headers with plain `name = ...` keys (the way
/// scene files are written); `None` if not found (e.g. a default value).
fn key_line(text: &str, key: &str) -> Option<usize> {
    let bare = |s: &str| s.split('[').next().unwrap_or("").to_string();
    let mut parts = key.splitn(2, '.');
    let first = bare(parts.next()?);
    let (table, field) = match parts.next() {
        Some(rest) => (first, bare(rest.split('.').next().unwrap_or(""))),
        None => (String::new(), first),
    };
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[') {
            current = h.trim_end_matches(']').trim().to_string();
            continue;
        }
        if current == table
            && let Some(rest) = t.strip_prefix(field.as_str())
            && rest.trim_start().starts_with('=')
        {
            return Some(i + 1);
        }
    }
    None
}
