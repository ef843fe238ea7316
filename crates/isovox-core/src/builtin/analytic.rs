//! An analytic test model: a scalar field whose level sets are known in closed form, inside a
//! curved block, for the isosurface tests.
//!
//! Why it exists: an isosurface extracted from a B-spline field can only be checked exactly
//! against a surface known in closed form, and that surface must lie inside a block that is
//! *curved* (a straight box would let a renderer that ignores the geometry map pass). The model
//! is one bent, slightly twisted bar `phi` (a single non-rational Bezier element of degree 2 per
//! direction) carrying the field
//!
//! ```text
//! rho(u) = |phi(u) - c|^2
//! ```
//!
//! for a centre `c` inside the block. Since `phi` is a polynomial of degree `p` per direction,
//! `rho` is exactly a polynomial of degree `2p` per direction, so it is represented *exactly* (to
//! rounding) as a single-element Bezier volume of order `2p + 1` per direction: its control
//! values come from the Bernstein product formula ([`squared_distance_field`]). The level set
//! `rho = r^2` is then exactly the sphere `|x - c| = r` in world space, and a ray meets it where
//! [`ray_sphere`] says.
//!
//! Geometry ([`sphere_level_set_geometry`]): a bar 1.0 wide (u, world x), 0.8 high (v, world y)
//! and 1.2 long (w, along an arc of mean radius 1.5 in the x-z plane, i.e. bent through 0.8 rad),
//! its cross-section twisted by 0.4 rad along its length, the middle `phi(0.5, 0.5, 0.5)` at
//! [`SPHERE_CENTRE`] = (0.55, 0.45, 0.6). The block spans about
//! `[-0.09, -0.04, -0.21] .. [1.06, 0.94, 1.41]` (sampled; the control points' box reaches
//! x = 1.22). det J > 0 everywhere. Every point within [`SPHERE_INSCRIBED_RADIUS`] of the
//! centre lies inside the block, so spheres of radius up to [`SPHERE_MAX_RADIUS`] (0.3) around
//! the centre are closed surfaces inside it.
//!
//! Not one of the named built-ins ([`super::names`]): it exists for tests, which build it with
//! [`sphere_level_set`].

use super::dmath::sin_cos;
use super::greville::{interpolate, uniform};
use crate::error::SplineError;
use crate::knots::KnotVector;
use crate::model::{Block, Model};
use crate::volume::SplineVolume;
use glam::DVec3;

/// Width (u, x), height (v, y) and arc length (w) of the bent bar.
pub const SPHERE_BLOCK_SIZE: [f64; 3] = [1.0, 0.8, 1.2];
/// Mean bend radius of the bar (its axis is an arc of this radius in the x-z plane).
pub const SPHERE_BLOCK_BEND_RADIUS: f64 = 1.5;
/// Total twist of the bar's cross-section from `w = 0` to `w = 1`, radians.
pub const SPHERE_BLOCK_TWIST: f64 = 0.4;
/// The centre the tests use: `phi(0.5, 0.5, 0.5)` of [`sphere_level_set_geometry`] (to
/// rounding; the geometry interpolates the exact bent bar there, whose middle is placed here).
pub const SPHERE_CENTRE: [f64; 3] = [0.55, 0.45, 0.6];
/// The largest sphere radius around [`SPHERE_CENTRE`] the tests use; it lies inside the block
/// with a margin of about 0.1 ([`SPHERE_INSCRIBED_RADIUS`]).
pub const SPHERE_MAX_RADIUS: f64 = 0.3;
/// A lower bound of the distance from [`SPHERE_CENTRE`] to the block's boundary (measured 0.400:
/// the faces v = 0 and v = 1, half the height away, are nearest): every sphere about the centre
/// of a smaller radius lies inside the block.
pub const SPHERE_INSCRIBED_RADIUS: f64 = 0.39;
/// Geometry degree per direction.
pub const SPHERE_GEOMETRY_DEGREE: usize = 2;

