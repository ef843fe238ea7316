//! The ray-casting algorithm, in f64: the CPU reference renderer and the definition that the WGSL
//! ray-caster (`shaders/`) mirrors, split by stage with the same names in both languages:
//!
//! | stage | CPU | WGSL |
//! |---|---|---|
//! | view, settings, the image | `raycast/mod.rs` | raycast.wgsl |
//! | ray/face intersections, segments | [`crate::intersect`] | intersect.wgsl |
//! | the march per segment (direct method) | [`march`] | march.wgsl |
//! | the march of the grid methods | [`grid_march`] | march.wgsl |
//! | compositing, sub-steps | [`composite`] | composite.wgsl |
//! | clipping planes | [`clip`] | clip.wgsl |
//! | local illumination | [`shading`] | shading.wgsl |
//! | scalar interpolation | [`interpolation`] | interpolation.wgsl |
//! | voxel-grid sampling, mip level | [`grid_sample`] | grid_sample.wgsl |
//! | pre-integration, empty space | [`crate::preintegration`], [`crate::empty_space`] | preintegration.wgsl, empty_space.wgsl |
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
//!    for what lies behind), so that a stopped ray shows no background and the image does not
//!    depend on how far the last step overshoots `early_alpha`;
//! 5. the background composited under the result.

pub mod clip;
pub mod composite;
pub mod grid_march;
pub mod grid_sample;
pub mod interpolation;
pub mod interval;
pub mod march;
pub mod shading;
pub mod surfaces;

pub use clip::{Clip, clip_span};
pub use composite::{ADAPTIVE_MAX_STEPS, Accum, sub_steps};
pub use grid_march::{GridFrame, render_cpu_grid, render_pixel_grid};
pub use grid_sample::{GRID_VALID, GridLevels};
pub use interpolation::cubic_hermite;
pub use march::{
    CUT_NEWTON_ITERS, NewtonSample, RayStats, first_isosurface, march_segment, render_pixel,
    sample_newton,
};
/// The lighting of a sample, [`light_of`] (its WGSL twin's name).
pub use shading::light_of as light;
pub use shading::{light_of, world_gradient};

use crate::empty_space::EmptyBricks;
use crate::intersect::{IntersectOptions, PatchSet, start_points};
use crate::model::Model;
use crate::preintegration::PreIntegrated;
use crate::scene::{Camera, ScalarInterpolation, TransferFunction};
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
    /// The scene's isosurfaces and slices (the direct method draws them).
    pub surfaces: surfaces::Surfaces,
}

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
            surfaces: surfaces::Surfaces::new(r),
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
            surfaces: surfaces::Surfaces::new(r),
        }
    }
}

/// Revision of the CPU reference's output: bumped whenever a change alters its images (cached
/// references are keyed by it).
pub const REFERENCE_REVISION: u32 = 4;
/// Supersampling steps of the reference (thesis 5.3).
pub const REFERENCE_SUPERSAMPLING: u32 = 40;
/// Default cap on samples per ray.
pub const DEFAULT_MAX_SAMPLES: u32 = 1 << 14;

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
    let patches = if iopts.boundary_only {
        PatchSet::boundary(model, &Default::default())
    } else {
        PatchSet::new(model, &Default::default())
    };
    let starts = start_points(model, view.eye);
    let bricks = frame_bricks(model, set, tf);
    let skip = bricks.as_ref();
    let table = set
        .pre_integrated()
        .then(|| PreIntegrated::for_settings(tf, set, threads));
    let pre = table.as_ref();
    render_rows(view, threads, |px, py, scratch| {
        render_pixel(
            model, &patches, tf, view, px, py, set, iopts, background, &starts, skip, pre, scratch,
        )
    })
}

/// The pixels `pixels` (indices `px + width * py` into `view`'s image) rendered on the CPU with
/// the direct method (f64), over the sub-patches `patches` of `model`: what [`render_cpu`] gives
/// those pixels when `patches` is the set it builds. The GPU frame's fallback for the pixels
/// whose f32 pass 1 left a hit unpaired.
#[allow(clippy::too_many_arguments)]
pub fn render_cpu_pixels(
    model: &Model,
    patches: &PatchSet,
    tf: &TransferFunction,
    view: &View,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    background: [f32; 4],
    pixels: &[u32],
) -> Vec<([f32; 4], RayStats)> {
    if pixels.is_empty() {
        return Vec::new();
    }
    let starts = start_points(model, view.eye);
    let bricks = frame_bricks(model, set, tf);
    let table = set
        .pre_integrated()
        .then(|| PreIntegrated::for_settings(tf, set, 1));
    let mut scratch = (Vec::new(), Vec::new());
    pixels
        .iter()
        .map(|&p| {
            let (px, py) = (p % view.width, p / view.width);
            render_pixel(
                model,
                patches,
                tf,
                view,
                px,
                py,
                set,
                iopts,
                background,
                &starts,
                bricks.as_ref(),
                table.as_ref(),
                &mut scratch,
            )
        })
        .collect()
}

/// The image of `view` with each pixel from `pixel(px, py, scratch)`, its rows dealt round-robin
/// over `threads` threads, each with its own hit and segment lists.
pub(crate) fn render_rows(
    view: &View,
    threads: usize,
    pixel: impl Fn(
        u32,
        u32,
        &mut (Vec<crate::intersect::Hit>, Vec<crate::intersect::Segment>),
    ) -> ([f32; 4], RayStats)
    + Sync,
) -> CpuImage {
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
                let (c, rs) = pixel(px, py as u32, scratch);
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

/// The bricks a frame skips where the scene asks and the transfer function has any (CPU: the
/// exact function, and the GPU's table resolution).
fn frame_bricks(model: &Model, set: &MarchSettings, tf: &TransferFunction) -> Option<EmptyBricks> {
    if crate::empty_space::skipping_wanted(model, set, tf) {
        crate::empty_space::FieldRanges::build(model)
            .ok()
            .and_then(|r| r.empty_bricks(tf))
    } else {
        None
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

/// Tile size (pixels) of the per-tile patch lists (`TILE` in raycast.wgsl).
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
        Self::of_patches(view, boxes.map(Some))
    }

    /// Lists for `view` over the patches with a box (`None`: a patch pass 1 skips, such as an
    /// interface face's where it intersects the boundary alone), indexed in iteration order.
    pub fn of_patches(
        view: &View,
        boxes: impl Iterator<Item = Option<crate::volume::Aabb>>,
    ) -> Self {
        let tiles_x = view.width.div_ceil(TILE);
        let tiles_y = view.height.div_ceil(TILE);
        let mut per_tile: Vec<Vec<u32>> = vec![Vec::new(); (tiles_x * tiles_y) as usize];
        for (k, b) in boxes.enumerate() {
            let Some(b) = b else {
                continue;
            };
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
