//! The colour legend (scalar bar) of a rendering, one description for every place that draws
//! it: `isovox render --legend` burns it into the PNG ([`burn_legend`]), the app paints it over
//! its view with egui. An image of a volume reads only with it: which colour is which value.
//!
//! A [`Legend`] is the field's name, the value range the colour map spans, nice ticks over that
//! range ([`nice_ticks`]) and the transfer function's RGBA sampled along it. It takes the
//! transfer function as a function `value -> [r, g, b, a]` (linear RGB and opacity, as
//! `isovox_core::scene::TransferFunction::eval`), so this crate needs no dependency on the
//! renderer's.

mod burn;
mod ticks;

pub use burn::{LegendLayout, PixelRect, burn_legend};
pub use ticks::{TICK_COUNT, Tick, nice_ticks};

/// How many colours a legend samples along its range, ends included.
pub const LEGEND_SAMPLES: usize = 256;

/// What a colour legend shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// The field's name ([`field_title`]).
    pub title: String,
    /// The values at the bar's two ends: `range.0` at the bottom, `range.1` at the top.
    pub range: (f64, f64),
    /// Ascending ticks within the range.
    pub ticks: Vec<Tick>,
    /// [`LEGEND_SAMPLES`] RGBA values (linear RGB, opacity) at evenly spaced values from
    /// `range.0` to `range.1`, both included.
    pub colours: Vec<[f32; 4]>,
}

impl Legend {
    /// The legend of a colour map `rgba(value)` over `range`, titled `title`. Any range is
    /// accepted: a reversed one runs the bar from high to low, an empty one is one colour with
    /// one tick, a non-finite one has no ticks.
    pub fn new(
        title: impl Into<String>,
        range: (f64, f64),
        rgba: impl Fn(f64) -> [f32; 4],
    ) -> Self {
        let (lo, hi) = range;
        let last = (LEGEND_SAMPLES - 1) as f64;
        let colours = (0..LEGEND_SAMPLES)
            .map(|i| {
                let t = i as f64 / last;
                // Not `lo + t (hi - lo)`: `hi - lo` overflows for a range like [-1e308, 1e308].
                let value = if i + 1 == LEGEND_SAMPLES {
                    hi
                } else {
                    lo * (1.0 - t) + hi * t
                };
                rgba(value)
            })
            .collect();
        Self {
            title: title.into(),
            range,
            ticks: nice_ticks(lo, hi),
            colours,
        }
    }

    /// Where `value` lies along the bar: 0 at `range.0`, 1 at `range.1`, clamped to [0, 1];
    /// 0.5 for an empty or non-finite range.
    pub fn fraction(&self, value: f64) -> f64 {
        let (lo, hi) = self.range;
        let t = (value / 2.0 - lo / 2.0) / (hi / 2.0 - lo / 2.0);
        if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.5
        }
    }

    /// The colour at fraction `t` along the bar (0 at `range.0`, 1 at `range.1`), linear between
    /// the samples; `t` is clamped to [0, 1], NaN reads as 0.
    pub fn colour_at(&self, t: f64) -> [f32; 4] {
        let n = self.colours.len();
        let Some(&first) = self.colours.first() else {
            return [0.0; 4];
        };
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = t * (n - 1) as f64;
        let i = (x.floor() as usize).min(n - 1);
        let Some(&next) = self.colours.get(i + 1) else {
            return self.colours.get(i).copied().unwrap_or(first);
        };
        let a = self.colours[i];
        let f = (x - i as f64) as f32;
        std::array::from_fn(|c| a[c] + f * (next[c] - a[c]))
    }
}

/// A linear RGB colour as 8-bit sRGB, exactly as [`crate::RgbaImage::to_srgb8`] writes the
/// rendering: the bar's colours match the volume's pixel for pixel.
pub fn srgb8(rgb: [f32; 3]) -> [u8; 3] {
    rgb.map(crate::raster::encode_srgb8)
}

/// The legend's text colour on a background (linear RGB): dark on a light one, light on a dark
/// one.
pub fn ink_for(background: [f32; 3]) -> [u8; 3] {
    let [r, g, b] = background.map(|c| if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) });
    let luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    if luminance > 0.18 { [30; 3] } else { [235; 3] }
}

/// A legend's title for a model: its field's name (`von Mises stress`), `field` for an
/// unnamed field, and `w` where there is no field (renders then show the parameter w).
pub fn field_title(field_name: Option<&str>, has_field: bool) -> String {
    match (field_name, has_field) {
        (Some(name), true) if !name.trim().is_empty() => name.to_string(),
        (_, true) => "field".into(),
        (_, false) => "w".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(v: f64) -> [f32; 4] {
        let t = v.clamp(0.0, 1.0) as f32;
        [t, 1.0 - t, 0.5, 0.25 * t]
    }

    #[test]
    fn colours_are_the_map_at_evenly_spaced_values_ends_included() {
        let l = Legend::new("w", (0.0, 1.0), ramp);
        assert_eq!(l.colours.len(), LEGEND_SAMPLES);
        assert_eq!(l.colours[0], ramp(0.0));
        assert_eq!(l.colours[LEGEND_SAMPLES - 1], ramp(1.0));
        assert_eq!(l.colour_at(0.0), ramp(0.0));
        assert_eq!(l.colour_at(1.0), ramp(1.0));
        let mid = l.colour_at(0.5);
        assert!((mid[0] - 0.5).abs() < 1e-6 && (mid[3] - 0.125).abs() < 1e-6);
        assert_eq!(l.colour_at(f64::NAN), ramp(0.0));
        assert_eq!(l.colour_at(7.0), ramp(1.0));
    }

    #[test]
    fn fractions_along_the_bar() {
        let l = Legend::new("w", (10.0, 20.0), ramp);
        assert_eq!(l.fraction(15.0), 0.5);
        assert_eq!(l.fraction(0.0), 0.0);
        assert_eq!(l.fraction(30.0), 1.0);
        let reversed = Legend::new("w", (20.0, 10.0), ramp);
        assert_eq!(reversed.fraction(12.5), 0.75);
        assert_eq!(reversed.ticks, l.ticks);
        let empty = Legend::new("w", (3.0, 3.0), ramp);
        assert_eq!(empty.fraction(3.0), 0.5);
        assert_eq!(empty.ticks.len(), 1);
        let huge = Legend::new("w", (-1e308, 1e308), ramp);
        assert_eq!(huge.fraction(0.0), 0.5);
        let nan = Legend::new("w", (f64::NAN, 1.0), ramp);
        assert_eq!(nan.fraction(0.5), 0.5);
        assert!(nan.ticks.is_empty());
    }

    #[test]
    fn titles_name_the_field_or_the_parameter() {
        assert_eq!(field_title(Some("von Mises"), true), "von Mises");
        assert_eq!(field_title(None, true), "field");
        assert_eq!(field_title(Some(" "), true), "field");
        assert_eq!(field_title(None, false), "w");
        assert_eq!(field_title(Some("stale"), false), "w");
    }
}
