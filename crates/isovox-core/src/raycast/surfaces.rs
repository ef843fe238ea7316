//! Isosurfaces and slices along a ray: where the march meets them between two samples, and how
//! they are drawn. Twin of `shaders/surfaces.wgsl`.
//!
//! A surface is an event between two samples of a segment, never a sample of the volume: the
//! interval is split there, the volume composited up to it, the surface composited over (an
//! isosurface with its opacity, a slice opaque), and the rest of the interval after it.
//!
//! - **Slices** are planes, so where a ray meets one is known exactly: the march moves the sample
//!   that would pass the plane onto it ([`slice_ahead`]) and inverts the geometry there, which
//!   gives the field on the plane exactly; the ray ends at the (opaque) slice.
//! - **Isosurfaces** `rho = v` are found by the sign of `rho - v` at the two ends of an interval
//!   ([`crossing`]) and refined on the spline: each probe inside the bracket is a Newton inversion
//!   at its ray point (no frustum stop) and an evaluation of the field and its gradient; the
//!   probe is Newton's step in the ray parameter from the bracket's better end wherever it lands
//!   inside the bracket (half the tolerance off its ends), else the bracket's midpoint
//!   ([`decide`]). A bracket is done once it is narrower than [`surface_tolerance`], or
//!   once Newton from one of its ends predicts the root within that tolerance.
//! - **Two roots within one step** leave no sign change. An interval can hide such a pair only
//!   where the field's Bezier control values on the element of one of its ends straddle `v`
//!   (convex hull, [`element_field_bounds`]) and the field turns towards `v` and back (`(rho - v)`
//!   decreasing in magnitude at the start, increasing at the end) steeply enough to reach it
//!   ([`turns_towards`]); there the interval is bisected towards the turning point until a sign
//!   change appears, the dip can no longer reach `v`, or the interval is narrower than the
//!   tolerance. A field that turns more than once inside one step can still hide a pair.
//!
//! The shading of both is a headlight, two-sided ([`super::light_of`]), with the scene's shading
//! coefficients or the default ones: an isosurface's normal is the field's exact world gradient
//! `J^-T grad_u rho`, a slice's the plane's.

use crate::model::Model;
use crate::scene::{MAX_ISOSURFACES, MAX_SLICES, RenderSettings, Shading};
use glam::DVec3;

/// An isosurface as the ray-caster draws it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IsoSurface {
    pub value: f64,
    /// Linear RGB; `None`: the transfer function's colour at `value`.
    pub color: Option<[f32; 3]>,
    pub opacity: f64,
}

/// A frame's isosurfaces and slices (`slices[k] = [n.x, n.y, n.z, c]`: the plane `dot(n, x) =
/// c`, `n` unit, world coordinates).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Surfaces {
    pub iso: [IsoSurface; MAX_ISOSURFACES],
    pub iso_count: u32,
    pub slices: [[f64; 4]; MAX_SLICES],
    pub slice_count: u32,
    /// The coefficients they are lit with: the scene's shading, or the default.
    pub shading: Shading,
}

impl Surfaces {
    /// The first [`MAX_ISOSURFACES`] isosurfaces and [`MAX_SLICES`] slices of `r` (validated
    /// scenes have no more).
    pub fn new(r: &RenderSettings) -> Self {
        let mut s = Self {
            shading: r.shading.unwrap_or_default(),
            ..Self::default()
        };
        for (dst, iso) in s.iso.iter_mut().zip(&r.isosurfaces) {
            *dst = IsoSurface {
                value: iso.value,
                color: iso.color,
                opacity: iso.opacity.clamp(0.0, 1.0) as f64,
            };
            s.iso_count += 1;
        }
        for (dst, sl) in s.slices.iter_mut().zip(&r.slices) {
            let (n, c) = sl.unit();
            *dst = [n.x, n.y, n.z, c];
            s.slice_count += 1;
        }
        s
    }

    /// No isosurface and no slice: the march is the volume's alone.
    pub fn is_empty(&self) -> bool {
        self.iso_count == 0 && self.slice_count == 0
    }

    /// The isosurfaces in use.
    pub fn isosurfaces(&self) -> &[IsoSurface] {
        &self.iso[..self.iso_count as usize]
    }
}

/// Where a ray met an isosurface: its distance from the eye, the field's world gradient there
/// (the surface's normal, unnormalised) and which isosurface it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    pub lambda: f64,
    pub normal: DVec3,
    pub iso: usize,
}

