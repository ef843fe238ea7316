//! The model on the GPU: the packed block table, knots and element bounds in storage buffers and
//! the control values in a texture (read by texel fetches, which lavapipe gathers), bound as
//! group 0 by every spline kernel (`shaders/model.wgsl`).

use crate::device::{GpuContext, GpuError};
use isovox_core::Model;
use isovox_core::gpu_types::{COEF_TEXELS_WIDTH, FACE_TEXELS_WIDTH, PackedFaces, PackedModel};
use isovox_core::intersect::PatchSet;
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

/// A `texture_2d<u32>` read by `textureLoad` ([`texel_texture`]).
pub(crate) fn texel_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Uint,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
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
            texel_entry(3),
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
    /// The boundary faces (group 2 of the ray-caster, `shaders/faces.wgsl`), when uploaded with
    /// [`GpuModel::upload_with_faces`].
    pub faces: Option<GpuFaces>,
    _buffers: Vec<wgpu::Buffer>,
    _coef_texture: wgpu::Texture,
}

/// The boundary faces of a model on the GPU.
#[derive(Debug)]
pub struct GpuFaces {
    pub packed: PackedFaces,
    pub layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    /// World-space bounds of the uploaded sub-patches, in buffer order (for the tile lists).
    pub patch_boxes: Vec<isovox_core::Aabb>,
    /// Per uploaded sub-patch: its face is an interface (left out of the tile lists where pass 1
    /// intersects the boundary alone).
    pub patch_interface: Vec<bool>,
    /// The model on the CPU, to locate the camera once per frame when it is inside a block
    /// (`isovox_core::intersect::start_points`).
    pub model: std::sync::Arc<Model>,
    _texture: wgpu::Texture,
}

impl GpuFaces {
    /// Bounds `(min, max)` of the pixel-frustum radius of every sample a ray of `view` can take
    /// in the model ([`isovox_core::raycast::View::pixel_radius_bounds_over`] its sub-patch
    /// boxes): where the geometric criterion can hold at all.
    pub fn radius_bounds(&self, view: &isovox_core::raycast::View) -> (f64, f64) {
        view.pixel_radius_bounds_over(self.patch_boxes.iter().copied())
    }

    /// [`Self::radius_bounds`] per block (over the block's own sub-patch boxes: its samples lie
    /// between two hits on its boundary), in block order; `(0, 0)` for a block without faces.
    pub fn block_radius_bounds(&self, view: &isovox_core::raycast::View) -> Vec<(f64, f64)> {
        let mut bounds = vec![(f64::INFINITY, 0.0f64); self.model.blocks.len()];
        for (patch, aabb) in self.packed.patches.iter().zip(&self.patch_boxes) {
            if let Some(b) = bounds.get_mut(patch.info[1] as usize) {
                let (lo, hi) = view.pixel_radius_bounds(aabb);
                *b = (b.0.min(lo), b.1.max(hi));
            }
        }
        bounds
            .into_iter()
            .map(|(lo, hi)| (if lo.is_finite() { lo } else { 0.0 }, hi))
            .collect()
    }
}

impl GpuFaces {
    /// Device memory of the faces: the sub-patch texels.
    pub fn device_bytes(&self) -> u64 {
        texture_bytes(&self._texture)
    }
}

impl GpuModel {
    /// Device memory of the model and its faces (buffers and textures as allocated).
    pub fn device_bytes(&self) -> u64 {
        let buffers: u64 = self._buffers.iter().map(|b| b.size()).sum();
        buffers
            + texture_bytes(&self._coef_texture)
            + self.faces.as_ref().map_or(0, GpuFaces::device_bytes)
    }

    /// Pipeline-overridable constants that specialise the spline kernels for this model
    /// (`shaders/spline.wgsl`): per direction the orders every geometry map
    /// (`GEOMETRY_ORDER_U/V/W`) and every field (`FIELD_ORDER_U/V/W`) is elevated to in the
    /// packed Bezier form, the trip counts of the two evaluations' loops; and the derived field
    /// the model shows (`DERIVED`, `shaders/derived.wgsl`).
    pub fn constants(&self) -> Vec<(&'static str, f64)> {
        let [gu, gv, gw] = self.packed.geometry_order;
        let [fu, fv, fw] = self.packed.field_order;
        vec![
            ("GEOMETRY_ORDER_U", gu as f64),
            ("GEOMETRY_ORDER_V", gv as f64),
            ("GEOMETRY_ORDER_W", gw as f64),
            ("FIELD_ORDER_U", fu as f64),
            ("FIELD_ORDER_V", fv as f64),
            ("FIELD_ORDER_W", fw as f64),
            ("DERIVED", self.packed.derived as f64),
        ]
    }

