//! The compute-shader voxelizer (`shaders/voxelize.wgsl`) and the grid's mip chain
//! (`shaders/mip.wgsl`).
//!
//! The grid holds field values, not colours (post-classification): changing the transfer function
//! never re-voxelizes. It is written into an `Rg32Float` 3D texture, premultiplied
//! `(rho * valid, valid)`, in z-slabs (bounded dispatches, progress between them). Sizes past
//! `max_texture_dimension_3d` or the memory budget are errors before anything is allocated.

use crate::device::{GpuContext, GpuError};
use crate::model::{GpuModel, uniform_entry};
use bytemuck::{Pod, Zeroable};
use isovox_core::voxel::{GridSpec, VoxelNewton, VoxelStats};
use wgpu::util::DeviceExt;

pub use crate::grid_cache::{GridCache, VoxelSource};

/// Format of the grid texture.
pub const GRID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
/// Voxels per dispatch (about): bounds a dispatch's time (watchdogs) and paces progress reports.
const VOXELS_PER_SLAB: u64 = 1 << 20;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct VoxelParams {
    grid_min: [f32; 4],
    spacing: [f32; 4],
    res: [u32; 4],
    newton: [u32; 4],
    tol: [f32; 4],
    seed_res: [u32; 4],
}
const _: () = assert!(size_of::<VoxelParams>() == 96);

/// Workgroups for `n` invocations of 64, as a 2D dispatch within the 65535 limit per dimension.
fn dispatch_2d(n: u32) -> (u32, u32) {
    let groups = n.div_ceil(64).max(1);
    let x = groups.min(65535);
    (x, groups.div_ceil(x))
}

/// What to build.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VoxelizeOptions {
    pub newton: VoxelNewton,
    /// Mip levels including level 0 (`None`: the full chain). Only the levels a scene's camera
    /// can select need to be built.
    pub levels: Option<u32>,
    /// Memory budget for the grid in bytes (`None`: [`default_memory_budget`]).
    pub memory_budget: Option<u64>,
}

/// The memory a grid may take: `ISOVOX_GPU_MEMORY` (bytes) if set; on a CPU adapter (lavapipe,
/// whose "GPU memory" is system memory) half the available system memory; else 4 GiB, the
/// smallest card isovox targets.
pub fn default_memory_budget(ctx: &GpuContext) -> u64 {
    if let Some(v) = std::env::var("ISOVOX_GPU_MEMORY")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return v;
    }
    if ctx.info.device_type == wgpu::DeviceType::Cpu
        && let Some(avail) = mem_available()
    {
        return avail / 2;
    }
    4 << 30
}

fn mem_available() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A voxelized grid on the GPU.
#[derive(Debug)]
pub struct VoxelGrid {
    pub spec: GridSpec,
    pub levels: u32,
    pub texture: wgpu::Texture,
    /// All levels.
    pub view: wgpu::TextureView,
    pub stats: VoxelStats,
    pub bytes: u64,
    /// Wall time of voxelization + mips, seconds.
    pub seconds: f64,
}

/// The voxelization and mip pipelines. Long-lived: create once per device.
#[derive(Debug)]
pub struct Voxelizer {
    seed: wgpu::ComputePipeline,
    voxelize: wgpu::ComputePipeline,
    voxel_layout: wgpu::BindGroupLayout,
    mip: wgpu::ComputePipeline,
    mip_layout: wgpu::BindGroupLayout,
}

fn rw_storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: false },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn storage_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format: GRID_FORMAT,
            view_dimension: wgpu::TextureViewDimension::D3,
        },
        count: None,
    }
}

