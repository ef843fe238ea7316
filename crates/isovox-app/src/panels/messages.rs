//! Errors and warnings, the full width of the view.

use crate::state::Messages;
use egui::Color32;

pub fn ui(ui: &mut egui::Ui, messages: &mut Messages) {
    if let Some(e) = messages.error.clone() {
        ui.horizontal_wrapped(|ui| {
            ui.colored_label(Color32::from_rgb(220, 50, 50), e);
            if ui.small_button("dismiss").clicked() {
                messages.error = None;
            }
        });
    }
    for w in &messages.warnings {
        ui.colored_label(Color32::from_rgb(200, 150, 0), w);
    }
}
