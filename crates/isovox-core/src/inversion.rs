//! Point inversion `x -> (u, v, w)` of a geometry map phi by damped, domain-clamped Newton.
//!
//! Why each safeguard is there (each one is hit by a real file or a fixture case):
//! - **Clamping with frozen coordinates.** B-spline pieces extrapolate past the domain, so plain
//!   Newton can "converge" outside it. We clamp every iterate, and a coordinate that sits on its
//!   bound while the step pushes outward is frozen; the remaining coordinates solve the reduced
//!   least-squares problem. For a point outside the block this converges to the nearest point on
//!   the boundary (projected Gauss-Newton) instead of stalling.
//! - **Singular Jacobians.** Collapsed faces (a cylinder axis) have det J = 0 on a whole face.
//!   Where J is numerically singular the step solves `(J^T J + lambda I) d = J^T r`
//!   (Levenberg-Marquardt) with a tiny lambda, so a rank-deficient J gives the minimum-norm step
//!   rather than NaN; elsewhere the exact solve keeps Newton quadratic, even very near the axis.
//! - **Damping.** A step is accepted only if the residual decreases; otherwise it is halved (up to
//!   `max_halvings` times); a step that cannot decrease the residual ends the iteration.
//! - **Caps and verification.** At most `max_iters` iterations; the result is `Inside` only if the
//!   final residual is below `tol` with a parameter in the domain (it always is: clamped).
//!
//! The WGSL twin is `shaders/spline.wgsl` (`invert_newton`).

use crate::volume::SplineVolume;
use glam::{DMat3, DVec3};

/// Newton options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InversionOptions {
    /// Iteration cap.
    pub max_iters: u32,
    /// Absolute distance `|x - phi(u)|` under which the point counts as found.
    pub tol: f64,
    /// Step halvings tried before giving up on a step.
    pub max_halvings: u32,
    /// End a run that has not converged (as [`InversionStatus::Outside`]) at a stationary
    /// point: where the step would move phi by at most `tol` and by at most [`STATIONARY_RATIO`]
    /// of the residual (`|J step| <= min(tol, 1e-3 |r|)` with `|r| > tol`: only a step with frozen
    /// coordinates or a least-squares one can). There the nearest point is found to within `tol`
    /// and it is no root: typically the nearest point of the domain's boundary to a point outside
    /// the block, where the damped iteration would crawl on until its cap. A run that converges takes the same steps either way. Default on; off runs every such
    /// point to the cap or the halvings (the same points are found, at about twice the
    /// evaluations per run). The WGSL twin (`invert_newton`) always stops.
    pub stop_at_stationary: bool,
}

impl InversionOptions {
    /// Tight options for a volume of size `size` (bounding-box diagonal): the CPU reference.
    pub fn tight(size: f64) -> Self {
        Self {
            max_iters: 50,
            tol: 1e-10 * size.max(f64::MIN_POSITIVE),
            max_halvings: 12,
            stop_at_stationary: true,
        }
    }
}

/// The fraction of the residual under which a step counts as standing still
/// ([`InversionOptions::stop_at_stationary`], [`crate::intersect::IntersectOptions`]): with the
/// absolute bound `tol` alone, a grazing ray on the thin shell lost a root that the crawl reached
/// later. WGSL `STATIONARY_RATIO` (`shaders/spline.wgsl`).
pub const STATIONARY_RATIO: f64 = 1e-3;

/// How an inversion ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InversionStatus {
    /// `|x - phi(u)| <= tol` at a parameter in the domain.
    Inside,
    /// The residual stalled above `tol`: the nearest point found is on the domain boundary, or
    /// no step decreases the residual (a local minimum), or the Newton step would stand still
    /// ([`InversionOptions::stop_at_stationary`]): x is not in the block (from this seed).
    Outside,
    /// The iteration cap was reached while the residual was still decreasing.
    NotConverged,
}

/// Result of one inversion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inversion {
    pub uvw: [f64; 3],
    /// phi(uvw).
    pub point: DVec3,
    /// The Jacobian of phi at `uvw` (columns d/du, d/dv, d/dw).
    pub jac: DMat3,
    /// `|x - phi(uvw)|`.
    pub distance: f64,
    pub iterations: u32,
    pub status: InversionStatus,
}

/// Hadamard ratio `|det J| / (|J e0| |J e1| |J e2|)` in `[0, 1]` under which J counts as singular
/// and the regularised least-squares step is used instead of the exact solve. Scale-invariant per
/// column, so a collapsing direction (|x_du| -> 0) alone does not trigger it, only true rank loss.
pub const SINGULAR_RATIO: f64 = 1e-10;