impl Voxelizer {
    pub fn new(ctx: &GpuContext, model: &GpuModel) -> Result<Self, GpuError> {
        let dev = &ctx.device;
        let vmod = ctx.shader("voxelize")?;
        let constants = model.constants();
        let mmod = ctx.shader("mip")?;
        ctx.scoped("creating the voxelizer pipelines", || {
            let voxel_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("voxelize"),
                entries: &[
                    uniform_entry(0),
                    storage_texture_entry(1),
                    rw_storage_entry(2),
                    rw_storage_entry(3),
                ],
            });
            let vpl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("voxelize"),
                bind_group_layouts: &[Some(&model.layout), Some(&voxel_layout)],
                immediate_size: 0,
            });
            let entry = |name: &str| {
                dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(name),
                    layout: Some(&vpl),
                    module: &vmod,
                    entry_point: Some(name),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            };
            let seed = entry("seed_pass");
            let voxelize = entry("voxelize_voxels");
            let mip_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mip"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: wgpu::ShaderStages::COMPUTE,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D3,
                            multisampled: false,
                        },
                        count: None,
                    },
                    storage_texture_entry(1),
                ],
            });
            let mpl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("mip"),
                bind_group_layouts: &[Some(&mip_layout)],
                immediate_size: 0,
            });
            let mip = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("downsample"),
                layout: Some(&mpl),
                module: &mmod,
                entry_point: Some("downsample"),
                compilation_options: Default::default(),
                cache: None,
            });
            Self {
                seed,
                voxelize,
                voxel_layout,
                mip,
                mip_layout,
            }
        })
    }

    /// [`Voxelizer::check`] for the levels and budget of `opts` (all mip levels and
    /// [`default_memory_budget`] by default): the levels and bytes the grid will have.
    pub fn check_request(
        ctx: &GpuContext,
        spec: &GridSpec,
        opts: &VoxelizeOptions,
    ) -> Result<(u32, u64), GpuError> {
        let full = spec.full_mip_count();
        let levels = opts.levels.unwrap_or(full).clamp(1, full);
        let budget = opts
            .memory_budget
            .unwrap_or_else(|| default_memory_budget(ctx));
        Ok((levels, Self::check(ctx, spec, levels, budget)?))
    }

    /// Checks a grid request against the device limits and the memory budget, before allocating.
    pub fn check(
        ctx: &GpuContext,
        spec: &GridSpec,
        levels: u32,
        budget: u64,
    ) -> Result<u64, GpuError> {
        let max = ctx.limits.max_texture_dimension_3d;
        for (axis, &r) in spec.res.iter().enumerate() {
            if r == 0 {
                return Err(GpuError::Limit {
                    what: format!(
                        "a voxel grid of {}x{}x{} (axis {axis} is empty)",
                        spec.res[0], spec.res[1], spec.res[2]
                    ),
                    needed: 0,
                    limit: 1,
                    limit_name: "at least 1 voxel per axis",
                });
            }
        }
        // The longest axis, so that the message names the worst one.
        let longest = spec.res.iter().copied().max().unwrap_or(0);
        if longest > max {
            return Err(GpuError::Limit {
                what: format!(
                    "a voxel grid of {}x{}x{}",
                    spec.res[0], spec.res[1], spec.res[2]
                ),
                needed: longest as u64,
                limit: max as u64,
                limit_name: "max_texture_dimension_3d",
            });
        }
        let bytes = spec.bytes(levels);
        if bytes > budget {
            return Err(GpuError::Limit {
                what: format!(
                    "a voxel grid of {}x{}x{} with {levels} level(s)",
                    spec.res[0], spec.res[1], spec.res[2]
                ),
                needed: bytes,
                limit: budget,
                limit_name: "memory budget (ISOVOX_GPU_MEMORY)",
            });
        }
        Ok(bytes)
    }

    fn allocate(ctx: &GpuContext, spec: &GridSpec, levels: u32) -> Result<wgpu::Texture, GpuError> {
        let [nx, ny, nz] = spec.res;
        ctx.scoped("allocating the voxel grid", || {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("voxel grid"),
                size: wgpu::Extent3d {
                    width: nx,
                    height: ny,
                    depth_or_array_layers: nz,
                },
                mip_level_count: levels,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format: GRID_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        })
    }

    /// Levels 1.. of `texture` from level 0 (`shaders/mip.wgsl`, the twin of
    /// `isovox_core::voxel::downsample`).
    fn build_mips(
        &self,
        ctx: &GpuContext,
        texture: &wgpu::Texture,
        spec: &GridSpec,
        levels: u32,
    ) -> Result<(), GpuError> {
        let dev = &ctx.device;
        let level_view = |l: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                base_mip_level: l,
                mip_level_count: Some(1),
                ..Default::default()
            })
        };
        for l in 1..levels {
            let (src, dst) = (level_view(l - 1), level_view(l));
            let r = spec.level_res(l);
            ctx.scoped("building a mip level", || {
                let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("mip"),
                    layout: &self.mip_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&src),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&dst),
                        },
                    ],
                });
                let mut enc = dev.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&self.mip);
                    pass.set_bind_group(0, &bg, &[]);
                    pass.dispatch_workgroups(r[0].div_ceil(4), r[1].div_ceil(4), r[2].div_ceil(4));
                }
                ctx.queue.submit([enc.finish()]);
            })?;
        }
        Ok(())
    }

    /// A grid from the CPU twin's level 0 ([`isovox_core::voxel::voxelize_cpu`], the same
    /// algorithm in f64): uploaded, then its mips built on the device. On a CPU adapter
    /// (lavapipe) the multi-threaded twin is the faster voxelizer; see [`VoxelSource`].
    pub fn upload(
        &self,
        ctx: &GpuContext,
        cpu: &isovox_core::voxel::CpuGrid,
        opts: &VoxelizeOptions,
        seconds_so_far: f64,
    ) -> Result<VoxelGrid, GpuError> {
        let start = std::time::Instant::now();
        let spec = &cpu.spec;
        let (levels, bytes) = Self::check_request(ctx, spec, opts)?;
        if cpu.data.len() as u64 != spec.voxel_count() {
            return Err(GpuError::Internal {
                what: "uploading a voxel grid".into(),
                message: format!(
                    "{} voxels for a grid of {}",
                    cpu.data.len(),
                    spec.voxel_count()
                ),
            });
        }
        let texture = Self::allocate(ctx, spec, levels)?;
        let [nx, ny, nz] = spec.res;
        ctx.scoped("uploading the voxel grid", || {
            ctx.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(&cpu.data),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(nx * 8),
                    rows_per_image: Some(ny),
                },
                wgpu::Extent3d {
                    width: nx,
                    height: ny,
                    depth_or_array_layers: nz,
                },
            );
        })?;
        self.build_mips(ctx, &texture, spec, levels)?;
        ctx.wait("uploading the voxel grid")?;
        let view = texture.create_view(&Default::default());
        Ok(VoxelGrid {
            spec: *spec,
            levels,
            texture,
            view,
            stats: cpu.stats,
            bytes,
            seconds: seconds_so_far + start.elapsed().as_secs_f64(),
        })
    }

    /// Voxelizes `model` into a new grid; `progress` gets the done fraction after every slab.
    pub fn voxelize(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        spec: &GridSpec,
        opts: &VoxelizeOptions,
        progress: &mut dyn FnMut(f32),
    ) -> Result<VoxelGrid, GpuError> {
        let start = std::time::Instant::now();
        let (levels, bytes) = Self::check_request(ctx, spec, opts)?;
        let dev = &ctx.device;
        let texture = Self::allocate(ctx, spec, levels)?;
        let level_view = |l: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                base_mip_level: l,
                mip_level_count: Some(1),
                ..Default::default()
            })
        };
        let stats_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("voxel stats"),
            size: 32,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let origin = model.packed.origin;
        let tol = (opts.newton.rel_tol * model.packed.info.scale[0] as f64) as f32;
        let level0 = level_view(0);
        let coarse = spec.seed_grid();
        let seeds_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("voxel seeds"),
            size: coarse.voxel_count() * 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let mut stats = VoxelStats::default();
        // Pass 1 (coarse seeds), then pass 2 (the grid), each in z-slabs of about
        // VOXELS_PER_SLAB voxels; progress counts both (the seed pass is 1/64 of the voxels).
        let total = (coarse.voxel_count() + spec.voxel_count()) as f32;
        let mut done = 0u64;
        for (pass, grid_spec) in [(&self.seed, coarse), (&self.voxelize, *spec)] {
            let [nx, ny, nz] = grid_spec.res;
            let lo = grid_spec.bbox.min - origin;
            let sp = grid_spec.spacing();
            let slab_depth =
                (VOXELS_PER_SLAB / (nx as u64 * ny as u64).max(1)).clamp(1, nz as u64) as u32;
            let is_grid = std::ptr::eq(pass, &self.voxelize);
            let mut z0 = 0;
            while z0 < nz {
                let depth = slab_depth.min(nz - z0);
                let count = nx * ny * depth;
                let sr = spec.seed_res();
                let params = VoxelParams {
                    grid_min: [lo.x as f32, lo.y as f32, lo.z as f32, 0.0],
                    spacing: [sp.x as f32, sp.y as f32, sp.z as f32, 0.0],
                    res: [nx, ny, nz, z0],
                    newton: [opts.newton.max_iters, opts.newton.max_halvings, count, 0],
                    tol: [tol, grid_spec.boundary_layer_reach() as f32, 0.0, 0.0],
                    seed_res: [sr[0], sr[1], sr[2], 0],
                };
                ctx.scoped("voxelizing", || {
                    ctx.queue.write_buffer(&stats_buf, 0, &[0u8; 32]);
                    let ub = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("voxel params"),
                        contents: bytemuck::bytes_of(&params),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                    let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("voxelize"),
                        layout: &self.voxel_layout,
                        entries: &[
                            wgpu::BindGroupEntry {
                                binding: 0,
                                resource: ub.as_entire_binding(),
                            },
                            wgpu::BindGroupEntry {
                                binding: 1,
                                resource: wgpu::BindingResource::TextureView(&level0),
                            },
                            wgpu::BindGroupEntry {
                                binding: 2,
                                resource: stats_buf.as_entire_binding(),
                            },
                            wgpu::BindGroupEntry {
                                binding: 3,
                                resource: seeds_buf.as_entire_binding(),
                            },
                        ],
                    });
                    let mut enc = dev.create_command_encoder(&Default::default());
                    {
                        let mut cpass = enc.begin_compute_pass(&Default::default());
                        cpass.set_pipeline(pass);
                        cpass.set_bind_group(0, &model.bind_group, &[]);
                        cpass.set_bind_group(1, &bg, &[]);
                        let (gx, gy) = dispatch_2d(count);
                        cpass.dispatch_workgroups(gx, gy, 1);
                    }
                    ctx.queue.submit([enc.finish()]);
                })?;
                if is_grid {
                    let raw = ctx.read_buffer(&stats_buf, "voxel statistics")?;
                    let s: &[u32] = bytemuck::cast_slice(&raw);
                    stats.merge(&VoxelStats {
                        voxels: count as u64,
                        valid: s[2] as u64,
                        iterations: s[0] as u64,
                        max_iterations: s[1],
                        failed: s[3] as u64,
                        runs: s[4] as u64,
                        boundary_layer: s[5] as u64,
                    });
                } else {
                    ctx.wait("locating the voxel seeds")?;
                }
                z0 += depth;
                done += count as u64;
                progress(done as f32 / total);
            }
        }
        self.build_mips(ctx, &texture, spec, levels)?;
        ctx.wait("voxelizing")?;
        let view = texture.create_view(&Default::default());
        Ok(VoxelGrid {
            spec: *spec,
            levels,
            texture,
            view,
            stats,
            bytes,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

impl VoxelGrid {
    /// Reads mip level `level` back: `(rho * valid, valid)` per voxel, x fastest.
    pub fn read_level(&self, ctx: &GpuContext, level: u32) -> Result<Vec<[f32; 2]>, GpuError> {
        let [nx, ny, nz] = self.spec.level_res(level);
        let row = nx as u64 * 8;
        let padded = row.div_ceil(256) * 256;
        let buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid readback"),
            size: padded * ny as u64 * nz as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        ctx.scoped("copying the voxel grid", || {
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: level,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buf,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded as u32),
                        rows_per_image: Some(ny),
                    },
                },
                wgpu::Extent3d {
                    width: nx,
                    height: ny,
                    depth_or_array_layers: nz,
                },
            );
            ctx.queue.submit([enc.finish()]);
        })?;
        let bytes = ctx.read_buffer(&buf, "the voxel grid")?;
        let mut out = Vec::with_capacity((nx * ny * nz) as usize);
        for r in 0..(ny * nz) as usize {
            let s = &bytes[r * padded as usize..r * padded as usize + row as usize];
            out.extend_from_slice(bytemuck::cast_slice::<u8, [f32; 2]>(s));
        }
        Ok(out)
    }

    /// The sampler the ray-caster uses on this grid: trilinear where `FLOAT32_FILTERABLE` is
    /// available (else nearest, and the grid sampling in WGSL interpolates by hand from eight
    /// texel loads: `GRID_FILTERABLE = false`), clamp-to-border with a transparent (= invalid)
    /// border where available (else clamp-to-edge; the ray-caster treats coordinates outside the
    /// grid as invalid in either case).
    pub fn sampler(ctx: &GpuContext) -> wgpu::Sampler {
        let f = ctx.features;
        let filter = if f.float32_filterable {
            wgpu::FilterMode::Linear
        } else {
            wgpu::FilterMode::Nearest
        };
        let mode = if f.clamp_to_border {
            wgpu::AddressMode::ClampToBorder
        } else {
            wgpu::AddressMode::ClampToEdge
        };
        ctx.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("voxel grid"),
            address_mode_u: mode,
            address_mode_v: mode,
            address_mode_w: mode,
            mag_filter: filter,
            min_filter: filter,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            border_color: f
                .clamp_to_border
                .then_some(wgpu::SamplerBorderColor::TransparentBlack),
            ..Default::default()
        })
    }
}

