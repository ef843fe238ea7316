//! Where a scene's model comes from: a built-in by name or files (geometry, optional separate
//! field, an HDF5 field name and time level, a displacement), and loading it.

use crate::builtin;
use crate::deform::{Displacement, DisplacementFields};
use crate::error::{LoadError, Location};
use crate::formats::{self, LoadOptions, Loaded};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the model comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawModelSource", into = "RawModelSource")]
pub enum ModelSource {
    /// `builtin = "twisted_bar"`: one of [`builtin::names`] or a parametrised name
    /// ([`builtin::resolve`]).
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
        /// `displacement = "u"` (a vector field, or three names `"X,Y,Z"`) or
        /// `["u_x", "u_y", "u_z"]` (three scalar fields), with `displacement_scale = s`
        /// (default 1): the geometry shown is `phi + s u`.
        displacement: Option<Displacement>,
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    displacement: Option<RawDisplacement>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    displacement_scale: Option<f64>,
}

/// `displacement` as written: one name or a list of three.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a field name (\"u\") or a list of three scalar field names ([\"u_x\", \"u_y\", \"u_z\"])"
)]
enum RawDisplacement {
    One(String),
    Many(Vec<String>),
}

/// Why a `[model]` table is not a [`ModelSource`] (serde reports it at the `model` key).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
enum ModelSourceError {
    #[error("give either `builtin` or `path`, not both")]
    BuiltinAndPath,
    #[error("needs `builtin = \"name\"` or `path = \"file\"`")]
    Neither,
    /// A key of file models (`field_path`, `field_name`, `level`) beside `builtin`.
    #[error("`{key}` applies to `path` models only, not to `builtin`")]
    FileKeyOnBuiltin { key: &'static str },
    #[error("`displacement_scale` needs a `displacement` (the field that displaces the geometry)")]
    ScaleWithoutDisplacement,
    #[error(
        "`displacement` lists {0} names; give one vector field (\"u\") or three scalar fields ([\"u_x\", \"u_y\", \"u_z\"])"
    )]
    DisplacementNames(usize),
}

impl TryFrom<RawModelSource> for ModelSource {
    type Error = ModelSourceError;
    fn try_from(r: RawModelSource) -> Result<Self, ModelSourceError> {
        match (r.builtin, r.path) {
            (Some(_), Some(_)) => Err(ModelSourceError::BuiltinAndPath),
            (None, None) => Err(ModelSourceError::Neither),
            (Some(name), None) => {
                let extra = [
                    ("field_path", r.field_path.is_some()),
                    ("field_name", r.field_name.is_some()),
                    ("level", r.level.is_some()),
                    ("displacement", r.displacement.is_some()),
                    ("displacement_scale", r.displacement_scale.is_some()),
                ];
                match extra.iter().find(|e| e.1) {
                    Some(&(key, _)) => Err(ModelSourceError::FileKeyOnBuiltin { key }),
                    None => Ok(Self::Builtin { name }),
                }
            }
            (None, Some(path)) => Ok(Self::File {
                path,
                field_path: r.field_path,
                field_name: r.field_name,
                level: r.level,
                displacement: displacement(r.displacement, r.displacement_scale)?,
            }),
        }
    }
}

/// The displacement of a `[model]` table: the names (one, or three) and the scale (default 1).
fn displacement(
    names: Option<RawDisplacement>,
    scale: Option<f64>,
) -> Result<Option<Displacement>, ModelSourceError> {
    let fields = match names {
        None if scale.is_some() => return Err(ModelSourceError::ScaleWithoutDisplacement),
        None => return Ok(None),
        Some(RawDisplacement::One(n)) => DisplacementFields::Named(n),
        Some(RawDisplacement::Many(v)) => match <[String; 3]>::try_from(v) {
            Ok(c) => DisplacementFields::Components(c),
            Err(v) => return Err(ModelSourceError::DisplacementNames(v.len())),
        },
    };
    Ok(Some(Displacement {
        fields,
        scale: scale.unwrap_or(1.0),
    }))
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
                displacement,
            } => Self {
                builtin: None,
                path: Some(path),
                field_path,
                field_name,
                level,
                displacement_scale: displacement.as_ref().map(|d| d.scale),
                displacement: displacement.map(|d| match d.fields {
                    DisplacementFields::Named(n) => RawDisplacement::One(n),
                    DisplacementFields::Components(c) => RawDisplacement::Many(c.to_vec()),
                }),
            },
        }
    }
}

impl ModelSource {
    /// Loads the model: a built-in by name, or a file through [`formats::load_model`] with its
    /// paths as they are (call [`ModelSource::resolved`] or [`Scene::load_model`](super::Scene::load_model) first for paths
    /// relative to a scene file).
    pub fn load(&self) -> Result<Loaded, LoadError> {
        match self {
            Self::Builtin { name } => match builtin::resolve(name) {
                Ok(model) => Ok(Loaded {
                    model,
                    warnings: Vec::new(),
                    stated_topology: None,
                }),
                Err(e) => Err(LoadError::parse(
                    format!("builtin:{name}"),
                    Location {
                        token: Some("model.builtin".into()),
                        ..Location::default()
                    },
                    e.to_string(),
                )),
            },
            Self::File {
                path,
                field_path,
                field_name,
                level,
                displacement,
            } => formats::load_model(
                path,
                &LoadOptions {
                    field_path: field_path.clone(),
                    field_name: field_name.clone(),
                    level: *level,
                    displacement: displacement.clone(),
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
                displacement,
            } => Self::File {
                path: join(path),
                field_path: field_path.as_deref().map(join),
                field_name: field_name.clone(),
                level: *level,
                displacement: displacement.clone(),
            },
        }
    }
}
