//! A common basis for spline volumes on one parameter domain, exactly: the space both live in,
//! and each volume refined into it.
//!
//! Per direction, where every volume has the same order and the same end knots, the common knot
//! vector is the union of their interior knots, each at the largest multiplicity it has in any
//! of them, and a volume gets there by knot insertion ([`SplineVolume::with_knot`], Boehm):
//! the smoothness of both is kept. Where the orders differ (or the ends do), the common basis
//! along that direction is the clamped C0 spline of the larger order on the union of the
//! breakpoints (C-1 where either volume jumps): each line of control values is cut into its
//! Bezier pieces on those breakpoints ([`bezier_1d`]), each piece degree-elevated
//! ([`elevate_once`]) and the pieces joined at their shared end values. Both steps are exact
//! (blossoms and elevation are affine combinations of the control values, on homogeneous values
//! for a rational volume), so a refined volume is the same function; the C0 form has more
//! control points than the smallest space would (which knot removal would recover), and the
//! same Bezier form, which is all the renderer evaluates.

use crate::bezier::{bezier_1d, elevate_once};
use crate::error::SplineError;
use crate::knots::{KnotVector, MAX_ORDER};
use crate::volume::SplineVolume;

/// Knots closer than this (relative to the axis' domain length) are one knot written twice.
pub(crate) const SNAP_RELATIVE: f64 = 1e-12;

/// How many knots of `kv` equal `t` exactly.
fn multiplicity(kv: &KnotVector, t: f64) -> usize {
    kv.knots().iter().filter(|&&k| k == t).count()
}

/// `v` with the knots of each direction mapped affinely onto `to`'s domain (the same function
/// on the same domain, written with `to`'s end values) and each knot within rounding of one of
/// `to`'s replaced by it, so that both write a shared knot with the same value. The caller has
/// checked that the domains agree to within its tolerance.
pub(crate) fn aligned(v: &SplineVolume, to: &SplineVolume) -> Result<SplineVolume, SplineError> {
    let mut kvs = v.knots().clone();
    for d in 0..3 {
        let (lo, hi) = to.knots()[d].domain();
        let (a, b) = v.knots()[d].domain();
        let tol = SNAP_RELATIVE * (hi - lo);
        let knots: Vec<f64> = v.knots()[d]
            .knots()
            .iter()
            .map(|&t| {
                let t = if (a, b) == (lo, hi) {
                    t
                } else {
                    lo + (t - a) * ((hi - lo) / (b - a))
                };
                to.knots()[d]
                    .knots()
                    .iter()
                    .copied()
                    .find(|k| (k - t).abs() <= tol)
                    .unwrap_or(t)
            })
            .collect();
        kvs[d] = KnotVector::new(knots, v.knots()[d].order())?;
    }
    SplineVolume::new(
        kvs,
        v.dim(),
        v.coefs().to_vec(),
        v.weights().map(<[f64]>::to_vec),
    )
}

/// Whether `kv`'s knots below and above the interior (the first and last `order`) equal
/// `other`'s and no interior knot sits on the domain's ends: the two differ at most by
/// interior knots that insertion can add.
fn same_ends(kv: &KnotVector, other: &KnotVector) -> bool {
    let q = kv.order();
    let (lo, hi) = kv.domain();
    let interior_inside = |k: &KnotVector| k.knots()[q..k.n()].iter().all(|&t| t > lo && t < hi);
    q == other.order()
        && kv.knots()[..q] == other.knots()[..q]
        && kv.knots()[kv.n()..] == other.knots()[other.n()..]
        && interior_inside(kv)
        && interior_inside(other)
}

/// The distinct values of `values`, sorted.
fn distinct(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values.dedup();
    values
}