impl VoxelGrid {
    /// Samples the grid at texture coordinates `(x, y, z, level)` with [`VoxelGrid::sampler`]
    /// (`shaders/grid_probe.wgsl`): premultiplied `(rho * valid, valid)` per query. For tests and
    /// point queries; the ray-caster samples in its own kernels.
    pub fn sample(&self, ctx: &GpuContext, at: &[[f32; 4]]) -> Result<Vec<[f32; 2]>, GpuError> {
        let dev = &ctx.device;
        let module = ctx.shader("grid_probe")?;
        let filterable = ctx.features.float32_filterable;
        let sampler = Self::sampler(ctx);
        let out_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid samples"),
            size: (at.len().max(1) * 16) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let grid_entries = grid_layout_entries(filterable);
        ctx.scoped("sampling the voxel grid", || {
            let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("grid probe"),
                entries: &[
                    grid_entries[0],
                    grid_entries[1],
                    crate::model::storage_entry(2, true),
                    crate::model::storage_entry(3, false),
                ],
            });
            let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("grid probe"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("sample_grid"),
                layout: Some(&pl),
                module: &module,
                entry_point: Some("sample_grid"),
                compilation_options: Default::default(),
                cache: None,
            });
            let q: &[[f32; 4]] = if at.is_empty() { &[[0.0; 4]] } else { at };
            let qb = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("grid queries"),
                contents: bytemuck::cast_slice(q),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("grid probe"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&self.view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(&sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: qb.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: out_buf.as_entire_binding(),
                    },
                ],
            });
            let mut enc = dev.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups((q.len() as u32).div_ceil(64), 1, 1);
            }
            ctx.queue.submit([enc.finish()]);
        })?;
        let bytes = ctx.read_buffer(&out_buf, "the grid samples")?;
        let v: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        Ok(v[..at.len()].iter().map(|s| [s[0], s[1]]).collect())
    }
}

/// Bindings 0 and 1 of every layout that samples the grid: the 3D texture (filterable where
/// `FLOAT32_FILTERABLE` is on) and its sampler ([`VoxelGrid::sampler`]).
pub fn grid_layout_entries(filterable: bool) -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable },
                view_dimension: wgpu::TextureViewDimension::D3,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Sampler(if filterable {
                wgpu::SamplerBindingType::Filtering
            } else {
                wgpu::SamplerBindingType::NonFiltering
            }),
            count: None,
        },
    ]
}
