//! Blocks as tensor-product interpolants of exact maps at the Greville points of their knot
//! vectors, and the helpers the models share.

use super::*;

/// LU factors (partial pivoting) of the collocation matrix `A[i][j] = N_j(greville_i)` of one
/// knot vector. Non-singular by Schoenberg-Whitney (Greville points satisfy `t_i < g_i < t_{i+p+1}`
/// for multiplicities up to the degree).
pub(super) struct Collocation {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl Collocation {
    fn new(kv: &KnotVector) -> Self {
        let n = kv.n();
        let p = kv.degree();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            let t = kv.greville(i);
            let span = kv.find_span(t);
            let b = kv.basis_ders(span, t, 0);
            for r in 0..=p {
                a[i * n + span - p + r] = b.vals[0][r];
            }
        }
        let mut piv: Vec<usize> = (0..n).collect();
        for col in 0..n {
            let mut best = col;
            for row in col + 1..n {
                if a[row * n + col].abs() > a[best * n + col].abs() {
                    best = row;
                }
            }
            if best != col {
                for c in 0..n {
                    a.swap(col * n + c, best * n + c);
                }
                piv.swap(col, best);
            }
            let d = a[col * n + col];
            for row in col + 1..n {
                let f = a[row * n + col] / d;
                a[row * n + col] = f;
                for c in col + 1..n {
                    a[row * n + c] -= f * a[col * n + c];
                }
            }
        }
        Self { n, lu: a, piv }
    }

    /// Solves `A x = b` in place.
    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let mut x: Vec<f64> = self.piv.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            for j in 0..i {
                x[i] -= self.lu[i * n + j] * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in i + 1..n {
                x[i] -= self.lu[i * n + j] * x[j];
            }
            x[i] /= self.lu[i * n + i];
        }
        b.copy_from_slice(&x);
    }
}

/// The polynomial volume on `knots` that interpolates `f` at the tensor grid of Greville points.
pub(super) fn interpolate<const D: usize>(
    knots: [KnotVector; 3],
    f: impl Fn([f64; 3]) -> [f64; D],
) -> SplineVolume {
    let n = [knots[0].n(), knots[1].n(), knots[2].n()];
    let g: [Vec<f64>; 3] = [0, 1, 2].map(|d| (0..n[d]).map(|i| knots[d].greville(i)).collect());
    let idx = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let mut data = vec![0.0; n[0] * n[1] * n[2] * D];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let v = f([g[0][i], g[1][j], g[2][k]]);
                data[idx(i, j, k) * D..idx(i, j, k) * D + D].copy_from_slice(&v);
            }
        }
    }
    for axis in 0..3 {
        let col = Collocation::new(&knots[axis]);
        let [a, b] = match axis {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let mut line = vec![0.0; n[axis]];
        for ob in 0..n[b] {
            for oa in 0..n[a] {
                for d in 0..D {
                    let at = |t: usize| {
                        let mut ijk = [0; 3];
                        ijk[axis] = t;
                        ijk[a] = oa;
                        ijk[b] = ob;
                        idx(ijk[0], ijk[1], ijk[2]) * D + d
                    };
                    for (t, l) in line.iter_mut().enumerate() {
                        *l = data[at(t)];
                    }
                    col.solve(&mut line);
                    for (t, l) in line.iter().enumerate() {
                        data[at(t)] = *l;
                    }
                }
            }
        }
    }
    SplineVolume::new(knots, D, data, None).expect("interpolated built-in volume is valid")
}

/// Open knot vector with `elements` uniform elements of order `order` on `[lo, hi]`.
pub(super) fn uniform(order: usize, elements: usize, lo: f64, hi: f64) -> KnotVector {
    KnotVector::open_uniform(elements + order - 1, order, lo, hi)
        .expect("built-in knot vector is valid")
}

/// Open knot vector on `[lo, hi]` with the interior `breaks` of multiplicity `mult`.
pub(super) fn with_breaks(
    order: usize,
    lo: f64,
    hi: f64,
    breaks: &[f64],
    mult: usize,
) -> KnotVector {
    KnotVector::open_with_breaks(order, lo, hi, breaks, mult)
        .expect("built-in knot vector is valid")
}

pub(super) fn block(name: String, geometry: SplineVolume, field: SplineVolume) -> Block {
    Block::new(name, geometry, Some(field)).expect("built-in block is valid")
}

/// A scalar field on `knots` interpolating `f(position, uvw)`, positions from `geometry`.
pub(super) fn field_on(
    geometry: &SplineVolume,
    knots: [KnotVector; 3],
    f: impl Fn([f64; 3], [f64; 3]) -> f64,
) -> SplineVolume {
    interpolate(knots, |uvw| {
        // The definition (B-spline), not the faster Bezier path: the generated assets are
        // written to the last digit.
        let p = geometry.eval_derivs(uvw, 0).value;
        [f([p[0], p[1], p[2]], uvw)]
    })
}

/// `sqrt(x^2 + e^2)`: a smooth `|x|`.
pub(super) fn smooth_abs(x: f64, e: f64) -> f64 {
    (x * x + e * e).sqrt()
}

/// `6t^5 - 15t^4 + 10t^3` on `t` clamped to [0, 1]: a C2 step.
pub(super) fn smootherstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}
