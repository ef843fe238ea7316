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
//! The boundary layer ([`GridSpec::boundary_layer`], for thin and hybrid direct/thin): a sample
//! inside the model near its boundary touches voxels whose centres lie outside it, so without
//! data there thin has to skip it (thesis 5.2.1: the serrated artifacts of figure 5.1). With the
//! layer, voxels within [`BOUNDARY_LAYER_REACH`] voxel diagonals of the model hold the field's
//! first-order extension from the nearest point Newton reaches on the boundary
//! ([`boundary_layer_value`]) and count as valid. Such a grid is only for methods whose
//! boundary is the spline's: for the voxelized methods it would grow the model by a voxel.
//!
//! Seeding (so Newton converges in a few iterations): a coarse seed grid (1/4 of the resolution
//! per axis, [`GridSpec::seed_res`]) is located first from the parameter-box centres of the Bezier
//! elements whose control-point bounds contain its voxel centres; every fine voxel then starts from
//! its coarse voxel's parameter, and falls back to the element centres.

use crate::bvh::Bvh;
use crate::derived::{derived_gradient, derived_value};
use crate::inversion::{Inversion, InversionOptions, InversionStatus, invert, newton_step};
use crate::model::Model;
use crate::volume::Aabb;
use glam::DVec3;

/// Newton settings of the voxelizer, shared by CPU and GPU (passed to `voxelize.wgsl`).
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
            // On the built-in models and the real cylinder, validity is that of (50, 12): the
            // caps only shorten the runs that end outside.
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
    /// Whether voxels just outside the model (within [`BOUNDARY_LAYER_REACH`] diagonals) hold
    /// the field's extension and count as valid: for thin and hybrid direct/thin, never for the
    /// methods whose boundary is the grid's (voxelized, hybrid direct/voxelized) or that take the
    /// spline where the grid has no data (thick, hybrid direct/thick, the hierarchy). See
    /// [`boundary_layer_value`].
    pub boundary_layer: bool,
}

