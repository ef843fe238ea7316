//! The GPU ray-caster (`shaders/raycast.wgsl` and its stages): pass 1 intersects every pixel's
//! ray with the boundary faces and pairs the hits into segments, pass 2 marches the segments with
//! the direct method or a grid method. The twin of `isovox_core::raycast` +
//! `isovox_core::intersect`.
//!
//! One long-lived [`Raycaster`] per device and model (pipelines, face buffers); per-frame data
//! (view, settings, transfer function, outputs) is created per [`Raycaster::render`] call. A
//! frame is planned (the method it runs, the blocks' criteria, the bricks it skips, its
//! pipelines), its parameters built ([`params`]), its buffers created ([`resources`]), its bands
//! dispatched ([`dispatch`]) and its results read back ([`frame`]).

mod dispatch;
mod frame;
mod method;
pub(crate) mod params;
mod pipelines;
mod resources;
mod timestamps;

pub use dispatch::chunk_samples;
pub use frame::{Frame, PassSeconds};
pub use method::{BlockCriterion, kernel_id};

use crate::device::{GpuContext, GpuError};
use crate::model::{GpuFaces, GpuModel};
use crate::voxelize::VoxelGrid;
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::{MarchSettings, TileLists, View};
use isovox_core::scene::{Method, TransferFunction};
use params::{ListOffsets, MarchParams, ViewParams};
use resources::{FrameInputs, PreTable};

/// Entries of the baked transfer-function table.
pub const TF_ENTRIES: usize = isovox_core::scene::TF_TABLE_ENTRIES;
/// Rows per dispatch band (whole tile rows).
pub const BAND_ROWS: u32 = 32;
const _: () = assert!(BAND_ROWS.is_multiple_of(isovox_core::raycast::TILE));
/// Segments per pixel kept (WGSL `MAX_SEGMENTS`).
pub const MAX_SEGMENTS: usize = 16;
/// Blocks the eye can lie in at once (a corner shared by 8 blocks; WGSL `MAX_STARTS`).
pub const MAX_STARTS: usize = 8;
/// Validity a grid sample needs: all eight voxels valid (trilinear weights sum to 1).
pub const GRID_VALID: f32 = 1.0 - 1e-4;

/// The layouts of every struct the ray-caster and the model share with WGSL, for the test that
/// compares them with the composed shaders (`tests/layouts.rs`).
#[doc(hidden)]
pub fn shared_layouts() -> Vec<isovox_core::gpu_types::GpuLayout> {
    let mut all = isovox_core::gpu_types::shared_layouts();
    all.extend(params::shared_layouts());
    all
}

/// The f32 counterparts of CPU settings for a model of `size`: Newton tolerances no tighter than
/// f32 can reach (2e-6 of the size for samples, 1e-6 for intersections, merged within 1e-5),
/// and the tangent seeds only as a second pass for pixels where a block's hit count came out odd
/// (see `shaders/intersect.wgsl`).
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

