//! The grid methods' CPU twin (`isovox_core::raycast::render_cpu_grid`, f64) against the GPU
//! kernels (`march_pixels` with METHOD != 0, f32) on the adapter `GpuContext` finds (lavapipe in
//! CI), as tests/raycast.rs holds the direct method's two renderers together.
//!
//! One CPU grid per case and kind (with the boundary layer for thin and hybrid direct/thin,
//! without for the others) is voxelized in f64 and uploaded, so both sides sample the same f32
//! voxels; the GPU builds the mips on the device, the CPU with the twin of that pass. What
//! differs is arithmetic: the GPU's ray, Newton and compositing in f32 (the CPU's in f64), its
//! trilinear weights in f32 (the sampler's), and the discrete decisions that rounding can flip
//! at a threshold (a sample's validity, the criterion, a silhouette ray's hit).
//!
//! - Case A (the switchover: spline near the eye, grid beyond) and case B (far: the grid
//!   everywhere) at 64x48 on a 48x48x64 grid (V_d 0.0177, between the pixel radii of case A's
//!   near and far faces, below every radius of case B), every grid method.
//! - Case B at 32x24 for the hierarchy: radii above mip 1's diagonal, so both sides climb to it.
//! - Cases A and B with two isosurfaces and a slice, every grid method: the surfaces found and
//!   refined on the grid where the method samples it, alike on both sides.
//! - The grid probe: the GPU sampler's trilinear interpolation against the CPU's at points of
//!   every level.
#![allow(clippy::unwrap_used)]

mod common;

use common::with_surfaces;
use isovox::core::Model;
use isovox::core::intersect::{IntersectOptions, PatchSet};
use isovox::core::raycast::{
    CpuImage, GRID_VALID, GridLevels, MarchSettings, View, render_cpu_grid,
};
use isovox::core::scene::{Method, Scene, TransferFunction};
use isovox::core::voxel::{CpuGrid, GridSpec, VoxelNewton, voxelize_cpu};
use isovox::gpu::raycast::{Frame, Raycaster, f32_settings};
use isovox::gpu::voxelize::{VoxelGrid, VoxelizeOptions, Voxelizer};
use isovox::gpu::{GpuContext, GpuModel};
use isovox_eval::{DeltaE, RgbaImage, delta_e_image};
use std::path::PathBuf;

const ALL_GRID: [Method; 7] = [
    Method::Voxelized,
    Method::ThinBoundaryAccurate,
    Method::ThickBoundaryAccurate,
    Method::HybridDirectThin,
    Method::HybridDirectThick,
    Method::HybridDirectVoxelized,
    Method::LodHierarchy,
];

/// The grid of both cases: V_d = 0.0177 over the twisted bar's box (0.284 x 0.284 x 1).
const RES: [u32; 3] = [48, 48, 64];

/// The adapter, or `None` (skipped) where there is none; with `CI` set a missing adapter fails.
fn context() -> Option<GpuContext> {
    isovox::gpu::device::test_context()
}

/// A scene of `assets/scenes`, its model and transfer function.
fn load(name: &str) -> (Scene, Model, TransferFunction) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(name);
    let scene = Scene::load(path).unwrap();
    let model = scene.load_model().unwrap().model;
    let tf = scene.transfer_function(model.field_range()).unwrap();
    (scene, model, tf)
}

/// One model on both sides: its GPU upload, ray-caster and voxelizer (for the upload and the
/// device's mips), and the CPU grids voxelized so far (per spec).
struct Twin {
    ctx: GpuContext,
    model: Model,
    gm: GpuModel,
    rc: Raycaster,
    vox: Voxelizer,
    grids: Vec<CpuGrid>,
}

/// Both renders of one method and their difference.
struct Pair {
    gpu: Frame,
    cpu: CpuImage,
    de: DeltaE,
}

impl Twin {
    fn new(ctx: &GpuContext, model: Model) -> Self {
        let patches = PatchSet::new(&model, &Default::default());
        let gm = GpuModel::upload_with_faces(ctx, &model, &patches).unwrap();
        Self {
            ctx: ctx.clone(),
            rc: Raycaster::new(ctx, &gm).unwrap(),
            vox: Voxelizer::new(ctx, &gm).unwrap(),
            gm,
            model,
            grids: Vec::new(),
        }
    }

