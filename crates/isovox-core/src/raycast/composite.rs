//! Front-to-back emission-absorption compositing of non-associated colours (eq. 2.8) with the
//! standard length `l`, over the real distance between two samples, in sub-steps
//! (supersampling, fixed or adaptive to the transfer function's feature size). The sub-step that
//! carries the opacity to the ray's limit takes all the transparency left: it stands in for what
//! lies behind, so a stopped ray shows no background and the image does not depend on how far
//! the last step overshoots the limit.

use super::interpolation::cubic_hermite;
use crate::scene::TransferFunction;

/// Most sub-steps of adaptive supersampling per interval.
pub const ADAPTIVE_MAX_STEPS: u32 = 256;

/// Sub-steps of the interval from `s0` to `s1` (end slopes scaled by its length `d0`, `d1`; 0
/// for linear): `fixed + 1`, or with a sub-step `delta > 0` (adaptive supersampling, the
/// transfer function's [`TransferFunction::feature_size`]) more where that keeps the scalar's
/// change per sub-step within `delta`, up to [`ADAPTIVE_MAX_STEPS`]. Never fewer than the fixed
/// count: one sub-step where the scalar barely moves would bias the right-endpoint sum. Twin of
/// `sub_steps` in composite.wgsl.
pub fn sub_steps(s0: f64, s1: f64, d0: f64, d1: f64, fixed: u32, delta: f64) -> u32 {
    if delta.is_nan() || delta <= 0.0 {
        return fixed + 1;
    }
    let change = (s1 - s0).abs().max(d0.abs()).max(d1.abs());
    let k = (change / delta).ceil();
    if k > (fixed + 1) as f64 {
        k.min(ADAPTIVE_MAX_STEPS as f64) as u32
    } else {
        fixed + 1
    }
}

/// Front-to-back accumulation of one ray (eq. 2.8, non-associated colours).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accum {
    pub rgb: [f64; 3],
    pub alpha: f64,
    /// The opacity at which the ray stops (`early_alpha`; 1: only at an opaque sample).
    pub limit: f64,
    /// The first isosurface the ray composited, where it met one.
    pub first_surface: Option<super::surfaces::SurfaceHit>,
}

impl Accum {
    /// An empty ray that stops at opacity `limit`.
    pub fn new(limit: f64) -> Self {
        Self {
            rgb: [0.0; 3],
            alpha: 0.0,
            limit,
            first_surface: None,
        }
    }

    /// Composites a sample of colour `c` over a distance `ds` with standard length `l`, lit by
    /// `light` (see [`super::light_of`]; `None`: unlit). A sample that carries the opacity to `limit` or
    /// past it ends the ray: it takes all the transparency left (opacity 1), standing in for
    /// what lies behind it, so no background shows through a stopped ray. Twin of `composite` in
    /// composite.wgsl.
    pub fn add(&mut self, c: [f32; 4], light: Option<[f64; 2]>, ds: f64, l: f64) {
        let a_src = (c[3] as f64).clamp(0.0, 1.0);
        let t = (1.0 - a_src).powf(ds / l);
        let mut w = (1.0 - self.alpha) * (1.0 - t);
        let alpha = if self.alpha + w >= self.limit {
            // The sample where the ray stops takes all the transparency left.
            w = 1.0 - self.alpha;
            1.0
        } else {
            self.alpha + w
        };
        for k in 0..3 {
            let ck = match light {
                None => c[k] as f64,
                Some([f, spec]) => (c[k] as f64 * f + spec).clamp(0.0, 1.0),
            };
            self.rgb[k] += w * ck;
        }
        self.alpha = alpha;
    }

    /// Composites the interval between two scalars (`s0` at the start, `s1` at the end, `ds`
    /// long) as `n + 1` sub-steps, or [`sub_steps`] with the adaptive sub-step `delta` (the
    /// transfer function's [`TransferFunction::feature_size`]; 0: fixed): the scalar linearly
    /// interpolated, or cubic Hermite where `slopes` gives its derivatives along the ray at the
    /// two ends; the lighting linearly interpolated (`light = [l0, l1]`, [`super::light_of`];
    /// `None`: unlit). Twin of `composite_interval` in composite.wgsl.
    #[allow(clippy::too_many_arguments)]
    pub fn add_interval(
        &mut self,
        tf: &TransferFunction,
        s0: f64,
        s1: f64,
        slopes: Option<[f64; 2]>,
        light: Option<[[f64; 2]; 2]>,
        ds: f64,
        n: u32,
        delta: f64,
        l: f64,
    ) {
        let [d0, d1] = slopes.map_or([0.0; 2], |[m0, m1]| [m0 * ds, m1 * ds]);
        let k = sub_steps(s0, s1, d0, d1, n, delta);
        let sub = ds / k as f64;
        for j in 1..=k {
            let f = j as f64 / k as f64;
            let s = match slopes {
                None => s0 + (s1 - s0) * f,
                Some(_) => cubic_hermite(s0, s1, d0, d1, f),
            };
            let lt = light.map(|[a, b]| [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]);
            self.add(tf.eval(s), lt, sub, l);
        }
    }

    /// Composites a surface (an isosurface or a slice) of lit colour `rgb` and opacity
    /// `opacity` over the ray so far; one that carries the opacity to the limit ends the ray as
    /// a sample does. Twin of `composite_surface` in composite.wgsl.
    pub fn add_surface(&mut self, rgb: [f64; 3], opacity: f64) {
        let mut w = (1.0 - self.alpha) * opacity.clamp(0.0, 1.0);
        if self.alpha + w >= self.limit {
            w = 1.0 - self.alpha;
            self.alpha = 1.0;
        } else {
            self.alpha += w;
        }
        for (c, v) in self.rgb.iter_mut().zip(rgb) {
            *c += w * v;
        }
    }

    /// The pixel: the accumulation over `background` (linear RGBA).
    pub fn over(&self, background: [f32; 4]) -> [f32; 4] {
        let b = 1.0 - self.alpha;
        [
            (self.rgb[0] + b * background[0] as f64) as f32,
            (self.rgb[1] + b * background[1] as f64) as f32,
            (self.rgb[2] + b * background[2] as f64) as f32,
            (self.alpha + b * background[3] as f64) as f32,
        ]
    }
}
