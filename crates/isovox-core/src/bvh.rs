//! A bounding-volume hierarchy over axis-aligned boxes: which items a ray crosses or a point lies
//! in, at a cost that follows the answer rather than the number of items (a model of 10,000
//! blocks, or the sub-patches of their boundary faces).
//!
//! Built once ([`Bvh::new`]) by binned SAH, deterministic (the same boxes give the same tree), and
//! queried without allocation: [`Bvh::ray`] visits the items whose boxes a ray crosses, children
//! front to back; [`Bvh::point`] and [`Bvh::point_within`] the items whose boxes contain a point.
//! Both visit exactly the items a test of every box would find (node boxes only cull): the leaf
//! tests the item's own box with the same comparison, and an interior box contains its children's
//! boxes, on which IEEE arithmetic's rounding is monotone.
//!
//! # Layout (shared with the GPU port)
//! - `nodes`: a flat array, root at index 0 (none for an empty hierarchy). Each [`BvhNode`] has its
//!   box (`min`, `max`) and two `u32`: `count == 0` marks an interior node whose children are
//!   `first` and `first + 1` (siblings are adjacent); `count > 0` a leaf holding the items
//!   `items[first .. first + count]`, at most [`LEAF_SIZE`] of them.
//! - `items`: the item indices (positions in the slice given to [`Bvh::new`]) permuted so that
//!   each leaf's items are contiguous; every non-empty input box appears exactly once.
//! - The depth (edges from the root to the deepest leaf) is at most [`MAX_DEPTH`], so a traversal
//!   stack of `MAX_DEPTH` entries never overflows: SAH splits down to depth [`SAH_DEPTH`], object
//!   median splits (which halve the count) below.
//!
//! [`GpuBvhNode`] is the node's `#[repr(C)]` twin in f32 (WGSL `BvhNode`: `vec3<f32>` then `u32`,
//! twice, 32 bytes), rebased like every GPU coordinate and rounded outward ([`Bvh::gpu_nodes`]).
//! A GPU traversal tests the leaf items' own boxes from its item buffer (the sub-patch boxes).
//!
//! Items with empty or NaN boxes are left out (no ray or point is in them); a ray with a
//! non-finite origin or direction visits nothing. An axis along which the direction is 0 (or so
//! small that its reciprocal overflows) is tested as parallel: the origin's coordinate must lie
//! in the box's range.

use crate::volume::Aabb;
use glam::DVec3;

/// Most items in a leaf.
pub const LEAF_SIZE: usize = 4;
/// Bound on the tree's depth, and the traversal stack's size.
pub const MAX_DEPTH: usize = 64;
/// Depth below which nodes split by the object median instead of SAH: 32 SAH levels, then at most
/// 30 halvings take 2^32 items to leaves of [`LEAF_SIZE`], within [`MAX_DEPTH`].
pub const SAH_DEPTH: u32 = 32;
/// SAH bins per axis.
const BINS: usize = 16;

/// Why a hierarchy could not be built.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum BvhError {
    #[error("{0} boxes: a BVH indexes at most 2^32 - 1 items (u32 indices)")]
    TooManyItems(usize),
}

/// One node of the flat array (see the module's layout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhNode {
    pub min: DVec3,
    pub max: DVec3,
    /// Interior: the first child (the second is `first + 1`). Leaf: the first entry in `items`.
    pub first: u32,
    /// 0 for an interior node, else the leaf's item count.
    pub count: u32,
}

impl BvhNode {
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

crate::gpu_struct! {
    /// [`BvhNode`] for the GPU: its box rebased and rounded outward to f32. WGSL `BvhNode`.
    pub struct GpuBvhNode as "BvhNode" {
        pub bbox_min: [f32; 3],
        pub first: u32,
        pub bbox_max: [f32; 3],
        pub count: u32,
    }
}

/// What a [`Bvh::ray`] visitor asks for next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayStep {
    /// Go on with the same interval.
    Continue,
    /// Go on, skipping whatever lies beyond this `t` (a nearest-hit search that found one); a
    /// value above the current end changes nothing.
    ShortenTo(f64),
    /// End the query.
    Stop,
}

/// The hierarchy's size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BvhStats {
    /// Items indexed (non-empty boxes).
    pub items: usize,
    pub nodes: usize,
    pub leaves: usize,
    /// Edges from the root to the deepest leaf (0 for one leaf or none).
    pub depth: u32,
    /// Bytes of the nodes, the item indices and the item boxes.
    pub bytes: usize,
}