    /// The largest order any spline is evaluated at (at least 1).
    pub fn spline_order(&self) -> u32 {
        let p = &self.packed;
        p.geometry_order
            .into_iter()
            .chain(p.field_order)
            .max()
            .unwrap_or(1)
    }

    /// Packs and uploads `model`; sizes past the device's storage-buffer limit are an error
    /// before anything is allocated.
    pub fn upload(ctx: &GpuContext, model: &Model) -> Result<Self, GpuError> {
        check_bezier_size(ctx, model)?;
        Self::upload_packed(ctx, PackedModel::new(model), None)
    }

    /// Like [`GpuModel::upload`], with the boundary sub-patches of `patches` for the ray-caster.
    pub fn upload_with_faces(
        ctx: &GpuContext,
        model: &Model,
        patches: &PatchSet,
    ) -> Result<Self, GpuError> {
        check_bezier_size(ctx, model)?;
        let packed = PackedModel::with_topology(model, &patches.topology);
        let (faces, boxes, interface) = faces_to_upload(patches, packed.origin);
        let cpu = std::sync::Arc::new(model.clone());
        Self::upload_packed(ctx, packed, Some((faces, boxes, interface, cpu)))
    }

    /// The same model on the device (its buffers shared, not copied) with the sub-patches of
    /// `patches` (of the same model) as its faces: a second face set for the pipelines that need
    /// other faces than the first.
    pub fn with_faces(&self, ctx: &GpuContext, patches: &PatchSet) -> Result<Self, GpuError> {
        let Some(own) = &self.faces else {
            return Err(GpuError::Internal {
                what: "uploading a second face set".into(),
                message: "the model was uploaded without faces".into(),
            });
        };
        let (faces, boxes, interface) = faces_to_upload(patches, self.packed.origin);
        Ok(Self {
            packed: self.packed.clone(),
            layout: self.layout.clone(),
            bind_group: self.bind_group.clone(),
            faces: Some(upload_faces(
                ctx,
                faces,
                boxes,
                interface,
                own.model.clone(),
            )?),
            _buffers: self._buffers.clone(),
            _coef_texture: self._coef_texture.clone(),
        })
    }

    fn upload_packed(
        ctx: &GpuContext,
        packed: PackedModel,
        faces: Option<FacesToUpload>,
    ) -> Result<Self, GpuError> {
        // The control values' rows: `check_bezier_size`, before packing.
        let limit = ctx.limits.max_storage_buffer_binding_size;
        for (what, bytes) in [
            ("the breakpoints", packed.knots.len() as u64 * 4),
            (
                "the block table",
                (packed.blocks.len() * size_of::<isovox_core::gpu_types::GpuBlock>()) as u64,
            ),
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
                mk("elements", &bytes_or_pad(&packed.elements), storage),
            ];
            let coef_texture = texel_texture(
                ctx,
                "control values",
                COEF_TEXELS_WIDTH,
                &packed.coef_texels(),
            );
            let coef_view = coef_texture.create_view(&Default::default());
            fn binding(i: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
                wgpu::BindGroupEntry {
                    binding: i,
                    resource: b.as_entire_binding(),
                }
            }
            let entries = [
                binding(0, &buffers[0]),
                binding(1, &buffers[1]),
                binding(2, &buffers[2]),
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&coef_view),
                },
                binding(4, &buffers[3]),
            ];
            let bind_group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("model"),
                layout: &layout,
                entries: &entries,
            });
            (bind_group, buffers, coef_texture)
        })
        .and_then(|(bind_group, buffers, coef_texture)| {
            let faces = match faces {
                Some((pf, boxes, interface, cpu)) => {
                    Some(upload_faces(ctx, pf, boxes, interface, cpu)?)
                }
                None => None,
            };
            Ok(Self {
                packed,
                layout: layout.clone(),
                bind_group,
                faces,
                _buffers: buffers,
                _coef_texture: coef_texture,
            })
        })
    }
}

