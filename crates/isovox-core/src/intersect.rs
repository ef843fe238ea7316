//! Ray / boundary-face intersection: the CPU f64 reference of the ray-caster's first pass.
//!
//! For every pixel ray the ray-caster needs ALL intersections of the ray with the boundary faces
//! of every block, refined on the exact spline face, sorted by depth and paired into in/out
//! segments per block. This module is that pass on the CPU; the WGSL mirror follows it line for
//! line, so the per-ray code is loop-based with fixed caps, no recursion and no allocation except
//! the caller's output vectors.
//!
//! The pipeline:
//! 1. [`PatchSet::new`] (once per model): per block and face the exact face surface
//!    ([`SplineVolume::face`](crate::volume::SplineVolume::face)); faces that are no boundary are
//!    skipped ([`SkipReason`]: collapsed faces such as a cylinder axis, and periodic seams where the
//!    `min` and `max` faces of one axis coincide). Every face is split into its Bezier elements and
//!    each element uniformly into `n_s x n_t` sub-patches (at least [`PatchOptions::subdivisions`],
//!    more where the element turns by more than [`PatchOptions::max_turn_deg`]). Each sub-patch
//!    gets two conservative boxes around its rational Bezier control points (convex hull
//!    property, weights > 0), grown by `1e-9` of the block size: axis-aligned (for the screen
//!    tiles) and oriented ([`OrientedBox`]: along the sub-patch's `s` direction and normal).
//!    The oriented box is what keeps rays that miss from Newton: a sub-patch oblique to the axes
//!    fills a fraction of its axis-aligned box (measured on the twisted bar: of the random rays
//!    through a sub-patch's axis-aligned box 52% cross its oriented box; in case C a quarter of
//!    the Newton runs had missed, at 17 evaluations each, and the GPU's first pass took 785 ms,
//!    now 362 ms).
//! 2. [`intersect_patch`]: slab tests on the two boxes, then damped Newton on the Bezier form of
//!    the sub-patch's element, clamped to the element, `F(a, b, lambda) = P(a, b) - (o + lambda
//!    d)`, from the sub-patch centre ([`newton`]), kept if
//!    the sub-patch owns the root ([`owns`]). Where the ray is nearly tangent to a curved sub-patch
//!    it can cross it twice at nearby points, so [`intersect_ray`] then also starts Newton from the
//!    sub-patch's corners and edge midpoints ([`TANGENT_SEEDS`]).
//! 3. [`intersect_ray`]: every sub-patch (brute force; a BVH or screen tiles are a later
//!    optimisation, the per-patch work stays the same), hits sorted by depth, then deduplicated
//!    per block (a ray through an edge or corner hits two or three faces of one block at one
//!    point; a root on a sub-patch border can be found by both sub-patches).
//! 4. [`pair_segments`]: per block, hits in depth order pair (1st, 2nd), (3rd, 4th), ... Face
//!    orientation is never used (real files have left-handed blocks); an odd count drops the most
//!    grazing hit and counts it.
//!
//! Measured on the built-in models (tests/intersect.rs): 0 unpaired hits and 0 missed segments
//! in 12,000 random rays and in 120,000 rays aimed at points within 1e-6..1e-2 of a face (many of
//! them grazing); roots are accurate to rounding (`|o + lambda d - S(st)|` below 1e-15).
//!
//! Limits:
//! - Newton finds roots, it does not prove there are no more: a ray crossing one sub-patch
//!   several times within a hair's breadth can still lose a root (then [`pair_segments`] drops
//!   one hit and counts it). Without the tangent seeds about 0.5 % of the grazing rays above did.
//! - Pairing assumes that the ray starts outside every block; a camera inside a block (or on a
//!   face) is handled by locating the eye once per frame ([`start_points`]) and adding a start
//!   hit at `near` for each block that contains it.
//! - Before dedup a ray collects every verified root of every Newton run: on the built-in models
//!   up to about 5 times the final count on average (tangent seeds), which sizes a GPU hit array
//!   unless it deduplicates on insertion.
//! - Seams are detected only for identical parametrisations of the `min` and `max` faces of one
//!   axis (a closed periodic direction); other coinciding faces are treated as boundaries.

pub use crate::bezier::bernstein;
use crate::bezier::{bezier_1d, elevate_once};
use crate::inversion::newton_step;
use crate::knots::MAX_ORDER;
use crate::model::Model;
use crate::volume::{Aabb, Face, SplineSurface, SurfaceDerivs};
use glam::{DMat3, DVec3};

