//! The transfer-function editor: RGBA control points over the field range, a histogram of the
//! field behind them, presets, load/save, and a colour-bar legend over a checkerboard.
//!
//! The histogram is where a user sees which values the field takes, so the isosurfaces are
//! marked on it (a line at each level) and added from it: a click on empty space picks a value,
//! and "Add isosurface here" puts one at it.
//!
//! The points are kept normalized (value 0 = the range's low end, 1 = its high end), as the
//! presets are, so that switching presets or models keeps the points meaningful; the scene
//! stores them with their range, which is exactly what [`TransferFunctionSpec::resolve`]
//! turns back into field units.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use isovox_core::Model;
use isovox_core::scene::{
    Isosurface, MAX_ISOSURFACES, TfDomain, TransferFunction, TransferFunctionSpec,
};
use serde::{Deserialize, Serialize};

/// Errors of transfer-function files.
#[derive(Debug, thiserror::Error)]
pub enum TfFileError {
    #[error("{path}: cannot read or write: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("{path}: {message}")]
    Format { path: String, message: String },
}

/// The file format of saved transfer functions (`.json` or `.toml`): normalized points and the
/// range they map onto.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TfFile {
    /// `[value, r, g, b, a]`, value in [0, 1] over `range`.
    pub points: Vec<[f64; 5]>,
    /// Field range; absent: the model's field range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
}

/// The editor's state.
#[derive(Clone, Debug, PartialEq)]
pub struct TfEditor {
    /// Sorted normalized points `[value, r, g, b, a]`.
    pub points: Vec<[f64; 5]>,
    /// The field range the points map onto.
    pub range: (f64, f64),
    /// The preset the points came from, while unedited.
    pub preset: Option<String>,
    /// The point being edited.
    pub selected: Option<usize>,
    /// Field histogram over `range` (counts per bin), see [`histogram`].
    pub histogram: Vec<u32>,
    /// The normalized value last clicked on the histogram away from the points (for an
    /// isosurface there), see [`TfEditor::picked_value`].
    pub picked: Option<f64>,
    /// Where the plot was painted last (the UI tests click on it).
    pub plot_rect: Option<Rect>,
}

/// Bins of the histogram.
pub const HISTOGRAM_BINS: usize = 64;

impl TfEditor {
    /// The editor for a scene's transfer function on `model` (its range: the spec's, else the
    /// field range, else [0, 1] for the parameter w).
    pub fn new(spec: &TransferFunctionSpec, model: &Model) -> Self {
        let field_range = model.shown_range();
        let (points, domain, range) = spec
            .parts()
            .map(|(p, d, r)| (p.to_vec(), d, r))
            .unwrap_or_else(|| {
                (
                    isovox_core::scene::preset("rainbow")
                        .map(<[_]>::to_vec)
                        .unwrap_or_default(),
                    TfDomain::Normalized,
                    None,
                )
            });
        let range = range.map_or(field_range, |r| (r[0], r[1]));
        // A constant field: widened upwards as the renderer does (the low end's colour shows).
        let mut range = isovox_core::scene::widen_range(range.0, range.1).unwrap_or((0.0, 1.0));
        let points = match domain {
            TfDomain::Normalized => points,
            TfDomain::Field => {
                // Field units: normalize over the points' own span.
                let lo = points.first().map_or(0.0, |p| p[0]);
                let hi = points.last().map_or(1.0, |p| p[0]);
                range = if hi > lo { (lo, hi) } else { range };
                points
                    .iter()
                    .map(|p| {
                        let mut q = *p;
                        q[0] = (p[0] - range.0) / (range.1 - range.0);
                        q
                    })
                    .collect()
            }
        };
        let preset = match spec {
            TransferFunctionSpec::Preset { name, .. } => Some(name.clone()),
            TransferFunctionSpec::Points { .. } => None,
        };
        Self {
            points,
            histogram: histogram(model, range, HISTOGRAM_BINS),
            range,
            preset,
            selected: None,
            picked: None,
            plot_rect: None,
        }
    }

