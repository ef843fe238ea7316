//! The ray-casting algorithm, in f64: the CPU reference renderer and the definition that the WGSL
//! ray-caster (`shaders/raycast.wgsl`) mirrors.
//!
//! Per pixel (thesis 2.3, 3.3, 4.2.1, 5.1-5.2):
//! 1. the view ray through the pixel centre (perspective camera, eq. 5.1);
//! 2. all its intersections with the boundary faces of every block, paired into in/out segments
//!    per block ([`crate::intersect`]);
//! 3. each segment, front to back, marched from its in point with the sampling distance `ds`
//!    (eq. 3.1): every ideal sample `g_i` is inverted by Newton from the previous sample's
//!    parameter, stopping at the iteration cap, the tolerance, or (interactive mode) once
//!    `phi(p_i)` lies inside the pixel frustum; the scalar `rho(p_i)` is classified by the 1D
//!    transfer function;
//! 4. front-to-back compositing of non-associated colours with the standard length `l` (eq. 2.8),
//!    using the real distance between the approximated sample points `|phi(p_i) - phi(p_{i-1})|`,
//!    with `n` extra interpolated scalar steps between two samples (supersampling: linear, or
//!    cubic Hermite from the field's derivative along the ray); the scalar at the out
//!    intersection ends the segment (or, pre-integrated, one lookup per interval in a table of
//!    the transfer function integrated between every pair of end values,
//!    [`crate::preintegration`]); early ray termination once the opacity reaches
//!    `early_alpha`: the sub-step that reaches it takes all the transparency left (it stands in
//!    for what lies behind), so that a stopped ray shows no background. Letting the background
//!    through the last `1 - alpha` instead makes the image depend on how far the last step
//!    overshoots `early_alpha`: at a coarse step by up to one step's opacity, which in dark
//!    opaque regions is several dE (case C's direct method met the gates only at step 0.001);
//! 5. the background composited under the result.

use crate::empty_space::EmptyBricks;
use crate::intersect::{
    Hit, IntersectOptions, PatchSet, Segment, StartPoint, intersect_ray, pair_segments,
    start_points,
};
use crate::inversion::InversionOptions;
use crate::model::Model;
use crate::preintegration::PreIntegrated;
use crate::scene::{Camera, MAX_CLIP_PLANES, ScalarInterpolation, TransferFunction};
use crate::voxel::shown_field;
use glam::DVec3;

/// A perspective view: the camera's frame and its projection (eq. 5.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub eye: DVec3,
    /// Unit view direction, right and up vectors (a right-handed orthonormal frame).
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub tan_half_fov_y: f64,
    pub aspect: f64,
    pub width: u32,
    pub height: u32,
    pub near: f64,
    pub far: f64,
}

impl View {
    /// The view of a scene camera at its resolution.
    pub fn new(camera: &Camera) -> Self {
        Self::with_size(camera, camera.resolution[0], camera.resolution[1])
    }

    /// The same camera rendered at another resolution.
    pub fn with_size(camera: &Camera, width: u32, height: u32) -> Self {
        let eye = DVec3::from_array(camera.eye);
        let target = DVec3::from_array(camera.target);
        let forward = (target - eye).normalize_or(DVec3::NEG_Z);
        let right = forward
            .cross(DVec3::from_array(camera.up))
            .normalize_or(DVec3::X);
        let up = right.cross(forward);
        Self {
            eye,
            forward,
            right,
            up,
            tan_half_fov_y: (0.5 * camera.fov_y_deg.to_radians()).tan(),
            aspect: width.max(1) as f64 / height.max(1) as f64,
            width: width.max(1),
            height: height.max(1),
            near: camera.near,
            far: camera.far,
        }
    }

    /// Origin and unit direction of the ray through the centre of pixel `(px, py)` (row 0 at the
    /// top).
    pub fn ray(&self, px: u32, py: u32) -> (DVec3, DVec3) {
        let x =
            (2.0 * (px as f64 + 0.5) / self.width as f64 - 1.0) * self.tan_half_fov_y * self.aspect;
        let y = (1.0 - 2.0 * (py as f64 + 0.5) / self.height as f64) * self.tan_half_fov_y;
        (
            self.eye,
            (self.forward + x * self.right + y * self.up).normalize(),
        )
    }

    /// Projection entries `A = 1 / (aspect tan(fov/2))` and `C = 1 / tan(fov/2)` of eq. 5.1
    /// (a symmetric frustum: B = D = 0).
    pub fn projection_ac(&self) -> (f64, f64) {
        (
            1.0 / (self.aspect * self.tan_half_fov_y),
            1.0 / self.tan_half_fov_y,
        )
    }

    /// Eye-space coordinates (OpenGL convention: z < 0 in front of the eye).
    pub fn eye_space(&self, x: DVec3) -> DVec3 {
        let d = x - self.eye;
        DVec3::new(d.dot(self.right), d.dot(self.up), -d.dot(self.forward))
    }

