//! The voxel grids a renderer keeps between frames ([`GridCache`]) and which voxelizer fills
//! them ([`VoxelSource`]).

use crate::device::{GpuContext, GpuError};
use crate::model::GpuModel;
use crate::voxelize::{VoxelGrid, VoxelizeOptions, Voxelizer};
use isovox_core::voxel::GridSpec;

/// The grids a renderer keeps between frames: rebuilt only when a grid itself changes (its
/// resolution or box, or more mip levels are needed), never for a new transfer function or
/// camera (post-classification: the grid holds field values). At most one grid of each kind,
/// with the boundary layer and without ([`Method::takes_boundary_layer`](isovox_core::scene::Method::takes_boundary_layer)),
/// so that a run over all methods builds each kind once.
#[derive(Debug, Default)]
pub struct GridCache {
    grids: Vec<VoxelGrid>,
    /// Voxelizations run so far.
    pub builds: u32,
    /// Which voxelizer fills level 0.
    pub source: VoxelSource,
}

/// Which implementation of the voxelizer fills a grid's level 0. Both run the same algorithm
/// (coarse seed pass, then per-voxel Newton; `shaders/voxelize.wgsl` and
/// `isovox_core::voxel::voxelize_cpu` mirror each other and a test holds them together).
#[derive(Clone, Debug, Default)]
pub enum VoxelSource {
    /// The compute shader (the right place on a real GPU).
    #[default]
    Gpu,
    /// The f64 CPU twin on `threads` threads, uploaded. On lavapipe it is faster than the
    /// compute shader, whose work runs on the same CPU cores in f32 SIMD lanes.
    CpuTwin {
        model: std::sync::Arc<isovox_core::Model>,
        threads: usize,
    },
}

impl VoxelSource {
    /// The CPU twin where the adapter is a CPU (lavapipe, WARP), the compute shader elsewhere.
    pub fn auto(ctx: &GpuContext, model: std::sync::Arc<isovox_core::Model>) -> Self {
        if ctx.info.device_type == wgpu::DeviceType::Cpu {
            let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
            Self::CpuTwin { model, threads }
        } else {
            Self::Gpu
        }
    }
    /// Builds a grid for `spec` with this voxelizer.
    pub fn build(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        voxelizer: &Voxelizer,
        spec: &GridSpec,
        opts: &VoxelizeOptions,
        progress: &mut dyn FnMut(f32),
    ) -> Result<VoxelGrid, GpuError> {
        match self {
            Self::Gpu => voxelizer.voxelize(ctx, model, spec, opts, progress),
            Self::CpuTwin { model: m, threads } => {
                // The limits before the CPU grid is allocated (`upload` checks them too late
                // for a grid of 100000^3).
                Voxelizer::check_request(ctx, spec, opts)?;
                let start = std::time::Instant::now();
                progress(0.0);
                let cpu = isovox_core::voxel::voxelize_cpu(m, spec, &opts.newton, *threads);
                progress(1.0);
                voxelizer.upload(ctx, &cpu, opts, start.elapsed().as_secs_f64())
            }
        }
    }
    /// A short description for reports.
    pub fn describe(&self) -> String {
        match self {
            Self::Gpu => "compute shader".into(),
            Self::CpuTwin { threads, .. } => format!("CPU twin, {threads} threads, uploaded"),
        }
    }
}

impl GridCache {
    /// An empty cache whose grids `source` builds.
    pub fn with_source(source: VoxelSource) -> Self {
        Self {
            grids: Vec::new(),
            builds: 0,
            source,
        }
    }

    /// The grid for `spec` with at least `levels` mip levels, voxelizing only if needed.
    pub fn get(
        &mut self,
        ctx: &GpuContext,
        model: &GpuModel,
        voxelizer: &Voxelizer,
        spec: &GridSpec,
        levels: u32,
        progress: &mut dyn FnMut(f32),
    ) -> Result<&VoxelGrid, GpuError> {
        self.find_or_build(ctx, model, voxelizer, spec, levels, false, progress)
    }

    /// [`Self::get`] for a grid with exactly `levels` mip levels (at most the full chain): the
    /// hierarchy samples every level its grid has, so one with more levels is another image.
    pub fn get_exact(
        &mut self,
        ctx: &GpuContext,
        model: &GpuModel,
        voxelizer: &Voxelizer,
        spec: &GridSpec,
        levels: u32,
        progress: &mut dyn FnMut(f32),
    ) -> Result<&VoxelGrid, GpuError> {
        self.find_or_build(ctx, model, voxelizer, spec, levels, true, progress)
    }

    fn find_or_build(
        &mut self,
        ctx: &GpuContext,
        model: &GpuModel,
        voxelizer: &Voxelizer,
        spec: &GridSpec,
        levels: u32,
        exact: bool,
        progress: &mut dyn FnMut(f32),
    ) -> Result<&VoxelGrid, GpuError> {
        let wanted = levels.min(spec.full_mip_count());
        let fits = |g: &VoxelGrid| {
            g.spec == *spec && (g.levels == wanted || (!exact && g.levels >= wanted))
        };
        let index = match self.grids.iter().position(fits) {
            Some(i) => i,
            None => {
                // The grid of the same kind goes first (its memory before the new one's).
                self.grids
                    .retain(|g| g.spec.boundary_layer != spec.boundary_layer);
                let opts = VoxelizeOptions {
                    levels: Some(levels),
                    ..Default::default()
                };
                let grid = self
                    .source
                    .build(ctx, model, voxelizer, spec, &opts, progress)?;
                self.builds += 1;
                self.grids.push(grid);
                self.grids.len() - 1
            }
        };
        Ok(&self.grids[index])
    }

    /// Drops the grids (a new model).
    pub fn clear(&mut self) {
        self.grids.clear();
    }
}