/// Hard cap on sub-patches per element and direction (adaptive subdivision never exceeds it).
pub const MAX_SUBDIVISIONS: u32 = 16;
/// Step halvings tried before a Newton step counts as failed (the iteration then stops).
pub const MAX_HALVINGS: u32 = 6;
/// Newton steps taken after `|F| <= tol` while `|F|` still decreases: the root is then accurate
/// to rounding, so two runs that find one root agree to far better than `merge_tol` even for a
/// grazing ray (where `|F| <= tol` alone leaves `tol / |cos theta|` of play along the ray).
pub const POLISH_ITERS: u32 = 2;
/// Relative margin (of the sub-patch's parameter extent) by which a root may lie outside its
/// sub-patch and still be accepted. A root on a shared border is then found by both neighbours
/// (dedup merges them) instead of, through rounding, by neither.
pub const BORDER_EPS: f64 = 1e-9;
/// Units of rounding in the residual floor of [`newton`]: `|F|` below
/// `RESIDUAL_FLOOR_ULPS * eps * (|S_s| max(|s|, 1) + |S_t| max(|t|, 1) + |S|)` (in the face
/// parameters `s, t`, whatever coordinates Newton works in) is as small as the face can be
/// evaluated at representable parameters and coordinates, so it counts as converged even where
/// `tol` is smaller: in f32 (the WGSL twin, `eps` = 2^-23) where a strongly non-uniform rational
/// parametrisation (weights 0.05..20) makes `|S_s|` large, and in f64 for a model far from the
/// origin (1e6 away, size 1: `tol` = 1e-10 is below the coordinates' rounding; the GPU rebases
/// coordinates to the model's centre, the CPU reference does not).
pub const RESIDUAL_FLOOR_ULPS: f64 = 8.0;
/// `|cos theta|` at or below which a hit counts as tangent (the ray runs along the face there):
/// [`pair_segments`] drops tangent hits where the transversal ones pair up by themselves.
pub const TANGENT_COS: f64 = 1e-4;
/// Angle (radians) added to a sub-patch's normal cone before a ray counts as transversal to it.
pub const CONE_MARGIN: f64 = 0.1;

/// How faces are cut into sub-patches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchOptions {
    /// Sub-patches per Bezier element and direction, at least (default 2).
    pub subdivisions: u32,
    /// Largest turning (degrees) of the face's tangent or normal across one sub-patch: an element
    /// that turns more gets more sub-patches in that direction (default 20).
    pub max_turn_deg: f64,
    /// Cap of the adaptive count per element and direction (default 8, at most
    /// [`MAX_SUBDIVISIONS`]).
    pub max_subdivisions: u32,
}

impl Default for PatchOptions {
    fn default() -> Self {
        Self {
            subdivisions: 2,
            max_turn_deg: 20.0,
            max_subdivisions: 8,
        }
    }
}

/// Newton and hit-list options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntersectOptions {
    /// Newton iteration cap (default 20).
    pub max_iters: u32,
    /// Absolute residual `|S(s,t) - (o + lambda d)|` under which a root counts as found.
    pub tol: f64,
    /// Two hits of one block closer than this (a distance) are one hit.
    pub merge_tol: f64,
    /// Hits with `lambda < near` are ignored (the near plane, in units of `|d|`).
    pub near: f64,
    /// Also try the [`TANGENT_SEEDS`] where the ray is nearly tangent to a sub-patch (default).
    pub tangent_seeds: bool,
    /// End a run that has not converged at a stationary point, where the step would move the
    /// residual by at most the tolerance and by at most
    /// [`crate::inversion::STATIONARY_RATIO`] of it (a step with a frozen coordinate or a
    /// least-squares one), as [`crate::inversion::InversionOptions::stop_at_stationary`]
    /// does: a miss, typically the ray's closest approach to the element with a coordinate frozen
    /// at its border. Default on; off runs every miss to the cap. Measured on the four cases'
    /// centre-seed runs (f32 tolerances): misses took 16 to 18 evaluations, now 3 to 5, and the
    /// same runs converge to the same roots.
    pub stop_at_stationary: bool,
}

