//! The resources of a frame (its buffers and bind group) and those the ray-caster keeps between
//! frames: the voxel grid's binding, the direct method's placeholder grid, the pre-integrated
//! table and the field's bounds per brick.

use super::params::{
    GpuSegment, GridParams, MARCH_STATE_BYTES, MarchParams, SegmentInfo, ViewParams,
};
use super::{BAND_ROWS, GRID_VALID, MAX_SEGMENTS, Raycaster, TF_ENTRIES};
use crate::device::{GpuContext, GpuError};
use crate::model::GpuModel;
use isovox_core::preintegration::PreIntegrated;
use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::TransferFunction;
use wgpu::util::DeviceExt;

/// A pre-integrated table on the device (`pre_texels` in raycast.wgsl): rows 0 to n - 1 hold
/// the entries, `[front][back]` at texel (back, front); from row n on the axis pieces, n a
/// row. Texels, not a storage buffer: on lavapipe a texel fetch gathers the eight lanes at once
/// where a storage read loads lane by lane, and the table's reads are most of what an interval
/// costs.
#[derive(Clone, Debug)]
pub(super) struct PreTable {
    pub table: std::sync::Arc<PreIntegrated>,
    pub texels: wgpu::TextureView,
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

/// A frame's buffers and its bind group (group 1).
pub(super) struct FrameBuffers {
    pub march: wgpu::Buffer,
    pub bind_group: wgpu::BindGroup,
    pub colors: wgpu::Buffer,
    pub stats: wgpu::Buffer,
    pub seg_info: wgpu::Buffer,
    pub march_state: wgpu::Buffer,
    pub active: wgpu::Buffer,
}

/// What a frame's bind group holds besides its parameters: the tile lists, the pre-integrated
/// table's texels and the background the pixels outside the active tiles keep.
pub(super) struct FrameInputs<'a> {
    pub view: &'a ViewParams,
    pub march: &'a MarchParams,
    pub tile_ranges: &'a [[u32; 2]],
    /// The per-tile patch lists, the active tiles, the blocks' criteria, then the empty bricks
    /// (one binding: lavapipe has 16 storage buffers per stage).
    pub tile_list: &'a [u32],
    pub pre_texels: &'a wgpu::TextureView,
    pub table: &'a [[f32; 4]],
    pub background: [f32; 4],
}

/// Segments and march states are kept per band (pass 1 and the march of one band run before the
/// next band's pass 1): the bytes of a band's segment list.
fn band_pixels(view: &View) -> u64 {
    view.width as u64 * BAND_ROWS.min(view.height) as u64
}

fn segment_bytes(view: &View) -> u64 {
    band_pixels(view) * MAX_SEGMENTS as u64 * size_of::<GpuSegment>() as u64
}

