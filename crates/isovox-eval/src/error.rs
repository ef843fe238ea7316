//! The crate's error type.

use std::path::PathBuf;

/// What can go wrong in this crate. I/O errors name the file.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    // The messages include their cause, so the cause is not also exposed as `source()` (anyhow's
    // `{:#}` would print it twice: "out: Is a directory (os error 21): Is a directory ...").
    /// Creating a folder or opening a file failed.
    #[error("{path}: {error}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// Encoding or decoding a PNG (or another format the `image` crate handles) failed.
    #[error("{path}: {error}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: image::ImageError,
    },
    /// Reading or writing an OpenEXR file failed.
    #[error("{path}: OpenEXR: {error}")]
    Exr {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: exr::error::Error,
    },
    /// Two images that must have the same size do not.
    #[error("image sizes differ: {a_width}x{a_height} vs {b_width}x{b_height}")]
    SizeMismatch {
        /// Width of the first image.
        a_width: u32,
        /// Height of the first image.
        a_height: u32,
        /// Width of the second image.
        b_width: u32,
        /// Height of the second image.
        b_height: u32,
    },
    /// A pixel buffer's length is not width * height.
    #[error("{width}x{height} image needs {expected} pixels, got {actual}")]
    DataLength {
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
        /// width * height.
        expected: usize,
        /// The buffer's length.
        actual: usize,
    },
    /// Drawing a plot failed.
    #[error("{path}: plotting: {message}")]
    Plot {
        /// The plot's file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The legend's text could not be drawn (its embedded font did not load).
    #[error("legend text: {message}")]
    Font {
        /// What went wrong.
        message: String,
    },
}
