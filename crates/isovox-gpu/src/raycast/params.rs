//! The GPU data of the ray-caster: the uniforms and storage records `shaders/raycast.wgsl`,
//! `march.wgsl` and `grid_sample.wgsl` declare under the same names, field by field
//! (`crates/isovox-gpu/tests/layouts.rs` compares their layouts with naga's).

use glam::DVec3;
use isovox_core::gpu_struct;
use isovox_core::intersect::IntersectOptions;
use isovox_core::preintegration::PreIntegrated;
use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::{MAX_CLIP_PLANES, MAX_ISOSURFACES, MAX_SLICES, TransferFunction};

use super::MAX_STARTS;

gpu_struct! {
    /// intersect.rs `StartPoint`: the eye inside a block.
    pub struct StartPoint as "StartPoint" {
        pub uvw: [f32; 3],
        /// The block (f32).
        pub block: f32,
    }
}

gpu_struct! {
    /// A clipping plane (model-local): kept where `dot(normal, x) <= offset`.
    pub struct ClipPlane as "ClipPlane" {
        pub normal: [f32; 3],
        pub offset: f32,
    }
}

gpu_struct! {
    /// An isosurface (surfaces.rs `IsoSurface`): its colour and opacity, its value, and 1 in
    /// `from_tf` where the colour is the transfer function's at the value.
    pub struct IsoSurfaceParams as "IsoSurface" {
        pub color: [f32; 4],
        pub value: f32,
        pub from_tf: f32,
        pub _pad: [f32; 2],
    }
}

gpu_struct! {
    /// The view of a frame (model-local).
    pub struct ViewParams as "ViewParams" {
        pub eye: [f32; 3],
        /// Entries of `starts` (the blocks containing the eye).
        pub start_count: f32,
        pub forward: [f32; 3],
        pub _pad0: f32,
        pub right: [f32; 3],
        pub _pad1: f32,
        pub up: [f32; 3],
        pub tan_half_fov_y: f32,
        pub aspect: f32,
        pub width: f32,
        pub height: f32,
        /// A and C of eq. 5.1.
        pub projection_a: f32,
        pub projection_c: f32,
        /// 2 / width and 2 / height: the pixel's size in clip space.
        pub pixel_clip_width: f32,
        pub pixel_clip_height: f32,
        pub _pad2: f32,
        pub background: [f32; 4],
        pub starts: [StartPoint; MAX_STARTS],
        /// The view axis' point nearest the model-local origin (f64 to f32), and its distance
        /// from the eye.
        pub anchor: [f32; 3],
        pub anchor_distance: f32,
        /// The first `CLIP_PLANES` are used.
        pub clip: [ClipPlane; MAX_CLIP_PLANES],
        /// The first `ISOSURFACES` are used.
        pub isosurfaces: [IsoSurfaceParams; MAX_ISOSURFACES],
        /// The first `SLICES` are used: the planes `dot(normal, x) = offset`.
        pub slices: [ClipPlane; MAX_SLICES],
    }
}

gpu_struct! {
    /// The march and intersection settings of a frame, and where its band starts.
    pub struct MarchParams as "MarchParams" {
        pub step: f32,
        pub early_alpha: f32,
        pub standard_length: f32,
        pub newton_tol: f32,
        pub supersampling: u32,
        pub newton_iters: u32,
        /// 0/1: Newton stops at the pixel frustum.
        pub frustum_stop: u32,
        pub max_samples: u32,
        pub isect_tol: f32,
        pub merge_tol: f32,
        pub near: f32,
        /// 1 = pass 1's Newton stops at stationary points.
        pub stop_at_stationary: f32,
        pub isect_iters: u32,
        pub tiles_x: u32,
        /// Where the blocks' criteria start in `tile_patches` ([`super::BlockCriterion`]).
        pub criteria_at: u32,
        /// 1 = tangent seeds.
        pub tangent_seeds: u32,
        pub tf_lo: f32,
        pub tf_hi: f32,
        pub tf_entries: f32,
        /// Adaptive supersampling's scalar change per sub-step (adaptive or pre-integrated
        /// frames, else 0).
        pub feature_size: f32,
        /// Empty-space bricks: the model-local min corner, the brick size, bricks per axis, the
        /// first brick flag in `tile_patches`.
        pub bricks_lo: [f32; 3],
        pub brick_size: f32,
        pub brick_counts: [u32; 3],
        pub bricks_at: u32,
        /// Samples per ray in one march chunk ([`super::chunk_samples`]).
        pub chunk_samples: u32,
        /// The band's first active tile in `tile_patches`, and its first pixel.
        pub band_first_tile: u32,
        pub band_first_pixel: u32,
        pub ambient: f32,
        pub diffuse: f32,
        pub specular: f32,
        pub shininess: f32,
        /// The pre-integrated table: entries per axis, the interval length it integrates, its
        /// axis pieces.
        pub pre_entries: f32,
        pub pre_length: f32,
        pub pre_pieces: f32,
        /// 1: pass 1 intersects the boundary alone and pairs hits per component
        /// (`IntersectOptions::boundary_only`).
        pub boundary_only: u32,
        pub _pad: f32,
    }
}

