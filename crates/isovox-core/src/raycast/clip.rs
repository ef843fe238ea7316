//! Clipping planes: the part of a ray every plane keeps, and of a segment within it. A segment
//! cut by a plane starts (or ends) with a Newton sample on the plane (a cut face), so that the
//! cut shows the field there rather than the boundary's.

use crate::scene::MAX_CLIP_PLANES;
use glam::DVec3;

/// Clipping planes as unit normal and offset, `(n, c)` in `planes[k] = [n.x, n.y, n.z, c]`: a
/// point `x` is kept where `dot(n, x) <= c` for every plane (world coordinates).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clip {
    pub planes: [[f64; 4]; MAX_CLIP_PLANES],
    pub count: u32,
}

impl Clip {
    /// The first [`MAX_CLIP_PLANES`] of `planes` (validated scenes have no more).
    pub fn new(planes: &[crate::scene::ClipPlane]) -> Self {
        let mut clip = Self::default();
        for (dst, p) in clip.planes.iter_mut().zip(planes) {
            let (n, c) = p.unit();
            *dst = [n.x, n.y, n.z, c];
            clip.count += 1;
        }
        clip
    }

    /// The interval `[t0, t1]` of the ray `origin + t dir` that every plane keeps (`t0 > t1`:
    /// none). `t0 = -inf`, `t1 = inf` where nothing clips. Twin of `clip_interval` in
    /// clip.wgsl.
    pub fn interval(&self, origin: DVec3, dir: DVec3) -> (f64, f64) {
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for p in &self.planes[..self.count as usize] {
            let n = DVec3::new(p[0], p[1], p[2]);
            let den = n.dot(dir);
            let num = p[3] - n.dot(origin);
            if den > 0.0 {
                t1 = t1.min(num / den);
            } else if den < 0.0 {
                t0 = t0.max(num / den);
            } else if num < 0.0 {
                // Parallel and outside.
                t0 = f64::INFINITY;
            }
        }
        (t0, t1)
    }
}

/// The part `[l_in, l_out]` of a segment's span `[lambda_in, lambda_out]` that the clipping
/// interval `clip = (t0, t1)` ([`Clip::interval`]) keeps (empty where `l_in > l_out`). Twin of
/// `clip_span` in clip.wgsl.
pub fn clip_span(lambda_in: f64, lambda_out: f64, clip: (f64, f64)) -> (f64, f64) {
    (lambda_in.max(clip.0), lambda_out.min(clip.1))
}
