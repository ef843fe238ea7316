//! Shared helpers of the end-to-end tests: one GPU context, scene loading, rendering both ways.
#![allow(dead_code, clippy::unwrap_used)]

use isovox::core::Model;
use isovox::core::intersect::{IntersectOptions, PatchSet};
use isovox::core::raycast::{MarchSettings, View, render_cpu};
use isovox::core::scene::{Scene, TransferFunction};
use isovox::gpu::raycast::{Frame, Raycaster};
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
        let (set, iopts) = isovox::gpu::raycast::f32_settings(set, &iopts, model.size());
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
