//! A [`Legend`] burnt into an 8-bit sRGB image: a vertical bar at the image's right edge, the
//! range's high end at the top, with the title above, ticks and their labels on the bar's right
//! and a thin opacity strip on its left (filled from the left in proportion to the transfer
//! function's alpha). Everything sits on a panel of the background colour that lets 15% of
//! the image through; no pixel outside [`LegendLayout::panel`] changes.
//!
//! Sizes follow the image's height (text is 1/16 of it, at least 10 pixels), and shrink where
//! the legend would take more than half the image's width. The text is plotters' rasteriser of
//! the embedded font that the sweep's plots use ([`crate::plot`]), so no system font is needed.

use super::{Legend, ink_for, srgb8};
use crate::EvalError;
use plotters::style::{FontDesc, FontFamily, FontStyle};

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl PixelRect {
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && y >= self.y && x - self.x < self.width && y - self.y < self.height
    }

    fn right(&self) -> u32 {
        self.x + self.width
    }
}

/// The smallest text the legend is drawn with, in pixels.
const MIN_FONT_PX: u32 = 10;
/// Image heights per pixel of text.
const HEIGHT_PER_FONT_PX: f64 = 16.0;
/// The bar's share of the image height.
const BAR_SHARE: f64 = 0.55;
/// The largest share of the image width the panel may take.
const MAX_WIDTH_SHARE: f64 = 0.5;
/// How much of the background colour the panel lays over the image.
const PANEL_OPACITY: f32 = 0.85;

/// Where a legend goes in an image of a given size, with its text rasterised.
#[derive(Clone, Debug)]
pub struct LegendLayout {
    /// Every pixel the legend touches.
    pub panel: PixelRect,
    /// The colour bar: its top row has the colour at `range.1`, its bottom row at `range.0`.
    pub bar: PixelRect,
    /// The opacity strip left of the bar.
    pub opacity: PixelRect,
    /// The text size in pixels.
    pub font_px: u32,
    title: Placed,
    labels: Vec<Placed>,
    /// Rows of the tick marks (top row) and their thickness.
    ticks: (Vec<u32>, u32),
    tick_len: u32,
}

/// Text coverage with the position of its top-left pixel in the image.
#[derive(Clone, Debug)]
struct Placed {
    x: i64,
    y: i64,
    sprite: Sprite,
}

/// Rasterised text: coverage in [0, 1] over a box whose top-left pixel is `(x0, y0)` from the
/// point the text was drawn at.
#[derive(Clone, Debug, Default)]
struct Sprite {
    x0: i32,
    y0: i32,
    width: u32,
    height: u32,
    coverage: Vec<f32>,
}

/// The spacings of the legend at one text size.
#[derive(Clone, Copy, Debug)]
struct Metrics {
    font_px: u32,
    pad: u32,
    edge: u32,
    strip: u32,
    gap: u32,
    bar: u32,
    tick_len: u32,
    tick_thickness: u32,
    label_gap: u32,
    title_line: u32,
}

impl Metrics {
    fn new(f: u32) -> Self {
        let of = |share: f64, min: u32| ((f as f64 * share).round() as u32).max(min);
        Self {
            font_px: f,
            pad: of(0.5, 3),
            edge: of(0.4, 2),
            strip: of(0.75, 4),
            gap: of(0.25, 3),
            bar: of(1.0, 6),
            tick_len: of(0.35, 2),
            tick_thickness: of(1.0 / 12.0, 1),
            label_gap: of(0.25, 2),
            title_line: of(1.3, 1),
        }
    }
}

impl LegendLayout {
    /// The layout of `legend` in a `width` x `height` image; `None` where it does not fit even
    /// with the smallest text (a bar shorter than two lines of text, or a panel wider than half
    /// the image).
    pub fn new(legend: &Legend, width: u32, height: u32) -> Result<Option<Self>, EvalError> {
        crate::plot::register_font();
        let mut f = ((height as f64 / HEIGHT_PER_FONT_PX).round() as u32).max(MIN_FONT_PX);
        loop {
            if let Some(layout) = Self::at_size(legend, width, height, Metrics::new(f))? {
                return Ok(Some(layout));
            }
            if f == MIN_FONT_PX {
                return Ok(None);
            }
            f = ((f as f64 * 0.9).floor() as u32).max(MIN_FONT_PX);
        }
    }

    fn at_size(
        legend: &Legend,
        width: u32,
        height: u32,
        m: Metrics,
    ) -> Result<Option<Self>, EvalError> {
        let text = Text::new(legend, m.font_px)?;
        let half_label = m.font_px.div_ceil(2);
        let group_w = m.strip + m.gap + m.bar + m.tick_len + m.label_gap + text.label_width();
        let panel_w = group_w.max(text.title.width) + 2 * m.pad;
        let around_bar = 2 * m.pad + m.title_line + 2 * half_label;
        let room = height.saturating_sub(2 * m.edge + around_bar);
        let bar_h = ((height as f64 * BAR_SHARE).round() as u32).min(room);
        let fits = bar_h >= 2 * m.font_px
            && f64::from(panel_w + m.edge) <= f64::from(width) * MAX_WIDTH_SHARE;
        if !fits {
            return Ok(None);
        }
        let panel_h = around_bar + bar_h;
        let panel = PixelRect {
            x: width - m.edge - panel_w,
            y: (height - panel_h) / 2,
            width: panel_w,
            height: panel_h,
        };
        Ok(Some(Self::place(legend, text, m, panel, bar_h)))
    }

