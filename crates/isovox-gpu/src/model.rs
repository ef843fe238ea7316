//! The model on the GPU: the packed block table, knots, control values and element bounds in
//! storage buffers, bound as group 0 by every spline kernel (`shaders/model.wgsl`).

use crate::device::{GpuContext, GpuError};
use isovox_core::Model;
use isovox_core::gpu_types::PackedModel;
use wgpu::util::DeviceExt;

/// Bind-group layout entry helpers shared by the kernels.
pub(crate) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The layout of group 0 (`shaders/model.wgsl`).
pub fn model_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    // Fragment visibility too: the later ray-casting passes read the model from fragment shaders.
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("model"),
        entries: &[
            uniform_entry(0),
            storage_entry(1, true),
            storage_entry(2, true),
            storage_entry(3, true),
            storage_entry(4, true),
        ],
    })
}

/// A model uploaded to the GPU.
#[derive(Debug)]
pub struct GpuModel {
    pub packed: PackedModel,
    pub layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    _buffers: Vec<wgpu::Buffer>,
}

impl GpuModel {
    /// Pipeline-overridable constants that specialise the spline kernels for this model
    /// (`SPLINE_ORDER` in `shaders/spline.wgsl`: the largest order of any block or field).
    pub fn constants(&self) -> Vec<(&'static str, f64)> {
        let max_order = self
            .packed
            .blocks
            .iter()
            .flat_map(|b| b.geometry.order[..3].iter().chain(&b.field.order[..3]))
            .copied()
            .max()
            .unwrap_or(1)
            .max(1);
        vec![("SPLINE_ORDER", max_order as f64)]
    }

    /// Packs and uploads `model`; sizes past the device's storage-buffer limit are an error
    /// before anything is allocated.
    pub fn upload(ctx: &GpuContext, model: &Model) -> Result<Self, GpuError> {
        let packed = PackedModel::new(model);
        let limit = ctx.limits.max_storage_buffer_binding_size;
        for (what, bytes) in [
            ("the control values", packed.coefs.len() as u64 * 16),
            ("the knots", packed.knots.len() as u64 * 4),
            ("the block table", packed.blocks.len() as u64 * 128),
            ("the element bounds", packed.elements.len() as u64 * 48),
        ] {
            if bytes > limit {
                return Err(GpuError::Limit {
                    what: format!("uploading {what}"),
                    needed: bytes,
                    limit,
                    limit_name: "max_storage_buffer_binding_size",
                });
            }
        }
        // WebGPU forbids zero-sized bindings: pad empty arrays with one zero element.
        fn bytes_or_pad<T: bytemuck::Pod + Default>(v: &[T]) -> Vec<u8> {
            if v.is_empty() {
                bytemuck::bytes_of(&T::default()).to_vec()
            } else {
                bytemuck::cast_slice(v).to_vec()
            }
        }
        let dev = &ctx.device;
        let layout = model_bind_group_layout(dev);
        ctx.scoped("uploading the model", || {
            let mk = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
                dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
            };
            let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
            let buffers = vec![
                mk(
                    "model info",
                    bytemuck::bytes_of(&packed.info),
                    wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                ),
                mk("blocks", &bytes_or_pad(&packed.blocks), storage),
                mk("knots", &bytes_or_pad(&packed.knots), storage),
                mk("coefs", &bytes_or_pad(&packed.coefs), storage),
                mk("elements", &bytes_or_pad(&packed.elements), storage),
            ];
            let entries: Vec<wgpu::BindGroupEntry> = buffers
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: b.as_entire_binding(),
                })
                .collect();
            let bind_group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("model"),
                layout: &layout,
                entries: &entries,
            });
            (bind_group, buffers)
        })
        .map(|(bind_group, buffers)| Self {
            packed,
            layout: layout.clone(),
            bind_group,
            _buffers: buffers,
        })
    }
}
