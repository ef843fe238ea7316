//! The GPU ray-caster (`shaders/raycast.wgsl`): pass 1 intersects every pixel's ray with the
//! boundary faces and pairs the hits into segments, pass 2 marches the segments with the direct
//! method. The twin of `isovox_core::raycast` + `isovox_core::intersect`.
//!
//! One long-lived [`Raycaster`] per device and model (pipelines, face buffers); per-frame data
//! (view, settings, transfer function, outputs) is created per [`Raycaster::render`] call.

use crate::device::{GpuContext, GpuError};
use crate::model::{GpuModel, storage_entry, uniform_entry};
use bytemuck::{Pod, Zeroable};
use isovox_core::intersect::IntersectOptions;
use isovox_core::preintegration::PreIntegrated;
use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::{ScalarInterpolation, TransferFunction};
use wgpu::util::DeviceExt;

/// Entries of the baked transfer-function table.
pub const TF_ENTRIES: usize = isovox_core::scene::TF_TABLE_ENTRIES;
/// Rows per dispatch band (whole tile rows).
pub const BAND_ROWS: u32 = 32;
const _: () = assert!(BAND_ROWS.is_multiple_of(isovox_core::raycast::TILE));
/// Segments per pixel kept (`MAX_SEGMENTS` in raycast.wgsl); keep in sync.
pub const MAX_SEGMENTS: usize = 16;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct ViewParams {
    eye: [f32; 4],
    forward: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    lens: [f32; 4],
    pixel: [f32; 4],
    background: [f32; 4],
    /// The blocks containing the eye (count in `eye.w`): xyz = parameter, w = block.
    starts: [[f32; 4]; MAX_STARTS],
    /// The view axis' point nearest the model-local origin (f64 to f32), w = its distance.
    anchor: [f32; 4],
    /// Clipping planes, model-local: unit normal, offset (the first `CLIP_PLANES`).
    clip: [[f32; 4]; MAX_CLIP_PLANES],
}
const _: () = assert!(size_of::<ViewParams>() == 128 + 16 * MAX_STARTS + 16 * MAX_CLIP_PLANES);
use isovox_core::scene::MAX_CLIP_PLANES;

/// Blocks the eye can lie in at once (a corner shared by 8 blocks). Keep in sync with
/// `MAX_STARTS` in raycast.wgsl.
pub const MAX_STARTS: usize = 8;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct MarchParams {
    f: [f32; 4],
    u: [u32; 4],
    isect: [f32; 4],
    isect_u: [u32; 4],
    tf: [f32; 4],
    chunk: [u32; 4],
    shade: [f32; 4],
    skip: [f32; 4],
    skip_n: [u32; 4],
    pre: [f32; 4],
}
// Keep in sync with `MarchParams` in raycast.wgsl.
const _: () = assert!(size_of::<MarchParams>() == 160);

/// March dispatches per submission after a band's first (which marches one chunk), while rays
/// remain; each submission then reads back the paused count. One chunk first: an empty dispatch
/// costs about 3 ms per band on lavapipe (case B at step 0.128: 461 ms with 8, 317 ms with 1).
const CHUNKS_PER_SUBMIT: u32 = 8;
/// Timestamps a frame may write (a query set holds at most 4096): one at the start of each
/// submission and one at the end of each of its phases ([`PassSeconds`]), so 2 to 4 a submission.
const MAX_FRAME_TIMESTAMPS: u32 = 4096;
/// Bytes of one ray's `MarchState` in raycast.wgsl; keep in sync.
const MARCH_STATE_BYTES: u64 = 96;

/// Loop iterations one march chunk may spend per ray where the driver limits them (half of
/// lavapipe's 65535, for the estimate's error and the kernel's own loops).
const CHUNK_LOOP_BUDGET: u32 = 32768;

/// Loop iterations of one march sample besides its sub-steps and spline evaluations (the loop's
/// own iteration, the hierarchy's level search and fallback, the grid gradient's axes).
const SAMPLE_FIXED_LOOPS: u32 = 40;

/// Samples per ray in one march chunk. Where the adapter ends an invocation's loops after a
/// fixed number of iterations ([`GpuContext::loop_iteration_limit`]: lavapipe counts them per
/// SIMD group, over all loops), the budget over a conservative count of loop iterations per
/// sample of `method` (`None`: the direct method): the supersampling sub-steps, and per Newton
/// iteration of the scene's cap (plus the initial evaluation, up to 4 halvings, the field,
/// shading's gradient) a tensor-product evaluation of `order^3` terms with its `3 order^2` basis
/// steps and span searches. A method whose samples cannot run Newton counts none: the voxelized
/// method's samples are grid samples only, the thin method's spline samples are its in and out
/// points (no iteration; Newton only onto a cut face), and where its kernel takes only those
/// (`boundary_points_only`, [`MarchVariant::boundary_points_only`]) it evaluates no spline at all,
/// so at the cases' settings the voxelized and thin chunks hold 537 samples (thin with a cut
/// face 39) where the other methods' hold 17. Case B at 0.001, 276 samples a ray: thin in one
/// chunk, not eight. The count is an
/// estimate, not a proof (it exceeds what lavapipe counted for case A at step 0.0004 about 10
/// times, where one unchunked ray ended after 404 samples); a ray it gets wrong is reported,
/// never drawn wrong silently ([`Frame::truncated_pixels`]). A frame that skips empty space
/// (`skipping`) adds the walk over a run of bricks per sample. Elsewhere one chunk holds the
/// whole ray.
pub fn chunk_samples(
    ctx: &GpuContext,
    set: &MarchSettings,
    spline_order: u32,
    method: Option<GridMethod>,
    clip_planes: u32,
    skipping: bool,
    boundary_points_only: bool,
) -> u32 {
    if ctx.loop_iteration_limit().is_none() {
        return set.max_samples.max(1);
    }
    let o = spline_order.max(1);
    let eval = o * o * o + 3 * o * o + 16;
    // Shading evaluates the field with its derivatives once more (or six grid samples).
    let shading = set.shading.is_some() as u32;
    let sub_steps = if set.pre_integrated() {
        // One table lookup per interval: two binary searches over the axis pieces (a transfer
        // function of up to 2^16 points).
        1 + 2 * 16
    } else if set.adaptive_supersampling {
        isovox_core::raycast::ADAPTIVE_MAX_STEPS
    } else {
        set.supersampling + 1
    };
    let cut = if clip_planes > 0 {
        isovox_core::raycast::CUT_NEWTON_ITERS
    } else {
        0
    };
    let newton = match method {
        Some(GridMethod::Voxelized) => None,
        _ if boundary_points_only => None,
        Some(GridMethod::ThinBoundaryAccurate) => Some(cut),
        _ => Some(set.newton_iters),
    };
    let evals = newton.map_or(0, |iters| iters + 6 + shading);
    // Empty-space skipping's walk over a run of bricks (where the frame skips).
    let skipping = if skipping {
        isovox_core::empty_space::MAX_RUN_BRICKS
    } else {
        0
    };
    let per_sample = SAMPLE_FIXED_LOOPS + sub_steps + skipping + evals * eval;
    // Pre-integrated: the interval where the ray stops is supersampled, once per ray.
    let once = if set.pre_integrated() {
        isovox_core::raycast::ADAPTIVE_MAX_STEPS
    } else {
        0
    };
    ((CHUNK_LOOP_BUDGET - once) / per_sample.max(1)).clamp(1, set.max_samples.max(1))
}