impl IntersectOptions {
    /// The reference options for a model of size `model_size` (bounding-box diagonal).
    pub fn reference(model_size: f64) -> Self {
        let size = model_size.max(f64::MIN_POSITIVE);
        Self {
            max_iters: 20,
            tol: 1e-10 * size,
            merge_tol: 1e-7 * size,
            near: 0.0,
            tangent_seeds: true,
            stop_at_stationary: true,
        }
    }
}

/// One sub-patch of a boundary face: a rectangle of one Bezier element's parameter box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePatch {
    pub block: u32,
    pub face: Face,
    /// Parameter rectangle `[st_lo, st_hi]` on the face (a sub-rectangle of one element).
    pub st_lo: [f64; 2],
    pub st_hi: [f64; 2],
    /// Whether `st_hi[k]` is the upper end of the face's domain (closed there, open elsewhere).
    pub at_end: [bool; 2],
    /// The volume parameter of the face's fixed axis (its domain end).
    pub fixed: f64,
    /// Conservative box: the Bezier control points of the sub-patch, grown by 1e-9 block size.
    pub bbox: Aabb,
    /// Conservative oriented box around the same control points, aligned with the sub-patch
    /// (its `s` direction, `normal`): much tighter than `bbox` for a sub-patch oblique to the
    /// axes, so that fewer rays that miss it reach Newton.
    pub obb: OrientedBox,
    /// Unit normal `S_s x S_t` at the sub-patch centre (zero where that is degenerate).
    pub normal: DVec3,
    /// Estimated half-angle (radians) of the cone of normals over the sub-patch around `normal`
    /// (sampled, not a bound; `PI / 2` where unknown). A ray whose angle with the tangent plane
    /// exceeds `cone + CONE_MARGIN` is taken to cross the sub-patch at most once.
    pub cone: f64,
    /// The sub-patch's element (the face's polynomial piece it lies in) as a rational Bezier
    /// patch on the element's local square: Newton evaluates this, not the face spline (no knot
    /// search), and may move across the sub-patch's neighbours in the element.
    pub bez: BezierPatch,
    /// The element's parameter rectangle `[element_lo, element_hi]` on the face.
    pub element_lo: [f64; 2],
    pub element_hi: [f64; 2],
}

/// A box with orthonormal axes `axes[k]` around `centre`: the points `x` with
/// `lo[k] <= axes[k] . (x - centre) <= hi[k]`. Axis 2 is the sub-patch normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientedBox {
    pub centre: DVec3,
    pub axes: [DVec3; 3],
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl OrientedBox {
    /// The whole space (a sub-patch without a usable frame: only its `bbox` culls).
    pub const UNBOUNDED: OrientedBox = OrientedBox {
        centre: DVec3::ZERO,
        axes: [DVec3::X, DVec3::Y, DVec3::Z],
        lo: [f64::NEG_INFINITY; 3],
        hi: [f64::INFINITY; 3],
    };

    /// Around the control points of `bez` (weights > 0: the convex hull contains the patch),
    /// with axis 2 along the unit `normal` and axis 0 along the net's `s` direction projected
    /// off it; grown by `grow` on every side. Unbounded where the frame degenerates.
    pub fn around(bez: &BezierPatch, normal: DVec3, grow: f64) -> OrientedBox {
        let [na, nb] = bez.order;
        let p = |i: usize, j: usize| bez.control_point(i, j);
        let s_dir = p(na - 1, 0) + p(na - 1, nb - 1) - p(0, 0) - p(0, nb - 1);
        let e0 = s_dir - s_dir.dot(normal) * normal;
        if !(normal.length() > 0.5 && e0.length() > 0.0 && e0.is_finite()) {
            return OrientedBox::UNBOUNDED;
        }
        let e0 = e0.normalize();
        let axes = [e0, normal.cross(e0), normal];
        let centre = p(0, 0);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for j in 0..nb {
            for i in 0..na {
                let q = p(i, j) - centre;
                for k in 0..3 {
                    let v = axes[k].dot(q);
                    lo[k] = lo[k].min(v - grow);
                    hi[k] = hi[k].max(v + grow);
                }
            }
        }
        OrientedBox {
            centre,
            axes,
            lo,
            hi,
        }
    }

    /// The ray's interval inside the box, `None` if it misses: [`ray_box`] in the box's frame
    /// (the whole ray for [`OrientedBox::UNBOUNDED`]). Twin of the oriented half of
    /// `patch_interval` in raycast.wgsl.
    pub fn ray_interval(&self, origin: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        if !self.lo[0].is_finite() {
            return Some((f64::NEG_INFINITY, f64::INFINITY));
        }
        let local = |v: DVec3| {
            DVec3::new(
                self.axes[0].dot(v),
                self.axes[1].dot(v),
                self.axes[2].dot(v),
            )
        };
        let frame_box = Aabb {
            min: DVec3::from_array(self.lo),
            max: DVec3::from_array(self.hi),
        };
        ray_box(&frame_box, local(origin - self.centre), local(dir))
    }
}

