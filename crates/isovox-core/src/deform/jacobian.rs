//! The sign of det J on every element, proven from Bezier coefficients: the folding check of a
//! deformed geometry.
//!
//! On one Bezier element (local coordinates in the unit cube) a polynomial map of orders
//! `(a, b, c)` has a det J that is itself a polynomial of orders `(3a - 3, 3b - 3, 3c - 3)`:
//! each column of J is a derivative (one order less along its direction), and the determinant
//! multiplies one entry of each column. Products of Bernstein polynomials are Bernstein
//! polynomials (`B^m_i B^n_j = C(m,i) C(n,j) / C(m+n,i+j) B^(m+n)_(i+j)`), so the coefficients
//! of det J come out exactly (to rounding) from the control points. A rational map is handled in
//! homogeneous form: with `H = (w phi, w)`, `det [H; dH/du; dH/dv; dH/dw] = -w^4 det J`, the
//! same sign since `w > 0` (orders `4a - 4`, ...).
//!
//! Bernstein polynomials are non-negative and sum to 1, so all coefficients of one sign prove
//! that sign on the whole element (the convex hull property). Where they do not, the element is
//! halved in every direction (de Casteljau) up to [`MAX_DEPTH`] times: the corner coefficients
//! are the polynomial's values there, so a corner of the wrong sign is a proven fold, and a box
//! still undecided at the last level counts as one (conservative).

use crate::bezier::BezierVolume;
use crate::volume::SplineVolume;

/// Halvings of an element in every direction before an undecided box counts as a fold (boxes
/// of 1/16 of the element per direction).
pub(crate) const MAX_DEPTH: u32 = 4;
/// Relative to the largest det J coefficient of the undeformed element: below this a value is
/// zero (a collapsed face, where det J of the undeformed block vanishes too).
const ZERO_RELATIVE: f64 = 1e-9;

/// A polynomial on the unit cube in tensor Bernstein form, `order[d]` coefficients per
/// direction, u fastest.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bernstein3 {
    order: [usize; 3],
    c: Vec<f64>,
}

/// `n` choose `k` as f64 (exact for the orders here: at most 29 choose 14).
fn binomial(n: usize, k: usize) -> f64 {
    let mut r = 1.0;
    for i in 0..k.min(n - k) {
        r = r * (n - i) as f64 / (i + 1) as f64;
    }
    r
}

impl Bernstein3 {
    fn zeros(order: [usize; 3]) -> Self {
        Self {
            order,
            c: vec![0.0; order.iter().product()],
        }
    }

    fn idx(&self, i: [usize; 3]) -> usize {
        i[0] + self.order[0] * (i[1] + self.order[1] * i[2])
    }

    /// Every multi-index, u fastest.
    fn indices(order: [usize; 3]) -> impl Iterator<Item = [usize; 3]> {
        (0..order[2]).flat_map(move |k| {
            (0..order[1]).flat_map(move |j| (0..order[0]).map(move |i| [i, j, k]))
        })
    }

    /// The derivative along `d` in local coordinates: one order less, `(n - 1) (c_(i+1) - c_i)`
    /// (a constant's derivative keeps order 1, at 0).
    fn derivative(&self, d: usize) -> Self {
        let n = self.order[d];
        if n <= 1 {
            return Self::zeros(self.order);
        }
        let mut order = self.order;
        order[d] = n - 1;
        let mut out = Self::zeros(order);
        for i in Self::indices(order) {
            let mut next = i;
            next[d] += 1;
            let v = (n - 1) as f64 * (self.c[self.idx(next)] - self.c[self.idx(i)]);
            let at = out.idx(i);
            out.c[at] = v;
        }
        out
    }

