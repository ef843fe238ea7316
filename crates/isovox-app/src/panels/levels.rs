//! The Model panel's time controls, shown where the open result has more than one time level:
//! the level slider (by index, showing the level number), play/pause with its interval, and
//! the "fix colour range across levels" checkbox and "fit to all levels"
//! ([`crate::time_series`]).

use super::labelled;
use crate::app::IsovoxApp;

impl IsovoxApp {
    pub(crate) fn levels_ui(&mut self, ui: &mut egui::Ui) {
        if !self.series.is_series() {
            return;
        }
        let now = ui.input(|i| i.time);
        let s = &mut self.series;
        let last = s.levels.len() - 1;
        let mut index = s.wanted.min(last);
        // By index, so that levels stored every few steps are evenly spaced; the level number
        // is in the line below.
        let slider = egui::Slider::new(&mut index, 0..=last)
            .show_value(false)
            .clamping(egui::SliderClamping::Always);
        if labelled(ui, "time level", slider).changed() {
            s.wanted = index;
        }
        let status = if s.is_loading() {
            format!("loading level {} ...", s.level(s.wanted))
        } else {
            format!(
                "level {} ({} of {})",
                s.level(s.shown),
                s.shown + 1,
                last + 1
            )
        };
        ui.weak(status);
        ui.horizontal(|ui| {
            let play = if s.playing { "Pause" } else { "Play" };
            if ui.button(play).clicked() {
                s.toggle_play(now);
            }
            labelled(
                ui,
                "ms per level",
                egui::DragValue::new(&mut s.interval_ms)
                    .range(50..=10_000)
                    .speed(10.0),
            );
        });
        let fix = ui
            .checkbox(&mut s.fix_range, "fix colour range across levels")
            .on_hover_text(
                "Keep the transfer function's range when another level loads (the range of \
                 the level first shown, or the one set), so a colour means the same value at \
                 every level; off, each level refits it to its own field range",
            );
        let refit = fix.changed() && !s.fix_range;
        let fitting = s.is_fitting_range();
        let label = if fitting {
            "reading every level ..."
        } else {
            "fit to all levels"
        };
        let fit = ui
            .add_enabled(!fitting, egui::Button::new(label))
            .on_hover_text(
                "Read every level and fix the colour range to the union of their field ranges",
            );
        if fit.clicked() {
            let ctx = ui.ctx().clone();
            s.start_range_fit(&self.doc.scene, move || ctx.request_repaint());
        }
        if refit {
            self.refit_range();
        }
    }
}
