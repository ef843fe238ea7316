//! The march along a ray's segments, front to back (the direct method; the grid methods in
//! [`super::grid_march`]): every ideal sample `g_i = g_in + i ds` of a segment (eq. 3.1) is
//! inverted by Newton from the seed the previous sample predicted, stopping at the iteration
//! cap, the tolerance, or (interactive) once `phi(p_i)` lies inside the pixel frustum; the
//! scalar there is classified by the transfer function and composited over the real distance
//! between the approximated sample points; the out intersection's scalar ends the segment.

use super::clip::clip_span;
use super::composite::Accum;
use super::interval::{Compositor, composite_isosurfaces, composite_slice, probe_at};
use super::shading::{light_of, world_gradient};
use super::surfaces::{Probe, SurfaceHit, slice_ahead};
use super::{MarchSettings, View};
use crate::empty_space::EmptyBricks;
use crate::intersect::{
    Hit, IntersectOptions, PatchSet, Segment, StartPoint, intersect_ray, pair_segments,
};
use crate::inversion::InversionOptions;
use crate::model::Model;
use crate::preintegration::PreIntegrated;
use crate::scene::{ScalarInterpolation, TransferFunction};
use crate::topology::Topology;
use crate::volume::Face;
use crate::voxel::shown_field;
use glam::DVec3;

/// What a sample gives the compositing: the field value, its lighting (`[1, 0]`, unlit, without
/// shading), the field's derivative along the ray (where the gradient was evaluated, else 0) and
/// its world gradient (isosurfaces: their normal; else zero where not evaluated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FieldSample {
    pub(super) s: f64,
    pub(super) light: [f64; 2],
    pub(super) slope: f64,
    pub(super) grad: DVec3,
}

/// The spline sample at parameter `p` of `block`: the gradient only where shading, Hermite
/// interpolation or isosurfaces need it, through the map's Jacobian `jac` (Newton's, where a
/// Newton run gave the sample; `None`: the Jacobian at `p`).
pub(super) fn field_sample(
    model: &Model,
    block: usize,
    p: [f64; 3],
    jac: Option<glam::DMat3>,
    dir: DVec3,
    set: &MarchSettings,
) -> FieldSample {
    let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
    if set.shading.is_none() && !hermite && set.surfaces.iso_count == 0 {
        return FieldSample {
            s: shown_field(model, block, p),
            light: [1.0, 0.0],
            slope: 0.0,
            grad: DVec3::ZERO,
        };
    }
    let (s, g) = crate::voxel::shown_field_gradient(model, block, p);
    let j = jac.unwrap_or_else(|| model.blocks[block].geometry.point_jacobian(p).1);
    let grad = world_gradient(j, g);
    let slope = grad.dot(dir);
    FieldSample {
        s,
        light: set
            .shading
            .map_or([1.0, 0.0], |sh| light_of(&sh, grad, dir)),
        // A singular Jacobian's overflow: no slope rather than a non-finite scalar.
        slope: if slope.is_finite() { slope } else { 0.0 },
        grad,
    }
}

/// Newton iterations for a sample at a cut face (a segment's in point moved onto a clipping
/// plane): from the boundary's parameter, with no frustum stop (as after grid samples, thesis
/// 5.2.1).
pub const CUT_NEWTON_ITERS: u32 = 16;

/// Per-ray statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Samples taken (spline evaluations of rho, intersections included).
    pub samples: u32,
    /// Samples taken from the spline model (for the hybrid ratio; all of them for `direct`).
    pub spline_samples: u32,
    /// Samples taken from the voxel grid.
    pub grid_samples: u32,
    /// The coarsest level a grid sample came from (0: none; `l >= 1`: grid mip `l - 1`).
    pub max_level: u32,
    /// The ray hit `max_samples`.
    pub capped: bool,
    /// Hits that could not be paired.
    pub unpaired: u32,
}

