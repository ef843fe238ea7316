//! Splitting blocks into smaller blocks that describe the same functions: Bezier extraction
//! (one block per element) and its coarser forms (blocks of at most `k x k x k` elements).
//!
//! Why: many-block models for tests and benches. A block and its pieces are the same geometry
//! and the same field, so the images of both must agree; what differs is only what the renderer
//! does with block boundaries (pass 1's hit lists, the march's hand-offs). Real models reach
//! thousands of blocks the same way (Bezier-extracted high-order meshes).
//!
//! How: a cut at parameter `t` along one axis inserts `t` until its multiplicity is the degree
//! (at least 1), which is exact for any `t` ([`SplineVolume::with_knot`], Boehm's algorithm on
//! homogeneous coefficients for rational volumes). The volume is then C0 there and the control
//! net falls apart into two nets that share the layer through the point at `t`; slicing copies
//! that layer into both, so adjacent pieces share their face control points bit for bit and
//! [`crate::topology::Topology::find`] sees them conforming. A block is cut at its geometry's
//! element boundaries; its field (which may live on another basis) is cut at the same
//! parameters, snapped to a knot of the field's own where one lies within rounding.

use crate::error::SplineError;
use crate::knots::KnotVector;
use crate::model::{Block, Model};
use crate::volume::SplineVolume;

/// Knots of a field closer than this (relative to the axis' domain length) to a cut of the
/// geometry are taken as that cut: the two describe the same element boundary, written twice.
const SNAP_RELATIVE: f64 = 1e-12;

/// `vol` cut at the parameters `cuts[axis]` (strictly inside the domain, increasing) along every
/// axis: the pieces in u-fastest order (`(cuts[0].len() + 1) * (cuts[1].len() + 1) * ...`).
pub fn split_volume(
    vol: &SplineVolume,
    cuts: [&[f64]; 3],
) -> Result<Vec<SplineVolume>, SplineError> {
    for (axis, c) in cuts.iter().enumerate() {
        let (lo, hi) = vol.domain()[axis];
        let mut prev = lo;
        for &t in c.iter() {
            if !(t > prev && t < hi) {
                return Err(SplineError::Other(format!(
                    "cut {t} along axis {axis} is not increasing inside the domain ({lo}, {hi})"
                )));
            }
            prev = t;
        }
    }
    // w slowest: cut along w, then each slab along v, then each row along u.
    let mut out = Vec::new();
    for slab in split_axis(vol, 2, cuts[2])? {
        for row in split_axis(&slab, 1, cuts[1])? {
            out.extend(split_axis(&row, 0, cuts[0])?);
        }
    }
    Ok(out)
}

/// `vol` cut along `axis` at `cuts` (increasing, inside the domain), lowest piece first. The
/// middle cut first, then each half: every insertion works on a volume about half the size of
/// the last, so the cost grows as `n log n` in the number of cuts.
fn split_axis(
    vol: &SplineVolume,
    axis: usize,
    cuts: &[f64],
) -> Result<Vec<SplineVolume>, SplineError> {
    if cuts.is_empty() {
        return Ok(vec![vol.clone()]);
    }
    let mid = cuts.len() / 2;
    let (lower, upper) = cut(vol, axis, cuts[mid])?;
    let mut out = split_axis(&lower, axis, &cuts[..mid])?;
    out.extend(split_axis(&upper, axis, &cuts[mid + 1..])?);
    Ok(out)
}

/// The two pieces of `vol` below and above `t` along `axis` (`t` strictly inside the domain).
pub fn cut(
    vol: &SplineVolume,
    axis: usize,
    t: f64,
) -> Result<(SplineVolume, SplineVolume), SplineError> {
    let order = vol.knots()[axis].order();
    let needed = (order - 1).max(1);
    let mut v = vol.clone();
    while multiplicity(&v.knots()[axis], t) < needed {
        v = v.with_knot(axis, t)?;
    }
    let kv = &v.knots()[axis];
    let knots = kv.knots();
    let first = knots.iter().position(|&k| k == t).unwrap_or(knots.len());
    let m = multiplicity(kv, t);
    let n = kv.n();
    // Knots u_first..u_{first+m-1} equal t: the lower piece keeps control points 0..first, the
    // upper first+m-order..n; each end gets t to full multiplicity (clamped).
    let lower_knots: Vec<f64> = knots[..first]
        .iter()
        .copied()
        .chain(std::iter::repeat_n(t, order))
        .collect();
    let upper_knots: Vec<f64> = std::iter::repeat_n(t, order)
        .chain(knots[first + m..].iter().copied())
        .collect();
    let lower = slice(&v, axis, 0..first, KnotVector::new(lower_knots, order)?)?;
    let upper = slice(
        &v,
        axis,
        first + m - order..n,
        KnotVector::new(upper_knots, order)?,
    )?;
    Ok((lower, upper))
}

/// How many knots of `kv` equal `t` exactly.
fn multiplicity(kv: &KnotVector, t: f64) -> usize {
    kv.knots().iter().filter(|&&k| k == t).count()
}

