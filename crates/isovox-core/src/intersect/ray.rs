//! One ray against the sub-patches: slab tests, Newton on the Bezier form, the hit list and
//! its pairing into segments.

use super::*;

/// A ray origin inside a block (the camera inside the model, or on one of its faces): the block
/// and the origin's parameter in it. [`intersect_ray`] adds a start hit at `lambda = near` for
/// each, so that pairing, which assumes rays start outside, opens the block's first segment at
/// the origin; a real hit within `merge_tol` of the origin (the camera on a face) merges with it,
/// so a ray leaving through that face sees nothing of the block and one entering it marches
/// from the face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartPoint {
    pub block: u32,
    pub uvw: [f64; 3],
}

/// The blocks that contain `origin` (f64 inversion, [`crate::model::Locator::containing`]):
/// once per frame, since every pixel ray starts at the eye.
pub fn start_points(model: &Model, origin: DVec3) -> Vec<StartPoint> {
    // An eye outside every block's box (the usual view) needs no locator (its seed grids cost
    // about what the blocks' elements do).
    let size = model.size();
    if !model
        .blocks
        .iter()
        .any(|b| b.bbox().expanded(1e-9 * size).contains(origin))
    {
        return Vec::new();
    }
    crate::model::Locator::new(model)
        .containing(origin)
        .into_iter()
        .map(|l| StartPoint {
            block: l.block as u32,
            uvw: l.uvw,
        })
        .collect()
}

/// The hit that stands for a ray starting inside a block: `cos_theta = f64::MAX` so that it is
/// never the most grazing hit [`pair_segments`] drops while real hits remain.
fn start_hit(start: &StartPoint, key: u32, origin: DVec3, dir: DVec3, near: f64) -> Hit {
    Hit {
        lambda: near,
        block: start.block,
        key,
        face: Face::UMin,
        st: [start.uvw[1], start.uvw[2]],
        uvw: start.uvw,
        point: origin + near * dir,
        cos_theta: f64::MAX,
    }
}

/// Slab test: the interval `[lambda_in, lambda_out]` of the ray inside `b`, or `None`.
pub fn ray_box(b: &Aabb, origin: DVec3, dir: DVec3) -> Option<(f64, f64)> {
    let mut l0 = f64::NEG_INFINITY;
    let mut l1 = f64::INFINITY;
    for a in 0..3 {
        let (o, d, lo, hi) = (origin[a], dir[a], b.min[a], b.max[a]);
        if d == 0.0 {
            if o < lo || o > hi {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo - o) / d, (hi - o) / d);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        l0 = l0.max(ta);
        l1 = l1.min(tb);
    }
    if l0 <= l1 && l1.is_finite() && l0.is_finite() {
        Some((l0, l1))
    } else {
        None
    }
}

/// Ray / sub-patch intersection: slab test on `patch.bbox` (no hit, or the box behind `near`:
/// `None`), then [`newton`] from the sub-patch centre and the middle of the box interval.
/// Accepted only if `st` lies in the sub-patch's own rectangle: closed at `st_lo`, open at
/// `st_hi` except at the face domain's upper end, so that a root on a border shared by two
/// sub-patches belongs to one of them; both ends are widened by [`BORDER_EPS`] of the extent so
/// that rounding cannot make both neighbours reject it (dedup merges a root reported twice).
pub fn intersect_patch(
    patch: &FacePatch,
    origin: DVec3,
    dir: DVec3,
    opts: &IntersectOptions,
) -> Option<(f64, [f64; 2])> {
    let (l_in, l_out) = patch_interval(patch, origin, dir, opts)?;
    let root = newton(
        patch,
        origin,
        dir,
        opts,
        [0.5, 0.5],
        0.5 * (l_in + l_out),
        &mut 0,
    )?;
    owns(patch, root.1).then_some(root)
}

/// The ray interval `[max(lambda_in, near), lambda_out]` inside the patch box and its oriented
/// box, or `None`.
pub fn patch_interval(
    patch: &FacePatch,
    origin: DVec3,
    dir: DVec3,
    opts: &IntersectOptions,
) -> Option<(f64, f64)> {
    let (l_in, l_out) = ray_box(&patch.bbox, origin, dir)?;
    let (o_in, o_out) = patch.obb.ray_interval(origin, dir)?;
    let l_in = l_in.max(o_in).max(opts.near);
    let l_out = l_out.min(o_out);
    (l_out >= l_in).then_some((l_in, l_out))
}

