//! Frame time of every method on each of the thesis' four cases at the scene's sampling distance
//! (0.008, the row of figures 5.5 and 5.7), of three methods on case D's hot spots with and
//! without empty-space skipping, and of two on case C at step 0.004 with adaptive supersampling
//! and with pre-integration, and of the direct method with isosurfaces and slices (an opaque
//! isosurface alone, and with a faint volume, two isosurfaces and a slice) on the twisted bar
//! and case D's part, on the adapter `GpuContext` picks. Criterion times
//! the whole frame (set-up, both passes, readback); the GPU time by timestamps of one frame is
//! printed beside it, with the samples per ray and the grid share.
//!
//! Every frame goes through the render facade (`isovox::Renderer`, one per model): the grid is
//! built where the method's plan needs one, in the warm-up frames (outside the timing), with
//! the mip levels the camera can select, by the CPU twin on a CPU adapter and the compute shader
//! elsewhere (`VoxelSource::auto`).
//!
//! `cargo bench --bench frames` runs it (`ISOVOX_BENCH_GRID=N` overrides the scenes' 512-voxel
//! grids); `ISOVOX_BENCH_SMALL=1` renders 32x24 pixels on a 24-voxel grid (what CI runs, once,
//! through `cargo test --benches`).

use criterion::{Criterion, criterion_group, criterion_main};
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{CASES, Method};
use isovox::{RenderParams, Renderer};
use std::sync::Arc;
use std::time::Duration;

