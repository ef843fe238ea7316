//! The scene's perspective camera and the camera fitted to a bounding box.

use crate::volume::Aabb;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A perspective pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub eye: [f64; 3],
    /// Default: the origin.
    #[serde(default)]
    pub target: [f64; 3],
    /// Default: +y. Must not be parallel to the view direction.
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view in degrees, in (0, 180). Default 45.
    #[serde(default = "default_fov")]
    pub fov_y_deg: f64,
    /// Image width and height in pixels, each 1..=16384. Default 256 x 192.
    #[serde(default = "default_resolution")]
    pub resolution: [u32; 2],
    /// Near and far clipping distances along the view direction, 0 < near < far.
    #[serde(default = "default_near")]
    pub near: f64,
    #[serde(default = "default_far")]
    pub far: f64,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    45.0
}
/// The default image size (4:3, small enough for CPU reference renders).
pub const DEFAULT_RESOLUTION: [u32; 2] = [256, 192];
fn default_resolution() -> [u32; 2] {
    DEFAULT_RESOLUTION
}
fn default_near() -> f64 {
    0.01
}
fn default_far() -> f64 {
    100.0
}

impl Camera {
    pub fn eye(&self) -> DVec3 {
        DVec3::from_array(self.eye)
    }
    pub fn target(&self) -> DVec3 {
        DVec3::from_array(self.target)
    }
    pub fn up(&self) -> DVec3 {
        DVec3::from_array(self.up)
    }
    /// Unit view direction (target - eye), or zero if they coincide.
    pub fn direction(&self) -> DVec3 {
        (self.target() - self.eye()).normalize_or_zero()
    }
    /// Width / height.
    pub fn aspect(&self) -> f64 {
        self.resolution[0] as f64 / self.resolution[1].max(1) as f64
    }

    /// A camera looking along `view_dir` at the centre of `bbox`, far enough that the bounding
    /// sphere fits the narrower field of view, with near/far bracketing the sphere.
    pub fn fit(
        bbox: &Aabb,
        view_dir: DVec3,
        up: DVec3,
        fov_y_deg: f64,
        resolution: [u32; 2],
    ) -> Camera {
        let center = bbox.center();
        let radius = (0.5 * bbox.diagonal()).max(1e-12);
        let aspect = resolution[0] as f64 / resolution[1].max(1) as f64;
        let half_y = 0.5 * fov_y_deg.to_radians();
        let half_x = (half_y.tan() * aspect).atan();
        let half = half_y.min(half_x);
        let distance = radius / half.sin();
        let dir = view_dir.normalize_or(DVec3::NEG_Z);
        let eye = center - dir * distance;
        Camera {
            eye: eye.to_array(),
            target: center.to_array(),
            up: up.to_array(),
            fov_y_deg,
            resolution,
            near: (0.5 * (distance - radius)).max(1e-3 * distance),
            far: 2.0 * (distance + radius),
        }
    }
}