    /// The pixel frustum's width and height `(eps_w, eps_h)` at world point `x` (eq. 5.6, 5.7),
    /// with `p = 2 / width` and `2 / height` the pixel size in clip space. Finite everywhere:
    /// points at or behind the eye get 0 (the grid is never good enough there).
    pub fn pixel_footprint(&self, x: DVec3) -> (f64, f64) {
        let e = self.eye_space(x);
        let (a, c) = self.projection_ac();
        let (px, py) = (2.0 / self.width as f64, 2.0 / self.height as f64);
        let z = e.z;
        if z.is_nan() || z >= 0.0 {
            return (0.0, 0.0);
        }
        let eps = |p: f64, coef: f64, xy: f64| {
            let den = coef * (xy.abs() - z) - p * z;
            let v = p * z * z / den;
            if v.is_finite() && v > 0.0 { v } else { 0.0 }
        };
        (eps(px, a, e.x), eps(py, c, e.y))
    }

    /// Radius of the pixel frustum at `x`: `0.5 * min(eps_w, eps_h)` (thesis 3.7, 5.2.2).
    pub fn pixel_radius(&self, x: DVec3) -> f64 {
        let (w, h) = self.pixel_footprint(x);
        0.5 * w.min(h)
    }

    /// Bounds `(min, max)` of [`View::pixel_radius`] over the points of `aabb` (world
    /// coordinates), so that the geometric criterion `pixel_radius > V_d` can be decided for a
    /// whole block or model: never met where `max <= V_d`, always where `min > V_d`.
    ///
    /// `eps = p Z^2 / (coef (|x| + Z) + p Z)` (eq. 5.6/5.7 with `Z = -z_eye > 0`) grows with the
    /// depth `Z` and shrinks with the lateral `|x|`, so over the box of the corners' eye-space
    /// coordinates (which holds the box) it is largest at the far depth and the smallest `|x|`,
    /// smallest at the near depth and the largest `|x|`. A box reaching the eye plane has min 0.
    pub fn pixel_radius_bounds(&self, aabb: &crate::volume::Aabb) -> (f64, f64) {
        self.pixel_radius_bounds_box(aabb)
    }

    /// [`View::pixel_radius_bounds`] of every sample a ray can take inside a model whose boundary
    /// lies in the union of `boxes` (its sub-patch boxes): per box, folded. Valid because a
    /// sample lies on a ray between two boundary hits and along a ray the radius is linear in
    /// the depth (`|x| = k Z`), so it lies between the radii at the two hits. Much tighter than
    /// the model's box for oblique views of large models. `(0, 0)` for no boxes.
    pub fn pixel_radius_bounds_over(
        &self,
        boxes: impl IntoIterator<Item = crate::volume::Aabb>,
    ) -> (f64, f64) {
        let (lo, hi) = boxes
            .into_iter()
            .map(|b| self.pixel_radius_bounds_box(&b))
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), (l, h)| {
                (lo.min(l), hi.max(h))
            });
        (if lo.is_finite() { lo } else { 0.0 }, hi)
    }

    fn pixel_radius_bounds_box(&self, aabb: &crate::volume::Aabb) -> (f64, f64) {
        let (a, c) = self.projection_ac();
        let (px, py) = (2.0 / self.width as f64, 2.0 / self.height as f64);
        let mut lo = DVec3::INFINITY;
        let mut hi = DVec3::NEG_INFINITY;
        for p in aabb.corners() {
            let e = self.eye_space(p);
            lo = lo.min(e);
            hi = hi.max(e);
        }
        // Depth Z = -z: [z_near, z_far].
        let (z_near, z_far) = (-hi.z, -lo.z);
        let eps = |p: f64, coef: f64, lateral: f64, z: f64| {
            if z.is_nan() || z <= 0.0 {
                return 0.0;
            }
            let v = p * z * z / (coef * (lateral + z) + p * z);
            if v.is_finite() && v > 0.0 { v } else { 0.0 }
        };
        let nearest = |l: f64, h: f64| {
            if l <= 0.0 && h >= 0.0 {
                0.0
            } else {
                l.abs().min(h.abs())
            }
        };
        let farthest = |l: f64, h: f64| l.abs().max(h.abs());
        let max = 0.5
            * eps(px, a, nearest(lo.x, hi.x), z_far).min(eps(py, c, nearest(lo.y, hi.y), z_far));
        let min = 0.5
            * eps(px, a, farthest(lo.x, hi.x), z_near).min(eps(
                py,
                c,
                farthest(lo.y, hi.y),
                z_near,
            ));
        (min, max)
    }
}

