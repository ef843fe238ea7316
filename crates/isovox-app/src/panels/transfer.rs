//! The transfer-function row: what the colours show (`colour_by`: the field or a derived one),
//! preset, file (load, save) and the editor itself
//! ([`crate::transfer::TfEditor::ui`]), which marks the isosurfaces on its histogram and adds
//! them from it.

use crate::state::{Files, Messages};
use crate::transfer::TfEditor;
use isovox_core::scene::Isosurface;
use std::path::PathBuf;

pub fn ui(
    ui: &mut egui::Ui,
    tf: &mut TfEditor,
    isosurfaces: &mut Vec<Isosurface>,
    files: &mut Files,
    messages: &mut Messages,
    colour_by: &mut dyn FnMut(&mut egui::Ui),
) {
    ui.horizontal(|ui| {
        ui.strong("Transfer function");
        colour_by(ui);
        egui::ComboBox::from_id_salt("tf-preset")
            .selected_text(tf.preset.as_deref().unwrap_or("(edited)"))
            .show_ui(ui, |ui| {
                for name in isovox_core::scene::preset_names() {
                    if ui
                        .selectable_label(tf.preset.as_deref() == Some(*name), *name)
                        .clicked()
                    {
                        tf.apply_preset(name);
                    }
                }
            });
        ui.add(egui::TextEdit::singleline(&mut files.tf_path).desired_width(110.0));
        if ui.button("Load").clicked() {
            let p = PathBuf::from(files.tf_path.trim());
            if let Err(e) = tf.load(&p) {
                messages.error = Some(e.to_string());
            }
        }
        if ui.button("Save").clicked() {
            let p = PathBuf::from(files.tf_path.trim());
            match tf.save(&p) {
                Ok(()) => messages.notice = Some(format!("wrote {}", p.display())),
                Err(e) => messages.error = Some(e.to_string()),
            }
        }
    });
    tf.ui(ui, isosurfaces);
}