/// The exact bent, twisted bar: `(u, v, w)` in the unit cube to world space; the middle
/// `(0.5, 0.5, 0.5)` goes to [`SPHERE_CENTRE`].
fn bent_bar_map([u, v, w]: [f64; 3]) -> [f64; 3] {
    let [width, height, length] = SPHERE_BLOCK_SIZE;
    let radius = SPHERE_BLOCK_BEND_RADIUS;
    let (s, q, t) = ((u - 0.5) * width, (v - 0.5) * height, w - 0.5);
    let (tn, tc) = sin_cos(SPHERE_BLOCK_TWIST * t);
    let (s, q) = (s * tc - q * tn, s * tn + q * tc);
    let (sn, cs) = sin_cos(length * t / radius);
    let r = radius + s;
    let [cx, cy, cz] = SPHERE_CENTRE;
    [r * cs - radius + cx, q + cy, r * sn + cz]
}

/// The geometry of [`sphere_level_set`]: the bent bar as one non-rational Bezier element of
/// degree 2 per direction (knots `[0,0,0,1,1,1]` each), interpolating the exact bent bar at the
/// 27 Greville points (the corners, edge and face midpoints and the middle).
pub fn sphere_level_set_geometry() -> SplineVolume {
    let order = SPHERE_GEOMETRY_DEGREE + 1;
    interpolate(
        [
            uniform(order, 1, 0.0, 1.0),
            uniform(order, 1, 0.0, 1.0),
            uniform(order, 1, 0.0, 1.0),
        ],
        bent_bar_map,
    )
}

/// `phi(0.5, 0.5, 0.5)` of [`sphere_level_set_geometry`], computed (equal to [`SPHERE_CENTRE`]
/// to rounding).
pub fn sphere_centre() -> [f64; 3] {
    sphere_level_set_geometry().point([0.5; 3]).to_array()
}

/// The model: one block "bent bar" with geometry [`sphere_level_set_geometry`] and field
/// `rho(u) = |phi(u) - centre|^2` of degree 4 per direction (knots `[0,0,0,0,0,1,1,1,1,1]`),
/// exact to rounding, so the level set `rho = r^2` is the sphere of radius `r` about `centre`
/// (for `centre` = [`SPHERE_CENTRE`] and `r <= SPHERE_MAX_RADIUS`, a closed sphere inside the
/// block). Field name "squared distance".
pub fn sphere_level_set(centre: [f64; 3]) -> Model {
    let geometry = sphere_level_set_geometry();
    let field = squared_distance_field(&geometry, centre)
        .expect("the bent bar is a single non-rational Bezier element");
    let block = Block::new("bent bar", geometry, Some(field)).expect("the analytic block is valid");
    Model {
        blocks: vec![block],
        field_name: Some("squared distance".into()),
        vector_name: None,
        derived: None,
    }
}

/// Whether `kv` is a single Bezier element: `order` knots at each end of the domain, no others.
fn is_single_bezier(kv: &KnotVector) -> bool {
    let (k, order) = (kv.knots(), kv.order());
    let (lo, hi) = kv.domain();
    kv.n() == order
        && lo < hi
        && k[..order].iter().all(|&t| t == lo)
        && k[order..].iter().all(|&t| t == hi)
}

/// Binomial coefficient `C(n, k)` as f64 (exact for the small `n` of Bezier degrees).
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The weights `C(p, i) C(p, j) / C(2p, i + j)` of the Bernstein product formula for degree `p`,
/// row-major `[i * (p + 1) + j]`.
fn product_weights(p: usize) -> Vec<f64> {
    let mut w = Vec::with_capacity((p + 1) * (p + 1));
    for i in 0..=p {
        for j in 0..=p {
            w.push(binomial(p, i) * binomial(p, j) / binomial(2 * p, i + j));
        }
    }
    w
}