/// How samples are taken and composited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchSettings {
    /// Sampling distance ds (model units).
    pub step: f64,
    /// Extra linearly interpolated scalar steps between two samples.
    pub supersampling: u32,
    /// Sub-steps by the transfer function's feature size instead ([`sub_steps`]).
    pub adaptive_supersampling: bool,
    /// Accumulated opacity at which a ray stops.
    pub early_alpha: f64,
    /// Standard length l of eq. 2.8.
    pub standard_length: f64,
    /// Newton iteration cap per sample.
    pub newton_iters: u32,
    /// Newton tolerance (absolute, model units).
    pub newton_tol: f64,
    /// Stop Newton once `phi(p)` is inside the pixel frustum (interactive); off for the reference.
    pub frustum_stop: bool,
    /// Cap on samples per ray (bounded time for absurd steps); capped rays are counted.
    pub max_samples: u32,
    /// The scene's clipping planes.
    pub clip: Clip,
    /// The scene's local illumination, if any.
    pub shading: Option<crate::scene::Shading>,
    /// The scalar between two samples.
    pub interpolation: ScalarInterpolation,
    /// Jump over bricks the transfer function makes transparent where a
    /// [`crate::empty_space::EmptyBricks`] is given (linear interpolation only).
    pub empty_space_skipping: bool,
    /// Composite each interval by a lookup in the pre-integrated table
    /// ([`crate::preintegration`]) instead of sub-steps (linear interpolation only).
    pub pre_integration: bool,
}

/// A sample's lighting `[factor on the colour, specular term]` for the world-space field
/// gradient `grad` seen along the unit ray direction `dir` (a headlight: l = h = -dir,
/// two-sided). A zero or non-finite gradient (a flat field) is lit as facing the light. Twin of
/// `light_of` in raycast.wgsl.
pub fn light(sh: &crate::scene::Shading, grad: DVec3, dir: DVec3) -> [f64; 2] {
    let g2 = grad.length_squared();
    let c = if g2 > 0.0 && g2.is_finite() {
        (grad.dot(dir).abs() / g2.sqrt()).min(1.0)
    } else {
        1.0
    };
    [
        sh.ambient + sh.diffuse * c,
        sh.specular * c.powf(sh.shininess),
    ]
}

/// The world-space gradient `J^-T g` of a field with parameter gradient `g` where the map's
/// Jacobian is `j` (zero where `j` is singular). Twin of `world_gradient` in raycast.wgsl.
pub fn world_gradient(j: glam::DMat3, g: DVec3) -> DVec3 {
    let det = j.determinant();
    if det == 0.0 || !det.is_finite() {
        return DVec3::ZERO;
    }
    j.transpose().inverse() * g
}

/// What a sample gives the compositing: the field value, its lighting (`[1, 0]`, unlit, without
/// shading) and the field's derivative along the ray (0 unless the interpolation is Hermite).
#[derive(Clone, Copy, Debug, PartialEq)]
struct FieldSample {
    s: f64,
    light: [f64; 2],
    slope: f64,
}

/// The spline sample at parameter `p` of `block`: the gradient only where shading or Hermite
/// interpolation needs it, through the map's Jacobian `jac` (Newton's, where a Newton run gave
/// the sample; `None`: the Jacobian at `p`).
fn field_sample(
    model: &Model,
    block: usize,
    p: [f64; 3],
    jac: Option<glam::DMat3>,
    dir: DVec3,
    set: &MarchSettings,
) -> FieldSample {
    let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
    if set.shading.is_none() && !hermite {
        return FieldSample {
            s: shown_field(model, block, p),
            light: [1.0, 0.0],
            slope: 0.0,
        };
    }
    let (s, g) = crate::voxel::shown_field_gradient(model, block, p);
    let j = jac.unwrap_or_else(|| model.blocks[block].geometry.point_jacobian(p).1);
    let grad = world_gradient(j, g);
    let slope = grad.dot(dir);
    FieldSample {
        s,
        light: set.shading.map_or([1.0, 0.0], |sh| light(&sh, grad, dir)),
        // A singular Jacobian's overflow: no slope rather than a non-finite scalar.
        slope: if hermite && slope.is_finite() {
            slope
        } else {
            0.0
        },
    }
}

/// Most sub-steps of adaptive supersampling per interval.
pub const ADAPTIVE_MAX_STEPS: u32 = 256;

/// Sub-steps of the interval from `s0` to `s1` (end slopes scaled by its length `d0`, `d1`; 0
/// for linear): `fixed + 1`, or with a sub-step `delta > 0` (adaptive supersampling, the
/// transfer function's [`TransferFunction::feature_size`]) more where that keeps the scalar's
/// change per sub-step within `delta`, up to [`ADAPTIVE_MAX_STEPS`]. Never fewer: measured on
/// case C, one sub-step where the scalar barely moves biases the right-endpoint sum (mean dE
/// 0.085 at every step against 0.041). Twin of `sub_steps` in raycast.wgsl.
pub fn sub_steps(s0: f64, s1: f64, d0: f64, d1: f64, fixed: u32, delta: f64) -> u32 {
    if delta.is_nan() || delta <= 0.0 {
        return fixed + 1;
    }
    let change = (s1 - s0).abs().max(d0.abs()).max(d1.abs());
    let k = (change / delta).ceil();
    if k > (fixed + 1) as f64 {
        k.min(ADAPTIVE_MAX_STEPS as f64) as u32
    } else {
        fixed + 1
    }
}

