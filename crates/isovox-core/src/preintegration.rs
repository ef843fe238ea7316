//! Pre-integrated classification (thesis 2.3; Engel, Kraus and Ertl 2001): a 2D table that
//! holds, for a scalar running linearly from a front value to a back value over one sampling
//! interval, the volume-rendering integral of the transfer function over that interval.
//!
//! Why: supersampling classifies `n + 1` interpolated scalars per interval and composites each
//! (20 to 256 transfer-function lookups and `pow`s per sample); the table gives the same
//! interval in one bilinear lookup, integrated more finely than any per-sample count could
//! afford. With a linear scalar it is the limit of supersampling, so the gates hold at the
//! sampling distance where the scalar's own interpolation error, not the transfer function's
//! integration, is the limit.
//!
//! How:
//! - The table has `n x n` entries over the transfer function's domain, on an axis whose grid
//!   lines include the function's points and whose cells crowd where it changes
//!   ([`axis_for`], [`TABLE_CELLS`]). Entry `(i, j)` integrates the interval of length `d` (the scene's step) from `s_i` to `s_j` with
//!   the compositing rule of every other row ([`Accum::add`], eq. 2.8) over sub-steps: as many
//!   as keep the scalar's change per sub-step within 1/[`BUILD_SUB_STEPS_PER_PIECE`] of the
//!   transfer function's narrowest piece, at least the scene's `supersampling + 1`, at most
//!   [`MAX_BUILD_SUB_STEPS`]; each sub-step with its exact optical depth ([`OpticalDepth`])
//!   and the colour at its middle. It stores the premultiplied colour `sum w_k c_k` and the
//!   optical depth `tau = -ln(1 - sum w_k)` (additive, and with its digits where the opacity
//!   rounds to 1 in f32: bilinear lookups of the opacity made case C's coarse rows worse).
//! - A real interval's length `ds` differs from `d` (Newton stops within the pixel frustum; the
//!   in and out points end a segment anywhere): its opacity is `1 - exp(-tau ds / d)`, exact
//!   for the interval's mean extinction (a linear scalar's optical depth is the length times
//!   the mean extinction over the scalar range), and its colour scales with it
//!   ([`Accum::add_segment`]). Only the attenuation inside the interval is approximate, and only
//!   where `ds != d`.
//! - Early termination keeps the rule of [`Accum::add`]: the interval that would reach the
//!   limit is not looked up but supersampled (adaptive supersampling's sub-steps), so that the
//!   sub-step that reaches it takes all the transparency left. Giving the transparency left to
//!   the interval's mean colour `C / A` instead, or halving the interval towards the part that
//!   reaches the limit (each half looked up with its opacity scaled), is visibly wrong in
//!   opaque material (case C), where an entry's colour weights depend on its length.
//! - Shading lights the interval with the mean of its two ends' lighting:
//!   `clamp(C f + A spec, 0, A)`, the premultiplied form of the per-sub-step
//!   `clamp(c f + spec, 0, 1)`.
//!
//! Only with linear interpolation: a cubic Hermite scalar is not a function of the two end
//! values (the scene file rejects the combination). Twin of `preintegrated` and
//! `composite_segment` in `shaders/`; both read the same table.

use crate::raycast::{Accum, MarchSettings};
use crate::scene::{FEATURE_SUB_STEPS, TransferFunction};

/// Table cells per axis: half spread over the domain by width, half over the transfer
/// function's pieces by how much their colour and opacity change.
pub const TABLE_CELLS: usize = 512;
/// Sub-steps of the build across the transfer function's narrowest piece (exact optical depth
/// and the colour at the middle of each).
pub const BUILD_SUB_STEPS_PER_PIECE: f64 = 8.0;
/// Most sub-steps the build integrates one entry with.
pub const MAX_BUILD_SUB_STEPS: u32 = 4096;
/// Optical depth stored for an opaque interval (alpha 1 over a stretch: infinite); an
/// interval of 1/256 of the step there is still opaque (depth 39).
pub const MAX_DEPTH: f64 = 1e4;
/// Below this table opacity an interval's colour scales with its length ratio (`A' / A` loses
/// its digits in f32). The WGSL twin is `PRE_MIN_ALPHA`.
pub const MIN_ALPHA: f64 = 1e-6;