/// Why a face got no patches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkipReason {
    /// Collapsed to a curve or a point (a cylinder axis): no intersections of positive measure,
    /// and Newton is singular there.
    Degenerate,
    /// Coincides with the opposite face of the same block (a closed, periodic direction such as
    /// a cylinder's angle): an interior seam, not a boundary.
    Seam,
}

/// A face without patches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SkippedFace {
    pub block: u32,
    pub face: Face,
    pub reason: SkipReason,
}

/// All boundary sub-patches of a model, with the exact face surfaces they refer to.
#[derive(Clone, Debug)]
pub struct PatchSet {
    pub patches: Vec<FacePatch>,
    /// Per block, per face (in [`Face::ALL`] order): the face surface, `None` if skipped.
    pub faces: Vec<[Option<SplineSurface>; 6]>,
    /// The faces that were skipped, and why.
    pub skipped: Vec<SkippedFace>,
}

/// One ray/face intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter: the point is `o + lambda d`.
    pub lambda: f64,
    pub block: u32,
    pub face: Face,
    /// Face parameter.
    pub st: [f64; 2],
    /// The volume parameter: the face axis fixed at its domain end, the free axes from `st`.
    pub uvw: [f64; 3],
    /// `S(st)`, on the exact face (within `tol` of the ray).
    pub point: DVec3,
    /// Cosine of the angle between `d` and the face normal `S_s x S_t` (0 where degenerate):
    /// near 0 for a grazing hit. Its sign depends on the face's parametrisation, not on in/out.
    pub cos_theta: f64,
}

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
fn start_hit(start: &StartPoint, origin: DVec3, dir: DVec3, near: f64) -> Hit {
    Hit {
        lambda: near,
        block: start.block,
        face: Face::UMin,
        st: [start.uvw[1], start.uvw[2]],
        uvw: start.uvw,
        point: origin + near * dir,
        cos_theta: f64::MAX,
    }
}

/// The part of a ray inside one block: `[lambda_in, lambda_out]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub block: u32,
    pub lambda_in: f64,
    pub lambda_out: f64,
    pub uvw_in: [f64; 3],
    pub uvw_out: [f64; 3],
}

/// What [`pair_segments`] had to repair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PairStats {
    /// Hits dropped because their block had an odd number of hits (one per such block).
    pub unpaired: u32,
}

// ---------------------------------------------------------------------------------------------
// Bezier extraction.
// ---------------------------------------------------------------------------------------------

/// A rational Bezier patch in homogeneous form: `hom[i + MAX_ORDER * j] = (w x, w y, w z, w)`,
/// `i < order[0]`, `j < order[1]`, on the local parameter square `[0, 1]^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BezierPatch {
    pub order: [usize; 2],
    pub hom: [[f64; 4]; MAX_ORDER * MAX_ORDER],
}

/// Homogeneous control value of surface control point `idx`.
fn surface_hom(surface: &SplineSurface, idx: usize) -> [f64; 4] {
    let dim = surface.dim();
    let w = surface.weights().map_or(1.0, |w| w[idx]);
    let c = &surface.coefs()[idx * dim..(idx + 1) * dim];
    let mut h = [0.0, 0.0, 0.0, w];
    for d in 0..dim.min(3) {
        h[d] = c[d] * w;
    }
    h
}