impl Raycaster {
    fn grid_bind_group(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: &crate::voxelize::VoxelGrid,
    ) -> Result<wgpu::BindGroup, GpuError> {
        let o = model.packed.origin;
        let lo = grid.spec.bbox.min - o;
        let size = grid.spec.bbox.size();
        let mut diag = [[0.0f32; 4]; 4];
        for l in 0..grid.levels.min(16) {
            diag[(l / 4) as usize][(l % 4) as usize] = grid.spec.voxel_diagonal(l) as f32;
        }
        let params = GridParams {
            grid_min: [lo.x as f32, lo.y as f32, lo.z as f32, 0.0],
            grid_size: [
                size.x as f32,
                size.y as f32,
                size.z as f32,
                grid.levels.min(16) as f32,
            ],
            diag,
            misc: [
                GRID_VALID,
                grid.spec.res[0] as f32,
                grid.spec.res[1] as f32,
                grid.spec.res[2] as f32,
            ],
        };
        ctx.scoped("binding the voxel grid", || {
            grid_group(ctx, &self.grid_layout, &grid.view, &params, "grid")
        })
    }
}

/// The f32 counterparts of CPU settings for a model of `size`: Newton tolerances no tighter than
/// f32 can reach (2e-6 of the size for samples, 1e-6 for intersections, merged within 1e-5),
/// and the tangent seeds only as a second pass for pixels where a block's hit count came out odd
/// (see `shaders/raycast.wgsl`).
pub fn f32_settings(
    set: &MarchSettings,
    iopts: &IntersectOptions,
    size: f64,
) -> (MarchSettings, IntersectOptions) {
    (
        MarchSettings {
            newton_tol: set.newton_tol.max(2e-6 * size),
            ..*set
        },
        IntersectOptions {
            tol: 1e-6 * size,
            merge_tol: 1e-5 * size,
            ..*iopts
        },
    )
}

/// A rendered frame, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA over the background, row-major, top row first.
    pub rgba: Vec<[f32; 4]>,
    /// Per pixel: samples, spline samples, grid samples, and bit 0 capped, bits 1.. the coarsest
    /// level a grid sample came from (0 none, l >= 1 grid mip l - 1).
    pub stats: Vec<[u32; 4]>,
    /// Pixels whose hits overflowed the per-pixel list, and the hits lost.
    pub overflow_pixels: u32,
    /// Hits that could not be paired (grazing rays), summed over the image.
    pub unpaired: u32,
    /// Pixels where a kernel's loop ended for none of its own reasons: the driver's loop limit
    /// cut it (lavapipe, [`GpuContext::loop_iteration_limit`]). 0 unless a chunk estimate is
    /// wrong; never a silent wrong image.
    pub truncated_pixels: u32,
    /// Seconds for both passes (wall clock, per-frame set-up and readback included).
    pub seconds: f64,
    /// Seconds the passes took on the device, summed over the bands (GPU timestamps), where the
    /// adapter has `TIMESTAMP_QUERY`.
    pub gpu_seconds: Option<f64>,
    /// The same seconds by phase (they sum to `gpu_seconds`).
    pub gpu_passes: Option<PassSeconds>,
    /// Blocks whose criterion the frame decided per sample, for the grid, for the spline
    /// ([`BlockCriterion`]; all per sample unless the method is a hybrid in a mixed frame).
    pub block_criteria: [u32; 3],
    /// Empty-space skipping: the transparent bricks and the bricks with material, where the
    /// frame skipped (`None`: it did not, [`isovox_core::empty_space`]).
    pub empty_bricks: Option<[u32; 2]>,
    /// Pre-integration: the table's entries per axis and the seconds this frame spent building
    /// it (0 where the last frame's was reused; `None`: the frame supersampled).
    pub pre_integrated: Option<(u32, f64)>,
}

/// Where a frame's device time went, summed over the bands (GPU timestamps at the ends of the
/// phases of each submission): what a method pays for its boundary and what for its samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassSeconds {
    /// Pass 1, `intersect_pixels`: the rays' intersections with the blocks' boundary faces
    /// (0 for the voxelized method, which has no pass 1).
    pub intersections: f64,
    /// `segment_fields`: the shown field at the segments' in and out points (0 unless the march
    /// variant takes only those from the spline, [`MarchVariant::boundary_points_only`]).
    pub boundary_fields: f64,
    /// `march_pixels`, every chunk, with the buffer clears between chunks.
    pub march: f64,
}

impl PassSeconds {
    pub fn total(&self) -> f64 {
        self.boundary() + self.march
    }

    /// What the boundary costs: pass 1 and the field at its points.
    pub fn boundary(&self) -> f64 {
        self.intersections + self.boundary_fields
    }

    fn add(&mut self, phase: Phase, seconds: f64) {
        match phase {
            Phase::Intersections => self.intersections += seconds,
            Phase::BoundaryFields => self.boundary_fields += seconds,
            Phase::March => self.march += seconds,
        }
    }
}

/// "intersections 3.91 ms, boundary fields 1.68 ms, march 4.87 ms" (the CLI's and the app's).
impl std::fmt::Display for PassSeconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "intersections {:.2} ms, boundary fields {:.2} ms, march {:.2} ms",
            self.intersections * 1e3,
            self.boundary_fields * 1e3,
            self.march * 1e3
        )
    }
}

/// A phase of a submission, timed from the end of the one before (or the submission's start).
#[derive(Clone, Copy, Debug)]
enum Phase {
    Intersections,
    BoundaryFields,
    March,
}

impl Frame {
    pub fn non_finite(&self) -> usize {
        self.rgba
            .iter()
            .filter(|p| p.iter().any(|c| !c.is_finite()))
            .count()
    }
    pub fn max_samples(&self) -> u32 {
        self.stats.iter().map(|s| s[0]).max().unwrap_or(0)
    }
    pub fn mean_samples(&self) -> f64 {
        self.stats.iter().map(|s| s[0] as f64).sum::<f64>() / self.stats.len().max(1) as f64
    }
    pub fn capped(&self) -> usize {
        self.stats.iter().filter(|s| s[3] & 1 != 0).count()
    }
    /// The coarsest level any grid sample came from (0: none; l >= 1: grid mip l - 1).
    pub fn max_level(&self) -> u32 {
        self.stats.iter().map(|s| s[3] >> 1).max().unwrap_or(0)
    }
}