/// The pre-integrated table of one transfer function at one interval length.
#[derive(Clone, Debug, PartialEq)]
pub struct PreIntegrated {
    /// Entries per axis.
    pub n: usize,
    /// The axis: where each piece of the transfer function starts and its cells.
    pub axis: Vec<AxisPiece>,
    /// The domain the entries span (the transfer function's).
    pub lo: f64,
    pub hi: f64,
    /// The interval length `d` the table integrates (the scene's step).
    pub length: f64,
    /// The standard length `l` of eq. 2.8.
    pub standard_length: f64,
    /// The fewest sub-steps per entry (the scene's `supersampling + 1`).
    pub min_sub_steps: u32,
    /// Row-major, `[front * n + back]`: premultiplied RGB, optical depth `-ln(1 - A)` (not the
    /// opacity `A`: it is additive, scales exactly with an interval's length, and keeps its
    /// digits where `A` rounds to 1 in f32, as at coarse steps in opaque material).
    pub entries: Vec<[f32; 4]>,
    /// The transfer function it was built from (what a cached table is checked against).
    pub tf: TransferFunction,
}

impl PreIntegrated {
    /// The table's axis for `tf` and its entries per axis ([`axis_for`]).
    pub fn entries_for(tf: &TransferFunction) -> usize {
        axis_for(tf).1
    }

    /// Integrates the table of `tf` for intervals of `length` (standard length
    /// `standard_length`, at least `min_sub_steps` sub-steps per entry) over `threads` threads.
    pub fn build(
        tf: &TransferFunction,
        length: f64,
        standard_length: f64,
        min_sub_steps: u32,
        threads: usize,
    ) -> Self {
        let (axis, n) = axis_for(tf);
        let (lo, hi) = tf.domain();
        // Sub-steps of BUILD_SUB_STEPS_PER_PIECE across the narrowest piece.
        let delta = tf.feature_size() * FEATURE_SUB_STEPS / BUILD_SUB_STEPS_PER_PIECE;
        let values = axis_values(&axis, n, hi);
        let value = |i: usize| values[i];
        let depth = OpticalDepth::new(tf);
        let mut entries = vec![[0.0f32; 4]; n * n];
        let entry = |s0: f64, s1: f64| -> [f32; 4] {
            let k = if delta.is_finite() && delta > 0.0 {
                ((s1 - s0).abs() / delta)
                    .ceil()
                    .min(MAX_BUILD_SUB_STEPS as f64) as u32
            } else {
                0
            }
            .max(min_sub_steps.max(1));
            // Accum::add's rule (eq. 2.8) per sub-step, with no early termination inside the
            // table (the limit applies to the whole ray): transparency exp(-m sub / l) for the
            // sub-step's mean extinction m.
            let scale = length / k as f64 / standard_length;
            let (mut rgb, mut alpha, mut tau) = ([0.0f64; 3], 0.0f64, 0.0f64);
            let (mut s_a, mut d_a) = (s0, depth.depth(s0));
            for j in 1..=k {
                let s_b = s0 + (s1 - s0) * (j as f64 / k as f64);
                let d_b = depth.depth(s_b);
                // The mean extinction over the sub-step (at a point, the extinction there).
                let magnitude = 1.0 + s_a.abs().max(s_b.abs());
                let m = if (s_b - s_a).abs() > 1e-9 * magnitude {
                    (d_b - d_a) / (s_b - s_a)
                } else {
                    depth.mean(s_a, s_b)
                };
                // NaN only from inf - inf: both ends beyond an end point of alpha 1.
                let m = if m.is_nan() {
                    f64::INFINITY
                } else {
                    m.max(0.0)
                };
                // The colour at the sub-step's middle (second order, where supersampling's
                // right end is first).
                let c = tf.eval(0.5 * (s_a + s_b));
                let w = (1.0 - alpha) * (1.0 - (-m * scale).exp());
                for (x, ck) in rgb.iter_mut().zip(c) {
                    *x += w * ck as f64;
                }
                alpha += w;
                tau += m * scale;
                (s_a, d_a) = (s_b, d_b);
            }
            [
                rgb[0] as f32,
                rgb[1] as f32,
                rgb[2] as f32,
                tau.min(MAX_DEPTH) as f32,
            ]
        };
        crate::raycast::round_robin(
            entries.chunks_mut(n).enumerate(),
            threads.min(n),
            || (),
            |_, (i, row)| {
                for (j, e) in row.iter_mut().enumerate() {
                    *e = entry(value(i), value(j));
                }
            },
        );
        Self {
            n,
            axis,
            lo,
            hi,
            length,
            standard_length,
            min_sub_steps,
            entries,
            tf: tf.clone(),
        }
    }

