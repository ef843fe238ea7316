//! Tensor-product B-spline volumes (trivariate), optionally rational (NURBS).
//!
//! One type serves the geometry map phi (dim 3) and scalar fields rho (dim 1): the same
//! evaluation code, the same validation. Control values are stored Euclidean, `dim` per control
//! point, with the first parametric index (u) running fastest, as in GoTools `.g2`. Rational
//! volumes keep a separate weight per control point and are evaluated in homogeneous form with the
//! quotient rule, so derivatives are exact.
//!
//! Evaluation never allocates and never panics: parameters are clamped to the domain (NaN to its
//! lower end). The hot paths (points, Jacobians, field values: [`SplineVolume::eval_d1`]) use
//! the volume's Bezier form ([`crate::bezier`]), which `shaders/spline.wgsl` mirrors;
//! [`SplineVolume::eval_derivs`] is the definition it is tested against.

use crate::bezier::BezierVolume;
use crate::error::SplineError;
use crate::knots::{BasisDers, KnotVector};
use glam::{DMat3, DVec3};

/// Largest number of control points per volume that any reader accepts. Checked before anything
/// of that size is allocated (a corrupt header must not allocate terabytes).
pub const MAX_CONTROL_POINTS: usize = 1 << 24;
/// Largest `dim` (components per control point).
pub const MAX_DIM: usize = 4;

/// Value and partial derivatives of a volume at one parameter, `dim` components used.
/// Second derivatives are ordered `uu, uv, uw, vv, vw, ww`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VolumeDerivs {
    pub value: [f64; MAX_DIM],
    pub d1: [[f64; MAX_DIM]; 3],
    pub d2: [[f64; MAX_DIM]; 6],
}

/// Index of the second derivative `d^2 / (d a d b)` in [`VolumeDerivs::d2`].
pub const fn d2_index(a: usize, b: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    match (a, b) {
        (0, 0) => 0,
        (0, 1) => 1,
        (0, 2) => 2,
        (1, 1) => 3,
        (1, 2) => 4,
        _ => 5,
    }
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };
    pub fn include(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    pub fn size(&self) -> DVec3 {
        (self.max - self.min).max(DVec3::ZERO)
    }
    pub fn diagonal(&self) -> f64 {
        self.size().length()
    }
    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }
    /// The eight corners (bit 0 of the index picks x's max, bit 1 y's, bit 2 z's).
    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|c| {
            DVec3::new(
                if c & 1 == 0 { self.min.x } else { self.max.x },
                if c & 2 == 0 { self.min.y } else { self.max.y },
                if c & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }
    /// Grown by `margin` on every side.
    pub fn expanded(&self, margin: f64) -> Aabb {
        Aabb {
            min: self.min - DVec3::splat(margin),
            max: self.max + DVec3::splat(margin),
        }
    }
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// The six boundary faces of a volume, in GoTools/IFEM numbering order (1..6 = umin..wmax).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Face {
    UMin,
    UMax,
    VMin,
    VMax,
    WMin,
    WMax,
}

impl Face {
    pub const ALL: [Face; 6] = [
        Face::UMin,
        Face::UMax,
        Face::VMin,
        Face::VMax,
        Face::WMin,
        Face::WMax,
    ];
    /// The parametric direction held fixed on this face.
    pub fn axis(self) -> usize {
        self as usize / 2
    }
    /// Whether the face lies at the upper end of its axis.
    pub fn is_max(self) -> bool {
        self as usize % 2 == 1
    }
    /// The two free directions, in increasing order.
    pub fn free_axes(self) -> [usize; 2] {
        match self.axis() {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        }
    }
    pub fn name(self) -> &'static str {
        ["umin", "umax", "vmin", "vmax", "wmin", "wmax"][self as usize]
    }
}

/// A trivariate tensor-product (rational) B-spline with `dim` components.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineVolume {
    dim: usize,
    knots: [KnotVector; 3],
    /// Euclidean control values, `dim` per point, u fastest then v then w.
    coefs: Vec<f64>,
    /// Per-point weights (rational volumes only); all finite and > 0.
    weights: Option<Vec<f64>>,
    /// The Bezier form, extracted at the first [`SplineVolume::eval_d1`].
    bezier: BezierCache,
}

/// The Bezier form of a volume, built once on first use; `None` where it would exceed
/// [`MAX_BEZIER_VALUES`] (or the volume has more than 3 components) and the B-spline is
/// evaluated instead. A cache: it never makes two volumes unequal.
#[derive(Clone, Debug, Default)]
struct BezierCache(std::sync::OnceLock<Option<BezierVolume>>);