/// The grid methods of `march_pixels`: the kernel's discriminant (its `METHOD` override; 0 is
/// the direct method, the values of the `M_*` constants in the shader). The policy is
/// [`Method`]'s ([`isovox_core::lod`]); these delegate to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GridMethod {
    Voxelized = 1,
    ThinBoundaryAccurate = 2,
    ThickBoundaryAccurate = 3,
    HybridDirectThin = 4,
    HybridDirectThick = 5,
    HybridDirectVoxelized = 6,
    LodHierarchy = 7,
}

impl GridMethod {
    /// The grid method of a scene method, or `None` for the spline-only ones (direct, reference:
    /// [`Method::samples_grid`]).
    pub fn of(m: Method) -> Option<Self> {
        Some(match m {
            Method::Direct | Method::Reference => return None,
            Method::Voxelized => Self::Voxelized,
            Method::ThinBoundaryAccurate => Self::ThinBoundaryAccurate,
            Method::ThickBoundaryAccurate => Self::ThickBoundaryAccurate,
            Method::HybridDirectThin => Self::HybridDirectThin,
            Method::HybridDirectThick => Self::HybridDirectThick,
            Method::HybridDirectVoxelized => Self::HybridDirectVoxelized,
            Method::LodHierarchy => Self::LodHierarchy,
        })
    }
    /// The scene method this kernel runs.
    pub fn method(self) -> Method {
        match self {
            Self::Voxelized => Method::Voxelized,
            Self::ThinBoundaryAccurate => Method::ThinBoundaryAccurate,
            Self::ThickBoundaryAccurate => Method::ThickBoundaryAccurate,
            Self::HybridDirectThin => Method::HybridDirectThin,
            Self::HybridDirectThick => Method::HybridDirectThick,
            Self::HybridDirectVoxelized => Method::HybridDirectVoxelized,
            Self::LodHierarchy => Method::LodHierarchy,
        }
    }
    /// [`Method::needs_intersections`].
    pub fn needs_intersections(self) -> bool {
        self.method().needs_intersections()
    }
    /// [`Method::takes_boundary_layer`].
    pub fn takes_boundary_layer(self) -> bool {
        self.method().takes_boundary_layer()
    }
    /// [`Method::grid_spec`].
    pub fn grid_spec(
        self,
        spec: &isovox_core::voxel::GridSpec,
        wanted: bool,
    ) -> isovox_core::voxel::GridSpec {
        self.method().grid_spec(spec, wanted)
    }
    /// [`Method::specialised`] with `radius` from [`crate::model::GpuFaces::radius_bounds`];
    /// `None`: the direct method.
    pub fn specialised(self, radius: (f64, f64), vd0: f64) -> Option<Self> {
        Self::of(self.method().specialised(radius, vd0))
    }
    /// [`Method::block_criteria`] with `bounds` from
    /// [`crate::model::GpuFaces::block_radius_bounds`].
    pub fn block_criteria(self, bounds: &[(f64, f64)], vd0: f64) -> Vec<BlockCriterion> {
        self.method().block_criteria(bounds, vd0)
    }
    /// [`Method::plan`] with `radius` from [`crate::model::GpuFaces::radius_bounds`]; `None`:
    /// the direct method (0 levels).
    pub fn plan(
        self,
        radius: (f64, f64),
        spec: &isovox_core::voxel::GridSpec,
    ) -> (Option<Self>, u32) {
        let (method, levels) = self.method().plan(radius, spec);
        (Self::of(method), levels)
    }
    /// [`Method::levels_needed`].
    pub fn levels_needed(self, full: u32) -> u32 {
        self.method().levels_needed(full)
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct GridParams {
    grid_min: [f32; 4],
    grid_size: [f32; 4],
    diag: [[f32; 4]; 4],
    misc: [f32; 4],
}
const _: () = assert!(size_of::<GridParams>() == 112);

pub use isovox_core::lod::BlockCriterion;
use isovox_core::scene::Method;

/// Validity a grid sample needs: all eight voxels valid (trilinear weights sum to 1).
pub const GRID_VALID: f32 = 1.0 - 1e-4;

/// What a `march_pixels` pipeline is specialised for (its override constants): only the
/// scene's method and effects are compiled in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct MarchVariant {
    /// `METHOD`: 0 the direct method, else a [`GridMethod`].
    method: u32,
    /// `GRID_FILTERABLE` off even where the sampler filters.
    manual_filtering: bool,
    /// `CLIP_PLANES`.
    clip_planes: u32,
    /// `SHADING`.
    shading: bool,
    /// `HERMITE`.
    hermite: bool,
    /// `SKIP_EMPTY`.
    skip_empty: bool,
    /// `PRE_INTEGRATED`.
    pre_integrated: bool,
    /// `ADAPTIVE_SUPERSAMPLING`: adaptive supersampling, or pre-integration (which supersamples
    /// the interval where a ray stops).
    adaptive: bool,
}

impl MarchVariant {
    /// `BOUNDARY_POINTS_ONLY`: the thin method without cut faces, shading or Hermite slopes
    /// samples the spline only at the in and out points, where pass 1 found the parameter, and
    /// needs only the field there, which `segment_fields` evaluates after pass 1.
    fn boundary_points_only(&self) -> bool {
        self.method == GridMethod::ThinBoundaryAccurate as u32
            && self.clip_planes == 0
            && !self.shading
            && !self.hermite
    }
}

/// The ray-casting pipelines for one model (its faces are in the [`GpuModel`]).
#[derive(Debug)]
pub struct Raycaster {
    intersect: wgpu::ComputePipeline,
    /// The field at every segment's in and out points after pass 1 (`segment_fields`), for the
    /// march variants with [`MarchVariant::boundary_points_only`]; built on their first frame.
    segment_fields: std::sync::OnceLock<wgpu::ComputePipeline>,
    /// The layout of pass 1 and `segment_fields` (groups 0 to 2).
    intersect_layout: wgpu::PipelineLayout,
    frame_layout: wgpu::BindGroupLayout,
    grid_layout: wgpu::BindGroupLayout,
    grid_pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    constants: Vec<(&'static str, f64)>,
    /// Interpolate the grid by hand even where the sampler could (tests the fallback path).
    pub manual_filtering: bool,
    /// Decide the criterion per frame where its bounds decide it ([`GridMethod::specialised`]);
    /// off: test it per sample always (tests compare the two).
    pub specialise: bool,
    /// `march_pixels` per [`MarchVariant`], specialised on first use.
    march_pipelines:
        std::sync::Mutex<std::collections::HashMap<MarchVariant, wgpu::ComputePipeline>>,
    /// The direct method's grid binding: one invalid voxel it never samples.
    placeholder_grid: wgpu::BindGroup,
    /// The field's bounds per brick for empty-space skipping, built on the first frame whose
    /// transfer function is transparent over some of the field's values (`None` inside: they
    /// could not be built, and frames do not skip).
    field_ranges: std::sync::OnceLock<Option<isovox_core::empty_space::FieldRanges>>,
    /// The last pre-integrated table and its texels (rebuilt when the transfer function, the
    /// step, the standard length or the supersampling changes).
    pre_integrated: std::sync::Mutex<Option<PreTable>>,
    /// The `pre_texels` binding of a frame without a table: one zero texel.
    no_pre_table: wgpu::TextureView,
}

/// A pre-integrated table on the device (`pre_texels` in raycast.wgsl): rows 0 to n - 1 hold
/// the entries, `[front][back]` at texel (back, front); from row n on the axis pieces, n a
/// row. Texels, not a storage buffer: on lavapipe a texel fetch gathers the eight lanes at once
/// where a storage read loads lane by lane, and the table's reads were most of what an
/// interval cost (case B, thin: the march 5.0 ms with the table, 3.6 without its entry reads).
#[derive(Clone, Debug)]
struct PreTable {
    table: std::sync::Arc<PreIntegrated>,
    texels: wgpu::TextureView,
}

impl PreTable {
    /// The table's texels, refused where its width or rows pass the device's 2D texture limit.
    fn upload(ctx: &GpuContext, table: std::sync::Arc<PreIntegrated>) -> Result<Self, GpuError> {
        let n = table.n;
        let axis_rows = table.axis.len().div_ceil(n);
        let limit = ctx.limits.max_texture_dimension_2d as u64;
        let needed = (n + axis_rows) as u64;
        if needed > limit {
            return Err(GpuError::Limit {
                what: format!(
                    "uploading the pre-integrated table ({n}x{n} entries and {} axis pieces)",
                    table.axis.len()
                ),
                needed,
                limit,
                limit_name: "max_texture_dimension_2d",
            });
        }
        let mut texels: Vec<[u32; 4]> = Vec::with_capacity(n * (n + axis_rows));
        let bits = |v: [f32; 4]| v.map(f32::to_bits);
        texels.extend(table.entries.iter().map(|&e| bits(e)));
        texels.extend(table.gpu_axis().into_iter().map(bits));
        texels.resize(n * (n + axis_rows), [0; 4]);
        let texture =
            crate::model::texel_texture(ctx, "pre-integrated transfer function", n, &texels);
        let texels = texture.create_view(&Default::default());
        Ok(Self { table, texels })
    }
}

impl Raycaster {
    /// Pipelines for `model`, which must carry its faces ([`GpuModel::upload_with_faces`]).
    pub fn new(ctx: &GpuContext, model: &GpuModel) -> Result<Self, GpuError> {
        Self::with_patch_cache(ctx, model, ctx.caches_patches())
    }

