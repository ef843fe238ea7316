//! Knot vectors and the B-spline basis (de Boor / Cox recursion, Piegl & Tiller A2.2/A2.3).
//!
//! Conventions, the same as GoTools and scipy's `NdBSpline`:
//! - `order` = degree + 1; a knot vector of `n` basis functions has `n + order` knots.
//! - The parameter domain is `[t[order-1], t[n]]`, on any interval (not only `[0,1]`).
//! - Spans are right-continuous: at an interior knot the basis of the span to the right is used;
//!   at the upper end of the domain the last non-empty span is used, so the domain is closed.
//!
//! The GPU does not evaluate this basis: it evaluates the Bezier form ([`crate::bezier`], twin
//! `shaders/spline.wgsl`), which tests hold to this definition.

use crate::error::SplineError;

/// Highest order supported everywhere (CPU and GPU): degree 7. The GPU evaluates with fixed-size
/// arrays of this length (`MAX_ORDER` in `shaders/spline.wgsl`, the same value).
pub const MAX_ORDER: usize = 8;

/// A validated, non-decreasing knot vector with its order.
#[derive(Clone, Debug, PartialEq)]
pub struct KnotVector {
    knots: Vec<f64>,
    order: usize,
}

impl KnotVector {
    /// Validates `knots` for `order`: order in `1..=MAX_ORDER`, finite, non-decreasing,
    /// at least `2 * order` knots (n >= order basis functions), and a non-empty domain.
    pub fn new(knots: Vec<f64>, order: usize) -> Result<Self, SplineError> {
        if order == 0 || order > MAX_ORDER {
            return Err(SplineError::Order {
                order,
                max: MAX_ORDER,
            });
        }
        if knots.len() < 2 * order {
            return Err(SplineError::KnotCount {
                got: knots.len(),
                order,
            });
        }
        for (i, &k) in knots.iter().enumerate() {
            if !k.is_finite() {
                return Err(SplineError::NonFiniteKnot { index: i, value: k });
            }
            if i > 0 && k < knots[i - 1] {
                return Err(SplineError::DecreasingKnot {
                    index: i,
                    prev: knots[i - 1],
                    value: k,
                });
            }
        }
        let n = knots.len() - order;
        let (lo, hi) = (knots[order - 1], knots[n]);
        if lo >= hi {
            return Err(SplineError::EmptyDomain { lo, hi });
        }
        // Multiplicity above order would make a basis function identically zero inside the domain.
        let mut run = 1;
        for i in 1..knots.len() {
            run = if knots[i] == knots[i - 1] { run + 1 } else { 1 };
            if run > order && i > order - 1 && i < n + 1 {
                return Err(SplineError::Multiplicity {
                    index: i,
                    value: knots[i],
                    order,
                });
            }
        }
        Ok(Self { knots, order })
    }

    /// An open (clamped) uniform knot vector with `n` basis functions on `[lo, hi]`.
    pub fn open_uniform(n: usize, order: usize, lo: f64, hi: f64) -> Result<Self, SplineError> {
        if n < order {
            return Err(SplineError::KnotCount {
                got: n + order,
                order,
            });
        }
        let inner = n - order; // interior knots
        let mut knots = Vec::with_capacity(n + order);
        knots.extend(std::iter::repeat_n(lo, order));
        for i in 1..=inner {
            knots.push(lo + (hi - lo) * i as f64 / (inner + 1) as f64);
        }
        knots.extend(std::iter::repeat_n(hi, order));
        Self::new(knots, order)
    }

    /// An open knot vector on `[lo, hi]` with the given interior breakpoints, each of
    /// multiplicity `mult` (1 = C^{p-1}; `order - 1` = C0).
    pub fn open_with_breaks(
        order: usize,
        lo: f64,
        hi: f64,
        breaks: &[f64],
        mult: usize,
    ) -> Result<Self, SplineError> {
        let mut knots = Vec::new();
        knots.extend(std::iter::repeat_n(lo, order));
        for &b in breaks {
            knots.extend(std::iter::repeat_n(b, mult));
        }
        knots.extend(std::iter::repeat_n(hi, order));
        Self::new(knots, order)
    }

    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    pub fn order(&self) -> usize {
        self.order
    }
    pub fn degree(&self) -> usize {
        self.order - 1
    }
    /// Number of basis functions (control points in this direction).
    pub fn n(&self) -> usize {
        self.knots.len() - self.order
    }
    /// The parameter domain `[t[p], t[n]]`.
    pub fn domain(&self) -> (f64, f64) {
        (self.knots[self.order - 1], self.knots[self.n()])
    }

