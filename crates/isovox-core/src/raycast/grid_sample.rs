//! Sampling the voxel grid (thesis 3.5, 5.2), the twin of grid_sample.wgsl: trilinear
//! interpolation of the premultiplied voxels `(rho * valid, valid)` ([`crate::voxel`]), a sample
//! valid only where every voxel it touches is, the gradient by differences, and the mip level
//! the geometric criterion allows (eq. 5.6/5.7: the pixel-frustum radius `0.5 min(eps_w, eps_h)`
//! against a level's voxel diagonal `V_d`).
//!
//! In f64 on the grid's f32 voxels, in world coordinates: the GPU samples the same voxels in
//! f32, model-local, with the sampler's (or its own) trilinear weights.

use super::View;
use crate::voxel::{CpuGrid, GridSpec, downsample};
use glam::DVec3;

/// Validity a grid sample needs: the trilinear weights of its valid voxels sum to at least
/// this, i.e. all eight voxels are valid (the weights sum to 1 up to rounding).
pub const GRID_VALID: f64 = 1.0 - 1e-4;

/// A voxel grid and its mip levels on the CPU: level 0 is the voxelizer's, level `l` averages
/// level `l - 1` ([`downsample`], the twin of the GPU's mip pass), so a coarse voxel's second
/// channel is the fraction of valid fine voxels under it.
#[derive(Clone, Debug, PartialEq)]
pub struct GridLevels {
    pub spec: GridSpec,
    /// Per level, its voxels `(rho * valid, valid)`, x fastest
    /// ([`GridSpec::level_res`]).
    pub levels: Vec<Vec<[f32; 2]>>,
}

impl GridLevels {
    /// `grid` with `levels` mip levels (at least 1, at most [`GridSpec::full_mip_count`]).
    pub fn new(grid: &CpuGrid, levels: u32) -> Self {
        let spec = grid.spec;
        let n = levels.clamp(1, spec.full_mip_count().max(1));
        let mut out = vec![grid.data.clone()];
        for l in 1..n {
            let coarse = downsample(
                &out[l as usize - 1],
                spec.level_res(l - 1),
                spec.level_res(l),
            );
            out.push(coarse);
        }
        Self { spec, levels: out }
    }

    /// Mip levels held.
    pub fn level_count(&self) -> u32 {
        self.levels.len() as u32
    }

    /// Voxel diagonal `V_d` of `level` (the criterion's threshold). Twin of `voxel_diagonal`.
    pub fn voxel_diagonal(&self, level: u32) -> f64 {
        self.spec.voxel_diagonal(level)
    }

    /// Voxel `q` of `level`, or the invalid border `(0, 0)` outside the level. Twin of
    /// `texel_or_border`.
    pub fn texel_or_border(&self, q: [i64; 3], level: u32) -> [f64; 2] {
        let dims = self.spec.level_res(level).map(i64::from);
        if (0..3).any(|a| q[a] < 0 || q[a] >= dims[a]) {
            return [0.0; 2];
        }
        let v = self.levels[level as usize][(q[0] + dims[0] * (q[1] + dims[1] * q[2])) as usize];
        [v[0] as f64, v[1] as f64]
    }

    /// Trilinear interpolation of `level` at texture coordinates `tc` (`(x - min) / size`: voxel
    /// centres at `(i + 0.5) / n`), voxels outside the level reading as the invalid border: the
    /// premultiplied pair `(rho * valid, valid)`. Twin of `trilinear_by_hand`.
    pub fn trilinear(&self, tc: DVec3, level: u32) -> [f64; 2] {
        let r = self.spec.level_res(level);
        let dims = DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64);
        let p = tc * dims - 0.5;
        let i0 = p.floor();
        let f = p - i0;
        let g = DVec3::ONE - f;
        let i0 = [i0.x as i64, i0.y as i64, i0.z as i64];
        let mut acc = [0.0; 2];
        for corner in 0..8 {
            let o = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
            let w = [0, 1, 2]
                .map(|a| if o[a] == 1 { f[a] } else { g[a] })
                .iter()
                .product::<f64>();
            let v = self.texel_or_border([0, 1, 2].map(|a| i0[a] + o[a] as i64), level);
            acc[0] += w * v[0];
            acc[1] += w * v[1];
        }
        acc
    }

    /// The grid's field at world point `x` from `level`: `Some(rho)` where every voxel the
    /// sample touches is valid ([`GRID_VALID`]), `None` elsewhere and outside the grid box.
    /// Twin of `grid_sample`.
    pub fn grid_sample(&self, x: DVec3, level: u32) -> Option<f64> {
        let tc = (x - self.spec.bbox.min) / self.spec.bbox.size();
        if tc.cmplt(DVec3::ZERO).any() || tc.cmpgt(DVec3::ONE).any() {
            return None;
        }
        let [rv, v] = self.trilinear(tc, level);
        (v >= GRID_VALID).then(|| rv / v)
    }

    /// The grid's gradient at `x` by differences one voxel of `level` each way: central where
    /// both neighbours have data, one-sided where one has (at the boundary), zero on an axis
    /// where neither has (a zero gradient is lit as facing the light). `s` is the sample at `x`.
    /// Twin of `grid_gradient`.
    pub fn grid_gradient(&self, x: DVec3, s: f64, level: u32) -> DVec3 {
        let r = self.spec.level_res(level);
        let h = self.spec.bbox.size() / DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64);
        let mut g = DVec3::ZERO;
        for axis in 0..3 {
            let mut e = DVec3::ZERO;
            e[axis] = h[axis];
            g[axis] = match (
                self.grid_sample(x + e, level),
                self.grid_sample(x - e, level),
            ) {
                (Some(plus), Some(minus)) => (plus - minus) / (2.0 * h[axis]),
                (Some(plus), None) => (plus - s) / h[axis],
                (None, Some(minus)) => (s - minus) / h[axis],
                (None, None) => 0.0,
            };
        }
        g
    }

    /// The level the criterion allows at `x` (0 = the spline; `l >= 1` = mip `l - 1`): above the
    /// finest level whose voxel diagonal the pixel radius exceeds, never below `current` (once
    /// met along a ray it stays met). Twin of `lod_level`.
    pub fn lod_level(&self, view: &View, x: DVec3, current: u32) -> u32 {
        let r = view.pixel_radius(x);
        let mut level = current;
        for l in current..self.level_count() {
            if r > self.voxel_diagonal(l) {
                level = l + 1;
            }
        }
        level
    }

    /// The ray `origin + lambda dir`'s span `(lambda in, lambda out)` in the grid box, from
    /// `lambda >= 0` (empty where in > out). Twin of `ray_grid_box`.
    pub fn ray_grid_box(&self, origin: DVec3, dir: DVec3) -> (f64, f64) {
        let inv = DVec3::from_array(
            dir.to_array()
                .map(|d| 1.0 / if d == 0.0 { 1e-30 } else { d }),
        );
        let t0 = (self.spec.bbox.min - origin) * inv;
        let t1 = (self.spec.bbox.max - origin) * inv;
        let l_in = t0.min(t1).max_element().max(0.0);
        let l_out = t0.max(t1).min_element();
        (l_in, l_out)
    }
}
