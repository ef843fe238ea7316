//! The render facade: "render this scene" in one call.
//!
//! Two halves, as vello's `render_to_texture(.., &RenderParams)` and re_renderer's split of a
//! long-lived renderer from per-frame data: a [`Renderer`] per device and model holds what is
//! expensive to make and lives across frames (the uploaded model with its boundary faces, the
//! ray-casting pipelines, the voxelizer, the voxel grids); a [`RenderParams`] holds everything
//! one frame depends on (view, method, march settings, transfer function, background, the grid
//! it asks for) and is cheap to build per frame, from a [`Scene`] in one call
//! ([`RenderParams::from_scene`]).
//!
//! The renderer applies the method policy ([`isovox_core::lod`]) before the GPU runs: the f32
//! counterparts of the settings ([`f32_settings`]), the plan (a hybrid or hierarchy whose
//! criterion never holds for the camera is the direct method and builds no grid; the hierarchy
//! builds only the mip levels the camera can select), the grid with the boundary layer only for
//! a method that takes it. Grids are kept between frames and rebuilt only when the grid itself
//! changes (never for a new camera or transfer function).
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use isovox_core::scene::Scene;
//! use isovox_gpu::{GpuContext, RenderParams, Renderer};
//! let scene = Scene::default_scene();
//! let model = std::sync::Arc::new(scene.load_model()?.model);
//! let mut renderer = Renderer::new(&GpuContext::headless()?, model.clone())?;
//! let params = RenderParams::from_scene(&scene, &model, scene.camera.resolution)?;
//! let rendered = renderer.render(&params)?;
//! println!("{} pixels", rendered.frame.rgba.len());
//! # Ok(())
//! # }
//! ```

use crate::device::{GpuContext, GpuError};
use crate::model::{GpuFaces, GpuModel};
use crate::raycast::{Frame, Raycaster, f32_settings};
use crate::voxelize::{GridCache, VoxelSource, Voxelizer};
use isovox_core::Model;
use isovox_core::intersect::{IntersectOptions, PatchSet};
use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::{Method, RenderSettings, Scene, TransferFunction};
use isovox_core::voxel::{GridSpec, VoxelStats};
use std::sync::Arc;

/// The grid a frame asks for (used only by the grid methods, and only where the plan needs one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridRequest {
    /// Voxels per axis of level 0.
    pub resolution: [u32; 3],
    /// The boundary layer where the method takes it ([`Method::takes_boundary_layer`]).
    pub boundary_layer: bool,
    /// Mip levels of the hierarchy's grid, exactly (clamped to the full chain); `None`: the
    /// levels the camera can select ([`Method::plan`]). The other methods read level 0 only.
    pub lod_levels: Option<u32>,
}

impl GridRequest {
    /// The grid of a scene's render settings.
    pub fn from_settings(settings: &RenderSettings) -> Self {
        Self {
            resolution: settings.voxel_resolution.dims(),
            boundary_layer: settings.boundary_layer,
            lod_levels: None,
        }
    }
}

impl Default for GridRequest {
    fn default() -> Self {
        Self::from_settings(&RenderSettings::default())
    }
}

/// A scene that cannot be turned into a frame's parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("transfer_function: {0}")]
    TransferFunction(String),
}

/// Everything one frame depends on. The settings are the CPU's (f64 tolerances); the renderer
/// derives the GPU's from them.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderParams {
    pub view: View,
    pub method: Method,
    pub march: MarchSettings,
    pub intersect: IntersectOptions,
    pub transfer_function: TransferFunction,
    /// Linear RGBA behind the model.
    pub background: [f32; 4],
    pub grid: GridRequest,
}

impl RenderParams {
    /// The frame `scene` describes for `model`, `size` pixels wide and high: its camera, method,
    /// march settings ([`Self::march_settings`]), transfer function over the model's field range
    /// (`[0, 1]` where the model has no field), background and grid.
    pub fn from_scene(scene: &Scene, model: &Model, size: [u32; 2]) -> Result<Self, ParamsError> {
        let range = model.shown_range();
        let transfer_function = scene
            .transfer_function(Some(range))
            .map_err(|e| ParamsError::TransferFunction(e.to_string()))?;
        let model_size = model.size();
        let settings = scene.render.resolved();
        Ok(Self {
            view: View::with_size(&scene.camera, size[0], size[1]),
            method: settings.method,
            march: Self::march_settings(&settings, model_size),
            intersect: IntersectOptions::reference(model_size),
            transfer_function,
            background: scene.background,
            grid: GridRequest::from_settings(&settings),
        })
    }