/// Refuses a frame whose band segment list or colour buffer passes the device's storage
/// binding limit.
pub(super) fn check_buffer_limits(ctx: &GpuContext, view: &View) -> Result<(), GpuError> {
    let (w, h) = (view.width, view.height);
    let n = (w as u64) * (h as u64);
    let limit = ctx.limits.max_storage_buffer_binding_size;
    for (what, needed) in [
        (
            format!("the segment list of a {w}-pixel-wide band"),
            segment_bytes(view),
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
    Ok(())
}

/// The transfer function's 1D table as a texture (`tf_texels`): every supersampling sub-step
/// reads it.
fn tf_texture(ctx: &GpuContext, table: &[[f32; 4]]) -> wgpu::TextureView {
    let texture = ctx.device.create_texture_with_data(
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
        bytemuck::cast_slice(table),
    );
    texture.create_view(&Default::default())
}

impl Raycaster {
    /// The buffers of a frame of `view` and its bind group; the colours start as the background
    /// (pixels outside the active tiles keep it).
    pub(super) fn frame_buffers(
        &self,
        ctx: &GpuContext,
        view: &View,
        inputs: &FrameInputs,
    ) -> Result<FrameBuffers, GpuError> {
        let dev = &ctx.device;
        let n = (view.width as u64) * (view.height as u64);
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
        let storage = |label: &str, data: &[u8]| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: data,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let uniform = |label: &str, data: &[u8]| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: data,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        ctx.scoped("ray-casting", || {
            let view_buf = uniform("view", bytemuck::bytes_of(inputs.view));
            let march = uniform("march", bytemuck::bytes_of(inputs.march));
            let segments = out("segments", segment_bytes(view));
            let seg_info = out("segment info", n * size_of::<SegmentInfo>() as u64);
            let tf_texels = tf_texture(ctx, inputs.table);
            let colors = out("colors", n * 16);
            let stats = out("ray stats", n * 16);
            let march_state = out("march state", band_pixels(view) * MARCH_STATE_BYTES);
            let active = out("active rays", 16);
            let tile_ranges = storage("tile ranges", bytemuck::cast_slice(inputs.tile_ranges));
            let tile_patches = storage("tile patches", bytemuck::cast_slice(inputs.tile_list));
            ctx.queue.write_buffer(
                &colors,
                0,
                bytemuck::cast_slice(&vec![inputs.background; n as usize]),
            );
            fn buffer(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
                wgpu::BindGroupEntry {
                    binding,
                    resource: b.as_entire_binding(),
                }
            }
            fn texture(binding: u32, v: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
                wgpu::BindGroupEntry {
                    binding,
                    resource: wgpu::BindingResource::TextureView(v),
                }
            }
            let bind_group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("frame"),
                layout: &self.frame_layout,
                entries: &[
                    buffer(0, &view_buf),
                    buffer(1, &march),
                    buffer(2, &segments),
                    buffer(3, &seg_info),
                    texture(4, inputs.pre_texels),
                    buffer(5, &colors),
                    buffer(6, &stats),
                    buffer(7, &tile_ranges),
                    buffer(8, &tile_patches),
                    buffer(9, &march_state),
                    buffer(10, &active),
                    texture(11, &tf_texels),
                ],
            });
            FrameBuffers {
                march,
                bind_group,
                colors,
                stats,
                seg_info,
                march_state,
                active,
            }
        })
    }

    /// The bind group of `grid` (group 3) for `model`'s coordinates.
    pub(super) fn grid_bind_group(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        grid: &crate::voxelize::VoxelGrid,
    ) -> Result<wgpu::BindGroup, GpuError> {
        let params = GridParams::new(model, grid);
        ctx.scoped("binding the voxel grid", || {
            grid_group(ctx, &self.grid_layout, &grid.view, &params, "grid")
        })
    }

    /// The pre-integrated table where the settings ask for it (linear interpolation), the last
    /// one if it was built for the same inputs.
    pub(super) fn pre_integrated_table(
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
    pub(super) fn empty_bricks(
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
pub(super) fn placeholder_grid(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::BindGroup {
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

impl GridParams {
    /// `grid` in `model`'s coordinates (at most 16 mip levels).
    fn new(model: &GpuModel, grid: &crate::voxelize::VoxelGrid) -> Self {
        let o = model.packed.origin;
        let lo = grid.spec.bbox.min - o;
        let size = grid.spec.bbox.size();
        let mut voxel_diagonals = [[0.0f32; 4]; 4];
        for l in 0..grid.levels.min(16) {
            voxel_diagonals[(l / 4) as usize][(l % 4) as usize] =
                grid.spec.voxel_diagonal(l) as f32;
        }
        GridParams {
            grid_min: [lo.x as f32, lo.y as f32, lo.z as f32],
            grid_size: [size.x as f32, size.y as f32, size.z as f32],
            levels: grid.levels.min(16) as f32,
            voxel_diagonals,
            dims: grid.spec.res.map(|r| r as f32),
            valid_min: GRID_VALID,
            ..Default::default()
        }
    }
}
