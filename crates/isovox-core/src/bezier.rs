//! Bezier forms of the splines: extraction (blossoms), degree elevation, the Bernstein basis and
//! the trivariate [`BezierVolume`] that the GPU evaluates.
//!
//! Why: a B-spline evaluation searches a knot vector and runs the Cox-de Boor triangle with
//! divisions by knot differences; on a SIMD-masked device such as lavapipe every one of those
//! loops and branches costs its full code in every lane group, taken or not. The Bezier form of
//! an element needs neither: the element is found among the (few) breakpoints, and the sum runs
//! over a fixed number of terms with the Bernstein basis. Every spline of one role (the geometry
//! maps, the fields) is elevated to one order per direction, so the GPU's loops have constant
//! trip counts (`GEOMETRY_ORDER_U/V/W`, `FIELD_ORDER_U/V/W` in `shaders/spline.wgsl`).
//!
//! [`BezierVolume::eval_d1`] is the line-for-line twin of `spline_eval` in `shaders/spline.wgsl`;
//! `tests/volume.rs` holds it to [`SplineVolume::eval_derivs`] on every built-in model.

use crate::knots::{KnotVector, MAX_ORDER};
use crate::volume::{MAX_DIM, SplineVolume, VolumeDerivs};

/// The blossom of the polynomial piece on knot span `span` of `kv` (degree p) at the arguments
/// `x[0..p]`, from the `p + 1` homogeneous control values `d` (overwritten): de Boor's algorithm
/// with argument `x[r - 1]` at level `r`. With every argument in the span, all weights are convex.
fn blossom(kv: &KnotVector, span: usize, d: &mut [[f64; 4]; MAX_ORDER], x: &[f64]) -> [f64; 4] {
    let p = kv.degree();
    let k = kv.knots();
    for r in 1..=p {
        for j in (r..=p).rev() {
            let i = span + j - p;
            let a = (x[r - 1] - k[i]) / (k[i + p + 1 - r] - k[i]);
            for c in 0..4 {
                d[j][c] = (1.0 - a) * d[j - 1][c] + a * d[j][c];
            }
        }
    }
    d[p]
}

/// The Bezier control values of the piece on span `span` restricted to `[lo, hi]` (inside the
/// span): point `m` is the blossom at `(lo^(p-m), hi^m)`. For `[lo, hi]` = the span this is Boehm
/// knot insertion of both span ends to multiplicity p (Bezier extraction); for a sub-interval it
/// is that followed by de Casteljau subdivision (both are blossom evaluations).
pub(crate) fn bezier_1d(
    kv: &KnotVector,
    span: usize,
    ctrl: &[[f64; 4]; MAX_ORDER],
    lo: f64,
    hi: f64,
) -> [[f64; 4]; MAX_ORDER] {
    let p = kv.degree();
    let mut out = [[0.0; 4]; MAX_ORDER];
    let mut args = [0.0; MAX_ORDER];
    for m in 0..=p {
        for (r, a) in args.iter_mut().enumerate().take(p) {
            *a = if r < p - m { lo } else { hi };
        }
        let mut d = *ctrl;
        out[m] = blossom(kv, span, &mut d, &args[..p]);
    }
    out
}

/// One degree elevation of a Bezier curve with `n` control values (degree `n - 1` -> `n`),
/// exact: `Q_i = (i / n) P_{i-1} + (1 - i / n) P_i`.
pub(crate) fn elevate_once(old: &[[f64; 4]; MAX_ORDER], n: usize) -> [[f64; 4]; MAX_ORDER] {
    let mut out = [[0.0; 4]; MAX_ORDER];
    for (i, q) in out.iter_mut().enumerate().take(n + 1) {
        let a = i as f64 / n as f64;
        let prev = if i > 0 { old[i - 1] } else { [0.0; 4] };
        let cur = if i < n { old[i] } else { [0.0; 4] };
        for c in 0..4 {
            q[c] = a * prev[c] + (1.0 - a) * cur[c];
        }
    }
    out
}

/// The Bernstein polynomials of `order` (degree `order - 1`) at `u` and their derivatives. Twin
/// of `bernstein` in `shaders/spline.wgsl`: the basis of one degree less by the triangle
/// `B_i = (1 - u) B_i + u B_{i-1}`, then the last level and its derivative from it.
pub fn bernstein(order: usize, u: f64) -> ([f64; MAX_ORDER], [f64; MAX_ORDER]) {
    let v = 1.0 - u;
    let mut c = [0.0; MAX_ORDER];
    c[0] = 1.0;
    for r in 1..order.saturating_sub(1) {
        let mut prev = 0.0;
        for ci in c.iter_mut().take(r + 1) {
            let cur = *ci;
            *ci = v * cur + u * prev;
            prev = cur;
        }
    }
    let mut b = [0.0; MAX_ORDER];
    let mut db = [0.0; MAX_ORDER];
    if order <= 1 {
        b[0] = 1.0;
        return (b, db);
    }
    let p = (order - 1) as f64;
    for i in 0..order {
        let lo = if i > 0 { c[i - 1] } else { 0.0 };
        let hi = if i + 1 < order { c[i] } else { 0.0 };
        b[i] = v * hi + u * lo;
        db[i] = p * (lo - hi);
    }
    (b, db)
}

