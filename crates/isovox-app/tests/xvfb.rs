//! A real window under Xvfb: the app binary renders frames of the default scene, takes a
//! screenshot of its window (eframe's `ViewportCommand::Screenshot`), writes it and quits; the
//! test checks the exit status and that the screenshot shows the volume.
//!
//! Without `xvfb-run` the test is skipped, except with `CI` set, where it fails. Without a GPU
//! adapter it is skipped (CI: fails), as every GPU test.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn xvfb_run() -> Option<std::path::PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("xvfb-run"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set and xvfb-run is not installed (apt-get install xvfb)"
        );
        eprintln!("skipped: xvfb-run not found");
    }
    found
}

#[test]
fn the_app_renders_in_a_real_window_and_quits() {
    let Some(xvfb) = xvfb_run() else { return };
    if isovox_gpu::device::test_context().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("isovox-app-xvfb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("window.png");
    let _ = std::fs::remove_file(&shot);
    let t = std::time::Instant::now();
    let out = Command::new(xvfb)
        .args(["-a", "-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_isovox-desktop"))
        .args(["--frames", "2", "--quit", "--window", "800x600"])
        .arg("--screenshot")
        .arg(&shot)
        .env_remove("WAYLAND_DISPLAY")
        .env(
            "XDG_RUNTIME_DIR",
            std::env::var_os("XDG_RUNTIME_DIR").unwrap_or_else(|| dir.clone().into()),
        )
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!(
        "app under Xvfb: {:.1} s, status {:?}\n{stderr}",
        t.elapsed().as_secs_f64(),
        out.status
    );
    assert!(out.status.success(), "the app failed: {stderr}");
    assert!(stderr.contains("frame 2 of 2"), "{stderr}");
    let img = image::open(&shot).unwrap().to_rgba8();
    assert!(
        img.width() >= 700 && img.height() >= 500,
        "{:?}",
        img.dimensions()
    );
    // The rainbow bar: saturated colours (the UI itself is grey).
    let coloured = img
        .pixels()
        .filter(|p| {
            let [r, g, b, _] = p.0;
            let (max, min) = (r.max(g).max(b), r.min(g).min(b));
            max - min > 60
        })
        .count();
    assert!(
        coloured > 2000,
        "{coloured} coloured pixels in the screenshot"
    );
}

#[test]
fn without_a_display_the_app_says_so_and_points_to_the_cli() {
    let out = Command::new(env!("CARGO_BIN_EXE_isovox-desktop"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("DISPLAY") && stderr.contains("WAYLAND_DISPLAY"),
        "{stderr}"
    );
    assert!(stderr.contains("isovox-cli -- render"), "{stderr}");
}
