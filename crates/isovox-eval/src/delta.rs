//! Per-image CIEDE2000 differences, their statistics, the colour-coded map and the gates.

use crate::EvalError;
use crate::ciede2000::ciede2000;
use crate::color::{linear_rgb_to_lab, srgb8_decode_table};

/// The thesis' gate on the mean dE00 of an image: a rendering passes if mean < 1.0 (below
/// a just noticeable difference on average).
pub const MEAN_GATE: f64 = 1.0;
/// The thesis' gate on the largest per-pixel dE00: a rendering passes if max < 5.0.
pub const MAX_GATE: f64 = 5.0;

/// Table 3.1, dE in [0, 1]: no noticeable colour difference.
pub const COLOR_GREY: [u8; 4] = [128, 128, 128, 255];
/// Table 3.1, dE in (1, 5]: acceptable colour difference.
pub const COLOR_BLUE: [u8; 4] = [0, 0, 255, 255];
/// Table 3.1, dE in (5, 10]: noticeable difference between most colour pairs.
pub const COLOR_GREEN: [u8; 4] = [0, 255, 0, 255];
/// Table 3.1, dE above 10 (and NaN): clear colour difference.
pub const COLOR_RED: [u8; 4] = [255, 0, 0, 255];

/// The class of a dE value in the thesis' table 3.1: 0 for [0, 1], 1 for (1, 5], 2 for
/// (5, 10], 3 above 10 or NaN.
pub fn delta_e_class(de: f64) -> usize {
    if de <= 1.0 {
        0
    } else if de <= 5.0 {
        1
    } else if de <= 10.0 {
        2
    } else {
        3
    }
}

/// The table 3.1 colour of a dE value ([`COLOR_GREY`], [`COLOR_BLUE`], [`COLOR_GREEN`] or
/// [`COLOR_RED`]).
pub fn delta_e_color(de: f64) -> [u8; 4] {
    [COLOR_GREY, COLOR_BLUE, COLOR_GREEN, COLOR_RED][delta_e_class(de)]
}

/// Per-pixel CIEDE2000 differences of two images and their statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaE {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// dE00 per pixel, row-major, top row first (rounded to f32 from the f64 values the
    /// statistics use).
    pub values: Vec<f32>,
    /// Largest dE00 (0 for an empty image).
    pub max: f64,
    /// Mean dE00 (0 for an empty image).
    pub mean: f64,
    /// Population variance of dE00 (divided by `count`, as numpy's `var`; 0 for an empty
    /// image).
    pub variance: f64,
    /// Number of pixels compared (`width * height`).
    pub count: usize,
}

impl DeltaE {
    /// Statistics of per-pixel dE values (computed in f64; the mean and variance in two
    /// passes). `values.len()` must be `width * height`.
    pub fn from_values(width: u32, height: u32, values: &[f64]) -> Result<Self, EvalError> {
        let expected = width as usize * height as usize;
        if values.len() != expected {
            return Err(EvalError::DataLength {
                width,
                height,
                expected,
                actual: values.len(),
            });
        }
        let count = values.len();
        let (max, mean, variance) = if count == 0 {
            (0.0, 0.0, 0.0)
        } else {
            let n = count as f64;
            let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean = values.iter().sum::<f64>() / n;
            let variance = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
            (max, mean, variance)
        };
        Ok(Self {
            width,
            height,
            values: values.iter().map(|&v| v as f32).collect(),
            max,
            mean,
            variance,
            count,
        })
    }

    /// All zero (an image compared with itself).
    pub fn zero(width: u32, height: u32) -> Self {
        let count = width as usize * height as usize;
        Self {
            width,
            height,
            values: vec![0.0; count],
            max: 0.0,
            mean: 0.0,
            variance: 0.0,
            count,
        }
    }

    /// Whether `mean < mean_gate` and `max < max_gate` (strict; the thesis' gates are
    /// [`MEAN_GATE`] and [`MAX_GATE`]).
    pub fn passes(&self, mean_gate: f64, max_gate: f64) -> bool {
        self.mean < mean_gate && self.max < max_gate
    }

    /// The dE at (x, y), or `None` outside.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        (x < self.width && y < self.height)
            .then(|| {
                self.values
                    .get(y as usize * self.width as usize + x as usize)
                    .copied()
            })
            .flatten()
    }

    /// Where the largest dE is (the first such pixel in row-major order), or `None` for an
    /// empty image.
    pub fn argmax(&self) -> Option<(u32, u32)> {
        let mut best: Option<(usize, f32)> = None;
        for (i, &v) in self.values.iter().enumerate() {
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((i, v));
            }
        }
        let w = self.width.max(1) as usize;
        best.map(|(i, _)| ((i % w) as u32, (i / w) as u32))
    }

    /// How many pixels have dE > `threshold`.
    pub fn count_above(&self, threshold: f64) -> usize {
        self.values
            .iter()
            .filter(|&&v| f64::from(v) > threshold)
            .count()
    }

    /// How many pixels fall in each class of table 3.1: [0, 1], (1, 5], (5, 10], above 10.
    pub fn class_counts(&self) -> [usize; 4] {
        let mut counts = [0; 4];
        for &v in &self.values {
            counts[delta_e_class(f64::from(v))] += 1;
        }
        counts
    }

    /// The colour-coded dE map of the thesis' table 3.1, opaque: grey for [0, 1], blue for
    /// (1, 5], green for (5, 10], red above 10 (see [`delta_e_color`]).
    pub fn color_map(&self) -> image::RgbaImage {
        image::RgbaImage::from_fn(self.width, self.height, |x, y| {
            let v = self.get(x, y).map_or(f64::NAN, f64::from);
            image::Rgba(delta_e_color(v))
        })
    }
}

/// Per-pixel CIEDE2000 between two 8-bit sRGB images of the same size.
///
/// Only RGB is compared, after scikit-image's `rgb2lab`; **alpha is ignored**: both images
/// must already be composited over their background (a renderer's output over the clear
/// colour). Different sizes are [`EvalError::SizeMismatch`].
pub fn delta_e_image(a: &image::RgbaImage, b: &image::RgbaImage) -> Result<DeltaE, EvalError> {
    if a.dimensions() != b.dimensions() {
        return Err(EvalError::SizeMismatch {
            a_width: a.width(),
            a_height: a.height(),
            b_width: b.width(),
            b_height: b.height(),
        });
    }
    let table = srgb8_decode_table();
    let lab = |p: &image::Rgba<u8>| {
        linear_rgb_to_lab([
            table[usize::from(p.0[0])],
            table[usize::from(p.0[1])],
            table[usize::from(p.0[2])],
        ])
    };
    let values: Vec<f64> = a
        .pixels()
        .zip(b.pixels())
        .map(|(pa, pb)| {
            if pa.0[..3] == pb.0[..3] {
                0.0
            } else {
                ciede2000(lab(pa), lab(pb))
            }
        })
        .collect();
    DeltaE::from_values(a.width(), a.height(), &values)
}
