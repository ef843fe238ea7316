//! The main window, headless (egui_kittest on wgpu, lavapipe here): panels and a rendered
//! volume in the view, driven through the widgets. Rendering is made deterministic by waiting
//! for the render worker (`IsovoxApp::wait_idle`) between UI passes.
//!
//! Snapshots: `tests/snapshots/*.png` (`UPDATE_SNAPSHOTS=1` rewrites them). The frame-time
//! read-out varies run to run and is masked.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use isovox_app::IsovoxApp;
use isovox_app::app::ViewMode;
use isovox_core::scene::{Method, VoxelResolution};

fn harness() -> Harness<'static, IsovoxApp> {
    harness_at(0.5)
}

fn snapshot_options() -> SnapshotOptions {
    // Text antialiasing and the renderer's last bits may differ between machines; the view
    // itself is checked by numbers below.
    SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(1500)
}

fn snapshot(h: &mut Harness<'static, IsovoxApp>, name: &str) {
    if let Some(r) = h.state().view.timing_rect {
        h.mask(r);
    }
    h.snapshot_options(name, &snapshot_options());
}

/// Pixels of the view image that are not the (white) background.
fn non_background(app: &mut IsovoxApp) -> (usize, usize) {
    let img = app.view_pixels().unwrap();
    let n = img
        .pixels
        .iter()
        .filter(|c| {
            let [r, g, b, _] = c.to_array();
            r < 235 || g < 235 || b < 235
        })
        .count();
    (n, img.pixels.len())
}

#[test]
fn main_window_shows_the_twisted_bar() {
    if !have_gpu() {
        return;
    }
    let t = std::time::Instant::now();
    let mut h = harness();
    let app = h.state_mut();
    let shown = app.view.shown.as_ref().unwrap();
    assert!(!shown.request.interactive);
    let [w, h_px] = shown.request.size;
    assert!(
        (200..=400).contains(&w) && (150..=300).contains(&h_px),
        "view {w}x{h_px}"
    );
    assert_eq!(shown.frame.non_finite(), 0);
    let (n, total) = non_background(app);
    assert!(
        n > total / 20 && n < total * 9 / 10,
        "{n} of {total} pixels show the bar"
    );
    assert!(app.render.adapter.is_some());
    eprintln!(
        "first frame {w}x{h_px}: {:.3} s; window test set-up {:.1} s",
        app.view.shown.as_ref().unwrap().seconds,
        t.elapsed().as_secs_f64()
    );
    // The panels are there.
    h.get_by_label("Transfer function");
    h.get_by_label("Camera");
    h.get_by_label("Rendering");
    snapshot(&mut h, "main_window");
    // The rendered window shows the volume: non-background colours in the view's rect.
    let image = h.render().unwrap();
    let rect = h.state().view.view_rect.unwrap();
    let mut coloured = 0;
    let mut count = 0;
    for y in rect.min.y as u32..rect.max.y as u32 {
        for x in rect.min.x as u32..rect.max.x as u32 {
            let p = image.get_pixel(x, y).0;
            count += 1;
            if p[0].abs_diff(p[1]) > 40 || p[1].abs_diff(p[2]) > 40 {
                coloured += 1;
            }
        }
    }
    assert!(coloured > count / 50, "{coloured} of {count} coloured");
}