impl PartialEq for BezierCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The most control values a volume's Bezier form may take on the CPU (32 bytes each: 128 MiB).
pub const MAX_BEZIER_VALUES: usize = 1 << 22;

impl SplineVolume {
    /// Validates counts, finiteness and weights.
    pub fn new(
        knots: [KnotVector; 3],
        dim: usize,
        coefs: Vec<f64>,
        weights: Option<Vec<f64>>,
    ) -> Result<Self, SplineError> {
        if dim == 0 || dim > MAX_DIM {
            return Err(SplineError::Dimension(dim));
        }
        let npts = checked_point_count(&[knots[0].n(), knots[1].n(), knots[2].n()])?;
        if coefs.len() != npts * dim {
            return Err(SplineError::CoefficientCount {
                expected: npts * dim,
                got: coefs.len(),
            });
        }
        if let Some(i) = coefs.iter().position(|c| !c.is_finite()) {
            return Err(SplineError::NonFiniteCoefficient {
                index: i,
                point: i / dim,
                value: coefs[i],
            });
        }
        if let Some(w) = &weights {
            if w.len() != npts {
                return Err(SplineError::CoefficientCount {
                    expected: npts,
                    got: w.len(),
                });
            }
            if let Some(i) = w.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
                return Err(SplineError::BadWeight {
                    point: i,
                    value: w[i],
                });
            }
        }
        Ok(Self {
            dim,
            knots,
            coefs,
            weights,
            bezier: BezierCache::default(),
        })
    }

    /// Builds from homogeneous rational coefficients `w*x, w*y, w*z, w` (GoTools storage).
    pub fn from_homogeneous(
        knots: [KnotVector; 3],
        dim: usize,
        hom: &[f64],
    ) -> Result<Self, SplineError> {
        let npts = checked_point_count(&[knots[0].n(), knots[1].n(), knots[2].n()])?;
        let stride = dim + 1;
        if hom.len() != npts * stride {
            return Err(SplineError::CoefficientCount {
                expected: npts * stride,
                got: hom.len(),
            });
        }
        let mut coefs = Vec::with_capacity(npts * dim);
        let mut weights = Vec::with_capacity(npts);
        for (p, c) in hom.chunks_exact(stride).enumerate() {
            let w = c[dim];
            if !(w.is_finite() && w > 0.0) {
                return Err(SplineError::BadWeight { point: p, value: w });
            }
            weights.push(w);
            coefs.extend(c[..dim].iter().map(|x| x / w));
        }
        Self::new(knots, dim, coefs, Some(weights))
    }

    pub fn dim(&self) -> usize {
        self.dim
    }
    pub fn knots(&self) -> &[KnotVector; 3] {
        &self.knots
    }
    pub fn coefs(&self) -> &[f64] {
        &self.coefs
    }
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }
    pub fn n_ctrl(&self) -> [usize; 3] {
        [self.knots[0].n(), self.knots[1].n(), self.knots[2].n()]
    }
    pub fn orders(&self) -> [usize; 3] {
        [
            self.knots[0].order(),
            self.knots[1].order(),
            self.knots[2].order(),
        ]
    }
    pub fn num_ctrl(&self) -> usize {
        self.coefs.len() / self.dim
    }
    pub fn domain(&self) -> [(f64, f64); 3] {
        [
            self.knots[0].domain(),
            self.knots[1].domain(),
            self.knots[2].domain(),
        ]
    }
    /// Linear index of control point `(i, j, k)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        let n = self.n_ctrl();
        i + n[0] * (j + n[1] * k)
    }
    pub fn control_value(&self, idx: usize) -> &[f64] {
        &self.coefs[idx * self.dim..(idx + 1) * self.dim]
    }
    pub fn weight(&self, idx: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[idx])
    }
    /// Control point as a 3-vector (dim 3 volumes; missing components are 0).
    pub fn control_point(&self, idx: usize) -> DVec3 {
        let c = self.control_value(idx);
        DVec3::new(c[0], *c.get(1).unwrap_or(&0.0), *c.get(2).unwrap_or(&0.0))
    }
    /// Clamps a parameter into the domain.
    pub fn clamp(&self, uvw: [f64; 3]) -> [f64; 3] {
        [
            self.knots[0].clamp(uvw[0]),
            self.knots[1].clamp(uvw[1]),
            self.knots[2].clamp(uvw[2]),
        ]
    }
    /// Homogeneous control values (`w*c`, then `w`) of one point.
    fn homogeneous(&self, idx: usize) -> ([f64; MAX_DIM], f64) {
        let w = self.weight(idx);
        let mut h = [0.0; MAX_DIM];
        for (d, c) in self.control_value(idx).iter().enumerate() {
            h[d] = c * w;
        }
        (h, w)
    }

    /// Value and derivatives up to `nder` (0, 1 or 2) at `uvw` (clamped to the domain).
    pub fn eval_derivs(&self, uvw: [f64; 3], nder: usize) -> VolumeDerivs {
        let uvw = self.clamp(uvw);
        let spans = [0, 1, 2].map(|d| self.knots[d].find_span(uvw[d]));
        let b: [BasisDers; 3] = [0, 1, 2].map(|d| {
            if nder <= 1 {
                // The hot path: value and first derivatives only.
                let (n, dn) = self.knots[d].basis_d1(spans[d], uvw[d]);
                BasisDers {
                    order: self.knots[d].order(),
                    vals: [n, dn, [0.0; crate::knots::MAX_ORDER]],
                }
            } else {
                self.knots[d].basis_ders(spans[d], uvw[d], nder)
            }
        });
        let ord = self.orders();
        let nd = self.dim;
        let rational = self.is_rational();
        // Homogeneous accumulators: index 0..dim the weighted values, dim the weight.
        let mut a0 = [0.0; MAX_DIM + 1];
        let mut a1 = [[0.0; MAX_DIM + 1]; 3];
        let mut a2 = [[0.0; MAX_DIM + 1]; 6];
        for c in 0..ord[2] {
            let k = spans[2] + c + 1 - ord[2];
            for bb in 0..ord[1] {
                let j = spans[1] + bb + 1 - ord[1];
                for aa in 0..ord[0] {
                    let i = spans[0] + aa + 1 - ord[0];
                    let (h, w) = self.homogeneous(self.index(i, j, k));
                    let (nu, nv, nw) = (b[0].vals[0][aa], b[1].vals[0][bb], b[2].vals[0][c]);
                    let add = |acc: &mut [f64; MAX_DIM + 1], f: f64| {
                        for d in 0..nd {
                            acc[d] += f * h[d];
                        }
                        acc[MAX_DIM] += f * w;
                    };
                    add(&mut a0, nu * nv * nw);
                    if nder >= 1 {
                        let (du, dv, dw) = (b[0].vals[1][aa], b[1].vals[1][bb], b[2].vals[1][c]);
                        add(&mut a1[0], du * nv * nw);
                        add(&mut a1[1], nu * dv * nw);
                        add(&mut a1[2], nu * nv * dw);
                        if nder >= 2 {
                            let (ddu, ddv, ddw) =
                                (b[0].vals[2][aa], b[1].vals[2][bb], b[2].vals[2][c]);
                            add(&mut a2[0], ddu * nv * nw);
                            add(&mut a2[1], du * dv * nw);
                            add(&mut a2[2], du * nv * dw);
                            add(&mut a2[3], nu * ddv * nw);
                            add(&mut a2[4], nu * dv * dw);
                            add(&mut a2[5], nu * nv * ddw);
                        }
                    }
                }
            }
        }
        let mut out = VolumeDerivs::default();
        if !rational {
            out.value[..nd].copy_from_slice(&a0[..nd]);
            for q in 0..3 {
                out.d1[q][..nd].copy_from_slice(&a1[q][..nd]);
            }
            for q in 0..6 {
                out.d2[q][..nd].copy_from_slice(&a2[q][..nd]);
            }
            return out;
        }
        // Quotient rule on c = A / W.
        let w = a0[MAX_DIM];
        for d in 0..nd {
            out.value[d] = a0[d] / w;
        }
        if nder >= 1 {
            for q in 0..3 {
                for d in 0..nd {
                    out.d1[q][d] = (a1[q][d] - a1[q][MAX_DIM] * out.value[d]) / w;
                }
            }
        }
        if nder >= 2 {
            for a in 0..3 {
                for bq in a..3 {
                    let q = d2_index(a, bq);
                    for d in 0..nd {
                        out.d2[q][d] = (a2[q][d]
                            - a2[q][MAX_DIM] * out.value[d]
                            - a1[a][MAX_DIM] * out.d1[bq][d]
                            - a1[bq][MAX_DIM] * out.d1[a][d])
                            / w;
                    }
                }
            }
        }
        out
    }

    /// The number of Bezier elements (non-empty knot-span boxes).
    pub fn element_count(&self) -> usize {
        self.knots.iter().map(|k| k.elements().len()).product()
    }

    /// The Bezier form ([`BezierVolume::new`]), extracted on first use; `None` past
    /// [`MAX_BEZIER_VALUES`] or for more than 3 components.
    pub fn bezier(&self) -> Option<&BezierVolume> {
        self.bezier
            .0
            .get_or_init(|| {
                let per: usize = self.orders().iter().product();
                (self.dim <= 3 && self.element_count().saturating_mul(per) <= MAX_BEZIER_VALUES)
                    .then(|| BezierVolume::new(self))
            })
            .as_ref()
    }

    /// Value and first derivatives at `uvw` (clamped): [`BezierVolume::eval_d1`] of the Bezier
    /// form, which is what the GPU evaluates and faster than [`Self::eval_derivs`] (the
    /// definition, to which a test holds it: 1e-12), or `eval_derivs` where there is none.
    pub fn eval_d1(&self, uvw: [f64; 3]) -> VolumeDerivs {
        match self.bezier() {
            Some(b) => b.eval_d1(uvw),
            None => self.eval_derivs(uvw, 1),
        }
    }

    /// Value only, first component (scalar fields).
    pub fn eval_scalar(&self, uvw: [f64; 3]) -> f64 {
        self.eval_d1(uvw).value[0]
    }

    /// Point of a dim-3 volume.
    pub fn point(&self, uvw: [f64; 3]) -> DVec3 {
        let v = self.eval_d1(uvw).value;
        DVec3::new(v[0], v[1], v[2])
    }

    /// Point and Jacobian `J = [d/du | d/dv | d/dw]` (columns) of a dim-3 volume.
    pub fn point_jacobian(&self, uvw: [f64; 3]) -> (DVec3, DMat3) {
        let e = self.eval_d1(uvw);
        let col = |q: usize| DVec3::new(e.d1[q][0], e.d1[q][1], e.d1[q][2]);
        (
            DVec3::new(e.value[0], e.value[1], e.value[2]),
            DMat3::from_cols(col(0), col(1), col(2)),
        )
    }

    /// Bounding box of the control points: contains the volume (convex hull property, weights > 0).
    pub fn bbox(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for i in 0..self.num_ctrl() {
            b.include(self.control_point(i));
        }
        b
    }

    /// Range of the first component over the control values: bounds the field (convex hull).
    pub fn value_bounds(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for i in 0..self.num_ctrl() {
            let v = self.coefs[i * self.dim];
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }

    /// The Bezier elements (non-empty knot-span boxes), each with its parameter box and the
    /// bounding box of its `order^3` active control points (which contains the element).
    pub fn elements(&self) -> Vec<Element> {
        let e = [0, 1, 2].map(|d| self.knots[d].elements());
        let ord = self.orders();
        let mut out = Vec::with_capacity(e[0].len() * e[1].len() * e[2].len());
        for &(sw, w0, w1) in &e[2] {
            for &(sv, v0, v1) in &e[1] {
                for &(su, u0, u1) in &e[0] {
                    let mut bbox = Aabb::EMPTY;
                    for k in sw + 1 - ord[2]..=sw {
                        for j in sv + 1 - ord[1]..=sv {
                            for i in su + 1 - ord[0]..=su {
                                bbox.include(self.control_point(self.index(i, j, k)));
                            }
                        }
                    }
                    out.push(Element {
                        spans: [su, sv, sw],
                        param: [(u0, u1), (v0, v1), (w0, w1)],
                        bbox,
                    });
                }
            }
        }
        out
    }

    /// Greville parameter of control point `(i, j, k)`: a good Newton seed near that point.
    pub fn greville(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.knots[0].greville(i),
            self.knots[1].greville(j),
            self.knots[2].greville(k),
        ]
    }

    /// The boundary face as an exact surface: for the fixed parameter `t0` of the face, the
    /// surface control points are `sum_k N_k(t0) P_..k..` in homogeneous form. This is exact for
    /// any knot vector (clamped or not), and reduces to the control-net slice for clamped ends.
    pub fn face(&self, face: Face) -> SplineSurface {
        let axis = face.axis();
        let kv = &self.knots[axis];
        let (lo, hi) = kv.domain();
        let t0 = if face.is_max() { hi } else { lo };
        let span = kv.find_span(t0);
        let basis = kv.basis_ders(span, t0, 0);
        let [fa, fb] = face.free_axes();
        let n = self.n_ctrl();
        let (na, nb) = (n[fa], n[fb]);
        let nd = self.dim;
        let mut coefs = vec![0.0; na * nb * nd];
        let mut weights = vec![0.0; na * nb];
        for jb in 0..nb {
            for ia in 0..na {
                let mut acc = [0.0; MAX_DIM + 1];
                for r in 0..kv.order() {
                    let kk = span + r + 1 - kv.order();
                    let mut ijk = [0; 3];
                    ijk[axis] = kk;
                    ijk[fa] = ia;
                    ijk[fb] = jb;
                    let (h, w) = self.homogeneous(self.index(ijk[0], ijk[1], ijk[2]));
                    let f = basis.vals[0][r];
                    for d in 0..nd {
                        acc[d] += f * h[d];
                    }
                    acc[MAX_DIM] += f * w;
                }
                let p = ia + na * jb;
                weights[p] = acc[MAX_DIM];
                for d in 0..nd {
                    coefs[p * nd + d] = acc[d] / acc[MAX_DIM];
                }
            }
        }
        SplineSurface {
            dim: nd,
            knots: [self.knots[fa].clone(), self.knots[fb].clone()],
            coefs,
            weights: if self.is_rational() {
                Some(weights)
            } else {
                None
            },
        }
    }

    /// The same volume with knot `t` inserted once along `axis` (Boehm's algorithm, on the
    /// homogeneous coefficients of a rational volume): one more control point there, and a
    /// control net closer to the volume. Knot insertion is how element bounds get tight: the
    /// `order^3` control points of an element bound it (convex hull, positive weights), and
    /// refining shrinks that hull onto the element. `t` must lie strictly inside the domain.
    pub fn with_knot(&self, axis: usize, t: f64) -> Result<SplineVolume, SplineError> {
        let kv = &self.knots[axis];
        let (lo, hi) = kv.domain();
        if !(t > lo && t < hi) {
            return Err(SplineError::Other(format!(
                "knot {t} to insert is not inside the domain ({lo}, {hi}) of axis {axis}"
            )));
        }
        let p = kv.degree();
        let k = kv.find_span(t);
        let u = kv.knots();
        let n = self.n_ctrl();
        let mut m = n;
        m[axis] += 1;
        // Homogeneous values: `dim` coordinates times the weight, then the weight.
        let stride = self.dim + 1;
        let hom_at = |idx: usize| {
            let (h, w) = self.homogeneous(idx);
            let mut out = [0.0; MAX_DIM + 1];
            out[..self.dim].copy_from_slice(&h[..self.dim]);
            out[self.dim] = w;
            out
        };
        let total = m[0] * m[1] * m[2];
        let mut hom = vec![0.0; total * stride];
        for c in 0..m[2] {
            for b in 0..m[1] {
                for a in 0..m[0] {
                    let mut ijk = [a, b, c];
                    let i = ijk[axis];
                    // Q_i = P_i (i <= k - p), a_i P_i + (1 - a_i) P_{i-1} (k - p < i <= k),
                    // P_{i-1} (i > k).
                    let (i_hi, i_lo, alpha) = if i + p <= k {
                        (i, i, 1.0)
                    } else if i <= k {
                        let a_i = (t - u[i]) / (u[i + p] - u[i]);
                        (i, i - 1, a_i)
                    } else {
                        (i - 1, i - 1, 1.0)
                    };
                    ijk[axis] = i_hi;
                    let ph = hom_at(self.index(ijk[0], ijk[1], ijk[2]));
                    ijk[axis] = i_lo;
                    let pl = hom_at(self.index(ijk[0], ijk[1], ijk[2]));
                    let dst = (a + m[0] * (b + m[1] * c)) * stride;
                    for d in 0..stride {
                        hom[dst + d] = alpha * ph[d] + (1.0 - alpha) * pl[d];
                    }
                }
            }
        }
        let mut knots = u.to_vec();
        knots.insert(k + 1, t);
        let mut kvs = self.knots.clone();
        kvs[axis] = KnotVector::new(knots, kv.order())?;
        if self.is_rational() {
            SplineVolume::from_homogeneous(kvs, self.dim, &hom)
        } else {
            let coefs = hom
                .chunks_exact(stride)
                .flat_map(|c| c[..self.dim].to_vec())
                .collect();
            SplineVolume::new(kvs, self.dim, coefs, None)
        }
    }
}

