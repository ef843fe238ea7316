//! The ray-caster's pipelines: pass 1 (built with the ray-caster), `segment_fields` (built on
//! first need) and the `march_pixels` variants, one per combination of override constants a
//! scene asks for ([`MarchVariant`]), each built on first use.

use super::Raycaster;
use super::method::kernel_id;
use crate::device::{GpuContext, GpuError};
use crate::model::{storage_entry, uniform_entry};
use isovox_core::raycast::MarchSettings;
use isovox_core::scene::Method;
use isovox_core::scene::ScalarInterpolation;

/// What a `march_pixels` pipeline is specialised for (its override constants): only the
/// scene's method and effects are compiled in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) struct MarchVariant {
    /// `METHOD`: 0 the direct method, else the grid method's [`kernel_id`].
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
    /// `ISOSURFACES`, `SLICES`.
    isosurfaces: u32,
    slices: u32,
    /// `TRANSPARENT_VOLUME`: surfaces over a transparent volume, which composites nothing.
    transparent_volume: bool,
    /// The entry point `march_grid_pixels` (`shaders/grid_march.wgsl`), not `march_pixels`.
    pub one_pass: bool,
}

impl MarchVariant {
    /// `BOUNDARY_POINTS_ONLY`: the thin method without cut faces, shading, Hermite slopes or
    /// surfaces (whose probes and slices run Newton) samples the spline only at the in and out
    /// points, where pass 1 found the parameter, and needs only the field there, which
    /// `segment_fields` evaluates after pass 1.
    pub fn boundary_points_only(&self) -> bool {
        self.method == kernel_id(Method::ThinBoundaryAccurate)
            && self.clip_planes == 0
            && !self.shading
            && !self.hermite
            && self.isosurfaces == 0
            && self.slices == 0
    }

    /// The frames `march_grid_pixels` marches: the voxelized method and thin where it takes only
    /// the in and out points from the spline, without empty-space skipping or any effect.
    fn plain_grid(&self) -> bool {
        let voxelized = self.method == kernel_id(Method::Voxelized)
            && self.clip_planes == 0
            && !self.shading
            && !self.hermite
            && self.isosurfaces == 0
            && self.slices == 0;
        (voxelized || self.boundary_points_only()) && !self.skip_empty
    }
}

/// The layout of the frame's bind group (group 1, `shaders/raycast.wgsl` and `march.wgsl`).
pub(super) fn frame_layout(dev: &wgpu::Device) -> wgpu::BindGroupLayout {
    dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
    })
}

/// The layout of the grid's bind group (group 3, `shaders/grid_sample.wgsl`).
pub(super) fn grid_layout(ctx: &GpuContext) -> wgpu::BindGroupLayout {
    let grid_entries = crate::voxelize::grid_layout_entries(ctx.features.float32_filterable);
    ctx.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("grid"),
            entries: &[grid_entries[0], grid_entries[1], uniform_entry(2)],
        })
}

impl Raycaster {
    /// The march pipeline for `method` (`None`: the direct method) and the settings' effects
    /// (`transparent_volume`: the transfer function is transparent everywhere), and its
    /// variant: `march_grid_pixels` for a plain grid frame whose rays fit one pass (`one_pass`,
    /// [`super::dispatch::fits_one_pass`]) unless [`Raycaster::plain_grid_march`] is off, else
    /// `march_pixels`.
    pub(super) fn march_pipeline(
        &self,
        ctx: &GpuContext,
        method: Option<Method>,
        set: &MarchSettings,
        skip_empty: bool,
        transparent_volume: bool,
        one_pass: bool,
    ) -> Result<(wgpu::ComputePipeline, MarchVariant), GpuError> {
        let method = method.map_or(0, kernel_id);
        let mut map = self
            .march_pipelines
            .lock()
            .map_err(|e| GpuError::Internal {
                what: "ray-casting".into(),
                message: e.to_string(),
            })?;
        let mut key = MarchVariant {
            method,
            manual_filtering: self.manual_filtering,
            clip_planes: set.clip.count,
            shading: set.shading.is_some(),
            hermite: set.interpolation == ScalarInterpolation::CubicHermite,
            skip_empty,
            pre_integrated: set.pre_integrated(),
            adaptive: set.adaptive_supersampling || set.pre_integrated(),
            isosurfaces: set.surfaces.iso_count,
            slices: set.surfaces.slice_count,
            transparent_volume: transparent_volume && !set.surfaces.is_empty(),
            one_pass: false,
        };
        key.one_pass = one_pass && self.plain_grid_march && key.plain_grid();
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
        constants.push(("ISOSURFACES", key.isosurfaces as f64));
        constants.push(("SLICES", key.slices as f64));
        constants.push(("TRANSPARENT_VOLUME", key.transparent_volume as u32 as f64));
        let boundary_points_only = key.boundary_points_only();
        constants.push(("BOUNDARY_POINTS_ONLY", boundary_points_only as u32 as f64));
        let entry = if key.one_pass {
            "march_grid_pixels"
        } else {
            "march_pixels"
        };
        let p = self.pipeline(ctx, entry, &self.grid_pipeline_layout, &constants)?;
        map.insert(key, p.clone());
        Ok((p, key))
    }

    /// Entry point `entry` of the ray-casting module with `constants`.
    pub(super) fn pipeline(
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
    pub(super) fn segment_fields_pipeline(
        &self,
        ctx: &GpuContext,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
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
}