#[test]
fn switch_method_and_step_through_the_widgets() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    let before = h.state().view.shown.as_ref().unwrap().frame.clone();
    // A small grid keeps lavapipe quick (the default scene asks for 512^3).
    h.state_mut().doc.settings.voxel_resolution = VoxelResolution::PerAxis([24, 24, 64]);
    h.get_by_label("method").click();
    h.run_steps(2);
    h.get_by_label("voxelized").click();
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.doc.settings.method, Method::Voxelized);
    let shown = app.view.shown.as_ref().unwrap();
    assert_eq!(shown.request.settings.method, Method::Voxelized);
    assert!(app.render.grid_info.is_some());
    let grid: u64 = shown.frame.stats.iter().map(|s| s[2] as u64).sum();
    let spline: u64 = shown.frame.stats.iter().map(|s| s[1] as u64).sum();
    assert!(grid > 0 && spline == 0, "grid {grid}, spline {spline}");
    assert_ne!(shown.frame.rgba, before.rgba);
    // The hybrid-ratio view of a voxelized frame is white where there are samples.
    h.get_by_label("Hybrid ratio").click();
    settle(&mut h);
    assert_eq!(h.state().view.mode, ViewMode::HybridRatio);
    let img = h.state_mut().view_pixels().unwrap();
    assert!(img.pixels.iter().any(|c| c.r() == 255));
    snapshot(&mut h, "voxelized_hybrid_ratio");
    h.get_by_label("Colour").click();
    // The step: set through the widget (accesskit's SetValue, what a screen reader does).
    let step = h.state().doc.settings.step;
    h.get_by_label("step").set_value_accesskit(2.0 * step);
    settle(&mut h);
    let app = h.state();
    assert!(
        (app.doc.settings.step - 2.0 * step).abs() < 1e-9,
        "{}",
        app.doc.settings.step
    );
    assert!(
        (app.view.shown.as_ref().unwrap().request.settings.step - 2.0 * step).abs() < 1e-9,
        "the frame was not re-rendered with the new step"
    );
}

#[test]
fn a_failed_load_shows_the_error_and_keeps_the_model() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    let generation = h.state().doc.model.generation;
    // A committed broken file, by a relative path (tests run in the crate's directory), so the
    // error text in the snapshot is the same everywhere.
    let bad = "tests/data/broken.g2";
    assert!(std::path::Path::new(bad).is_file());
    let path = h.get_by_label("path");
    path.focus();
    path.type_text(bad);
    h.run_steps(1);
    h.get_by_label("Open").click();
    settle(&mut h);
    let app = h.state();
    let err = app.messages.error.clone().unwrap();
    assert!(err.contains("broken.g2"), "{err}");
    assert_eq!(
        app.doc.model.generation, generation,
        "the model was replaced"
    );
    assert_eq!(app.doc.model.model.blocks.len(), 1);
    assert!(app.view.shown.is_some());
    h.get_by_label_contains("broken.g2");
    snapshot(&mut h, "failed_load");
}

#[test]
fn the_saved_scene_round_trips_and_the_cli_form_matches() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    // Move the camera a little and edit the transfer function so the scene is not the default.
    isovox_app::camera::orbit(&mut h.state_mut().doc.camera, 0.3, 0.1);
    h.state_mut().doc.tf.add_point(0.4);
    settle(&mut h);
    let dir = std::env::temp_dir().join(format!("isovox-app-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("view.toml");
    h.state_mut().save_scene(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let loaded = isovox_core::scene::Scene::from_str(&text, &path).unwrap();
    let mut expected = h.state().current_scene();
    expected.base_dir = loaded.base_dir.clone();
    assert_eq!(loaded, expected);
    // The transfer function resolves to what the app renders with.
    let model = loaded.load_model().unwrap().model;
    let range = model.shown_range();
    let tf = loaded.transfer_function(Some(range)).unwrap();
    assert_eq!(tf, h.state().view.shown.as_ref().unwrap().request.tf);
    assert_eq!(
        loaded.camera.resolution,
        h.state().view.shown.as_ref().unwrap().request.size
    );
    // Screenshots of the frame: PNG and EXR.
    h.state().save_frame(&dir.join("frame.png")).unwrap();
    h.state().save_frame(&dir.join("frame.exr")).unwrap();
    let png = isovox_eval::read_png(dir.join("frame.png")).unwrap();
    assert_eq!(png.width(), loaded.camera.resolution[0]);
}

#[test]
fn delta_e_view_against_the_cpu_reference() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    // A smaller view keeps the CPU reference quick.
    h.state_mut().view.render_scale = 0.2;
    settle(&mut h);
    h.get_by_label("dE vs reference").click();
    h.run_steps(1);
    let t = std::time::Instant::now();
    h.get_by_label("Compute reference").click();
    h.run_steps(1);
    settle(&mut h);
    eprintln!(
        "reference {:?}: {:.1} s",
        h.state().delta_e.reference.as_ref().map(|r| r.0.size),
        t.elapsed().as_secs_f64()
    );
    h.run_steps(2);
    let de = h.state().delta_e.stats.expect("dE statistics shown");
    eprintln!("direct vs CPU reference: {de:?}");
    // The direct GPU method against the CPU reference: small differences.
    assert!(de.mean < 2.0 && de.max.is_finite(), "{de:?}");
    h.get_by_label_contains("dE max");
}

#[test]
fn dragging_orbits_at_reduced_resolution_then_renders_full_size() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    let full = h.state().view.shown.as_ref().unwrap().request.size;
    let eye = h.state().doc.camera.eye;
    let centre = h.state().view.view_rect.unwrap().center();
    h.hover_at(centre);
    h.run_steps(1);
    h.drag_at(centre);
    h.run_steps(1);
    for dx in [10.0, 20.0, 40.0] {
        h.hover_at(centre + egui::vec2(dx, 0.0));
        h.run_steps(1);
    }
    h.state_mut().wait_idle();
    let app = h.state();
    assert_ne!(app.doc.camera.eye, eye, "the drag did not orbit");
    let shown = app.view.shown.as_ref().unwrap();
    assert!(
        shown.request.interactive,
        "no interactive frame while dragging"
    );
    assert_eq!(
        shown.request.size,
        full.map(|n| (n / isovox_app::app::INTERACTIVE_DIVISOR).max(8))
    );
    h.drop_at(centre + egui::vec2(40.0, 0.0));
    settle(&mut h);
    let shown = h.state().view.shown.as_ref().unwrap();
    assert!(!shown.request.interactive);
    assert_eq!(shown.request.size, full);
    assert_eq!(shown.request.camera.eye, h.state().doc.camera.eye);
}