/// The cubic Hermite interpolant at `f` in [0, 1] of an interval from `s0` to `s1` whose end
/// derivatives, scaled by its length, are `d0` and `d1`. Twin of `cubic_hermite` in
/// raycast.wgsl.
pub fn cubic_hermite(s0: f64, s1: f64, d0: f64, d1: f64, f: f64) -> f64 {
    let f2 = f * f;
    let f3 = f2 * f;
    (2.0 * f3 - 3.0 * f2 + 1.0) * s0
        + (f3 - 2.0 * f2 + f) * d0
        + (3.0 * f2 - 2.0 * f3) * s1
        + (f3 - f2) * d1
}

/// Clipping planes as unit normal and offset, `(n, c)` in `planes[k] = [n.x, n.y, n.z, c]`: a
/// point `x` is kept where `dot(n, x) <= c` for every plane (world coordinates).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clip {
    pub planes: [[f64; 4]; MAX_CLIP_PLANES],
    pub count: u32,
}

impl Clip {
    /// The first [`MAX_CLIP_PLANES`] of `planes` (validated scenes have no more).
    pub fn new(planes: &[crate::scene::ClipPlane]) -> Self {
        let mut clip = Self::default();
        for (dst, p) in clip.planes.iter_mut().zip(planes) {
            let (n, c) = p.unit();
            *dst = [n.x, n.y, n.z, c];
            clip.count += 1;
        }
        clip
    }

    /// The interval `[t0, t1]` of the ray `origin + t dir` that every plane keeps (`t0 > t1`:
    /// none). `t0 = -inf`, `t1 = inf` where nothing clips. Twin of `clip_interval` in
    /// raycast.wgsl.
    pub fn interval(&self, origin: DVec3, dir: DVec3) -> (f64, f64) {
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for p in &self.planes[..self.count as usize] {
            let n = DVec3::new(p[0], p[1], p[2]);
            let den = n.dot(dir);
            let num = p[3] - n.dot(origin);
            if den > 0.0 {
                t1 = t1.min(num / den);
            } else if den < 0.0 {
                t0 = t0.max(num / den);
            } else if num < 0.0 {
                // Parallel and outside.
                t0 = f64::INFINITY;
            }
        }
        (t0, t1)
    }
}

/// Newton iterations for a sample at a cut face (a segment's in point moved onto a clipping
/// plane): from the boundary's parameter, with no frustum stop (as after grid samples, thesis
/// 5.2.1). Keep in sync with `CUT_NEWTON_ITERS` in raycast.wgsl.
pub const CUT_NEWTON_ITERS: u32 = 16;

impl MarchSettings {
    /// Whether intervals are looked up in the pre-integrated table: asked for, with a linear
    /// scalar (the one test the CPU twin and the GPU's pipeline choice share).
    pub fn pre_integrated(&self) -> bool {
        self.pre_integration && self.interpolation == ScalarInterpolation::Linear
    }

    /// The interactive direct method of a scene's settings for a model of `size`.
    pub fn direct(r: &crate::scene::RenderSettings, size: f64) -> Self {
        Self {
            step: r.step,
            supersampling: r.supersampling,
            adaptive_supersampling: r.adaptive_supersampling,
            early_alpha: r.early_termination_alpha,
            standard_length: r.standard_length,
            newton_iters: r.newton_max_iters,
            newton_tol: r.newton_tolerance * size,
            frustum_stop: true,
            max_samples: DEFAULT_MAX_SAMPLES,
            clip: Clip::new(&r.clip_planes),
            shading: r.shading,
            interpolation: r.interpolation,
            empty_space_skipping: r.empty_space_skipping,
            pre_integration: r.pre_integration && r.interpolation == ScalarInterpolation::Linear,
        }
    }

    /// The reference (thesis 5.3): the given step (the sweep passes half its smallest), 40
    /// supersampling steps, a tight tolerance and no frustum stop.
    pub fn reference(r: &crate::scene::RenderSettings, size: f64, step: f64) -> Self {
        Self {
            step,
            supersampling: REFERENCE_SUPERSAMPLING,
            adaptive_supersampling: false,
            early_alpha: r.early_termination_alpha,
            standard_length: r.standard_length,
            newton_iters: 50,
            newton_tol: 1e-9 * size,
            frustum_stop: false,
            max_samples: DEFAULT_MAX_SAMPLES * 8,
            clip: Clip::new(&r.clip_planes),
            shading: r.shading,
            // Converged at the reference's step: the interpolation is the thesis'.
            interpolation: ScalarInterpolation::Linear,
            // The reference takes every sample.
            empty_space_skipping: false,
            // The reference supersamples (40 sub-steps at half the smallest step).
            pre_integration: false,
        }
    }
}

