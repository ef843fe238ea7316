//! Shared helpers of the end-to-end tests: one GPU context, scene loading, rendering both ways.
#![allow(dead_code, clippy::unwrap_used)]

use isovox::core::Model;
use isovox::core::intersect::{IntersectOptions, PatchSet};
use isovox::core::raycast::{MarchSettings, View, render_cpu};
use isovox::core::scene::{Scene, TransferFunction};
use isovox::core::voxel::GridSpec;
use isovox::gpu::raycast::{Frame, Raycaster};
use isovox::gpu::raycast::{GridMethod, f32_settings};
use isovox::gpu::voxelize::{GridCache, Voxelizer};
use isovox::gpu::{GpuContext, GpuModel};
use isovox_eval::RgbaImage;
use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scene from `assets/scenes`, its model and transfer function.
pub fn scene(name: &str) -> (Scene, Model, TransferFunction) {
    let s = Scene::load(repo().join("assets/scenes").join(name)).unwrap();
    let m = s.load_model().unwrap().model;
    let tf = s.transfer_function(m.field_range()).unwrap();
    (s, m, tf)
}

pub struct Gpu {
    pub ctx: GpuContext,
}

impl Gpu {
    pub fn new() -> Option<Self> {
        isovox::gpu::device::test_context().map(|ctx| Self { ctx })
    }

    pub fn render(
        &self,
        model: &Model,
        view: &View,
        set: &MarchSettings,
        tf: &TransferFunction,
        background: [f32; 4],
    ) -> Frame {
        let patches = PatchSet::new(model, &Default::default());
        let gm = GpuModel::upload_with_faces(&self.ctx, model, &patches).unwrap();
        let rc = Raycaster::new(&self.ctx, &gm).unwrap();
        let iopts = IntersectOptions::reference(model.size());
        let (set, iopts) = f32_settings(set, &iopts, model.size());
        rc.render(&self.ctx, &gm, view, &set, &iopts, tf, background)
            .unwrap()
    }
}

pub fn cpu_render(
    model: &Model,
    view: &View,
    set: &MarchSettings,
    tf: &TransferFunction,
    background: [f32; 4],
) -> RgbaImage {
    let img = render_cpu(
        model,
        tf,
        view,
        set,
        &IntersectOptions::reference(model.size()),
        background,
        2,
    );
    RgbaImage {
        width: img.width,
        height: img.height,
        data: img.rgba,
    }
}

pub fn frame_image(f: &Frame) -> RgbaImage {
    RgbaImage {
        width: f.width,
        height: f.height,
        data: f.rgba.clone(),
    }
}

/// One model on the GPU with its ray-caster and grid cache.
pub struct Setup {
    pub ctx: GpuContext,
    pub model: Model,
    pub gm: GpuModel,
    pub rc: Raycaster,
    pub vox: Voxelizer,
    pub cache: GridCache,
}

impl Setup {
    pub fn new(ctx: &GpuContext, model: Model) -> Self {
        let patches = PatchSet::new(&model, &Default::default());
        let gm = GpuModel::upload_with_faces(ctx, &model, &patches).unwrap();
        let rc = Raycaster::new(ctx, &gm).unwrap();
        let vox = Voxelizer::new(ctx, &gm).unwrap();
        Self {
            ctx: ctx.clone(),
            model,
            gm,
            rc,
            vox,
            cache: GridCache::default(),
        }
    }

    pub fn settings(&self, scene: &Scene) -> (MarchSettings, IntersectOptions) {
        let size = self.model.size();
        let set = MarchSettings::direct(&scene.render, size);
        f32_settings(&set, &IntersectOptions::reference(size), size)
    }

    pub fn direct(&self, scene: &Scene, view: &View, tf: &TransferFunction) -> Frame {
        let (set, io) = self.settings(scene);
        self.rc
            .render(&self.ctx, &self.gm, view, &set, &io, tf, scene.background)
            .unwrap()
    }

    pub fn grid(
        &mut self,
        scene: &Scene,
        view: &View,
        tf: &TransferFunction,
        m: GridMethod,
        res: [u32; 3],
    ) -> Frame {
        let (set, io) = self.settings(scene);
        let spec = m.grid_spec(
            &GridSpec::for_model(&self.model, res),
            scene.render.boundary_layer,
        );
        let levels = m.levels_needed(spec.full_mip_count());
        let grid = self
            .cache
            .get(&self.ctx, &self.gm, &self.vox, &spec, levels, &mut |_| {})
            .unwrap();
        self.rc
            .render_grid(
                &self.ctx,
                &self.gm,
                grid,
                m,
                view,
                &set,
                &io,
                tf,
                scene.background,
                &mut |_| {},
            )
            .unwrap()
    }
}