#[test]
fn clipping_plane_and_shading_through_the_widgets() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    // The direct method: `auto` pre-integrates by itself (its checkbox is off).
    h.state_mut().doc.settings.method = Method::Direct;
    settle(&mut h);
    let before = h.state().view.shown.as_ref().unwrap().frame.clone();
    h.get_by_label("Add clipping plane").click();
    settle(&mut h);
    let app = h.state();
    let planes = &app
        .view
        .shown
        .as_ref()
        .unwrap()
        .request
        .settings
        .clip_planes;
    assert_eq!(planes.len(), 1, "the frame was not rendered with the plane");
    // Through the model's centre, facing the camera: the front half is cut away.
    let c = app.doc.model.model.bbox().center();
    assert!((glam::DVec3::from_array(planes[0].origin) - c).length() < 1e-12);
    let clipped = app.view.shown.as_ref().unwrap().frame.clone();
    assert_ne!(clipped.rgba, before.rgba);
    assert_eq!(clipped.non_finite(), 0);
    h.get_by_label("shading (headlight, field gradient)")
        .click();
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    assert!(shown.request.settings.shading.is_some());
    assert_ne!(shown.frame.rgba, clipped.rgba);
    let shaded = shown.frame.clone();
    // Hermite interpolation of the scalar: a new frame, with the same shading and plane.
    h.get_by_label("cubic Hermite scalar").click();
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    assert_eq!(
        shown.request.settings.interpolation,
        isovox_core::scene::ScalarInterpolation::CubicHermite
    );
    assert_ne!(shown.frame.rgba, shaded.rgba);
    assert_eq!(shown.frame.non_finite(), 0);
    h.get_by_label("adaptive").click();
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    assert!(shown.request.settings.adaptive_supersampling);
    assert_eq!(shown.frame.non_finite(), 0);
    let adaptive = shown.frame.clone();
    // Pre-integration: a table lookup per interval; it needs a linear scalar, so Hermite goes.
    h.get_by_label("pre-integrated").click();
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    assert!(shown.request.settings.pre_integration);
    assert_eq!(
        shown.request.settings.interpolation,
        isovox_core::scene::ScalarInterpolation::Linear
    );
    assert!(shown.frame.pre_integrated.is_some());
    assert_ne!(shown.frame.rgba, adaptive.rgba);
    assert_eq!(shown.frame.non_finite(), 0);
    // All of them are part of the saved scene.
    let scene = app.current_scene();
    assert!(scene.render.adaptive_supersampling);
    assert_eq!(scene.render.clip_planes.len(), 1);
    assert!(scene.render.shading.is_some());
    assert!(scene.render.pre_integration);
    assert_eq!(
        scene.render.interpolation,
        isovox_core::scene::ScalarInterpolation::Linear
    );
    h.get_by_label("Remove").click();
    settle(&mut h);
    assert!(
        h.state()
            .view
            .shown
            .as_ref()
            .unwrap()
            .request
            .settings
            .clip_planes
            .is_empty()
    );
}