fn frames(c: &mut Criterion) {
    // The one device helper of the tests: prints the adapter; no adapter fails under CI.
    let Some(ctx) = isovox::gpu::device::test_context() else {
        return;
    };
    let small = std::env::var_os("ISOVOX_BENCH_SMALL").is_some();
    let grid_override: Option<u32> = std::env::var("ISOVOX_BENCH_GRID")
        .ok()
        .and_then(|s| s.parse().ok());
    let mut group = c.benchmark_group("frame");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(2));
    // The thesis' cases, then case D's hot spots with and without empty-space skipping (the
    // only scene here with anything to skip).
    let mut scenes: Vec<(String, isovox::core::scene::Scene, Vec<Method>)> = CASES
        .iter()
        .map(|(short, ..)| {
            let (stem, _, scene) = isovox::core::scene::case(short).expect("embedded case");
            let all = Method::ALL.into_iter().filter(|m| *m != Method::Reference);
            (stem.to_string(), scene, all.collect())
        })
        .collect();
    let hot = isovox::core::scene::Scene::from_str(
        include_str!("../assets/scenes/case_d_hot_spots.toml"),
        "assets/scenes/case_d_hot_spots.toml",
    )
    .expect("the hot-spot scene");
    let methods = vec![
        Method::Direct,
        Method::Voxelized,
        Method::ThinBoundaryAccurate,
    ];
    let mut every_sample = hot.clone();
    every_sample.render.empty_space_skipping = false;
    scenes.push(("case_d_hot_spots".into(), hot, methods.clone()));
    scenes.push(("case_d_hot_spots_no_skipping".into(), every_sample, methods));
    // Case C at step 0.004, the coarsest row where both meet the gates: adaptive supersampling
    // against pre-integration (the table is built in the warm-up frame, outside the timing).
    let (_, _, c) = isovox::core::scene::case("c").expect("embedded case C");
    let mut adaptive = c.clone();
    adaptive.render.step = 0.004;
    adaptive.render.adaptive_supersampling = true;
    let mut pre = adaptive.clone();
    pre.render.adaptive_supersampling = false;
    pre.render.pre_integration = true;
    let methods = vec![Method::Direct, Method::ThickBoundaryAccurate];
    scenes.push(("case_c_adaptive".into(), adaptive, methods.clone()));
    scenes.push(("case_c_pre_integrated".into(), pre, methods));
    // Isosurfaces and slices (the direct method draws them): an opaque isosurface alone (the
    // volume transparent) on the twisted bar and on case D's part, against the volume's frame
    // at the same step (case A's and case D's rows above, and the default scene's), and the
    // scenes with a faint volume, two isosurfaces and a slice.
    let bar = isovox::core::scene::Scene::default_scene();
    scenes.push(("twisted_bar".into(), bar.clone(), vec![Method::Direct]));
    let (_, _, d) = isovox::core::scene::case("d").expect("embedded case D");
    for (stem, scene, value) in [("twisted_bar", &bar, 55.0), ("case_d", &d, 105.0)] {
        let mut alone = scene.clone();
        alone.transfer_function = isovox::core::scene::TransferFunctionSpec::Points {
            points: vec![[0.0, 0.5, 0.5, 0.5, 0.0], [1.0, 0.5, 0.5, 0.5, 0.0]],
            domain: isovox::core::scene::TfDomain::Normalized,
            range: None,
        };
        alone.render.isosurfaces = vec![isovox::core::scene::Isosurface::at(value)];
        scenes.push((
            format!("{stem}_isosurface_alone"),
            alone,
            vec![Method::Direct],
        ));
    }
    for (stem, text, path) in [
        (
            "twisted_bar_surfaces",
            include_str!("../assets/scenes/twisted_bar_surfaces.toml"),
            "assets/scenes/twisted_bar_surfaces.toml",
        ),
        (
            "case_d_surfaces",
            include_str!("../assets/scenes/case_d_surfaces.toml"),
            "assets/scenes/case_d_surfaces.toml",
        ),
    ] {
        let scene = isovox::core::scene::Scene::from_str(text, path).expect("the surfaces scene");
        scenes.push((stem.into(), scene, vec![Method::Direct]));
    }
    for (stem, scene, methods) in scenes {
        let model = Arc::new(scene.load_model().expect("built-in model").model);
        let tf = scene
            .transfer_function(model.field_range())
            .expect("transfer function");
        let [w, h] = if small {
            [32, 24]
        } else {
            scene.camera.resolution
        };
        let mut renderer = Renderer::new(&ctx, model.clone()).expect("pipelines");
        let res = match (small, grid_override) {
            (true, _) => [24; 3],
            (false, Some(n)) => [n; 3],
            (false, None) => scene.render.voxel_resolution.dims(),
        };
        let mut params = RenderParams::new(
            &model,
            View::with_size(&scene.camera, w, h),
            MarchSettings::direct(&scene.render, model.size()),
            tf,
            scene.background,
        );
        params.grid.resolution = res;
        params.grid.boundary_layer = scene.render.boundary_layer;
        for method in methods {
            // Each kind of grid (with the boundary layer or without) is built in the warm-up
            // frames, outside the timing, and kept.
            let params = params.clone().with_method(method);
            let mut render = || renderer.render(&params).expect("frame").frame;
            // A pipeline's first frame includes the driver's shader compilation (lavapipe
            // compiles at the first dispatch: case A's direct frame read 2.7 s, the next 0.25 s),
            // so the frame printed is the second.
            render();
            let f = render();
            assert_eq!(
                f.non_finite(),
                0,
                "{stem} {}: non-finite pixels",
                method.name()
            );
            let spline: u64 = f.stats.iter().map(|s| s[1] as u64).sum();
            let gridn: u64 = f.stats.iter().map(|s| s[2] as u64).sum();
            eprintln!(
                "{stem}/{} {w}x{h} step {}: GPU {} ms, max #S {}, mean #S {:.1}, grid share {:.0}%{}",
                method.name(),
                params.march.step,
                f.gpu_seconds
                    .map_or("-".to_string(), |g| format!("{:.1}", 1e3 * g)),
                f.max_samples(),
                f.mean_samples(),
                100.0 * gridn as f64 / (spline + gridn).max(1) as f64,
                f.empty_bricks.map_or(String::new(), |[t, o]| format!(
                    ", skipping {t} of {o} bricks"
                ))
            );
            group.bench_function(format!("{stem}/{}", method.name()), |b| b.iter(&mut render));
        }
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
