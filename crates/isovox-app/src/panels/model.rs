//! The model section: what is open (with an IFEM result's time levels, [`super::levels`], and
//! its displacement, [`super::displacement`]), a path to open (typed, dropped or picked), the IFEM field choice, recent files and the default
//! scene.

use super::labelled;
use crate::app::IsovoxApp;
use crate::loading;
use std::path::PathBuf;

impl IsovoxApp {
    pub(crate) fn model_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Model");
        ui.label(format!("open: {}", self.doc.source));
        let m = &self.doc.model.model;
        ui.weak(format!(
            "{} block(s), {} control points, field {}",
            m.blocks.len(),
            m.num_control_points(),
            m.shown_name().as_deref().unwrap_or(if m.has_field() {
                "field"
            } else {
                "none (parameter w)"
            })
        ));
        if self.is_reloading() {
            ui.weak("reading the model again ...");
        }
        self.levels_ui(ui);
        self.displacement_ui(ui);
        ui.horizontal(|ui| {
            let edit = labelled(
                ui,
                "path",
                egui::TextEdit::singleline(&mut self.files.path_field)
                    .hint_text(".g2 .xml .hdf5 .toml")
                    .desired_width(130.0),
            );
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Open").clicked() || enter {
                let p = PathBuf::from(self.files.path_field.trim());
                self.open_path(p, None);
            }
            if ui.button("...").on_hover_text("file dialog").clicked()
                && let Some(p) = rfd::FileDialog::new()
                    .add_filter("isovox", &["g2", "xml", "hdf5", "h5", "toml"])
                    .pick_file()
            {
                self.files.path_field = p.display().to_string();
                self.open_path(p, None);
            }
        });
        if let Some((path, fields)) = self.files.field_choice.clone() {
            ui.label(format!("{}: choose a field", path.display()));
            ui.horizontal_wrapped(|ui| {
                for f in fields {
                    if ui.button(&f).clicked() {
                        self.open_path(path.clone(), Some(f));
                    }
                }
            });
        }
        if !self.files.recent.is_empty() {
            ui.collapsing("Recent files", |ui| {
                for p in self.files.recent.clone() {
                    if ui.link(p.display().to_string()).clicked() {
                        self.open_path(p, None);
                    }
                }
            });
        }
        if ui.button("Default scene").clicked()
            && let Ok(o) = loading::default_scene()
        {
            self.messages.error = None;
            self.set_opened(o, "default scene".into());
        }
    }
}