/// What Newton gives one ray sample: the parameter whose field the sample shows, the sample's
/// point (the ideal point `g` where the parameter was refined onto it, else `phi` of Newton's
/// last iterate, whose distance to `g` Newton verified), and the seed for the next sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSample {
    pub field: [f64; 3],
    pub point: DVec3,
    /// The Jacobian at Newton's last iterate (the sample's world gradient uses it).
    pub jac: glam::DMat3,
    pub next_seed: [f64; 3],
    /// Newton reached its tolerance (or the frustum).
    pub converged: bool,
    /// `|g - phi|` at Newton's last iterate.
    pub distance: f64,
    /// The unclamped Newton step from the last iterate towards `g`, `J^-1 (g - phi)` (zero where
    /// the Jacobian is singular): which way a sample stopped on a face was going.
    pub step: [f64; 3],
}

/// Newton for one ray sample: from `seed`, towards `g`, with the direct method's three stops
/// (cap, tolerance, and `phi(p)` inside the pixel frustum: within its radius `frustum` of the
/// ideal point; 0 disables it). It is [`crate::inversion::invert`] (damped, clamped, 4 halvings)
/// with the larger of the two distances as its tolerance. Where the frustum stop is on
/// (`frustum > 0`) and Newton converged, one unchecked step more, [`crate::inversion::refine`]:
/// the field is read within O(radius^2) of `g` rather than anywhere in the pixel's cross-section,
/// and the next sample, `ahead` further on, is seeded where the step predicts it (one 3x3 solve
/// each; march.wgsl: the same rule). Otherwise both are Newton's parameter.
#[allow(clippy::too_many_arguments)]
pub fn sample_newton(
    model: &Model,
    block: usize,
    g: DVec3,
    seed: [f64; 3],
    iters: u32,
    tol: f64,
    frustum: f64,
    ahead: DVec3,
) -> NewtonSample {
    let vol = &model.blocks[block].geometry;
    let stop = tol.max(frustum);
    let opts = InversionOptions {
        max_iters: iters,
        tol: stop,
        max_halvings: 4,
        stop_at_stationary: true,
    };
    let inv = crate::inversion::invert(vol, g, seed, &opts);
    let converged = inv.status == crate::inversion::InversionStatus::Inside;
    // Refined, the sample is g's: its field and its interval's end (Newton's point may lag up
    // to the radius behind: a whole step where the seed is a step away and the radius larger).
    let (field, point, next_seed) = if frustum > 0.0 && converged {
        let (field, next_seed) = crate::inversion::refine(vol, g, ahead, &inv);
        (field, g, next_seed)
    } else {
        (inv.uvw, inv.point, inv.uvw)
    };
    let step = inv.jac.inverse() * (g - inv.point);
    NewtonSample {
        field,
        point,
        jac: inv.jac,
        next_seed,
        converged,
        distance: inv.distance,
        step: if step.is_finite() {
            step.to_array()
        } else {
            [0.0; 3]
        },
    }
}

/// Interfaces a sample may cross from the previous one: a step over a corner shared by eight
/// blocks crosses three, a jump over empty space or onto a clipping plane many (the sample walks
/// block by block along the segment).
pub const MAX_CROSSINGS: u32 = 64;

/// The interface face of `block` that the sample's parameter `uvw` lies on and that the sample
/// left through, if any. Newton clamps to the domain, so a sample of a point beyond an interface
/// stops on it: unconverged, or converged within the pixel frustum of a point just across (and
/// then refined onto the face). At an edge or corner `uvw` lies on several faces; the sample left
/// through the one its unclamped Newton step `step` ([`NewtonSample::step`]) leaves most steeply, relative to the domain's extent (ties: the lowest-numbered), never
/// back through the face it came in by (`entered`): at the edge of four blocks the lowest face
/// alone would hand the sample back and forth between two of them. A face the step does not
/// leave is no exit (the point is on it or inside), nor is a boundary face.
pub fn exit_face(
    model: &Model,
    topology: &Topology,
    block: usize,
    uvw: [f64; 3],
    step: [f64; 3],
    entered: Option<Face>,
) -> Option<Face> {
    let dom = model.blocks[block].geometry.domain();
    let mut exit = None;
    let mut steepest = 0.0;
    for f in Face::ALL {
        let (lo, hi) = dom[f.axis()];
        let (at, outward) = if f.is_max() {
            (uvw[f.axis()] >= hi, step[f.axis()])
        } else {
            (uvw[f.axis()] <= lo, -step[f.axis()])
        };
        let outward = outward / (hi - lo);
        if at
            && Some(f) != entered
            && outward > steepest
            && topology.neighbour(block as u32, f).is_some()
        {
            exit = Some(f);
            steepest = outward;
        }
    }
    exit
}