    /// Replaces the points by preset `name` (unknown names change nothing).
    pub fn apply_preset(&mut self, name: &str) {
        if let Some(p) = isovox_core::scene::preset(name) {
            self.points = p.to_vec();
            self.preset = Some(name.to_string());
            self.selected = None;
        }
    }

    /// The scene's form: the preset while unedited, else the points with their range.
    pub fn spec(&self) -> TransferFunctionSpec {
        let range = Some([self.range.0, self.range.1]);
        match &self.preset {
            Some(name) => TransferFunctionSpec::Preset {
                name: name.clone(),
                range,
            },
            None => TransferFunctionSpec::Points {
                points: self.points.clone(),
                domain: TfDomain::Normalized,
                range,
            },
        }
    }

    /// The transfer function in field units.
    pub fn resolve(&self) -> Result<TransferFunction, String> {
        self.spec()
            .resolve(Some(self.range))
            .map_err(|e| e.to_string())
    }

    /// Marks the points as edited (no longer a preset).
    fn edited(&mut self) {
        self.preset = None;
    }

    /// Adds a point at normalized `value` with the colour the function has there.
    pub fn add_point(&mut self, value: f64) -> usize {
        let value = value.clamp(0.0, 1.0);
        let rgba = self.eval_normalized(value);
        let at = self.points.partition_point(|p| p[0] <= value);
        self.points.insert(
            at,
            [
                value,
                rgba[0] as f64,
                rgba[1] as f64,
                rgba[2] as f64,
                rgba[3] as f64,
            ],
        );
        self.edited();
        at
    }

    /// Removes point `i` (at least two points stay).
    pub fn remove_point(&mut self, i: usize) {
        if self.points.len() > 2 && i < self.points.len() {
            self.points.remove(i);
            self.selected = None;
            self.edited();
        }
    }

    /// The function's RGBA at field value `value` (clamped to the ends of the range).
    pub fn eval(&self, value: f64) -> [f32; 4] {
        self.eval_normalized(self.normalize(value))
    }

    /// Field value `value` on the normalized axis (0 = the range's low end, 1 = its high end).
    pub fn normalize(&self, value: f64) -> f64 {
        let (lo, hi) = self.range;
        if hi > lo {
            (value - lo) / (hi - lo)
        } else {
            0.0
        }
    }

    /// The value picked on the histogram, in field units.
    pub fn picked_value(&self) -> Option<f64> {
        let (lo, hi) = self.range;
        self.picked.map(|t| lo + t * (hi - lo))
    }

    /// Linear interpolation of the normalized points.
    pub fn eval_normalized(&self, v: f64) -> [f32; 4] {
        let p = &self.points;
        let Some(first) = p.first() else {
            return [0.0; 4];
        };
        let to = |q: &[f64; 5]| [q[1] as f32, q[2] as f32, q[3] as f32, q[4] as f32];
        if v <= first[0] {
            return to(first);
        }
        for w in p.windows(2) {
            if v <= w[1][0] {
                let span = w[1][0] - w[0][0];
                let t = if span > 0.0 {
                    ((v - w[0][0]) / span) as f32
                } else {
                    1.0
                };
                let (a, b) = (to(&w[0]), to(&w[1]));
                return std::array::from_fn(|k| a[k] + t * (b[k] - a[k]));
            }
        }
        p.last().map_or([0.0; 4], to)
    }

    /// Writes the points (JSON for `.json`, else TOML).
    pub fn save(&self, path: &std::path::Path) -> Result<(), TfFileError> {
        let file = TfFile {
            points: self.points.clone(),
            range: Some([self.range.0, self.range.1]),
        };
        let name = path.display().to_string();
        let text = if path.extension().is_some_and(|e| e == "json") {
            serde_json::to_string_pretty(&file).map_err(|e| TfFileError::Format {
                path: name.clone(),
                message: e.to_string(),
            })?
        } else {
            toml::to_string(&file).map_err(|e| TfFileError::Format {
                path: name.clone(),
                message: e.to_string(),
            })?
        };
        std::fs::write(path, text).map_err(|error| TfFileError::Io { path: name, error })
    }