    /// The product, of orders `a + b - 1`.
    fn mul(&self, o: &Self) -> Self {
        let order = [0, 1, 2].map(|d| self.order[d] + o.order[d] - 1);
        // Per direction, the factor C(m,i) C(n,j) / C(m+n,i+j) of each pair of indices.
        let factors: [Vec<f64>; 3] = [0, 1, 2].map(|d| {
            let (m, n) = (self.order[d] - 1, o.order[d] - 1);
            let mut f = vec![0.0; (m + 1) * (n + 1)];
            for i in 0..=m {
                for j in 0..=n {
                    f[i + (m + 1) * j] = binomial(m, i) * binomial(n, j) / binomial(m + n, i + j);
                }
            }
            f
        });
        let f = |d: usize, i: usize, j: usize| factors[d][i + self.order[d] * j];
        let mut out = Self::zeros(order);
        for i in Self::indices(self.order) {
            let a = self.c[self.idx(i)];
            if a == 0.0 {
                continue;
            }
            for j in Self::indices(o.order) {
                let w = f(0, i[0], j[0]) * f(1, i[1], j[1]) * f(2, i[2], j[2]);
                let at = out.idx([i[0] + j[0], i[1] + j[1], i[2] + j[2]]);
                out.c[at] += w * a * o.c[o.idx(j)];
            }
        }
        out
    }

    /// `self - o` (the same orders).
    fn sub(mut self, o: &Self) -> Self {
        for (a, b) in self.c.iter_mut().zip(&o.c) {
            *a -= b;
        }
        self
    }

    /// `self + o` (the same orders).
    fn add(mut self, o: &Self) -> Self {
        for (a, b) in self.c.iter_mut().zip(&o.c) {
            *a += b;
        }
        self
    }

    fn scaled(mut self, s: f64) -> Self {
        for a in &mut self.c {
            *a *= s;
        }
        self
    }

    fn min(&self) -> f64 {
        self.c.iter().copied().fold(f64::INFINITY, f64::min)
    }

    fn max_abs(&self) -> f64 {
        self.c.iter().fold(0.0, |m, a| m.max(a.abs()))
    }

    /// The mean coefficient: the integral over the unit cube.
    fn mean(&self) -> f64 {
        self.c.iter().sum::<f64>() / self.c.len() as f64
    }

    /// The eight corner values (the corner coefficients), with their local coordinates.
    fn corners(&self) -> [(f64, [f64; 3]); 8] {
        std::array::from_fn(|bits| {
            let i: [usize; 3] = [0, 1, 2].map(|d| (bits >> d & 1) * (self.order[d] - 1));
            let x = [0, 1, 2].map(|d| (bits >> d & 1) as f64);
            (self.c[self.idx(i)], x)
        })
    }

    /// The two halves along `d` (de Casteljau at 1/2): the polynomial on `[0, 1/2]` and on
    /// `[1/2, 1]` of that direction, each rescaled to the unit interval.
    fn halves(&self, d: usize) -> (Self, Self) {
        let n = self.order[d];
        let (mut lo, mut hi) = (self.clone(), self.clone());
        let mut line = vec![0.0; n];
        let other: Vec<[usize; 3]> = Self::indices(self.order).filter(|i| i[d] == 0).collect();
        for base in other {
            let mut i = base;
            for (r, x) in line.iter_mut().enumerate() {
                i[d] = r;
                *x = self.c[self.idx(i)];
            }
            for r in 0..n {
                i[d] = r;
                let at = self.idx(i);
                lo.c[at] = line[0];
                i[d] = n - 1 - r;
                let at_hi = self.idx(i);
                hi.c[at_hi] = line[n - 1 - r];
                for s in 0..n - 1 - r {
                    line[s] = 0.5 * (line[s] + line[s + 1]);
                }
            }
        }
        (lo, hi)
    }
}

/// Component `comp` of element `e`'s homogeneous control values (`w x, w y, w z, w`).
fn component(bez: &BezierVolume, e: usize, comp: usize) -> Bernstein3 {
    let per = bez.per_element();
    Bernstein3 {
        order: bez.order,
        c: bez.hom[e * per..(e + 1) * per]
            .iter()
            .map(|h| h[comp])
            .collect(),
    }
}

/// `a * d - b * c` of four polynomials.
fn minor(a: &Bernstein3, b: &Bernstein3, c: &Bernstein3, d: &Bernstein3) -> Bernstein3 {
    a.mul(d).sub(&b.mul(c))
}