/// The common basis of `vols` (on one domain, knots [`aligned`]): per direction the knot vector
/// of the smallest space this module builds that holds every volume (see the module docs).
pub(crate) fn common_knots(vols: &[&SplineVolume]) -> Result<[KnotVector; 3], SplineError> {
    let mut out = Vec::with_capacity(3);
    for d in 0..3 {
        let kvs: Vec<&KnotVector> = vols.iter().map(|v| &v.knots()[d]).collect();
        let Some(first) = kvs.first() else {
            return Err(SplineError::Other("no volume to find a basis for".into()));
        };
        let q = kvs.iter().map(|k| k.order()).max().unwrap_or(1);
        let (lo, hi) = first.domain();
        let knots = if kvs.iter().all(|k| same_ends(k, first)) {
            // Insertion: the union of the interior knots at their largest multiplicity.
            let values = distinct(
                kvs.iter()
                    .flat_map(|k| k.knots()[q..k.n()].iter().copied())
                    .collect(),
            );
            let mut knots = first.knots()[..q].to_vec();
            for t in values {
                let m = kvs.iter().map(|k| multiplicity(k, t)).max().unwrap_or(0);
                knots.extend(std::iter::repeat_n(t, m));
            }
            knots.extend_from_slice(&first.knots()[first.n()..]);
            knots
        } else {
            // Elevation: clamped, C0 at every breakpoint, C-1 where a volume jumps.
            let breaks = distinct(kvs.iter().flat_map(|k| k.breakpoints()).collect());
            let mut knots = vec![lo; q];
            for &t in breaks.iter().filter(|&&t| t > lo && t < hi) {
                let jumps = kvs.iter().any(|k| multiplicity(k, t) >= k.order());
                knots.extend(std::iter::repeat_n(t, if jumps { q } else { q - 1 }));
            }
            knots.extend(std::iter::repeat_n(hi, q));
            knots
        };
        out.push(KnotVector::new(knots, q)?);
    }
    let mut it = out.into_iter();
    match (it.next(), it.next(), it.next()) {
        (Some(a), Some(b), Some(c)) => Ok([a, b, c]),
        _ => Err(SplineError::Other("a basis has three directions".into())),
    }
}

/// The interior knots `kv` lacks to become `target` by insertion, or `None` where insertion
/// cannot get there (another order, other ends, a knot of `kv` that `target` has fewer of).
fn insertions(kv: &KnotVector, target: &KnotVector) -> Option<Vec<f64>> {
    if !same_ends(kv, target) {
        return None;
    }
    let q = kv.order();
    let values = distinct(target.knots()[q..target.n()].to_vec());
    let mut missing = Vec::new();
    for t in values {
        let (have, want) = (multiplicity(kv, t), multiplicity(target, t));
        if have > want {
            return None;
        }
        missing.extend(std::iter::repeat_n(t, want - have));
    }
    let extra = kv.knots()[q..kv.n()]
        .iter()
        .any(|&t| multiplicity(target, t) == 0);
    (!extra).then_some(missing)
}

/// `v` on the knot vectors `target` (from [`common_knots`] of a set holding `v`): the same
/// function, refined direction by direction.
pub(crate) fn refine_to(
    v: &SplineVolume,
    target: &[KnotVector; 3],
) -> Result<SplineVolume, SplineError> {
    let mut out = v.clone();
    for (d, t) in target.iter().enumerate() {
        if &out.knots()[d] == t {
            continue;
        }
        match insertions(&out.knots()[d], t) {
            Some(missing) => {
                for x in missing {
                    out = out.with_knot(d, x)?;
                }
            }
            None => out = rebuild_axis(&out, d, t)?,
        }
    }
    if out.knots() != target {
        return Err(SplineError::Other(
            "the volume cannot be brought to the common basis".into(),
        ));
    }
    Ok(out)
}

/// Homogeneous control value `(w c, w)` of point `idx` (at most 3 components).
fn homogeneous(v: &SplineVolume, idx: usize) -> [f64; 4] {
    let w = v.weight(idx);
    let mut h = [0.0, 0.0, 0.0, w];
    for (d, c) in v.control_value(idx).iter().enumerate().take(3) {
        h[d] = c * w;
    }
    h
}

