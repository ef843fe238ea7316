//! What a command reads: a model named on the command line (`builtin:NAME`, a scene file, a
//! model file), the scene to render it with, its transfer function and voxel grid.

use crate::args::{FieldArgs, Resolution};
use anyhow::{Result, bail};
use isovox_core::deform::{Displacement, VectorFields};
use isovox_core::formats::{self, LoadOptions};
use isovox_core::scene::{ModelSource, Scene, TransferFunction};
use isovox_core::voxel::GridSpec;
use isovox_core::{Loaded, Model};
use std::path::PathBuf;

/// The name standing for the embedded default scene.
pub const DEFAULT_SCENE: &str = "default-scene";

/// Loads a model named on the command line: `builtin:NAME`, a scene file, or a model file.
pub fn load(input: &str, field: &FieldArgs) -> Result<(Model, Vec<String>)> {
    load_full(input, field).map(|l| (l.model, l.warnings))
}

/// [`load`], keeping what the file states besides the model (its stated topology).
pub fn load_full(input: &str, field: &FieldArgs) -> Result<Loaded> {
    let mut loaded = load_source(input, field)?;
    let model = std::mem::take(&mut loaded.model);
    loaded.model = isovox_core::derived::shown(model, field.derived)
        .map_err(|e| anyhow::anyhow!("{input}: --derived: {e}"))?;
    Ok(loaded)
}

/// The model of [`load_full`] as its source gives it (a scene's showing what the scene asks).
fn load_source(input: &str, field: &FieldArgs) -> Result<Loaded> {
    if let Some(name) = input.strip_prefix("builtin:") {
        if field.displacement.is_some() || field.displacement_scale.is_some() {
            bail!(
                "{input}: a built-in model carries no vector field; --displacement needs an IFEM HDF5 result"
            );
        }
        return Ok(Loaded {
            model: isovox_core::builtin::resolve(name)?,
            warnings: Vec::new(),
            stated_topology: None,
        });
    }
    let path = PathBuf::from(input);
    if path.extension().is_some_and(|e| e == "toml") {
        let mut scene = Scene::load(&path)?;
        displace_scene(input, &mut scene, field)?;
        derive_scene(&mut scene, field);
        return Ok(scene.load_model()?);
    }
    if path.extension().is_some_and(|e| e == "hdf5" || e == "h5") && field.field.is_none() {
        let fields = formats::ifem::list_fields(&path)?;
        let mut s = format!(
            "{}: choose a field with --field NAME; the file has:",
            path.display()
        );
        for f in fields {
            s.push_str(&format!("\n  {f}"));
        }
        bail!(s);
    }
    Ok(formats::load_model(
        &path,
        &LoadOptions {
            field_path: field.field_file.clone(),
            field_name: field.field.clone(),
            level: field.level,
            displacement: displacement(field)?,
        },
    )?)
}

/// The displacement the flags ask for: `--displacement NAME[,NAME,NAME]` at
/// `--displacement-scale S` (default 1), or none.
pub fn displacement(field: &FieldArgs) -> Result<Option<Displacement>> {
    let scale = field.displacement_scale.unwrap_or(1.0);
    if !scale.is_finite() {
        bail!("--displacement-scale: {scale} is not finite");
    }
    match &field.displacement {
        Some(name) if name.is_empty() => bail!("--displacement: the field name is empty"),
        Some(name) => Ok(Some(Displacement {
            fields: VectorFields::Named(name.clone()),
            scale,
        })),
        None if field.displacement_scale.is_some() => {
            bail!(
                "--displacement-scale needs --displacement NAME (the field that displaces the geometry)"
            )
        }
        None => Ok(None),
    }
}

/// A scene's displacement replaced by the flags': `--displacement` (with its scale), or
/// `--displacement-scale` alone for the scene's own displacement.
fn displace_scene(input: &str, scene: &mut Scene, field: &FieldArgs) -> Result<()> {
    if field.displacement.is_none() && field.displacement_scale.is_none() {
        return Ok(());
    }
    let ModelSource::File { displacement, .. } = &mut scene.model else {
        bail!(
            "{input}: the scene's model is a built-in, which carries no vector field for --displacement"
        );
    };
    match (self::displacement(field), displacement.as_mut()) {
        (Ok(Some(d)), _) => *displacement = Some(d),
        (Err(_), Some(d)) if field.displacement.is_none() => {
            d.scale = field.displacement_scale.unwrap_or(d.scale);
            if !d.scale.is_finite() {
                bail!("--displacement-scale: {} is not finite", d.scale);
            }
        }
        (Err(e), _) => return Err(e),
        (Ok(None), _) => {}
    }
    Ok(())
}

/// A scene for `input`: the embedded default scene, the scene file itself, or a model with a
/// fitted camera and the default transfer function over its field range
/// ([`Scene::for_model`]).
pub fn scene_for(input: &str, field: &FieldArgs) -> Result<(Scene, Model, Vec<String>)> {
    if input == DEFAULT_SCENE || input.ends_with(".toml") {
        let mut scene = match input {
            DEFAULT_SCENE => Scene::default_scene(),
            _ => Scene::load(input)?,
        };
        displace_scene(input, &mut scene, field)?;
        derive_scene(&mut scene, field);
        let loaded = scene.load_model()?;
        return Ok((scene, loaded.model, loaded.warnings));
    }
    let (model, mut warnings) = load(input, field)?;
    let scene = Scene::for_model(model_source(input, field), &model);
    warnings.extend(isovox_core::derived::no_field_note(&model));
    Ok((scene, model, warnings))
}

/// A scene's derived field replaced by `--derived`, where given.
fn derive_scene(scene: &mut Scene, field: &FieldArgs) {
    if field.derived.is_some() {
        *scene.model.derived_mut() = field.derived;
    }
}

/// Where a model named on the command line (not a scene) comes from.
fn model_source(input: &str, field: &FieldArgs) -> ModelSource {
    match input.strip_prefix("builtin:") {
        Some(name) => ModelSource::Builtin {
            name: name.into(),
            derived: field.derived,
        },
        None => ModelSource::File {
            path: input.into(),
            field_path: field.field_file.clone(),
            field_name: field.field.clone(),
            level: field.level,
            displacement: displacement(field).ok().flatten(),
            derived: field.derived,
        },
    }
}

/// Prints the readers' warnings on stderr.
pub fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// The scene's transfer function over the model's field range (over [0, 1] for the parameter w
/// a model without field shows).
pub fn transfer_function(input: &str, scene: &Scene, model: &Model) -> Result<TransferFunction> {
    let range = model.shown_range();
    scene
        .transfer_function(Some(range))
        .map_err(|e| anyhow::anyhow!("{input}: transfer_function: {e}"))
}

/// The voxels per axis of the grid a render uses: `--grid` (N per axis or NXxNYxNZ), else the
/// scene's.
pub fn grid_resolution(grid: Option<Resolution>, scene: &Scene) -> [u32; 3] {
    match grid {
        Some(Resolution::Cubic(n)) => [n; 3],
        Some(Resolution::PerAxis(r)) => r,
        None => scene.render.voxel_resolution.dims(),
    }
}

/// The voxel grid a render uses ([`grid_resolution`]) over the model.
pub fn grid_spec(model: &Model, grid: Option<Resolution>, scene: &Scene) -> GridSpec {
    GridSpec::for_model(model, grid_resolution(grid, scene))
}