/// Checks that the product of control-point counts is within [`MAX_CONTROL_POINTS`].
pub fn checked_point_count(n: &[usize]) -> Result<usize, SplineError> {
    let mut total: usize = 1;
    for &x in n {
        total = total
            .checked_mul(x)
            .filter(|&t| t <= MAX_CONTROL_POINTS)
            .ok_or(SplineError::TooLarge {
                what: "control point count",
                got: n.iter().fold(1usize, |a, &b| a.saturating_mul(b)),
                max: MAX_CONTROL_POINTS,
            })?;
    }
    Ok(total)
}

/// One Bezier element of a volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    /// Knot-span indices per direction.
    pub spans: [usize; 3],
    /// Parameter interval per direction.
    pub param: [(f64, f64); 3],
    /// Bounding box of the active control points.
    pub bbox: Aabb,
}

/// A bivariate tensor-product (rational) B-spline: a boundary face of a volume.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineSurface {
    dim: usize,
    knots: [KnotVector; 2],
    coefs: Vec<f64>,
    weights: Option<Vec<f64>>,
}

/// Point and first derivatives of a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceDerivs {
    pub point: DVec3,
    pub ds: DVec3,
    pub dt: DVec3,
}

impl SurfaceDerivs {
    /// Adds `f[q] * h` to the homogeneous sums `acc[q]` (value, d/ds, d/dt; each `w x, w y, w z,
    /// w`) for one control value `h` with basis products `f`.
    pub fn accumulate(acc: &mut [[f64; 4]; 3], f: [f64; 3], h: [f64; 4]) {
        for q in 0..3 {
            for d in 0..4 {
                acc[q][d] += f[q] * h[d];
            }
        }
    }

