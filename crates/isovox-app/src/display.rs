//! The image the view shows for its mode (colour, hybrid ratio, samples per pixel, dE against
//! the reference) and the texture it is painted from.

use crate::app::IsovoxApp;
use crate::state::{DeltaEStats, ViewMode, ViewTexture};
use egui::{Color32, TextureHandle, TextureOptions};

impl IsovoxApp {
    /// The image the view shows for the current mode.
    fn display_image(&mut self) -> Option<egui::ColorImage> {
        let shown = self.view.shown.as_ref()?;
        let f = &shown.frame;
        let (w, h) = (f.width as usize, f.height as usize);
        let grey = |t: f64| {
            let v = (t.clamp(0.0, 1.0) * 255.0).round() as u8;
            Color32::from_gray(v)
        };
        let colour = || {
            let img = isovox_eval::RgbaImage {
                width: f.width,
                height: f.height,
                data: f.rgba.clone(),
            }
            .to_srgb8();
            egui::ColorImage::from_rgba_unmultiplied([w, h], img.as_raw())
        };
        Some(match self.view.mode {
            ViewMode::Colour => colour(),
            ViewMode::HybridRatio => egui::ColorImage::new(
                [w, h],
                f.stats
                    .iter()
                    .map(|s| {
                        let n = s[1] + s[2];
                        grey(if n == 0 { 0.0 } else { s[2] as f64 / n as f64 })
                    })
                    .collect(),
            ),
            ViewMode::SamplesPerPixel => {
                let max = f.max_samples().max(1) as f64;
                egui::ColorImage::new(
                    [w, h],
                    f.stats.iter().map(|s| grey(s[0] as f64 / max)).collect(),
                )
            }
            ViewMode::DeltaE => {
                if !self.reference_matches() {
                    self.delta_e.stats = None;
                    return Some(colour());
                }
                let (_, reference) = self.delta_e.reference.as_ref()?;
                let img = isovox_eval::RgbaImage {
                    width: f.width,
                    height: f.height,
                    data: f.rgba.clone(),
                };
                match isovox_eval::delta_e_image(&img.to_srgb8(), &reference.to_srgb8()) {
                    Ok(de) => {
                        self.delta_e.stats = Some(DeltaEStats {
                            max: de.max,
                            mean: de.mean,
                            variance: de.variance,
                        });
                        let map = de.color_map();
                        egui::ColorImage::from_rgba_unmultiplied(
                            [map.width() as usize, map.height() as usize],
                            map.as_raw(),
                        )
                    }
                    Err(e) => {
                        self.messages.error = Some(format!("dE: {e}"));
                        colour()
                    }
                }
            }
        })
    }

    /// The view's texture, rebuilt when the frame or the mode changed.
    pub(crate) fn view_texture(&mut self) -> Option<TextureHandle> {
        let key = (self.view.mode, self.render.done_id);
        if self.view.texture_key != Some(key) {
            let img = self.display_image()?;
            match &mut self.view.texture {
                Some(t) => t.0.set(img, TextureOptions::LINEAR),
                None => {
                    self.view.texture = Some(ViewTexture(self.egui_ctx.load_texture(
                        "isovox-view",
                        img,
                        TextureOptions::LINEAR,
                    )))
                }
            }
            self.view.texture_key = Some(key);
        }
        self.view.texture.as_ref().map(|t| t.0.clone())
    }

    /// The view's texture as RGBA8 pixels (tests: what the view shows).
    pub fn view_pixels(&mut self) -> Option<egui::ColorImage> {
        self.display_image()
    }
}