/// Coefficients of a positive multiple of det J on element `e` (local coordinates): det J itself
/// for a polynomial map, `w^4 det J` for a rational one.
fn element_det(bez: &BezierVolume, e: usize, rational: bool) -> Bernstein3 {
    if !rational {
        let x: [Bernstein3; 3] = [0, 1, 2].map(|c| component(bez, e, c));
        // cols[d][c]: d x_c / d (local d).
        let cols: [[Bernstein3; 3]; 3] = [0, 1, 2].map(|d| x.clone().map(|xc| xc.derivative(d)));
        let [s, t, r] = &cols;
        let m0 = minor(&t[1], &t[2], &r[1], &r[2]);
        let m1 = minor(&t[0], &t[2], &r[0], &r[2]);
        let m2 = minor(&t[0], &t[1], &r[0], &r[1]);
        return s[0].mul(&m0).sub(&s[1].mul(&m1)).add(&s[2].mul(&m2));
    }
    // Rows H, dH/ds, dH/dt, dH/dr; Laplace expansion along the first two rows.
    let h: [Bernstein3; 4] = [0, 1, 2, 3].map(|c| component(bez, e, c));
    let rows: [[Bernstein3; 4]; 3] = [0, 1, 2].map(|d| h.clone().map(|hc| hc.derivative(d)));
    let [ds, dt, dr] = &rows;
    let mut det: Option<Bernstein3> = None;
    for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
        let [k, l] = match (i, j) {
            (0, 1) => [2, 3],
            (0, 2) => [1, 3],
            (0, 3) => [1, 2],
            (1, 2) => [0, 3],
            (1, 3) => [0, 2],
            _ => [0, 1],
        };
        let top = minor(&h[i], &h[j], &ds[i], &ds[j]);
        let bottom = minor(&dt[k], &dt[l], &dr[k], &dr[l]);
        let sign = if (i + j + 1) % 2 == 0 { 1.0 } else { -1.0 };
        let term = top.mul(&bottom).scaled(sign);
        det = Some(match det {
            Some(d) => d.add(&term),
            None => term,
        });
    }
    // det [H; dH] = -w^4 det J.
    det.map_or_else(|| Bernstein3::zeros([1, 1, 1]), |d| d.scaled(-1.0))
}

/// Where the deformed det J was shown to leave the undeformed orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fold {
    /// The element (index per direction in the deformed geometry's elements).
    pub element: [usize; 3],
    /// The parameter where det J has the wrong sign or vanishes, where one was found (else the
    /// element could not be shown to keep its sign).
    pub param: Option<[f64; 3]>,
}

/// Whether `c1` keeps the sign of `c0` (both times the orientation) on the unit box: `Ok`, or
/// the local point of a proven fold (`Some`), or `None` if undecided after [`MAX_DEPTH`].
fn keeps_sign(
    c0: &Bernstein3,
    c1: &Bernstein3,
    zero: f64,
    depth: u32,
) -> Result<(), Option<[f64; 3]>> {
    if c1.min() > 0.0 {
        return Ok(());
    }
    for ((v0, x), (v1, _)) in c0.corners().into_iter().zip(c1.corners()) {
        if v1 < -zero || (v1 <= 0.0 && v0 > zero) {
            return Err(Some(x));
        }
    }
    if depth == MAX_DEPTH {
        // As degenerate as the undeformed block (a collapsed face), no more.
        return if c1.min() >= -zero && c0.min() <= zero {
            Ok(())
        } else {
            Err(None)
        };
    }
    let split = |p: &Bernstein3| {
        let (a, b) = p.halves(0);
        [a, b].into_iter().flat_map(|q| {
            let (c, d) = q.halves(1);
            [c, d].into_iter().flat_map(|r| {
                let (e, f) = r.halves(2);
                [e, f]
            })
        })
    };
    for (child, (p0, p1)) in split(c0).zip(split(c1)).enumerate() {
        if let Err(at) = keeps_sign(&p0, &p1, zero, depth + 1) {
            let off = [0, 1, 2].map(|d| (child >> (2 - d) & 1) as f64 * 0.5);
            return Err(at.map(|x| [0, 1, 2].map(|d| off[d] + 0.5 * x[d])));
        }
    }
    Ok(())
}

