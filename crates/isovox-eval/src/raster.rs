//! Linear float RGBA images, their 8-bit sRGB encoding, and PNG / OpenEXR I/O.

use std::path::Path;

use crate::EvalError;
use crate::color::{linear_to_srgb, srgb8_decode_table};

/// A linear-light RGBA image in f32: row-major, top row first, `data[y * width + x]`.
///
/// RGB are linear (not sRGB-encoded), 1.0 = white; alpha is straight (not premultiplied).
/// Invariant: `data.len() == width * height` (the constructors keep it; code that builds the
/// struct by hand must too: [`RgbaImage::to_srgb8`] panics and the writers return
/// [`EvalError::DataLength`] otherwise).
#[derive(Clone, Debug, PartialEq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` pixels `[r, g, b, a]`, row-major, top row first.
    pub data: Vec<[f32; 4]>,
}

impl RgbaImage {
    /// An image of transparent black.
    pub fn new(width: u32, height: u32) -> Self {
        Self::filled(width, height, [0.0; 4])
    }

    /// An image with every pixel `pixel`.
    pub fn filled(width: u32, height: u32, pixel: [f32; 4]) -> Self {
        Self {
            width,
            height,
            data: vec![pixel; pixel_count(width, height)],
        }
    }

    /// An image from `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> [f32; 4]) -> Self {
        let mut data = Vec::with_capacity(pixel_count(width, height));
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// An image from a pixel buffer; its length must be `width * height`.
    pub fn from_data(width: u32, height: u32, data: Vec<[f32; 4]>) -> Result<Self, EvalError> {
        let img = Self {
            width,
            height,
            data,
        };
        img.check()?;
        Ok(img)
    }

    /// The pixel at (x, y), or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<[f32; 4]> {
        (x < self.width && y < self.height)
            .then(|| {
                self.data
                    .get(y as usize * self.width as usize + x as usize)
                    .copied()
            })
            .flatten()
    }

    /// Mutable access to the pixel at (x, y), or `None` outside the image.
    pub fn get_mut(&mut self, x: u32, y: u32) -> Option<&mut [f32; 4]> {
        if x < self.width && y < self.height {
            self.data
                .get_mut(y as usize * self.width as usize + x as usize)
        } else {
            None
        }
    }

    /// How many pixels have a non-finite (NaN or infinite) channel, alpha included.
    pub fn non_finite_count(&self) -> usize {
        self.data
            .iter()
            .filter(|p| p.iter().any(|c| !c.is_finite()))
            .count()
    }

    /// The 8-bit sRGB encoding: RGB clamped to [0, 1] then sRGB-encoded
    /// ([`linear_to_srgb`]), alpha clamped and kept straight (not premultiplied, not
    /// composited), each rounded to the nearest of 0..=255. NaN becomes 0 (on any channel);
    /// +inf becomes 255 and -inf 0, as clamping gives. Count such pixels first with
    /// [`RgbaImage::non_finite_count`] where they mean a bug.
    ///
    /// # Panics
    /// If `data.len() != width * height`.
    pub fn to_srgb8(&self) -> image::RgbaImage {
        assert_eq!(
            self.data.len(),
            pixel_count(self.width, self.height),
            "RgbaImage: data length is not width * height ({}x{})",
            self.width,
            self.height
        );
        let mut raw = Vec::with_capacity(self.data.len() * 4);
        for p in &self.data {
            for c in &p[..3] {
                raw.push(encode_srgb8(*c));
            }
            raw.push(quantize(f64::from(clamp01(p[3]))));
        }
        image::RgbaImage::from_raw(self.width, self.height, raw)
            .unwrap_or_else(|| image::RgbaImage::new(self.width, self.height))
    }

    /// Decodes an 8-bit sRGB image to linear float (alpha / 255, straight).
    pub fn from_srgb8(img: &image::RgbaImage) -> Self {
        let table = srgb8_decode_table();
        let data = img
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                [
                    table[usize::from(r)] as f32,
                    table[usize::from(g)] as f32,
                    table[usize::from(b)] as f32,
                    f32::from(a) / 255.0,
                ]
            })
            .collect();
        Self {
            width: img.width(),
            height: img.height(),
            data,
        }
    }

    /// Writes the 8-bit sRGB encoding ([`RgbaImage::to_srgb8`]) as an RGBA PNG (creating the
    /// parent folder if needed).
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<(), EvalError> {
        self.check()?;
        write_png8(&self.to_srgb8(), path)
    }

    /// Writes linear f32 RGBA (channels R, G, B, A; values as they are, non-finite ones
    /// included) as an OpenEXR file, losslessly compressed (creating the parent folder if
    /// needed).
    pub fn write_exr(&self, path: impl AsRef<Path>) -> Result<(), EvalError> {
        let path = path.as_ref();
        self.check()?;
        ensure_parent(path)?;
        let w = self.width as usize;
        exr::prelude::write_rgba_file(path, w, self.height as usize, |x, y| {
            let p = self.data[y * w + x];
            (p[0], p[1], p[2], p[3])
        })
        .map_err(|source| exr_error(path, source))
    }

    /// Reads the first RGBA layer of an OpenEXR file as f32 (a missing alpha channel reads
    /// as 1).
    pub fn read_exr(path: impl AsRef<Path>) -> Result<Self, EvalError> {
        let path = path.as_ref();
        let img = exr::prelude::read_first_rgba_layer_from_file(
            path,
            |size, _| (size.0, size.1, vec![[0f32; 4]; size.0 * size.1]),
            |(w, _, data): &mut (usize, usize, Vec<[f32; 4]>),
             pos: exr::math::Vec2<usize>,
             (r, g, b, a): (f32, f32, f32, f32)| {
                data[pos.1 * *w + pos.0] = [r, g, b, a];
            },
        )
        .map_err(|source| exr_error(path, source))?;
        let (w, h, data) = img.layer_data.channel_data.pixels;
        let (Ok(width), Ok(height)) = (u32::try_from(w), u32::try_from(h)) else {
            return Err(exr_error(
                path,
                exr::error::Error::NotSupported("image too large".into()),
            ));
        };
        Ok(Self {
            width,
            height,
            data,
        })
    }

    fn check(&self) -> Result<(), EvalError> {
        let expected = pixel_count(self.width, self.height);
        if self.data.len() == expected {
            Ok(())
        } else {
            Err(EvalError::DataLength {
                width: self.width,
                height: self.height,
                expected,
                actual: self.data.len(),
            })
        }
    }
}