    /// The CPU grid for `spec` (voxelized once) and the same grid uploaded with `levels` mips.
    fn grid(&mut self, spec: &GridSpec, levels: u32) -> (GridLevels, VoxelGrid) {
        if !self.grids.iter().any(|g| g.spec == *spec) {
            let g = voxelize_cpu(&self.model, spec, &VoxelNewton::default(), 2);
            self.grids.push(g);
        }
        let cpu = self.grids.iter().find(|g| g.spec == *spec).unwrap();
        let opts = VoxelizeOptions {
            levels: Some(levels),
            ..Default::default()
        };
        let gpu = self.vox.upload(&self.ctx, cpu, &opts, 0.0).unwrap();
        (GridLevels::new(cpu, gpu.levels), gpu)
    }

    /// `m` on both sides with the scene's interactive settings (the GPU's f32 Newton tolerance
    /// on both, so that both stop Newton alike).
    fn render(&mut self, scene: &Scene, tf: &TransferFunction, view: &View, m: Method) -> Pair {
        let size = self.model.size();
        let io = IntersectOptions::reference(size);
        let (set, io32) = f32_settings(&MarchSettings::direct(&scene.render, size), &io, size);
        let spec = m.grid_spec(
            &GridSpec::for_model(&self.model, RES),
            scene.render.boundary_layer,
        );
        let (cpu_grid, gpu_grid) = self.grid(&spec, m.levels_needed(spec.full_mip_count()));
        let bg = scene.background;
        let gpu = self.gpu_frame(&gpu_grid, m, view, (&set, &io32), tf, bg);
        let cpu = render_cpu_grid(&self.model, &cpu_grid, m, tf, view, &set, &io, bg, 2);
        let image = |w, h, data: &[[f32; 4]]| {
            RgbaImage {
                width: w,
                height: h,
                data: data.to_vec(),
            }
            .to_srgb8()
        };
        let de = delta_e_image(
            &image(gpu.width, gpu.height, &gpu.rgba),
            &image(cpu.width, cpu.height, &cpu.rgba),
        )
        .unwrap();
        Pair { gpu, cpu, de }
    }
}

impl Twin {
    /// The GPU's frame of `m` on `grid`.
    fn gpu_frame(
        &self,
        grid: &VoxelGrid,
        m: Method,
        view: &View,
        (set, io): (&MarchSettings, &IntersectOptions),
        tf: &TransferFunction,
        background: [f32; 4],
    ) -> Frame {
        (self.rc)
            .render_grid(
                &self.ctx,
                &self.gm,
                grid,
                m,
                view,
                set,
                io,
                tf,
                background,
                &mut |_| {},
            )
            .unwrap()
    }
}

/// Per-channel difference of the linear RGBA: its largest and the pixels over `bound`.
fn channel_diff(p: &Pair, bound: f32) -> (f32, usize) {
    let mut max = 0.0f32;
    let mut over = 0;
    for (a, b) in p.gpu.rgba.iter().zip(&p.cpu.rgba) {
        let d = (0..4).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max);
        max = max.max(d);
        over += (d > bound) as usize;
    }
    (max, over)
}

/// Sums of (samples, spline samples, grid samples) over the image, GPU and CPU.
fn sample_totals(p: &Pair) -> ([u64; 3], [u64; 3]) {
    let gpu = [0, 1, 2].map(|k| p.gpu.stats.iter().map(|s| s[k] as u64).sum());
    let c = &p.cpu.stats;
    let cpu = [
        c.iter().map(|s| s.samples as u64).sum(),
        c.iter().map(|s| s.spline_samples as u64).sum(),
        c.iter().map(|s| s.grid_samples as u64).sum(),
    ];
    (gpu, cpu)
}

/// The gates of one comparison: the image's mean and max dE, and the pixels allowed over
/// dE 1 (rays whose discrete decisions f32 rounding flips).
struct Gates {
    mean: f64,
    max: f64,
    over_one: usize,
}

fn check(name: &str, m: Method, p: &Pair, g: &Gates) {
    let (gpu, cpu) = sample_totals(p);
    let (max_channel, _) = channel_diff(p, 1.0);
    let over = p.de.count_above(1.0);
    eprintln!(
        "{name} {m:?}: mean dE {:.4}, max {:.3}, {over} pixels over dE 1, max channel {:.2e}; \
         samples/spline/grid GPU {gpu:?} CPU {cpu:?}; coarsest level GPU {} CPU {}",
        p.de.mean,
        p.de.max,
        max_channel,
        p.gpu.max_level(),
        p.cpu.stats.iter().map(|s| s.max_level).max().unwrap_or(0)
    );
    assert_eq!(p.gpu.non_finite(), 0, "{name} {m:?}: non-finite GPU pixels");
    // The same decisions: the samples, and how many came from the spline and the grid, within
    // 0.5% (a decision f32 rounding flips at a threshold changes a few).
    for k in 0..3 {
        let (a, b) = (gpu[k] as f64, cpu[k] as f64);
        assert!(
            (a - b).abs() <= 0.005 * a.max(b),
            "{name} {m:?}: sample totals GPU {gpu:?} CPU {cpu:?}"
        );
    }
    assert!(
        p.de.mean < g.mean && p.de.max < g.max && over <= g.over_one,
        "{name} {m:?}: GPU against CPU twin: mean dE {} (gate {}), max {} (gate {}), {over} \
         pixels over dE 1 (at most {})",
        p.de.mean,
        g.mean,
        p.de.max,
        g.max,
        g.over_one
    );
}