    /// The table for march settings `set` ([`MarchSettings::pre_integrated`]): intervals of its
    /// step, at least its `supersampling + 1` sub-steps per entry.
    pub fn for_settings(tf: &TransferFunction, set: &MarchSettings, threads: usize) -> Self {
        Self::build(
            tf,
            set.step,
            set.standard_length,
            set.supersampling + 1,
            threads,
        )
    }

    /// Whether this is the table [`Self::for_settings`] would make.
    pub fn matches_settings(&self, tf: &TransferFunction, set: &MarchSettings) -> bool {
        self.matches(tf, set.step, set.standard_length, set.supersampling + 1)
    }

    /// Whether this table is the one [`Self::build`] would make for these inputs.
    pub fn matches(
        &self,
        tf: &TransferFunction,
        length: f64,
        standard_length: f64,
        min_sub_steps: u32,
    ) -> bool {
        self.length == length
            && self.standard_length == standard_length
            && self.min_sub_steps == min_sub_steps
            && self.tf == *tf
    }

    /// The interval from `front` to `back`: bilinear between the four nearest entries (values
    /// clamped to the domain). Twin of `preintegrated` in `shaders/`.
    pub fn lookup(&self, front: f64, back: f64) -> [f64; 4] {
        let n = self.n;
        let at = |s: f64| {
            let x = axis_coordinate(&self.axis, s, n);
            let i = (x.floor() as usize).min(n - 2);
            (i, x - i as f64)
        };
        let ((i, fi), (j, fj)) = (at(front), at(back));
        let e = |a: usize, b: usize| self.entries[a * n + b];
        let mix = |a: [f32; 4], b: [f32; 4], f: f64| -> [f64; 4] {
            std::array::from_fn(|k| a[k] as f64 + (b[k] as f64 - a[k] as f64) * f)
        };
        let near = mix(e(i, j), e(i, j + 1), fj);
        let far = mix(e(i + 1, j), e(i + 1, j + 1), fj);
        std::array::from_fn(|k| near[k] + (far[k] - near[k]) * fi)
    }

    /// The axis as the GPU reads it: per piece (start value, its first index, cells per unit
    /// value, 0).
    pub fn gpu_axis(&self) -> Vec<[f32; 4]> {
        self.axis
            .iter()
            .map(|p| [p.value as f32, p.index as f32, p.per_value as f32, 0.0])
            .collect()
    }
}

/// One piece of the table's axis: from `value` on, the table coordinate is `index + (s - value)
/// per_value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPiece {
    pub value: f64,
    pub index: f64,
    pub per_value: f64,
}

/// The table's axis for `tf`: the function's points are grid lines (its kinks and steps then
/// lie between cells, where bilinear interpolation is exact across them), and each piece gets
/// cells by its share of the domain and of the change of colour and opacity
/// ([`TABLE_CELLS`], at least one): a narrow peak gets many, a flat stretch few. A uniform axis
/// of a few cells across the narrowest piece is too coarse for opaque peaks such as case C's.
/// Returns the pieces and the entries per axis.
pub fn axis_for(tf: &TransferFunction) -> (Vec<AxisPiece>, usize) {
    let pts = tf.points();
    let (lo, hi) = tf.domain();
    let range = (hi - lo).max(1e-300);
    let change = |a: &crate::scene::TfPoint, b: &crate::scene::TfPoint| {
        (0..4)
            .map(|k| (a.rgba[k] - b.rgba[k]).abs() as f64)
            .fold(0.0, f64::max)
    };
    let pieces: Vec<(f64, f64, f64)> = pts
        .windows(2)
        .filter(|w| w[1].value > w[0].value)
        .map(|w| (w[0].value, w[1].value, change(&w[0], &w[1])))
        .collect();
    if pieces.is_empty() || pieces.len() > TABLE_CELLS {
        // More pieces than cells (a function of thousands of points): a uniform axis, so that
        // the table stays TABLE_CELLS + 1 entries wide.
        return (
            vec![AxisPiece {
                value: lo,
                index: 0.0,
                per_value: TABLE_CELLS as f64 / range,
            }],
            TABLE_CELLS + 1,
        );
    }
    let total_change: f64 = pieces.iter().map(|p| p.2).sum();
    let half = (TABLE_CELLS / 2) as f64;
    let mut axis = Vec::with_capacity(pieces.len());
    let mut index = 0usize;
    for &(v0, v1, c) in &pieces {
        let by_change = if total_change > 0.0 {
            half * c / total_change
        } else {
            0.0
        };
        let cells = ((half * (v1 - v0) / range + by_change).round() as usize).max(1);
        axis.push(AxisPiece {
            value: v0,
            index: index as f64,
            per_value: cells as f64 / (v1 - v0),
        });
        index += cells;
    }
    (axis, index + 1)
}

