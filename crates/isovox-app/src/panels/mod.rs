//! The window's panels, one module each: the top bar (view modes, the reference), the left
//! panel's sections (model, camera, sampling, voxel grid, effects, isosurfaces and slices,
//! saving), the bottom panel's transfer function and status, the messages and the central view.
//!
//! A panel that edits one part of the state takes that part; one that opens files, saves or
//! sends requests is a method of [`IsovoxApp`].

use crate::app::IsovoxApp;

pub mod camera;
pub mod derived;
pub mod displacement;
pub mod effects;
pub mod grid;
pub mod levels;
pub mod messages;
pub mod model;
pub mod sampling;
pub mod save;
pub mod status;
pub mod surfaces;
pub mod top_bar;
pub mod transfer;
pub mod view;

impl IsovoxApp {
    /// The left panel: model, camera, rendering, saving.
    pub(crate) fn left_panel(&mut self, ui: &mut egui::Ui) {
        self.model_ui(ui);
        ui.separator();
        camera::ui(ui, &mut self.doc);
        ui.separator();
        ui.heading("Rendering");
        sampling::ui(ui, &mut self.doc);
        grid::ui(ui, &mut self.doc, self.render.grid_info.as_ref());
        effects::shading_ui(ui, &mut self.doc.settings);
        effects::clip_planes_ui(ui, &mut self.doc);
        surfaces::isosurfaces_ui(ui, &mut self.doc);
        surfaces::slices_ui(ui, &mut self.doc);
        ui.checkbox(&mut self.doc.settings.legend, "colour legend")
            .on_hover_text(
                "The transfer function's colours over its range, with ticks, the field's name \
                 and the opacity, at the view's right edge (the scene's render.legend; \
                 isovox render draws it into the PNG)",
            );
        ui.horizontal(|ui| {
            labelled(
                ui,
                "resolution scale",
                egui::DragValue::new(&mut self.view.render_scale)
                    .range(0.05..=2.0)
                    .speed(0.01),
            );
            if ui.button("Render again").clicked() {
                self.rerender();
            }
        });
        ui.separator();
        self.save_ui(ui);
    }

    /// The bottom panel: the transfer function, and the status beside it.
    pub(crate) fn bottom_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_top(|ui| {
            let tf_width = (ui.available_width() * 0.55).max(200.0);
            let model = self.doc.model.clone();
            let mut picked = None;
            ui.vertical(|ui| {
                ui.set_width(tf_width);
                transfer::ui(
                    ui,
                    &mut self.doc.tf,
                    &mut self.doc.settings.isosurfaces,
                    &mut self.files,
                    &mut self.messages,
                    &mut |ui| picked = derived::colour_by(ui, &model.model),
                );
            });
            if let Some(d) = picked {
                self.show_derived(d);
            }
            ui.separator();
            ui.vertical(|ui| {
                egui::ScrollArea::vertical()
                    .id_salt("isovox-status")
                    .show(ui, |ui| status::ui(ui, &self.render, &mut self.view));
            });
        });
    }
}

/// A widget after its label, named by it (for accessibility and the UI tests).
pub(crate) fn labelled(ui: &mut egui::Ui, text: &str, widget: impl egui::Widget) -> egui::Response {
    let label = ui.label(text);
    ui.add(widget).labelled_by(label.id)
}