#[test]
fn grid_methods_agree_with_the_cpu_twin() {
    let Some(ctx) = context() else { return };
    // Measured on lavapipe: mean dE at most 0.0003, max 0.45 (case B's hybrid direct/voxelized),
    // no pixel over dE 1, the same sample counts on both sides.
    let gates = Gates {
        mean: 0.01,
        max: 1.0,
        over_one: 0,
    };
    for name in ["case_a_switchover.toml", "case_b_far.toml"] {
        let (scene, model, tf) = load(name);
        let view = View::with_size(&scene.camera, 64, 48);
        let mut twin = Twin::new(&ctx, model);
        for m in ALL_GRID {
            let p = twin.render(&scene, &tf, &view, m);
            check(name, m, &p, &gates);
            // Every method but the voxelized one samples the spline; the grid everywhere but
            // where the hybrids and the hierarchy switch over (case A: there too).
            let (_, cpu) = sample_totals(&p);
            assert!(cpu[2] > 0, "{name} {m:?}: no grid sample");
            assert_eq!(
                cpu[1] > 0,
                m != Method::Voxelized,
                "{name} {m:?}: spline samples"
            );
        }
    }
}

#[test]
fn grid_methods_draw_isosurfaces_and_slices_as_the_cpu_twin() {
    let Some(ctx) = context() else { return };
    // Crossings are found on the method's samples and refined on the source of the interval's
    // end (the grid's trilinear field, or the spline), alike on both sides. Measured on
    // lavapipe: mean dE at most 0.0004, max 0.56, no pixel over dE 1, the same sample counts.
    let gates = Gates {
        mean: 0.01,
        max: 1.0,
        over_one: 0,
    };
    for name in ["case_a_switchover.toml", "case_b_far.toml"] {
        let (scene, model, tf) = load(name);
        let mut s = with_surfaces(&scene, &model, true);
        // Skipping is off with surfaces.
        s.render.empty_space_skipping = false;
        let view = View::with_size(&s.camera, 64, 48);
        let mut twin = Twin::new(&ctx, model);
        for m in ALL_GRID {
            let p = twin.render(&s, &tf, &view, m);
            check(&format!("{name} with surfaces"), m, &p, &gates);
            // Every ray ends of its own accord (a slice sample without grid data is passed,
            // never taken again and again up to the cap).
            let capped = p.gpu.stats.iter().filter(|s| s[3] & 1 != 0).count()
                + p.cpu.stats.iter().filter(|s| s.capped).count();
            assert_eq!(capped, 0, "{name} {m:?}: capped rays");
            let plain = twin.render(&scene, &tf, &view, m);
            // The surfaces show in a good part of the model's pixels.
            let covered = plain
                .cpu
                .stats
                .iter()
                .filter(|s| s.grid_samples > 0)
                .count();
            let changed = (p.cpu.rgba.iter().zip(&plain.cpu.rgba))
                .filter(|(a, b)| a != b)
                .count();
            assert!(
                changed * 4 > covered,
                "{name} {m:?}: {changed} of the model's {covered} pixels show the surfaces"
            );
        }
    }
}