    /// The strip, the bar, the ticks and the text inside `panel`, top to bottom: the title, half
    /// a line for the top label, the bar (`bar_h` rows), half a line for the bottom label.
    fn place(legend: &Legend, text: Text, m: Metrics, panel: PixelRect, bar_h: u32) -> Self {
        let (left, top) = (panel.x + m.pad, panel.y + m.pad);
        let bar_y = top + m.title_line + m.font_px.div_ceil(2);
        let opacity = PixelRect {
            x: left,
            y: bar_y,
            width: m.strip,
            height: bar_h,
        };
        let bar = PixelRect {
            x: left + m.strip + m.gap,
            width: m.bar,
            ..opacity
        };
        let rows: Vec<u32> = legend
            .ticks
            .iter()
            .map(|t| {
                bar_y + ((1.0 - legend.fraction(t.value)) * f64::from(bar_h - 1)).round() as u32
            })
            .collect();
        let digit_middle = i64::from(text.digit.y0) + i64::from(text.digit.height / 2);
        let label_x = i64::from(bar.right() + m.tick_len + m.label_gap);
        let labels = text
            .labels
            .into_iter()
            .zip(&rows)
            .map(|(sprite, &row)| Placed {
                x: label_x - i64::from(sprite.x0),
                y: i64::from(row) - digit_middle,
                sprite,
            })
            .collect();
        let title = Placed {
            x: i64::from(left) - i64::from(text.title.x0),
            y: i64::from(top) - i64::from(text.digit.y0),
            sprite: text.title,
        };
        let half_thick = m.tick_thickness / 2;
        let ticks = rows.iter().map(|r| r.saturating_sub(half_thick)).collect();
        Self {
            panel,
            bar,
            opacity,
            font_px: m.font_px,
            title,
            labels,
            ticks: (ticks, m.tick_thickness),
            tick_len: m.tick_len,
        }
    }
}

/// A legend's text rasterised at one size, with a digit to align the labels by.
struct Text {
    digit: Sprite,
    title: Sprite,
    labels: Vec<Sprite>,
}

impl Text {
    fn new(legend: &Legend, font_px: u32) -> Result<Self, EvalError> {
        let font = FontDesc::new(
            FontFamily::Name("sans-serif"),
            f64::from(font_px),
            FontStyle::Normal,
        );
        Ok(Self {
            digit: rasterize(&font, "0")?,
            title: rasterize(&font, &legend.title)?,
            labels: legend
                .ticks
                .iter()
                .map(|t| rasterize(&font, &t.label))
                .collect::<Result<_, _>>()?,
        })
    }

    fn label_width(&self) -> u32 {
        self.labels.iter().map(|s| s.width).max().unwrap_or(0)
    }
}

/// Burns `legend` into `image` (8-bit sRGB, as [`crate::RgbaImage::to_srgb8`] writes it) on a
/// panel of `background` (linear RGB, the scene's); the layout it drew, or `None` (and the
/// image unchanged) where it does not fit.
pub fn burn_legend(
    image: &mut image::RgbaImage,
    legend: &Legend,
    background: [f32; 3],
) -> Result<Option<LegendLayout>, EvalError> {
    let Some(layout) = LegendLayout::new(legend, image.width(), image.height())? else {
        return Ok(None);
    };
    let paper = srgb8(background);
    let ink = ink_for(background);
    fill_panel(image, layout.panel, paper);
    draw_bar(image, &layout, legend);
    draw_opacity(image, &layout, legend, mix(paper, ink, 0.7));
    for r in [layout.bar, layout.opacity] {
        frame(image, r, ink);
    }
    let (rows, thickness) = &layout.ticks;
    for &row in rows {
        let mark = PixelRect {
            x: layout.bar.right(),
            y: row,
            width: layout.tick_len,
            height: *thickness,
        };
        fill(image, mark, ink);
    }
    for text in std::iter::once(&layout.title).chain(&layout.labels) {
        blit(image, text, ink, layout.panel);
    }
    Ok(Some(layout))
}

fn mix(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    std::array::from_fn(|c| {
        (f32::from(a[c]) + t * (f32::from(b[c]) - f32::from(a[c]))).round() as u8
    })
}

/// The panel: each pixel composited over `paper` by its alpha, then `paper` laid over it at
/// [`PANEL_OPACITY`]; opaque.
fn fill_panel(image: &mut image::RgbaImage, panel: PixelRect, paper: [u8; 3]) {
    for_each_pixel(image, panel, |p| {
        let a = f32::from(p[3]) / 255.0;
        let under = mix(paper, [p[0], p[1], p[2]], a);
        let [r, g, b] = mix(under, paper, PANEL_OPACITY);
        *p = [r, g, b, 255];
    });
}

