//! Where a scene's model comes from: a built-in by name or files (geometry, optional separate
//! field, an HDF5 field name and time level, a displacement), the derived field it shows, and
//! loading it.

use crate::builtin;
use crate::deform::{Displacement, VectorFields};
use crate::derived::DerivedField;
use crate::error::{LoadError, Location};
use crate::formats::{self, LoadOptions, Loaded};
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the model comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawModelSource", into = "RawModelSource")]
pub enum ModelSource {
    /// `builtin = "twisted_bar"`: one of [`builtin::names`] or a parametrised name
    /// ([`builtin::resolve`]).
    Builtin {
        name: String,
        /// `derived = "scaled_jacobian"`: the derived field shown instead of the model's own.
        derived: Option<DerivedField>,
    },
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
        /// `derived = "det_jacobian"`: the derived field shown instead of the field (a vector
        /// field shows its `magnitude`, a file without a field its `scaled_jacobian`).
        derived: Option<DerivedField>,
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    derived: Option<String>,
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
    #[error("`derived = \"{0}\"` is not a derived field; use one of {1}")]
    UnknownDerived(String, String),
}

/// The derived field named `derived` in a `[model]` table.
fn derived(name: Option<String>) -> Result<Option<DerivedField>, ModelSourceError> {
    name.map(|n| {
        DerivedField::parse(&n).ok_or_else(|| {
            let names: Vec<_> = DerivedField::ALL.iter().map(|d| d.name()).collect();
            ModelSourceError::UnknownDerived(n, names.join(", "))
        })
    })
    .transpose()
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
                    None => Ok(Self::Builtin {
                        name,
                        derived: derived(r.derived)?,
                    }),
                }
            }
            (None, Some(path)) => Ok(Self::File {
                path,
                field_path: r.field_path,
                field_name: r.field_name,
                level: r.level,
                displacement: displacement(r.displacement, r.displacement_scale)?,
                derived: derived(r.derived)?,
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
        Some(RawDisplacement::One(n)) => VectorFields::Named(n),
        Some(RawDisplacement::Many(v)) => match <[String; 3]>::try_from(v) {
            Ok(c) => VectorFields::Components(c),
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
            ModelSource::Builtin { name, derived } => Self {
                builtin: Some(name),
                derived: derived.map(|d| d.name().to_string()),
                ..Self::default()
            },
            ModelSource::File {
                path,
                field_path,
                field_name,
                level,
                displacement,
                derived,
            } => Self {
                builtin: None,
                path: Some(path),
                field_path,
                field_name,
                level,
                derived: derived.map(|d| d.name().to_string()),
                displacement_scale: displacement.as_ref().map(|d| d.scale),
                displacement: displacement.map(|d| match d.fields {
                    VectorFields::Named(n) => RawDisplacement::One(n),
                    VectorFields::Components(c) => RawDisplacement::Many(c.to_vec()),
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
        let loaded = match self {
            Self::Builtin { name, .. } => match builtin::resolve(name) {
                Ok(model) => Loaded {
                    model,
                    warnings: Vec::new(),
                    stated_topology: None,
                },
                Err(e) => return Err(Self::error(format!("builtin:{name}"), "model.builtin", e)),
            },
            Self::File {
                path,
                field_path,
                field_name,
                level,
                displacement,
                ..
            } => formats::load_model(
                path,
                &LoadOptions {
                    field_path: field_path.clone(),
                    field_name: field_name.clone(),
                    level: *level,
                    displacement: displacement.clone(),
                },
            )?,
        };
        self.with_derived(loaded)
    }

    /// The union of the shown field's ranges over the time `levels` of an IFEM result (this
    /// source at each level; `loaded`, a level already loaded, is not read again), what a
    /// colour range fixed across a series takes: `None` where no level has a field.
    /// `progress(done, of)` after each level.
    pub fn levels_range(
        &self,
        levels: &[usize],
        loaded: Option<(usize, &Model)>,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Option<(f64, f64)>, LoadError> {
        let mut union: Option<(f64, f64)> = None;
        for (i, &l) in levels.iter().enumerate() {
            let range = match loaded {
                Some((at, model)) if at == l => model.field_range(),
                _ => {
                    let mut source = self.clone();
                    if let Self::File { level, .. } = &mut source {
                        *level = Some(l);
                    }
                    source.load()?.model.field_range()
                }
            };
            if let Some((lo, hi)) = range {
                union = Some(union.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
            }
            progress(i + 1, levels.len());
        }
        Ok(union)
    }

    /// The derived field asked for (`None`: the model's field, or the default of
    /// [`crate::derived::shown`]).
    pub fn derived(&self) -> Option<DerivedField> {
        match self {
            Self::Builtin { derived, .. } | Self::File { derived, .. } => *derived,
        }
    }

    /// The derived field to show, settable (`--derived`, the app's choice).
    pub fn derived_mut(&mut self) -> &mut Option<DerivedField> {
        match self {
            Self::Builtin { derived, .. } | Self::File { derived, .. } => derived,
        }
    }

    /// `loaded` showing [`ModelSource::derived`] (or the default for a model without a field,
    /// [`crate::derived::shown`]).
    fn with_derived(&self, mut loaded: Loaded) -> Result<Loaded, LoadError> {
        let model = std::mem::take(&mut loaded.model);
        loaded.model = crate::derived::shown(model, self.derived())
            .map_err(|e| Self::error(self.describe(), "model.derived", e))?;
        Ok(loaded)
    }

    /// A load error at `key` of the `[model]` table.
    fn error(file: String, key: &str, e: impl std::fmt::Display) -> LoadError {
        LoadError::parse(
            file,
            Location {
                token: Some(key.into()),
                ..Location::default()
            },
            e.to_string(),
        )
    }

    /// The model's file, or `builtin:NAME`.
    fn describe(&self) -> String {
        match self {
            Self::Builtin { name, .. } => format!("builtin:{name}"),
            Self::File { path, .. } => path.display().to_string(),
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
                derived,
            } => Self::File {
                path: join(path),
                field_path: field_path.as_deref().map(join),
                field_name: field_name.clone(),
                level: *level,
                displacement: displacement.clone(),
                derived: *derived,
            },
        }
    }
}