    /// Clamps `t` into the domain (NaN maps to the lower end, so nothing downstream sees NaN).
    pub fn clamp(&self, t: f64) -> f64 {
        let (lo, hi) = self.domain();
        if t.is_nan() { lo } else { t.clamp(lo, hi) }
    }

    /// Index `s` of the knot span with `t[s] <= t < t[s+1]`, `p <= s < n`, right-continuous;
    /// the upper end of the domain gives the last non-empty span. `t` is clamped to the domain.
    pub fn find_span(&self, t: f64) -> usize {
        let p = self.degree();
        let n = self.n();
        let t = self.clamp(t);
        let k = &self.knots;
        if t >= k[n] {
            // Last non-empty span: the largest s < n with k[s] < k[s+1].
            let mut s = n - 1;
            while s > p && k[s] >= k[s + 1] {
                s -= 1;
            }
            return s;
        }
        // Binary search for k[s] <= t < k[s+1] in [p, n).
        let (mut lo, mut hi) = (p, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if t < k[mid] { hi = mid } else { lo = mid }
        }
        lo
    }

    /// Values and derivatives up to `nder` (<= 2 stored) of the `order` non-zero basis functions
    /// at `t` in span `span`: `out[d][j]` is the d-th derivative of N_{span-p+j}. Piegl & Tiller A2.3.
    pub fn basis_ders(&self, span: usize, t: f64, nder: usize) -> BasisDers {
        let p = self.degree();
        let k = &self.knots;
        let mut out = BasisDers {
            order: self.order,
            vals: [[0.0; MAX_ORDER]; 3],
        };
        let nder = nder.min(2).min(p);
        // ndu[j][r]: upper triangle basis values, lower triangle knot differences.
        let mut ndu = [[0.0f64; MAX_ORDER]; MAX_ORDER];
        let mut left = [0.0f64; MAX_ORDER];
        let mut right = [0.0f64; MAX_ORDER];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        for j in 0..=p {
            out.vals[0][j] = ndu[j][p];
        }
        if nder == 0 {
            return out;
        }
        let mut a = [[0.0f64; MAX_ORDER]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for kk in 1..=nder {
                let mut d = 0.0;
                let rk = r as isize - kk as isize;
                let pk = p - kk;
                if r >= kk {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if r as isize - 1 <= pk as isize {
                    kk - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][kk] = -a[s1][kk - 1] / ndu[pk + 1][r];
                    d += a[s2][kk] * ndu[r][pk];
                }
                out.vals[kk][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        // Multiply by p!/(p-k)!.
        let mut f = p as f64;
        for kk in 1..=nder {
            for j in 0..=p {
                out.vals[kk][j] *= f;
            }
            f *= (p - kk) as f64;
        }
        out
    }

    /// Values and first derivatives of the `order` non-zero basis functions at `t` in `span`:
    /// the in-place Cox-de Boor triangle (Piegl & Tiller A2.2), keeping the degree p-1 values for
    /// `N'_r = p (N_{r-1,p-1} / (t_{s+r} - t_{s+r-p}) - N_{r,p-1} / (t_{s+r+1} - t_{s+r+1-p}))`.
    /// Four arrays of `MAX_ORDER` instead of A2.3's square table: this is the hot path of
    /// B-spline evaluation (value + Jacobian).
    pub fn basis_d1(&self, span: usize, t: f64) -> ([f64; MAX_ORDER], [f64; MAX_ORDER]) {
        let p = self.degree();
        let k = &self.knots;
        let mut n = [0.0f64; MAX_ORDER];
        let mut nm1 = [0.0f64; MAX_ORDER];
        let mut left = [0.0f64; MAX_ORDER];
        let mut right = [0.0f64; MAX_ORDER];
        n[0] = 1.0;
        for j in 1..=p {
            if j == p {
                nm1 = n;
            }
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let temp = n[r] / (right[r + 1] + left[j - r]);
                n[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            n[j] = saved;
        }
        let mut dn = [0.0f64; MAX_ORDER];
        if p > 0 {
            for r in 0..=p {
                let mut d = 0.0;
                if r >= 1 {
                    d += nm1[r - 1] / (k[span + r] - k[span + r - p]);
                }
                if r < p {
                    d -= nm1[r] / (k[span + r + 1] - k[span + r + 1 - p]);
                }
                dn[r] = d * p as f64;
            }
        }
        (n, dn)
    }

    /// Greville abscissa of basis function `i`: the mean of knots `i+1 ..= i+p` (the knot
    /// itself for order 1 is replaced by the span midpoint).
    pub fn greville(&self, i: usize) -> f64 {
        let p = self.degree();
        if p == 0 {
            return 0.5 * (self.knots[i] + self.knots[i + 1]);
        }
        self.knots[i + 1..=i + p].iter().sum::<f64>() / p as f64
    }

    /// The distinct knot values inside the domain, ends included (the element boundaries).
    pub fn breakpoints(&self) -> Vec<f64> {
        let (lo, hi) = self.domain();
        let mut b: Vec<f64> = Vec::new();
        for &k in &self.knots {
            if k >= lo && k <= hi && b.last() != Some(&k) {
                b.push(k);
            }
        }
        b
    }

    /// The non-empty knot spans `(span index, lo, hi)`: the Bezier elements in this direction.
    pub fn elements(&self) -> Vec<(usize, f64, f64)> {
        let p = self.degree();
        (p..self.n())
            .filter(|&s| self.knots[s] < self.knots[s + 1])
            .map(|s| (s, self.knots[s], self.knots[s + 1]))
            .collect()
    }
}

/// Basis values and derivatives at one parameter: `vals[d][j]`, `j < order`.
#[derive(Clone, Copy, Debug)]
pub struct BasisDers {
    pub order: usize,
    pub vals: [[f64; MAX_ORDER]; 3],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_derivative_sums() {
        let kv = KnotVector::new(vec![0., 0., 0., 0.25, 0.5, 0.5, 0.8, 1., 1., 1.], 3).unwrap();
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let s = kv.find_span(t);
            let b = kv.basis_ders(s, t, 2);
            let sum: f64 = b.vals[0][..3].iter().sum();
            let d1: f64 = b.vals[1][..3].iter().sum();
            let d2: f64 = b.vals[2][..3].iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "t={t} sum={sum}");
            assert!(d1.abs() < 1e-11 && d2.abs() < 1e-9, "t={t} {d1} {d2}");
        }
    }

    #[test]
    fn first_derivative_twin_matches_a23() {
        let kv = KnotVector::new(vec![0., 0., 0., 0., 0.3, 0.6, 0.6, 1., 1., 1., 1.], 4).unwrap();
        for i in 0..=64 {
            let t = i as f64 / 64.0;
            let s = kv.find_span(t);
            let a = kv.basis_ders(s, t, 1);
            let (n, dn) = kv.basis_d1(s, t);
            for j in 0..4 {
                assert!(
                    (a.vals[0][j] - n[j]).abs() < 1e-15 && (a.vals[1][j] - dn[j]).abs() < 1e-12,
                    "t={t} j={j}"
                );
            }
        }
    }

    #[test]
    fn spans_are_right_continuous_and_closed_at_the_top() {
        let kv = KnotVector::new(vec![0., 0., 0., 0.25, 0.5, 0.5, 0.8, 1., 1., 1.], 3).unwrap();
        assert_eq!(kv.find_span(0.0), 2);
        assert_eq!(kv.find_span(0.25), 3);
        assert_eq!(kv.find_span(0.5), 5); // double knot: the span to the right
        assert_eq!(kv.find_span(1.0), 6); // last non-empty span
        assert_eq!(kv.find_span(7.0), 6); // clamped
        assert_eq!(kv.find_span(f64::NAN), 2); // NaN clamps low
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(matches!(
            KnotVector::new(vec![0., 0., 1., 0.5], 2),
            Err(SplineError::DecreasingKnot { index: 3, .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0., 0., 1.], 2),
            Err(SplineError::KnotCount { .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0., 0., 0., 0.], 2),
            Err(SplineError::EmptyDomain { .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0., 0., f64::NAN, 1.], 2),
            Err(SplineError::NonFiniteKnot { index: 2, .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0., 1.], 0),
            Err(SplineError::Order { .. })
        ));
        assert!(KnotVector::new(vec![0., 0., 0.5, 0.5, 0.5, 1., 1.], 2).is_err());
    }

    #[test]
    fn greville_and_elements() {
        let kv = KnotVector::open_uniform(5, 3, 0.0, 3.0).unwrap();
        assert_eq!(kv.knots(), &[0., 0., 0., 1., 2., 3., 3., 3.]);
        assert_eq!(kv.greville(0), 0.0);
        assert_eq!(kv.greville(4), 3.0);
        assert_eq!(kv.elements().len(), 3);
        assert_eq!(kv.breakpoints(), vec![0., 1., 2., 3.]);
    }
}