/// The control points of `vol` with index `range` along `axis`, on `knots` along that axis.
fn slice(
    vol: &SplineVolume,
    axis: usize,
    range: std::ops::Range<usize>,
    knots: KnotVector,
) -> Result<SplineVolume, SplineError> {
    let n = vol.n_ctrl();
    let mut m = n;
    m[axis] = range.len();
    let dim = vol.dim();
    let mut coefs = Vec::with_capacity(m[0] * m[1] * m[2] * dim);
    let mut weights = vol
        .weights()
        .map(|_| Vec::with_capacity(m[0] * m[1] * m[2]));
    for k in 0..m[2] {
        for j in 0..m[1] {
            for i in 0..m[0] {
                let mut ijk = [i, j, k];
                ijk[axis] += range.start;
                let idx = vol.index(ijk[0], ijk[1], ijk[2]);
                coefs.extend_from_slice(vol.control_value(idx));
                if let Some(w) = weights.as_mut() {
                    w.push(vol.weight(idx));
                }
            }
        }
    }
    let mut kvs = vol.knots().clone();
    kvs[axis] = knots;
    SplineVolume::new(kvs, dim, coefs, weights)
}

/// The parameters at which [`split_block`] cuts `geometry` along each axis: every `k`-th
/// interior element boundary.
pub fn cut_positions(geometry: &SplineVolume, k: usize) -> [Vec<f64>; 3] {
    let k = k.max(1);
    [0, 1, 2].map(|d| {
        let b = geometry.knots()[d].breakpoints();
        // b holds both ends; the interior breakpoints are b[1..len-1].
        (1..b.len().saturating_sub(1))
            .filter(|i| i % k == 0)
            .map(|i| b[i])
            .collect()
    })
}

/// The number of blocks [`split_block`] makes of a geometry with `elements` per axis.
pub fn pieces_per_axis(elements: [usize; 3], k: usize) -> [usize; 3] {
    let k = k.max(1);
    elements.map(|e| e.div_ceil(k).max(1))
}

/// `cuts` moved onto the field's own knots where one lies within rounding of a cut.
fn snapped(field: &SplineVolume, cuts: &[Vec<f64>; 3]) -> [Vec<f64>; 3] {
    [0, 1, 2].map(|d| {
        let kv = &field.knots()[d];
        let (lo, hi) = kv.domain();
        let tol = SNAP_RELATIVE * (hi - lo);
        cuts[d]
            .iter()
            .map(|&t| {
                kv.knots()
                    .iter()
                    .copied()
                    .find(|k| (k - t).abs() <= tol)
                    .unwrap_or(t)
            })
            .collect()
    })
}

fn refs(c: &[Vec<f64>; 3]) -> [&[f64]; 3] {
    [c[0].as_slice(), c[1].as_slice(), c[2].as_slice()]
}

/// `block` as blocks of at most `k x k x k` of its geometry's elements (`k = 1`: one block per
/// element), in u-fastest order, named `NAME_i_j_k` by their place in the block's grid of
/// pieces. Geometry and field describe the same functions as the block's.
pub fn split_block(block: &Block, k: usize) -> Result<Vec<Block>, SplineError> {
    let cuts = cut_positions(&block.geometry, k);
    let geometry = split_volume(&block.geometry, refs(&cuts))?;
    let fields = match &block.field {
        Some(f) => {
            let fc = snapped(f, &cuts);
            split_volume(f, refs(&fc))?.into_iter().map(Some).collect()
        }
        None => vec![None; geometry.len()],
    };
    let vectors = match &block.vector {
        Some(v) => {
            let vc = snapped(v, &cuts);
            split_volume(v, refs(&vc))?.into_iter().map(Some).collect()
        }
        None => vec![None; geometry.len()],
    };
    let [nu, nv, _] = cuts.each_ref().map(|c| c.len() + 1);
    geometry
        .into_iter()
        .zip(fields)
        .zip(vectors)
        .enumerate()
        .map(|(p, ((g, f), v))| {
            let (i, j, kk) = (p % nu, (p / nu) % nv, p / (nu * nv));
            Block::new(format!("{}_{i}_{j}_{kk}", block.name), g, f)?.with_vector(v)
        })
        .collect()
}

/// Every block of `model` split by [`split_block`], in block order.
pub fn split_model(model: &Model, k: usize) -> Result<Model, SplineError> {
    let mut blocks = Vec::new();
    for b in &model.blocks {
        blocks.extend(split_block(b, k)?);
    }
    Model {
        blocks,
        field_name: model.field_name.clone(),
        vector_name: model.vector_name.clone(),
        derived: None,
    }
    .with_derived(model.derived.map(|d| d.field))
}

/// The number of blocks [`split_model`] makes of `model`.
pub fn split_block_count(model: &Model, k: usize) -> usize {
    model
        .blocks
        .iter()
        .map(|b| {
            let e = b.geometry.knots().each_ref().map(|kv| kv.elements().len());
            pieces_per_axis(e, k).iter().product::<usize>()
        })
        .sum()
}