/// The face parameter at local coordinates `ab` in `[0, 1]^2` of the sub-patch.
pub fn patch_point(patch: &FacePatch, ab: [f64; 2]) -> [f64; 2] {
    [
        patch.st_lo[0] + ab[0] * (patch.st_hi[0] - patch.st_lo[0]),
        patch.st_lo[1] + ab[1] * (patch.st_hi[1] - patch.st_lo[1]),
    ]
}

/// The face parameter at local coordinates `ab` in `[0, 1]^2` of the sub-patch's element.
pub fn element_point(patch: &FacePatch, ab: [f64; 2]) -> [f64; 2] {
    [
        patch.element_lo[0] + ab[0] * (patch.element_hi[0] - patch.element_lo[0]),
        patch.element_lo[1] + ab[1] * (patch.element_hi[1] - patch.element_lo[1]),
    ]
}

/// The sub-patch's element coordinates of the face parameter `st` (the inverse of
/// [`element_point`]).
pub fn element_coords(patch: &FacePatch, st: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|d| {
        let ext = (patch.element_hi[d] - patch.element_lo[d]).max(f64::MIN_POSITIVE);
        (st[d] - patch.element_lo[d]) / ext
    })
}

/// Whether the sub-patch owns the face parameter `st` (see [`intersect_patch`]).
pub fn owns(patch: &FacePatch, st: [f64; 2]) -> bool {
    for d in 0..2 {
        let eps = BORDER_EPS * (patch.st_hi[d] - patch.st_lo[d]);
        let below_hi = if patch.at_end[d] {
            st[d] <= patch.st_hi[d] + eps
        } else {
            st[d] < patch.st_hi[d] + eps
        };
        if !(st[d] >= patch.st_lo[d] - eps && below_hi) {
            return false;
        }
    }
    true
}

