//! The isosurfaces and the slices, beside the clipping planes: list, add (up to what the
//! ray-caster's view parameters hold), edit, remove.
//!
//! They edit the document's render settings directly, as the clipping planes do: the next UI
//! pass sends a new request because the settings differ from the last one sent, so every edit
//! re-renders and is part of the saved scene. Values the scene would reject (a non-finite level,
//! a zero normal) are never kept: the last valid one stays.

use super::labelled;
use crate::state::Document;
use isovox_core::scene::{Isosurface, MAX_ISOSURFACES, MAX_SLICES, Slice};

/// Isosurfaces: each a level (field units), the transfer function's colour there or one of its
/// own, and an opacity. "Add" puts one at the value picked on the histogram, else at the middle
/// of the transfer function's range.
pub fn isosurfaces_ui(ui: &mut egui::Ui, doc: &mut Document) {
    let (lo, hi) = doc.tf.range;
    let speed = 1e-3 * (hi - lo).abs().max(1e-12);
    let tf = &doc.tf;
    let surfaces = &mut doc.settings.isosurfaces;
    ui.label(format!(
        "isosurfaces ({} of {})",
        surfaces.len(),
        MAX_ISOSURFACES
    ));
    let mut remove = None;
    for (k, s) in surfaces.iter_mut().enumerate() {
        ui.push_id(("isosurface", k), |ui| {
            ui.horizontal(|ui| {
                let before = s.value;
                labelled(
                    ui,
                    "value",
                    egui::DragValue::new(&mut s.value)
                        .speed(speed)
                        .max_decimals(6),
                );
                if !s.value.is_finite() {
                    s.value = before;
                }
                // Narrow, so that the row fits the panel's width beside the other sections.
                ui.spacing_mut().slider_width = 60.0;
                labelled(
                    ui,
                    "opacity",
                    egui::Slider::new(&mut s.opacity, 0.0..=1.0).max_decimals(2),
                );
            });
            ui.horizontal(|ui| {
                let mut from_tf = s.color.is_none();
                if ui
                    .checkbox(&mut from_tf, "transfer function's colour")
                    .changed()
                {
                    // Unticked: start from the colour it shows now, so nothing jumps.
                    s.color = (!from_tf).then(|| {
                        let c = tf.eval(s.value);
                        [c[0], c[1], c[2]]
                    });
                }
                if let Some(c) = &mut s.color {
                    // Taken only when the picker changed it: the picker's HSV round trip moves
                    // the last bits, which would otherwise re-render a frame for nothing.
                    let mut picked = *c;
                    if egui::color_picker::color_edit_button_rgb(ui, &mut picked).changed() {
                        *c = picked.map(|v| {
                            if v.is_finite() {
                                v.clamp(0.0, 1.0)
                            } else {
                                0.0
                            }
                        });
                    }
                }
                if ui.button("Remove").clicked() {
                    remove = Some(k);
                }
            });
        });
    }
    if let Some(k) = remove {
        surfaces.remove(k);
    }
    if surfaces.len() < MAX_ISOSURFACES && ui.button("Add isosurface").clicked() {
        let value = tf.picked_value().unwrap_or(0.5 * (lo + hi));
        surfaces.push(Isosurface::at(value));
    }
}

/// Slices: origin and normal each, drawn in the transfer function's colours; "Add" puts one
/// through the model's centre across the view direction, and "view direction" turns one there
/// again after the camera moved.
pub fn slices_ui(ui: &mut egui::Ui, doc: &mut Document) {
    let size = doc.model.model.size().max(1e-12);
    let view = view_direction(doc);
    let slices = &mut doc.settings.slices;
    ui.label(format!("slices ({} of {})", slices.len(), MAX_SLICES));
    let mut remove = None;
    for (k, s) in slices.iter_mut().enumerate() {
        ui.push_id(("slice", k), |ui| {
            ui.horizontal(|ui| {
                ui.label("origin");
                let before = s.origin;
                for v in s.origin.iter_mut() {
                    ui.add(egui::DragValue::new(v).speed(2e-3 * size).max_decimals(4));
                }
                if s.origin.iter().any(|v| !v.is_finite()) {
                    s.origin = before;
                }
            });
            ui.horizontal(|ui| {
                ui.label("normal");
                let before = s.normal;
                for v in s.normal.iter_mut() {
                    ui.add(egui::DragValue::new(v).speed(0.01).max_decimals(3));
                }
                // A zero normal is no plane: keep the last valid one.
                if s.normal.iter().all(|v| *v == 0.0) || s.normal.iter().any(|v| !v.is_finite()) {
                    s.normal = before;
                }
            });
            ui.horizontal(|ui| {
                if ui
                    .button("view direction")
                    .on_hover_text("Turn the slice to face the camera (its normal along the view)")
                    .clicked()
                {
                    s.normal = view.to_array();
                }
                if ui.button("Remove").clicked() {
                    remove = Some(k);
                }
            });
        });
    }
    if let Some(k) = remove {
        slices.remove(k);
    }
    if slices.len() < MAX_SLICES && ui.button("Add slice").clicked() {
        slices.push(Slice {
            origin: doc.model.model.bbox().center().to_array(),
            normal: view.to_array(),
        });
    }
}

/// The camera's unit view direction (eye to target), or +z where eye and target meet.
fn view_direction(doc: &Document) -> glam::DVec3 {
    let d = glam::DVec3::from_array(doc.camera.target) - glam::DVec3::from_array(doc.camera.eye);
    if d.length() > 0.0 && d.is_finite() {
        d.normalize()
    } else {
        glam::DVec3::Z
    }
}