/// What the refinement knows of one point of the ray: its distance `t` along the segment from
/// the segment's (clipped) start, its point, the field, its world gradient and derivative along
/// the ray, the sample's lighting, the parameter and block Newton found, and the source it
/// sampled (`level`: 0 the spline, `l >= 1` grid level `l - 1`; a probe samples the source of
/// the sample that ends its interval).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    pub t: f64,
    pub x: DVec3,
    pub s: f64,
    pub grad: DVec3,
    pub slope: f64,
    pub light: [f64; 2],
    pub param: [f64; 3],
    pub block: usize,
    pub level: u32,
}

/// Whether the field crosses `v` from `sa` (excluded: a root at the start was counted by the
/// interval before) to `sb` (included). Twin of `crossing` in surfaces.wgsl.
pub fn crossing(v: f64, sa: f64, sb: f64) -> bool {
    let (da, db) = (sa - v, sb - v);
    da != 0.0 && da * db <= 0.0
}

/// Whether the field may cross `v` twice between `a` and `b` though it does not change sign: it
/// moves towards `v` at `a` and away from it at `b` (then `rho - v` has a turning point between
/// them), and with one turning point (its derivative monotonic, so bounded by the larger end
/// slope `m`) it can reach `v`: the deepest it can dip is `(|a.s - v| + |b.s - v| - m w) / 2`
/// from `v` over the interval's length `w`. Twin of `turns_towards` in surfaces.wgsl.
pub fn turns_towards(v: f64, a: &Probe, b: &Probe) -> bool {
    let sigma = (a.s - v).signum();
    let m = a.slope.abs().max(b.slope.abs());
    a.s != v
        && sigma * a.slope < 0.0
        && sigma * b.slope > 0.0
        && (a.s - v).abs() + (b.s - v).abs() <= m * (b.t - a.t)
}

/// The ray-parameter tolerance of a refined surface at a point whose pixel-frustum radius is
/// `radius`, `lambda` from the eye: well under the pixel's footprint, and above what f32 can
/// resolve there. Twin of `surface_tolerance` in surfaces.wgsl.
pub fn surface_tolerance(radius: f64, lambda: f64) -> f64 {
    (1e-3 * radius).max(2e-6 * lambda.abs())
}

/// Probes one bracket may take before it is taken as it stands (bisection from a step to f32's
/// resolution takes about 20).
pub const MAX_PROBES: u32 = 32;

/// The next move of the refinement of the interval from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// Nothing (more) lies between `a` and `b`: composite the volume from one to the other.
    Volume,
    /// Isosurface `iso` lies at `t`: composite the volume up to it, then the surface.
    Surface { iso: usize, t: f64 },
    /// Probe the ray at `t` and decide again.
    Probe { t: f64 },
}

/// The next move between `a` and `b` ([`Step`]): the first isosurface whose value the field
/// crosses (by the linear estimate), refined; else a possible pair of roots
/// ([`turns_towards`]) where `may_hold(v)` (the element bounds) says the interval can hold `v`,
/// bisected; else the volume. `tol`: [`surface_tolerance`]. Twin of `decide` in surfaces.wgsl.
pub fn decide(
    iso: &[IsoSurface],
    a: &Probe,
    b: &Probe,
    tol: f64,
    mut may_hold: impl FnMut(f64) -> bool,
) -> Step {
    let w = b.t - a.t;
    // The first crossing by the linear estimate.
    let mut first: Option<(usize, f64)> = None;
    for (k, s) in iso.iter().enumerate() {
        if crossing(s.value, a.s, b.s) {
            let t = a.t + (s.value - a.s) / (b.s - a.s) * w;
            if first.is_none_or(|(_, t0)| t < t0) {
                first = Some((k, t));
            }
        }
    }
    if let Some((k, t_lin)) = first {
        let v = iso[k].value;
        if w <= tol {
            return Step::Surface { iso: k, t: t_lin };
        }
        // Newton from an end that is within the tolerance of the root.
        for e in [a, b] {
            let t = e.t - (e.s - v) / e.slope;
            if (e.s - v).abs() <= e.slope.abs() * tol && t >= a.t && t <= b.t {
                return Step::Surface { iso: k, t };
            }
        }
        // Newton from the end nearer the value, safeguarded by bisection.
        let e = if (a.s - v).abs() <= (b.s - v).abs() {
            a
        } else {
            b
        };
        let t = e.t - (e.s - v) / e.slope;
        let inside = t > a.t && t < b.t;
        // Half the tolerance off the ends (w > tol): each probe shrinks the bracket.
        return Step::Probe {
            t: if inside {
                t.clamp(a.t + 0.5 * tol, b.t - 0.5 * tol)
            } else {
                a.t + 0.5 * w
            },
        };
    }
    if w > tol
        && iso
            .iter()
            .any(|s| turns_towards(s.value, a, b) && may_hold(s.value))
    {
        return Step::Probe { t: a.t + 0.5 * w };
    }
    Step::Volume
}