/// Revision of the CPU reference's output: bumped whenever a change alters its images (cached
/// references are keyed by it). 2: camera-inside start hits, tangent touches, residual floor.
/// 3: the sample that ends a ray takes all the transparency left.
pub const REFERENCE_REVISION: u32 = 3;
/// Supersampling steps of the reference (thesis 5.3).
pub const REFERENCE_SUPERSAMPLING: u32 = 40;
/// Default cap on samples per ray.
pub const DEFAULT_MAX_SAMPLES: u32 = 1 << 14;

/// Front-to-back accumulation of one ray (eq. 2.8, non-associated colours).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accum {
    pub rgb: [f64; 3],
    pub alpha: f64,
    /// The opacity at which the ray stops (`early_alpha`; 1: only at an opaque sample).
    pub limit: f64,
}

impl Accum {
    /// An empty ray that stops at opacity `limit`.
    pub fn new(limit: f64) -> Self {
        Self {
            rgb: [0.0; 3],
            alpha: 0.0,
            limit,
        }
    }

    /// Composites a sample of colour `c` over a distance `ds` with standard length `l`, lit by
    /// `light` (see [`light`]; `None`: unlit). A sample that carries the opacity to `limit` or
    /// past it ends the ray: it takes all the transparency left (opacity 1), standing in for
    /// what lies behind it, so no background shows through a stopped ray.
    pub fn add(&mut self, c: [f32; 4], light: Option<[f64; 2]>, ds: f64, l: f64) {
        let a_src = (c[3] as f64).clamp(0.0, 1.0);
        let t = (1.0 - a_src).powf(ds / l);
        let mut w = (1.0 - self.alpha) * (1.0 - t);
        let alpha = if self.alpha + w >= self.limit {
            // The sample where the ray stops takes all the transparency left.
            w = 1.0 - self.alpha;
            1.0
        } else {
            self.alpha + w
        };
        for k in 0..3 {
            let ck = match light {
                None => c[k] as f64,
                Some([f, spec]) => (c[k] as f64 * f + spec).clamp(0.0, 1.0),
            };
            self.rgb[k] += w * ck;
        }
        self.alpha = alpha;
    }

    /// Composites the interval between two scalars (`s0` at the start, `s1` at the end, `ds`
    /// long) as `n + 1` sub-steps, or [`sub_steps`] with the adaptive sub-step `delta` (the
    /// transfer function's [`TransferFunction::feature_size`]; 0: fixed): the scalar linearly
    /// interpolated, or cubic Hermite where
    /// `slopes` gives its derivatives along the ray at the two ends; the lighting linearly
    /// interpolated (`light = [l0, l1]`, [`light`]; `None`: unlit).
    #[allow(clippy::too_many_arguments)]
    pub fn add_interval(
        &mut self,
        tf: &TransferFunction,
        s0: f64,
        s1: f64,
        slopes: Option<[f64; 2]>,
        light: Option<[[f64; 2]; 2]>,
        ds: f64,
        n: u32,
        delta: f64,
        l: f64,
    ) {
        let [d0, d1] = slopes.map_or([0.0; 2], |[m0, m1]| [m0 * ds, m1 * ds]);
        let k = sub_steps(s0, s1, d0, d1, n, delta);
        let sub = ds / k as f64;
        for j in 1..=k {
            let f = j as f64 / k as f64;
            let s = match slopes {
                None => s0 + (s1 - s0) * f,
                Some(_) => cubic_hermite(s0, s1, d0, d1, f),
            };
            let lt = light.map(|[a, b]| [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]);
            self.add(tf.eval(s), lt, sub, l);
        }
    }

    /// The pixel: the accumulation over `background` (linear RGBA).
    pub fn over(&self, background: [f32; 4]) -> [f32; 4] {
        let b = 1.0 - self.alpha;
        [
            (self.rgb[0] + b * background[0] as f64) as f32,
            (self.rgb[1] + b * background[1] as f64) as f32,
            (self.rgb[2] + b * background[2] as f64) as f32,
            (self.alpha + b * background[3] as f64) as f32,
        ]
    }
}

/// Per-ray statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Samples taken (spline evaluations of rho, intersections included).
    pub samples: u32,
    /// Samples taken from the spline model (for the hybrid ratio; all of them for `direct`).
    pub spline_samples: u32,
    /// Samples taken from the voxel grid.
    pub grid_samples: u32,
    /// The ray hit `max_samples`.
    pub capped: bool,
    /// Hits that could not be paired.
    pub unpaired: u32,
}

/// What Newton gives one ray sample: the parameter whose field the sample shows, the sample's
/// point (the ideal point `g` where the parameter was refined onto it, else `phi` of Newton's
/// last iterate, whose distance to `g` Newton verified), and the seed for the next sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSample {
    pub field: [f64; 3],
    pub point: DVec3,
    /// The Jacobian at Newton's last iterate (the sample's world gradient uses it).
    pub jac: glam::DMat3,
    pub next_seed: [f64; 3],
}