    /// A direct-method frame of `model` with the given view, settings, transfer function and
    /// background, and the default grid request (for [`Self::with_method`]).
    pub fn new(
        model: &Model,
        view: View,
        march: MarchSettings,
        transfer_function: TransferFunction,
        background: [f32; 4],
    ) -> Self {
        Self {
            view,
            method: Method::Direct,
            march,
            intersect: IntersectOptions::reference(model.size()),
            transfer_function,
            background,
            grid: GridRequest::default(),
        }
    }

    /// The same frame with another method.
    pub fn with_method(self, method: Method) -> Self {
        Self { method, ..self }
    }

    /// The frame as it runs: [`Method::Auto`]'s as [`RenderSettings::resolved`] makes it (its
    /// method, pre-integrated), every other as it is.
    pub fn resolved(&self) -> std::borrow::Cow<'_, Self> {
        match self.method {
            Method::Auto => std::borrow::Cow::Owned(Self {
                method: Method::AUTO,
                march: MarchSettings {
                    pre_integration: true,
                    ..self.march
                },
                ..self.clone()
            }),
            _ => std::borrow::Cow::Borrowed(self),
        }
    }

    /// The same frame asking for a grid of `resolution` voxels per axis.
    pub fn with_grid_resolution(mut self, resolution: [u32; 3]) -> Self {
        self.grid.resolution = resolution;
        self
    }

    /// The march settings of `settings.method` for a model of `model_size`: the reference's
    /// (thesis 5.3, at half the scene's step) for the reference method, the direct method's
    /// at the scene's step for every other.
    pub fn march_settings(settings: &RenderSettings, model_size: f64) -> MarchSettings {
        let settings = &settings.resolved();
        match settings.method {
            Method::Reference => {
                MarchSettings::reference(settings, model_size, 0.5 * settings.step)
            }
            _ => MarchSettings {
                step: settings.step,
                ..MarchSettings::direct(settings, model_size)
            },
        }
    }
}

/// The phase a progress report is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Voxelizing,
    RayCasting,
}

/// The voxel grid a frame sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridInfo {
    /// Voxels per axis of level 0.
    pub res: [u32; 3],
    pub levels: u32,
    pub bytes: u64,
    /// Seconds its voxelization and mips took (when it was built, maybe frames ago).
    pub seconds: f64,
    pub boundary_layer: bool,
    pub stats: VoxelStats,
}

/// What the criterion's bounds were for a grid method's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriterionBounds {
    /// The pixel-frustum radius' `(min, max)` over every sample the frame can take
    /// ([`crate::model::GpuFaces::radius_bounds`]).
    pub radius: (f64, f64),
    /// Level 0's voxel diagonal `V_d` of the requested grid.
    pub voxel_diagonal: f64,
}

/// A rendered frame and what it took.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub frame: Frame,
    /// The method the frame ran: the requested one, or what the plan specialised it to
    /// ([`Method::specialised`]; the direct method where the criterion never holds).
    pub method: Method,
    /// The grid it sampled (`None`: no grid).
    pub grid: Option<GridInfo>,
    /// For a grid method: the criterion's bounds the plan decided by.
    pub criterion: Option<CriterionBounds>,
}

/// What a [`Renderer`] is built with; the defaults are what the app and the CLI use.
#[derive(Clone, Debug)]
pub struct RendererOptions {
    /// Pass 1's cache of a patch's control points (`None`: the adapter's choice,
    /// [`GpuContext::caches_patches`]).
    pub patch_cache: Option<bool>,
    /// Which voxelizer fills the grids (`None`: [`VoxelSource::auto`], the CPU twin on a CPU
    /// adapter).
    pub voxel_source: Option<VoxelSource>,
    /// Decide the criterion per frame and per block where its bounds decide it (off: the
    /// kernel tests every sample, and a grid is built even where the criterion never holds).
    pub specialise: bool,
    /// Interpolate the grid by hand even where the sampler could (the fallback path).
    pub manual_filtering: bool,
    /// March the voxelized and thin frames without effects in one pass
    /// (`shaders/grid_march.wgsl`) where their rays fit the adapter's loop limit; off: with the
    /// general march (the two agree within f32 rounding; tests compare them).
    pub plain_grid_march: bool,
    /// Render the pixels with an unpaired hit or a full hit list again with the CPU f64 twin of
    /// the direct method ([`Frame::repaired_pixels`]; off: the ray-caster's image as it is).
    pub cpu_fallback: bool,
}

impl Default for RendererOptions {
    fn default() -> Self {
        Self {
            patch_cache: None,
            voxel_source: None,
            specialise: true,
            manual_filtering: false,
            plain_grid_march: true,
            cpu_fallback: true,
        }
    }
}