impl GridSpec {
    /// A grid over the model's bounding box (grown by a tiny margin so boundary voxels are not
    /// cut by rounding).
    pub fn for_model(model: &Model, res: [u32; 3]) -> Self {
        let bb = model.bbox();
        Self {
            bbox: bb.expanded(1e-6 * bb.diagonal()),
            res,
            boundary_layer: false,
        }
    }
    /// The same grid with or without the boundary layer.
    pub fn with_boundary_layer(self, boundary_layer: bool) -> Self {
        Self {
            boundary_layer,
            ..self
        }
    }
    /// The reach of the boundary layer (model units; 0 without one).
    pub fn boundary_layer_reach(&self) -> f64 {
        if self.boundary_layer {
            BOUNDARY_LAYER_REACH * self.voxel_diagonal(0)
        } else {
            0.0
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
            boundary_layer: false,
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
    /// Voxels outside the model given the field's extension (the boundary layer).
    pub boundary_layer: u64,
}

impl VoxelStats {
    pub fn merge(&mut self, o: &VoxelStats) {
        self.voxels += o.voxels;
        self.valid += o.valid;
        self.iterations += o.iterations;
        self.max_iterations = self.max_iterations.max(o.max_iterations);
        self.failed += o.failed;
        self.runs += o.runs;
        self.boundary_layer += o.boundary_layer;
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

/// The field value a block shows at `uvw`: the model's derived field, else its field, or (no
/// field) the parameter w normalised to its domain, so a model without results still shows its
/// parametrisation.
pub fn shown_field(model: &Model, block: usize, uvw: [f64; 3]) -> f64 {
    let b = &model.blocks[block];
    if let Some(d) = &model.derived {
        return derived_value(b, d.field, uvw);
    }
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
    if let Some(d) = &model.derived {
        return derived_gradient(b, d.field, uvw);
    }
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

/// The Bezier elements of every block as seeding candidates (block order, then each block's
/// element order): per element its block, control-point box and parameter-box centre, with a
/// [`Bvh`] over the boxes so that a voxel's candidates cost what the elements around it cost.
/// [`ElementIndex::near`] lists exactly the elements a scan of every box would, in the same
/// order, so the voxelizer's answers are those of `shaders/voxelize.wgsl`'s scan.
#[derive(Clone, Debug)]
pub struct ElementIndex {
    elements: Vec<(usize, Aabb, [f64; 3])>,
    /// `None` past the hierarchy's u32 item limit: then every box is tested.
    bvh: Option<Bvh>,
}

impl ElementIndex {
    pub fn new(model: &Model) -> Self {
        let mut elements = Vec::new();
        for (bi, b) in model.blocks.iter().enumerate() {
            for e in b.geometry.elements() {
                elements.push((bi, e.bbox, e.param.map(|(a, b)| 0.5 * (a + b))));
            }
        }
        let boxes: Vec<Aabb> = elements.iter().map(|e| e.1).collect();
        Self {
            bvh: Bvh::new(&boxes).ok(),
            elements,
        }
    }

    pub fn len(&self) -> usize {
        self.elements.len()
    }
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }
    /// Element `c`: its block, box and parameter-box centre.
    pub fn element(&self, c: usize) -> (usize, Aabb, [f64; 3]) {
        self.elements[c]
    }
    /// The hierarchy over the element boxes (its size for reports).
    pub fn bvh(&self) -> Option<&Bvh> {
        self.bvh.as_ref()
    }

    /// Into `out` (cleared first), in element order: the elements whose box grown by `margin`
    /// contains `x` (`bbox.expanded(margin).contains(x)`).
    pub fn near(&self, x: DVec3, margin: f64, out: &mut Vec<u32>) {
        out.clear();
        match &self.bvh {
            Some(bvh) => {
                bvh.point_within(x, margin, |c| out.push(c));
                out.sort_unstable();
            }
            None => out.extend(
                (0..self.elements.len() as u32)
                    .filter(|&c| self.elements[c as usize].1.expanded(margin).contains(x)),
            ),
        }
    }
}

/// Result of locating one voxel centre.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocatedVoxel {
    pub found: Option<(usize, [f64; 3])>,
    /// Where no run ended inside: the run that ended nearest to x, as (block, its end point).
    pub nearest: Option<(usize, Inversion)>,
    pub capped: bool,
    pub iterations: u32,
    pub runs: u32,
}

/// Candidate 0 is `seed` (if any), then the centre of each element whose bound, grown by
/// `reach` (at least the tolerance), contains x, in element order; the first Newton run that
/// ends inside wins, else the run that ended nearest is kept. Twin of `locate_voxel` in
/// `shaders/voxelize.wgsl` (which scans every element for the same list).
fn locate_voxel(
    model: &Model,
    cands: &ElementIndex,
    x: DVec3,
    seed: Option<(usize, [f64; 3])>,
    opts: &InversionOptions,
    reach: f64,
) -> LocatedVoxel {
    let mut out = LocatedVoxel::default();
    let mut near = Vec::new();
    cands.near(x, reach.max(opts.tol), &mut near);
    let elements = near.iter().map(|&c| {
        let (b, _, centre) = cands.element(c as usize);
        (b, centre)
    });
    for (b, s) in seed.into_iter().chain(elements) {
        let inv = invert(&model.blocks[b].geometry, x, s, opts);
        out.iterations += inv.iterations;
        out.runs += 1;
        out.capped |= inv.status == InversionStatus::NotConverged;
        if inv.status == InversionStatus::Inside {
            out.found = Some((b, inv.uvw));
            out.nearest = None;
            break;
        }
        if out.nearest.is_none_or(|(_, n)| inv.distance < n.distance) {
            out.nearest = Some((b, inv));
        }
    }
    out
}

/// How far outside the model the boundary layer reaches, in level-0 voxel diagonals. A sample
/// inside the model touches voxels whose centres are at most one diagonal from it; Newton's end
/// point on the boundary (the clamped solve) can be farther than the nearest point, hence 2.
pub const BOUNDARY_LAYER_REACH: f64 = 2.0;

/// The boundary layer's value at a voxel centre `x` outside the model: the field's first-order
/// Taylor extension from the nearest Newton end point `p = phi(u)` on the boundary,
/// `rho(u) + grad_u rho(u) . J(u)^-1 (x - p)`. Exact for a field affine in x on an affine map, so
/// trilinear samples between the boundary and the first voxel centres inside are as accurate as
/// inside. `None` where the extension is not finite. Twin of `boundary_layer_value` in
/// `shaders/voxelize.wgsl`.
pub fn boundary_layer_value(model: &Model, block: usize, inv: &Inversion, x: DVec3) -> Option<f64> {
    let (rho, grad) = shown_field_gradient(model, block, inv.uvw);
    let du = newton_step(inv.jac, x - inv.point, [true; 3]);
    let v = rho + grad.dot(du);
    v.is_finite().then_some(v)
}

/// Runs `f` on every voxel of `spec` in parallel over `threads` threads (each a run of
/// z-slices), each thread with statistics of its own, merged. Only `f`'s result is kept per
/// voxel (for 512^3 a 200-byte Newton record per voxel would be 27 GB).
fn par_voxels<T: Send + Copy + Default>(
    spec: &GridSpec,
    threads: usize,
    f: &(dyn Fn(u32, u32, u32, &mut VoxelStats) -> T + Sync),
) -> (Vec<T>, VoxelStats) {
    let [nx, ny, nz] = spec.res;
    let plane = (nx * ny) as usize;
    let mut out = vec![T::default(); plane * nz as usize];
    let threads = threads.max(1);
    let mut stats = VoxelStats::default();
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
        let handles: Vec<_> = groups
            .into_iter()
            .map(|group| {
                s.spawn(move || {
                    let mut stats = VoxelStats::default();
                    for (k, plane_out) in group {
                        for j in 0..ny {
                            for i in 0..nx {
                                plane_out[(i + nx * j) as usize] = f(i, j, k, &mut stats);
                            }
                        }
                    }
                    stats
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(s) => stats.merge(&s),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
    });
    (out, stats)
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
    let cands = ElementIndex::new(model);
    let coarse = spec.seed_grid();
    let (seeds, _) = par_voxels(&coarse, threads, &|i, j, k, _| {
        locate_voxel(model, &cands, coarse.centre(i, j, k), None, &opts, 0.0).found
    });
    let sr = coarse.res;
    let reach = spec.boundary_layer_reach();
    let (data, stats) = par_voxels(spec, threads, &|i, j, k, stats| {
        let c = spec.seed_voxel(i, j, k);
        let seed = seeds[(c[0] + sr[0] * (c[1] + sr[1] * c[2])) as usize];
        let x = spec.centre(i, j, k);
        let l = locate_voxel(model, &cands, x, seed, &opts, reach);
        stats.voxels += 1;
        stats.iterations += l.iterations as u64;
        stats.max_iterations = stats.max_iterations.max(l.iterations);
        stats.runs += l.runs as u64;
        if let Some((b, u)) = l.found {
            stats.valid += 1;
            return [shown_field(model, b, u) as f32, 1.0];
        }
        stats.failed += l.capped as u64;
        let layer = l
            .nearest
            .filter(|(_, n)| n.distance <= reach)
            .and_then(|(b, n)| boundary_layer_value(model, b, &n, x));
        match layer {
            Some(v) => {
                stats.boundary_layer += 1;
                [v as f32, 1.0]
            }
            None => [0.0, 0.0],
        }
    });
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