/// Newton on `F(a, b, lambda) = P(a, b) - (o + lambda d) = 0` over the Bezier form `P` of the
/// sub-patch's element in the element's local coordinates (`J = [P_a | P_b | -d]`), from
/// `(seed, lambda0)` (`seed` in the sub-patch's local coordinates): damped (a step is taken only if
/// `|F|` decreases, else halved up to [`MAX_HALVINGS`] times, then the iteration stops), `(a, b)`
/// clamped to the element `[0, 1]^2` with coordinates frozen at a bound the step points out of (as
/// in [`crate::inversion::invert`]), singular J (grazing ray, collapsed edge) by the least-squares
/// step of [`newton_step`] (never NaN), at most `max_iters` steps plus [`POLISH_ITERS`] after
/// convergence, ended early at a stationary point that is no root
/// ([`IntersectOptions::stop_at_stationary`]). One loop with a single evaluation site, like
/// `invert`, its evaluations added to `evaluations`. Returns `(lambda, st)` (face parameters) if
/// `|F| <= tol` and `lambda >= near`.
///
/// Why the element and not the face spline: one polynomial piece needs no knot search, and the
/// GPU twin evaluates it as straight-line code (on lavapipe the spline evaluation cost a third of
/// the intersection pass). Why the element and not the sub-patch: a tangent seed must reach the
/// second root of a near-tangent pair in a neighbouring sub-patch (clamped to the sub-patch, 4
/// silhouette rays of the twisted bar 1e4 model sizes away lost it in f32). A root in another
/// element is found from that element's sub-patches, as before.
pub fn newton(
    patch: &FacePatch,
    origin: DVec3,
    dir: DVec3,
    opts: &IntersectOptions,
    seed: [f64; 2],
    lambda0: f64,
    evaluations: &mut u32,
) -> Option<(f64, [f64; 2])> {
    let clamp01 = |v: f64| v.clamp(0.0, 1.0);
    let ext = [0, 1].map(|d| (patch.element_hi[d] - patch.element_lo[d]).max(f64::MIN_POSITIVE));
    let local = element_coords(patch, patch_point(patch, seed));
    let mut x = [clamp01(local[0]), clamp01(local[1]), lambda0];
    let mut f = f64::INFINITY;
    let mut tol = opts.tol;
    let mut step = DVec3::ZERO;
    let mut h = 0.0;
    let mut halvings = 0;
    let mut iterations = 0;
    let mut polish = 0;
    loop {
        let cand = [
            clamp01(x[0] + h * step.x),
            clamp01(x[1] + h * step.y),
            x[2] + h * step.z,
        ];
        let e = patch.bez.eval([cand[0], cand[1]]);
        *evaluations += 1;
        let r = origin + cand[2] * dir - e.point; // -F
        let fc = r.length_squared();
        if fc < f {
            x = cand;
            f = fc;
            // The rounding floor in the face parameters `st = element_lo + ab ext` (`S_s = P_a /
            // ext`).
            let st = element_point(patch, [x[0], x[1]]);
            let floor = RESIDUAL_FLOOR_ULPS
                * f64::EPSILON
                * (e.ds.length() / ext[0] * st[0].abs().max(1.0)
                    + e.dt.length() / ext[1] * st[1].abs().max(1.0)
                    + e.point.length());
            tol = opts.tol.max(floor);
            let converged = f.sqrt() <= tol;
            if converged {
                polish += 1;
            }
            if polish > POLISH_ITERS || (!converged && iterations >= opts.max_iters) {
                break;
            }
            iterations += 1;
            let jac = DMat3::from_cols(e.ds, e.dt, -dir);
            let mut free = [true; 3];
            step = newton_step(jac, r, free);
            for _sweep in 0..2 {
                let mut changed = false;
                for d in 0..2 {
                    let at_lo = x[d] <= 0.0 && step[d] < 0.0;
                    let at_hi = x[d] >= 1.0 && step[d] > 0.0;
                    if free[d] && (at_lo || at_hi) {
                        free[d] = false;
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
                step = newton_step(jac, r, free);
            }
            let moves = (jac * step).length();
            let still = moves <= tol.min(crate::inversion::STATIONARY_RATIO * r.length());
            if opts.stop_at_stationary && !converged && still {
                break; // a stationary point that is no root: a miss (`stop_at_stationary`)
            }
            h = 1.0;
            halvings = 0;
        } else {
            halvings += 1;
            if halvings > MAX_HALVINGS || f.sqrt() <= tol {
                break; // stalled; or converged and at rounding level (no halving when polishing)
            }
            h *= 0.5;
        }
    }
    let ok = f.sqrt() <= tol && x[2] >= opts.near && x[2].is_finite();
    ok.then_some((x[2], element_point(patch, [x[0], x[1]])))
}

/// Whether the ray may cross the sub-patch more than once (nearly tangent to it): its angle with
/// the tangent plane at the centre is within the normal cone plus [`CONE_MARGIN`].
pub fn near_tangent(patch: &FacePatch, dir: DVec3) -> bool {
    let lim = patch.cone + CONE_MARGIN;
    if lim >= std::f64::consts::FRAC_PI_2 {
        return true;
    }
    let c = patch.normal.dot(dir).abs() / dir.length();
    c.is_nan() || c <= lim.sin()
}

/// The extra seeds of a nearly tangent sub-patch, in local coordinates: its corners and edge
/// midpoints (the centre is the first seed). A ray nearly tangent to a curved patch crosses it
/// twice (or more, on a saddle) at nearby points; Newton converges to the root on the seed's
/// side of the fold, so the seeds must surround it.
pub const TANGENT_SEEDS: [[f64; 2]; 8] = [
    [0.0, 0.0],
    [0.5, 0.0],
    [1.0, 0.0],
    [0.0, 0.5],
    [1.0, 0.5],
    [0.0, 1.0],
    [0.5, 1.0],
    [1.0, 1.0],
];

fn make_hit(patch: &FacePatch, key: u32, lambda: f64, st: [f64; 2], dir: DVec3) -> Hit {
    let f = patch.face;
    let e = patch.bez.eval(element_coords(patch, st));
    let n = hit_normal(patch, &e);
    let nl = n.length() * dir.length();
    let cos_theta = if nl > 0.0 && nl.is_finite() {
        n.dot(dir) / nl
    } else {
        0.0
    };
    let mut uvw = [0.0; 3];
    let [fa, fb] = f.free_axes();
    uvw[fa] = st[0];
    uvw[fb] = st[1];
    uvw[f.axis()] = patch.fixed;
    Hit {
        lambda,
        block: patch.block,
        key,
        face: f,
        st,
        uvw,
        point: e.point,
        cos_theta,
    }
}

/// `|P_a x P_b|` at or below this fraction of `(|P_a| + |P_b|)^2` is a collapsed point of the
/// parametrisation (a cylinder cap's centre): no normal there.
pub const DEGENERATE_NORMAL: f64 = 1e-6;

/// The (unnormalised) normal `P_a x P_b` of a hit with the evaluation `e` there; at a collapsed
/// point the sub-patch's normal at its centre, so that a ray through a cap's centre counts as
/// transversal (its normal there is zero; a point sample of the parametrisation in f32 lands on
/// it exactly). Twin of the hit normal in `intersect_pixels` (raycast.wgsl).
pub fn hit_normal(patch: &FacePatch, e: &SurfaceDerivs) -> DVec3 {
    let n = e.ds.cross(e.dt);
    let scale = e.ds.length() + e.dt.length();
    if n.length() > DEGENERATE_NORMAL * scale * scale {
        n
    } else {
        patch.normal
    }
}

/// Total order of hits: depth, then block, then face, then face parameter.
fn hit_before(a: &Hit, b: &Hit) -> bool {
    if a.lambda != b.lambda {
        return a.lambda < b.lambda;
    }
    if a.block != b.block {
        return a.block < b.block;
    }
    if a.face != b.face {
        return (a.face as usize) < (b.face as usize);
    }
    (a.st[0], a.st[1]) < (b.st[0], b.st[1])
}

/// Work done for one ray (for statistics and sizing the GPU pass).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IntersectStats {
    /// Sub-patch boxes the ray passes through (beyond `near`).
    pub boxes: u32,
    /// Boxes where the ray was nearly tangent, so the [`TANGENT_SEEDS`] were tried as well.
    pub tangent: u32,
    /// Newton runs (one per box plus the extra seeds).
    pub newton: u32,
    /// Hits before deduplication.
    pub raw_hits: u32,
    /// Evaluations of the sub-patches in all Newton runs.
    pub evaluations: u32,
}

/// All intersections of the ray `o + lambda d` (`lambda >= near`) with the boundary faces of
/// every block of `set`, plus a start hit per [`StartPoint`] (blocks containing the origin),
/// into `out` (cleared first): sorted by depth (ties by block, then face),
/// then deduplicated: a hit of the same key ([`IntersectOptions::pairing_key`]) as an earlier kept
/// hit within `merge_tol` of it is dropped (edges and corners, also where two blocks of one
/// component meet on the boundary; shared sub-patch borders; a root found from several seeds);
/// hits of different keys at one point (a face shared by two blocks, each its own key) are all
/// kept. With [`IntersectOptions::boundary_only`] the interface faces are not intersected.
///
/// Per sub-patch: [`intersect_patch`] (box, Newton from the centre, ownership); where the ray is
/// [`near_tangent`] to the sub-patch (and `opts.tangent_seeds`), also Newton from each of the
/// [`TANGENT_SEEDS`], keeping any verified root on the element (the second root of a near-tangent
/// pair may belong to a neighbour whose own seeds all lie on the other side of the fold).
///
/// The patches tested are [`PatchSet::candidates`] (a BVH over the patch boxes; the GPU narrows
/// them to the pixel's screen tile instead): which patches are tested changes, not what a patch
/// test does.
pub fn intersect_ray(
    set: &PatchSet,
    origin: DVec3,
    dir: DVec3,
    opts: &IntersectOptions,
    starts: &[StartPoint],
    out: &mut Vec<Hit>,
) -> IntersectStats {
    out.clear();
    let mut stats = IntersectStats::default();
    let opts = &IntersectOptions {
        boundary_only: set.boundary_only(opts),
        ..*opts
    };
    let key = |block: u32| opts.pairing_key(&set.topology, block);
    out.extend(
        starts
            .iter()
            .map(|s| start_hit(s, key(s.block), origin, dir, opts.near)),
    );
    let mut candidates = Vec::new();
    set.candidates(origin, dir, opts, &mut candidates);
    for &k in &candidates {
        let patch = &set.patches[k as usize];
        if set.surface(patch).is_none() {
            continue;
        }
        let Some((l_in, l_out)) = patch_interval(patch, origin, dir, opts) else {
            continue;
        };
        stats.boxes += 1;
        stats.newton += 1;
        let l_mid = 0.5 * (l_in + l_out);
        if let Some((lambda, st)) = newton(
            patch,
            origin,
            dir,
            opts,
            [0.5, 0.5],
            l_mid,
            &mut stats.evaluations,
        ) && owns(patch, st)
        {
            out.push(make_hit(patch, key(patch.block), lambda, st, dir));
        }
        if opts.tangent_seeds && near_tangent(patch, dir) {
            stats.tangent += 1;
            for ab in TANGENT_SEEDS {
                stats.newton += 1;
                if let Some((lambda, st)) =
                    newton(patch, origin, dir, opts, ab, l_mid, &mut stats.evaluations)
                {
                    out.push(make_hit(patch, key(patch.block), lambda, st, dir));
                }
            }
        }
    }
    stats.raw_hits = out.len() as u32;
    // Insertion sort (stable, allocation-free; the WGSL mirror does the same).
    for i in 1..out.len() {
        let mut j = i;
        while j > 0 && hit_before(&out[j], &out[j - 1]) {
            out.swap(j, j - 1);
            j -= 1;
        }
    }
    // Dedup per block against the kept hits within merge_tol in depth.
    let dl = dir.length();
    let mut kept = 0;
    for i in 0..out.len() {
        let hi = out[i];
        let mut dup = false;
        let mut k = kept;
        while k > 0 {
            k -= 1;
            let hk = out[k];
            if (hi.lambda - hk.lambda) * dl > opts.merge_tol {
                break;
            }
            if hk.key == hi.key && hk.point.distance(hi.point) <= opts.merge_tol {
                // The least grazing |cos theta| of the two: a ray through an edge of a face it
                // runs along is transversal to the other face.
                if hi.cos_theta.abs() > hk.cos_theta.abs() {
                    out[k].cos_theta = hi.cos_theta;
                }
                dup = true;
                break;
            }
        }
        if !dup {
            out[kept] = hi;
            kept += 1;
        }
    }
    out.truncate(kept);
    stats
}

/// Pairs the hits of each key ([`Hit::key`]: a block, or a conforming component whose boundary
/// alone was intersected), in depth order, into segments `(1st, 2nd), (3rd, 4th), ...`, into
/// `out` (cleared first, sorted by `lambda_in`, ties by block); a segment is entered in its first
/// hit's block and left from its second's. `hits` must be sorted by depth (as [`intersect_ray`]
/// leaves them). Face orientation is never used. Where a key's transversal hits
/// (`|cos_theta| > TANGENT_COS`) are even, its tangent hits are touches (a ray along a planar
/// face finds a root on every sub-patch it runs over) and are dropped. Otherwise a key with an
/// odd number of hits (a missed root) drops its most grazing hit (smallest `|cos_theta|`; ties:
/// the later one), counted in [`PairStats::unpaired`].
pub fn pair_segments(hits: &[Hit], out: &mut Vec<Segment>) -> PairStats {
    out.clear();
    let mut stats = PairStats::default();
    for i in 0..hits.len() {
        let b = hits[i].key;
        if hits[..i].iter().any(|h| h.key == b) {
            continue; // not the first hit of its key
        }
        let mut count = 0usize;
        let mut transversal = 0usize;
        let mut drop = usize::MAX;
        let mut drop_cos = f64::INFINITY;
        for (k, h) in hits.iter().enumerate().skip(i) {
            if h.key == b {
                count += 1;
                let c = h.cos_theta.abs();
                if c > TANGENT_COS {
                    transversal += 1;
                }
                if c.is_nan() || c <= drop_cos {
                    drop = k;
                    drop_cos = c;
                }
            }
        }
        // Even transversal hits: the tangent ones are touches (a ray along a face, or touching a
        // fold) and are dropped. Else an odd count drops the most grazing hit.
        let touches = transversal.is_multiple_of(2);
        if touches || count.is_multiple_of(2) {
            drop = usize::MAX;
        } else {
            stats.unpaired += 1;
        }
        let mut open: Option<usize> = None;
        for (k, h) in hits.iter().enumerate().skip(i) {
            let touch = touches && (h.cos_theta.is_nan() || h.cos_theta.abs() <= TANGENT_COS);
            if h.key != b || k == drop || touch {
                continue;
            }
            match open {
                None => open = Some(k),
                Some(a) => {
                    let ha = &hits[a];
                    out.push(Segment {
                        block: ha.block,
                        block_out: h.block,
                        lambda_in: ha.lambda,
                        lambda_out: h.lambda,
                        uvw_in: ha.uvw,
                        uvw_out: h.uvw,
                    });
                    open = None;
                }
            }
        }
    }
    for i in 1..out.len() {
        let mut j = i;
        while j > 0 && {
            let (a, p) = (&out[j], &out[j - 1]);
            a.lambda_in < p.lambda_in || (a.lambda_in == p.lambda_in && a.block < p.block)
        } {
            out.swap(j, j - 1);
            j -= 1;
        }
    }
    stats
}
