//! What the app's tests share: the headless window on wgpu (egui_kittest), waiting for the
//! render worker, and `../shared/data`.
#![allow(clippy::unwrap_used, dead_code)]

use egui_kittest::Harness;
use isovox_app::{AppOptions, IsovoxApp};
use std::path::{Path, PathBuf};

/// The GPU is there, or (outside CI) the test is skipped.
pub fn have_gpu() -> bool {
    isovox_gpu::device::test_context().is_some()
}

/// The app without a window (its state and methods alone), on the default scene.
pub fn headless_app() -> IsovoxApp {
    IsovoxApp::new(&egui::Context::default(), &AppOptions::default(), None).unwrap()
}

/// The app in an 800x600 window at `render_scale`, settled.
pub fn harness_at(render_scale: f32) -> Harness<'static, IsovoxApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(800.0, 600.0))
        .with_accessibility_check(false)
        .wgpu()
        .build_eframe(move |cc| {
            IsovoxApp::new(
                &cc.egui_ctx,
                &AppOptions {
                    render_scale: Some(render_scale),
                    ..Default::default()
                },
                None,
            )
            .unwrap()
        });
    settle(&mut h);
    h
}

/// UI passes and waits for the worker (and a loading time level) until a pass sends nothing
/// new.
pub fn settle(h: &mut Harness<'static, IsovoxApp>) {
    for _ in 0..20 {
        h.run_steps(2);
        if h.state().is_idle() {
            h.run_steps(1);
            if h.state().is_idle() {
                return;
            }
        }
        h.state_mut().wait_idle();
    }
    panic!("the app did not settle");
}

/// `../shared/data` (from the repository root), or `None` outside CI with a message.
pub fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set and ../shared/data is missing"
        );
        eprintln!("skipped: ../shared not found");
        None
    }
}