/// The bar's rows: the top one at fraction 1 (`range.1`), the bottom one at fraction 0.
fn draw_bar(image: &mut image::RgbaImage, layout: &LegendLayout, legend: &Legend) {
    let bar = layout.bar;
    let last = bar.height.saturating_sub(1).max(1);
    for row in 0..bar.height {
        let t = 1.0 - f64::from(row) / f64::from(last);
        let c = legend.colour_at(t);
        let rgb = srgb8([c[0], c[1], c[2]]);
        let line = PixelRect {
            y: bar.y + row,
            height: 1,
            ..bar
        };
        fill(image, line, rgb);
    }
}

/// The opacity strip's rows: filled from the left over alpha of its width.
fn draw_opacity(
    image: &mut image::RgbaImage,
    layout: &LegendLayout,
    legend: &Legend,
    shade: [u8; 3],
) {
    let strip = layout.opacity;
    let last = strip.height.saturating_sub(1).max(1);
    for row in 0..strip.height {
        let t = 1.0 - f64::from(row) / f64::from(last);
        let alpha = legend.colour_at(t)[3];
        let alpha = if alpha.is_nan() {
            0.0
        } else {
            alpha.clamp(0.0, 1.0)
        };
        let line = PixelRect {
            y: strip.y + row,
            height: 1,
            width: (alpha * strip.width as f32).round() as u32,
            ..strip
        };
        fill(image, line, shade);
    }
}

/// A one-pixel frame just outside `r`.
fn frame(image: &mut image::RgbaImage, r: PixelRect, ink: [u8; 3]) {
    let (x0, y0) = (r.x.saturating_sub(1), r.y.saturating_sub(1));
    let (w, h) = (r.right() + 1 - x0, r.y + r.height + 1 - y0);
    for side in [
        PixelRect {
            x: x0,
            y: y0,
            width: w,
            height: 1,
        },
        PixelRect {
            x: x0,
            y: y0 + h - 1,
            width: w,
            height: 1,
        },
        PixelRect {
            x: x0,
            y: y0,
            width: 1,
            height: h,
        },
        PixelRect {
            x: x0 + w - 1,
            y: y0,
            width: 1,
            height: h,
        },
    ] {
        fill(image, side, ink);
    }
}

fn fill(image: &mut image::RgbaImage, r: PixelRect, rgb: [u8; 3]) {
    for_each_pixel(image, r, |p| *p = [rgb[0], rgb[1], rgb[2], 255]);
}

/// `f` on every pixel of `r` that lies in the image.
fn for_each_pixel(image: &mut image::RgbaImage, r: PixelRect, mut f: impl FnMut(&mut [u8; 4])) {
    let (w, h) = image.dimensions();
    for y in r.y..(r.y + r.height).min(h) {
        for x in r.x..r.right().min(w) {
            f(&mut image.get_pixel_mut(x, y).0);
        }
    }
}

/// Text in `ink`, blended by its coverage, clipped to `clip`.
fn blit(image: &mut image::RgbaImage, text: &Placed, ink: [u8; 3], clip: PixelRect) {
    let s = &text.sprite;
    for j in 0..s.height {
        for i in 0..s.width {
            let x = text.x + i64::from(s.x0) + i64::from(i);
            let y = text.y + i64::from(s.y0) + i64::from(j);
            let (Ok(x), Ok(y)) = (u32::try_from(x), u32::try_from(y)) else {
                continue;
            };
            if !clip.contains(x, y) || x >= image.width() || y >= image.height() {
                continue;
            }
            let a = s.coverage[(j * s.width + i) as usize];
            let p = &mut image.get_pixel_mut(x, y).0;
            let [r, g, b] = mix([p[0], p[1], p[2]], ink, a);
            *p = [r, g, b, p[3]];
        }
    }
}

/// `text`'s coverage in `font` (plotters' rasteriser), drawn at the origin.
fn rasterize(font: &FontDesc, text: &str) -> Result<Sprite, EvalError> {
    let mut dots: Vec<(i32, i32, f32)> = Vec::new();
    font.draw(text, (0, 0), |x, y, a| {
        dots.push((x, y, a));
        Ok::<(), std::convert::Infallible>(())
    })
    .map_err(|e| EvalError::Font {
        message: format!("cannot draw '{text}': {e}"),
    })?
    .map_err(|e| match e {})?;
    let Some(x0) = dots.iter().map(|d| d.0).min() else {
        return Ok(Sprite::default());
    };
    let y0 = dots.iter().map(|d| d.1).min().unwrap_or(0);
    let width = (dots.iter().map(|d| d.0).max().unwrap_or(x0) - x0 + 1) as u32;
    let height = (dots.iter().map(|d| d.1).max().unwrap_or(y0) - y0 + 1) as u32;
    let mut coverage = vec![0.0f32; (width * height) as usize];
    for (x, y, a) in dots {
        let c = &mut coverage[((y - y0) as u32 * width + (x - x0) as u32) as usize];
        *c = (*c + a).min(1.0);
    }
    Ok(Sprite {
        x0,
        y0,
        width,
        height,
        coverage,
    })
}
