//! How both marches composite the interval between two samples (the direct one in
//! [`super::march`], the grid methods' in [`super::grid_march`]): the volume over it (one
//! pre-integrated lookup or sub-steps), the isosurfaces inside it refined by probes, and a slice
//! where the ray ends. march.wgsl: the same moves in its loop.

use super::composite::Accum;
use super::march::{FieldSample, RayStats, field_sample, sample_across};
use super::surfaces::{
    MAX_PROBES, Probe, Step, SurfaceHit, Surfaces, decide, element_field_bounds, surface_color,
    surface_point, surface_tolerance, volume_point,
};
use super::{MarchSettings, View};
use crate::model::Model;
use crate::preintegration::PreIntegrated;
use crate::scene::{ScalarInterpolation, TransferFunction};
use crate::topology::Topology;
use glam::DVec3;

/// Slice `k` where the ray meets it, with the field `s` there: opaque, in the transfer
/// function's colour, lit with the plane's normal. Twin of the slice's `composite_surface` in
/// march.wgsl.
pub(super) fn composite_slice(
    acc: &mut Accum,
    surfaces: &Surfaces,
    tf: &TransferFunction,
    k: usize,
    s: f64,
    dir: DVec3,
) {
    let n = surfaces.slices[k];
    let rgb = tf.eval(s);
    let lit = surface_color(
        &surfaces.shading,
        [rgb[0], rgb[1], rgb[2]],
        DVec3::new(n[0], n[1], n[2]),
        dir,
    );
    acc.add_surface(lit, 1.0);
}

/// How the march composites an interval: the transfer function, the settings, the
/// pre-integrated table where the frame uses one, the adaptive sub-step.
pub(super) struct Compositor<'a> {
    model: &'a Model,
    tf: &'a TransferFunction,
    set: &'a MarchSettings,
    pre: Option<&'a PreIntegrated>,
    delta: f64,
    /// Surfaces over a transparent transfer function: the volume composites nothing.
    transparent_volume: bool,
}

impl<'a> Compositor<'a> {
    /// The compositor of a frame with `tf` and `set`; `pre`: its pre-integrated table where it
    /// uses one; `delta`: the adaptive sub-step (0: the fixed count).
    pub(super) fn new(
        model: &'a Model,
        tf: &'a TransferFunction,
        set: &'a MarchSettings,
        pre: Option<&'a PreIntegrated>,
        delta: f64,
    ) -> Self {
        Compositor {
            model,
            tf,
            set,
            pre,
            delta,
            transparent_volume: !set.surfaces.is_empty() && tf.is_transparent(),
        }
    }

    /// The interval from `prev` to `cur`, `ds` long: one pre-integrated lookup (the interval
    /// where the ray stops supersampled), or sub-steps; nothing where the frame draws surfaces
    /// over a transparent volume (whose sub-steps would add exactly nothing).
    pub(super) fn interval(&self, acc: &mut Accum, prev: &FieldSample, cur: &FieldSample, ds: f64) {
        let set = self.set;
        if self.transparent_volume {
            return;
        }
        let shading = set.shading.is_some();
        let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
        let looked_up = self.pre.is_some_and(|table| {
            acc.add_segment(
                table.lookup(prev.s, cur.s),
                shading.then(|| {
                    let [a, b] = [prev.light, cur.light];
                    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
                }),
                ds,
                table.length,
            )
        });
        if !looked_up {
            acc.add_interval(
                self.tf,
                prev.s,
                cur.s,
                hermite.then_some([prev.slope, cur.slope]),
                shading.then_some([prev.light, cur.light]),
                ds,
                set.supersampling,
                self.delta,
                set.standard_length,
            );
        }
    }

    /// Whether the field's Bezier bounds on the element of `a` or of `b` hold `v`
    /// ([`element_field_bounds`]): an interval without them cannot hold a root. A grid sample has
    /// no such bounds: an interval with one may hold `v`.
    fn may_hold(&self, v: f64, a: &Probe, b: &Probe) -> bool {
        [a, b].iter().any(|p| {
            let (lo, hi) = if p.level == 0 {
                element_field_bounds(self.model, p.block, p.param)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            };
            v >= lo && v <= hi
        })
    }