/// The scalar of each entry along `axis` (`n` entries, the last at `hi`).
fn axis_values(axis: &[AxisPiece], n: usize, hi: f64) -> Vec<f64> {
    let mut values = Vec::with_capacity(n);
    for (k, p) in axis.iter().enumerate() {
        let end = axis.get(k + 1).map_or((n - 1) as f64, |q| q.index);
        let cells = (end - p.index).round() as usize;
        for c in 0..cells {
            values.push(if p.per_value > 0.0 {
                p.value + c as f64 / p.per_value
            } else {
                p.value
            });
        }
    }
    values.push(hi);
    values.truncate(n);
    while values.len() < n {
        values.push(hi);
    }
    values
}

/// The table coordinate of `s` in [0, n - 1]: its piece by binary search, then linear. Twin of
/// `pre_coordinate` in `shaders/`.
pub fn axis_coordinate(axis: &[AxisPiece], s: f64, n: usize) -> f64 {
    let s = if s.is_nan() { axis[0].value } else { s };
    // The last piece starting at or below s (the first below the domain).
    let k = axis.partition_point(|p| p.value <= s).max(1) - 1;
    let p = &axis[k];
    (p.index + (s - p.value) * p.per_value).clamp(0.0, (n - 1) as f64)
}

/// The optical depth of a transfer function per standard length along the scalar:
/// `D(s) = integral from the first point to s of -ln(1 - alpha(s')) ds'`, exact for its
/// piecewise-linear opacity (with `u = 1 - alpha` linear across a piece, `integral -ln u ds =
/// w (F(u_1) - F(u_0)) / (u_1 - u_0)`, `F(u) = u - u ln u`). Point samples of the opacity
/// would make a piece that reaches alpha 1 (case C's peaks) opaque wherever a sub-step lands
/// exactly on it, which the table's regular values do and a continuous scalar almost never
/// does; its optical depth is finite.
#[derive(Clone, Debug)]
pub struct OpticalDepth<'a> {
    tf: &'a TransferFunction,
    /// `D` at each point.
    at_points: Vec<f64>,
}

fn extinction(a: f64) -> f64 {
    -(1.0 - a.clamp(0.0, 1.0)).ln()
}

/// `integral -ln u` over a width `w` where `u = 1 - alpha` runs linearly from `1 - a0` to
/// `1 - a1`.
fn linear_depth(a0: f64, a1: f64, w: f64) -> f64 {
    let f = |u: f64| if u > 0.0 { u - u * u.ln() } else { 0.0 };
    let (u0, u1) = (1.0 - a0.clamp(0.0, 1.0), 1.0 - a1.clamp(0.0, 1.0));
    if w.is_nan() || w <= 0.0 {
        // No width (also where alpha is 1: no 0 * inf).
        0.0
    } else if (u1 - u0).abs() < 1e-9 {
        w * extinction(0.5 * (a0 + a1))
    } else {
        w * (f(u1) - f(u0)) / (u1 - u0)
    }
}

impl<'a> OpticalDepth<'a> {
    pub fn new(tf: &'a TransferFunction) -> Self {
        let mut at_points = vec![0.0];
        for w in tf.points().windows(2) {
            let d = linear_depth(
                w[0].rgba[3] as f64,
                w[1].rgba[3] as f64,
                w[1].value - w[0].value,
            );
            at_points.push(at_points[at_points.len() - 1] + d);
        }
        Self { tf, at_points }
    }