/// Newton for one ray sample: from `seed`, towards `g`, with the direct method's three stops
/// (cap, tolerance, and `phi(p)` inside the pixel frustum: within its radius `frustum` of the
/// ideal point; 0 disables it). It is [`crate::inversion::invert`] (damped, clamped, 4 halvings)
/// with the larger of the two distances as its tolerance. Where the frustum stop is on
/// (`frustum > 0`) and Newton converged, one unchecked step more, [`crate::inversion::refine`]:
/// the field is read within O(radius^2) of `g` rather than anywhere in the pixel's cross-section,
/// and the next sample, `ahead` further on, is seeded where the step predicts it (one 3x3 solve
/// each; raycast.wgsl: the same rule). Otherwise both are Newton's parameter.
#[allow(clippy::too_many_arguments)]
pub fn sample_newton(
    model: &Model,
    block: usize,
    g: DVec3,
    seed: [f64; 3],
    iters: u32,
    tol: f64,
    frustum: f64,
    ahead: DVec3,
) -> NewtonSample {
    let vol = &model.blocks[block].geometry;
    let stop = tol.max(frustum);
    let opts = InversionOptions {
        max_iters: iters,
        tol: stop,
        max_halvings: 4,
        stop_at_stationary: true,
    };
    let inv = crate::inversion::invert(vol, g, seed, &opts);
    // Refined, the sample is g's: its field and its interval's end (Newton's point may lag up
    // to the radius behind: a whole step where the seed is a step away and the radius larger).
    let (field, point, next_seed) =
        if frustum > 0.0 && inv.status == crate::inversion::InversionStatus::Inside {
            let (field, next_seed) = crate::inversion::refine(vol, g, ahead, &inv);
            (field, g, next_seed)
        } else {
            (inv.uvw, inv.point, inv.uvw)
        };
    NewtonSample {
        field,
        point,
        jac: inv.jac,
        next_seed,
    }
}

/// Marches one segment of `block` and composites it into `acc`.
pub fn march_segment(
    model: &Model,
    tf: &TransferFunction,
    view: &View,
    dir: DVec3,
    seg: &Segment,
    set: &MarchSettings,
    skip: Option<&EmptyBricks>,
    pre: Option<&PreIntegrated>,
    acc: &mut Accum,
    stats: &mut RayStats,
) {
    let b = seg.block as usize;
    let geo = &model.blocks[b].geometry;
    // The part of the segment the clipping planes keep; a cut face starts (or ends) it with a
    // Newton sample on the plane.
    let (c0, c1) = set.clip.interval(view.eye, dir);
    let (l_in, l_out) = (seg.lambda_in.max(c0), seg.lambda_out.min(c1));
    if l_in > l_out || l_in.is_nan() || l_out.is_nan() {
        return;
    }
    let (cut_in, cut_out) = (l_in > seg.lambda_in, l_out < seg.lambda_out);
    let length = l_out - l_in;
    let g_in = view.eye + l_in * dir;
    // `p`: the in point's parameter (the field there); `seed`: the first Newton run's.
    let (mut p, mut x_prev, seed) = if cut_in {
        // A cut face: Newton from the boundary's parameter onto the plane.
        let ns = sample_newton(
            model,
            b,
            g_in,
            seg.uvw_in,
            CUT_NEWTON_ITERS,
            set.newton_tol,
            0.0,
            DVec3::ZERO,
        );
        (ns.field, ns.point, ns.field)
    } else if set.frustum_stop {
        // The in point: no iteration (its parameter is the boundary's, its point the hit);
        // Newton's step from it seeds the first sample inside (raycast.wgsl: the same run with
        // 0 iterations).
        let ns = sample_newton(
            model,
            b,
            g_in,
            seg.uvw_in,
            0,
            set.newton_tol,
            view.pixel_radius(g_in),
            set.step * dir,
        );
        (seg.uvw_in, g_in, ns.next_seed)
    } else {
        (seg.uvw_in, geo.point(seg.uvw_in), seg.uvw_in)
    };
    let shading = set.shading.is_some();
    let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
    // Adaptive supersampling's sub-step, once per segment (0: the fixed count).
    let delta = if set.adaptive_supersampling {
        tf.feature_size()
    } else {
        0.0
    };
    let mut prev = field_sample(model, b, p, None, dir, set);
    p = seed;
    stats.samples += 1;
    stats.spline_samples += 1;
    // Empty-space skipping: the next lattice index after sample i at g (raycast.wgsl: the same
    // rule, `skip_target`).
    let skip = skip.filter(|_| set.empty_space_skipping && !hermite);
    // Pre-integration: one table lookup per interval (raycast.wgsl: `PRE_INTEGRATED`); the
    // interval where the ray stops is supersampled (adaptive), so that the sub-step that
    // reaches the limit takes the transparency left, as in every row.
    let pre = pre.filter(|_| set.pre_integrated());
    let delta = if pre.is_some() {
        tf.feature_size()
    } else {
        delta
    };
    let radius = |x: DVec3| view.pixel_radius(x);
    let frustum: Option<&dyn Fn(DVec3) -> f64> = if set.frustum_stop {
        Some(&radius)
    } else {
        None
    };
    let next = |i: u32, g: DVec3| match skip {
        Some(eb) => eb
            .skip_target(
                g,
                view.eye,
                dir,
                l_in,
                length,
                set.step,
                i,
                set.newton_tol,
                true,
                frustum,
            )
            .max(i + 1),
        None => i + 1,
    };
    let mut i = next(0, g_in);
    loop {
        if acc.alpha >= set.early_alpha {
            return;
        }
        let along = i as f64 * set.step;
        let last = along >= length;
        let g = g_in + along.min(length) * dir;
        let (x, cur) = if last && !cut_out {
            // The out point: the hit (interactive; raycast.wgsl alike), or phi of its parameter.
            let x = if set.frustum_stop {
                g
            } else {
                geo.point(seg.uvw_out)
            };
            (x, field_sample(model, b, seg.uvw_out, None, dir, set))
        } else {
            let frustum = if set.frustum_stop {
                view.pixel_radius(g)
            } else {
                0.0
            };
            let ns = sample_newton(
                model,
                b,
                g,
                p,
                set.newton_iters,
                set.newton_tol,
                frustum,
                set.step * dir,
            );
            p = ns.next_seed;
            (
                ns.point,
                field_sample(model, b, ns.field, Some(ns.jac), dir, set),
            )
        };
        stats.samples += 1;
        stats.spline_samples += 1;
        let ds = (x - x_prev).length();
        let looked_up = pre.is_some_and(|table| {
            acc.add_segment(
                table.lookup(prev.s, cur.s),
                shading.then(|| {
                    let [a, b] = [prev.light, cur.light];
                    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
                }),
                ds,
                table.length,
            )
        });
        if !looked_up {
            acc.add_interval(
                tf,
                prev.s,
                cur.s,
                hermite.then_some([prev.slope, cur.slope]),
                shading.then_some([prev.light, cur.light]),
                ds,
                set.supersampling,
                delta,
                set.standard_length,
            );
        }
        if last {
            return;
        }
        if stats.samples >= set.max_samples {
            stats.capped = true;
            return;
        }
        x_prev = x;
        prev = cur;
        i = next(i, g);
    }
}

