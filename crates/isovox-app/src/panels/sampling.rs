//! The sampling controls: method, step, supersampling (fixed or adaptive), empty-space
//! skipping, the scalar interpolation, pre-integration and early termination.

use super::labelled;
use crate::state::Document;
use isovox_core::scene::{Method, ScalarInterpolation};

pub fn ui(ui: &mut egui::Ui, doc: &mut Document) {
    let settings = &mut doc.settings;
    egui::ComboBox::from_label("method")
        .selected_text(settings.method.name())
        .show_ui(ui, |ui| {
            for m in Method::ALL {
                ui.selectable_value(&mut settings.method, m, m.name());
            }
        })
        .response
        .on_hover_text(format!(
            "auto: the cheapest method within the accuracy gates, {} pre-integrated where the \
             scalar is linear",
            Method::AUTO
        ));
    let size = doc.model.model.size().max(1e-12);
    ui.horizontal(|ui| {
        labelled(
            ui,
            "step",
            egui::DragValue::new(&mut settings.step)
                .range(1e-5 * size..=size)
                .speed(1e-4 * size)
                .max_decimals(5),
        );
    });
    ui.horizontal(|ui| {
        labelled(
            ui,
            "supersampling",
            egui::DragValue::new(&mut settings.supersampling)
                .range(0..=isovox_core::scene::MAX_SUPERSAMPLING),
        );
        ui.checkbox(&mut settings.adaptive_supersampling, "adaptive")
            .on_hover_text(
                "More sub-steps where the scalar crosses the transfer function's narrow \
                 pieces between two samples (never fewer than the number set)",
            );
        // On the same row: the panel must fit the tests' 800x600 window.
        ui.checkbox(&mut settings.empty_space_skipping, "skip empty")
            .on_hover_text(
                "Rays jump over bricks where the transfer function is transparent over \
                 every value the field can take (the same image, fewer samples; linear \
                 scalar only)",
            );
    });
    ui.horizontal(|ui| {
        let mut hermite = settings.interpolation == ScalarInterpolation::CubicHermite;
        if ui
            .checkbox(&mut hermite, "cubic Hermite scalar")
            .on_hover_text(
                "The scalar between two samples from their values and the field's \
                 derivatives along the ray: the same accuracy at a larger step",
            )
            .changed()
        {
            settings.interpolation = if hermite {
                ScalarInterpolation::CubicHermite
            } else {
                ScalarInterpolation::Linear
            };
            // A cubic scalar is not a function of the two end values.
            settings.pre_integration &= !hermite;
        }
        // `auto` pre-integrates by itself.
        let auto = settings.method == Method::Auto;
        let mut shown = settings.pre_integration || (auto && !hermite);
        if ui
            .add_enabled(!auto, egui::Checkbox::new(&mut shown, "pre-integrated"))
            .on_hover_text(
                "One lookup per interval in a table of the transfer function integrated \
                 over one step between every pair of values, in place of the sub-steps \
                 (rebuilt when the function or the step changes; linear scalar only)",
            )
            .changed()
        {
            settings.pre_integration = shown;
            if shown {
                settings.interpolation = ScalarInterpolation::Linear;
            }
        }
    });

    ui.horizontal(|ui| {
        labelled(
            ui,
            "early termination alpha",
            egui::DragValue::new(&mut settings.early_termination_alpha)
                .range(0.01..=1.0)
                .speed(0.005),
        );
    });
}
