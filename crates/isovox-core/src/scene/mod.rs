//! TOML scene files: which model, the camera, the transfer function, the background and the
//! rendering method with its settings. One file describes one image; the thesis' four cases are
//! `assets/scenes/case_*.toml`, and [`Scene::default_scene`] is `assets/scenes/twisted_bar.toml`.
//!
//! ```toml
//! background = [1.0, 1.0, 1.0, 1.0]     # linear RGBA, default opaque white
//!
//! [model]
//! builtin = "twisted_bar"                # or: path = "bar.g2", field_path = "bar.field.g2"
//!                                        # or: path = "r.hdf5", field_name = "p", level = 3
//!                                        #   with displacement = "u" (or three scalar fields'
//!                                        #   names), displacement_scale = 20.0: phi + 20 u
//!                                        # field_name = "u" (3 components) shows |u|
//! derived = "scaled_jacobian"            # or det_jacobian, gradient_magnitude, magnitude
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
//! range = [0.0, 350.0]                   # field values of 0 and 1 (default: the field's range)
//!
//! [render]
//! method = "hybrid_direct_thin"
//! step = 0.008
//! interpolation = "cubic_hermite"        # default "linear" (the scalar between two samples)
//! adaptive_supersampling = true          # default false (more sub-steps where the TF changes fast)
//! empty_space_skipping = false           # default true (jump over bricks the TF makes transparent)
//! pre_integration = true                 # default false (one 2D table lookup per interval)
//! legend = true                          # default false (a colour legend in the PNG and the app's view)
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
//! An IFEM result's time levels are a series (`isovox animate`, the app's time slider):
//! `model.level` picks one (default: the first holding the field), and `transfer_function.range`
//! fixes the colours across them, where the field's range would refit them to each level.
//!
//! Relative model paths are relative to the scene file's directory ([`Scene::base_dir`]); they
//! are kept as written (so [`Scene::to_toml`] round-trips) and resolved by
//! [`Scene::resolved_model`].
//!
//! Compositing (thesis eq. 2.8): a transfer-function alpha is the opacity of one *standard
//! length* `l` ([`RenderSettings::standard_length`]); a step of length `ds` has transparency
//! `(1 - alpha)^(ds / l)`. Keeping `l` fixed while `ds` changes is what lets images at different
//! sampling distances converge to the same reference image.
//!
//! The parts of a scene live by concern, each re-exported here: `source` (where the model comes
//! from and loading it), `camera`, `transfer` (the transfer function's scene form, presets and
//! the resolved function), `method`, `settings` (how to render) and `validate` (the semantic
//! checks and their limits).

mod camera;
mod method;
mod settings;
mod source;
mod transfer;
mod validate;

pub use camera::{Camera, DEFAULT_RESOLUTION};
pub use method::Method;
pub use settings::{
    ClipPlane, Isosurface, MAX_CLIP_PLANES, MAX_ISOSURFACES, MAX_SLICES, RenderSettings,
    ScalarInterpolation, Shading, Slice, VoxelResolution,
};
pub use source::ModelSource;
pub use transfer::{
    FEATURE_SUB_STEPS, RangeError, TF_TABLE_ENTRIES, TfDomain, TfParts, TfPoint, TransferFunction,
    TransferFunctionError, TransferFunctionSpec, preset, preset_names, widen_range,
};
pub use validate::{
    MAX_NEWTON_ITERS, MAX_RESOLUTION, MAX_SUPERSAMPLING, MAX_VOXEL_RESOLUTION, ValidationError,
};

use crate::error::{LoadError, Location};
use crate::formats::Loaded;
use crate::model::Model;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The default scene file's text (the twisted bar with a fitted camera).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../../../assets/scenes/twisted_bar.toml");
/// The name the default scene's messages use, relative to the repository root.
pub const DEFAULT_SCENE_PATH: &str = "assets/scenes/twisted_bar.toml";

/// The thesis' four experiment cases (chapter 5), embedded from `assets/scenes/`:
/// (short name, file stem, one line on the case, TOML). `isovox sweep a b c d` runs them.
pub const CASES: [(&str, &str, &str, &str); 4] = [
    (
        "a",
        "case_a_switchover",
        "hybrid switchover: the twisted bar where the geometric criterion switches inside the volume (thesis 5.4, table 5.1)",
        include_str!("../../../../assets/scenes/case_a_switchover.toml"),
    ),
    (
        "b",
        "case_b_far",
        "far: the twisted bar far enough that the criterion holds everywhere (thesis 5.5, table 5.2)",
        include_str!("../../../../assets/scenes/case_b_far.toml"),
    ),
    (
        "c",
        "case_c_artifacts",
        "visual artifacts: near camera, largely opaque black transfer function with narrow colour peaks (thesis 5.6, table 5.3)",
        include_str!("../../../../assets/scenes/case_c_artifacts.toml"),
    ),
    (
        "d",
        "case_d_multiblock",
        "multiple volume blocks: the 22-block part with its von Mises-like field (thesis 5.7, table 5.4)",
        include_str!("../../../../assets/scenes/case_d_multiblock.toml"),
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

fn default_background() -> [f32; 4] {
    [1.0, 1.0, 1.0, 1.0]
}

/// The direction the camera of [`Scene::for_model`] looks along: down onto the model from its
/// (+x, +y, +z) side, so that three faces of a box-like part show.
const MODEL_VIEW_DIRECTION: DVec3 = DVec3::new(-1.0, -0.6, -0.8);
/// The vertical field of view of [`Scene::for_model`]'s camera, in degrees.
const MODEL_FOV_Y_DEG: f64 = 35.0;
/// Steps across the model size in [`Scene::for_model`].
const MODEL_STEPS_PER_SIZE: f64 = 200.0;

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
    ) -> Result<TransferFunction, TransferFunctionError> {
        self.transfer_function.resolve(field_range)
    }

    /// The scene for a model opened on its own (a model file rather than a scene file): the
    /// default scene's background, transfer function (the `rainbow` preset over the field range)
    /// and render settings, with
    /// - a camera fitted to the model's bounding box ([`Camera::fit`]), looking down from the
    ///   model's (+x, +y, +z) side with z up and a 35-degree field of view, at the default
    ///   resolution;
    /// - a step (and standard length) of 1/200 of the model size, since the default scene's
    ///   step is for the unit-length bar.
    ///
    /// `source` is kept as given and [`Scene::base_dir`] is empty, so relative paths in it are
    /// relative to the working directory.
    pub fn for_model(source: ModelSource, model: &Model) -> Scene {
        let mut scene = Scene::default_scene();
        scene.model = source;
        scene.base_dir = PathBuf::new();
        scene.camera = Camera::fit(
            &model.bbox(),
            MODEL_VIEW_DIRECTION,
            DVec3::Z,
            MODEL_FOV_Y_DEG,
            scene.camera.resolution,
        );
        scene.render.step = model.size() / MODEL_STEPS_PER_SIZE;
        scene.render.standard_length = scene.render.step;
        scene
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