gpu_struct! {
    /// A segment of a ray in a block (pass 1's output): lambda in and out, the block (f32), the
    /// parameters of its in and out points and the shown field there (`segment_fields`).
    pub struct GpuSegment as "GpuSegment" {
        pub lambda_in: f32,
        pub lambda_out: f32,
        pub block: f32,
        pub block_out: f32,
        pub uvw_in: [f32; 3],
        pub field_in: f32,
        pub uvw_out: [f32; 3],
        pub field_out: f32,
    }
}

gpu_struct! {
    /// Per pixel after pass 1: segments, hits beyond the hit list, unpaired hits, segments beyond
    /// [`super::MAX_SEGMENTS`] (bit 31: [`TRUNCATED`]).
    pub struct SegmentInfo as "SegmentInfo" {
        pub segments: u32,
        pub overflow: u32,
        pub unpaired: u32,
        pub lost: u32,
    }
}

/// Bit 31 of `SegmentInfo::lost` and of a ray's statistics' flags: a kernel's loop ended for none
/// of its own reasons (the driver's loop limit). WGSL `STATS_TRUNCATED`.
pub const TRUNCATED: u32 = 1 << 31;

gpu_struct! {
    /// A ray's march state between chunks (`march_state`): written and read by the device only;
    /// the host clears it (a zero state is a ray before its first sample) and sizes it.
    pub struct MarchState as "MarchState" {
        pub rgb: [f32; 3],
        pub alpha: f32,
        pub param: [f32; 3],
        pub s_prev: f32,
        pub x_prev: [f32; 3],
        pub have_prev: f32,
        pub seg: u32,
        pub sample_index: u32,
        pub samples: u32,
        pub flags: u32,
        pub spline_samples: u32,
        pub grid_samples: u32,
        pub level: u32,
        pub max_level: u32,
        pub light_prev: [f32; 2],
        pub slope_prev: f32,
        pub block: u32,
        pub grad_prev: [f32; 3],
        pub t_prev: f32,
        pub param_prev: [f32; 3],
        pub block_prev: u32,
    }
}

/// Bytes of one ray's [`MarchState`].
pub const MARCH_STATE_BYTES: u64 = size_of::<MarchState>() as u64;

gpu_struct! {
    /// The voxel grid of a grid method (group 3), model-local.
    pub struct GridParams as "GridParams" {
        pub grid_min: [f32; 3],
        pub _pad: f32,
        pub grid_size: [f32; 3],
        /// Mip levels (f32).
        pub levels: f32,
        /// The voxel diagonal V_d of level l in `voxel_diagonals[l / 4][l % 4]`.
        pub voxel_diagonals: [[f32; 4]; 4],
        /// Level 0's voxels per axis (f32).
        pub dims: [f32; 3],
        /// The validity a sample needs ([`super::GRID_VALID`]).
        pub valid_min: f32,
    }
}

/// The layouts of the ray-caster's structs shared with WGSL.
pub fn shared_layouts() -> Vec<isovox_core::gpu_types::GpuLayout> {
    vec![
        StartPoint::layout(),
        ClipPlane::layout(),
        IsoSurfaceParams::layout(),
        ViewParams::layout(),
        MarchParams::layout(),
        GpuSegment::layout(),
        SegmentInfo::layout(),
        MarchState::layout(),
        GridParams::layout(),
    ]
}