    /// [`Raycaster::new`] with pass 1's cache of a patch's control points (`PATCH_CACHE` in
    /// faces.wgsl) on or off whatever the adapter: a test holds the two to the same pixels.
    pub fn with_patch_cache(
        ctx: &GpuContext,
        model: &GpuModel,
        patch_cache: bool,
    ) -> Result<Self, GpuError> {
        let dev = &ctx.device;
        let faces = model.faces.as_ref().ok_or_else(|| GpuError::Internal {
            what: "creating the ray-caster".into(),
            message: "the model was uploaded without its boundary faces (use GpuModel::upload_with_faces)".into(),
        })?;
        let module = ctx.shader("raycast")?;
        let mut constants = model.constants();
        // `PATCH_ORDER` in shaders/faces.wgsl: every sub-patch is packed at this order.
        constants.push(("PATCH_ORDER", faces.packed.order as f64));
        constants.push(("PATCH_COEFS_AT", faces.packed.coefs_at() as f64));
        constants.push(("PATCH_CACHE", patch_cache as u32 as f64));
        ctx.scoped("creating the ray-caster", || {
            let frame_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("frame"),
                entries: &[
                    uniform_entry(0),
                    uniform_entry(1),
                    storage_entry(2, false),
                    storage_entry(3, false),
                    crate::model::texel_entry(4),
                    storage_entry(5, false),
                    storage_entry(6, false),
                    storage_entry(7, true),
                    storage_entry(8, true),
                    storage_entry(9, false),
                    storage_entry(10, false),
                    wgpu::BindGroupLayoutEntry {
                        binding: 11,
                        visibility: wgpu::ShaderStages::COMPUTE,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D1,
                            multisampled: false,
                        },
                        count: None,
                    },
                ],
            });
            let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("raycast"),
                bind_group_layouts: &[
                    Some(&model.layout),
                    Some(&frame_layout),
                    Some(&faces.layout),
                ],
                immediate_size: 0,
            });
            let entry = |name: &str| {
                dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(name),
                    layout: Some(&pl),
                    module: &module,
                    entry_point: Some(name),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            };
            let grid_entries =
                crate::voxelize::grid_layout_entries(ctx.features.float32_filterable);
            let grid_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("grid"),
                entries: &[grid_entries[0], grid_entries[1], uniform_entry(2)],
            });
            let grid_pipeline_layout =
                dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("raycast grid"),
                    bind_group_layouts: &[
                        Some(&model.layout),
                        Some(&frame_layout),
                        Some(&faces.layout),
                        Some(&grid_layout),
                    ],
                    immediate_size: 0,
                });
            let placeholder_grid = placeholder_grid(ctx, &grid_layout);
            Self {
                intersect: entry("intersect_pixels"),
                segment_fields: Default::default(),
                intersect_layout: pl.clone(),
                grid_layout,
                grid_pipeline_layout,
                module: module.clone(),
                constants: constants.clone(),
                march_pipelines: Default::default(),
                manual_filtering: false,
                specialise: true,
                frame_layout,
                placeholder_grid,
                field_ranges: Default::default(),
                pre_integrated: Default::default(),
                no_pre_table: crate::model::texel_texture(
                    ctx,
                    "no pre-integrated table",
                    1,
                    &[[0; 4]],
                )
                .create_view(&Default::default()),
            }
        })
    }

    fn march_pipeline(
        &self,
        ctx: &GpuContext,
        method: Option<GridMethod>,
        set: &MarchSettings,
        skip_empty: bool,
    ) -> Result<(wgpu::ComputePipeline, MarchVariant), GpuError> {
        let method = method.map_or(0, |m| m as u32);
        let mut map = self
            .march_pipelines
            .lock()
            .map_err(|e| GpuError::Internal {
                what: "ray-casting".into(),
                message: e.to_string(),
            })?;
        let key = MarchVariant {
            method,
            manual_filtering: self.manual_filtering,
            clip_planes: set.clip.count,
            shading: set.shading.is_some(),
            hermite: set.interpolation == ScalarInterpolation::CubicHermite,
            skip_empty,
            pre_integrated: set.pre_integrated(),
            adaptive: set.adaptive_supersampling || set.pre_integrated(),
        };
        if let Some(p) = map.get(&key) {
            return Ok((p.clone(), key));
        }
        let mut constants = self.constants.clone();
        constants.push(("METHOD", method as f64));
        let filterable = ctx.features.float32_filterable && !self.manual_filtering;
        constants.push(("GRID_FILTERABLE", filterable as u32 as f64));
        constants.push(("CLIP_PLANES", key.clip_planes as f64));
        constants.push(("SHADING", key.shading as u32 as f64));
        constants.push(("HERMITE", key.hermite as u32 as f64));
        constants.push(("SKIP_EMPTY", key.skip_empty as u32 as f64));
        constants.push(("PRE_INTEGRATED", key.pre_integrated as u32 as f64));
        constants.push(("ADAPTIVE_SUPERSAMPLING", key.adaptive as u32 as f64));
        let boundary_points_only = key.boundary_points_only();
        constants.push(("BOUNDARY_POINTS_ONLY", boundary_points_only as u32 as f64));
        let p = self.pipeline(ctx, "march_pixels", &self.grid_pipeline_layout, &constants)?;
        map.insert(key, p.clone());
        Ok((p, key))
    }

    /// Entry point `entry` of the ray-casting module with `constants`.
    fn pipeline(
        &self,
        ctx: &GpuContext,
        entry: &str,
        layout: &wgpu::PipelineLayout,
        constants: &[(&str, f64)],
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        ctx.scoped(&format!("creating the {entry} pipeline"), || {
            ctx.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(layout),
                    module: &self.module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    cache: None,
                })
        })
    }

    /// The `segment_fields` pipeline, built on first use.
    fn segment_fields_pipeline(&self, ctx: &GpuContext) -> Result<wgpu::ComputePipeline, GpuError> {
        if let Some(p) = self.segment_fields.get() {
            return Ok(p.clone());
        }
        let p = self.pipeline(
            ctx,
            "segment_fields",
            &self.intersect_layout,
            &self.constants,
        )?;
        Ok(self.segment_fields.get_or_init(|| p).clone())
    }

    /// Renders one frame with a grid method (level of detail) on `grid`.
    #[allow(clippy::too_many_arguments)]
    pub fn render_grid(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: &crate::voxelize::VoxelGrid,
        method: GridMethod,
        view: &View,
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        background: [f32; 4],
        progress: &mut dyn FnMut(f32),
    ) -> Result<Frame, GpuError> {
        self.render_impl(
            ctx,
            model,
            Some((grid, method)),
            view,
            set,
            iopts,
            tf,
            background,
            progress,
        )
    }

    /// Renders one frame with the direct method.
    pub fn render(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        view: &View,
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        background: [f32; 4],
    ) -> Result<Frame, GpuError> {
        self.render_with_progress(ctx, model, view, set, iopts, tf, background, &mut |_| {})
    }

    /// Renders one frame in bands of [`BAND_ROWS`] rows, calling `progress` with the done fraction
    /// after each band.
    #[allow(clippy::too_many_arguments)]
    pub fn render_with_progress(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        view: &View,
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        background: [f32; 4],
        progress: &mut dyn FnMut(f32),
    ) -> Result<Frame, GpuError> {
        self.render_impl(ctx, model, None, view, set, iopts, tf, background, progress)
    }

    #[allow(clippy::too_many_arguments)]
    fn render_impl(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: Option<(&crate::voxelize::VoxelGrid, GridMethod)>,
        view: &View,
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        background: [f32; 4],
        progress: &mut dyn FnMut(f32),
    ) -> Result<Frame, GpuError> {
        let start = std::time::Instant::now();
        let faces = model.faces.as_ref().ok_or_else(|| GpuError::Internal {
            what: "ray-casting".into(),
            message: "the model was uploaded without its boundary faces".into(),
        })?;
        if let Some((g, m)) = grid
            && g.spec.boundary_layer
            && !m.takes_boundary_layer()
        {
            return Err(GpuError::Internal {
                what: "ray-casting".into(),
                message: format!(
                    "{m:?} does not take the boundary layer (its grid must be built without it)"
                ),
            });
        }
        let grid = match grid {
            Some((g, m)) if self.specialise => {
                let radius = faces.radius_bounds(view);
                m.specialised(radius, g.spec.voxel_diagonal(0))
                    .map(|m| (g, m))
            }
            other => other,
        };
        // A hybrid still testing per sample: per block where the block's bounds decide it.
        let criteria: Vec<BlockCriterion> = match grid {
            Some((g, m)) if self.specialise => {
                m.block_criteria(&faces.block_radius_bounds(view), g.spec.voxel_diagonal(0))
            }
            _ => vec![BlockCriterion::PerSample; faces.model.blocks.len()],
        };
        // Empty-space skipping where the scene asks for it and the transfer function makes any
        // brick transparent (the bounds are built once, the flags per frame).
        let bricks = self.empty_bricks(&faces.model, set, tf);
        let (march_pipeline, variant) =
            self.march_pipeline(ctx, grid.map(|g| g.1), set, bricks.is_some())?;
        let segment_fields = variant
            .boundary_points_only()
            .then(|| self.segment_fields_pipeline(ctx))
            .transpose()?;
        let grid_bind_group = match grid {
            Some((g, _)) => Some(self.grid_bind_group(ctx, model, g)?),
            None => None,
        };
        let grid_bind_group = grid_bind_group.as_ref().unwrap_or(&self.placeholder_grid);
        // The pre-integrated table (built on first need, kept while its inputs stay).
        let pre_start = std::time::Instant::now();
        let pre = self.pre_integrated_table(ctx, set, tf)?;
        let pre_seconds = pre_start.elapsed().as_secs_f64();
        let dev = &ctx.device;
        let (w, h) = (view.width, view.height);
        let n = (w as u64) * (h as u64);
        // Segments and march states are kept per band (pass 1 and the march of one band run
        // before the next band's pass 1): 640x480 needs 15.7 MB of segments, not 236 MB.
        let band_pixels = w as u64 * BAND_ROWS.min(h) as u64;
        let seg_bytes = band_pixels * MAX_SEGMENTS as u64 * 48;
        let limit = ctx.limits.max_storage_buffer_binding_size;
        for (what, needed) in [
            (
                format!("the segment list of a {w}-pixel-wide band"),
                seg_bytes,
            ),
            (format!("the colour buffer of a {w}x{h} image"), n * 16),
        ] {
            if needed > limit {
                return Err(GpuError::Limit {
                    what,
                    needed,
                    limit,
                    limit_name: "max_storage_buffer_binding_size",
                });
            }
        }
        let o = model.packed.origin;
        let v4 = |v: glam::DVec3, w: f32| [v.x as f32, v.y as f32, v.z as f32, w];
        let (a, c) = view.projection_ac();
        // The camera inside blocks: located once per frame in f64, sorted by block (the hit
        // list's tie order), as the CPU reference does.
        let mut located = isovox_core::intersect::start_points(&faces.model, view.eye);
        located.sort_by_key(|s| s.block);
        located.truncate(MAX_STARTS);
        let mut starts = [[0.0f32; 4]; MAX_STARTS];
        for (dst, s) in starts.iter_mut().zip(&located) {
            *dst = [
                s.uvw[0] as f32,
                s.uvw[1] as f32,
                s.uvw[2] as f32,
                s.block as f32,
            ];
        }
        let vp = ViewParams {
            eye: v4(view.eye - o, located.len() as f32),
            forward: v4(view.forward, 0.0),
            right: v4(view.right, 0.0),
            up: v4(view.up, 0.0),
            lens: [
                view.tan_half_fov_y as f32,
                view.aspect as f32,
                w as f32,
                h as f32,
            ],
            pixel: [a as f32, c as f32, 2.0 / w as f32, 2.0 / h as f32],
            background,
            starts,
            anchor: {
                let l = (o - view.eye).dot(view.forward);
                v4(view.eye - o + l * view.forward, l as f32)
            },
            clip: std::array::from_fn(|k| {
                let [x, y, z, c] = set.clip.planes[k];
                let n = glam::DVec3::new(x, y, z);
                v4(n, (c - n.dot(o)) as f32)
            }),
        };
        let (lo, hi) = tf.domain();
        // The 1D table (the texture `tf_texels`); the pre-integrated one is kept with its table
        // (`pre_texels`, one zero texel where there is none: WebGPU has no empty bindings).
        let table = tf.bake(TF_ENTRIES);
        let pre_texels = pre.as_ref().map_or(&self.no_pre_table, |p| &p.texels);
        let tiles = isovox_core::raycast::TileLists::new(view, faces.patch_boxes.iter().copied());
        // The tiles with anything to draw: where a patch box projects (pass 1 finds no segment
        // elsewhere), every tile if the eye is inside a block (each ray starts in it), the grid
        // box's tiles for the voxelized method (no pass 1).
        let active_tiles: Vec<u32> = match grid {
            Some((g, m)) if !m.needs_intersections() => {
                let mut on = vec![false; tiles.ranges.len()];
                if let Some([tx0, tx1, ty0, ty1]) =
                    isovox_core::raycast::box_tiles(view, &g.spec.bbox)
                {
                    for ty in ty0..=ty1 {
                        for tx in tx0..=tx1 {
                            on[(tx + tiles.tiles_x * ty) as usize] = true;
                        }
                    }
                }
                (0..on.len() as u32).filter(|&t| on[t as usize]).collect()
            }
            _ => (0..tiles.ranges.len() as u32)
                .filter(|&t| !located.is_empty() || tiles.ranges[t as usize][1] > 0)
                .collect(),
        };
        let mp = MarchParams {
            f: [
                set.step as f32,
                set.early_alpha as f32,
                set.standard_length as f32,
                set.newton_tol as f32,
            ],
            u: [
                set.supersampling,
                set.newton_iters,
                set.frustum_stop as u32,
                set.max_samples,
            ],
            isect: [
                iopts.tol as f32,
                iopts.merge_tol as f32,
                iopts.near as f32,
                f32::from(u8::from(iopts.stop_at_stationary)),
            ],
            isect_u: [
                iopts.max_iters,
                tiles.tiles_x,
                (tiles.patches.len() + active_tiles.len()) as u32,
                iopts.tangent_seeds as u32,
            ],
            tf: [
                lo as f32,
                hi as f32,
                TF_ENTRIES as f32,
                // Pre-integrated frames supersample the interval where a ray stops.
                if set.adaptive_supersampling || pre.is_some() {
                    tf.feature_size() as f32
                } else {
                    0.0
                },
            ],
            chunk: [
                0,
                chunk_samples(
                    ctx,
                    set,
                    model.spline_order(),
                    grid.map(|g| g.1),
                    set.clip.count,
                    bricks.is_some(),
                    variant.boundary_points_only(),
                ),
                0,
                0,
            ],
            shade: set.shading.map_or([0.0; 4], |sh| {
                [
                    sh.ambient as f32,
                    sh.diffuse as f32,
                    sh.specular as f32,
                    sh.shininess as f32,
                ]
            }),
            skip: bricks
                .as_ref()
                .map_or([0.0; 4], |b| v4(b.lo - o, b.cell as f32)),
            skip_n: bricks.as_ref().map_or([0; 4], |b| {
                let [x, y, z] = b.dims;
                [
                    x,
                    y,
                    z,
                    (tiles.patches.len() + active_tiles.len() + criteria.len()) as u32,
                ]
            }),
            pre: pre.as_ref().map_or([0.0; 4], |p| {
                [
                    p.table.n as f32,
                    p.table.length as f32,
                    p.table.axis.len() as f32,
                    0.0,
                ]
            }),
        };
        let out = |label: &str, bytes: u64| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.max(16),
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let frame_buffers = ctx.scoped("ray-casting", || {
            let ub = |label: &str, data: &[u8]| {
                dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: data,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                })
            };
            let view_buf = ub("view", bytemuck::bytes_of(&vp));
            let march_buf = ub("march", bytemuck::bytes_of(&mp));
            let segments = out("segments", seg_bytes);
            let seg_info = out("segment info", n * 16);
            // The 1D table as a texture (`tf_texels`): every supersampling sub-step reads it.
            let tf_texels = dev.create_texture_with_data(
                &ctx.queue,
                &wgpu::TextureDescriptor {
                    label: Some("transfer function texels"),
                    size: wgpu::Extent3d {
                        width: TF_ENTRIES as u32,
                        height: 1,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D1,
                    format: wgpu::TextureFormat::Rgba32Float,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                bytemuck::cast_slice(&table),
            );
            let tf_texels_view = tf_texels.create_view(&Default::default());
            let colors = out("colors", n * 16);
            let stats = out("ray stats", n * 16);
            let march_state = out("march state", band_pixels * MARCH_STATE_BYTES);
            let active = dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some("active rays"),
                size: 16,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let tile_ranges = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tile ranges"),
                contents: bytemuck::cast_slice(&tiles.ranges),
                usage: wgpu::BufferUsages::STORAGE,
            });
            // The per-tile patch lists, the active tiles, the blocks' criteria, then the empty
            // bricks (one binding: lavapipe has 16 storage buffers per stage).
            let tile_list: Vec<u32> = tiles
                .patches
                .iter()
                .chain(&active_tiles)
                .copied()
                .chain(criteria.iter().map(|&c| c as u32))
                .chain(bricks.iter().flat_map(|b| b.flags.iter().copied()))
                .chain(std::iter::once(0))
                .collect();
            let tile_patches = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tile patches"),
                contents: bytemuck::cast_slice(&tile_list),
                usage: wgpu::BufferUsages::STORAGE,
            });
            // Pixels outside the active tiles: the background, no samples, no segments.
            ctx.queue.write_buffer(
                &colors,
                0,
                bytemuck::cast_slice(&vec![background; n as usize]),
            );
            let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("frame"),
                layout: &self.frame_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: view_buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: march_buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: segments.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: seg_info.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(pre_texels),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: colors.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: stats.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 7,
                        resource: tile_ranges.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 8,
                        resource: tile_patches.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 9,
                        resource: march_state.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 10,
                        resource: active.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 11,
                        resource: wgpu::BindingResource::TextureView(&tf_texels_view),
                    },
                ],
            });
            (
                march_buf,
                bg,
                colors,
                stats,
                seg_info,
                segments,
                view_buf,
                tile_ranges,
                tile_patches,
                march_state,
                active,
            )
        })?;
        let (march_buf, bg, colors, stats, seg_info) = (
            &frame_buffers.0,
            &frame_buffers.1,
            &frame_buffers.2,
            &frame_buffers.3,
            &frame_buffers.4,
        );
        let (march_state, active) = (&frame_buffers.9, &frame_buffers.10);
        // The march runs in chunks of `chunk_samples` samples per ray (see `MarchState` in
        // raycast.wgsl), CHUNKS_PER_SUBMIT dispatches per submission, until no ray paused in the
        // last one. Timestamps: one at the start of each submission and one at the end of each of
        // its phases (`phases` says which phase each index ends, `None` a start); a frame that
        // needs more than the query set holds reports no GPU time.
        let single_chunk = mp.chunk[1] >= set.max_samples;
        let per_submit = if single_chunk { 1 } else { CHUNKS_PER_SUBMIT };
        let timer = ctx
            .features
            .timestamps
            .then(|| {
                ctx.scoped("creating the frame timer", || {
                    let set = dev.create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some("frame timestamps"),
                        ty: wgpu::QueryType::Timestamp,
                        count: MAX_FRAME_TIMESTAMPS,
                    });
                    let resolve = dev.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("frame timestamps"),
                        size: 8 * MAX_FRAME_TIMESTAMPS as u64,
                        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                        mapped_at_creation: false,
                    });
                    (set, resolve)
                })
            })
            .transpose()?;
        let mut phases: Vec<Option<Phase>> = Vec::new();
        let mut untimed = false;
        let mut row = 0;
        while row < h {
            let rows = BAND_ROWS.min(h - row);
            // This band's active tiles: those of its tile rows.
            let tile_row = |r: u32| r / isovox_core::raycast::TILE * tiles.tiles_x;
            let first = active_tiles.partition_point(|&t| t < tile_row(row));
            let count =
                (active_tiles.partition_point(|&t| t < tile_row(row + rows + 15)) - first) as u32;
            if count == 0 {
                row += rows;
                progress(row as f32 / h as f32);
                continue;
            }
            let band = MarchParams {
                chunk: [
                    mp.chunk[0],
                    mp.chunk[1],
                    (tiles.patches.len() + first) as u32,
                    row * w,
                ],
                ..mp
            };
            let mut first_submit = true;
            loop {
                let intersect = first_submit && grid.is_none_or(|g| g.1.needs_intersections());
                let fields = segment_fields.as_ref().filter(|_| intersect);
                // The first submission of a band marches one chunk (most rays end in it),
                // later ones `per_submit`.
                let chunks = if first_submit { 1 } else { per_submit };
                // This submission's phases and the index of its first timestamp, if it is timed.
                let ends = [
                    intersect.then_some(Phase::Intersections),
                    fields.map(|_| Phase::BoundaryFields),
                    Some(Phase::March),
                ];
                let stamps = 1 + ends.iter().flatten().count();
                let base = (timer.is_some()
                    && !untimed
                    && phases.len() + stamps <= MAX_FRAME_TIMESTAMPS as usize)
                    .then_some(phases.len() as u32);
                untimed |= timer.is_some() && base.is_none();
                if base.is_some() {
                    phases.push(None);
                    phases.extend(ends.iter().flatten().map(|&p| Some(p)));
                }
                ctx.scoped("ray-casting a band", || {
                    ctx.queue
                        .write_buffer(march_buf, 0, bytemuck::bytes_of(&band));
                    let mut enc = dev.create_command_encoder(&Default::default());
                    if first_submit {
                        // The band's fresh rays: a zero state is a ray at its first sample.
                        // (The per-image buffers are new, so zero: wgpu clears new buffers.)
                        enc.clear_buffer(march_state, 0, None);
                    }
                    // The submission's first pass writes its start, the last pass of each phase
                    // that phase's end (the next index).
                    let mut next = base;
                    let mut stamp = |first: bool, last: bool| {
                        let begin = next.filter(|_| first);
                        let end = next.filter(|_| last).map(|i| i + 1);
                        if let Some(e) = end {
                            next = Some(e);
                        }
                        wgpu::ComputePassDescriptor {
                            label: None,
                            timestamp_writes: timer
                                .as_ref()
                                .filter(|_| begin.is_some() || end.is_some())
                                .map(|(set, _)| wgpu::ComputePassTimestampWrites {
                                    query_set: set,
                                    beginning_of_pass_write_index: begin,
                                    end_of_pass_write_index: end,
                                }),
                        }
                    };
                    let mut first_pass = true;
                    if intersect {
                        let mut pass = enc.begin_compute_pass(&stamp(first_pass, true));
                        pass.set_pipeline(&self.intersect);
                        pass.set_bind_group(0, &model.bind_group, &[]);
                        pass.set_bind_group(1, bg, &[]);
                        pass.set_bind_group(2, &faces.bind_group, &[]);
                        pass.dispatch_workgroups(count, 1, 1);
                        first_pass = false;
                    }
                    if let Some(fields) = fields {
                        // After pass 1 (wgpu orders the two passes' buffer accesses).
                        let mut pass = enc.begin_compute_pass(&stamp(first_pass, true));
                        pass.set_pipeline(fields);
                        pass.set_bind_group(0, &model.bind_group, &[]);
                        pass.set_bind_group(1, bg, &[]);
                        pass.set_bind_group(2, &faces.bind_group, &[]);
                        pass.dispatch_workgroups(count, 1, 1);
                        first_pass = false;
                    }
                    for c in 0..chunks {
                        if c + 1 == chunks && !single_chunk {
                            enc.clear_buffer(active, 0, None);
                        }
                        let mut pass = enc.begin_compute_pass(&stamp(first_pass, c + 1 == chunks));
                        pass.set_bind_group(0, &model.bind_group, &[]);
                        pass.set_bind_group(1, bg, &[]);
                        pass.set_bind_group(2, &faces.bind_group, &[]);
                        pass.set_pipeline(&march_pipeline);
                        pass.set_bind_group(3, grid_bind_group, &[]);
                        pass.dispatch_workgroups(count, 1, 1);
                        first_pass = false;
                    }
                    ctx.queue.submit([enc.finish()]);
                })?;
                first_submit = false;
                if single_chunk {
                    ctx.wait("ray-casting")?;
                    break;
                }
                let left = ctx.read_buffer(active, "the paused ray count")?;
                if u32::from_le_bytes([left[0], left[1], left[2], left[3]]) == 0 {
                    break;
                }
            }
            row += rows;
            progress(row as f32 / h as f32);
        }
        let rgba: Vec<[f32; 4]> =
            bytemuck::cast_slice(&ctx.read_buffer(colors, "the image")?[..(n * 16) as usize])
                .to_vec();
        let stats: Vec<[u32; 4]> = bytemuck::cast_slice(
            &ctx.read_buffer(stats, "the ray statistics")?[..(n * 16) as usize],
        )
        .to_vec();
        let info: Vec<[u32; 4]> = bytemuck::cast_slice(
            &ctx.read_buffer(seg_info, "the segment counts")?[..(n * 16) as usize],
        )
        .to_vec();
        let gpu_passes = match &timer {
            Some((set, resolve)) if !untimed => {
                let stamps = phases.len() as u32;
                let mut enc = dev.create_command_encoder(&Default::default());
                enc.resolve_query_set(set, 0..stamps, resolve, 0);
                ctx.queue.submit([enc.finish()]);
                let ticks: Vec<u64> = bytemuck::cast_slice(
                    &ctx.read_buffer(resolve, "the frame timestamps")?[..8 * stamps as usize],
                )
                .to_vec();
                let period = ctx.queue.get_timestamp_period() as f64 * 1e-9;
                let mut passes = PassSeconds::default();
                let mut last = 0;
                for (&t, phase) in ticks.iter().zip(&phases) {
                    if let Some(p) = phase {
                        passes.add(*p, t.saturating_sub(last) as f64 * period);
                    }
                    last = t;
                }
                Some(passes)
            }
            _ => None,
        };
        let gpu_seconds = gpu_passes.map(|p| p.total());
        const TRUNCATED: u32 = 1 << 31;
        let overflow_pixels = info
            .iter()
            .filter(|i| i[1] > 0 || i[3] & !TRUNCATED > 0)
            .count() as u32;
        let unpaired = info.iter().map(|i| i[2]).sum();
        let truncated_pixels = info
            .iter()
            .zip(&stats)
            .filter(|(i, s)| (i[3] | s[3]) & TRUNCATED != 0)
            .count() as u32;
        let stats = stats
            .into_iter()
            .map(|s| [s[0], s[1], s[2], s[3] & !TRUNCATED])
            .collect();
        Ok(Frame {
            width: w,
            height: h,
            rgba,
            stats,
            overflow_pixels,
            unpaired,
            truncated_pixels,
            seconds: start.elapsed().as_secs_f64(),
            gpu_seconds,
            gpu_passes,
            block_criteria: [
                BlockCriterion::PerSample,
                BlockCriterion::Grid,
                BlockCriterion::Spline,
            ]
            .map(|k| criteria.iter().filter(|&&c| c == k).count() as u32),
            empty_bricks: bricks.map(|b| [b.transparent as u32, b.occupied as u32]),
            pre_integrated: pre.as_ref().map(|p| (p.table.n as u32, pre_seconds)),
        })
    }

    /// The pre-integrated table where the settings ask for it (linear interpolation), the last
    /// one if it was built for the same inputs.
    fn pre_integrated_table(
        &self,
        ctx: &GpuContext,
        set: &MarchSettings,
        tf: &TransferFunction,
    ) -> Result<Option<PreTable>, GpuError> {
        if !set.pre_integrated() {
            return Ok(None);
        }
        let mut last = self.pre_integrated.lock().map_err(|e| GpuError::Internal {
            what: "pre-integration".into(),
            message: e.to_string(),
        })?;
        if let Some(p) = last.as_ref()
            && p.table.matches_settings(tf, set)
        {
            return Ok(Some(p.clone()));
        }
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let table = std::sync::Arc::new(PreIntegrated::for_settings(tf, set, threads));
        let p = ctx.scoped("uploading the pre-integrated table", || {
            PreTable::upload(ctx, table)
        })??;
        *last = Some(p.clone());
        Ok(Some(p))
    }

    /// The bricks this frame skips: where the settings ask for skipping with linear
    /// interpolation, the step is at most two bricks and `tf` is transparent over an interval
    /// of the field's values, the flags
    /// of the model's bounds (built on first need); `None` where nothing would be skipped.
    fn empty_bricks(
        &self,
        model: &isovox_core::Model,
        set: &MarchSettings,
        tf: &TransferFunction,
    ) -> Option<isovox_core::empty_space::EmptyBricks> {
        use isovox_core::empty_space::{FieldRanges, skipping_wanted};
        if !skipping_wanted(model, set, tf) {
            return None;
        }
        self.field_ranges
            .get_or_init(|| FieldRanges::build(model).ok())
            .as_ref()?
            .empty_bricks(tf)
    }
}

/// The grid binding of the direct method's pipeline: a 1-voxel grid, invalid, never sampled
/// (`METHOD` 0 removes every grid access; the layout is shared with the grid methods).
fn placeholder_grid(ctx: &GpuContext, layout: &wgpu::BindGroupLayout) -> wgpu::BindGroup {
    let dev = &ctx.device;
    let texture = dev.create_texture(&wgpu::TextureDescriptor {
        label: Some("placeholder grid"),
        size: wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::Rg32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    grid_group(
        ctx,
        layout,
        &view,
        &GridParams::default(),
        "placeholder grid",
    )
}

/// The ray-caster's group 3: a grid texture, the grid sampler and the grid's parameters.
fn grid_group(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    view: &wgpu::TextureView,
    params: &GridParams,
    label: &str,
) -> wgpu::BindGroup {
    let dev = &ctx.device;
    let params = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::bytes_of(params),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let sampler = crate::voxelize::VoxelGrid::sampler(ctx);
    dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: params.as_entire_binding(),
            },
        ],
    })
}