/// The Newton step `d` with `J d = r` over the coordinates with `free[d]` (frozen ones get 0).
/// All free and J non-singular: the exact solve. Otherwise the least-squares step of the free
/// columns, `(J^T J + lambda I) d = J^T r` with a tiny Levenberg-Marquardt lambda, which gives the
/// minimum-norm step for a rank-deficient J instead of NaN.
pub fn newton_step(j: DMat3, r: DVec3, free: [bool; 3]) -> DVec3 {
    if free == [true; 3] {
        let det = j.determinant();
        let hadamard = j.x_axis.length() * j.y_axis.length() * j.z_axis.length();
        if det.abs() > SINGULAR_RATIO * hadamard && hadamard.is_finite() {
            let step = j.inverse() * r;
            if step.is_finite() {
                return step;
            }
        }
    }
    let mask = DVec3::new(
        free[0] as u8 as f64,
        free[1] as u8 as f64,
        free[2] as u8 as f64,
    );
    // Zero the frozen columns, then solve the normal equations on the free ones; frozen
    // rows/columns become identity rows (d = 0).
    let jm = DMat3::from_cols(j.x_axis * mask.x, j.y_axis * mask.y, j.z_axis * mask.z);
    let jt = jm.transpose();
    let mut a = jt * jm;
    let g = jt * r;
    let trace = a.x_axis.x + a.y_axis.y + a.z_axis.z;
    let lambda = 1e-12 * trace + f64::MIN_POSITIVE;
    for d in 0..3 {
        let v = if free[d] { a.col(d)[d] + lambda } else { 1.0 };
        a.col_mut(d)[d] = v;
    }
    let det = a.determinant();
    if !(det.is_finite() && det > 0.0) {
        return DVec3::ZERO;
    }
    let step = a.inverse() * g;
    if step.is_finite() {
        step * mask
    } else {
        DVec3::ZERO
    }
}