impl ViewParams {
    /// The view of a frame in `model`'s coordinates (rebased by `origin`), with the blocks the
    /// eye lies in (`starts`, sorted by block) and the settings' clipping planes.
    pub fn new(
        view: &View,
        origin: DVec3,
        set: &MarchSettings,
        background: [f32; 4],
        starts: &[isovox_core::intersect::StartPoint],
    ) -> Self {
        let o = origin;
        let v3 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
        let (a, c) = view.projection_ac();
        let (w, h) = (view.width, view.height);
        let mut start_points = [StartPoint::default(); MAX_STARTS];
        for (dst, s) in start_points.iter_mut().zip(starts) {
            *dst = StartPoint {
                uvw: s.uvw.map(|u| u as f32),
                block: s.block as f32,
            };
        }
        let l = (o - view.eye).dot(view.forward);
        ViewParams {
            eye: v3(view.eye - o),
            start_count: starts.len() as f32,
            forward: v3(view.forward),
            right: v3(view.right),
            up: v3(view.up),
            tan_half_fov_y: view.tan_half_fov_y as f32,
            aspect: view.aspect as f32,
            width: w as f32,
            height: h as f32,
            projection_a: a as f32,
            projection_c: c as f32,
            pixel_clip_width: 2.0 / w as f32,
            pixel_clip_height: 2.0 / h as f32,
            background,
            starts: start_points,
            anchor: v3(view.eye - o + l * view.forward),
            anchor_distance: l as f32,
            clip: std::array::from_fn(|k| local_plane(set.clip.planes[k], o)),
            isosurfaces: std::array::from_fn(|k| {
                let iso = &set.surfaces.iso[k];
                let rgb = iso.color.unwrap_or([0.0; 3]);
                IsoSurfaceParams {
                    color: [rgb[0], rgb[1], rgb[2], iso.opacity as f32],
                    value: iso.value as f32,
                    from_tf: if iso.color.is_none() { 1.0 } else { 0.0 },
                    _pad: [0.0; 2],
                }
            }),
            slices: std::array::from_fn(|k| local_plane(set.surfaces.slices[k], o)),
            ..Default::default()
        }
    }
}

/// The plane `[n.x, n.y, n.z, c]` (`dot(n, x) = c`, world coordinates) in the coordinates
/// rebased by `origin`.
fn local_plane(plane: [f64; 4], origin: DVec3) -> ClipPlane {
    let [x, y, z, c] = plane;
    let n = DVec3::new(x, y, z);
    ClipPlane {
        normal: [n.x as f32, n.y as f32, n.z as f32],
        offset: (c - n.dot(origin)) as f32,
    }
}

/// Where the frame's lists start in `tile_patches`: the patch lists, then the active tiles, the
/// blocks' criteria and the empty bricks' flags.
pub struct ListOffsets {
    pub active_tiles: u32,
    pub criteria: u32,
    pub bricks: u32,
}

impl MarchParams {
    /// The settings of a frame (its bands' first tile and pixel 0): the march and intersection
    /// settings, the transfer function's table over `tf`'s domain, the list offsets, the chunk
    /// size, and where the frame skips or pre-integrates, the bricks and the table.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        tiles_x: u32,
        lists: &ListOffsets,
        chunk_samples: u32,
        bricks: Option<&isovox_core::empty_space::EmptyBricks>,
        origin: DVec3,
        pre: Option<&PreIntegrated>,
    ) -> Self {
        let (lo, hi) = tf.domain();
        // Isosurfaces and slices are lit with the scene's shading or the default.
        let shade = set
            .shading
            .or((!set.surfaces.is_empty()).then_some(set.surfaces.shading));
        let bricks_lo = bricks.map_or([0.0; 3], |b| {
            let lo = b.lo - origin;
            [lo.x as f32, lo.y as f32, lo.z as f32]
        });
        MarchParams {
            step: set.step as f32,
            early_alpha: set.early_alpha as f32,
            standard_length: set.standard_length as f32,
            newton_tol: set.newton_tol as f32,
            supersampling: set.supersampling,
            newton_iters: set.newton_iters,
            frustum_stop: set.frustum_stop as u32,
            max_samples: set.max_samples,
            isect_tol: iopts.tol as f32,
            merge_tol: iopts.merge_tol as f32,
            near: iopts.near as f32,
            stop_at_stationary: f32::from(u8::from(iopts.stop_at_stationary)),
            isect_iters: iopts.max_iters,
            tiles_x,
            criteria_at: lists.criteria,
            boundary_only: iopts.boundary_only as u32,
            tangent_seeds: iopts.tangent_seeds as u32,
            tf_lo: lo as f32,
            tf_hi: hi as f32,
            tf_entries: super::TF_ENTRIES as f32,
            // Pre-integrated frames supersample the interval where a ray stops.
            feature_size: if set.adaptive_supersampling || pre.is_some() {
                tf.feature_size() as f32
            } else {
                0.0
            },
            bricks_lo,
            brick_size: bricks.map_or(0.0, |b| b.cell as f32),
            brick_counts: bricks.map_or([0; 3], |b| b.dims),
            bricks_at: bricks.map_or(0, |_| lists.bricks),
            chunk_samples,
            band_first_tile: 0,
            band_first_pixel: 0,
            ambient: shade.map_or(0.0, |sh| sh.ambient as f32),
            diffuse: shade.map_or(0.0, |sh| sh.diffuse as f32),
            specular: shade.map_or(0.0, |sh| sh.specular as f32),
            shininess: shade.map_or(0.0, |sh| sh.shininess as f32),
            pre_entries: pre.map_or(0.0, |p| p.n as f32),
            pre_length: pre.map_or(0.0, |p| p.length as f32),
            pre_pieces: pre.map_or(0.0, |p| p.axis.len() as f32),
            ..Default::default()
        }
    }
}