/// The long-lived half: one per device and model.
#[derive(Debug)]
pub struct Renderer {
    ctx: GpuContext,
    model: Arc<Model>,
    /// The model with its boundary faces alone (no interface's): what the direct method
    /// intersects.
    gpu_model: GpuModel,
    raycaster: Raycaster,
    /// The grid methods' faces, every face of every block (their segments end at every face),
    /// and their pipelines: built on the first grid frame of a model with interfaces (without,
    /// `gpu_model`'s faces are all its faces).
    every_face: Option<(GpuModel, Raycaster)>,
    /// The boundary faces' sub-patches on the CPU, for the pixels rendered again on the CPU.
    cpu_patches: PatchSet,
    options: RendererOptions,
    /// Built on the first frame that needs a grid.
    voxelizer: Option<Voxelizer>,
    grids: GridCache,
}

impl Renderer {
    /// Uploads `model` with its boundary faces and creates the ray-casting pipelines.
    pub fn new(ctx: &GpuContext, model: Arc<Model>) -> Result<Self, GpuError> {
        Self::with_options(ctx, model, RendererOptions::default())
    }

    /// [`Renderer::new`] with `options`.
    pub fn with_options(
        ctx: &GpuContext,
        model: Arc<Model>,
        options: RendererOptions,
    ) -> Result<Self, GpuError> {
        let patches = PatchSet::boundary(&model, &Default::default());
        let gpu_model = GpuModel::upload_with_faces(ctx, &model, &patches)?;
        let cpu_patches = patches;
        let raycaster = Self::raycaster_for(ctx, &gpu_model, &options)?;
        let source = options
            .voxel_source
            .clone()
            .unwrap_or_else(|| VoxelSource::auto(ctx, model.clone()));
        let every_face = None;
        Ok(Self {
            ctx: ctx.clone(),
            model,
            gpu_model,
            raycaster,
            every_face,
            cpu_patches,
            options,
            voxelizer: None,
            grids: GridCache::with_source(source),
        })
    }

    fn raycaster_for(
        ctx: &GpuContext,
        gpu_model: &GpuModel,
        options: &RendererOptions,
    ) -> Result<Raycaster, GpuError> {
        let patch_cache = options.patch_cache.unwrap_or(ctx.caches_patches());
        let mut raycaster = Raycaster::with_patch_cache(ctx, gpu_model, patch_cache)?;
        raycaster.specialise = options.specialise;
        raycaster.manual_filtering = options.manual_filtering;
        raycaster.plain_grid_march = options.plain_grid_march;
        Ok(raycaster)
    }

    /// Builds the faces and pipelines of every face of every block, once, where the model has
    /// interfaces (without, the boundary faces are every face).
    fn build_every_face(&mut self) -> Result<(), GpuError> {
        if self.model_has_interfaces() && self.every_face.is_none() {
            let patches = PatchSet::new(&self.model, &Default::default());
            let gpu_model = self.gpu_model.with_faces(&self.ctx, &patches)?;
            let raycaster = Self::raycaster_for(&self.ctx, &gpu_model, &self.options)?;
            self.every_face = Some((gpu_model, raycaster));
        }
        Ok(())
    }

    /// The faces and pipelines for every face of every block where `every` (built by
    /// [`Self::build_every_face`]), the boundary faces alone otherwise.
    fn faces(&self, every: bool) -> (&GpuModel, &Raycaster) {
        match &self.every_face {
            Some((g, r)) if every => (g, r),
            _ => (&self.gpu_model, &self.raycaster),
        }
    }

    fn model_has_interfaces(&self) -> bool {
        self.gpu_model.packed.blocks.iter().any(|b| {
            b.topology[..6]
                .iter()
                .any(|&n| n != isovox_core::gpu_types::NO_NEIGHBOUR)
        })
    }

    /// Renders one frame.
    pub fn render(&mut self, params: &RenderParams) -> Result<Rendered, GpuError> {
        self.render_with_progress(params, &mut |_, _| {})
    }

    /// Renders one frame, calling `progress` with the stage and its done fraction (after each
    /// slab of a voxelization, after each band of the ray-casting). Where pass 1 left a hit
    /// unpaired or ran out of room for a pixel's hits or segments, that pixel is rendered again
    /// on the CPU ([`RendererOptions::cpu_fallback`]).
    pub fn render_with_progress(
        &mut self,
        params: &RenderParams,
        progress: &mut dyn FnMut(Stage, f32),
    ) -> Result<Rendered, GpuError> {
        let params = &*params.resolved();
        let mut rendered = self.render_on_device(params, progress)?;
        if self.options.cpu_fallback {
            self.render_suspects_on_cpu(params, &mut rendered.frame);
        }
        Ok(rendered)
    }

