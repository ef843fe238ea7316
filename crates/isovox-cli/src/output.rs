//! What commands write besides their colour image: progress bars, the per-pixel statistics
//! as grey images (hybrid ratio, samples per pixel), and the colour legend burnt into a PNG.

use isovox_core::Model;
use isovox_core::scene::TransferFunction;
use isovox_eval::RgbaImage;
use isovox_eval::legend::{Legend, burn_legend, field_title};
use std::path::Path;

/// A progress bar over 0..=1000 (a fraction times 1000) labelled `what`.
pub fn progress_bar(what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{percent:>3}}% {{elapsed}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Thesis fig. 5.6/5.9b: the share of grid samples per pixel as grey (white = all grid); pixels
/// without samples black. `stats` as in `Frame::stats`, row-major `w` x `h`.
pub fn hybrid_ratio_image(w: u32, h: u32, stats: &[[u32; 4]]) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| {
        let s = stats[(x + w * y) as usize];
        let t = if s[1] + s[2] == 0 {
            0.0
        } else {
            s[2] as f64 / (s[1] + s[2]) as f64
        };
        let l = isovox_eval::srgb_to_linear(t) as f32;
        [l, l, l, 1.0]
    })
}

/// Samples per pixel as grey, white = the image's `max_s`.
pub fn samples_image(w: u32, h: u32, stats: &[[u32; 4]], max_s: u32) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| {
        let t = stats[(x + w * y) as usize][0] as f32 / max_s.max(1) as f32;
        let l = isovox_eval::srgb_to_linear(t as f64) as f32;
        [l, l, l, 1.0]
    })
}

/// The share of grid samples among all samples of `stats`, in percent.
pub fn grid_percent(stats: &[[u32; 4]]) -> f64 {
    let (spline, grid) = sample_counts(stats);
    100.0 * grid as f64 / (spline + grid).max(1) as f64
}

/// (spline samples, grid samples) summed over `stats`.
pub fn sample_counts(stats: &[[u32; 4]]) -> (u64, u64) {
    let spline: u64 = stats.iter().map(|s| s[1] as u64).sum();
    let grid: u64 = stats.iter().map(|s| s[2] as u64).sum();
    (spline, grid)
}

/// Writes `image` as PNG with the colour legend of `tf` over its domain burnt in, on a panel of
/// the scene's `background`, titled with `model`'s field. Where the image is too small for a
/// legend, says so and writes the image without one.
pub fn write_png_with_legend(
    image: &RgbaImage,
    model: &Model,
    tf: &TransferFunction,
    background: [f32; 4],
    path: &Path,
) -> anyhow::Result<()> {
    let title = field_title(model.shown_name().as_deref(), model.shows_field());
    let legend = Legend::new(title, tf.domain(), |v| tf.eval(v));
    let mut png = RgbaImage::from_data(image.width, image.height, image.data.clone())?.to_srgb8();
    let [r, g, b, _] = background;
    if burn_legend(&mut png, &legend, [r, g, b])?.is_none() {
        eprintln!(
            "warning: --legend: a {}x{} image is too small for the legend; {} has none",
            image.width,
            image.height,
            path.display()
        );
    }
    isovox_eval::write_png8(&png, path)?;
    Ok(())
}
