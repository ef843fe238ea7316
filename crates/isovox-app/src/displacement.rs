//! The deformed shape, as ParaView's "Warp By Vector": the Model panel's choice of a vector
//! field of the open IFEM result and its scale `s`, shown as the geometry `phi + s u`, exact on
//! the spline ([`isovox_core::deform`]).
//!
//! Applying a choice reloads the model through the scene's own loading path (its
//! `model.displacement`, in the background: [`crate::reload`]), so the saved scene and `isovox
//! render` show the same shape; a load
//! that fails (a displacement that folds the geometry at that scale, say) keeps the shown model
//! and puts the controls back to what it shows. The camera, the settings and the transfer
//! function stay: the field is the same, only the shape moves.

use crate::app::IsovoxApp;
use crate::reload::Reload;
use isovox_core::Model;
use isovox_core::deform::{Displacement, VectorFields, max_magnitude};
use isovox_core::formats::ifem;
use isovox_core::scene::{ModelSource, Scene};
use std::path::Path;

/// The slider reaches the scale at which the largest displacement is this fraction of the
/// model's size (rounded up to 1, 2 or 5 times a power of ten).
pub const SLIDER_SIZE_FRACTION: f64 = 0.5;

/// The displacement controls of the open model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisplacementControls {
    /// The open IFEM result's vector fields (3 components); none: no controls (unless the
    /// scene itself names a displacement).
    pub fields: Vec<String>,
    /// The displacement chosen in the panel (`None`: the undeformed shape).
    pub chosen: Option<VectorFields>,
    /// The scale `s` chosen in the panel.
    pub scale: f64,
    /// The slider's upper end ([`slider_max`]).
    pub max_scale: f64,
    /// What the shown model has applied.
    pub applied: Option<Displacement>,
}

impl DisplacementControls {
    /// The controls for `scene`'s model (`model` as loaded): the vector fields of an IFEM
    /// result and the scene's displacement as the choice.
    pub fn of(scene: &Scene, model: &Model) -> Self {
        let ModelSource::File {
            path,
            level,
            displacement,
            ..
        } = scene.resolved_model()
        else {
            return Self::default();
        };
        let fields = vector_fields(&path);
        let chosen = displacement.as_ref().map(|d| d.fields.clone());
        let scale = displacement.as_ref().map_or(1.0, |d| d.scale);
        let max_scale = chosen
            .as_ref()
            .map_or(1.0, |f| slider_max(&path, f, level, model).max(scale.abs()));
        Self {
            fields,
            chosen,
            scale,
            max_scale,
            applied: displacement,
        }
    }

    /// Whether the panel shows the controls.
    pub fn is_shown(&self) -> bool {
        !self.fields.is_empty() || self.applied.is_some()
    }

    /// The displacement the controls ask for.
    pub fn wanted(&self) -> Option<Displacement> {
        self.chosen.clone().map(|fields| Displacement {
            fields,
            scale: self.scale,
        })
    }
}

/// The names of the vector fields (3 components) of an IFEM result; none for other files.
fn vector_fields(path: &Path) -> Vec<String> {
    let ifem = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"));
    if !ifem {
        return Vec::new();
    }
    let mut names: Vec<String> = ifem::list_fields(path)
        .unwrap_or_default()
        .into_iter()
        .filter(|f| f.components == 3)
        .map(|f| f.name)
        .collect();
    names.dedup();
    names
}

/// The slider's upper end for displacement `fields` of the result at `path` on `model`: the
/// scale at which the largest control vector of the displacement is [`SLIDER_SIZE_FRACTION`]
/// of the model's bounding-box diagonal, rounded up to 1, 2 or 5 times a power of ten (1 where
/// the displacement cannot be read or is zero).
pub fn slider_max(path: &Path, fields: &VectorFields, level: Option<usize>, model: &Model) -> f64 {
    let Ok((u, _)) = ifem::read_displacement(path, fields, level) else {
        return 1.0;
    };
    let u: Vec<_> = u.into_iter().map(|p| p.1).collect();
    let largest = max_magnitude(&u);
    let raw = SLIDER_SIZE_FRACTION * model.size() / largest;
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&v| v >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

impl IsovoxApp {
    /// Chooses the displacement (`None`: undeformed) and sizes the slider for it.
    pub fn choose_displacement(&mut self, fields: Option<VectorFields>) {
        let c = &mut self.displacement;
        c.chosen = fields;
        if let (Some(f), ModelSource::File { path, level, .. }) =
            (&c.chosen, self.doc.scene.resolved_model())
        {
            c.max_scale = slider_max(&path, f, level, &self.doc.model.model);
            c.scale = c.scale.min(c.max_scale);
        }
    }

    /// Shows the model displaced as the controls ask ([`DisplacementControls::wanted`]):
    /// reloaded through the scene's loading path in the background ([`crate::reload`]); where
    /// that fails, the error shows, the model stays and the controls go back to what it shows.
    pub fn apply_displacement(&mut self) {
        let wanted = self.displacement.wanted();
        if wanted == self.displacement.applied {
            return;
        }
        let mut source = self.source_to_reload();
        let ModelSource::File { displacement, .. } = &mut source else {
            self.messages.error =
                Some("a built-in model has no vector field to displace it by".into());
            return;
        };
        *displacement = wanted.clone();
        self.start_reload(Reload::Displacement(wanted), source);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_controls_for_a_builtin_and_the_wanted_displacement_follows_the_choice() {
        let scene = Scene::default_scene();
        let model = scene.load_model().map(|l| l.model).unwrap_or_default();
        let c = DisplacementControls::of(&scene, &model);
        assert!(!c.is_shown());
        assert_eq!(c.wanted(), None);
        let c = DisplacementControls {
            chosen: Some(VectorFields::Named("u".into())),
            scale: 0.5,
            ..c
        };
        assert_eq!(
            c.wanted(),
            Some(Displacement {
                fields: VectorFields::Named("u".into()),
                scale: 0.5
            })
        );
    }
}