/// Checks that `deformed` keeps the orientation of `undeformed` on every element: the sign of
/// det J of the undeformed block (that of its signed volume, so a left-handed block counts as
/// negative) must hold throughout the deformed one. Both volumes are on the same basis (the
/// caller refines the undeformed one onto the deformed one's), dim 3. Where the undeformed
/// det J vanishes (collapsed faces), the deformed one may vanish too.
pub(crate) fn check_orientation(
    undeformed: &SplineVolume,
    deformed: &SplineVolume,
) -> Result<(), Fold> {
    let (b0, b1) = (BezierVolume::new(undeformed), BezierVolume::new(deformed));
    let (r0, r1) = (undeformed.is_rational(), deformed.is_rational());
    let ne = b1.elements();
    let count = ne.iter().product::<usize>();
    let dets0: Vec<Bernstein3> = (0..count).map(|e| element_det(&b0, e, r0)).collect();
    let volume: f64 = dets0.iter().map(Bernstein3::mean).sum();
    let sign = if volume < 0.0 { -1.0 } else { 1.0 };
    for (e, d0) in dets0.into_iter().enumerate() {
        let c0 = d0.scaled(sign);
        let c1 = element_det(&b1, e, r1).scaled(sign);
        let zero = ZERO_RELATIVE * c0.max_abs();
        let element = [e % ne[0], (e / ne[0]) % ne[1], e / (ne[0] * ne[1])];
        if let Err(at) = keeps_sign(&c0, &c1, zero, 0) {
            let param = at.map(|x| {
                [0, 1, 2].map(|d| {
                    let b = &b1.breaks[d];
                    b[element[d]] + x[d] * (b[element[d] + 1] - b[element[d]])
                })
            });
            return Err(Fold { element, param });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(order: [usize; 3], f: impl Fn([usize; 3]) -> f64) -> Bernstein3 {
        let c = Bernstein3::indices(order).map(f).collect();
        Bernstein3 { order, c }
    }

    /// The value at local `x` by de Casteljau along each direction.
    fn value(p: &Bernstein3, x: [f64; 3]) -> f64 {
        let mut acc = 0.0;
        for i in Bernstein3::indices(p.order) {
            let b: f64 = (0..3)
                .map(|d| {
                    let n = p.order[d] - 1;
                    binomial(n, i[d])
                        * x[d].powi(i[d] as i32)
                        * (1.0 - x[d]).powi((n - i[d]) as i32)
                })
                .product();
            acc += b * p.c[p.idx(i)];
        }
        acc
    }

    #[test]
    fn products_halves_and_derivatives_are_exact() {
        let a = poly([3, 2, 2], |i| (i[0] + 2 * i[1]) as f64 - 0.5 * i[2] as f64);
        let b = poly([2, 3, 1], |i| 1.0 + i[0] as f64 * i[1] as f64 - i[2] as f64);
        let ab = a.mul(&b);
        let (lo, hi) = ab.halves(1);
        let da = a.derivative(0);
        for x in [[0.1, 0.7, 0.3], [0.9, 0.2, 0.6], [0.5, 0.5, 0.5]] {
            let want = value(&a, x) * value(&b, x);
            assert!((value(&ab, x) - want).abs() < 1e-12);
            let (y, half) = if x[1] < 0.5 {
                (2.0 * x[1], &lo)
            } else {
                (2.0 * x[1] - 1.0, &hi)
            };
            assert!((value(half, [x[0], y, x[2]]) - want).abs() < 1e-12);
            let h = 1e-6;
            let fd =
                (value(&a, [x[0] + h, x[1], x[2]]) - value(&a, [x[0] - h, x[1], x[2]])) / (2.0 * h);
            assert!((value(&da, x) - fd).abs() < 1e-7);
        }
    }
}