    /// Reads points saved by [`TfEditor::save`]; the current points stay on error.
    pub fn load(&mut self, path: &std::path::Path) -> Result<(), TfFileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|error| TfFileError::Io {
            path: name.clone(),
            error,
        })?;
        let file: TfFile = if path.extension().is_some_and(|e| e == "json") {
            serde_json::from_str(&text).map_err(|e| TfFileError::Format {
                path: name.clone(),
                message: e.to_string(),
            })?
        } else {
            toml::from_str(&text).map_err(|e| TfFileError::Format {
                path: name.clone(),
                message: e.to_string(),
            })?
        };
        let spec = TransferFunctionSpec::Points {
            points: file.points.clone(),
            domain: TfDomain::Normalized,
            range: file.range,
        };
        spec.resolve(Some(self.range))
            .map_err(|e| TfFileError::Format {
                path: name,
                message: e.to_string(),
            })?;
        self.points = file.points;
        if let Some(r) = file.range {
            self.range = (r[0], r[1]);
        }
        self.preset = None;
        self.selected = None;
        Ok(())
    }

    /// The editor widget: histogram with the isosurfaces' levels, alpha curve and draggable
    /// points over the colour bar; an isosurface can be added at a value picked on it. Returns
    /// true if the function changed (the isosurfaces are the caller's render settings, whose
    /// change the request shows).
    pub fn ui(&mut self, ui: &mut egui::Ui, isosurfaces: &mut Vec<Isosurface>) -> bool {
        let mut changed = false;
        let width = ui.available_width().max(120.0);
        let (response, painter) =
            ui.allocate_painter(Vec2::new(width, 110.0), Sense::click_and_drag());
        let rect = response.rect;
        let plot = Rect::from_min_max(rect.min, Pos2::new(rect.max.x, rect.max.y - 18.0));
        let bar = Rect::from_min_max(Pos2::new(rect.min.x, rect.max.y - 14.0), rect.max);
        self.plot_rect = Some(plot);
        painter.rect_filled(plot, 0.0, ui.visuals().extreme_bg_color);
        // Histogram (log counts), grey.
        let max = self.histogram.iter().copied().max().unwrap_or(0).max(1) as f32;
        let n = self.histogram.len().max(1) as f32;
        for (i, &c) in self.histogram.iter().enumerate() {
            if c == 0 {
                continue;
            }
            let h = (1.0 + c as f32).ln() / (1.0 + max).ln();
            let x0 = plot.min.x + plot.width() * i as f32 / n;
            let x1 = plot.min.x + plot.width() * (i + 1) as f32 / n;
            painter.rect_filled(
                Rect::from_min_max(
                    Pos2::new(x0, plot.max.y - h * plot.height()),
                    Pos2::new(x1, plot.max.y),
                ),
                0.0,
                Color32::from_gray(90),
            );
        }
        colour_bar(&painter, bar, |t| self.eval_normalized(t as f64));
        // The isosurfaces' levels: a line each in its colour (the function's where it has
        // none) over a dark one, so that a pale colour shows on the grey bins.
        let x_of = |t: f64| plot.min.x + plot.width() * t as f32;
        for s in isosurfaces.iter() {
            let t = self.normalize(s.value);
            if !(0.0..=1.0).contains(&t) {
                continue;
            }
            let c = s.color.unwrap_or_else(|| {
                let c = self.eval(s.value);
                [c[0], c[1], c[2]]
            });
            let c = egui::Rgba::from_rgb(c[0], c[1], c[2]);
            let line = [
                Pos2::new(x_of(t), plot.min.y),
                Pos2::new(x_of(t), plot.max.y),
            ];
            painter.line_segment(line, Stroke::new(3.0, Color32::from_gray(20)));
            painter.line_segment(line, Stroke::new(1.5, Color32::from(c)));
        }
        if let Some(t) = self.picked {
            painter.add(egui::Shape::dashed_line(
                &[
                    Pos2::new(x_of(t), plot.min.y),
                    Pos2::new(x_of(t), plot.max.y),
                ],
                Stroke::new(1.0, ui.visuals().text_color()),
                4.0,
                3.0,
            ));
        }
        let to_screen = |p: &[f64; 5]| {
            Pos2::new(
                plot.min.x + plot.width() * p[0] as f32,
                plot.max.y - plot.height() * p[4] as f32,
            )
        };
        let curve: Vec<Pos2> = self.points.iter().map(to_screen).collect();
        painter.add(egui::Shape::line(
            curve.clone(),
            Stroke::new(1.5, ui.visuals().text_color()),
        ));
        // Points: drag to move (value between the neighbours, alpha), click to select,
        // right-click to remove, double-click on empty space to add.
        let pointer = response.interact_pointer_pos();
        if response.drag_started()
            && let Some(pos) = pointer
        {
            self.selected = curve
                .iter()
                .enumerate()
                .map(|(i, c)| (i, c.distance(pos)))
                .filter(|(_, d)| *d < 8.0)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
        }
        if response.dragged()
            && let (Some(i), Some(pos)) = (self.selected, pointer)
            && i < self.points.len()
        {
            let lo = if i == 0 { 0.0 } else { self.points[i - 1][0] };
            let hi = if i + 1 == self.points.len() {
                1.0
            } else {
                self.points[i + 1][0]
            };
            let v = ((pos.x - plot.min.x) / plot.width()) as f64;
            let a = ((plot.max.y - pos.y) / plot.height()) as f64;
            self.points[i][0] = v.clamp(lo, hi);
            self.points[i][4] = a.clamp(0.0, 1.0);
            self.edited();
            changed = true;
        }
        // A click selects the point under it; away from the points it picks that value (for
        // an isosurface) and ends the point's editing, whose row the picked value takes.
        if response.clicked()
            && let Some(pos) = pointer
        {
            match curve.iter().position(|c| c.distance(pos) < 8.0) {
                Some(i) => self.selected = Some(i),
                None => {
                    let t = ((pos.x - plot.min.x) / plot.width()) as f64;
                    self.picked = Some(t.clamp(0.0, 1.0));
                    self.selected = None;
                }
            }
        }
        if response.double_clicked()
            && let Some(pos) = pointer
            && curve.iter().all(|c| c.distance(pos) >= 8.0)
        {
            let i = self.add_point(((pos.x - plot.min.x) / plot.width()) as f64);
            self.selected = Some(i);
            changed = true;
        }
        if response.secondary_clicked()
            && let Some(pos) = pointer
            && let Some(i) = curve.iter().position(|c| c.distance(pos) < 8.0)
        {
            self.remove_point(i);
            changed = true;
        }
        for (i, c) in curve.iter().enumerate() {
            let p = &self.points[i];
            let fill = Color32::from_rgb(
                (p[1] * 255.0) as u8,
                (p[2] * 255.0) as u8,
                (p[3] * 255.0) as u8,
            );
            let stroke = if self.selected == Some(i) {
                Stroke::new(2.0, Color32::WHITE)
            } else {
                Stroke::new(1.0, Color32::BLACK)
            };
            painter.circle(*c, 5.0, fill, stroke);
        }
        ui.horizontal(|ui| {
            ui.label(format!("{:.4e}", self.range.0));
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.label(format!("{:.4e}", self.range.1));
            });
        });
        changed |= self.selected_point_ui(ui, isosurfaces);
        changed
    }

    /// Numeric editing of the selected point; without one, the picked value and adding an
    /// isosurface there.
    fn selected_point_ui(&mut self, ui: &mut egui::Ui, isosurfaces: &mut Vec<Isosurface>) -> bool {
        let mut changed = false;
        let Some(i) = self.selected.filter(|i| *i < self.points.len()) else {
            match self.picked_value() {
                Some(v) => {
                    ui.horizontal(|ui| {
                        ui.label(format!("picked {v:.4e}"));
                        let room = isosurfaces.len() < MAX_ISOSURFACES;
                        if ui
                            .add_enabled(room, egui::Button::new("Add isosurface here"))
                            .clicked()
                        {
                            isosurfaces.push(Isosurface::at(v));
                        }
                        if ui.button("Clear").clicked() {
                            self.picked = None;
                        }
                    });
                }
                None => {
                    ui.weak(
                        "Click a point to edit it, elsewhere to pick a value; double-click to \
                         add, right-click to remove.",
                    );
                }
            }
            return false;
        };
        let n = self.points.len();
        let lo = if i == 0 { 0.0 } else { self.points[i - 1][0] };
        let hi = if i + 1 == n {
            1.0
        } else {
            self.points[i + 1][0]
        };
        let mut p = self.points[i];
        ui.horizontal(|ui| {
            ui.label(format!("point {i}: value"));
            changed |= ui
                .add(
                    egui::DragValue::new(&mut p[0])
                        .range(lo..=hi)
                        .speed(0.002)
                        .max_decimals(4),
                )
                .changed();
            let mut colour =
                egui::Rgba::from_rgba_unmultiplied(p[1] as f32, p[2] as f32, p[3] as f32, 1.0);
            if egui::color_picker::color_edit_button_rgba(
                ui,
                &mut colour,
                egui::color_picker::Alpha::Opaque,
            )
            .changed()
            {
                let c = colour.to_rgba_unmultiplied();
                p[1] = c[0].clamp(0.0, 1.0) as f64;
                p[2] = c[1].clamp(0.0, 1.0) as f64;
                p[3] = c[2].clamp(0.0, 1.0) as f64;
                changed = true;
            }
            ui.label("alpha");
            changed |= ui
                .add(
                    egui::DragValue::new(&mut p[4])
                        .range(0.0..=1.0)
                        .speed(0.005),
                )
                .changed();
            if ui.add_enabled(n > 2, egui::Button::new("Remove")).clicked() {
                self.remove_point(i);
                changed = true;
            }
        });
        if changed && i < self.points.len() && self.selected == Some(i) {
            self.points[i] = p;
            self.edited();
        }
        changed
    }
}

