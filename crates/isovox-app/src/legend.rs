//! The colour legend over the view: the same [`Legend`] that `isovox render --legend` burns
//! into its PNG (the field's name, nice ticks, the transfer function's colours over its range,
//! the opacity in a thin strip on the bar's left), painted with egui at the view's right edge
//! in egui's own font. It describes the frame shown (its transfer function and model), so it
//! changes with the frame when the transfer function or the field does.

use crate::worker::RenderRequest;
use egui::emath::GuiRounding;
use egui::{Color32, FontId, Painter, Pos2, Rect, Stroke, StrokeKind, Vec2, pos2, vec2};
use isovox_eval::legend::{Legend, field_title, ink_for, srgb8};

/// Where the legend was painted (the UI tests look there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaintedLegend {
    pub panel: Rect,
    /// The colour bar: its top row has the colour at the range's high end.
    pub bar: Rect,
}

/// Sizes in points.
const FONT: f32 = 12.0;
const PAD: f32 = 6.0;
const EDGE: f32 = 8.0;
const STRIP: f32 = 8.0;
const GAP: f32 = 3.0;
const BAR: f32 = 14.0;
const TICK: f32 = 4.0;
const LABEL_GAP: f32 = 3.0;
/// The bar's share of the view's height, and its shortest and longest length.
const BAR_SHARE: f32 = 0.5;
const BAR_MIN: f32 = 60.0;
const BAR_MAX: f32 = 360.0;
/// How much of the background colour the panel lays over the frame.
const PANEL_ALPHA: u8 = 217;

/// The legend of the frame `request` rendered.
pub fn legend_of(request: &RenderRequest) -> Legend {
    let model = &request.model.model;
    let title = field_title(model.shown_name().as_deref(), model.shows_field());
    let tf = &request.tf;
    Legend::new(title, tf.domain(), |v| tf.eval(v))
}

/// Paints `legend` at the right edge of `view` on a panel of `background` (linear RGB); `None`
/// where the view is too small for it.
pub fn paint(
    painter: &Painter,
    view: Rect,
    legend: &Legend,
    background: [f32; 3],
) -> Option<PaintedLegend> {
    let ink = rgb(ink_for(background));
    let font = FontId::proportional(FONT);
    let galley = |text: &str| painter.layout_no_wrap(text.to_string(), font.clone(), ink);
    let title = galley(&legend.title);
    let labels: Vec<_> = legend.ticks.iter().map(|t| galley(&t.label)).collect();
    let label_w = labels.iter().map(|g| g.size().x).fold(0.0, f32::max);
    let half_label = 0.5 * FONT;
    let group_w = STRIP + GAP + BAR + TICK + LABEL_GAP + label_w;
    let size = vec2(
        group_w.max(title.size().x) + 2.0 * PAD,
        2.0 * PAD + title.size().y + 2.0 * half_label,
    );
    let bar_h = (view.height() * BAR_SHARE).clamp(BAR_MIN, BAR_MAX).round();
    let size = size + vec2(0.0, bar_h);
    if size.x + EDGE > 0.5 * view.width() || size.y + 2.0 * EDGE > view.height() {
        return None;
    }
    let ppp = painter.pixels_per_point();
    let panel = Rect::from_min_size(
        pos2(view.right() - EDGE - size.x, view.center().y - 0.5 * size.y),
        size,
    )
    .round_to_pixels(ppp);
    let [r, g, b] = srgb8(background);
    painter.rect_filled(
        panel,
        4.0,
        Color32::from_rgba_unmultiplied(r, g, b, PANEL_ALPHA),
    );
    let top = panel.min + vec2(PAD, PAD);
    painter.galley(top, title.clone(), ink);
    let bar_top = (top.y + title.size().y + half_label).round_to_pixels(ppp);
    let strip = Rect::from_min_size(pos2(top.x, bar_top), vec2(STRIP, bar_h));
    let bar = Rect::from_min_size(pos2(strip.right() + GAP, bar_top), vec2(BAR, bar_h));
    let rows = (bar_h * ppp).ceil().max(1.0) as usize;
    paint_rows(painter, bar, strip, rows, legend, ink);
    for r in [bar, strip] {
        painter.rect_stroke(r, 0.0, Stroke::new(1.0, ink), StrokeKind::Outside);
    }
    for (tick, label) in legend.ticks.iter().zip(labels) {
        let y = bar.bottom() - legend.fraction(tick.value) as f32 * bar.height();
        let x = bar.right();
        painter.line_segment([pos2(x, y), pos2(x + TICK, y)], Stroke::new(1.0, ink));
        let at = Pos2::new(x + TICK + LABEL_GAP, y - 0.5 * label.size().y);
        painter.galley(at, label, ink);
    }
    Some(PaintedLegend { panel, bar })
}

/// The bar's and the opacity strip's rows, the top one at the range's high end: one mesh of
/// flat rectangles, so that each row is exactly its colour (filled shapes are feathered).
fn paint_rows(
    painter: &Painter,
    bar: Rect,
    strip: Rect,
    rows: usize,
    legend: &Legend,
    ink: Color32,
) {
    let row_h = bar.height() / rows as f32;
    let shade = ink.gamma_multiply(0.7);
    let mut mesh = egui::Mesh::default();
    for i in 0..rows {
        let t = 1.0 - i as f64 / (rows - 1).max(1) as f64;
        let c = legend.colour_at(t);
        let y = bar.top() + i as f32 * row_h;
        let line =
            |left: f32, width: f32| Rect::from_min_size(pos2(left, y), Vec2::new(width, row_h));
        mesh.add_colored_rect(
            line(bar.left(), bar.width()),
            rgb(srgb8([c[0], c[1], c[2]])),
        );
        let alpha = if c[3].is_nan() {
            0.0
        } else {
            c[3].clamp(0.0, 1.0)
        };
        if alpha > 0.0 {
            mesh.add_colored_rect(line(strip.left(), alpha * strip.width()), shade);
        }
    }
    painter.add(egui::Shape::mesh(mesh));
}

fn rgb([r, g, b]: [u8; 3]) -> Color32 {
    Color32::from_rgb(r, g, b)
}
