//! The frame's dispatches: bands of whole tile rows, each pass 1 (and `segment_fields`) then the
//! march in chunks of [`chunk_samples`] samples per ray until no ray paused, and the estimate of
//! those chunks.

use super::BAND_ROWS;
use super::params::MarchParams;
use super::resources::FrameBuffers;
use super::timestamps::{FrameTimer, Phase};
use crate::device::{GpuContext, GpuError};
use crate::model::{GpuFaces, GpuModel};
use isovox_core::raycast::MarchSettings;
use isovox_core::scene::Method;

/// March dispatches per submission after a band's first (which marches one chunk), while rays
/// remain; each submission then reads back the paused count. One chunk first: an empty dispatch
/// is not free on lavapipe, and most rays end in the first chunk.
const CHUNKS_PER_SUBMIT: u32 = 8;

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
    model: &GpuModel,
    method: Option<Method>,
    clip_planes: u32,
    skipping: bool,
    boundary_points_only: bool,
) -> u32 {
    if ctx.loop_iteration_limit().is_none() {
        return set.max_samples.max(1);
    }
    let o = model.spline_order().max(1);
    let eval = o * o * o + 3 * o * o + 16;
    // Shading evaluates the field with its derivatives once more (or six grid samples).
    let shading = set.shading.is_some() as u32;
    let sub_steps = interval_loops(set);
    let cut = if clip_planes > 0 {
        isovox_core::raycast::CUT_NEWTON_ITERS
    } else {
        0
    };
    let newton = match method {
        Some(Method::Voxelized) => None,
        _ if boundary_points_only => None,
        // Surfaces: a probe's Newton run, a slice's as a cut face's.
        Some(Method::ThinBoundaryAccurate) if !set.surfaces.is_empty() => {
            Some(set.newton_iters.max(isovox_core::raycast::CUT_NEWTON_ITERS))
        }
        Some(Method::ThinBoundaryAccurate) => Some(cut),
        _ => Some(set.newton_iters),
    };
    // A derived field evaluates phi once more per value, seven times (central differences)
    // per gradient.
    let gradients = set.shading.is_some()
        || set.interpolation == isovox_core::scene::ScalarInterpolation::CubicHermite
        || set.surfaces.iso_count > 0;
    let derived = match model.packed.derived {
        0 => 0,
        _ if gradients => 7,
        _ => 1,
    };
    let evals = newton.map_or(0, |iters| iters + 6 + shading) + derived;
    // Empty-space skipping's walk over a run of bricks (where the frame skips).
    let skipping = if skipping {
        isovox_core::empty_space::MAX_RUN_BRICKS
    } else {
        0
    };
    // The refinement's moves after a sample: the crossing tests over the isosurfaces and the
    // field's Bezier bounds on two elements.
    let refinement = if set.surfaces.iso_count > 0 {
        4 * isovox_core::scene::MAX_ISOSURFACES as u32 + 2 * (o * o * o + 16)
    } else {
        0
    };
    let per_sample = SAMPLE_FIXED_LOOPS + sub_steps + skipping + evals * eval + refinement;
    // Once per ray: the pre-integrated stop interval, and a slice's sample (where the ray ends)
    // runs Newton as at a cut face. (An isosurface's probes are
    // samples of the budget, with the samples' iteration cap.)
    let once = stop_interval_loops(set)
        + if set.surfaces.slice_count > 0 {
            isovox_core::raycast::CUT_NEWTON_ITERS * eval
        } else {
            0
        };
    // A chunk pauses between intervals, never inside a refinement: one interval's probes run
    // past the budget, into the half of the limit it leaves.
    ((CHUNK_LOOP_BUDGET - once) / per_sample.max(1)).clamp(1, set.max_samples.max(1))
}

/// Loop iterations of one interval's compositing: its supersampling sub-steps, or one table
/// lookup with two binary searches over the axis pieces (pre-integrated; a transfer function of
/// up to 2^16 points).
fn interval_loops(set: &MarchSettings) -> u32 {
    if set.pre_integrated() {
        1 + 2 * 16
    } else if set.adaptive_supersampling {
        isovox_core::raycast::ADAPTIVE_MAX_STEPS
    } else {
        set.supersampling + 1
    }
}

/// Pre-integrated: the interval where the ray stops is supersampled, once per ray.
fn stop_interval_loops(set: &MarchSettings) -> u32 {
    if set.pre_integrated() {
        isovox_core::raycast::ADAPTIVE_MAX_STEPS
    } else {
        0
    }
}

/// Whether every ray of a plain grid frame (`march_grid_pixels`, which keeps no state between
/// chunks) ends within the adapter's loop budget in one pass: a ray's samples are at most the
/// grid box's diagonal `grid_diagonal` over the step, plus each segment's in point and its last
/// sample, each with one interval's compositing.
pub fn fits_one_pass(ctx: &GpuContext, set: &MarchSettings, grid_diagonal: f64) -> bool {
    if ctx.loop_iteration_limit().is_none() {
        return true;
    }
    let segments = 2.0 * (super::MAX_SEGMENTS as f64 + 1.0);
    let samples = (grid_diagonal / set.step).ceil() + segments;
    let loops = samples * (1 + interval_loops(set)) as f64 + stop_interval_loops(set) as f64;
    set.step > 0.0 && loops <= CHUNK_LOOP_BUDGET as f64
}