/// The rational Bezier patch of `surface` on the parameter rectangle `[st_lo, st_hi]`, which must
/// lie inside the knot spans `spans` (one element).
pub fn sub_patch_bezier(
    surface: &SplineSurface,
    spans: [usize; 2],
    st_lo: [f64; 2],
    st_hi: [f64; 2],
) -> BezierPatch {
    let kv = surface.knots();
    let o = [kv[0].order(), kv[1].order()];
    let na = surface.n_ctrl()[0];
    // First along s, for each of the order[1] active rows.
    let mut rows = [[[0.0; 4]; MAX_ORDER]; MAX_ORDER]; // rows[b][m]
    for b in 0..o[1] {
        let j = spans[1] + b + 1 - o[1];
        let mut ctrl = [[0.0; 4]; MAX_ORDER];
        for (a, c) in ctrl.iter_mut().enumerate().take(o[0]) {
            let i = spans[0] + a + 1 - o[0];
            *c = surface_hom(surface, i + na * j);
        }
        rows[b] = bezier_1d(&kv[0], spans[0], &ctrl, st_lo[0], st_hi[0]);
    }
    // Then along t, for each Bezier column m.
    let mut out = BezierPatch {
        order: o,
        hom: [[0.0; 4]; MAX_ORDER * MAX_ORDER],
    };
    for m in 0..o[0] {
        let mut ctrl = [[0.0; 4]; MAX_ORDER];
        for b in 0..o[1] {
            ctrl[b] = rows[b][m];
        }
        let col = bezier_1d(&kv[1], spans[1], &ctrl, st_lo[1], st_hi[1]);
        for n in 0..o[1] {
            out.hom[m + MAX_ORDER * n] = col[n];
        }
    }
    out
}

impl BezierPatch {
    /// Projected control point `(i, j)`.
    pub fn control_point(&self, i: usize, j: usize) -> DVec3 {
        let h = self.hom[i + MAX_ORDER * j];
        DVec3::new(h[0], h[1], h[2]) / h[3]
    }
    /// Box of the projected control points: contains the patch (weights > 0).
    pub fn bbox(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for j in 0..self.order[1] {
            for i in 0..self.order[0] {
                b.include(self.control_point(i, j));
            }
        }
        b
    }
    /// Point at local parameter `(a, b)` in `[0, 1]^2`.
    pub fn point(&self, ab: [f64; 2]) -> DVec3 {
        self.eval(ab).point
    }

    /// Point and first derivatives in the local coordinates `ab` (clamped to `[0, 1]^2`): the
    /// tensor-product Bernstein sum in homogeneous form, then projected. Twin of `patch_eval` in
    /// `shaders/faces.wgsl` (which evaluates the patch [`BezierPatch::elevated`] to one order).
    pub fn eval(&self, ab: [f64; 2]) -> SurfaceDerivs {
        let ab = ab.map(|v| v.clamp(0.0, 1.0));
        let (bs, dbs) = bernstein(self.order[0], ab[0]);
        let (bt, dbt) = bernstein(self.order[1], ab[1]);
        let mut acc = [[0.0f64; 4]; 3]; // value, d/da, d/db; xyz + w
        for j in 0..self.order[1] {
            for i in 0..self.order[0] {
                let h = self.hom[i + MAX_ORDER * j];
                let f = [bs[i] * bt[j], dbs[i] * bt[j], bs[i] * dbt[j]];
                SurfaceDerivs::accumulate(&mut acc, f, h);
            }
        }
        SurfaceDerivs::from_homogeneous(&acc)
    }

