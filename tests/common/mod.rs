//! Shared helpers of the end-to-end tests: one GPU context, scene loading, rendering both ways
//! (the GPU through the render facade, the CPU reference).
#![allow(dead_code, clippy::unwrap_used)]

use glam::DVec3;
use isovox::core::Model;
use isovox::core::intersect::IntersectOptions;
use isovox::core::raycast::{MarchSettings, View, render_cpu};
use isovox::core::scene::{Isosurface, Method, Scene, Slice, TransferFunction};
use isovox::gpu::GpuContext;
use isovox::gpu::raycast::{Frame, f32_settings};
use isovox::gpu::voxelize::VoxelSource;
use isovox::{RenderParams, Renderer, RendererOptions};
use isovox_eval::{DeltaE, RgbaImage, delta_e_image};
use std::path::PathBuf;
use std::sync::Arc;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data` beside the repository: `None` (with a message) where it is absent, a failure
/// where CI is set.
pub fn shared_data() -> Option<PathBuf> {
    let dir = repo().join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but {} is missing",
        dir.display()
    );
    eprintln!("skipped: {} is absent", dir.display());
    None
}

/// The `.g2` and `.hdf5` files of `../shared/data` ([`shared_data`]).
pub fn shared_files() -> Option<Vec<PathBuf>> {
    let dir = shared_data()?;
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("g2" | "hdf5")))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "{files:?}");
    Some(files)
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

    /// The direct method with `set` on a renderer of its own (a fresh model on the device).
    pub fn render(
        &self,
        model: &Model,
        view: &View,
        set: &MarchSettings,
        tf: &TransferFunction,
        background: [f32; 4],
    ) -> Frame {
        let mut renderer = Renderer::new(&self.ctx, Arc::new(model.clone())).unwrap();
        let params = RenderParams::new(model, *view, *set, tf.clone(), background);
        renderer.render(&params).unwrap().frame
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

/// One model on the GPU: a renderer whose grids persist across the frames of a test.
pub struct Setup {
    pub renderer: Renderer,
}

impl Setup {
    /// Grids from the compute shader (the voxelizer of a real GPU).
    pub fn new(ctx: &GpuContext, model: Model) -> Self {
        Self::with_options(
            ctx,
            model,
            RendererOptions {
                voxel_source: Some(VoxelSource::Gpu),
                ..Default::default()
            },
        )
    }

    pub fn with_options(ctx: &GpuContext, model: Model, options: RendererOptions) -> Self {
        Self {
            renderer: Renderer::with_options(ctx, Arc::new(model), options).unwrap(),
        }
    }

    pub fn model(&self) -> &Model {
        self.renderer.model()
    }

    /// The GPU's counterparts of the direct method's settings of `scene`.
    pub fn settings(&self, scene: &Scene) -> (MarchSettings, IntersectOptions) {
        let size = self.model().size();
        let set = MarchSettings::direct(&scene.render, size);
        f32_settings(&set, &IntersectOptions::reference(size), size)
    }

    /// A frame of `scene`'s direct-method settings (its method aside) through the facade.
    pub fn params(&self, scene: &Scene, view: &View, tf: &TransferFunction) -> RenderParams {
        let model = self.model();
        let set = MarchSettings::direct(&scene.render, model.size());
        let mut params = RenderParams::new(model, *view, set, tf.clone(), scene.background);
        params.grid.boundary_layer = scene.render.boundary_layer;
        params
    }

    pub fn direct(&mut self, scene: &Scene, view: &View, tf: &TransferFunction) -> Frame {
        let params = self.params(scene, view, tf);
        self.renderer.render(&params).unwrap().frame
    }

    /// Method `m` with a grid of `res` (built where the plan needs one, kept across frames).
    pub fn grid(
        &mut self,
        scene: &Scene,
        view: &View,
        tf: &TransferFunction,
        m: Method,
        res: [u32; 3],
    ) -> Frame {
        let params = self
            .params(scene, view, tf)
            .with_method(m)
            .with_grid_resolution(res);
        self.renderer.render(&params).unwrap().frame
    }

    /// Voxelizations run so far.
    pub fn builds(&self) -> u32 {
        self.renderer.grid_builds()
    }
}

/// Two isosurfaces at 35% and 70% of the shown field's range (the first translucent orange, the
/// second opaque in the transfer function's colour) and, where `slice`, a slice through the
/// model's centre across its longest axis, tilted.
pub fn with_surfaces(scene: &Scene, model: &Model, slice: bool) -> Scene {
    let (lo, hi) = model.field_range().unwrap_or((0.0, 1.0));
    let mut s = scene.clone();
    s.render.isosurfaces = vec![
        Isosurface {
            value: lo + 0.35 * (hi - lo),
            color: Some([1.0, 0.55, 0.1]),
            opacity: 0.5,
        },
        Isosurface::at(lo + 0.7 * (hi - lo)),
    ];
    if slice {
        let b = model.bbox();
        let size = b.size();
        let axis = if size.x >= size.y && size.x >= size.z {
            DVec3::X
        } else if size.y >= size.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let n = axis + 0.3 * DVec3::ONE;
        s.render.slices = vec![Slice {
            origin: b.center().to_array(),
            normal: n.to_array(),
        }];
    }
    s.validate().unwrap();
    s
}

/// The GPU's direct frame of `model` against the CPU f64 twin with the same settings (`s`'s
/// render settings, `view`, `tf`): the frame and the dE image, after the frame's sanity checks
/// (no non-finite pixel, no truncated ray), printed with the worst pixel.
pub fn direct_against_twin(
    gpu: &Gpu,
    model: &Model,
    view: &View,
    tf: &TransferFunction,
    s: &Scene,
    name: &str,
) -> (Frame, DeltaE) {
    let set = MarchSettings::direct(&s.render, model.size());
    let frame = gpu.render(model, view, &set, tf, s.background);
    assert_eq!(frame.non_finite(), 0, "{name}: non-finite pixels");
    assert_eq!(frame.truncated_pixels, 0, "{name}: truncated rays");
    let cpu = cpu_render(model, view, &set, tf, s.background);
    let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
    let worst = de
        .values
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| (i as u32 % view.width, i as u32 / view.width));
    eprintln!(
        "{name}: GPU direct vs CPU twin: mean dE {:.4}, max {:.3} at {worst:?}, {} above 2",
        de.mean,
        de.max,
        de.values.iter().filter(|&&v| v > 2.0).count()
    );
    (frame, de)
}

/// The thesis gates: mean dE < 1, max dE < 5.
pub fn gates(de: &DeltaE, name: &str) {
    assert!(
        de.mean < 1.0 && de.max < 5.0,
        "{name}: mean dE {:.4}, max {:.3}",
        de.mean,
        de.max
    );
}
