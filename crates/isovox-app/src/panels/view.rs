//! The central view: mouse and keys move the camera, the panel's size sets the render size,
//! and the view's texture is painted over it, with the colour legend where it is on.

use crate::app::IsovoxApp;
use crate::state::ViewMode;
use egui::{Color32, Rect, Sense};

impl IsovoxApp {
    pub(crate) fn view_ui(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.view.view_rect = Some(rect);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        let ppp = ui.ctx().pixels_per_point();
        let mut moved = self.mouse_moves_camera(ui, &response, rect);
        // The script's orbit, from the first frame on (the grid is built by then), moving
        // until its last step's frame is in.
        let orbiting =
            self.view.shown.is_some() && (self.script.as_ref()).is_some_and(|s| !s.orbit.done());
        if let Some(s) = &mut self.script
            && self.view.shown.is_some()
            && s.orbit.step(self.render.is_idle())
        {
            crate::camera::orbit(&mut self.doc.camera, crate::app::ORBIT_STEP, 0.0);
            moved = true;
        }
        if response.hovered() && !ui.ctx().egui_wants_keyboard_input() {
            moved |= self.keys_move_camera(ui, rect);
        }
        if moved {
            let bbox = self.doc.model.model.bbox();
            crate::camera::fit_clip_planes(&mut self.doc.camera, &bbox);
        }
        let now = ui.input(|i| i.time);
        if moved || response.dragged() || orbiting {
            self.view.last_interaction = now;
        }
        let interactive = now - self.view.last_interaction < 0.25;
        if interactive {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(300));
        }
        let scale = self.view.render_scale;
        let full = [
            ((rect.width() * ppp * scale).round() as u32).max(8),
            ((rect.height() * ppp * scale).round() as u32).max(8),
        ];
        if !interactive {
            self.view.last_view_size = full;
        }
        self.submit_if_changed(full, interactive);
        self.paint_view(ui, rect);
    }

    /// Drag: orbit (right/middle button or shift: pan); scroll: zoom. Whether the camera moved.
    fn mouse_moves_camera(&mut self, ui: &egui::Ui, response: &egui::Response, rect: Rect) -> bool {
        let camera = &mut self.doc.camera;
        let mut moved = false;
        let drag = response.drag_delta();
        if response.dragged() {
            let pan = response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
                || ui.input(|i| i.modifiers.shift);
            if drag != egui::Vec2::ZERO {
                if pan {
                    crate::camera::pan(camera, drag.x as f64, drag.y as f64, rect.height() as f64);
                } else {
                    crate::camera::orbit(camera, drag.x as f64 * 0.01, -drag.y as f64 * 0.01);
                }
            }
            moved = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                crate::camera::zoom(camera, (-scroll as f64 * 0.002).exp());
                moved = true;
            }
        }
        moved
    }

    /// Arrows: orbit (shift: pan), +/-: zoom, R: the scene's camera, F: fit. Whether the camera
    /// moved by orbit, pan or zoom.
    fn keys_move_camera(&mut self, ui: &egui::Ui, rect: Rect) -> bool {
        let bbox = self.doc.model.model.bbox();
        let camera = &mut self.doc.camera;
        let mut moved = false;
        let step = 5f64.to_radians();
        let (shift, keys) = ui.input(|i| {
            (
                i.modifiers.shift,
                [
                    i.key_pressed(egui::Key::ArrowLeft),
                    i.key_pressed(egui::Key::ArrowRight),
                    i.key_pressed(egui::Key::ArrowUp),
                    i.key_pressed(egui::Key::ArrowDown),
                    i.key_pressed(egui::Key::Plus) || i.key_pressed(egui::Key::Equals),
                    i.key_pressed(egui::Key::Minus),
                    i.key_pressed(egui::Key::R),
                    i.key_pressed(egui::Key::F),
                ],
            )
        });
        let dirs = [(-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0)];
        for (k, (dx, dy)) in keys.iter().zip(dirs) {
            if *k {
                if shift {
                    crate::camera::pan(camera, dx * 20.0, -dy * 20.0, rect.height() as f64);
                } else {
                    crate::camera::orbit(camera, dx * step, dy * step);
                }
                moved = true;
            }
        }
        if keys[4] {
            crate::camera::zoom(camera, 0.9);
            moved = true;
        }
        if keys[5] {
            crate::camera::zoom(camera, 1.0 / 0.9);
            moved = true;
        }
        if keys[6] {
            *camera = self.doc.scene.camera.clone();
        }
        if keys[7] {
            *camera = crate::camera::fit(camera, &bbox);
        }
        moved
    }

    /// The frame (or "rendering..." before the first) over the view's background, and the colour
    /// legend over the frame where it is on.
    fn paint_view(&mut self, ui: &egui::Ui, rect: Rect) {
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(30));
        self.view.legend = None;
        if let Some(tex) = self.view_texture() {
            painter.image(
                tex.id(),
                rect,
                Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                Color32::WHITE,
            );
            self.paint_legend(&painter, rect);
        } else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "rendering...",
                egui::FontId::proportional(16.0),
                Color32::LIGHT_GRAY,
            );
        }
    }

    /// The legend of the frame shown, in the colour view only (the other views' colours are no
    /// transfer function's).
    fn paint_legend(&mut self, painter: &egui::Painter, rect: Rect) {
        if !self.doc.settings.legend || self.view.mode != ViewMode::Colour {
            return;
        }
        let Some(shown) = &self.view.shown else {
            return;
        };
        let request = &shown.request;
        let legend = crate::legend::legend_of(request);
        let [r, g, b, _] = request.background;
        self.view.legend = crate::legend::paint(painter, rect, &legend, [r, g, b]);
    }
}
