//! The legend burnt into an image, without a GPU: only its panel changes, the bar's ends are the
//! colour map's ends exactly as `to_srgb8` encodes them, the opacity strip follows alpha, the
//! sizes follow the image's height, the ink suits the background, and an image too small for a
//! legend is left alone.
#![allow(clippy::unwrap_used)]

use isovox_eval::RgbaImage;
use isovox_eval::legend::{Legend, LegendLayout, PixelRect, burn_legend};

/// Blue to red, opacity rising from 0 to 1.
fn map(v: f64) -> [f32; 4] {
    let t = (v / 250.0).clamp(0.0, 1.0) as f32;
    [t, 0.2, 1.0 - t, t]
}

fn legend() -> Legend {
    Legend::new("von Mises", (0.0, 250.0), map)
}

/// A busy image: every pixel different, some of them translucent.
fn busy(width: u32, height: u32) -> image::RgbaImage {
    image::RgbaImage::from_fn(width, height, |x, y| {
        image::Rgba([
            (x * 7) as u8,
            (y * 5) as u8,
            ((x + y) * 3) as u8,
            128 + (x % 128) as u8,
        ])
    })
}

fn encoded(c: [f32; 4]) -> [u8; 4] {
    RgbaImage::filled(1, 1, [c[0], c[1], c[2], 1.0])
        .to_srgb8()
        .get_pixel(0, 0)
        .0
}

#[test]
fn only_the_panel_changes_and_it_is_opaque() {
    let before = busy(256, 192);
    let mut after = before.clone();
    let layout = burn_legend(&mut after, &legend(), [1.0; 3])
        .unwrap()
        .unwrap();
    let panel = layout.panel;
    assert_eq!(panel.x + panel.width + 5, 256, "{panel:?}");
    for (x, y, p) in after.enumerate_pixels() {
        if panel.contains(x, y) {
            assert_eq!(p.0[3], 255, "({x}, {y})");
        } else {
            assert_eq!(p, before.get_pixel(x, y), "({x}, {y})");
        }
    }
    for inner in [layout.bar, layout.opacity] {
        assert!(contains(panel, inner), "{inner:?} outside {panel:?}");
    }
}

fn contains(outer: PixelRect, inner: PixelRect) -> bool {
    inner.x > outer.x
        && inner.y > outer.y
        && inner.x + inner.width < outer.x + outer.width
        && inner.y + inner.height < outer.y + outer.height
}

#[test]
fn the_bar_runs_from_the_low_end_at_the_bottom_to_the_high_end_at_the_top() {
    let mut img = busy(512, 384);
    let layout = burn_legend(&mut img, &legend(), [1.0; 3]).unwrap().unwrap();
    let bar = layout.bar;
    let bottom = bar.y + bar.height - 1;
    for x in bar.x..bar.x + bar.width {
        assert_eq!(img.get_pixel(x, bar.y).0, encoded(map(250.0)));
        assert_eq!(img.get_pixel(x, bottom).0, encoded(map(0.0)));
    }
    // The middle row is the middle colour (between two samples: within a sample's step).
    let mid = img.get_pixel(bar.x, bar.y + (bar.height - 1) / 2).0;
    let want = encoded(map(125.0));
    assert!(
        mid.iter().zip(want).all(|(a, b)| a.abs_diff(b) <= 3),
        "{mid:?} vs {want:?}"
    );
    // Opacity 1 at the top fills the strip, 0 at the bottom leaves it empty.
    let strip = layout.opacity;
    let row = |y: u32| -> Vec<[u8; 4]> {
        (strip.x..strip.x + strip.width)
            .map(|x| img.get_pixel(x, y).0)
            .collect()
    };
    let (top, empty) = (row(strip.y), row(strip.y + strip.height - 1));
    assert!(top.iter().all(|p| p[0] < 128), "{top:?}");
    assert!(empty.iter().all(|p| p[0] > 200), "{empty:?}");
}

#[test]
fn sizes_follow_the_image_height() {
    let small = LegendLayout::new(&legend(), 256, 192).unwrap().unwrap();
    let large = LegendLayout::new(&legend(), 512, 384).unwrap().unwrap();
    assert_eq!(small.font_px, 12);
    assert_eq!(large.font_px, 24);
    assert!(large.bar.height >= 2 * small.bar.height - 1);
    assert!(large.panel.width > small.panel.width);
    // Narrow and tall: the text shrinks until the panel takes at most half the width.
    let narrow = LegendLayout::new(&legend(), 160, 480).unwrap().unwrap();
    assert!(
        narrow.font_px < 30 && narrow.panel.width <= 80,
        "{narrow:?}"
    );
}

#[test]
fn an_image_too_small_is_left_alone() {
    let before = busy(48, 36);
    let mut after = before.clone();
    assert!(
        burn_legend(&mut after, &legend(), [1.0; 3])
            .unwrap()
            .is_none()
    );
    assert_eq!(after, before);
}

#[test]
fn the_ink_is_dark_on_light_and_light_on_dark() {
    for (background, dark_ink) in [([1.0f32; 3], true), ([0.01, 0.01, 0.03], false)] {
        let mut img = image::RgbaImage::from_pixel(256, 192, image::Rgba([128, 128, 128, 255]));
        let layout = burn_legend(&mut img, &legend(), background)
            .unwrap()
            .unwrap();
        let p = layout.panel;
        let labels = PixelRect {
            x: layout.bar.x + layout.bar.width + 2,
            width: p.x + p.width - layout.bar.x - layout.bar.width - 2,
            ..layout.bar
        };
        let lum = |x: u32, y: u32| img.get_pixel(x, y).0[1];
        let ink = (labels.y..labels.y + labels.height)
            .flat_map(|y| (labels.x..labels.x + labels.width).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                if dark_ink {
                    lum(x, y) < 100
                } else {
                    lum(x, y) > 160
                }
            })
            .count();
        assert!(ink > 30, "{background:?}: {ink} ink pixels");
    }
}

#[test]
fn legends_of_odd_ranges_draw_without_panicking() {
    for range in [
        (5.0, 5.0),
        (250.0, 0.0),
        (f64::NAN, 1.0),
        (-1e308, 1e308),
        (1.0, 1.0 + 1e-9),
    ] {
        let mut img = busy(256, 192);
        let l = Legend::new("w", range, map);
        let layout = burn_legend(&mut img, &l, [1.0; 3]).unwrap();
        assert!(layout.is_some(), "{range:?}");
    }
}