    /// The same patch with `order` control points per direction (degree elevation, exact; at
    /// least the patch's own orders): the GPU evaluates every sub-patch at one order.
    pub fn elevated(&self, order: usize) -> BezierPatch {
        let order = order.clamp(1, MAX_ORDER);
        let mut out = *self;
        for dir in 0..2 {
            while out.order[dir] < order {
                let n = out.order[dir]; // degree n - 1 -> n
                let at = |i: usize, k: usize| {
                    if dir == 0 {
                        i + MAX_ORDER * k
                    } else {
                        k + MAX_ORDER * i
                    }
                };
                let other = out.order[1 - dir];
                for k in 0..other {
                    let mut old = [[0.0; 4]; MAX_ORDER];
                    for (i, o) in old.iter_mut().enumerate().take(n) {
                        *o = out.hom[at(i, k)];
                    }
                    let new = elevate_once(&old, n);
                    for (i, q) in new.iter().enumerate().take(n + 1) {
                        out.hom[at(i, k)] = *q;
                    }
                }
                out.order[dir] = n + 1;
            }
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Patch set.
// ---------------------------------------------------------------------------------------------

fn angle(a: DVec3, b: DVec3) -> f64 {
    let (la, lb) = (a.length(), b.length());
    if la <= f64::MIN_POSITIVE || lb <= f64::MIN_POSITIVE || !(la * lb).is_finite() {
        return 0.0;
    }
    (a.dot(b) / (la * lb)).clamp(-1.0, 1.0).acos()
}

/// Surface samples per element and direction (intervals) for the turning estimate.
const TURN_SAMPLES: usize = 8;

/// Turning of the face's tangent and normal across the element `[s0, s1] x [t0, t1]`, per
/// direction (radians): the largest, over the sample rows, of the summed angles between
/// consecutive sampled tangents or normals along that direction.
fn element_turning(surface: &SplineSurface, s: (f64, f64), t: (f64, f64)) -> [f64; 2] {
    const N: usize = TURN_SAMPLES + 1;
    let mut ds = [[DVec3::ZERO; N]; N];
    let mut dt = [[DVec3::ZERO; N]; N];
    let mut nn = [[DVec3::ZERO; N]; N];
    for j in 0..N {
        for i in 0..N {
            let a = s.0 + (s.1 - s.0) * i as f64 / TURN_SAMPLES as f64;
            let b = t.0 + (t.1 - t.0) * j as f64 / TURN_SAMPLES as f64;
            let e = surface.eval([a, b]);
            ds[i][j] = e.ds;
            dt[i][j] = e.dt;
            nn[i][j] = e.ds.cross(e.dt);
        }
    }
    let mut turn = [0.0f64; 2];
    for j in 0..N {
        let (mut tan, mut nor) = (0.0, 0.0);
        for i in 0..N - 1 {
            tan += angle(ds[i][j], ds[i + 1][j]);
            nor += angle(nn[i][j], nn[i + 1][j]);
        }
        turn[0] = turn[0].max(tan).max(nor);
    }
    for i in 0..N {
        let (mut tan, mut nor) = (0.0, 0.0);
        for j in 0..N - 1 {
            tan += angle(dt[i][j], dt[i][j + 1]);
            nor += angle(nn[i][j], nn[i][j + 1]);
        }
        turn[1] = turn[1].max(tan).max(nor);
    }
    turn
}

/// Unit normal at the sub-patch centre and the half-angle of the cone around it that holds the
/// normals sampled on a 5 x 5 grid over the sub-patch (a heuristic, not a bound: it only decides
/// whether extra Newton seeds are tried).
fn normal_cone(surface: &SplineSurface, lo: [f64; 2], hi: [f64; 2]) -> (DVec3, f64) {
    const N: usize = 4;
    let c = surface.eval([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]);
    let n = c.ds.cross(c.dt);
    let len = n.length();
    if !(len > 0.0 && len.is_finite()) {
        return (DVec3::ZERO, std::f64::consts::FRAC_PI_2);
    }
    let n = n / len;
    let mut cone = 0.0f64;
    for j in 0..=N {
        for i in 0..=N {
            let a = lo[0] + (hi[0] - lo[0]) * i as f64 / N as f64;
            let b = lo[1] + (hi[1] - lo[1]) * j as f64 / N as f64;
            let e = surface.eval([a, b]);
            let m = e.ds.cross(e.dt);
            if m.length() > 1e-12 * len {
                cone = cone.max(angle(n, m));
            }
        }
    }
    (n, cone.min(std::f64::consts::FRAC_PI_2))
}

/// Whether the face surface is collapsed to a curve or a point: its control points span at most
/// one direction above `1e-9 size`, or the control net's area is below `1e-12 size^2`.
pub fn is_degenerate(surface: &SplineSurface, size: f64) -> bool {
    let [na, nb] = surface.n_ctrl();
    let pt = |i: usize, j: usize| {
        let h = surface_hom(surface, i + na * j);
        DVec3::new(h[0], h[1], h[2]) / h[3]
    };
    let mut b = Aabb::EMPTY;
    for j in 0..nb {
        for i in 0..na {
            b.include(pt(i, j));
        }
    }
    let ext = b.size();
    let big = [ext.x, ext.y, ext.z]
        .iter()
        .filter(|&&e| e > 1e-9 * size)
        .count();
    if big <= 1 {
        return true;
    }
    let mut area = 0.0;
    for j in 0..nb.saturating_sub(1) {
        for i in 0..na.saturating_sub(1) {
            let d1 = pt(i + 1, j + 1) - pt(i, j);
            let d2 = pt(i, j + 1) - pt(i + 1, j);
            area += 0.5 * d1.cross(d2).length();
        }
    }
    area.is_nan() || area < 1e-12 * size * size
}

/// Whether two faces are the same surface with the same parametrisation (a periodic seam):
/// equal knots, control points within `tol`, proportional weights.
fn same_surface(a: &SplineSurface, b: &SplineSurface, tol: f64) -> bool {
    if a.n_ctrl() != b.n_ctrl() || a.dim() != b.dim() {
        return false;
    }
    for k in 0..2 {
        let (ka, kb) = (&a.knots()[k], &b.knots()[k]);
        if ka.order() != kb.order() || ka.knots() != kb.knots() {
            return false;
        }
    }
    let [na, nb] = a.n_ctrl();
    let (w0a, w0b) = (surface_hom(a, 0)[3], surface_hom(b, 0)[3]);
    for idx in 0..na * nb {
        let (ha, hb) = (surface_hom(a, idx), surface_hom(b, idx));
        let pa = DVec3::new(ha[0], ha[1], ha[2]) / ha[3];
        let pb = DVec3::new(hb[0], hb[1], hb[2]) / hb[3];
        if pa.distance(pb) > tol {
            return false;
        }
        if (ha[3] * w0b - hb[3] * w0a).abs() > 1e-9 * (ha[3] * w0b).abs() {
            return false;
        }
    }
    true
}

impl PatchSet {
    /// Builds the boundary sub-patches of every block of `model`.
    pub fn new(model: &Model, opts: &PatchOptions) -> PatchSet {
        let mut patches = Vec::new();
        let mut faces = Vec::with_capacity(model.blocks.len());
        let mut skipped = Vec::new();
        let min_sub = opts.subdivisions.clamp(1, MAX_SUBDIVISIONS);
        let max_sub = opts.max_subdivisions.clamp(min_sub, MAX_SUBDIVISIONS);
        let max_turn = opts.max_turn_deg.to_radians();
        for (bi, block) in model.blocks.iter().enumerate() {
            let bi = bi as u32;
            let size = block.bbox().diagonal().max(f64::MIN_POSITIVE);
            let vdom = block.geometry.domain();
            let mut surfs: [Option<SplineSurface>; 6] =
                Face::ALL.map(|f| Some(block.geometry.face(f)));
            for f in Face::ALL {
                if surfs[f as usize]
                    .as_ref()
                    .is_some_and(|s| is_degenerate(s, size))
                {
                    surfs[f as usize] = None;
                    skipped.push(SkippedFace {
                        block: bi,
                        face: f,
                        reason: SkipReason::Degenerate,
                    });
                }
            }
            for axis in 0..3 {
                let (lo, hi) = (2 * axis, 2 * axis + 1);
                let seam = match (&surfs[lo], &surfs[hi]) {
                    (Some(a), Some(b)) => same_surface(a, b, 1e-9 * size),
                    _ => false,
                };
                if seam {
                    surfs[lo] = None;
                    surfs[hi] = None;
                    for f in [Face::ALL[lo], Face::ALL[hi]] {
                        skipped.push(SkippedFace {
                            block: bi,
                            face: f,
                            reason: SkipReason::Seam,
                        });
                    }
                }
            }
            for f in Face::ALL {
                let Some(surface) = &surfs[f as usize] else {
                    continue;
                };
                let dom = surface.domain();
                let (a0, a1) = vdom[f.axis()];
                let fixed = if f.is_max() { a1 } else { a0 };
                let el = [surface.knots()[0].elements(), surface.knots()[1].elements()];
                for &(tspan, t0, t1) in &el[1] {
                    for &(sspan, s0, s1) in &el[0] {
                        let turn = element_turning(surface, (s0, s1), (t0, t1));
                        let element = sub_patch_bezier(surface, [sspan, tspan], [s0, t0], [s1, t1]);
                        let n = turn.map(|a| {
                            let want = (a / max_turn).ceil();
                            if want.is_finite() {
                                (want as u32).clamp(min_sub, max_sub)
                            } else {
                                min_sub
                            }
                        });
                        for jt in 0..n[1] {
                            for is in 0..n[0] {
                                let frac = |k: u32, n: u32, a: f64, b: f64| {
                                    if k == n {
                                        b
                                    } else {
                                        a + (b - a) * k as f64 / n as f64
                                    }
                                };
                                let st_lo = [frac(is, n[0], s0, s1), frac(jt, n[1], t0, t1)];
                                let st_hi =
                                    [frac(is + 1, n[0], s0, s1), frac(jt + 1, n[1], t0, t1)];
                                let bez = sub_patch_bezier(surface, [sspan, tspan], st_lo, st_hi);
                                let (normal, cone) = normal_cone(surface, st_lo, st_hi);
                                patches.push(FacePatch {
                                    block: bi,
                                    face: f,
                                    st_lo,
                                    st_hi,
                                    at_end: [st_hi[0] >= dom[0].1, st_hi[1] >= dom[1].1],
                                    fixed,
                                    bbox: bez.bbox().expanded(1e-9 * size),
                                    obb: OrientedBox::around(&bez, normal, 1e-9 * size),
                                    normal,
                                    cone,
                                    bez: element,
                                    element_lo: [s0, t0],
                                    element_hi: [s1, t1],
                                });
                            }
                        }
                    }
                }
            }
            faces.push(surfs);
        }
        PatchSet {
            patches,
            faces,
            skipped,
        }
    }

    /// The face surface of a patch (always present for a patch of this set).
    pub fn surface(&self, patch: &FacePatch) -> Option<&SplineSurface> {
        self.faces
            .get(patch.block as usize)
            .and_then(|f| f[patch.face as usize].as_ref())
    }
}

// ---------------------------------------------------------------------------------------------
// Per ray.
// ---------------------------------------------------------------------------------------------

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

fn make_hit(patch: &FacePatch, lambda: f64, st: [f64; 2], dir: DVec3) -> Hit {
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
/// then deduplicated: a hit of the same block as an earlier kept hit within `merge_tol` of it is
/// dropped (edges and corners, shared sub-patch borders, a root found from several seeds); hits
/// of different blocks at one point (a shared face) are all kept.
///
/// Per sub-patch: [`intersect_patch`] (box, Newton from the centre, ownership); where the ray is
/// [`near_tangent`] to the sub-patch (and `opts.tangent_seeds`), also Newton from each of the
/// [`TANGENT_SEEDS`], keeping any verified root on the element (the second root of a near-tangent
/// pair may belong to a neighbour whose own seeds all lie on the other side of the fold).
///
/// Brute force over every patch; a BVH over the patch boxes or per-tile patch lists are a later
/// optimisation that changes which patches are tested, not what a patch test does.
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
    out.extend(starts.iter().map(|s| start_hit(s, origin, dir, opts.near)));
    for patch in &set.patches {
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
            out.push(make_hit(patch, lambda, st, dir));
        }
        if opts.tangent_seeds && near_tangent(patch, dir) {
            stats.tangent += 1;
            for ab in TANGENT_SEEDS {
                stats.newton += 1;
                if let Some((lambda, st)) =
                    newton(patch, origin, dir, opts, ab, l_mid, &mut stats.evaluations)
                {
                    out.push(make_hit(patch, lambda, st, dir));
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
            if hk.block == hi.block && hk.point.distance(hi.point) <= opts.merge_tol {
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

/// Pairs the hits of each block, in depth order, into segments `(1st, 2nd), (3rd, 4th), ...`,
/// into `out` (cleared first, sorted by `lambda_in`, ties by block). `hits` must be sorted by
/// depth (as [`intersect_ray`] leaves them). Face orientation is never used. Where a block's
/// transversal hits (`|cos_theta| > TANGENT_COS`) are even, its tangent hits are touches (a ray
/// along a planar face finds a root on every sub-patch it runs over) and are dropped. Otherwise a
/// block with an odd number of hits (a missed root) drops its most grazing hit (smallest
/// `|cos_theta|`; ties: the later one), counted in [`PairStats::unpaired`].
pub fn pair_segments(hits: &[Hit], out: &mut Vec<Segment>) -> PairStats {
    out.clear();
    let mut stats = PairStats::default();
    for i in 0..hits.len() {
        let b = hits[i].block;
        if hits[..i].iter().any(|h| h.block == b) {
            continue; // not the first hit of its block
        }
        let mut count = 0usize;
        let mut transversal = 0usize;
        let mut drop = usize::MAX;
        let mut drop_cos = f64::INFINITY;
        for (k, h) in hits.iter().enumerate().skip(i) {
            if h.block == b {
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
            if h.block != b || k == drop || touch {
                continue;
            }
            match open {
                None => open = Some(k),
                Some(a) => {
                    let ha = &hits[a];
                    out.push(Segment {
                        block: b,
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
