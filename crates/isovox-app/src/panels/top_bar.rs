//! The top bar: the view modes and, in the dE mode, the reference (compute, progress, the dE
//! statistics).

use crate::app::IsovoxApp;
use crate::state::ViewMode;

impl IsovoxApp {
    pub(crate) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("isovox");
            ui.separator();
            for mode in ViewMode::ALL {
                ui.selectable_value(&mut self.view.mode, mode, mode.label());
            }
            if self.view.mode == ViewMode::DeltaE {
                ui.separator();
                self.reference_ui(ui);
            }
        });
    }

    fn reference_ui(&mut self, ui: &mut egui::Ui) {
        let busy = self.delta_e.job.is_some();
        if ui
            .add_enabled(
                !busy && self.view.shown.is_some(),
                egui::Button::new("Compute reference"),
            )
            .clicked()
        {
            self.start_reference();
        }
        if let Some(job) = &self.delta_e.job {
            ui.add(
                egui::ProgressBar::new(job.fraction())
                    .desired_width(100.0)
                    .text(format!("reference {:.0}%", 100.0 * job.fraction())),
            );
        } else if let Some(d) = self.delta_e.stats.filter(|_| self.reference_matches()) {
            ui.label(format!(
                "dE max {:.3}, mean {:.4}, var {:.4}",
                d.max, d.mean, d.variance
            ));
        } else if self.delta_e.reference.is_some() {
            ui.weak("reference is for another view: compute again");
        }
    }
}