/// [`sample_newton`] in the union of a conforming component's blocks: where the sample ends on
/// an interface face ([`exit_face`]), it is handed over to the neighbour, Newton starting from the
/// face point mapped through the interface ([`Topology::across`]), up to [`MAX_CROSSINGS`] times
/// (a sample that went the wrong way comes back from the neighbour's face point, a seed on the
/// interface). `block` is left at the block the sample was taken in. Without a topology (`None`:
/// per-block segments) it is `sample_newton`. march.wgsl: the same rule, each crossing one more
/// turn of the march loop for the same sample.
#[allow(clippy::too_many_arguments)]
pub fn sample_across(
    model: &Model,
    topology: Option<&Topology>,
    block: &mut usize,
    g: DVec3,
    seed: [f64; 3],
    iters: u32,
    tol: f64,
    frustum: f64,
    ahead: DVec3,
) -> NewtonSample {
    let mut ns = sample_newton(model, *block, g, seed, iters, tol, frustum, ahead);
    let Some(topo) = topology else {
        return ns;
    };
    let mut entered = None;
    for _ in 0..MAX_CROSSINGS {
        let Some(face) = exit_face(model, topo, *block, ns.field, ns.step, entered) else {
            break;
        };
        let Some((next, uvw)) = topo.across(model, *block as u32, face, ns.field) else {
            break;
        };
        entered = topo.neighbour(*block as u32, face).map(|(o, _)| o.face);
        *block = next as usize;
        ns = sample_newton(model, *block, g, uvw, iters, tol, frustum, ahead);
    }
    ns
}

