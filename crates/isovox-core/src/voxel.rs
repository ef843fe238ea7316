//! The voxel grid of rho(phi^-1(x)) (thesis 3.5, 5.2): its geometry and a CPU voxelizer that
//! is the twin of `shaders/voxelize.wgsl`, used to check the GPU grid.
//!
//! One grid covers the model's bounding box. Voxel `(i, j, k)` has its centre at
//! `min + (i + 0.5, j + 0.5, k + 0.5) * spacing`, so texture coordinate `(x - min) / size` samples
//! voxel centres at `(i + 0.5) / n` under trilinear filtering, and spacing may differ per axis
//! (the thesis uses a larger spacing along the bar).
//!
//! Each voxel stores premultiplied `(rho * valid, valid)` with `valid` 1 inside a block and 0
//! outside every block; mip levels average these pairs, so a coarse sample's second channel is the
//! fraction of valid fine voxels and `first / second` is the mean field over them.
//!
//! Seeding (so Newton converges in a few iterations): a coarse seed grid (1/4 of the resolution
//! per axis, [`GridSpec::seed_res`]) is located first from the parameter-box centres of the Bezier
//! elements whose control-point bounds contain its voxel centres; every fine voxel then starts from
//! its coarse voxel's parameter, and falls back to the element centres.

use crate::inversion::{InversionOptions, InversionStatus, invert};
use crate::model::Model;
use crate::volume::Aabb;
use glam::DVec3;

/// Newton settings of the voxelizer, shared by CPU and GPU. Keep in sync with `voxelize.wgsl`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelNewton {
    pub max_iters: u32,
    pub max_halvings: u32,
    /// Tolerance relative to the model size.
    pub rel_tol: f64,
}

impl Default for VoxelNewton {
    fn default() -> Self {
        Self {
            // Measured on the built-in models and the real cylinder at 48^3: validity identical
            // to (50, 12); the caps only shorten the runs that end outside.
            max_iters: 12,
            max_halvings: 4,
            rel_tol: 1e-5,
        }
    }
}

/// Resolution and placement of a voxel grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    pub bbox: Aabb,
    pub res: [u32; 3],
}

impl GridSpec {
    /// A grid over the model's bounding box (grown by a tiny margin so boundary voxels are not
    /// cut by rounding).
    pub fn for_model(model: &Model, res: [u32; 3]) -> Self {
        let bb = model.bbox();
        Self {
            bbox: bb.expanded(1e-6 * bb.diagonal()),
            res,
        }
    }

    /// Cubic voxels: the longest axis gets `n`, the others proportionally fewer (at least 1).
    pub fn cubic(model: &Model, n: u32) -> Self {
        let bb = model.bbox();
        let size = bb.size();
        let longest = size.max_element().max(f64::MIN_POSITIVE);
        let res =
            [size.x, size.y, size.z].map(|s| ((s / longest * n as f64).round() as u32).max(1));
        Self::for_model(model, res)
    }

    pub fn spacing(&self) -> DVec3 {
        self.bbox.size() / DVec3::new(self.res[0] as f64, self.res[1] as f64, self.res[2] as f64)
    }
    pub fn voxel_count(&self) -> u64 {
        self.res.iter().map(|&r| r as u64).product()
    }
    pub fn centre(&self, i: u32, j: u32, k: u32) -> DVec3 {
        self.bbox.min + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * self.spacing()
    }
    /// Resolution of the coarse seed grid: 1/4 per axis (at least 1).
    pub fn seed_res(&self) -> [u32; 3] {
        self.res.map(|r| (r / 4).max(1))
    }
    /// The coarse seed grid over the same box.
    pub fn seed_grid(&self) -> GridSpec {
        GridSpec {
            bbox: self.bbox,
            res: self.seed_res(),
        }
    }
    /// The coarse voxel holding fine voxel `(i, j, k)`'s centre. Twin of `voxelize_voxels`.
    pub fn seed_voxel(&self, i: u32, j: u32, k: u32) -> [u32; 3] {
        let sr = self.seed_res();
        let v = [i, j, k];
        [0, 1, 2].map(|d| (v[d] * sr[d] / self.res[d]).min(sr[d] - 1))
    }
    /// Resolution of mip level `level` (halved, rounded down, at least 1).
    pub fn level_res(&self, level: u32) -> [u32; 3] {
        self.res.map(|r| (r >> level).max(1))
    }
    /// Voxel diagonal V_d of level `level`: the LOD criterion's threshold (thesis eq. 5.7).
    pub fn voxel_diagonal(&self, level: u32) -> f64 {
        let r = self.level_res(level);
        (self.bbox.size() / DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64)).length()
    }
    /// Number of mip levels down to 1 voxel along the longest axis.
    pub fn full_mip_count(&self) -> u32 {
        32 - self
            .res
            .iter()
            .max()
            .copied()
            .unwrap_or(1)
            .max(1)
            .leading_zeros()
    }
    /// Bytes of levels `0..levels` at 8 bytes (two f32) per voxel.
    pub fn bytes(&self, levels: u32) -> u64 {
        (0..levels)
            .map(|l| self.level_res(l).iter().map(|&r| r as u64).product::<u64>() * 8)
            .sum()
    }
}

