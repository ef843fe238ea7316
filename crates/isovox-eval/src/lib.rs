//! Evaluation crate of isovox (no GPU dependency): how close is a rendering to its reference?
//!
//! - [`color`]: sRGB <-> linear and RGB -> CIELAB exactly as scikit-image's `rgb2lab`
//!   (the conversion the thesis used), so that dE values are comparable with its tables;
//! - [`ciede2000()`]: the CIEDE2000 colour difference (kL = kC = kH = 1), a transcription of
//!   scikit-image's `deltaE_ciede2000`, checked on Sharma's 34 pairs;
//! - [`RgbaImage`]: linear float RGBA images, their sRGB 8-bit encoding, PNG and EXR I/O;
//! - [`delta_e_image`] / [`DeltaE`]: per-pixel dE00 between two 8-bit images with max, mean and
//!   variance, the thesis' colour-coded dE map (table 3.1) and its gates
//!   ([`MEAN_GATE`], [`MAX_GATE`]);
//! - [`compare_to_reference`]: a reference-image check for tests with a bless switch;
//! - [`sweep`] and [`plot`]: the accuracy/time sweep's tables, summary and plots;
//! - [`legend`]: the colour legend (scalar bar) of a rendering: nice ticks, the transfer
//!   function's colours along its range, and the legend burnt into a PNG.

pub mod ciede2000;
pub mod color;
mod compare;
mod delta;
mod error;
pub mod legend;
pub mod plot;
mod raster;
pub mod sweep;

pub use ciede2000::{ciede2000, ciede2000_srgb8};
pub use color::{linear_rgb_to_lab, linear_to_srgb, srgb_to_linear, srgb8_to_lab, xyz_to_lab};
pub use compare::{Gates, compare_to_reference, sibling_path};
pub use delta::{
    COLOR_BLUE, COLOR_GREEN, COLOR_GREY, COLOR_RED, DeltaE, MAX_GATE, MEAN_GATE, delta_e_class,
    delta_e_color, delta_e_image,
};
pub use error::EvalError;
pub use raster::{RgbaImage, read_png, write_png8};

/// The `image` crate this crate's API uses (`image::RgbaImage` is its 8-bit RGBA buffer).
pub use image;