    /// The suspect pixels ([`Frame::suspect_pixels`]), rendered with the CPU f64 twin of the
    /// direct method over the boundary faces: the f32 pass 1 misses a root or keeps a near-miss
    /// at a few grazing rays a frame, and a wrongly paired segment can show the volume where
    /// there is none; a ray through more blocks than the fixed per-pixel lists hold loses
    /// segments, where the twin's lists grow. The twin agrees with the GPU's direct method
    /// within f32 rounding elsewhere.
    fn render_suspects_on_cpu(&self, params: &RenderParams, frame: &mut Frame) {
        let pixels = &frame.suspect_pixels;
        let iopts = IntersectOptions {
            boundary_only: true,
            ..params.intersect
        };
        let colours = isovox_core::raycast::render_cpu_pixels(
            &self.model,
            &self.cpu_patches,
            &params.transfer_function,
            &params.view,
            &params.march,
            &iopts,
            params.background,
            pixels,
        );
        for (&p, (c, _)) in pixels.iter().zip(colours) {
            frame.rgba[p as usize] = c;
        }
        frame.repaired_pixels = pixels.len() as u32;
    }

    fn render_on_device(
        &mut self,
        params: &RenderParams,
        progress: &mut dyn FnMut(Stage, f32),
    ) -> Result<Rendered, GpuError> {
        let size = self.model.size();
        let (set, iopts) = f32_settings(&params.march, &params.intersect, size);
        let tf = &params.transfer_function;
        if params.method.samples_grid() {
            self.build_every_face()?;
        }
        let plan = match params.method.samples_grid().then(|| self.plan(params)) {
            Some(plan) if plan.levels > 0 => plan,
            // A spline-only method, or a criterion that never holds: the direct method's
            // kernel, image for image.
            other => {
                // Every face where the options ask for the per-block intersections.
                if !iopts.boundary_only {
                    self.build_every_face()?;
                }
                let (gpu_model, raycaster) = self.faces(!iopts.boundary_only);
                let frame = raycaster.render_with_progress(
                    &self.ctx,
                    gpu_model,
                    &params.view,
                    &set,
                    &iopts,
                    tf,
                    params.background,
                    &mut |f| progress(Stage::RayCasting, f),
                )?;
                return Ok(Rendered {
                    frame,
                    method: other.as_ref().map_or(params.method, |p| p.method),
                    grid: None,
                    criterion: other.map(|p| p.criterion),
                });
            }
        };
        let criterion = Some(plan.criterion);
        let voxelizer = match self.voxelizer.take() {
            Some(v) => v,
            None => Voxelizer::new(&self.ctx, &self.gpu_model)?,
        };
        let voxelizer = &*self.voxelizer.insert(voxelizer);
        let voxelizing = &mut |f| progress(Stage::Voxelizing, f);
        let grid = if plan.exact_levels {
            self.grids.get_exact(
                &self.ctx,
                &self.gpu_model,
                voxelizer,
                &plan.spec,
                plan.levels,
                voxelizing,
            )?
        } else {
            self.grids.get(
                &self.ctx,
                &self.gpu_model,
                voxelizer,
                &plan.spec,
                plan.levels,
                voxelizing,
            )?
        };
        let info = GridInfo {
            res: grid.spec.res,
            levels: grid.levels,
            bytes: grid.bytes,
            seconds: grid.seconds,
            boundary_layer: grid.spec.boundary_layer,
            stats: grid.stats,
        };
        // The requested method: the ray-caster specialises it by the same policy.
        let (gpu_model, raycaster) = match &self.every_face {
            Some((g, r)) => (g, r),
            None => (&self.gpu_model, &self.raycaster),
        };
        let frame = raycaster.render_grid(
            &self.ctx,
            gpu_model,
            grid,
            params.method,
            &params.view,
            &set,
            &iopts,
            tf,
            params.background,
            &mut |f| progress(Stage::RayCasting, f),
        )?;
        Ok(Rendered {
            frame,
            method: plan.method,
            grid: Some(info),
            criterion,
        })
    }