/// The shown field's range on `model` ([`Model::shown_range`]), widened as the renderer widens
/// a constant field's: the transfer function's range for it.
pub fn fitted_range(model: &Model) -> (f64, f64) {
    let (lo, hi) = model.shown_range();
    isovox_core::scene::widen_range(lo, hi).unwrap_or((0.0, 1.0))
}

/// A histogram of the field over `range`: rho evaluated at 20^3 parameter points (cell
/// centres of a regular grid of each block's domain) per block. A model without field shows
/// the parameter w, normalized to [0, 1] per block.
pub fn histogram(model: &Model, range: (f64, f64), bins: usize) -> Vec<u32> {
    const N: usize = 20;
    let mut counts = vec![0u32; bins.max(1)];
    let span = range.1 - range.0;
    if span.is_nan() || span <= 0.0 {
        return counts;
    }
    for block in &model.blocks {
        let dom = block.geometry.domain();
        let at = |axis: usize, i: usize| {
            let (a, b) = dom[axis];
            a + (b - a) * (i as f64 + 0.5) / N as f64
        };
        for k in 0..N {
            for j in 0..N {
                for i in 0..N {
                    let uvw = [at(0, i), at(1, j), at(2, k)];
                    let value = match &block.field {
                        Some(f) => f.eval_scalar(uvw),
                        None => (k as f64 + 0.5) / N as f64,
                    };
                    let t = (value - range.0) / span;
                    if (0.0..=1.0).contains(&t) {
                        let b = ((t * bins as f64) as usize).min(bins - 1);
                        counts[b] += 1;
                    }
                }
            }
        }
    }
    counts
}