/// Reads a PNG (or any format the enabled `image` features decode) as 8-bit RGBA.
/// Gray, RGB and 16-bit files are converted (missing alpha reads as 255).
pub fn read_png(path: impl AsRef<Path>) -> Result<image::RgbaImage, EvalError> {
    let path = path.as_ref();
    let img = image::ImageReader::open(path)
        .map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            error: source,
        })?
        .with_guessed_format()
        .map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            error: source,
        })?
        .decode()
        .map_err(|source| EvalError::Image {
            path: path.to_path_buf(),
            error: source,
        })?;
    Ok(img.into_rgba8())
}

/// Writes an 8-bit RGBA image as PNG (creating the parent folder if needed).
pub fn write_png8(img: &image::RgbaImage, path: impl AsRef<Path>) -> Result<(), EvalError> {
    let path = path.as_ref();
    ensure_parent(path)?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|source| EvalError::Image {
            path: path.to_path_buf(),
            error: source,
        })
}

fn ensure_parent(path: &Path) -> Result<(), EvalError> {
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(parent) => std::fs::create_dir_all(parent).map_err(|source| EvalError::Io {
            path: parent.to_path_buf(),
            error: source,
        }),
        None => Ok(()),
    }
}

fn exr_error(path: &Path, source: exr::error::Error) -> EvalError {
    EvalError::Exr {
        path: path.to_path_buf(),
        error: source,
    }
}

fn pixel_count(width: u32, height: u32) -> usize {
    width as usize * height as usize
}

/// Clamp to [0, 1] with NaN -> 0.
fn clamp01(c: f32) -> f32 {
    if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) }
}

/// One linear channel as [`RgbaImage::to_srgb8`] encodes it (clamped, sRGB, rounded).
pub(crate) fn encode_srgb8(c: f32) -> u8 {
    quantize(linear_to_srgb(f64::from(clamp01(c))))
}

fn quantize(v: f64) -> u8 {
    (v * 255.0).round().clamp(0.0, 255.0) as u8
}