/// Marches one segment of `block` and composites it into `acc`.
pub fn march_segment(
    model: &Model,
    tf: &TransferFunction,
    view: &View,
    dir: DVec3,
    seg: &Segment,
    topology: Option<&Topology>,
    set: &MarchSettings,
    skip: Option<&EmptyBricks>,
    pre: Option<&PreIntegrated>,
    acc: &mut Accum,
    stats: &mut RayStats,
) {
    // The block the march is in: the segment's in block, handed over across interfaces.
    let mut b = seg.block as usize;
    let b_out = seg.block_out as usize;
    // The part of the segment the clipping planes keep; a cut face starts (or ends) it with a
    // Newton sample on the plane.
    let clip = set.clip.interval(view.eye, dir);
    let (l_in, l_out) = clip_span(seg.lambda_in, seg.lambda_out, clip);
    if l_in > l_out || l_in.is_nan() || l_out.is_nan() {
        return;
    }
    let (cut_in, cut_out) = (l_in > seg.lambda_in, l_out < seg.lambda_out);
    let length = l_out - l_in;
    let g_in = view.eye + l_in * dir;
    // `p`: the in point's parameter (the field there); `seed`: the first Newton run's.
    let (mut p, mut x_prev, seed) = if cut_in {
        // A cut face: Newton from the boundary's parameter onto the plane.
        let ns = sample_across(
            model,
            topology,
            &mut b,
            g_in,
            seg.uvw_in,
            CUT_NEWTON_ITERS,
            set.newton_tol,
            0.0,
            DVec3::ZERO,
        );
        (ns.field, ns.point, ns.field)
    } else if set.frustum_stop {
        // The in point: no iteration (its parameter is the boundary's, its point the hit);
        // Newton's step from it seeds the first sample inside (march.wgsl: the same run with
        // 0 iterations).
        let ns = sample_newton(
            model,
            b,
            g_in,
            seg.uvw_in,
            0,
            set.newton_tol,
            view.pixel_radius(g_in),
            set.step * dir,
        );
        (seg.uvw_in, g_in, ns.next_seed)
    } else {
        let geo = &model.blocks[b].geometry;
        (seg.uvw_in, geo.point(seg.uvw_in), seg.uvw_in)
    };
    let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
    // Adaptive supersampling's sub-step, once per segment (0: the fixed count).
    let delta = if set.adaptive_supersampling {
        tf.feature_size()
    } else {
        0.0
    };
    let mut prev = field_sample(model, b, p, None, dir, set);
    let p_in = p;
    let mut cur_param = p;
    p = seed;
    stats.samples += 1;
    stats.spline_samples += 1;
    // Empty-space skipping: the next lattice index after sample i at g (empty_space.wgsl: the same
    // rule, `skip_target`).
    let skip = skip.filter(|_| set.empty_space_skipping && !hermite);
    // Pre-integration: one table lookup per interval (march.wgsl: `PRE_INTEGRATED`); the
    // interval where the ray stops is supersampled (adaptive), so that the sub-step that
    // reaches the limit takes the transparency left, as in every row.
    let pre = pre.filter(|_| set.pre_integrated());
    let delta = if pre.is_some() {
        tf.feature_size()
    } else {
        delta
    };
    let radius = |x: DVec3| view.pixel_radius(x);
    let frustum: Option<&dyn Fn(DVec3) -> f64> = if set.frustum_stop {
        Some(&radius)
    } else {
        None
    };
    let next = |i: u32, g: DVec3| match skip {
        Some(eb) => eb
            .skip_target(
                g,
                view.eye,
                dir,
                l_in,
                length,
                set.step,
                i,
                set.newton_tol,
                true,
                frustum,
            )
            .max(i + 1),
        None => i + 1,
    };
    let comp = Compositor::new(model, tf, set, pre, delta);
    // Isosurfaces and slices: the previous sample as the refinement sees it (its distance from
    // the segment's start, its parameter and block).
    let surfaces = &set.surfaces;
    let mut a = Probe {
        t: 0.0,
        x: x_prev,
        s: prev.s,
        grad: prev.grad,
        slope: prev.slope,
        light: prev.light,
        param: p_in,
        block: b,
        level: 0,
    };
    let mut i = next(0, g_in);
    loop {
        if acc.alpha >= set.early_alpha {
            return;
        }
        let along = i as f64 * set.step;
        let mut last = along >= length;
        let mut t = along.min(length);
        // A slice before this sample: the sample moves onto it (the ray ends there).
        let slice = if surfaces.slice_count > 0 {
            slice_ahead(
                surfaces,
                view.eye,
                dir,
                (l_in + a.t, l_in + t),
                a.t == 0.0,
                set.newton_tol,
            )
        } else {
            None
        };
        if let Some((l, _)) = slice {
            t = (l - l_in).clamp(a.t, t);
            last = false;
        }
        let g = g_in + t * dir;
        let (x, cur) = if last && !cut_out {
            // The out point: the hit (interactive; march.wgsl alike), or phi of its parameter.
            let x = if set.frustum_stop {
                g
            } else {
                model.blocks[b_out].geometry.point(seg.uvw_out)
            };
            b = b_out;
            p = seg.uvw_out;
            (x, field_sample(model, b_out, seg.uvw_out, None, dir, set))
        } else {
            // On a slice, the field exactly there (no frustum stop, as at a cut face).
            let (iters, frustum) = match slice {
                Some(_) => (CUT_NEWTON_ITERS, 0.0),
                None if set.frustum_stop => (set.newton_iters, view.pixel_radius(g)),
                None => (set.newton_iters, 0.0),
            };
            let ns = sample_across(
                model,
                topology,
                &mut b,
                g,
                p,
                iters,
                set.newton_tol,
                frustum,
                set.step * dir,
            );
            p = ns.next_seed;
            cur_param = ns.field;
            (
                ns.point,
                field_sample(model, b, ns.field, Some(ns.jac), dir, set),
            )
        };
        stats.samples += 1;
        stats.spline_samples += 1;
        let c = Probe {
            t,
            x,
            s: cur.s,
            grad: cur.grad,
            slope: cur.slope,
            light: cur.light,
            param: if last && !cut_out {
                seg.uvw_out
            } else {
                cur_param
            },
            block: b,
            level: 0,
        };
        if surfaces.iso_count > 0 {
            let mut probe = |t: f64, stats: &mut RayStats| {
                stats.samples += 1;
                stats.spline_samples += 1;
                probe_at(model, topology, g_in, dir, t, &c, set)
            };
            composite_isosurfaces(&comp, view, l_in, dir, a, c, acc, &mut probe, stats);
        } else {
            comp.interval(acc, &prev, &cur, (x - x_prev).length());
        }
        if let Some((_, k)) = slice {
            composite_slice(acc, surfaces, tf, k, cur.s, dir);
            return;
        }
        if last {
            return;
        }
        if stats.samples >= set.max_samples {
            stats.capped = true;
            return;
        }
        x_prev = x;
        prev = cur;
        a = c;
        i = next(i, g);
    }
}

