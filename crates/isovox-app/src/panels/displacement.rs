//! The Model panel's displacement controls, shown where the open result has a vector field: the
//! field (or none), the scale slider and what the shown shape has applied
//! ([`crate::displacement`]). A new choice applies at once, the slider when it is let go.

use super::labelled;
use crate::app::IsovoxApp;
use isovox_core::deform::VectorFields;

impl IsovoxApp {
    pub(crate) fn displacement_ui(&mut self, ui: &mut egui::Ui) {
        if !self.displacement.is_shown() {
            return;
        }
        let c = &self.displacement;
        let label = |f: &Option<VectorFields>| match f {
            Some(VectorFields::Named(n)) => n.clone(),
            Some(f @ VectorFields::Components(_)) => f.to_string(),
            None => "none".to_string(),
        };
        let mut choice = c.chosen.clone();
        let mut options: Vec<Option<VectorFields>> = vec![None];
        options.extend(
            c.fields
                .iter()
                .map(|f| Some(VectorFields::Named(f.clone()))),
        );
        if let Some(applied) = &c.applied
            && !options.contains(&Some(applied.fields.clone()))
        {
            options.push(Some(applied.fields.clone()));
        }
        let mut picked = false;
        ui.horizontal(|ui| {
            ui.label("displacement");
            egui::ComboBox::from_id_salt("isovox-displacement")
                .selected_text(label(&choice))
                .show_ui(ui, |ui| {
                    for o in &options {
                        picked |= ui
                            .selectable_value(&mut choice, o.clone(), label(o))
                            .changed();
                    }
                })
                .response
                .on_hover_text(
                    "Warp by vector: the shape phi + s u for a vector field u of the result, \
                     exact on the spline (the scene's model.displacement)",
                );
        });
        if picked {
            self.choose_displacement(choice);
        }
        let c = &mut self.displacement;
        let enabled = c.chosen.is_some();
        let max = c.max_scale;
        let slider = ui
            .add_enabled_ui(enabled, |ui| {
                labelled(
                    ui,
                    "scale",
                    egui::Slider::new(&mut c.scale, 0.0..=max)
                        .clamping(egui::SliderClamping::Never),
                )
            })
            .inner;
        let released = slider.drag_stopped() || (slider.changed() && !slider.dragged());
        ui.weak(match &c.applied {
            Some(d) => format!("shown: {} at scale {}", d.fields, d.scale),
            None => "shown: undeformed".to_string(),
        });
        if picked || released {
            self.apply_displacement();
        }
    }
}
