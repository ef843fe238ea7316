//! The app's errors: saving images, scenes and screenshots, and a transfer function that does
//! not resolve. Their messages name the file and the problem; the window shows them as they are.

use std::path::PathBuf;

/// Why a file was not written.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error("no frame rendered yet")]
    NoFrame,
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Image {
        path: PathBuf,
        source: isovox_eval::EvalError,
    },
    #[error("screenshot: wrong pixel count")]
    ScreenshotSize,
    #[error("{}: cannot write screenshot: {source}", path.display())]
    Screenshot {
        path: PathBuf,
        source: image::ImageError,
    },
}

/// The transfer function as edited does not resolve to one the renderer takes.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TransferFunctionError(pub String);
