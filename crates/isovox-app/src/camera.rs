//! Camera navigation on the scene's [`Camera`] itself (eye, target, up), so that what the app
//! shows is exactly what a saved scene file makes the CLI render.
//!
//! Orbit turns the eye about the target (yaw about the up vector, pitch about the screen's
//! right axis, stopping short of the poles), pan moves eye and target in the view plane (one
//! pixel of drag moves the target by one pixel's width at the target's distance), zoom scales
//! the eye's distance. After every change the near and far planes are refitted to the model's
//! bounding sphere as [`Camera::fit`] does, so zooming out never clips the model.

use glam::DVec3;
use isovox_core::Aabb;
use isovox_core::scene::Camera;

/// Turns the eye about the target by `yaw` (about `up`) and `pitch` (about the right axis),
/// both in radians.
pub fn orbit(cam: &mut Camera, yaw: f64, pitch: f64) {
    let up = cam.up().normalize_or(DVec3::Y);
    let target = cam.target();
    let mut offset = cam.eye() - target;
    let dist = offset.length();
    if dist <= 0.0 {
        return;
    }
    offset = glam::DQuat::from_axis_angle(up, -yaw) * offset;
    let right = offset.cross(up).normalize_or_zero();
    if right != DVec3::ZERO {
        // Keep the angle to the up vector inside (0.02, pi - 0.02) rad.
        let angle = (offset.dot(up) / dist).clamp(-1.0, 1.0).acos();
        let new_angle = (angle + pitch).clamp(0.02, std::f64::consts::PI - 0.02);
        offset = glam::DQuat::from_axis_angle(right, new_angle - angle) * offset;
    }
    cam.eye = (target + offset).to_array();
}

/// Moves eye and target in the view plane by a drag of (`dx`, `dy`) pixels on a view
/// `height_px` pixels high (the scene follows the mouse).
pub fn pan(cam: &mut Camera, dx: f64, dy: f64, height_px: f64) {
    let forward = cam.direction();
    let right = forward.cross(cam.up()).normalize_or_zero();
    let up = right.cross(forward);
    let dist = (cam.target() - cam.eye()).length();
    let per_px = 2.0 * dist * (0.5 * cam.fov_y_deg.to_radians()).tan() / height_px.max(1.0);
    let shift = (-right * dx + up * dy) * per_px;
    cam.eye = (cam.eye() + shift).to_array();
    cam.target = (cam.target() + shift).to_array();
}

/// Scales the eye's distance to the target by `factor` (< 1 moves closer).
pub fn zoom(cam: &mut Camera, factor: f64) {
    let target = cam.target();
    let offset = (cam.eye() - target) * factor.clamp(0.01, 100.0);
    if offset.length() > 1e-9 {
        cam.eye = (target + offset).to_array();
    }
}

/// Near and far planes around the bounding sphere of `bbox`, as [`Camera::fit`] sets them.
pub fn fit_clip_planes(cam: &mut Camera, bbox: &Aabb) {
    if bbox.is_empty() {
        return;
    }
    let radius = (0.5 * bbox.diagonal()).max(1e-12);
    let distance = (bbox.center() - cam.eye()).dot(cam.direction());
    let to_centre = (bbox.center() - cam.eye()).length();
    let far = 2.0 * (to_centre + radius);
    let near = (0.5 * (distance - radius)).max(1e-3 * to_centre.max(radius));
    cam.near = near.min(0.5 * far);
    cam.far = far;
}

/// The camera fitted to `bbox`, looking the way `cam` looks, keeping its up and field of view.
pub fn fit(cam: &Camera, bbox: &Aabb) -> Camera {
    let dir = cam.direction();
    let dir = if dir == DVec3::ZERO {
        DVec3::NEG_Z
    } else {
        dir
    };
    Camera::fit(bbox, dir, cam.up(), cam.fov_y_deg, cam.resolution)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn cam() -> Camera {
        isovox_core::scene::Scene::default_scene().camera
    }

    #[test]
    fn orbit_keeps_distance_and_target() {
        let mut c = cam();
        let d0 = (c.eye() - c.target()).length();
        orbit(&mut c, 0.7, -0.3);
        let d1 = (c.eye() - c.target()).length();
        assert!((d0 - d1).abs() < 1e-12 * d0.max(1.0));
        assert_eq!(c.target, cam().target);
        assert_ne!(c.eye, cam().eye);
    }

    #[test]
    fn pitch_stops_short_of_the_pole() {
        let mut c = cam();
        orbit(&mut c, 0.0, 10.0);
        let cosine = c.direction().dot(c.up().normalize());
        assert!(cosine.abs() < 1.0, "view direction parallel to up");
    }

    #[test]
    fn pan_moves_eye_and_target_together() {
        let mut c = cam();
        let before = c.eye() - c.target();
        pan(&mut c, 10.0, 5.0, 192.0);
        assert!(((c.eye() - c.target()) - before).length() < 1e-12);
        assert_ne!(c.target, cam().target);
    }

    #[test]
    fn zoom_out_keeps_the_model_inside_the_clip_planes() {
        let model = isovox_core::builtin::by_name("twisted_bar").unwrap();
        let mut c = cam();
        zoom(&mut c, 20.0);
        fit_clip_planes(&mut c, &model.bbox());
        let d = (model.bbox().center() - c.eye()).length();
        let r = 0.5 * model.bbox().diagonal();
        assert!(c.near < d - r && c.far > d + r, "{c:?}");
    }
}