    /// `D(s)`; beyond the end points the opacity is constant.
    pub fn depth(&self, s: f64) -> f64 {
        let p = self.tf.points();
        let last = p.len() - 1;
        if s < p[0].value {
            return -(p[0].value - s) * extinction(p[0].rgba[3] as f64);
        }
        if s == p[last].value {
            return self.at_points[last];
        }
        if s > p[last].value {
            return self.at_points[last] + (s - p[last].value) * extinction(p[last].rgba[3] as f64);
        }
        // The piece [p[i - 1], p[i]) holding s.
        let i = p.partition_point(|q| q.value <= s);
        let (q0, q1) = (&p[i - 1], &p[i]);
        let t = (s - q0.value) / (q1.value - q0.value);
        let a = q0.rgba[3] as f64 + (q1.rgba[3] as f64 - q0.rgba[3] as f64) * t;
        self.at_points[i - 1] + linear_depth(q0.rgba[3] as f64, a, s - q0.value)
    }

    /// The mean extinction over the scalar interval from `s_a` to `s_b` (at a point, the
    /// extinction there: infinite at alpha 1).
    pub fn mean(&self, s_a: f64, s_b: f64) -> f64 {
        let (lo, hi) = (s_a.min(s_b), s_a.max(s_b));
        let scale = 1.0 + lo.abs().max(hi.abs());
        if (hi - lo).is_nan() || hi - lo <= 1e-9 * scale {
            return extinction(self.tf.eval(0.5 * (lo + hi))[3] as f64);
        }
        let m = (self.depth(hi) - self.depth(lo)) / (hi - lo);
        // NaN only from inf - inf: both ends beyond an end point of alpha 1.
        if m.is_nan() {
            f64::INFINITY
        } else {
            m.max(0.0)
        }
    }
}

/// The opacity of an optical depth.
pub fn opacity(depth: f64) -> f64 {
    1.0 - (-depth.max(0.0)).exp()
}