/// Renders one pixel with the direct method (f64): its colour over `background` and statistics.
#[allow(clippy::too_many_arguments)]
pub fn render_pixel(
    model: &Model,
    patches: &PatchSet,
    tf: &TransferFunction,
    view: &View,
    px: u32,
    py: u32,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    background: [f32; 4],
    starts: &[StartPoint],
    skip: Option<&EmptyBricks>,
    pre: Option<&PreIntegrated>,
    scratch: &mut (Vec<Hit>, Vec<Segment>),
) -> ([f32; 4], RayStats) {
    let (acc, stats) = march_pixel(
        model, patches, tf, view, px, py, set, iopts, starts, skip, pre, scratch,
    );
    (acc.over(background), stats)
}

/// The first isosurface the direct method (f64) meets at pixel `(px, py)`, if any: where the
/// rendered surface lies, for tests against a closed form.
#[allow(clippy::too_many_arguments)]
pub fn first_isosurface(
    model: &Model,
    patches: &PatchSet,
    tf: &TransferFunction,
    view: &View,
    px: u32,
    py: u32,
    set: &MarchSettings,
    iopts: &IntersectOptions,
) -> Option<SurfaceHit> {
    let starts = crate::intersect::start_points(model, view.eye);
    let mut scratch = (Vec::new(), Vec::new());
    let (acc, _) = march_pixel(
        model,
        patches,
        tf,
        view,
        px,
        py,
        set,
        iopts,
        &starts,
        None,
        None,
        &mut scratch,
    );
    acc.first_surface
}

/// The accumulation of one pixel's ray and its statistics.
#[allow(clippy::too_many_arguments)]
fn march_pixel(
    model: &Model,
    patches: &PatchSet,
    tf: &TransferFunction,
    view: &View,
    px: u32,
    py: u32,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    starts: &[StartPoint],
    skip: Option<&EmptyBricks>,
    pre: Option<&PreIntegrated>,
    scratch: &mut (Vec<Hit>, Vec<Segment>),
) -> (Accum, RayStats) {
    let (origin, dir) = view.ray(px, py);
    let (hits, segs) = scratch;
    hits.clear();
    segs.clear();
    intersect_ray(patches, origin, dir, iopts, starts, hits);
    let topology = patches.boundary_only(iopts).then_some(&patches.topology);
    let pair = pair_segments(hits, segs);
    let mut stats = RayStats {
        unpaired: pair.unpaired,
        ..Default::default()
    };
    let mut acc = Accum::new(set.early_alpha);
    for seg in segs.iter() {
        if acc.alpha >= set.early_alpha || stats.capped {
            break;
        }
        march_segment(
            model, tf, view, dir, seg, topology, set, skip, pre, &mut acc, &mut stats,
        );
    }
    (acc, stats)
}
