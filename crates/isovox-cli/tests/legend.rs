//! `isovox render --legend` as a user runs it: the legend is burnt into the PNG's panel at the
//! right edge and nowhere else (the ray-cast image does not move), its bar's ends are the
//! transfer function's colours at the ends of its range, the EXR stays the data, and the
//! scene's `render.legend = true` gives the same PNG as the flag.
#![allow(clippy::unwrap_used)]

use isovox_core::scene::{DEFAULT_SCENE_TOML, Scene};
use isovox_eval::RgbaImage;
use isovox_eval::legend::{Legend, LegendLayout, field_title};
use std::path::Path;
use std::process::Command;

fn render(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_isovox"))
        .arg("render")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "render {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_string()
}

/// The 8-bit sRGB pixel a linear colour is written as.
fn srgb8(c: [f32; 4]) -> [u8; 4] {
    RgbaImage::filled(1, 1, [c[0], c[1], c[2], 1.0])
        .to_srgb8()
        .get_pixel(0, 0)
        .0
}

#[test]
fn the_legend_changes_its_panel_alone_and_shows_the_transfer_function() {
    let dir = std::env::temp_dir().join(format!("isovox-cli-legend-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (plain, legend) = (path(&dir, "plain.png"), path(&dir, "legend.png"));
    let (plain_exr, legend_exr) = (path(&dir, "plain.exr"), path(&dir, "legend.exr"));
    render(&["-o", &plain, "--exr", &plain_exr]);
    render(&["--legend", "-o", &legend, "--exr", &legend_exr]);
    let a = isovox_eval::read_png(&plain).unwrap();
    let b = isovox_eval::read_png(&legend).unwrap();
    assert_eq!(b.dimensions(), (256, 192));

    // The legend the command draws: the default scene's field and transfer function.
    let scene = Scene::default_scene();
    let model = scene.load_model().unwrap().model;
    let tf = scene.transfer_function(model.field_range()).unwrap();
    let title = field_title(model.field_name.as_deref(), model.has_field());
    let expected = Legend::new(title, tf.domain(), |v| tf.eval(v));
    let layout = LegendLayout::new(&expected, 256, 192).unwrap().unwrap();
    let panel = layout.panel;
    assert!(panel.x + panel.width <= 256 && panel.x >= 128, "{panel:?}");

    let mut changed = 0;
    for (x, y, p) in a.enumerate_pixels() {
        let q = b.get_pixel(x, y);
        if panel.contains(x, y) {
            changed += usize::from(p != q);
        } else {
            assert_eq!(
                p, q,
                "pixel ({x}, {y}) outside the legend {panel:?} changed"
            );
        }
    }
    let area = (panel.width * panel.height) as usize;
    assert!(
        changed > area / 5,
        "{changed} of {area} panel pixels changed"
    );

    // The bar's top row is the colour at the range's high end, its bottom row at the low end.
    let bar = layout.bar;
    let (lo, hi) = tf.domain();
    for (row, value) in [(bar.y, hi), (bar.y + bar.height - 1, lo)] {
        let want = srgb8(tf.eval(value));
        for x in bar.x..bar.x + bar.width {
            let got = b.get_pixel(x, row).0;
            let close = got.iter().zip(want).all(|(g, w)| g.abs_diff(w) <= 2);
            assert!(
                close,
                "bar ({x}, {row}) is {got:?}, the colour at {value} is {want:?}"
            );
        }
    }

    // The EXR is the data: the same with and without the legend.
    let exr = |p: &str| RgbaImage::read_exr(p).unwrap();
    assert_eq!(exr(&plain_exr), exr(&legend_exr));

    // The scene's key does what the flag does.
    let text = DEFAULT_SCENE_TOML.replacen("[render]\n", "[render]\nlegend = true\n", 1);
    assert!(text.contains("legend = true"));
    let scene_file = path(&dir, "legend.toml");
    std::fs::write(&scene_file, text).unwrap();
    let from_scene = path(&dir, "from_scene.png");
    render(&[&scene_file, "-o", &from_scene]);
    assert_eq!(isovox_eval::read_png(&from_scene).unwrap(), b);
    std::fs::remove_dir_all(&dir).ok();
}