    /// What a grid method's frame needs (the caller checks that `params.method` samples a grid).
    fn plan(&self, params: &RenderParams) -> FramePlan {
        let m = params.method;
        let base = GridSpec::for_model(&self.model, params.grid.resolution);
        let spec = m.grid_spec(&base, params.grid.boundary_layer);
        let radius = self
            .faces(true)
            .0
            .faces
            .as_ref()
            .map_or((0.0, 0.0), |f| f.radius_bounds(&params.view));
        let full = spec.full_mip_count();
        let (method, planned) = if self.raycaster.specialise {
            m.plan(radius, &spec)
        } else {
            (m, m.levels_needed(full))
        };
        let hierarchy = method == Method::LodHierarchy && planned > 0;
        let (levels, exact_levels) = match params.grid.lod_levels {
            Some(n) if hierarchy => (n.clamp(1, full), true),
            _ => (planned, false),
        };
        FramePlan {
            method,
            spec,
            levels,
            exact_levels,
            criterion: CriterionBounds {
                radius,
                voxel_diagonal: spec.voxel_diagonal(0),
            },
        }
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The model on the device, with its boundary faces.
    pub fn gpu_model(&self) -> &GpuModel {
        &self.gpu_model
    }

    /// The model on the device with every face of every block, as the grid methods intersect it
    /// (built on the first call or grid frame; the same as [`Self::gpu_model`] for a model
    /// without interfaces).
    pub fn grid_model(&mut self) -> Result<&GpuModel, GpuError> {
        self.build_every_face()?;
        Ok(self.faces(true).0)
    }

    /// Device memory of the model: its tables and control values, the boundary faces, and every
    /// face where a grid frame built them (the per-frame buffers, which follow the image size,
    /// are not counted).
    pub fn model_device_bytes(&self) -> u64 {
        let every = self.every_face.as_ref().and_then(|(g, _)| g.faces.as_ref());
        self.gpu_model.device_bytes() + every.map_or(0, GpuFaces::device_bytes)
    }

    /// The ray-casting pipelines (for what the facade does not cover).
    pub fn raycaster(&self) -> &Raycaster {
        &self.raycaster
    }

    /// Voxelizations run so far.
    pub fn grid_builds(&self) -> u32 {
        self.grids.builds
    }

    /// Which voxelizer fills the grids.
    pub fn voxel_source(&self) -> &VoxelSource {
        &self.grids.source
    }

    /// Drops the kept grids (the next grid frame voxelizes).
    pub fn clear_grids(&mut self) {
        self.grids.clear();
    }

    /// [`RendererOptions::specialise`] from the next frame on.
    pub fn set_specialise(&mut self, on: bool) {
        self.options.specialise = on;
        self.raycaster.specialise = on;
        if let Some((_, r)) = &mut self.every_face {
            r.specialise = on;
        }
    }

    /// [`RendererOptions::plain_grid_march`] from the next frame on.
    pub fn set_plain_grid_march(&mut self, on: bool) {
        self.options.plain_grid_march = on;
        self.raycaster.plain_grid_march = on;
        if let Some((_, r)) = &mut self.every_face {
            r.plain_grid_march = on;
        }
    }

    /// [`RendererOptions::manual_filtering`] from the next frame on.
    pub fn set_manual_filtering(&mut self, on: bool) {
        self.options.manual_filtering = on;
        self.raycaster.manual_filtering = on;
        if let Some((_, r)) = &mut self.every_face {
            r.manual_filtering = on;
        }
    }
}

/// A grid method's frame before it runs.
#[derive(Clone, Copy, Debug)]
struct FramePlan {
    /// What the frame runs.
    method: Method,
    /// The grid it samples (with the boundary layer where the method takes it).
    spec: GridSpec,
    /// Mip levels to build (0: no grid).
    levels: u32,
    /// Exactly `levels` (the hierarchy with `lod_levels` given), not at least.
    exact_levels: bool,
    criterion: CriterionBounds,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_from_a_scene_take_its_method_settings_and_grid() {
        let mut scene = Scene::default_scene();
        let model = scene.load_model().unwrap().model;
        scene.render.method = Method::HybridDirectThick;
        scene.render.boundary_layer = false;
        let p = RenderParams::from_scene(&scene, &model, [40, 30]).unwrap();
        assert_eq!((p.view.width, p.view.height), (40, 30));
        assert_eq!(p.method, Method::HybridDirectThick);
        assert_eq!(p.march, MarchSettings::direct(&scene.render, model.size()));
        assert_eq!(p.intersect, IntersectOptions::reference(model.size()));
        assert_eq!(p.background, scene.background);
        assert_eq!(
            p.grid,
            GridRequest {
                resolution: scene.render.voxel_resolution.dims(),
                boundary_layer: false,
                lod_levels: None,
            }
        );
        // The reference marches at half the scene's step with its own settings.
        scene.render.method = Method::Reference;
        let p = RenderParams::from_scene(&scene, &model, [40, 30]).unwrap();
        assert_eq!(
            p.march,
            MarchSettings::reference(&scene.render, model.size(), 0.5 * scene.render.step)
        );
    }
}
