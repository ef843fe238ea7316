//! The save section: the last frame as PNG or EXR, the scene as TOML (what `isovox render`
//! reproduces).

use super::labelled;
use crate::app::IsovoxApp;
use std::path::PathBuf;

impl IsovoxApp {
    pub(crate) fn save_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Save");
        ui.horizontal(|ui| {
            labelled(
                ui,
                "name",
                egui::TextEdit::singleline(&mut self.files.output_stem).desired_width(120.0),
            );
        });
        ui.horizontal(|ui| {
            let stem = self.files.output_stem.trim().to_string();
            for ext in ["png", "exr"] {
                if ui.button(format!("Image .{ext}")).clicked() {
                    let p = PathBuf::from(format!("{stem}.{ext}"));
                    let done = self
                        .save_frame(&p)
                        .map(|()| format!("wrote {}", p.display()));
                    self.report(done);
                }
            }
            if ui.button("Scene .toml").clicked() {
                let p = PathBuf::from(format!("{stem}.toml"));
                let done = self
                    .save_scene(&p)
                    .map(|()| format!("wrote {} (isovox render {})", p.display(), p.display()));
                self.report(done);
            }
        });
        if let Some(n) = &self.messages.notice {
            ui.weak(n);
        }
    }

    /// Shows what a save did as the notice (an error also as the error).
    fn report(&mut self, done: Result<String, crate::error::SaveError>) {
        self.messages.notice = Some(match done {
            Ok(n) => n,
            Err(e) => {
                let e = e.to_string();
                self.messages.error = Some(e.clone());
                e
            }
        });
    }
}