/// Whether `target` is a clamped knot vector whose interior knots all have multiplicity
/// `order - 1` or `order` (the C0 form [`rebuild_axis`] writes).
fn is_c0_form(target: &KnotVector) -> bool {
    let q = target.order();
    let (lo, hi) = target.domain();
    let k = target.knots();
    k[..q].iter().all(|&t| t == lo)
        && k[target.n()..].iter().all(|&t| t == hi)
        && target
            .breakpoints()
            .iter()
            .filter(|&&t| t > lo && t < hi)
            .all(|&t| (q - 1..=q).contains(&multiplicity(target, t)))
}

/// `v` along `axis` on `target`, a C0 form of an order at least `v`'s whose breakpoints
/// include `v`'s: each line cut into Bezier pieces on `target`'s elements, elevated to its
/// order, and joined (the shared end value once where `target` is C0 there).
fn rebuild_axis(
    v: &SplineVolume,
    axis: usize,
    target: &KnotVector,
) -> Result<SplineVolume, SplineError> {
    let kv = &v.knots()[axis];
    let (p1, q) = (kv.order(), target.order());
    let fail = |why: &str| {
        Err(SplineError::Other(format!(
            "direction {axis} cannot be rebuilt on the common basis: {why}"
        )))
    };
    if v.dim() > 3 || p1 > q || q > MAX_ORDER || !is_c0_form(target) {
        return fail("the target is no C0 form of a larger order");
    }
    let elements = target.elements();
    // The span of `v` each target element lies in, and whether a piece starts with a jump.
    let mut pieces = Vec::with_capacity(elements.len());
    for (i, &(_, a, b)) in elements.iter().enumerate() {
        let span = kv.find_span(0.5 * (a + b));
        let k = kv.knots();
        if k[span] > a || k[span + 1] < b {
            return fail("an element of the target spans a knot of the volume");
        }
        let jump = i > 0 && multiplicity(target, a) == q;
        if i > 0 && !jump && multiplicity(kv, a) >= p1 {
            return fail("the volume jumps where the target is continuous");
        }
        pieces.push((span, a, b, jump));
    }
    let n = v.n_ctrl();
    let m = target.n();
    let mut dims = n;
    dims[axis] = m;
    let [o1, o2] = match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    };
    let at = |dims: [usize; 3], idx: [usize; 3]| idx[0] + dims[0] * (idx[1] + dims[1] * idx[2]);
    let mut hom = vec![[0.0; 4]; dims[0] * dims[1] * dims[2]];
    for j2 in 0..n[o2] {
        for j1 in 0..n[o1] {
            let mut idx = [0usize; 3];
            idx[o1] = j1;
            idx[o2] = j2;
            let mut line = Vec::with_capacity(m);
            for &(span, a, b, jump) in &pieces {
                let mut ctrl = [[0.0; 4]; MAX_ORDER];
                for (r, c) in ctrl.iter_mut().enumerate().take(p1) {
                    idx[axis] = span + 1 + r - p1;
                    *c = homogeneous(v, v.index(idx[0], idx[1], idx[2]));
                }
                let mut seg = bezier_1d(kv, span, &ctrl, a, b);
                for have in p1..q {
                    seg = elevate_once(&seg, have);
                }
                let skip = usize::from(!line.is_empty() && !jump);
                line.extend_from_slice(&seg[skip..q]);
            }
            if line.len() != m {
                return fail("the pieces do not add up to the target's control points");
            }
            for (i, h) in line.into_iter().enumerate() {
                idx[axis] = i;
                hom[at(dims, idx)] = h;
            }
        }
    }
    let mut kvs = v.knots().clone();
    kvs[axis] = target.clone();
    let dim = v.dim();
    if v.is_rational() {
        let flat: Vec<f64> = hom
            .iter()
            .flat_map(|h| h[..dim].iter().copied().chain([h[3]]))
            .collect();
        SplineVolume::from_homogeneous(kvs, dim, &flat)
    } else {
        // Polynomial: the weight slot is 1 up to rounding and takes no part.
        let coefs = hom.iter().flat_map(|h| h[..dim].to_vec()).collect();
        SplineVolume::new(kvs, dim, coefs, None)
    }
}