/// Renders one pixel with the direct method (f64): its colour over `background` and statistics.
pub fn render_pixel(
    model: &Model,
    patches: &PatchSet,
    tf: &TransferFunction,
    view: &View,
    px: u32,
    py: u32,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    background: [f32; 4],
    starts: &[StartPoint],
    skip: Option<&EmptyBricks>,
    pre: Option<&PreIntegrated>,
    scratch: &mut (Vec<Hit>, Vec<Segment>),
) -> ([f32; 4], RayStats) {
    let (origin, dir) = view.ray(px, py);
    let (hits, segs) = scratch;
    hits.clear();
    segs.clear();
    intersect_ray(patches, origin, dir, iopts, starts, hits);
    let pair = pair_segments(hits, segs);
    let mut stats = RayStats {
        unpaired: pair.unpaired,
        ..Default::default()
    };
    let mut acc = Accum::new(set.early_alpha);
    for seg in segs.iter() {
        if acc.alpha >= set.early_alpha || stats.capped {
            break;
        }
        march_segment(
            model, tf, view, dir, seg, set, skip, pre, &mut acc, &mut stats,
        );
    }
    (acc.over(background), stats)
}

/// A rendered image with per-pixel statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct CpuImage {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA, row-major, top row first.
    pub rgba: Vec<[f32; 4]>,
    pub stats: Vec<RayStats>,
}

/// Renders the whole image on the CPU over `threads` threads (rows interleaved).
pub fn render_cpu(
    model: &Model,
    tf: &TransferFunction,
    view: &View,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    background: [f32; 4],
    threads: usize,
) -> CpuImage {
    let patches = PatchSet::new(model, &Default::default());
    let starts = start_points(model, view.eye);
    // The bricks to skip where the scene asks and the transfer function has any (CPU: the exact
    // function, and the GPU's table resolution).
    let bricks = if crate::empty_space::skipping_wanted(model, set, tf) {
        crate::empty_space::FieldRanges::build(model)
            .ok()
            .and_then(|r| r.empty_bricks(tf))
    } else {
        None
    };
    let skip = bricks.as_ref();
    let table = set
        .pre_integrated()
        .then(|| PreIntegrated::for_settings(tf, set, threads));
    let pre = table.as_ref();
    let (w, h) = (view.width, view.height);
    let mut rgba = vec![[0.0f32; 4]; (w * h) as usize];
    let mut stats = vec![RayStats::default(); (w * h) as usize];
    let rows = rgba
        .chunks_mut(w as usize)
        .zip(stats.chunks_mut(w as usize))
        .enumerate();
    round_robin(
        rows,
        threads,
        || (Vec::new(), Vec::new()),
        |scratch, (py, (row, st))| {
            for px in 0..w {
                let (c, rs) = render_pixel(
                    model, &patches, tf, view, px, py as u32, set, iopts, background, &starts,
                    skip, pre, scratch,
                );
                row[px as usize] = c;
                st[px as usize] = rs;
            }
        },
    );
    CpuImage {
        width: w,
        height: h,
        rgba,
        stats,
    }
}

