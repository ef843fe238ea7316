//! The status: adapter, progress, the shown frame's statistics, its time and the frame-time
//! plot.

use crate::app::FRAME_HISTORY;
use crate::state::{RenderState, ViewState};
use crate::worker::Stage;
use egui::{Color32, Rect, Sense};

pub fn ui(ui: &mut egui::Ui, render: &RenderState, view: &mut ViewState) {
    ui.weak(format!(
        "adapter: {}",
        render.adapter.as_deref().unwrap_or("(starting)")
    ));
    match render.progress {
        Some((stage, f)) => {
            let what = match stage {
                Stage::Uploading => "uploading",
                Stage::Voxelizing => "voxelizing",
                Stage::RayCasting => "ray-casting",
            };
            ui.add(
                egui::ProgressBar::new(f)
                    .desired_width(180.0)
                    .text(format!("{what} {:.0}%", 100.0 * f)),
            );
        }
        None if !render.is_idle() => {
            ui.add(
                egui::ProgressBar::new(0.0)
                    .desired_width(180.0)
                    .text("queued"),
            );
        }
        None => {
            ui.weak("idle");
        }
    }
    if let Some(s) = &view.shown {
        let f = &s.frame;
        let spline: u64 = f.stats.iter().map(|s| s[1] as u64).sum();
        let grid: u64 = f.stats.iter().map(|s| s[2] as u64).sum();
        ui.weak(format!(
            "{}x{} {}, samples/ray mean {:.1} max {}, grid {:.1}%",
            f.width,
            f.height,
            s.request.settings.method.name(),
            f.mean_samples(),
            f.max_samples(),
            100.0 * grid as f64 / (spline + grid).max(1) as f64
        ));
        if let Some([transparent, occupied]) = f.empty_bricks {
            ui.weak(format!(
                "empty-space skipping: {transparent} of {occupied} bricks transparent"
            ));
        }
        if let Some((n, _)) = f.pre_integrated {
            ui.weak(format!("pre-integrated: {n}x{n} table"));
        }
    }
    // Frame time: text and plot (varies run to run; tests mask this rect).
    let top = ui.cursor().min;
    if let Some((last, interactive)) = render.frame_times.back() {
        let clock = match view.shown.as_ref().map(|s| s.frame.gpu_seconds) {
            Some(Some(_)) => "GPU",
            _ => "wall",
        };
        let label = ui.label(format!(
            "frame {:.3} s ({clock}){}",
            last,
            if *interactive { " (interactive)" } else { "" }
        ));
        // Where the shown frame's GPU time went.
        if let Some(p) = view.shown.as_ref().and_then(|s| s.frame.gpu_passes) {
            label.on_hover_text(p.to_string());
        }
    }
    frame_time_plot(ui, render);
    let bottom = ui.min_rect().max;
    view.timing_rect = Some(Rect::from_min_max(top, egui::pos2(bottom.x, bottom.y)));
}

/// The frame-time history as a small line plot (egui's painter; blue full frames, grey
/// interactive ones), scaled to its maximum.
fn frame_time_plot(ui: &mut egui::Ui, render: &RenderState) {
    let width = ui.available_width().clamp(80.0, 260.0);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 36.0), Sense::hover());
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    let max = render
        .frame_times
        .iter()
        .map(|t| t.0)
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let n = FRAME_HISTORY as f32;
    let pts: Vec<(egui::Pos2, bool)> = render
        .frame_times
        .iter()
        .enumerate()
        .map(|(i, (t, inter))| {
            (
                egui::pos2(
                    rect.min.x + rect.width() * i as f32 / (n - 1.0),
                    rect.max.y - rect.height() * (*t / max) as f32,
                ),
                *inter,
            )
        })
        .collect();
    for w in pts.windows(2) {
        let colour = if w[1].1 {
            Color32::GRAY
        } else {
            Color32::from_rgb(80, 140, 255)
        };
        p.line_segment([w[0].0, w[1].0], egui::Stroke::new(1.5, colour));
    }
    if let [(only, _)] = pts.as_slice() {
        p.circle_filled(*only, 2.0, Color32::from_rgb(80, 140, 255));
    }
    p.text(
        rect.right_top() + egui::vec2(-2.0, 1.0),
        egui::Align2::RIGHT_TOP,
        format!("{max:.2} s"),
        egui::FontId::proportional(10.0),
        ui.visuals().weak_text_color(),
    );
}
