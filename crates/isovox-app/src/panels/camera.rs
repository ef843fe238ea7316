//! The camera section: eye, target and field of view; reset to the scene's camera, fit to the
//! model.

use super::labelled;
use crate::state::Document;

pub fn ui(ui: &mut egui::Ui, doc: &mut Document) {
    ui.heading("Camera");
    ui.weak("drag: orbit, right/middle drag or shift: pan, scroll: zoom; keys: arrows, +/-, R reset, F fit");
    let bbox = doc.model.model.bbox();
    let mut changed = false;
    for (label, v) in [
        ("eye", &mut doc.camera.eye),
        ("target", &mut doc.camera.target),
    ] {
        ui.horizontal(|ui| {
            ui.label(label);
            for c in v.iter_mut() {
                changed |= ui
                    .add(
                        egui::DragValue::new(c)
                            .speed(0.01 * bbox.diagonal().max(1e-6))
                            .max_decimals(4),
                    )
                    .changed();
            }
        });
    }
    ui.horizontal(|ui| {
        changed |= labelled(
            ui,
            "fov",
            egui::DragValue::new(&mut doc.camera.fov_y_deg)
                .range(1.0..=170.0)
                .suffix(" deg"),
        )
        .changed();
        if ui.button("Reset").clicked() {
            doc.camera = doc.scene.camera.clone();
        }
        if ui.button("Fit").clicked() {
            doc.camera = crate::camera::fit(&doc.camera, &bbox);
        }
    });
    if changed {
        crate::camera::fit_clip_planes(&mut doc.camera, &bbox);
    }
}