/// The ray-casting pipelines for one model (its faces are in the [`GpuModel`]).
#[derive(Debug)]
pub struct Raycaster {
    intersect: wgpu::ComputePipeline,
    /// The field at every segment's in and out points after pass 1 (`segment_fields`), for the
    /// march variants with `MarchVariant::boundary_points_only`; built on their first frame.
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
    /// March plain grid frames with `march_grid_pixels` where their rays fit one pass; off:
    /// with `march_pixels` (tests compare the two).
    pub plain_grid_march: bool,
    /// Decide the criterion per frame where its bounds decide it ([`Method::specialised`]);
    /// off: test it per sample always (tests compare the two).
    pub specialise: bool,
    /// `march_pixels` per `MarchVariant`, specialised on first use.
    march_pipelines:
        std::sync::Mutex<std::collections::HashMap<pipelines::MarchVariant, wgpu::ComputePipeline>>,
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

/// What a frame runs, decided before anything is created on the device.
struct FramePlan<'a> {
    /// The grid and the method the frame runs on it (`None`: the direct method).
    grid: Option<(&'a VoxelGrid, Method)>,
    /// Per block, how a hybrid decides its samples' criterion.
    criteria: Vec<BlockCriterion>,
    /// The bricks the frame skips (`None`: it skips nothing).
    bricks: Option<isovox_core::empty_space::EmptyBricks>,
    march: wgpu::ComputePipeline,
    /// `segment_fields`, where the march variant reads the field at the boundary points.
    fields: Option<wgpu::ComputePipeline>,
    boundary_points_only: bool,
    /// `march` is `march_grid_pixels`: every ray ends in one pass.
    one_pass: bool,
    /// The grid's binding (`None`: the placeholder).
    grid_bind_group: Option<wgpu::BindGroup>,
    pre: Option<PreTable>,
    /// Seconds spent building `pre` for this frame.
    pre_seconds: f64,
}

/// The model's faces, which the ray-caster needs.
fn faces_of<'a>(model: &'a GpuModel, what: &str, message: &str) -> Result<&'a GpuFaces, GpuError> {
    model.faces.as_ref().ok_or_else(|| GpuError::Internal {
        what: what.into(),
        message: message.into(),
    })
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
        let faces = faces_of(
            model,
            "creating the ray-caster",
            "the model was uploaded without its boundary faces (use GpuModel::upload_with_faces)",
        )?;
        let module = ctx.shader(crate::shader::RAYCASTER)?;
        let mut constants = model.constants();
        // `PATCH_ORDER` in shaders/faces.wgsl: every sub-patch is packed at this order.
        constants.push(("PATCH_ORDER", faces.packed.order as f64));
        constants.push(("PATCH_COEFS_AT", faces.packed.coefs_at() as f64));
        constants.push(("PATCH_CACHE", patch_cache as u32 as f64));
        ctx.scoped("creating the ray-caster", || {
            let frame_layout = pipelines::frame_layout(dev);
            let grid_layout = pipelines::grid_layout(ctx);
            let layout = |label, groups: &[Option<&wgpu::BindGroupLayout>]| {
                dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: groups,
                    immediate_size: 0,
                })
            };
            let base = [
                Some(&model.layout),
                Some(&frame_layout),
                Some(&faces.layout),
            ];
            let pl = layout("raycast", &base);
            let grid_pipeline_layout = layout(
                "raycast grid",
                &[base[0], base[1], base[2], Some(&grid_layout)],
            );
            let intersect = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("intersect_pixels"),
                layout: Some(&pl),
                module: &module,
                entry_point: Some("intersect_pixels"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            });
            let placeholder_grid = resources::placeholder_grid(ctx, &grid_layout);
            let no_pre_table =
                crate::model::texel_texture(ctx, "no pre-integrated table", 1, &[[0; 4]])
                    .create_view(&Default::default());
            Self {
                intersect,
                segment_fields: Default::default(),
                intersect_layout: pl,
                grid_layout,
                grid_pipeline_layout,
                module: module.clone(),
                constants: constants.clone(),
                march_pipelines: Default::default(),
                manual_filtering: false,
                plain_grid_march: true,
                specialise: true,
                frame_layout,
                placeholder_grid,
                field_ranges: Default::default(),
                pre_integrated: Default::default(),
                no_pre_table,
            }
        })
    }

    /// Renders one frame with `method` on `grid` (a method that samples no grid, the direct or
    /// the reference method, renders as [`Raycaster::render`] does).
    #[allow(clippy::too_many_arguments)]
    pub fn render_grid(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: &VoxelGrid,
        method: Method,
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

    /// One frame: plan it, build its parameters, create its resources, dispatch its bands, read
    /// back its results.
    #[allow(clippy::too_many_arguments)]
    fn render_impl(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: Option<(&VoxelGrid, Method)>,
        view: &View,
        set: &MarchSettings,
        iopts: &IntersectOptions,
        tf: &TransferFunction,
        background: [f32; 4],
        progress: &mut dyn FnMut(f32),
    ) -> Result<Frame, GpuError> {
        let start = std::time::Instant::now();
        let faces = faces_of(
            model,
            "ray-casting",
            "the model was uploaded without its boundary faces",
        )?;
        let plan = self.plan_frame(ctx, model, faces, grid, view, set, tf)?;
        resources::check_buffer_limits(ctx, view)?;
        // The boundary alone for the direct method; the grid methods' segments end at every face.
        let iopts = &IntersectOptions {
            boundary_only: iopts.boundary_only && plan.grid.is_none(),
            ..*iopts
        };
        // The camera inside blocks: located once per frame in f64, sorted by block (the hit
        // list's tie order), one per pairing key (the CPU's de-duplication of start hits).
        let mut starts = isovox_core::intersect::start_points(&faces.model, view.eye);
        starts.sort_by_key(|s| s.block);
        let key = |b: u32| {
            let c = model.packed.blocks[b as usize].topology[6];
            if iopts.boundary_only { c } else { b }
        };
        let mut seen = std::collections::HashSet::new();
        starts.retain(|s| seen.insert(key(s.block)));
        starts.truncate(MAX_STARTS);
        let origin = model.packed.origin;
        let vp = ViewParams::new(view, origin, set, background, &starts);
        let skipped = |k: usize| iopts.boundary_only && faces.patch_interface[k];
        let tiles = TileLists::of_patches(
            view,
            (faces.patch_boxes.iter().enumerate()).map(|(k, b)| (!skipped(k)).then_some(*b)),
        );
        let active_tiles = active_tiles(&plan, view, &tiles, !starts.is_empty());
        let lists = ListOffsets {
            active_tiles: tiles.patches.len() as u32,
            criteria: (tiles.patches.len() + active_tiles.len()) as u32,
            bricks: (tiles.patches.len() + active_tiles.len() + plan.criteria.len()) as u32,
        };
        let chunk = chunk_samples(
            ctx,
            set,
            model,
            plan.grid.map(|g| g.1),
            set.clip.count,
            plan.bricks.is_some(),
            plan.boundary_points_only,
        );
        let mp = MarchParams::new(
            set,
            iopts,
            tf,
            tiles.tiles_x,
            &lists,
            chunk,
            plan.bricks.as_ref(),
            origin,
            plan.pre.as_ref().map(|p| &*p.table),
        );
        let buffers = self.frame_buffers(
            ctx,
            view,
            &FrameInputs {
                view: &vp,
                march: &mp,
                tile_ranges: &tiles.ranges,
                tile_list: &tile_list(&tiles, &active_tiles, &plan),
                pre_texels: plan.pre.as_ref().map_or(&self.no_pre_table, |p| &p.texels),
                // The 1D table (the texture `tf_texels`).
                table: &tf.bake(TF_ENTRIES),
                background,
            },
        )?;
        let mut timer = timestamps::FrameTimer::new(ctx)?;
        let needs_intersections = plan.grid.is_none_or(|g| g.1.needs_intersections());
        dispatch::Dispatch {
            model,
            faces,
            buffers: &buffers,
            intersect: Some(&self.intersect).filter(|_| needs_intersections),
            fields: plan.fields.as_ref(),
            march: &plan.march,
            grid: plan
                .grid_bind_group
                .as_ref()
                .unwrap_or(&self.placeholder_grid),
            params: mp,
            single_chunk: plan.one_pass || mp.chunk_samples >= set.max_samples,
            stateless: plan.one_pass,
            active_tiles: &active_tiles,
            active_at: lists.active_tiles,
            tiles_x: tiles.tiles_x,
        }
        .run(ctx, (view.width, view.height), &mut timer, progress)?;
        let pixels = (view.width as u64) * (view.height as u64);
        let results = frame::read_back(ctx, &buffers, pixels)?;
        let gpu_passes = timer.resolve(ctx)?;
        Ok(frame_of(view, &plan, results, gpu_passes, start))
    }

    /// Decides what a frame runs: the method after specialisation, the blocks' criteria, the
    /// bricks it skips, its pipelines, the grid's binding and the pre-integrated table.
    #[allow(clippy::too_many_arguments)]
    fn plan_frame<'a>(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        faces: &GpuFaces,
        grid: Option<(&'a VoxelGrid, Method)>,
        view: &View,
        set: &MarchSettings,
        tf: &TransferFunction,
    ) -> Result<FramePlan<'a>, GpuError> {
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
        // The method the frame runs: a hybrid or the hierarchy whose criterion never holds is the
        // direct method (no grid), one whose criterion always holds its grid method.
        let grid = match grid {
            Some((g, m)) if self.specialise => {
                let radius = faces.radius_bounds(view);
                Some((g, m.specialised(radius, g.spec.voxel_diagonal(0))))
            }
            other => other,
        }
        .filter(|(_, m)| m.samples_grid());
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
        let fits_one_pass = grid
            .is_some_and(|(g, _)| dispatch::fits_one_pass(ctx, set, g.spec.bbox.size().length()));
        let (march, variant) = self.march_pipeline(
            ctx,
            grid.map(|g| g.1),
            set,
            bricks.is_some(),
            tf.is_transparent(),
            fits_one_pass,
        )?;
        let boundary_points_only = variant.boundary_points_only();
        let fields = boundary_points_only
            .then(|| self.segment_fields_pipeline(ctx))
            .transpose()?;
        let grid_bind_group = match grid {
            Some((g, _)) => Some(self.grid_bind_group(ctx, model, g)?),
            None => None,
        };
        // The pre-integrated table (built on first need, kept while its inputs stay).
        let pre_start = std::time::Instant::now();
        let pre = self.pre_integrated_table(ctx, set, tf)?;
        let pre_seconds = pre_start.elapsed().as_secs_f64();
        Ok(FramePlan {
            grid,
            criteria,
            bricks,
            march,
            fields,
            boundary_points_only,
            one_pass: variant.one_pass,
            grid_bind_group,
            pre,
            pre_seconds,
        })
    }
}