    /// [`Compositor::interval`] between two probes.
    pub(super) fn between(&self, acc: &mut Accum, a: &Probe, b: &Probe) {
        let fs = |p: &Probe| FieldSample {
            s: p.s,
            light: p.light,
            slope: p.slope,
            grad: p.grad,
        };
        self.interval(acc, &fs(a), &fs(b), (b.x - a.x).length());
    }
}

/// The ray at `t` from the segment's start `g_in` as a refinement probe: Newton to the
/// tolerance with no frustum stop (the sample's iteration cap: the seed is within a step), from
/// the parameter of the sample `c` that ends the interval (across interfaces as a sample).
/// march.wgsl: the same probe, a turn of the march loop.
pub(super) fn probe_at(
    model: &Model,
    topology: Option<&Topology>,
    g_in: DVec3,
    dir: DVec3,
    t: f64,
    c: &Probe,
    set: &MarchSettings,
) -> Probe {
    let g = g_in + t * dir;
    let mut block = c.block;
    let ns = sample_across(
        model,
        topology,
        &mut block,
        g,
        c.param,
        set.newton_iters,
        set.newton_tol,
        0.0,
        DVec3::ZERO,
    );
    let fs = field_sample(model, block, ns.field, Some(ns.jac), dir, set);
    Probe {
        t,
        x: ns.point,
        s: fs.s,
        grad: fs.grad,
        slope: fs.slope,
        light: fs.light,
        param: ns.field,
        block,
        level: 0,
    }
}

/// The interval from the sample `a` to the sample `c` with its isosurfaces: [`decide`] moves
/// the bracket `[a, b]` towards the first surface (or a pair of roots) by probes, and each
/// surface found is composited where it lies, after the volume up to it. The volume is the
/// interval's own, split at the surfaces (its scalar, lighting and point interpolated linearly
/// between `a` and `c` there): probes place surfaces, never change the volume, so an interval
/// without a surface composites as it does without isosurfaces. At most [`MAX_PROBES`] probes an
/// interval. march.wgsl: the same moves, each probe a turn of the march loop.
#[allow(clippy::too_many_arguments)]
pub(super) fn composite_isosurfaces(
    comp: &Compositor,
    view: &View,
    l_in: f64,
    dir: DVec3,
    mut a: Probe,
    c: Probe,
    acc: &mut Accum,
    probe: &mut dyn FnMut(f64, &mut RayStats) -> Probe,
    stats: &mut RayStats,
) {
    let set = comp.set;
    let surfaces = &set.surfaces;
    let iso = surfaces.isosurfaces();
    // Where the volume's compositing stands.
    let start = a;
    let mut vol = a;
    let mut b = c;
    let mut at_end = true;
    let mut probes = 0;
    loop {
        if acc.alpha >= set.early_alpha {
            return;
        }
        let tol = surface_tolerance(view.pixel_radius(a.x), l_in + a.t);
        let step = if probes < MAX_PROBES {
            decide(iso, &a, &b, tol, |v| comp.may_hold(v, &a, &b))
        } else {
            Step::Volume
        };
        match step {
            Step::Volume => {
                if at_end {
                    comp.between(acc, &vol, &c);
                    return;
                }
                a = b;
                b = c;
                at_end = true;
            }
            Step::Surface { iso: k, t } => {
                let e = surface_point(&a, &b, t, iso[k].value);
                let at = volume_point(&start, &c, t);
                comp.between(acc, &vol, &at);
                vol = at;
                let s = &iso[k];
                let rgb = s.color.unwrap_or_else(|| {
                    let c = comp.tf.eval(s.value);
                    [c[0], c[1], c[2]]
                });
                acc.add_surface(
                    surface_color(&surfaces.shading, rgb, e.grad, dir),
                    s.opacity,
                );
                acc.first_surface.get_or_insert(SurfaceHit {
                    lambda: l_in + e.t,
                    normal: e.grad,
                    iso: k,
                });
                a = e;
            }
            Step::Probe { t } => {
                probes += 1;
                let m = probe(t, stats);
                if decide(iso, &a, &m, tol, |v| comp.may_hold(v, &a, &m)) == Step::Volume {
                    a = m;
                } else {
                    b = m;
                    at_end = false;
                }
            }
        }
    }
}