    /// The point and its derivatives from the homogeneous sums (the quotient rule).
    pub fn from_homogeneous(acc: &[[f64; 4]; 3]) -> Self {
        let w = acc[0][3];
        let p = DVec3::new(acc[0][0], acc[0][1], acc[0][2]) / w;
        let der = |q: usize| (DVec3::new(acc[q][0], acc[q][1], acc[q][2]) - acc[q][3] * p) / w;
        SurfaceDerivs {
            point: p,
            ds: der(1),
            dt: der(2),
        }
    }
}

impl SplineSurface {
    pub fn knots(&self) -> &[KnotVector; 2] {
        &self.knots
    }
    pub fn coefs(&self) -> &[f64] {
        &self.coefs
    }
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }
    pub fn dim(&self) -> usize {
        self.dim
    }
    pub fn n_ctrl(&self) -> [usize; 2] {
        [self.knots[0].n(), self.knots[1].n()]
    }
    pub fn domain(&self) -> [(f64, f64); 2] {
        [self.knots[0].domain(), self.knots[1].domain()]
    }
    /// Point and first derivatives (dim-3 surfaces) at `(s, t)`, clamped to the domain.
    pub fn eval(&self, st: [f64; 2]) -> SurfaceDerivs {
        let st = [self.knots[0].clamp(st[0]), self.knots[1].clamp(st[1])];
        let spans = [
            self.knots[0].find_span(st[0]),
            self.knots[1].find_span(st[1]),
        ];
        let b = [
            self.knots[0].basis_ders(spans[0], st[0], 1),
            self.knots[1].basis_ders(spans[1], st[1], 1),
        ];
        let o = [self.knots[0].order(), self.knots[1].order()];
        let na = self.knots[0].n();
        let mut acc = [[0.0f64; 4]; 3]; // value, d/ds, d/dt; xyz + w
        for bb in 0..o[1] {
            let j = spans[1] + bb + 1 - o[1];
            for aa in 0..o[0] {
                let i = spans[0] + aa + 1 - o[0];
                let idx = i + na * j;
                let w = self.weights.as_ref().map_or(1.0, |w| w[idx]);
                let c = &self.coefs[idx * self.dim..(idx + 1) * self.dim];
                let mut h = [0.0, 0.0, 0.0, w];
                for d in 0..self.dim.min(3) {
                    h[d] = c[d] * w;
                }
                let f = [
                    b[0].vals[0][aa] * b[1].vals[0][bb],
                    b[0].vals[1][aa] * b[1].vals[0][bb],
                    b[0].vals[0][aa] * b[1].vals[1][bb],
                ];
                SurfaceDerivs::accumulate(&mut acc, f, h);
            }
        }
        SurfaceDerivs::from_homogeneous(&acc)
    }
}
