//! The effects: shading (on/off and its coefficients) and the clipping planes.

use crate::state::Document;
use isovox_core::scene::{ClipPlane, MAX_CLIP_PLANES, RenderSettings};

/// Shading on/off and its four coefficients.
pub fn shading_ui(ui: &mut egui::Ui, settings: &mut RenderSettings) {
    let mut on = settings.shading.is_some();
    if ui
        .checkbox(&mut on, "shading (headlight, field gradient)")
        .changed()
    {
        settings.shading = on.then(Default::default);
    }
    if let Some(sh) = &mut settings.shading {
        ui.horizontal(|ui| {
            for (name, v, max) in [
                ("ambient", &mut sh.ambient, 10.0),
                ("diffuse", &mut sh.diffuse, 10.0),
                ("specular", &mut sh.specular, 10.0),
                ("shininess", &mut sh.shininess, 1000.0),
            ] {
                ui.label(name);
                ui.add(egui::DragValue::new(v).range(0.0..=max).speed(0.01));
            }
        });
        sh.shininess = sh.shininess.max(0.01);
    }
}

/// Clipping planes: origin and normal each, removing the side the normal points to; "Add"
/// puts one through the model's centre facing the camera (the front half cut away).
pub fn clip_planes_ui(ui: &mut egui::Ui, doc: &mut Document) {
    let size = doc.model.model.size().max(1e-12);
    let planes = &mut doc.settings.clip_planes;
    ui.label(format!(
        "clipping planes ({} of {})",
        planes.len(),
        MAX_CLIP_PLANES
    ));
    let mut remove = None;
    for (k, p) in planes.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            ui.label("origin");
            for v in p.origin.iter_mut() {
                ui.add(egui::DragValue::new(v).speed(2e-3 * size).max_decimals(4));
            }
        });
        ui.horizontal(|ui| {
            ui.label("normal");
            let before = p.normal;
            for v in p.normal.iter_mut() {
                ui.add(egui::DragValue::new(v).speed(0.01).max_decimals(3));
            }
            // A zero normal is no plane: keep the last valid one.
            if p.normal.iter().all(|v| *v == 0.0 || !v.is_finite()) {
                p.normal = before;
            }
            if ui.button("Remove").clicked() {
                remove = Some(k);
            }
        });
    }
    if let Some(k) = remove {
        planes.remove(k);
    }
    if planes.len() < MAX_CLIP_PLANES && ui.button("Add clipping plane").clicked() {
        let c = doc.model.model.bbox().center();
        let n = glam::DVec3::from_array(doc.camera.eye) - c;
        let n = if n.length() > 0.0 {
            n.normalize()
        } else {
            glam::DVec3::Z
        };
        planes.push(ClipPlane {
            origin: c.to_array(),
            normal: n.to_array(),
        });
    }
}