/// What a frame dispatches, band by band.
pub(super) struct Dispatch<'a> {
    pub model: &'a GpuModel,
    pub faces: &'a GpuFaces,
    pub buffers: &'a FrameBuffers,
    /// Pass 1 (`None`: the voxelized method has none).
    pub intersect: Option<&'a wgpu::ComputePipeline>,
    /// `segment_fields`, after pass 1, where the march variant reads the field there.
    pub fields: Option<&'a wgpu::ComputePipeline>,
    pub march: &'a wgpu::ComputePipeline,
    pub grid: &'a wgpu::BindGroup,
    /// The frame's parameters; each band sets its first tile and pixel.
    pub params: MarchParams,
    /// Every ray ends in one chunk: no paused count to read back.
    pub single_chunk: bool,
    /// The march keeps no state between chunks (`march_grid_pixels`): nothing to clear.
    pub stateless: bool,
    /// The ascending active tiles (entries after the tile lists in `tile_patches`).
    pub active_tiles: &'a [u32],
    /// Where the active tiles start in `tile_patches`.
    pub active_at: u32,
    pub tiles_x: u32,
}

impl Dispatch<'_> {
    /// Every band of an image `width` x `height`, calling `progress` with the done fraction after
    /// each.
    pub fn run(
        &self,
        ctx: &GpuContext,
        (width, height): (u32, u32),
        timer: &mut FrameTimer,
        progress: &mut dyn FnMut(f32),
    ) -> Result<(), GpuError> {
        let mut row = 0;
        while row < height {
            let rows = BAND_ROWS.min(height - row);
            // This band's active tiles: those of its tile rows.
            let tile_row = |r: u32| r / isovox_core::raycast::TILE * self.tiles_x;
            let first = self.active_tiles.partition_point(|&t| t < tile_row(row));
            let count = (self
                .active_tiles
                .partition_point(|&t| t < tile_row(row + rows + 15))
                - first) as u32;
            if count > 0 {
                let band = MarchParams {
                    band_first_tile: self.active_at + first as u32,
                    band_first_pixel: row * width,
                    ..self.params
                };
                self.band(ctx, &band, count, timer)?;
            }
            row += rows;
            progress(row as f32 / height as f32);
        }
        Ok(())
    }

    /// One band of `count` active tiles: submissions until no ray paused in the last one.
    fn band(
        &self,
        ctx: &GpuContext,
        band: &MarchParams,
        count: u32,
        timer: &mut FrameTimer,
    ) -> Result<(), GpuError> {
        let per_submit = if self.single_chunk {
            1
        } else {
            CHUNKS_PER_SUBMIT
        };
        let mut first_submit = true;
        loop {
            // The first submission of a band marches one chunk (most rays end in it), later ones
            // `per_submit`.
            let chunks = if first_submit { 1 } else { per_submit };
            ctx.scoped("ray-casting a band", || {
                self.submit(ctx, band, count, first_submit, chunks, timer)
            })?;
            first_submit = false;
            if self.single_chunk {
                ctx.wait("ray-casting")?;
                return Ok(());
            }
            let left = ctx.read_buffer(&self.buffers.active, "the paused ray count")?;
            if u32::from_le_bytes([left[0], left[1], left[2], left[3]]) == 0 {
                return Ok(());
            }
        }
    }

    /// One submission: on a band's first, pass 1 and `segment_fields`; then `chunks` march
    /// chunks, the paused count cleared before the last.
    fn submit(
        &self,
        ctx: &GpuContext,
        band: &MarchParams,
        count: u32,
        first_submit: bool,
        chunks: u32,
        timer: &mut FrameTimer,
    ) {
        let intersect = self.intersect.filter(|_| first_submit);
        let fields = self.fields.filter(|_| intersect.is_some());
        let ends = [
            intersect.map(|_| Phase::Intersections),
            fields.map(|_| Phase::BoundaryFields),
            Some(Phase::March),
        ];
        let ends: Vec<Phase> = ends.into_iter().flatten().collect();
        let mut stamps = timer.submission(&ends);
        ctx.queue
            .write_buffer(&self.buffers.march, 0, bytemuck::bytes_of(band));
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        if first_submit && !self.stateless {
            // The band's fresh rays: a zero state is a ray at its first sample. (The per-image
            // buffers are new, so zero: wgpu clears new buffers.)
            enc.clear_buffer(&self.buffers.march_state, 0, None);
        }
        let mut first_pass = true;
        // Pass 1, then `segment_fields` after it (wgpu orders the two passes' buffer accesses).
        for pipeline in [intersect, fields].into_iter().flatten() {
            let mut pass = enc.begin_compute_pass(&stamps.pass(first_pass, true));
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &self.model.bind_group, &[]);
            pass.set_bind_group(1, &self.buffers.bind_group, &[]);
            pass.set_bind_group(2, &self.faces.bind_group, &[]);
            pass.dispatch_workgroups(count, 1, 1);
            first_pass = false;
        }
        for c in 0..chunks {
            if c + 1 == chunks && !self.single_chunk {
                enc.clear_buffer(&self.buffers.active, 0, None);
            }
            let mut pass = enc.begin_compute_pass(&stamps.pass(first_pass, c + 1 == chunks));
            pass.set_bind_group(0, &self.model.bind_group, &[]);
            pass.set_bind_group(1, &self.buffers.bind_group, &[]);
            pass.set_bind_group(2, &self.faces.bind_group, &[]);
            pass.set_pipeline(self.march);
            pass.set_bind_group(3, self.grid, &[]);
            pass.dispatch_workgroups(count, 1, 1);
            first_pass = false;
        }
        ctx.queue.submit([enc.finish()]);
    }
}