/// The exact squared-distance field `|phi(u) - centre|^2` of a geometry that is one non-rational
/// Bezier element (degree `p_d` per direction, any parameter box): a single Bezier element of
/// degree `2 p_d` (order `2 p_d + 1`) on the same box, whose control values are given by the
/// Bernstein product formula. For two univariate Bezier polynomials of degree `p` with
/// coefficients `a_i`, `b_j` the product has degree `2p` and coefficients
/// `c_k = sum_{i+j=k} C(p,i) C(p,j) / C(2p,k) a_i b_j`; in 3D the weights multiply per direction,
/// and the three coordinates of `phi - centre` (coefficients `P_ijk - centre`, the Bernstein
/// basis being a partition of unity) each contribute their square.
///
/// Errors: a geometry that is not dim 3, is rational, or has more than one element (or an
/// unclamped knot vector) in some direction.
pub fn squared_distance_field(
    geometry: &SplineVolume,
    centre: [f64; 3],
) -> Result<SplineVolume, SplineError> {
    if geometry.dim() != 3 || geometry.is_rational() {
        return Err(SplineError::Other(format!(
            "squared distance field: geometry must be non-rational of dim 3 (dim {}, rational {})",
            geometry.dim(),
            geometry.is_rational()
        )));
    }
    if let Some(d) = (0..3).find(|&d| !is_single_bezier(&geometry.knots()[d])) {
        return Err(SplineError::Other(format!(
            "squared distance field: direction {d} is not a single clamped Bezier element"
        )));
    }
    let n = geometry.n_ctrl();
    let p = n.map(|n| n - 1);
    let m = p.map(|p| 2 * p + 1);
    let weights = p.map(product_weights);
    // a[(i, j, k)] = P_ijk - centre, three components.
    let a: Vec<[f64; 3]> = (0..geometry.num_ctrl())
        .map(|idx| {
            let c = geometry.control_value(idx);
            [c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]]
        })
        .collect();
    let mut values = vec![0.0; m[0] * m[1] * m[2]];
    let out = |i: usize, j: usize, k: usize| i + m[0] * (j + m[1] * k);
    for k1 in 0..n[2] {
        for k2 in 0..n[2] {
            let wk = weights[2][k1 * n[2] + k2];
            for j1 in 0..n[1] {
                for j2 in 0..n[1] {
                    let wjk = wk * weights[1][j1 * n[1] + j2];
                    for i1 in 0..n[0] {
                        let x = a[geometry.index(i1, j1, k1)];
                        for i2 in 0..n[0] {
                            let y = a[geometry.index(i2, j2, k2)];
                            let w = wjk * weights[0][i1 * n[0] + i2];
                            let dot = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
                            values[out(i1 + i2, j1 + j2, k1 + k2)] += w * dot;
                        }
                    }
                }
            }
        }
    }
    let dom = geometry.domain();
    let knots = [0, 1, 2].map(|d| KnotVector::open_uniform(m[d], m[d], dom[d].0, dom[d].1));
    let [ku, kv, kw] = knots;
    SplineVolume::new([ku?, kv?, kw?], 1, values, None)
}

/// The ray parameters `t0 <= t1` where the ray `origin + t dir` meets the sphere
/// `|x - centre| = radius`, or `None` if it misses (a tangent ray gives `t0 == t1`). With `dir`
/// a unit vector, `t` is the distance along the ray; negative values lie behind the origin.
/// `dir` need not be unit (the roots are those of `|origin + t dir - centre|^2 = radius^2`);
/// a zero or non-finite `dir` gives `None`.
///
/// Computed without cancellation: the discriminant from the distance of the centre to the ray's
/// line, the far root first and the near one from the product of the roots.
pub fn ray_sphere(origin: DVec3, dir: DVec3, centre: DVec3, radius: f64) -> Option<(f64, f64)> {
    let a = dir.length_squared();
    if !(a > 0.0 && a.is_finite()) {
        return None;
    }
    let w = origin - centre;
    let b = dir.dot(w);
    let perp = w - (b / a) * dir;
    let disc = a * (radius * radius - perp.length_squared());
    // NaN (a NaN radius or origin) fails this too.
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let h = disc.sqrt();
    let far = (-b - b.signum() * h) / a;
    let dist = w.length();
    let q = (dist - radius) * (dist + radius);
    let near = if far != 0.0 { q / (a * far) } else { 0.0 };
    Some((near.min(far), near.max(far)))
}