/// A bounding-volume hierarchy over boxes (see the module's docs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh {
    nodes: Vec<BvhNode>,
    items: Vec<u32>,
    /// The boxes of `items`, in the same order (the leaves' exact tests).
    boxes: Vec<Aabb>,
    depth: u32,
}

impl Bvh {
    /// The hierarchy over `boxes`; item `i` is `boxes[i]`.
    pub fn new(boxes: &[Aabb]) -> Result<Self, BvhError> {
        if boxes.len() > u32::MAX as usize {
            return Err(BvhError::TooManyItems(boxes.len()));
        }
        let items: Vec<u32> = (0..boxes.len() as u32)
            .filter(|&i| !boxes[i as usize].is_empty())
            .collect();
        let centroids = boxes.iter().map(centroid).collect();
        let mut b = Builder {
            boxes,
            centroids,
            items,
            nodes: Vec::new(),
            depth: 0,
        };
        if !b.items.is_empty() {
            b.nodes.push(BvhNode {
                min: DVec3::ZERO,
                max: DVec3::ZERO,
                first: 0,
                count: 0,
            });
            b.build(0, 0, b.items.len(), 0);
        }
        let item_boxes = b.items.iter().map(|&i| boxes[i as usize]).collect();
        Ok(Self {
            nodes: b.nodes,
            items: b.items,
            boxes: item_boxes,
            depth: b.depth,
        })
    }

    /// The flat node array (root first).
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }
    /// The permuted item indices the leaves' ranges refer to.
    pub fn items(&self) -> &[u32] {
        &self.items
    }
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn stats(&self) -> BvhStats {
        BvhStats {
            items: self.items.len(),
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: self.depth,
            bytes: self.nodes.len() * size_of::<BvhNode>()
                + self.items.len() * size_of::<u32>()
                + self.boxes.len() * size_of::<Aabb>(),
        }
    }

    /// The nodes for the GPU: boxes as `x - origin` (the packed model's rebasing), each bound
    /// rounded outward to f32 so the f32 box contains the f64 one.
    pub fn gpu_nodes(&self, origin: DVec3) -> Vec<GpuBvhNode> {
        let down = |v: DVec3| (v - origin).to_array().map(f32_down);
        let up = |v: DVec3| (v - origin).to_array().map(f32_up);
        self.nodes
            .iter()
            .map(|n| GpuBvhNode {
                bbox_min: down(n.min),
                first: n.first,
                bbox_max: up(n.max),
                count: n.count,
            })
            .collect()
    }

    /// Visits every item whose box contains `x` (boundary included), in no particular order.
    pub fn point(&self, x: DVec3, visit: impl FnMut(u32)) {
        self.point_within(x, 0.0, visit);
    }

    /// Visits every item whose box grown by `margin` contains `x`: the test is
    /// `box.expanded(margin).contains(x)`, with the same arithmetic.
    pub fn point_within(&self, x: DVec3, margin: f64, mut visit: impl FnMut(u32)) {
        let m = DVec3::splat(margin);
        let inside = |min: DVec3, max: DVec3| x.cmpge(min - m).all() && x.cmple(max + m).all();
        if self.nodes.is_empty() || !inside(self.nodes[0].min, self.nodes[0].max) {
            return;
        }
        let mut stack = [0u32; MAX_DEPTH];
        let mut sp = 0;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.is_leaf() {
                for k in n.first as usize..(n.first + n.count) as usize {
                    if inside(self.boxes[k].min, self.boxes[k].max) {
                        visit(self.items[k]);
                    }
                }
            } else {
                let (l, r) = (n.first as usize, n.first as usize + 1);
                let (in_l, in_r) = (
                    inside(self.nodes[l].min, self.nodes[l].max),
                    inside(self.nodes[r].min, self.nodes[r].max),
                );
                match (in_l, in_r) {
                    (true, true) => {
                        stack[sp] = r as u32;
                        sp += 1;
                        node = l;
                        continue;
                    }
                    (true, false) => {
                        node = l;
                        continue;
                    }
                    (false, true) => {
                        node = r;
                        continue;
                    }
                    (false, false) => {}
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }

    /// Visits every item whose box the ray `origin + t dir`, `t` in `[t_min, t_max]`, crosses
    /// (touching counts), with the ray's interval `(t_in, t_out)` in that box (clipped to the
    /// current `[t_min, t_max]`). Children are entered nearer first (by their boxes' entry `t`;
    /// the first child on a tie), and a subtree whose entry lies beyond a shortened `t_max` is
    /// skipped; the items of one leaf come in the leaf's order, so the visits are only roughly
    /// front to back. No allocation: a fixed stack of [`MAX_DEPTH`] entries.
    pub fn ray(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_min: f64,
        mut t_max: f64,
        mut visit: impl FnMut(u32, f64, f64) -> RayStep,
    ) {
        if self.nodes.is_empty() || !origin.is_finite() || !dir.is_finite() || t_min.is_nan() {
            return;
        }
        let ray = RayFrame::new(origin, dir);
        let root = &self.nodes[0];
        if ray.slab(root.min, root.max, t_min, t_max).is_none() {
            return;
        }
        let mut stack = [(0u32, 0.0f64); MAX_DEPTH];
        let mut sp = 0;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.is_leaf() {
                for k in n.first as usize..(n.first + n.count) as usize {
                    let b = &self.boxes[k];
                    let Some((t_in, t_out)) = ray.slab(b.min, b.max, t_min, t_max) else {
                        continue;
                    };
                    match visit(self.items[k], t_in, t_out) {
                        RayStep::Continue => {}
                        RayStep::ShortenTo(t) => t_max = t_max.min(t),
                        RayStep::Stop => return,
                    }
                }
            } else {
                let (l, r) = (n.first as usize, n.first as usize + 1);
                let (nl, nr) = (&self.nodes[l], &self.nodes[r]);
                let hl = ray.slab(nl.min, nl.max, t_min, t_max);
                let hr = ray.slab(nr.min, nr.max, t_min, t_max);
                let next = match (hl, hr) {
                    (Some((tl, _)), Some((tr, _))) => {
                        let (near, far, t_far) = if tr < tl { (r, l, tl) } else { (l, r, tr) };
                        stack[sp] = (far as u32, t_far);
                        sp += 1;
                        Some(near)
                    }
                    (Some(_), None) => Some(l),
                    (None, Some(_)) => Some(r),
                    (None, None) => None,
                };
                if let Some(c) = next {
                    node = c;
                    continue;
                }
            }
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (c, t_in) = stack[sp];
                if t_in <= t_max {
                    node = c as usize;
                    break;
                }
            }
        }
    }
}