/// A horizontal colour bar of `rgba(t)`, t in [0, 1] left to right, over a checkerboard so the
/// transparency shows (a colour with alpha a is blended over the checks with weight a).
pub fn colour_bar(painter: &egui::Painter, rect: Rect, rgba: impl Fn(f32) -> [f32; 4]) {
    let check = 6.0;
    let rows = (rect.height() / check).ceil() as usize;
    let n = (rect.width() as usize).max(1);
    for x in 0..n {
        let t = (x as f32 + 0.5) / n as f32;
        let c = rgba(t);
        for row in 0..rows.max(1) {
            let y0 = rect.min.y + row as f32 * check;
            let y1 = (y0 + check).min(rect.max.y);
            let checker = ((x as f32 / check) as usize + row).is_multiple_of(2);
            let bg = if checker { 0.8 } else { 0.45 };
            let mix = |ch: f32| {
                let v = ch * c[3] + bg * (1.0 - c[3]);
                (v.clamp(0.0, 1.0) * 255.0) as u8
            };
            painter.rect_filled(
                Rect::from_min_max(
                    Pos2::new(rect.min.x + x as f32, y0),
                    Pos2::new(rect.min.x + x as f32 + 1.0, y1),
                ),
                0.0,
                Color32::from_rgb(mix(c[0]), mix(c[1]), mix(c[2])),
            );
        }
    }
    painter.rect_stroke(
        rect,
        0.0,
        Stroke::new(1.0, Color32::from_gray(60)),
        egui::StrokeKind::Inside,
    );
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn editor() -> TfEditor {
        let scene = isovox_core::scene::Scene::default_scene();
        let model = scene.load_model().unwrap().model;
        TfEditor::new(&scene.transfer_function, &model)
    }

    #[test]
    fn the_preset_resolves_as_the_scene_does() {
        let scene = isovox_core::scene::Scene::default_scene();
        let model = scene.load_model().unwrap().model;
        let e = TfEditor::new(&scene.transfer_function, &model);
        let from_scene = scene.transfer_function(Some(model.shown_range())).unwrap();
        assert_eq!(e.resolve().unwrap(), from_scene);
        assert_eq!(e.histogram.iter().map(|&c| c as usize).sum::<usize>(), 8000);
    }

    #[test]
    fn add_and_remove_points() {
        let mut e = editor();
        let n = e.points.len();
        let i = e.add_point(0.1);
        assert_eq!(e.points.len(), n + 1);
        assert!(e.preset.is_none());
        assert!(e.resolve().is_ok());
        e.remove_point(i);
        assert_eq!(e.points.len(), n);
    }

    #[test]
    fn field_values_map_onto_the_normalized_axis() {
        let mut e = editor();
        let (lo, hi) = e.range;
        assert_eq!(e.normalize(lo), 0.0);
        assert_eq!(e.normalize(hi), 1.0);
        assert_eq!(e.eval(lo), e.eval_normalized(0.0));
        assert_eq!(e.eval(0.5 * (lo + hi)), e.eval_normalized(0.5));
        assert_eq!(e.picked_value(), None);
        e.picked = Some(0.25);
        let v = e.picked_value().unwrap();
        assert!((v - (lo + 0.25 * (hi - lo))).abs() <= 1e-12 * hi.abs().max(1.0));
        assert!((e.normalize(v) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn save_and_load_json_and_toml() {
        let dir = std::env::temp_dir().join(format!("isovox-tf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for ext in ["json", "toml"] {
            let mut e = editor();
            e.add_point(0.6);
            let path = dir.join(format!("tf.{ext}"));
            e.save(&path).unwrap();
            let mut f = editor();
            f.load(&path).unwrap();
            assert_eq!(f.points, e.points, "{ext}");
        }
        let bad = dir.join("bad.json");
        std::fs::write(&bad, "{\"points\": [[0.0, 1, 1, 1, 1]]}").unwrap();
        let mut e = editor();
        let before = e.points.clone();
        let err = e.load(&bad).unwrap_err().to_string();
        assert!(err.contains("bad.json"), "{err}");
        assert_eq!(e.points, before);
    }
}