/// A trivariate spline in Bezier form: per direction its breakpoints (the element boundaries),
/// per element its rational Bezier control values in homogeneous form.
///
/// `hom[first(e) + a + order[0] * (b + order[1] * c)]` is control value `(a, b, c)` of element
/// `e = eu + ne_u * (ev + ne_v * ew)`, `first(e) = e * order[0] * order[1] * order[2]`; a value is
/// `(w x, w y, w z, w)` for a geometry map, `(w f, 0, 0, w)` for a scalar field.
#[derive(Clone, Debug, PartialEq)]
pub struct BezierVolume {
    pub breaks: [Vec<f64>; 3],
    pub order: [usize; 3],
    /// Components of the values (1 to 3).
    pub dim: usize,
    pub hom: Vec<[f64; 4]>,
}

/// One element's control values (`order`, u fastest) with every line along `dir` replaced by
/// `f` of it: a line of `order[dir]` values in, `order[dir] + grow` values out (the element's
/// layout with the new order). Extraction (`grow` 0) and degree elevation (1) both work line by
/// line.
fn map_lines(
    element: &[[f64; 4]],
    order: [usize; 3],
    dir: usize,
    grow: usize,
    mut f: impl FnMut(&[[f64; 4]; MAX_ORDER]) -> [[f64; 4]; MAX_ORDER],
) -> Vec<[f64; 4]> {
    let mut to = order;
    to[dir] += grow;
    let at = |o: [usize; 3], i: [usize; 3]| i[0] + o[0] * (i[1] + o[1] * i[2]);
    let mut out = vec![[0.0; 4]; to.iter().product()];
    let (d1, d2) = ((dir + 1) % 3, (dir + 2) % 3);
    for k2 in 0..order[d2] {
        for k1 in 0..order[d1] {
            let mut idx = [0usize; 3];
            idx[d1] = k1;
            idx[d2] = k2;
            let mut line = [[0.0; 4]; MAX_ORDER];
            for (i, h) in line.iter_mut().enumerate().take(order[dir]) {
                idx[dir] = i;
                *h = element[at(order, idx)];
            }
            let mapped = f(&line);
            for (i, h) in mapped.iter().enumerate().take(to[dir]) {
                idx[dir] = i;
                out[at(to, idx)] = *h;
            }
        }
    }
    out
}

impl BezierVolume {
    /// The Bezier form of `v` (components beyond the third are dropped): per element, Bezier
    /// extraction along u for each of its rows, then along v, then along w.
    pub fn new(v: &SplineVolume) -> Self {
        let kv = v.knots();
        let order = v.orders();
        let dim = v.dim().min(3);
        let elems = [0, 1, 2].map(|d| kv[d].elements());
        let per = order[0] * order[1] * order[2];
        let mut hom = Vec::with_capacity(elems[0].len() * elems[1].len() * elems[2].len() * per);
        let hom_of = |idx: usize| {
            let w = v.weight(idx);
            let c = v.control_value(idx);
            let mut h = [0.0, 0.0, 0.0, w];
            for (d, hd) in h.iter_mut().enumerate().take(dim) {
                *hd = c[d] * w;
            }
            h
        };
        for &(sw, w0, w1) in &elems[2] {
            for &(sv, v0, v1) in &elems[1] {
                for &(su, u0, u1) in &elems[0] {
                    // The element's order^3 active B-spline control values, then Bezier
                    // extraction along u, v and w in turn.
                    let mut e = Vec::with_capacity(per);
                    for c in 0..order[2] {
                        for b in 0..order[1] {
                            for a in 0..order[0] {
                                let (i, j, k) = (
                                    su + a + 1 - order[0],
                                    sv + b + 1 - order[1],
                                    sw + c + 1 - order[2],
                                );
                                e.push(hom_of(v.index(i, j, k)));
                            }
                        }
                    }
                    for (dir, (span, lo, hi)) in [(su, u0, u1), (sv, v0, v1), (sw, w0, w1)]
                        .into_iter()
                        .enumerate()
                    {
                        e = map_lines(&e, order, dir, 0, |line| {
                            bezier_1d(&kv[dir], span, line, lo, hi)
                        });
                    }
                    hom.extend(e);
                }
            }
        }
        Self {
            breaks: [0, 1, 2].map(|d| kv[d].breakpoints()),
            order,
            dim,
            hom,
        }
    }

