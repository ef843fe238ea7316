//! Ray / boundary-face intersection: the CPU f64 reference of the ray-caster's first pass.
//!
//! For every pixel ray the ray-caster needs ALL intersections of the ray with the boundary faces
//! of every block, refined on the exact spline face, sorted by depth and paired into in/out
//! segments per block. This module is that pass on the CPU; its WGSL twin
//! (`shaders/intersect.wgsl`) follows it line for line, so the per-ray code is loop-based with
//! fixed caps, no recursion and no allocation except the caller's output vectors.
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
//!    fills only a fraction of its axis-aligned box, and a miss runs Newton to its cap.
//! 2. [`intersect_patch`]: slab tests on the two boxes, then damped Newton on the Bezier form of
//!    the sub-patch's element, clamped to the element, `F(a, b, lambda) = P(a, b) - (o + lambda
//!    d)`, from the sub-patch centre ([`newton`]), kept if
//!    the sub-patch owns the root ([`owns`]). Where the ray is nearly tangent to a curved sub-patch
//!    it can cross it twice at nearby points, so [`intersect_ray`] then also starts Newton from the
//!    sub-patch's corners and edge midpoints ([`TANGENT_SEEDS`]).
//! 3. [`intersect_ray`]: every sub-patch (the GPU narrows them to the pixel's screen tile; the
//!    per-patch work is the same), hits sorted by depth, then deduplicated
//!    per block (a ray through an edge or corner hits two or three faces of one block at one
//!    point; a root on a sub-patch border can be found by both sub-patches).
//! 4. [`pair_segments`]: per block, hits in depth order pair (1st, 2nd), (3rd, 4th), ... Face
//!    orientation is never used (real files have left-handed blocks); an odd count drops the most
//!    grazing hit and counts it.
//!
//! `tests/intersect.rs` holds on the built-in models: 0 unpaired hits and 0 missed segments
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
    /// at its border. Default on; off runs every miss to the cap (converging runs find the same
    /// roots either way).
    pub stop_at_stationary: bool,
    /// Intersect the model's boundary faces alone and pair hits per conforming component
    /// ([`crate::topology::Topology::component`]): a segment then runs through the union of the
    /// component's blocks and the march crosses interfaces (default, the direct method). Off:
    /// every face of every block, hits paired per block (the grid methods, whose segments end
    /// at every face).
    pub boundary_only: bool,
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
            boundary_only: true,
        }
    }

    /// The key hits of `block` are de-duplicated and paired by: its component where
    /// [`IntersectOptions::boundary_only`], else the block itself.
    pub fn pairing_key(&self, topology: &crate::topology::Topology, block: u32) -> u32 {
        if self.boundary_only {
            topology.component[block as usize]
        } else {
            block
        }
    }
}

mod patches;
mod ray;

pub use patches::*;
pub use ray::*;

/// One ray/face intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter: the point is `o + lambda d`.
    pub lambda: f64,
    pub block: u32,
    /// What the hit is paired by ([`IntersectOptions::pairing_key`]): the block's conforming
    /// component, or the block.
    pub key: u32,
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

/// The part of a ray inside one block, or inside the union of one conforming component's blocks
/// ([`IntersectOptions::boundary_only`]): `[lambda_in, lambda_out]`, entered in `block` at
/// `uvw_in` and left from `block_out` at `uvw_out`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub block: u32,
    pub block_out: u32,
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