/// A ray prepared for slab tests: per axis the reciprocal direction, or parallel.
#[derive(Clone, Copy, Debug)]
struct RayFrame {
    origin: DVec3,
    inv: DVec3,
    parallel: [bool; 3],
}

impl RayFrame {
    fn new(origin: DVec3, dir: DVec3) -> Self {
        let inv = dir.recip();
        Self {
            origin,
            inv,
            parallel: [0, 1, 2].map(|a| !inv[a].is_finite()),
        }
    }

    /// The ray's interval in the box `[min, max]` within `[t0, t1]`, or `None`.
    #[inline]
    fn slab(&self, min: DVec3, max: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
        let (mut a, mut b) = (t0, t1);
        for k in 0..3 {
            let o = self.origin[k];
            if self.parallel[k] {
                if o < min[k] || o > max[k] {
                    return None;
                }
                continue;
            }
            let (ta, tb) = ((min[k] - o) * self.inv[k], (max[k] - o) * self.inv[k]);
            let (near, far) = if ta < tb { (ta, tb) } else { (tb, ta) };
            // Plain comparisons (no NaN can arise: finite origin and reciprocal, and boxes
            // without NaN), cheaper than f64::max's NaN handling.
            a = if near > a { near } else { a };
            b = if far < b { far } else { b };
        }
        (a <= b).then_some((a, b))
    }
}

/// The build's state: the input, the permuted items and the nodes so far.
struct Builder<'a> {
    boxes: &'a [Aabb],
    /// Box centres, clamped to finite values (for unbounded boxes), per input item.
    centroids: Vec<DVec3>,
    items: Vec<u32>,
    nodes: Vec<BvhNode>,
    depth: u32,
}