/// Deals `items` round-robin to `threads` scoped threads (neighbouring rows of an image or a
/// table cost about the same), each thread with its own `state()` (scratch buffers).
pub fn round_robin<T: Send, S>(
    items: impl IntoIterator<Item = T>,
    threads: usize,
    state: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, T) + Sync,
) {
    let threads = threads.max(1);
    let mut buckets: Vec<Vec<T>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, item) in items.into_iter().enumerate() {
        buckets[i % threads].push(item);
    }
    std::thread::scope(|s| {
        for bucket in buckets {
            let (state, work) = (&state, &work);
            s.spawn(move || {
                let mut st = state();
                for item in bucket {
                    work(&mut st, item);
                }
            });
        }
    });
}

/// Tile size (pixels) of the per-tile patch lists. Keep in sync with `TILE` in raycast.wgsl.
pub const TILE: u32 = 16;

/// Per screen tile, the sub-patches a ray through one of its pixel centres can hit: each patch's
/// bounding box projected to the screen (all tiles if a corner is at or behind the eye plane).
/// Conservative, so it changes which patches a ray tests, never the hits.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TileLists {
    pub tiles_x: u32,
    pub tiles_y: u32,
    /// Per tile: (first index into `patches`, count).
    pub ranges: Vec<[u32; 2]>,
    pub patches: Vec<u32>,
}

impl TileLists {
    /// Lists for `view` over `boxes` (the sub-patch bounds, world coordinates).
    pub fn new(view: &View, boxes: impl Iterator<Item = crate::volume::Aabb>) -> Self {
        let tiles_x = view.width.div_ceil(TILE);
        let tiles_y = view.height.div_ceil(TILE);
        let mut per_tile: Vec<Vec<u32>> = vec![Vec::new(); (tiles_x * tiles_y) as usize];
        for (k, b) in boxes.enumerate() {
            let Some([tx0, tx1, ty0, ty1]) = box_tiles(view, &b) else {
                continue;
            };
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    per_tile[(tx + tiles_x * ty) as usize].push(k as u32);
                }
            }
        }
        let mut ranges = Vec::with_capacity(per_tile.len());
        let mut patches = Vec::new();
        for t in per_tile {
            ranges.push([patches.len() as u32, t.len() as u32]);
            patches.extend(t);
        }
        Self {
            tiles_x,
            tiles_y,
            ranges,
            patches,
        }
    }
}

/// The tiles of `view` a ray through `aabb` (world coordinates) can start in: the inclusive tile
/// rectangle `[tx0, tx1, ty0, ty1]` of its projected corners with one pixel of margin, all tiles
/// where a corner lies at or behind the eye plane, `None` where it projects outside the image.
pub fn box_tiles(view: &View, aabb: &crate::volume::Aabb) -> Option<[u32; 4]> {
    let tiles_x = view.width.div_ceil(TILE);
    let tiles_y = view.height.div_ceil(TILE);
    let (sx, sy) = (view.tan_half_fov_y * view.aspect, view.tan_half_fov_y);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in aabb.corners() {
        let e = view.eye_space(p);
        if e.z >= -1e-12 * (1.0 + e.length()) {
            return Some([0, tiles_x - 1, 0, tiles_y - 1]);
        }
        let (nx, ny) = (e.x / (-e.z * sx), e.y / (-e.z * sy));
        let px = 0.5 * (nx + 1.0) * view.width as f64;
        let py = 0.5 * (1.0 - ny) * view.height as f64;
        x0 = x0.min(px);
        x1 = x1.max(px);
        y0 = y0.min(py);
        y1 = y1.max(py);
    }
    if x1 < -1.0 || y1 < -1.0 || x0 > view.width as f64 + 1.0 || y0 > view.height as f64 + 1.0 {
        return None;
    }
    let clampt = |v: f64, n: u32| (v / TILE as f64).floor().clamp(0.0, (n - 1) as f64) as u32;
    // One pixel of margin: pixel centres on the rectangle's edge stay inside.
    Some([
        clampt(x0 - 1.0, tiles_x),
        clampt(x1 + 1.0, tiles_x),
        clampt(y0 - 1.0, tiles_y),
        clampt(y1 + 1.0, tiles_y),
    ])
}