    /// Elements per direction.
    pub fn elements(&self) -> [usize; 3] {
        [0, 1, 2].map(|d| self.breaks[d].len() - 1)
    }

    /// Control values per element.
    pub fn per_element(&self) -> usize {
        self.order[0] * self.order[1] * self.order[2]
    }

    /// The same volume with `order` control values per direction in every element (degree
    /// elevation, exact; at least the volume's own orders, at most [`MAX_ORDER`]).
    pub fn elevated(&self, order: [usize; 3]) -> BezierVolume {
        let mut cur = self.clone();
        for dir in 0..3 {
            let target = order[dir].clamp(cur.order[dir], MAX_ORDER);
            while cur.order[dir] < target {
                let n = cur.order[dir];
                let per = cur.per_element();
                cur.hom = cur
                    .hom
                    .chunks_exact(per)
                    .flat_map(|e| map_lines(e, cur.order, dir, 1, |line| elevate_once(line, n)))
                    .collect();
                cur.order[dir] = n + 1;
            }
        }
        cur
    }

    /// The element of `t` along `axis` (`t` in the domain): right-continuous, the upper end in
    /// the last element. Twin of `find_element` in `shaders/spline.wgsl`.
    pub fn find_element(&self, axis: usize, t: f64) -> usize {
        let b = &self.breaks[axis];
        let (mut lo, mut hi) = (0usize, b.len() - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if t < b[mid] {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    }

    /// Value and first derivatives at `uvw` (clamped to the domain): the element, its local
    /// coordinates, the Bernstein bases, the homogeneous sum row by row, the quotient rule. Twin
    /// of `spline_eval` in `shaders/spline.wgsl`.
    pub fn eval_d1(&self, uvw: [f64; 3]) -> VolumeDerivs {
        let ne = self.elements();
        let mut elem = [0usize; 3];
        let mut basis = [([0.0; MAX_ORDER], [0.0; MAX_ORDER]); 3];
        for d in 0..3 {
            let b = &self.breaks[d];
            // NaN to the lower end, as `SplineVolume::clamp` and WGSL `clamp_param`.
            let t = if uvw[d].is_nan() {
                b[0]
            } else {
                uvw[d].clamp(b[0], b[ne[d]])
            };
            let e = self.find_element(d, t);
            let inv_len = 1.0 / (b[e + 1] - b[e]);
            let (n, mut dn) = bernstein(self.order[d], ((t - b[e]) * inv_len).clamp(0.0, 1.0));
            for x in dn.iter_mut() {
                *x *= inv_len;
            }
            elem[d] = e;
            basis[d] = (n, dn);
        }
        let [(bu, dbu), (bv, dbv), (bw, dbw)] = basis;
        let first = (elem[0] + ne[0] * (elem[1] + ne[1] * elem[2])) * self.per_element();
        let [ou, ov, ow] = self.order;
        let fma = |acc: &mut [f64; 4], f: f64, h: &[f64; 4]| {
            for c in 0..4 {
                acc[c] += f * h[c];
            }
        };
        let (mut a0, mut au, mut av, mut aw) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        for c in 0..ow {
            let (mut p0, mut pu, mut pv) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            for b in 0..ov {
                let (mut r0, mut ru) = ([0.0; 4], [0.0; 4]);
                for a in 0..ou {
                    let h = &self.hom[first + a + ou * (b + ov * c)];
                    fma(&mut r0, bu[a], h);
                    fma(&mut ru, dbu[a], h);
                }
                fma(&mut p0, bv[b], &r0);
                fma(&mut pu, bv[b], &ru);
                fma(&mut pv, dbv[b], &r0);
            }
            fma(&mut a0, bw[c], &p0);
            fma(&mut au, bw[c], &pu);
            fma(&mut av, bw[c], &pv);
            fma(&mut aw, dbw[c], &p0);
        }
        let mut out = VolumeDerivs::default();
        let inv_w = 1.0 / a0[3];
        for d in 0..self.dim.min(MAX_DIM) {
            out.value[d] = a0[d] * inv_w;
            out.d1[0][d] = (au[d] - au[3] * out.value[d]) * inv_w;
            out.d1[1][d] = (av[d] - av[3] * out.value[d]) * inv_w;
            out.d1[2][d] = (aw[d] - aw[3] * out.value[d]) * inv_w;
        }
        out
    }
}