/// Inverts `vol` (dim 3) at `x` from `seed`.
///
/// One loop with a single evaluation site: a trial point `u + t * step` is either accepted
/// (residual decreased: the next Newton step is computed there, `t = 1`) or the step is halved;
/// `max_halvings` failed halvings in a row end the iteration (stalled), and so does a step that
/// would stand still ([`InversionOptions::stop_at_stationary`]). The very first trial is the
/// clamped seed itself. Mirrors `invert_newton` in `shaders/spline.wgsl` line for line.
pub fn invert(vol: &SplineVolume, x: DVec3, seed: [f64; 3], opts: &InversionOptions) -> Inversion {
    let dom = vol.domain();
    let mut u = vol.clamp(seed);
    let mut f = f64::INFINITY;
    let mut step = DVec3::ZERO;
    let mut t = 0.0;
    let mut halvings = 0;
    let mut iterations = 0;
    let mut stalled = false;
    let mut point = DVec3::ZERO;
    let mut jac_u = DMat3::ZERO;
    loop {
        let cand = vol.clamp([u[0] + t * step.x, u[1] + t * step.y, u[2] + t * step.z]);
        let (p, jac) = vol.point_jacobian(cand);
        let rc = x - p;
        let fc = rc.length_squared();
        if fc < f {
            u = cand;
            point = p;
            jac_u = jac;
            f = fc;
            if f.sqrt() <= opts.tol || iterations >= opts.max_iters {
                break;
            }
            iterations += 1;
            // Freeze coordinates at a bound whose step points outward; re-solve until consistent.
            let mut free = [true; 3];
            step = newton_step(jac, rc, free);
            for _sweep in 0..3 {
                let mut changed = false;
                for d in 0..3 {
                    let at_lo = u[d] <= dom[d].0 && step[d] < 0.0;
                    let at_hi = u[d] >= dom[d].1 && step[d] > 0.0;
                    if free[d] && (at_lo || at_hi) {
                        free[d] = false;
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
                step = newton_step(jac, rc, free);
            }
            let moves = (jac * step).length();
            if opts.stop_at_stationary && moves <= opts.tol.min(STATIONARY_RATIO * rc.length()) {
                stalled = true; // a stationary point that is no root (`stop_at_stationary`)
                break;
            }
            t = 1.0;
            halvings = 0;
        } else {
            halvings += 1;
            if halvings > opts.max_halvings {
                stalled = true;
                break;
            }
            t *= 0.5;
        }
    }
    let distance = f.sqrt();
    let status = if distance <= opts.tol {
        InversionStatus::Inside
    } else if stalled {
        InversionStatus::Outside
    } else {
        InversionStatus::NotConverged
    };
    Inversion {
        uvw: u,
        point,
        jac: jac_u,
        distance,
        iterations,
        status,
    }
}

/// One more Newton step from a converged inversion of `x`, with the Jacobian Newton already has
/// and no evaluation of phi: the parameter of `x`, `uvw + J^-1 (x - phi(uvw))`, and the same step
/// taken on by `ahead`, `... + J^-1 ahead`, the seed for the point `x + ahead` (the next sample of
/// a ray), both clamped to the domain. Why:
/// - a sample Newton stopped at the pixel frustum lies up to the pixel's radius from `x`, and
///   the field read there can be off by more than a narrow transfer-function peak is wide;
///   refined, the field is read at the sample's own point;
/// - seeded with the previous sample's parameter (a step away), every sample takes two
///   evaluations of phi; seeded ahead, Newton accepts the predicted seed and takes one.
///
/// Nothing evaluates phi at the refined parameter: the check stays the inversion's residual
/// (`point`, `distance`), which callers keep. Twin of `refine_parameter` in spline.wgsl.
pub fn refine(vol: &SplineVolume, x: DVec3, ahead: DVec3, inv: &Inversion) -> ([f64; 3], [f64; 3]) {
    let d = newton_step(inv.jac, x - inv.point, [true; 3]);
    let a = d + newton_step(inv.jac, ahead, [true; 3]);
    let u = inv.uvw;
    (
        vol.clamp([u[0] + d.x, u[1] + d.y, u[2] + d.z]),
        vol.clamp([u[0] + a.x, u[1] + a.y, u[2] + a.z]),
    )
}

/// Precomputed Newton seeds for one block: a coarse parameter grid (element breakpoints and
/// midpoints, at most [`SEED_PER_AXIS`] per direction) with the points it maps to.
#[derive(Clone, Debug)]
pub struct SeedGrid {
    pub params: Vec<[f64; 3]>,
    pub points: Vec<DVec3>,
}

/// Cap on seed-grid samples per parametric direction.
pub const SEED_PER_AXIS: usize = 17;

impl SeedGrid {
    pub fn new(vol: &SplineVolume) -> Self {
        let axes = [0, 1, 2].map(|d| {
            let b = vol.knots()[d].breakpoints();
            let mut v = Vec::new();
            for w in b.windows(2) {
                v.push(w[0]);
                v.push(0.5 * (w[0] + w[1]));
            }
            v.push(*b.last().unwrap_or(&0.0));
            if v.len() > SEED_PER_AXIS {
                let (lo, hi) = vol.domain()[d];
                v = (0..SEED_PER_AXIS)
                    .map(|i| lo + (hi - lo) * i as f64 / (SEED_PER_AXIS - 1) as f64)
                    .collect();
            }
            v
        });
        let mut params = Vec::new();
        for &w in &axes[2] {
            for &v in &axes[1] {
                for &u in &axes[0] {
                    params.push([u, v, w]);
                }
            }
        }
        let points = params.iter().map(|&q| vol.point(q)).collect();
        Self { params, points }
    }

    /// Indices of the `k` seeds nearest to `x`, nearest first.
    pub fn nearest(&self, x: DVec3, k: usize) -> Vec<usize> {
        let mut idx: Vec<(f64, usize)> = self
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| (p.distance_squared(x), i))
            .collect();
        let k = k.min(idx.len());
        if k == 0 {
            return Vec::new();
        }
        idx.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
        idx.truncate(k);
        idx.sort_by(|a, b| a.0.total_cmp(&b.0));
        idx.into_iter().map(|(_, i)| i).collect()
    }
}

/// Inverts with a given guess first, then from the nearest seeds: returns the first `Inside`
/// result, else the closest non-inside result (so callers can see how far outside x is).
pub fn invert_seeded(
    vol: &SplineVolume,
    seeds: &SeedGrid,
    x: DVec3,
    guess: Option<[f64; 3]>,
    opts: &InversionOptions,
    max_seeds: usize,
) -> Inversion {
    let mut best: Option<Inversion> = None;
    if let Some(g) = guess {
        let inv = invert(vol, x, g, opts);
        if inv.status == InversionStatus::Inside {
            return inv;
        }
        best = Some(inv);
    }
    for i in seeds.nearest(x, max_seeds) {
        let inv = invert(vol, x, seeds.params[i], opts);
        let inside = inv.status == InversionStatus::Inside;
        if inside || best.is_none_or(|b| inv.distance < b.distance) {
            best = Some(inv);
        }
        if inside {
            break;
        }
    }
    best.unwrap_or_else(|| invert(vol, x, vol.clamp([f64::NEG_INFINITY; 3]), opts))
}