impl Accum {
    /// Composites a pre-integrated interval `e` ([`PreIntegrated::lookup`]: premultiplied RGB,
    /// optical depth over the table's `length`) that is `ds` long, lit by `light` (the mean of
    /// its ends' [`crate::raycast::light`]; `None`: unlit), unless it would carry the opacity
    /// to the limit: then it composites nothing and returns false, and the caller supersamples
    /// the interval ([`Accum::add_interval`]). Twin of `composite_segment` in `shaders/`.
    pub fn add_segment(
        &mut self,
        e: [f64; 4],
        light: Option<[f64; 2]>,
        ds: f64,
        length: f64,
    ) -> bool {
        let a = opacity(e[3]);
        let ratio = ds / length;
        let a_ds = opacity(e[3] * ratio);
        let w = (1.0 - self.alpha) * a_ds;
        if self.alpha + w >= self.limit {
            return false;
        }
        // The weight of the table's premultiplied colour.
        let weight = if a > MIN_ALPHA {
            (1.0 - self.alpha) * a_ds / a
        } else {
            (1.0 - self.alpha) * ratio
        };
        for k in 0..3 {
            let c = match light {
                None => e[k],
                Some([f, spec]) => (e[k] * f + spec * a).clamp(0.0, a),
            };
            self.rgb[k] += weight * c;
        }
        self.alpha += w;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(points: &[(f64, [f32; 4])]) -> TransferFunction {
        TransferFunction::from_pairs(points).unwrap()
    }

    /// A ramp with a narrow peak: pieces 0.02 wide over [0, 1].
    fn peaked() -> TransferFunction {
        tf(&[
            (0.0, [0.0, 0.0, 1.0, 0.05]),
            (0.49, [0.0, 0.0, 1.0, 0.1]),
            (0.51, [1.0, 0.9, 0.0, 0.9]),
            (0.53, [0.0, 0.0, 1.0, 0.1]),
            (1.0, [1.0, 0.0, 0.0, 0.5]),
        ])
    }

    #[test]
    fn the_axis_puts_cells_where_the_function_changes() {
        let t = peaked();
        let (axis, n) = axis_for(&t);
        assert_eq!(axis.len(), 4);
        // Every point is a grid line, and the entries there hold its value.
        let values = axis_values(&axis, n, 1.0);
        assert_eq!(values.len(), n);
        for p in t.points() {
            let x = axis_coordinate(&axis, p.value, n);
            assert!((x - x.round()).abs() < 1e-9, "{} at {x}", p.value);
            assert!((values[x.round() as usize] - p.value).abs() < 1e-12);
        }
        // The 0.02-wide peak pieces get far more cells per unit value than the ramps.
        assert!(axis[1].per_value > 10.0 * axis[0].per_value, "{axis:?}");
        assert!(
            (TABLE_CELLS - 4..=TABLE_CELLS + 4).contains(&(n - 1)),
            "{n}"
        );
        // Monotone, clamped to the domain.
        let mut last = -1.0;
        for i in 0..=1000 {
            let x = axis_coordinate(&axis, -0.1 + 1.2 * i as f64 / 1000.0, n);
            assert!(x >= last && (0.0..=(n - 1) as f64).contains(&x));
            last = x;
        }
    }

    #[test]
    fn a_function_of_many_points_keeps_the_table_small() {
        // 5000 pieces: more than cells; the axis turns uniform and the table stays 513 wide.
        let points: Vec<(f64, [f32; 4])> = (0..=5000)
            .map(|i| {
                (
                    i as f64,
                    [(i % 2) as f32, 0.5, 0.5, 0.1 + 0.8 * (i % 3) as f32 / 2.0],
                )
            })
            .collect();
        let t = tf(&points);
        let (axis, n) = axis_for(&t);
        assert_eq!((axis.len(), n), (1, TABLE_CELLS + 1));
        assert_eq!(axis_coordinate(&axis, 5000.0, n), TABLE_CELLS as f64);
        assert_eq!(axis_values(&axis, n, 5000.0).len(), n);
    }

    #[test]
    fn a_constant_scalar_integrates_in_closed_form() {
        // s0 = s1 on an entry: 1 - (1 - a)^(d / l), the colour at s times that.
        let t = peaked();
        let p = PreIntegrated::build(&t, 0.016, 0.008, 21, 2);
        let values = axis_values(&p.axis, p.n, p.hi);
        for i in [0, 37, 100, 102, 200, p.n - 1] {
            let s = values[i];
            let c = t.eval(s);
            let a = 1.0 - (1.0 - c[3] as f64).powf(0.016 / 0.008);
            let e = p.lookup(s, s);
            assert!(
                (opacity(e[3]) - a).abs() < 1e-6,
                "alpha at {s}: {e:?} vs {a}"
            );
            for k in 0..3 {
                assert!((e[k] - c[k] as f64 * a).abs() < 1e-6, "rgb[{k}] at {s}");
            }
        }
    }

    #[test]
    fn lookups_match_fine_supersampling_between_entries() {
        // Off the entries (bilinear) against 4096 sub-steps of the same rule. The bilinear
        // error is h^2 / 8 (|f_ss| + |f_tt|): in the peak's pieces cells h < 0.0003 (the
        // axis), and across a piece the colour times the opacity is quadratic with |(c a)''|
        // <= 2 |c'| |a'| = 2 * 50 * 40, so below 1e-4; on the ramps (cells of 0.002,
        // curvature from the attenuation only) less. Bounded here by 0.005, the mean by 1e-4.
        let t = peaked();
        let d = 0.008;
        let p = PreIntegrated::build(&t, d, 0.008, 21, 2);
        let mut worst = 0.0f64;
        let mut sum = 0.0;
        let mut count = 0;
        for a in 0..40 {
            for b in 0..40 {
                let (s0, s1) = (0.0123 + a as f64 * 0.0247, 0.0071 + b as f64 * 0.0249);
                let mut acc = Accum::new(1.0);
                for k in 1..=4096 {
                    let f = k as f64 / 4096.0;
                    acc.add(t.eval(s0 + (s1 - s0) * f), None, d / 4096.0, 0.008);
                }
                let e = p.lookup(s0, s1);
                let err = (0..3)
                    .map(|k| (e[k] - acc.rgb[k]).abs())
                    .fold((opacity(e[3]) - acc.alpha).abs(), f64::max);
                worst = worst.max(err);
                sum += err;
                count += 1;
            }
        }
        let mean = sum / count as f64;
        assert!(worst < 0.005, "worst {worst}");
        assert!(mean < 1e-4, "mean {mean}");
    }

    #[test]
    fn a_peak_of_alpha_one_has_a_finite_optical_depth() {
        // Case C's peaks reach alpha 1 at one value. A continuous scalar almost never lands on
        // it: against 20000 point samples offset by an irrational fraction of a sub-step, the
        // table (exact optical depth per sub-step) agrees; point samples on the table's
        // regular values would make every interval across the peak opaque with the peak's
        // colour (0.35 of green for 0.3 -> 0.6, where the integral is 0.03).
        let black = [0.0, 0.0, 0.0, 0.8];
        let t = tf(&[
            (0.0, black),
            (0.49, black),
            (0.5, [0.2, 1.0, 0.2, 1.0]),
            (0.51, black),
            (1.0, black),
        ]);
        let p = PreIntegrated::build(&t, 0.008, 0.008, 21, 2);
        for (s0, s1) in [
            (0.3, 0.6),
            (0.45, 0.55),
            (0.49, 0.51),
            (0.6, 0.3),
            (0.2, 0.7),
        ] {
            let k = 20000;
            let mut acc = Accum::new(1.0);
            for j in 0..k {
                let f = (j as f64 + 0.618_034) / k as f64;
                acc.add(t.eval(s0 + (s1 - s0) * f), None, 0.008 / k as f64, 0.008);
            }
            let e = p.lookup(s0, s1);
            let err = (0..3)
                .map(|c| (e[c] - acc.rgb[c]).abs())
                .fold((opacity(e[3]) - acc.alpha).abs(), f64::max);
            assert!(
                err < 0.01,
                "{s0} -> {s1}: table {e:?}, fine {:?} {}",
                acc.rgb,
                acc.alpha
            );
        }
    }

    #[test]
    fn the_optical_depth_of_a_linear_opacity_is_exact() {
        // alpha from 0 to 1 over [0, 1]: u = 1 - s, integral of -ln u over [0, 1] is 1.
        let t = tf(&[(0.0, [0.0; 4]), (1.0, [1.0; 4])]);
        let d = OpticalDepth::new(&t);
        assert!((d.mean(0.0, 1.0) - 1.0).abs() < 1e-6);
        // Beyond the ends the opacity is constant; a point is the extinction there.
        assert!((d.mean(0.5, 0.5) - 2f64.ln()).abs() < 1e-6);
        let mean = d.mean(-1.0, 0.5);
        let exact = (0.5 + 0.5 * 0.5f64.ln()) / 1.5;
        assert!((mean - exact).abs() < 1e-6, "{mean} vs {exact}");
    }

    #[test]
    fn an_interval_of_the_table_length_composites_as_its_entry() {
        let t = peaked();
        let p = PreIntegrated::build(&t, 0.008, 0.008, 21, 1);
        let e = p.lookup(0.3, 0.7);
        let mut acc = Accum::new(1.0);
        assert!(acc.add_segment(e, None, 0.008, 0.008));
        assert!((acc.alpha - opacity(e[3])).abs() < 1e-12);
        for k in 0..3 {
            assert!((acc.rgb[k] - e[k]).abs() < 1e-12);
        }
        // Two half-length intervals of a constant scalar give the full one.
        let e = p.lookup(0.8, 0.8);
        let mut two = Accum::new(1.0);
        assert!(two.add_segment(e, None, 0.004, 0.008));
        assert!(two.add_segment(e, None, 0.004, 0.008));
        assert!(
            (two.alpha - opacity(e[3])).abs() < 1e-9,
            "{} vs {e:?}",
            two.alpha
        );
        for k in 0..3 {
            assert!((two.rgb[k] - e[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn the_interval_that_would_end_a_ray_is_not_composited_as_a_whole() {
        let t = tf(&[(0.0, [0.2, 0.4, 0.6, 0.9]), (1.0, [0.2, 0.4, 0.6, 0.9])]);
        let p = PreIntegrated::build(&t, 0.008, 0.008, 21, 1);
        let mut acc = Accum::new(0.985);
        // 0.9, then 0.99: the second would reach the limit.
        assert!(acc.add_segment(p.lookup(0.5, 0.5), Some([1.0, 0.0]), 0.008, 0.008));
        let before = acc;
        assert!(!acc.add_segment(p.lookup(0.5, 0.5), Some([1.0, 0.0]), 0.008, 0.008));
        assert_eq!(acc, before);
        assert!((acc.alpha - 0.9).abs() < 1e-6);
        for (k, c) in [0.2, 0.4, 0.6].into_iter().enumerate() {
            assert!((acc.rgb[k] - 0.9 * c).abs() < 1e-6, "{:?}", acc.rgb);
        }
    }
}