#[test]
fn isosurfaces_and_slices_through_the_widgets() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    let (lo, hi) = h.state().doc.tf.range;
    // The left panel scrolls: the buttons below its fold are clicked as a screen reader does.
    h.get_by_label("Add isosurface").click_accesskit();
    settle(&mut h);
    let shown = h.state().view.shown.as_ref().unwrap();
    let surfaces = &shown.request.settings.isosurfaces;
    assert_eq!(
        surfaces.len(),
        1,
        "the frame was not rendered with the isosurface"
    );
    // Nothing picked on the histogram: at the middle of the transfer function's range, in its
    // colour, opaque.
    assert_eq!(
        surfaces[0],
        isovox_core::scene::Isosurface::at(0.5 * (lo + hi))
    );
    assert_eq!(shown.frame.non_finite(), 0);
    // A colour of its own, starting from the transfer function's there.
    h.get_by_label("transfer function's colour")
        .click_accesskit();
    settle(&mut h);
    let app = h.state();
    let c = app.doc.tf.eval(0.5 * (lo + hi));
    assert_eq!(
        app.view
            .shown
            .as_ref()
            .unwrap()
            .request
            .settings
            .isosurfaces[0]
            .color,
        Some([c[0], c[1], c[2]])
    );
    // The slider, not the number box beside it that the slider's label also names.
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "opacity")
        .set_value_accesskit(0.5);
    settle(&mut h);
    assert_eq!(
        h.state()
            .view
            .shown
            .as_ref()
            .unwrap()
            .request
            .settings
            .isosurfaces[0]
            .opacity,
        0.5
    );
    // A value picked on the histogram (a click away from the points), then one there.
    let plot = h.state().doc.tf.plot_rect.unwrap();
    let at = egui::pos2(plot.min.x + 0.25 * plot.width(), plot.min.y + 4.0);
    h.hover_at(at);
    h.run_steps(1);
    h.drag_at(at);
    h.run_steps(1);
    h.drop_at(at);
    h.run_steps(2);
    let picked = h.state().doc.tf.picked_value().expect("a value was picked");
    assert!(
        (picked - (lo + 0.25 * (hi - lo))).abs() < 0.02 * (hi - lo),
        "{picked}"
    );
    h.get_by_label("Add isosurface here").click();
    settle(&mut h);
    let surfaces = &h
        .state()
        .view
        .shown
        .as_ref()
        .unwrap()
        .request
        .settings
        .isosurfaces;
    assert_eq!(surfaces.len(), 2);
    assert_eq!(surfaces[1], isovox_core::scene::Isosurface::at(picked));
    // A slice: through the model's centre, across the view direction.
    h.get_by_label("Add slice").click_accesskit();
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    let slices = &shown.request.settings.slices;
    assert_eq!(slices.len(), 1, "the frame was not rendered with the slice");
    let c = app.doc.model.model.bbox().center();
    assert!((glam::DVec3::from_array(slices[0].origin) - c).length() < 1e-12);
    let cam = &app.doc.camera;
    let view = (glam::DVec3::from_array(cam.target) - glam::DVec3::from_array(cam.eye)).normalize();
    assert!((glam::DVec3::from_array(slices[0].normal) - view).length() < 1e-12);
    assert_eq!(shown.frame.non_finite(), 0);
    // Both are part of the saved scene, which reads back the same.
    let scene = app.current_scene();
    assert_eq!(scene.render.isosurfaces.len(), 2);
    assert_eq!(scene.render.slices.len(), 1);
    let again = isovox_core::scene::Scene::from_str(&scene.to_toml(), "view.toml").unwrap();
    assert_eq!(again.render, scene.render);
    // Removed again, one after the other (the isosurfaces' and the slice's buttons).
    for left in (0..3).rev() {
        h.query_all_by_label("Remove")
            .next()
            .expect("a Remove button")
            .click_accesskit();
        settle(&mut h);
        let r = &h.state().view.shown.as_ref().unwrap().request.settings;
        assert_eq!(r.isosurfaces.len() + r.slices.len(), left);
    }
}