/// The interval from `a` to `c` at `t` as the volume sees it: scalar, lighting, slope and
/// point interpolated linearly. Twin of `volume_point` in surfaces.wgsl.
pub fn volume_point(a: &Probe, c: &Probe, t: f64) -> Probe {
    let w = c.t - a.t;
    let f = if w > 0.0 {
        ((t - a.t) / w).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |x: f64, y: f64| x + f * (y - x);
    Probe {
        t,
        x: a.x + f * (c.x - a.x),
        s: lerp(a.s, c.s),
        slope: lerp(a.slope, c.slope),
        light: [lerp(a.light[0], c.light[0]), lerp(a.light[1], c.light[1])],
        ..*a
    }
}

/// The point of isosurface value `v` at `t` between `a` and `b`: its point interpolated, its
/// gradient, lighting, parameter and block those of the nearer end. Twin of `surface_point` in
/// surfaces.wgsl.
pub fn surface_point(a: &Probe, b: &Probe, t: f64, v: f64) -> Probe {
    let w = b.t - a.t;
    let f = if w > 0.0 {
        ((t - a.t) / w).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let near = if f < 0.5 { a } else { b };
    Probe {
        t,
        x: a.x + f * (b.x - a.x),
        s: v,
        ..*near
    }
}

/// The first slice the ray `eye + lambda dir` meets with `lambda` in `(l0, l1]` (`[l0, l1]`
/// where `closed`), as `(lambda, k)`; the sample moves onto it clamped to the interval. Both
/// ends take the slack of the hits' accuracy (Newton's tolerance `tol`, at least f32's at
/// `l1`): a slice on a boundary face (the end of a bar, an interface) then lies in the segment
/// that face ends, whichever way the hit's rounding went. Twin of `slice_ahead` in
/// surfaces.wgsl.
pub fn slice_ahead(
    surfaces: &Surfaces,
    eye: DVec3,
    dir: DVec3,
    (l0, l1): (f64, f64),
    closed: bool,
    tol: f64,
) -> Option<(f64, usize)> {
    let eps = tol.max(2e-6 * l1.abs());
    let mut best: Option<(f64, usize)> = None;
    for (k, p) in surfaces.slices[..surfaces.slice_count as usize]
        .iter()
        .enumerate()
    {
        let n = DVec3::new(p[0], p[1], p[2]);
        let den = n.dot(dir);
        if den == 0.0 {
            continue;
        }
        let l = (p[3] - n.dot(eye)) / den;
        let after = if closed { l >= l0 - eps } else { l > l0 };
        if after && l <= l1 + eps && best.is_none_or(|(b, _)| l < b) {
            best = Some((l, k));
        }
    }
    best
}

/// The lit colour of a surface of colour `rgb` with normal `normal` seen along `dir`. Twin of
/// `surface_color` in surfaces.wgsl.
pub fn surface_color(sh: &Shading, rgb: [f32; 3], normal: DVec3, dir: DVec3) -> [f64; 3] {
    let [f, spec] = super::light_of(sh, normal, dir);
    rgb.map(|c| (c as f64 * f + spec).clamp(0.0, 1.0))
}

/// The range of the Bezier control values of the shown field on the element of `block` that
/// holds `uvw` (convex hull: the field takes no value outside it there). A block without a field
/// shows its normalised parameter w, whose range on the element is its w-interval's; a derived
/// field is unbounded. Twin of
/// `element_field_bounds` in surfaces.wgsl.
pub fn element_field_bounds(model: &Model, block: usize, uvw: [f64; 3]) -> (f64, f64) {
    if model.derived.is_some() {
        // No control values bound a derived field.
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let b = &model.blocks[block];
    let Some(bz) = b.field.as_ref().and_then(|f| f.bezier()) else {
        let (lo, hi) = b.geometry.domain()[2];
        let bz = b.geometry.bezier();
        let (w0, w1) = match bz {
            Some(bz) => {
                let e = bz.find_element(2, uvw[2].clamp(lo, hi));
                (bz.breaks[2][e], bz.breaks[2][e + 1])
            }
            None => (lo, hi),
        };
        return ((w0 - lo) / (hi - lo), (w1 - lo) / (hi - lo));
    };
    let dom = b.geometry.domain();
    let e = [0, 1, 2].map(|d| bz.find_element(d, uvw[d].clamp(dom[d].0, dom[d].1)));
    let n = bz.elements();
    let per = bz.per_element();
    let first = (e[0] + n[0] * (e[1] + n[1] * e[2])) * per;
    bz.hom[first..first + per]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            let v = h[0] / h[3];
            (lo.min(v), hi.max(v))
        })
}