#[test]
fn the_one_pass_march_draws_what_the_general_march_draws() {
    // `march_grid_pixels` (grid_march.wgsl) against `march_pixels` on the same grid: the same
    // samples from the same sources, colours within f32 rounding (the two kernels order the
    // same operations alike but are compiled apart). Measured on lavapipe: equal at 64x48.
    let Some(ctx) = context() else { return };
    for name in ["twisted_bar.toml", "case_d_multiblock.toml"] {
        let (scene, model, tf) = load(name);
        let view = View::with_size(&scene.camera, 64, 48);
        let mut twin = Twin::new(&ctx, model);
        let size = twin.model.size();
        for pre_integration in [false, true] {
            let mut render = scene.render.clone();
            render.pre_integration = pre_integration;
            let io = IntersectOptions::reference(size);
            let (set, io32) = f32_settings(&MarchSettings::direct(&render, size), &io, size);
            for m in [Method::Voxelized, Method::ThinBoundaryAccurate] {
                let spec = m.grid_spec(
                    &GridSpec::for_model(&twin.model, RES),
                    render.boundary_layer,
                );
                let (_, grid) = twin.grid(&spec, 1);
                let bg = scene.background;
                twin.rc.plain_grid_march = true;
                let one = twin.gpu_frame(&grid, m, &view, (&set, &io32), &tf, bg);
                twin.rc.plain_grid_march = false;
                let general = twin.gpu_frame(&grid, m, &view, (&set, &io32), &tf, bg);
                let what = format!("{name} {m:?}, pre-integrated {pre_integration}");
                assert!(one.one_pass && !general.one_pass, "{what}: the kernels");
                assert_eq!(one.stats, general.stats, "{what}: the samples");
                let diff = (one.rgba.iter().zip(&general.rgba))
                    .flat_map(|(a, b)| (0..4).map(move |k| (a[k] - b[k]).abs()))
                    .fold(0.0f32, f32::max);
                eprintln!("{what}: max channel difference {diff:.2e}");
                assert!(diff <= 1e-5, "{what}: max channel difference {diff}");
                assert!(one.stats.iter().any(|s| s[2] > 0), "{what}: no grid sample");
                assert_eq!(one.truncated_pixels + one.non_finite() as u32, 0, "{what}");
            }
        }
    }
}

#[test]
fn the_hierarchy_climbs_the_mips_alike() {
    let Some(ctx) = context() else { return };
    let (scene, model, tf) = load("case_b_far.toml");
    // 32x24: pixel radii about 0.05, above mip 1's diagonal (0.035), below mip 2's (0.071).
    let view = View::with_size(&scene.camera, 32, 24);
    let mut twin = Twin::new(&ctx, model);
    let p = twin.render(&scene, &tf, &view, Method::LodHierarchy);
    let cpu_level = p.cpu.stats.iter().map(|s| s.max_level).max().unwrap_or(0);
    assert_eq!(cpu_level, 2, "the CPU twin's coarsest level");
    assert_eq!(p.gpu.max_level(), 2, "the GPU's coarsest level");
    check(
        "case_b_far.toml at 32x24",
        Method::LodHierarchy,
        &p,
        &Gates {
            mean: 0.01,
            max: 1.0,
            over_one: 0,
        },
    );
}

#[test]
fn the_grid_is_sampled_alike() {
    let Some(ctx) = context() else { return };
    // The validity threshold is one number on both sides.
    assert_eq!(GRID_VALID as f32, isovox::gpu::raycast::GRID_VALID);
    let (_, model, _) = load("case_b_far.toml");
    let mut twin = Twin::new(&ctx, model);
    let spec = GridSpec::for_model(&twin.model, RES);
    let (cpu, gpu) = twin.grid(&spec, spec.full_mip_count());
    let mut at = Vec::new();
    for level in 0..gpu.levels.min(4) {
        for n in 0..500u32 {
            let t = [0.37, 0.61, 0.13].map(|c: f64| (n as f64 * c + 0.05).fract());
            at.push([t[0] as f32, t[1] as f32, t[2] as f32, level as f32]);
        }
    }
    let got = gpu.sample(&ctx, &at).unwrap();
    let (mut max_value, mut max_validity, mut flips) = (0.0f64, 0.0f64, 0);
    for (q, g) in at.iter().zip(&got) {
        let tc = glam::DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64);
        let [rv, v] = cpu.trilinear(tc, q[3] as u32);
        max_validity = max_validity.max((v - g[1] as f64).abs());
        let (cpu_ok, gpu_ok) = (v >= GRID_VALID, g[1] as f64 >= GRID_VALID);
        if cpu_ok != gpu_ok {
            flips += 1;
        } else if cpu_ok {
            max_value = max_value.max((rv / v - (g[0] / g[1]) as f64).abs());
        }
    }
    eprintln!(
        "grid probe: {} samples, max |rho| difference {max_value:.3e}, max validity difference \
         {max_validity:.3e}, {flips} validity flips",
        at.len()
    );
    // The sampler's weights have the implementation's sub-texel precision (8 bits on common
    // hardware: 1/256 of the field's change across a voxel, about 1/48 of its range [0, 1]);
    // lavapipe measured 6.5e-6.
    assert!(max_value < 1e-4 && max_validity < 1e-4 && flips == 0);
}
