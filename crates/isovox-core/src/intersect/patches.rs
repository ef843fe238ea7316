//! The boundary faces cut into sub-patches, each with its Bezier form and two conservative
//! boxes ([`PatchSet::new`], once per model).

use super::*;

/// One sub-patch of a boundary face: a rectangle of one Bezier element's parameter box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePatch {
    pub block: u32,
    pub face: Face,
    /// The face is shared with another block (a conforming interface): pass 1 skips it where it
    /// intersects the boundary alone ([`IntersectOptions::boundary_only`]).
    pub interface: bool,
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
    /// The model's interfaces and components (what boundary-only intersection pairs by and the
    /// march crosses).
    pub topology: crate::topology::Topology,
    /// Which sub-patches a ray can cross ([`PatchSet::candidates`]).
    pub index: PatchIndex,
    /// The interface faces have sub-patches too ([`PatchSet::new`]; [`PatchSet::boundary`]:
    /// not).
    pub all_faces: bool,
}

/// Bounding-volume hierarchies over the sub-patch boxes, so that a ray tests the boxes along it
/// rather than every box of the model: one over every sub-patch, one over the boundary faces'
/// alone (what [`IntersectOptions::boundary_only`] intersects). `None` where a hierarchy could
/// not be built (more than `u32::MAX` sub-patches): every sub-patch is a candidate.
#[derive(Clone, Debug)]
pub struct PatchIndex {
    pub all: Option<crate::bvh::Bvh>,
    pub boundary: Option<crate::bvh::Bvh>,
    /// The sub-patch of each item of `boundary`.
    pub boundary_patches: Vec<u32>,
}

impl PatchIndex {
    fn new(patches: &[FacePatch]) -> PatchIndex {
        let boundary_patches: Vec<u32> = (0..patches.len() as u32)
            .filter(|&k| !patches[k as usize].interface)
            .collect();
        let boxes: Vec<Aabb> = patches.iter().map(|p| p.bbox).collect();
        let boundary_boxes: Vec<Aabb> = boundary_patches
            .iter()
            .map(|&k| patches[k as usize].bbox)
            .collect();
        PatchIndex {
            all: crate::bvh::Bvh::new(&boxes).ok(),
            boundary: crate::bvh::Bvh::new(&boundary_boxes).ok(),
            boundary_patches,
        }
    }
}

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
        Self::build(model, opts, true)
    }

    /// The sub-patches of the boundary faces alone (no interface face's): what pass 1 needs where
    /// it intersects the boundary alone, a fraction of [`PatchSet::new`]'s for a model of many
    /// blocks. Such a set intersects as [`IntersectOptions::boundary_only`] whatever the options
    /// say ([`PatchSet::all_faces`]).
    pub fn boundary(model: &Model, opts: &PatchOptions) -> PatchSet {
        Self::build(model, opts, false)
    }

    /// Whether rays intersecting `self` with `opts` intersect the boundary alone.
    pub fn boundary_only(&self, opts: &IntersectOptions) -> bool {
        opts.boundary_only || !self.all_faces
    }

    fn build(model: &Model, opts: &PatchOptions, all_faces: bool) -> PatchSet {
        let mut patches = Vec::new();
        let mut faces = Vec::with_capacity(model.blocks.len());
        let mut skipped = Vec::new();
        let min_sub = opts.subdivisions.clamp(1, MAX_SUBDIVISIONS);
        let max_sub = opts.max_subdivisions.clamp(min_sub, MAX_SUBDIVISIONS);
        let max_turn = opts.max_turn_deg.to_radians();
        let topology = crate::topology::Topology::find(model);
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
                // A face the segments run on across (an interface the field is continuous
                // across); where the field jumps the face stays a boundary for pass 1.
                let interface = topology.neighbour(bi, f).is_some();
                if interface && !all_faces {
                    continue;
                }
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
                                    interface,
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
            all_faces,
            index: PatchIndex::new(&patches),
            patches,
            faces,
            skipped,
            topology,
        }
    }

    /// The sub-patches (indices into `patches`, increasing) whose boxes the ray `o + lambda d`,
    /// `lambda >= near`, may cross, into `out` (cleared first): from the hierarchy of
    /// [`PatchSet::index`] (the boundary's where `opts.boundary_only`), sorted, so that a ray
    /// tests its patches in the order a test of every patch would. Interface faces' patches are
    /// left out where `opts.boundary_only`.
    pub fn candidates(
        &self,
        origin: DVec3,
        dir: DVec3,
        opts: &IntersectOptions,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        let boundary_only = self.boundary_only(opts);
        let (bvh, ids) = if boundary_only {
            (&self.index.boundary, Some(&self.index.boundary_patches))
        } else {
            (&self.index.all, None)
        };
        let Some(bvh) = bvh else {
            out.extend(
                (0..self.patches.len() as u32)
                    .filter(|&k| !(boundary_only && self.patches[k as usize].interface)),
            );
            return;
        };
        bvh.ray(origin, dir, opts.near, f64::INFINITY, |item, _, _| {
            out.push(ids.map_or(item, |ids| ids[item as usize]));
            crate::bvh::RayStep::Continue
        });
        out.sort_unstable();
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