#[test]
fn a_hybrid_whose_criterion_never_holds_builds_no_grid() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    h.state_mut().doc.settings.method = Method::Direct;
    settle(&mut h);
    let direct = h.state().view.shown.as_ref().unwrap().frame.clone();
    assert!(h.state().render.grid_info.is_none());
    // V_d of a 24x24x64 grid (about 0.03) is above every pixel radius of the default view.
    h.state_mut().doc.settings.voxel_resolution = VoxelResolution::PerAxis([24, 24, 64]);
    h.state_mut().doc.settings.method = Method::HybridDirectThin;
    settle(&mut h);
    let app = h.state();
    let shown = app.view.shown.as_ref().unwrap();
    assert_eq!(shown.request.settings.method, Method::HybridDirectThin);
    assert!(app.render.grid_info.is_none(), "a grid was built");
    assert_eq!(shown.frame.rgba, direct.rgba);
}

/// The colour legend: its checkbox paints it over the view's right edge without rendering a new
/// frame, nothing else in the view changes, the bar's ends are the transfer function's colours
/// at the ends of its range, and the saved scene carries `render.legend`.
#[test]
fn the_legend_checkbox_paints_the_legend_over_the_view() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    assert!(h.state().view.legend.is_none());
    let id = h.state().view.shown.as_ref().unwrap().request.id;
    let before = h.render().unwrap();
    // Below the left panel's fold, as a screen reader clicks it.
    h.get_by_label("colour legend").click_accesskit();
    settle(&mut h);
    let app = h.state();
    assert!(app.doc.settings.legend);
    let shown = app.view.shown.as_ref().unwrap();
    assert_eq!(
        shown.request.id, id,
        "turning the legend on rendered a new frame"
    );
    let painted = app.view.legend.expect("the legend was painted");
    let view = app.view.view_rect.unwrap();
    assert!(
        view.contains_rect(painted.panel) && painted.panel.min.x > view.center().x,
        "{painted:?} in {view:?}"
    );
    let tf = shown.request.tf.clone();
    let after = h.render().unwrap();
    let around = painted.panel.expand(2.0);
    let mut changed = 0;
    for y in view.min.y.ceil() as u32..view.max.y.floor() as u32 {
        for x in view.min.x.ceil() as u32..view.max.x.floor() as u32 {
            let (p, q) = (before.get_pixel(x, y), after.get_pixel(x, y));
            if around.contains(egui::pos2(x as f32 + 0.5, y as f32 + 0.5)) {
                changed += usize::from(p != q);
            } else {
                assert_eq!(p, q, "view pixel ({x}, {y}) outside the legend changed");
            }
        }
    }
    let area = (painted.panel.width() * painted.panel.height()) as usize;
    assert!(
        changed > area / 5,
        "{changed} of {area} legend pixels changed"
    );
    // The bar's top row at the range's high end, its bottom row at the low end.
    let (lo, hi) = tf.domain();
    let bar = painted.bar;
    let x = bar.center().x as u32;
    for (y, value) in [(bar.min.y, hi), (bar.max.y - 1.0, lo)] {
        let c = tf.eval(value);
        let want = isovox_eval::legend::srgb8([c[0], c[1], c[2]]);
        let got = after.get_pixel(x, y as u32).0;
        let close = got[..3].iter().zip(want).all(|(g, w)| g.abs_diff(w) <= 2);
        assert!(
            close,
            "bar at y {y}: {got:?}, the colour at {value} is {want:?}"
        );
    }
    // The saved scene turns it on; turned off, it is gone.
    let scene = h.state().current_scene();
    assert!(scene.render.legend && scene.to_toml().contains("legend = true"));
    h.get_by_label("colour legend").click_accesskit();
    settle(&mut h);
    assert!(h.state().view.legend.is_none() && !h.state().current_scene().render.legend);
}