impl Builder<'_> {
    /// Fills node `node` with the items `items[lo..hi]` (at least one) at `depth`.
    fn build(&mut self, node: usize, lo: usize, hi: usize, depth: u32) {
        let bounds = self.items[lo..hi]
            .iter()
            .fold(Aabb::EMPTY, |b, &i| b.union(&self.boxes[i as usize]));
        self.depth = self.depth.max(depth);
        self.nodes[node].min = bounds.min;
        self.nodes[node].max = bounds.max;
        if hi - lo <= LEAF_SIZE {
            self.nodes[node].first = lo as u32;
            self.nodes[node].count = (hi - lo) as u32;
            return;
        }
        let sah = if depth < SAH_DEPTH {
            self.sah_split(lo, hi)
        } else {
            None
        };
        let mid = sah.unwrap_or_else(|| self.median_split(lo, hi));
        let left = self.nodes.len();
        let blank = self.nodes[node];
        self.nodes.extend([blank, blank]);
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        self.build(left, lo, mid, depth + 1);
        self.build(left + 1, mid, hi, depth + 1);
    }

    /// Splits `items[lo..hi]` at the best of the binned SAH planes (the first on ties: axis x
    /// first, then lower planes) and returns the first index of the right part, or `None` where
    /// the centroids do not spread or no plane has a finite cost.
    fn sah_split(&mut self, lo: usize, hi: usize) -> Option<usize> {
        let mut cb = Aabb::EMPTY;
        for &i in &self.items[lo..hi] {
            cb.include(self.centroids[i as usize]);
        }
        let mut best: Option<(f64, usize, usize)> = None;
        for axis in 0..3 {
            let (c0, ext) = (cb.min[axis], cb.max[axis] - cb.min[axis]);
            if !(ext > 0.0 && ext.is_finite()) {
                continue;
            }
            let mut count = [0usize; BINS];
            let mut bound = [Aabb::EMPTY; BINS];
            for &i in &self.items[lo..hi] {
                let bin = bin_of(self.centroids[i as usize][axis], c0, ext);
                count[bin] += 1;
                bound[bin] = bound[bin].union(&self.boxes[i as usize]);
            }
            // Right-to-left sweep: the cost's right half for planes 1..BINS.
            let mut right_cost = [0.0f64; BINS];
            let (mut rb, mut rn) = (Aabb::EMPTY, 0usize);
            for s in (1..BINS).rev() {
                rb = rb.union(&bound[s]);
                rn += count[s];
                right_cost[s] = half_area(&rb) * rn as f64;
            }
            let (mut lb, mut ln) = (Aabb::EMPTY, 0usize);
            for s in 1..BINS {
                lb = lb.union(&bound[s - 1]);
                ln += count[s - 1];
                if ln == 0 || ln == hi - lo {
                    continue;
                }
                let cost = half_area(&lb) * ln as f64 + right_cost[s];
                if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, s));
                }
            }
        }
        let (_, axis, plane) = best?;
        let (c0, ext) = (cb.min[axis], cb.max[axis] - cb.min[axis]);
        let centroids = &self.centroids;
        let part = &mut self.items[lo..hi];
        let mut left = 0;
        for k in 0..part.len() {
            if bin_of(centroids[part[k] as usize][axis], c0, ext) < plane {
                part.swap(left, k);
                left += 1;
            }
        }
        Some(lo + left)
    }

    /// Splits `items[lo..hi]` in half by centroid along the longest axis of the centroids'
    /// bounds (ties by item index, so equal boxes split too).
    fn median_split(&mut self, lo: usize, hi: usize) -> usize {
        let mut cb = Aabb::EMPTY;
        for &i in &self.items[lo..hi] {
            cb.include(self.centroids[i as usize]);
        }
        let size = cb.size();
        let axis = if size.x >= size.y && size.x >= size.z {
            0
        } else if size.y >= size.z {
            1
        } else {
            2
        };
        let mid = (hi - lo) / 2;
        let centroids = &self.centroids;
        self.items[lo..hi].select_nth_unstable_by(mid, |&a, &b| {
            centroids[a as usize][axis]
                .total_cmp(&centroids[b as usize][axis])
                .then(a.cmp(&b))
        });
        lo + mid
    }
}

/// The bin of a centroid coordinate `c` in `[c0, c0 + ext]`.
fn bin_of(c: f64, c0: f64, ext: f64) -> usize {
    (((c - c0) / ext * BINS as f64) as usize).min(BINS - 1)
}

/// Half the surface area of a box (0 for an empty one): the SAH's probability weight.
fn half_area(b: &Aabb) -> f64 {
    let s = b.size();
    s.x * s.y + s.y * s.z + s.z * s.x
}

/// The box's centre with each coordinate made finite (NaN to 0, infinities to +-f64::MAX), so
/// that unbounded boxes still bin.
fn centroid(b: &Aabb) -> DVec3 {
    let c = b.center();
    DVec3::from_array(c.to_array().map(|v| {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(-f64::MAX, f64::MAX)
        }
    }))
}

/// The largest f32 at most `v`.
fn f32_down(v: f64) -> f32 {
    let f = v as f32;
    if f as f64 > v { f.next_down() } else { f }
}

/// The smallest f32 at least `v`.
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if (f as f64) < v { f.next_up() } else { f }
}

#[cfg(test)]
mod tests;
