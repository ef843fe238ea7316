//! The sweep's plots as PNG (plotters' bitmap back end, text in egui's embedded Ubuntu font so no
//! system font is needed): max and mean dE against sampling distance per method (thesis figure
//! 5.8) and dE against frame time (the accuracy/time frontier), with the gates drawn; a line
//! under the title names the surfaces the frames drew, if any.

use crate::delta::{MAX_GATE, MEAN_GATE};
use crate::error::EvalError;
use crate::sweep::CaseSweep;
use plotters::prelude::*;
use std::path::Path;

/// Method colours (Tableau 10), by position in the sweep.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The smallest dE a log axis shows (a dE of 0 is drawn there).
const DE_FLOOR: f64 = 1e-3;

/// Registers egui's embedded Ubuntu font as plotters' `sans-serif` (once), so that plots and
/// the legend need no system font.
pub(crate) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Registration only fails on a malformed font; the embedded one is not.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> EvalError {
    EvalError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Which quantity goes on the x axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum XAxis {
    Step,
    FrameMs,
}

/// Max dE (left panel) and mean dE (right panel) against sampling distance, one line per method.
pub fn plot_de_vs_step(case: &CaseSweep, path: impl AsRef<Path>) -> Result<(), EvalError> {
    plot_two_panels(case, path.as_ref(), XAxis::Step)
}

/// Max dE and mean dE against frame time, one line per method (points in step order).
pub fn plot_de_vs_time(case: &CaseSweep, path: impl AsRef<Path>) -> Result<(), EvalError> {
    plot_two_panels(case, path.as_ref(), XAxis::FrameMs)
}

fn plot_two_panels(case: &CaseSweep, path: &Path, x_axis: XAxis) -> Result<(), EvalError> {
    register_font();
    if case.rows.is_empty() {
        return Err(plot_error(path, "no rows to plot"));
    }
    let x_of = |r: &crate::sweep::SweepRow| match x_axis {
        XAxis::Step => r.step,
        XAxis::FrameMs => 1e3 * r.frame_seconds(),
    };
    let (mut x_lo, mut x_hi) = (f64::INFINITY, 0.0f64);
    let mut y_hi = MAX_GATE * 2.0;
    for r in &case.rows {
        let x = x_of(r).max(1e-9);
        x_lo = x_lo.min(x);
        x_hi = x_hi.max(x);
        y_hi = y_hi.max(r.de_max * 1.5);
    }
    if x_hi <= x_lo {
        x_hi = x_lo * 2.0;
    }
    let (x_lo, x_hi) = (x_lo / 1.3, x_hi * 1.3);
    let root = BitMapBackend::new(path, (1200, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let title = match x_axis {
        XAxis::Step => format!("{}: dE against sampling distance", case.case),
        XAxis::FrameMs => format!("{}: dE against frame time ({})", case.case, case.adapter),
    };
    let mut root = root
        .titled(&title, ("sans-serif", 22))
        .map_err(|e| plot_error(path, e))?;
    if let Some(d) = &case.surfaces {
        root = root
            .titled(&format!("with {d}"), ("sans-serif", 15))
            .map_err(|e| plot_error(path, e))?;
    }
    let panels = root.split_evenly((1, 2));
    let methods = case.methods();
    for (panel, (label, gate, is_max)) in panels
        .iter()
        .zip([("max dE", MAX_GATE, true), ("mean dE", MEAN_GATE, false)])
    {
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d((x_lo..x_hi).log_scale(), (DE_FLOOR..y_hi).log_scale())
            .map_err(|e| plot_error(path, e))?;
        chart
            .configure_mesh()
            .x_desc(match x_axis {
                XAxis::Step => "sampling distance (model units)",
                XAxis::FrameMs => "frame time (ms)",
            })
            .y_desc(label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_error(path, e))?;
        // The gate, dashed.
        chart
            .draw_series(DashedLineSeries::new(
                [(x_lo, gate), (x_hi, gate)],
                8,
                5,
                ShapeStyle::from(&BLACK).stroke_width(1),
            ))
            .map_err(|e| plot_error(path, e))?
            .label(format!("gate {label} < {gate}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
        for (i, m) in methods.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = case
                .rows_of(m)
                .map(|r| {
                    let y = if is_max { r.de_max } else { r.de_mean };
                    (x_of(r).max(1e-9), y.max(DE_FLOOR))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(|e| plot_error(path, e))?
                .label(*m)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| plot_error(path, e))?;
        }
        if is_max {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerLeft)
                .label_font(("sans-serif", 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| plot_error(path, e))?;
        }
    }
    root.present().map_err(|e| plot_error(path, e))?;
    Ok(())
}