/// Newton statistics of a voxelization.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VoxelStats {
    pub voxels: u64,
    pub valid: u64,
    /// Newton iterations summed over all voxels (every run, failed ones included).
    pub iterations: u64,
    /// Most iterations spent on one voxel.
    pub max_iterations: u32,
    /// Voxels left invalid although some Newton run hit the iteration cap (not a clean "outside").
    pub failed: u64,
    /// Newton runs started.
    pub runs: u64,
}

impl VoxelStats {
    pub fn merge(&mut self, o: &VoxelStats) {
        self.voxels += o.voxels;
        self.valid += o.valid;
        self.iterations += o.iterations;
        self.max_iterations = self.max_iterations.max(o.max_iterations);
        self.failed += o.failed;
        self.runs += o.runs;
    }
    pub fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.voxels.max(1) as f64
    }
}

/// A voxelized grid on the CPU: `(rho * valid, valid)` per voxel, x fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct CpuGrid {
    pub spec: GridSpec,
    pub data: Vec<[f32; 2]>,
    pub stats: VoxelStats,
}

/// The field value a block shows at `uvw`: its field, or (no field) the parameter w normalised to
/// its domain, so a model without results still shows its parametrisation.
pub fn shown_field(model: &Model, block: usize, uvw: [f64; 3]) -> f64 {
    let b = &model.blocks[block];
    match &b.field {
        Some(f) => f.eval_scalar(uvw),
        None => {
            let (lo, hi) = b.geometry.domain()[2];
            (uvw[2] - lo) / (hi - lo)
        }
    }
}

/// [`shown_field`] and its gradient in the parameters, `d rho / d(u, v, w)`.
pub fn shown_field_gradient(model: &Model, block: usize, uvw: [f64; 3]) -> (f64, DVec3) {
    let b = &model.blocks[block];
    match &b.field {
        Some(f) => {
            let d = f.eval_d1(uvw);
            (d.value[0], DVec3::new(d.d1[0][0], d.d1[1][0], d.d1[2][0]))
        }
        None => {
            let (lo, hi) = b.geometry.domain()[2];
            (
                (uvw[2] - lo) / (hi - lo),
                DVec3::new(0.0, 0.0, 1.0 / (hi - lo)),
            )
        }
    }
}

/// Element candidates for seeding: (block, element bbox, parameter-box centre).
fn candidates(model: &Model) -> Vec<(usize, Aabb, [f64; 3])> {
    let mut c = Vec::new();
    for (bi, b) in model.blocks.iter().enumerate() {
        for e in b.geometry.elements() {
            c.push((bi, e.bbox, e.param.map(|(a, b)| 0.5 * (a + b))));
        }
    }
    c
}

/// Result of locating one voxel centre.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocatedVoxel {
    pub found: Option<(usize, [f64; 3])>,
    pub capped: bool,
    pub iterations: u32,
    pub runs: u32,
}

/// Candidate 0 is `seed` (if any), candidate c >= 1 the centre of element c - 1 when its bound
/// contains x; the first Newton run that ends inside wins. Twin of `locate_voxel` in
/// `shaders/voxelize.wgsl`.
fn locate_voxel(
    model: &Model,
    cands: &[(usize, Aabb, [f64; 3])],
    x: DVec3,
    seed: Option<(usize, [f64; 3])>,
    opts: &InversionOptions,
) -> LocatedVoxel {
    let mut out = LocatedVoxel::default();
    let first = if seed.is_some() { 0 } else { 1 };
    for c in first..=cands.len() {
        let (b, s) = if c == 0 {
            match seed {
                Some(p) => p,
                None => continue,
            }
        } else {
            let (b, bb, centre) = &cands[c - 1];
            if !bb.expanded(opts.tol).contains(x) {
                continue;
            }
            (*b, *centre)
        };
        let inv = invert(&model.blocks[b].geometry, x, s, opts);
        out.iterations += inv.iterations;
        out.runs += 1;
        out.capped |= inv.status == InversionStatus::NotConverged;
        if inv.status == InversionStatus::Inside {
            out.found = Some((b, inv.uvw));
            break;
        }
    }
    out
}

