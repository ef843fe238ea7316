//! Opening files: scenes (`.toml`) as they are, model files (`.g2`, G+Smo `.xml`, IFEM
//! `.hdf5`) with a fitted camera and the default transfer function, as the CLI's `render`
//! does, so that the app and the CLI show the same picture of the same file.
//!
//! The embedded default scene and model files open with the `auto` method ([`app_scene`]); a
//! scene file keeps the method it names.
//!
//! An IFEM result holds several fields; without a chosen one the loader reports the list
//! (as the CLI's `info` does) and the UI lets the user pick.

use isovox_core::Model;
use isovox_core::formats::{self, LoadOptions, ifem::IfemField};
use isovox_core::scene::{Method, ModelSource, Scene};
use std::path::{Path, PathBuf};

/// Why a file did not open. The messages name the file, the place and the problem (the
/// [`isovox_core::LoadError`] Display).
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Load(#[from] isovox_core::LoadError),
    /// An IFEM file needs a field chosen from `fields`.
    #[error("{path}: choose a field; the file has {}", fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "))]
    ChooseField {
        path: PathBuf,
        fields: Vec<IfemField>,
    },
    #[error("{path}: the model has no blocks")]
    Empty { path: PathBuf },
}

/// A file opened: its scene (camera, transfer function, settings), its model and the
/// readers' warnings.
#[derive(Debug)]
pub struct Opened {
    pub scene: Scene,
    pub model: Model,
    pub warnings: Vec<String>,
}

/// The embedded default scene (the twisted bar) with its model.
pub fn default_scene() -> Result<Opened, OpenError> {
    let scene = app_scene(Scene::default_scene());
    let loaded = scene.load_model()?;
    Ok(Opened {
        scene,
        model: loaded.model,
        warnings: loaded.warnings,
    })
}

/// Opens `path`: a scene file, a model file (`field` picks an IFEM field), or `builtin:NAME`
/// (any name [`isovox_core::builtin::resolve`] takes) with the CLI's fitted camera.
pub fn open(path: &Path, field: Option<&str>) -> Result<Opened, OpenError> {
    if let Some(name) = path.to_str().and_then(|s| s.strip_prefix("builtin:")) {
        let source = ModelSource::Builtin {
            name: name.into(),
            derived: None,
        };
        let model = source.load()?.model;
        return Ok(Opened {
            scene: app_scene(Scene::for_model(source, &model)),
            model,
            warnings: Vec::new(),
        });
    }
    let is = |exts: &[&str]| {
        path.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
    };
    if is(&["toml"]) {
        let scene = Scene::load(path)?;
        let loaded = scene.load_model()?;
        if loaded.model.blocks.is_empty() {
            return Err(OpenError::Empty { path: path.into() });
        }
        let mut warnings = loaded.warnings;
        warn_constant_field(path, &loaded.model, &mut warnings);
        return Ok(Opened {
            scene,
            model: loaded.model,
            warnings,
        });
    }
    if is(&["hdf5", "h5"]) && field.is_none() {
        let fields = formats::ifem::list_fields(path)?;
        return Err(OpenError::ChooseField {
            path: path.into(),
            fields,
        });
    }
    let loaded = formats::load_model(
        path,
        &LoadOptions {
            field_name: field.map(str::to_string),
            ..Default::default()
        },
    )?;
    if loaded.model.blocks.is_empty() {
        return Err(OpenError::Empty { path: path.into() });
    }
    let model = isovox_core::derived::shown(loaded.model, None).map_err(|e| {
        OpenError::Load(isovox_core::LoadError::parse(
            path.display().to_string(),
            Default::default(),
            e.to_string(),
        ))
    })?;
    let mut warnings = loaded.warnings;
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let source = ModelSource::File {
        path: absolute,
        field_path: None,
        field_name: field.map(str::to_string),
        level: None,
        displacement: None,
        derived: None,
    };
    // The CLI's fitted camera and step for a model file.
    let scene = app_scene(Scene::for_model(source, &model));
    warnings.extend(isovox_core::derived::no_field_note(&model));
    warn_constant_field(path, &model, &mut warnings);
    Ok(Opened {
        scene,
        model,
        warnings,
    })
}

/// A scene the app made (the embedded default, a model file's) with the app's method: `auto`,
/// the cheapest method within the accuracy gates ([`Method::Auto`]), where the CLI renders the
/// direct method.
fn app_scene(mut scene: Scene) -> Scene {
    scene.render.method = Method::Auto;
    scene
}

/// A constant field renders (as the CLI's `render` does) with the transfer function's colour at
/// the low end of its widened range; say so, since with most presets that end is transparent.
fn warn_constant_field(path: &Path, model: &Model, warnings: &mut Vec<String>) {
    if let Some((lo, hi)) = model.field_range()
        && model.has_field()
        && hi <= lo
    {
        warnings.push(format!(
            "{}: the field is constant ({lo}); it shows the transfer function's colour at the low end of its range",
            path.display()
        ));
    }
}

/// The scene as a file the CLI renders from anywhere: model paths made absolute.
pub fn portable_scene(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.model = match scene.resolved_model() {
        ModelSource::File {
            path,
            field_path,
            field_name,
            level,
            displacement,
            derived,
        } => ModelSource::File {
            path: std::path::absolute(&path).unwrap_or(path),
            field_path: field_path.map(|p| std::path::absolute(&p).unwrap_or(p)),
            field_name,
            level,
            displacement,
            derived,
        },
        builtin => builtin,
    };
    s
}