/// The tiles with anything to draw, ascending: where a patch box projects (pass 1 finds no
/// segment elsewhere), every tile if the eye is inside a block (each ray starts in it), the grid
/// box's tiles for the voxelized method (no pass 1).
fn active_tiles(plan: &FramePlan, view: &View, tiles: &TileLists, eye_inside: bool) -> Vec<u32> {
    match plan.grid {
        Some((g, m)) if !m.needs_intersections() => {
            let mut on = vec![false; tiles.ranges.len()];
            if let Some([tx0, tx1, ty0, ty1]) = isovox_core::raycast::box_tiles(view, &g.spec.bbox)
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
            .filter(|&t| eye_inside || tiles.ranges[t as usize][1] > 0)
            .collect(),
    }
}

/// `tile_patches`: the per-tile patch lists, the active tiles, the blocks' criteria, then the
/// empty bricks' flags (one binding: lavapipe has 16 storage buffers per stage).
fn tile_list(tiles: &TileLists, active_tiles: &[u32], plan: &FramePlan) -> Vec<u32> {
    tiles
        .patches
        .iter()
        .chain(active_tiles)
        .copied()
        .chain(plan.criteria.iter().map(|&c| c as u32))
        .chain(plan.bricks.iter().flat_map(|b| b.flags.iter().copied()))
        .chain(std::iter::once(0))
        .collect()
}

/// The frame's results as the caller gets them.
fn frame_of(
    view: &View,
    plan: &FramePlan,
    results: frame::Readback,
    gpu_passes: Option<PassSeconds>,
    start: std::time::Instant,
) -> Frame {
    Frame {
        width: view.width,
        height: view.height,
        rgba: results.rgba,
        stats: results.stats,
        overflow_pixels: results.overflow_pixels,
        unpaired: results.unpaired,
        suspect_pixels: results.suspect_pixels,
        repaired_pixels: 0,
        truncated_pixels: results.truncated_pixels,
        seconds: start.elapsed().as_secs_f64(),
        gpu_seconds: gpu_passes.map(|p| p.total()),
        gpu_passes,
        block_criteria: [
            BlockCriterion::PerSample,
            BlockCriterion::Grid,
            BlockCriterion::Spline,
        ]
        .map(|k| plan.criteria.iter().filter(|&&c| c == k).count() as u32),
        empty_bricks: plan
            .bricks
            .as_ref()
            .map(|b| [b.transparent as u32, b.occupied as u32]),
        pre_integrated: plan
            .pre
            .as_ref()
            .map(|p| (p.table.n as u32, plan.pre_seconds)),
        one_pass: plan.one_pass,
    }
}