/// Runs `f` on every voxel of `spec` in parallel over `threads` threads (z-slices interleaved).
fn par_voxels<T: Send + Copy + Default>(
    spec: &GridSpec,
    threads: usize,
    f: &(dyn Fn(u32, u32, u32) -> T + Sync),
) -> Vec<T> {
    let [nx, ny, nz] = spec.res;
    let plane = (nx * ny) as usize;
    let mut out = vec![T::default(); plane * nz as usize];
    let threads = threads.max(1);
    std::thread::scope(|s| {
        let mut slabs: Vec<(u32, &mut [T])> = out
            .chunks_mut(plane)
            .enumerate()
            .map(|(k, c)| (k as u32, c))
            .collect();
        let per = slabs.len().div_ceil(threads).max(1);
        let mut groups = Vec::new();
        while !slabs.is_empty() {
            let rest = slabs.split_off(per.min(slabs.len()));
            groups.push(std::mem::replace(&mut slabs, rest));
        }
        for group in groups {
            s.spawn(move || {
                for (k, plane_out) in group {
                    for j in 0..ny {
                        for i in 0..nx {
                            plane_out[(i + nx * j) as usize] = f(i, j, k);
                        }
                    }
                }
            });
        }
    });
    out
}

/// Voxelizes on the CPU (f64) over `threads` threads. Twin of `seed_pass` + `voxelize_voxels` in
/// `shaders/voxelize.wgsl`.
pub fn voxelize_cpu(
    model: &Model,
    spec: &GridSpec,
    newton: &VoxelNewton,
    threads: usize,
) -> CpuGrid {
    let size = model.size();
    let opts = InversionOptions {
        max_iters: newton.max_iters,
        tol: newton.rel_tol * size,
        max_halvings: newton.max_halvings,
        stop_at_stationary: true,
    };
    let cands = candidates(model);
    let coarse = spec.seed_grid();
    let seeds: Vec<Option<(usize, [f64; 3])>> = par_voxels(&coarse, threads, &|i, j, k| {
        locate_voxel(model, &cands, coarse.centre(i, j, k), None, &opts).found
    });
    let sr = coarse.res;
    let located: Vec<LocatedVoxel> = par_voxels(spec, threads, &|i, j, k| {
        let c = spec.seed_voxel(i, j, k);
        let seed = seeds[(c[0] + sr[0] * (c[1] + sr[1] * c[2])) as usize];
        locate_voxel(model, &cands, spec.centre(i, j, k), seed, &opts)
    });
    let mut stats = VoxelStats::default();
    let data = located
        .iter()
        .map(|l| {
            stats.voxels += 1;
            stats.iterations += l.iterations as u64;
            stats.max_iterations = stats.max_iterations.max(l.iterations);
            stats.runs += l.runs as u64;
            match l.found {
                Some((b, u)) => {
                    stats.valid += 1;
                    [shown_field(model, b, u) as f32, 1.0]
                }
                None => {
                    stats.failed += l.capped as u64;
                    [0.0, 0.0]
                }
            }
        })
        .collect();
    CpuGrid {
        spec: *spec,
        data,
        stats,
    }
}

/// Fine-voxel range `[lo, hi)` covered by coarse voxel `i`. Twin of `cover` in `shaders/mip.wgsl`.
pub fn cover(i: u32, fine: u32, coarse: u32) -> (u32, u32) {
    let lo = (i * fine) / coarse;
    let hi = ((i + 1) * fine).div_ceil(coarse); // WGSL: ((i + 1) * fine + coarse - 1) / coarse
    (lo, hi.max(lo + 1))
}

/// One mip level from the level above (premultiplied pairs averaged). Twin of `downsample` in
/// `shaders/mip.wgsl`.
pub fn downsample(src: &[[f32; 2]], sres: [u32; 3], dres: [u32; 3]) -> Vec<[f32; 2]> {
    let mut out = vec![[0.0f32; 2]; dres.iter().map(|&r| r as usize).product()];
    let idx = |x: u32, y: u32, z: u32, r: [u32; 3]| (x + r[0] * (y + r[1] * z)) as usize;
    for z in 0..dres[2] {
        for y in 0..dres[1] {
            for x in 0..dres[0] {
                let (cx, cy, cz) = (
                    cover(x, sres[0], dres[0]),
                    cover(y, sres[1], dres[1]),
                    cover(z, sres[2], dres[2]),
                );
                let mut acc = [0.0f32; 2];
                let mut n = 0.0f32;
                for zz in cz.0..cz.1 {
                    for yy in cy.0..cy.1 {
                        for xx in cx.0..cx.1 {
                            let v = src[idx(xx, yy, zz, sres)];
                            acc[0] += v[0];
                            acc[1] += v[1];
                            n += 1.0;
                        }
                    }
                }
                out[idx(x, y, z, dres)] = [acc[0] / n, acc[1] / n];
            }
        }
    }
    out
}