/// The Bezier form takes up to `order^3` control values per element (64 for a cubic, where the
/// B-spline takes about one per element), in rows of [`COEF_TEXELS_WIDTH`] texels: past the
/// device's texture-size limit that is an error naming the model's elements, before anything is
/// packed or allocated.
fn check_bezier_size(ctx: &GpuContext, model: &Model) -> Result<(), GpuError> {
    let values = PackedModel::bezier_values(model);
    let rows = PackedModel::coef_rows(values);
    let limit = ctx.limits.max_texture_dimension_2d as u64;
    if rows > limit {
        let elements: u64 = model
            .blocks
            .iter()
            .map(|b| b.geometry.element_count() as u64)
            .sum();
        return Err(GpuError::Limit {
            what: format!(
                "uploading the Bezier control values of {} block(s) with {elements} elements \
                 ({values} values, {COEF_TEXELS_WIDTH} texels a row)",
                model.blocks.len()
            ),
            needed: rows,
            limit,
            limit_name: "max_texture_dimension_2d",
        });
    }
    Ok(())
}

/// An `Rgba32Uint` texture of `texels` in rows of `width` (a whole number of rows, the bits of
/// f32s as they are), read by `textureLoad`: the control values, the face patches and the
/// pre-integrated table.
pub(crate) fn texel_texture(
    ctx: &GpuContext,
    label: &str,
    width: usize,
    texels: &[[u32; 4]],
) -> wgpu::Texture {
    ctx.device.create_texture_with_data(
        &ctx.queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: width as u32,
                height: (texels.len() / width) as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(texels),
    )
}

/// The bytes of a `Rgba32Uint` [`texel_texture`] (16 a texel).
fn texture_bytes(t: &wgpu::Texture) -> u64 {
    let e = t.size();
    16 * e.width as u64 * e.height as u64 * e.depth_or_array_layers as u64
}

/// What [`GpuFaces`] is built from: the packed sub-patches, their world boxes, whether each is an
/// interface face's, and the model on the CPU.
type FacesToUpload = (
    PackedFaces,
    Vec<isovox_core::Aabb>,
    Vec<bool>,
    std::sync::Arc<Model>,
);

/// The packed sub-patches of `patches` with, per uploaded sub-patch, its world box and whether
/// its face is an interface.
fn faces_to_upload(
    patches: &PatchSet,
    origin: glam::DVec3,
) -> (PackedFaces, Vec<isovox_core::Aabb>, Vec<bool>) {
    let faces = PackedFaces::new(patches, origin);
    let uploaded: Vec<_> = patches
        .patches
        .iter()
        .filter(|p| {
            patches
                .faces
                .get(p.block as usize)
                .is_some_and(|fs| fs[p.face as usize].is_some())
        })
        .collect();
    let boxes = uploaded.iter().map(|p| p.bbox).collect();
    let interface = uploaded.iter().map(|p| p.interface).collect();
    (faces, boxes, interface)
}

/// WebGPU forbids zero-sized bindings: empty arrays are padded with one zero element.
fn bytes_or_pad<T: bytemuck::Pod + Default>(v: &[T]) -> Vec<u8> {
    if v.is_empty() {
        bytemuck::bytes_of(&T::default()).to_vec()
    } else {
        bytemuck::cast_slice(v).to_vec()
    }
}

fn upload_faces(
    ctx: &GpuContext,
    packed: PackedFaces,
    patch_boxes: Vec<isovox_core::Aabb>,
    patch_interface: Vec<bool>,
    model: std::sync::Arc<Model>,
) -> Result<GpuFaces, GpuError> {
    let dev = &ctx.device;
    let texels = packed.texels();
    let rows = (texels.len() / FACE_TEXELS_WIDTH) as u32;
    let limit = ctx.limits.max_texture_dimension_2d;
    if rows > limit {
        return Err(GpuError::Limit {
            what: format!(
                "uploading the boundary faces ({} sub-patches, {} control points, \
                 {FACE_TEXELS_WIDTH} texels a row)",
                packed.patches.len(),
                packed.coefs.len()
            ),
            needed: rows as u64,
            limit: limit as u64,
            limit_name: "max_texture_dimension_2d",
        });
    }
    ctx.scoped("uploading the boundary faces", || {
        let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("faces"),
            entries: &[texel_entry(0)],
        });
        let texture = texel_texture(ctx, "face texels", FACE_TEXELS_WIDTH, &texels);
        let view = texture.create_view(&Default::default());
        let bind_group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("faces"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        GpuFaces {
            packed,
            layout,
            bind_group,
            patch_boxes,
            patch_interface,
            model,
            _texture: texture,
        }
    })
}
