//! The march of the grid methods (thesis 3.5-3.7, 5.2) in f64: the twin of `march_pixels` in
//! march.wgsl with `METHOD != 0`, decision for decision, on the CPU voxel grid
//! ([`GridLevels`]). Per sample it picks the source:
//! - voxelized: the grid box is the ray's one span, entered at its first step, grid only (no
//!   spline code at all); a sample without grid data is skipped and its distance joins the next
//!   valid sample's interval;
//! - thin boundary-accurate: the spline at the segments' in and out points, the grid between;
//!   grid samples without data skipped as the voxelized method's;
//! - thick boundary-accurate: as thin, but the spline (Newton) where the grid has no data, with
//!   16 iterations and no frustum stop right after grid samples (thesis 5.2.1);
//! - the hybrids direct/thin, direct/thick, direct/voxelized: the direct method until the
//!   geometric criterion `0.5 min(eps_w, eps_h) > V_d` holds at a sample, then (for the rest of
//!   the ray) thin, thick or voxelized; direct/voxelized's out points are then the grid's;
//! - the LOD hierarchy: level 0 the spline, level `l >= 1` mip `l - 1`, the coarsest whose
//!   diagonal the pixel radius exceeds (never coarser than the ray used before); a coarse sample
//!   that touches the boundary tries the finer levels, then the spline (as thick).
//!
//! The direct method keeps its own loop ([`super::march`], the reference's), since this loop
//! computes the ideal points as the kernel does (`eye + lambda dir`), which rounds differently.
//! The GPU decides the criterion per frame or per block where its bounds decide it; it is tested
//! per sample here, which takes the same decisions (the bounds hold every sample's radius).

use super::clip::clip_span;
use super::composite::Accum;
use super::grid_sample::GridLevels;
use super::interval::{Compositor, composite_isosurfaces, composite_slice, probe_at};
use super::march::{CUT_NEWTON_ITERS, RayStats, field_sample, render_pixel};
use super::shading::light_of;
use super::surfaces::{Probe, slice_ahead, volume_point};
use super::{CpuImage, MarchSettings, View};
use crate::empty_space::EmptyBricks;
use crate::intersect::{
    Hit, IntersectOptions, PatchSet, Segment, StartPoint, intersect_ray, pair_segments,
    start_points,
};
use crate::inversion::{InversionOptions, InversionStatus, invert, refine};
use crate::model::Model;
use crate::preintegration::PreIntegrated;
use crate::scene::{Method, ScalarInterpolation, TransferFunction};
use glam::DVec3;

/// Newton iterations of a spline sample right after grid samples (thick, thesis 5.2.1): its
/// seed is the last spline sample's parameter, possibly far behind.
pub const AFTER_GRID_NEWTON_ITERS: u32 = 16;

/// What one frame's grid march needs besides the ray.
#[derive(Clone, Copy, Debug)]
pub struct GridFrame<'a> {
    pub model: &'a Model,
    pub grid: &'a GridLevels,
    pub method: Method,
    pub tf: &'a TransferFunction,
    pub view: &'a View,
    pub set: &'a MarchSettings,
    pub skip: Option<&'a EmptyBricks>,
    pub pre: Option<&'a PreIntegrated>,
}

/// The part of the march state that ends in the pixel.
struct RayAcc {
    acc: Accum,
    stats: RayStats,
}

/// The hybrids: the direct method until the criterion holds, then a grid method.
fn is_hybrid(m: Method) -> bool {
    matches!(
        m,
        Method::HybridDirectThin | Method::HybridDirectThick | Method::HybridDirectVoxelized
    )
}

/// Whether a grid sample without data falls back to the spline (else it is skipped).
fn falls_back_to_spline(m: Method) -> bool {
    matches!(
        m,
        Method::ThickBoundaryAccurate | Method::HybridDirectThick | Method::LodHierarchy
    )
}

/// A spline sample of the grid march at ideal point `g` of `block`, `t` along the segment:
/// Newton from `seed` with `iters` iterations (0: the point of the known parameter, an in or out
/// point), stopping at Newton's tolerance or the pixel frustum `frustum` (0: off). An in or out
/// point (`boundary`, not a cut face) is its hit `g`; where Newton stopped at the frustum,
/// elsewhere than at an out point, the next seed is one Newton step ahead and (not at an in
/// point) the field is read one unchecked step closer to `g`, whose point the sample then is.
/// Returns the sample and the next seed.
#[allow(clippy::too_many_arguments)]
fn spline_sample(
    f: &GridFrame,
    block: usize,
    (g, t): (DVec3, f64),
    dir: DVec3,
    seed: [f64; 3],
    iters: u32,
    frustum: f64,
    at: (bool, bool, bool),
) -> (Probe, [f64; 3]) {
    let (boundary, spline_out, cut_face) = at;
    let vol = &f.model.blocks[block].geometry;
    let opts = InversionOptions {
        max_iters: iters,
        tol: f.set.newton_tol.max(frustum),
        max_halvings: 4,
        stop_at_stationary: true,
    };
    let inv = invert(vol, g, seed, &opts);
    let mut p = inv.uvw;
    let mut x = if boundary && !cut_face { g } else { inv.point };
    let mut field_p = p;
    if frustum > 0.0 && !spline_out && inv.status == InversionStatus::Inside {
        let (field, next_seed) = refine(vol, g, f.set.step * dir, &inv);
        if !boundary {
            field_p = field;
            x = g;
        }
        p = next_seed;
    }
    let fs = field_sample(f.model, block, field_p, Some(inv.jac), dir, f.set);
    let sample = Probe {
        t,
        x,
        s: fs.s,
        grad: fs.grad,
        slope: fs.slope,
        light: fs.light,
        param: field_p,
        block,
        level: 0,
    };
    (sample, p)
}

/// A grid sample at `g`, `t` along the segment, from level `use_level - 1` (the hierarchy: a
/// finer level where that one has no data), `None` without data. Its gradient where shading,
/// Hermite interpolation or isosurfaces need it; `block` and `param`: the ray's last spline
/// sample's.
fn grid_sample_at(
    f: &GridFrame,
    (g, t): (DVec3, f64),
    dir: DVec3,
    mut use_level: u32,
    (block, param): (usize, [f64; 3]),
) -> Option<Probe> {
    let mut gs = f.grid.grid_sample(g, use_level - 1);
    if f.method == Method::LodHierarchy {
        while gs.is_none() && use_level > 1 {
            use_level -= 1;
            gs = f.grid.grid_sample(g, use_level - 1);
        }
    }
    let s = gs?;
    let hermite = f.set.interpolation == ScalarInterpolation::CubicHermite;
    let (mut light, mut slope, mut grad) = ([1.0, 0.0], 0.0, DVec3::ZERO);
    if f.set.shading.is_some() || hermite || f.set.surfaces.iso_count > 0 {
        grad = f.grid.grid_gradient(g, s, use_level - 1);
        if let Some(sh) = f.set.shading {
            light = light_of(&sh, grad, dir);
        }
        slope = grad.dot(dir);
    }
    // As a spline sample's: no slope rather than a non-finite one.
    if !slope.is_finite() {
        slope = 0.0;
    }
    Some(Probe {
        t,
        x: g,
        s,
        grad,
        slope,
        light,
        param,
        block,
        level: use_level,
    })
}

/// The level the sample at `g` uses (0: the spline; `l >= 1`: grid mip `l - 1`), updating the
/// ray's `level` (hybrids and the hierarchy: once the criterion holds it stays held).
fn choose_level(f: &GridFrame, g: DVec3, first: bool, level: &mut u32) -> u32 {
    if first {
        0
    } else if is_hybrid(f.method) {
        if *level == 0 && f.view.pixel_radius(g) > f.grid.voxel_diagonal(0) {
            *level = 1;
        }
        *level
    } else if f.method == Method::LodHierarchy {
        *level = f.grid.lod_level(f.view, g, *level);
        *level
    } else {
        1
    }
}

/// What the march of one ray keeps from sample to sample besides the compositing.
struct GridRay {
    /// The level in use (hybrids and the hierarchy; 0: the spline).
    level: u32,
    /// The next spline sample's seed, and the block of the segment being marched.
    p: [f64; 3],
    block: usize,
    /// The segment's out parameter; whether it starts and ends on a clipping plane.
    uvw_out: [f64; 3],
    cut_in: bool,
    cut_out: bool,
    /// The last sample was a grid one (thick: the next spline sample starts far behind).
    after_grid: bool,
}

/// Where a sample lies: `g`, `t` along the segment; the segment's first or last sample; on a
/// slice.
#[derive(Clone, Copy)]
struct SampleAt {
    g: DVec3,
    t: f64,
    first: bool,
    last: bool,
    on_slice: bool,
}

/// The sample at `at` from the source the method picks there (the spline, a grid level, the
/// spline where a thick method's grid has no data), `None` where the grid has no data and the
/// method skips it. Updates the ray's level, seed and statistics.
fn take_sample(
    f: &GridFrame,
    ray: &mut GridRay,
    at: SampleAt,
    dir: DVec3,
    stats: &mut RayStats,
) -> Option<Probe> {
    let (set, view) = (f.set, f.view);
    let voxelized = f.method == Method::Voxelized;
    let use_level = choose_level(f, at.g, at.first, &mut ray.level);
    // The in and out points are the spline's for every method but the voxelized ones (once on
    // the grid).
    let grid_out = f.method == Method::HybridDirectVoxelized && use_level > 0;
    let spline_out = at.last && !voxelized && !ray.cut_out && !grid_out;
    let boundary = at.first || spline_out;
    let mut fallback = false;
    if voxelized || !(boundary || use_level == 0) {
        match grid_sample_at(f, (at.g, at.t), dir, use_level, (ray.block, ray.p)) {
            Some(sample) => {
                stats.grid_samples += 1;
                stats.max_level = stats.max_level.max(sample.level);
                ray.after_grid = true;
                return Some(sample);
            }
            None if falls_back_to_spline(f.method) => fallback = true,
            // Thin and voxelized: skipped; the distance joins the next valid interval.
            None => return None,
        }
    }
    let mut iters = set.newton_iters;
    let mut frustum = if set.frustum_stop {
        view.pixel_radius(at.g)
    } else {
        0.0
    };
    if fallback && ray.after_grid {
        iters = AFTER_GRID_NEWTON_ITERS;
        frustum = 0.0;
    }
    let cut_face = at.first && ray.cut_in;
    if cut_face || at.on_slice {
        // A cut face, or a slice: the field exactly there.
        iters = CUT_NEWTON_ITERS;
        frustum = 0.0;
    } else if boundary {
        iters = 0;
    }
    let seed = if spline_out { ray.uvw_out } else { ray.p };
    let (sample, next) = spline_sample(
        f,
        ray.block,
        (at.g, at.t),
        dir,
        seed,
        iters,
        frustum,
        (boundary, spline_out, cut_face),
    );
    ray.p = next;
    stats.spline_samples += 1;
    ray.after_grid = false;
    Some(sample)
}

/// A probe of the interval from `a` to `c` at `t` (`g_in`: the segment's start): from the
/// source `c` sampled, the spline as the direct method's probes, or the grid level; where the
/// grid has no data there, the interval's linear interpolation.
fn grid_probe(
    f: &GridFrame,
    (g_in, dir): (DVec3, DVec3),
    t: f64,
    (a, c): (&Probe, &Probe),
    stats: &mut RayStats,
) -> Probe {
    stats.samples += 1;
    if c.level == 0 {
        stats.spline_samples += 1;
        return probe_at(f.model, None, g_in, dir, t, c, f.set);
    }
    match grid_sample_at(f, (g_in + t * dir, t), dir, c.level, (c.block, c.param)) {
        Some(sample) => {
            stats.grid_samples += 1;
            stats.max_level = stats.max_level.max(sample.level);
            sample
        }
        None => volume_point(a, c, t),
    }
}

/// The first slice in the ray's interval from its previous sample (`a_t` along the segment
/// from `l_in`; `after`: a slice passed without data) to `l1`, as in the direct method.
fn grid_slice_ahead(
    f: &GridFrame,
    dir: DVec3,
    (l_in, a_t): (f64, f64),
    after: Option<f64>,
    l1: f64,
) -> Option<(f64, usize)> {
    let (l0, closed) = match after {
        Some(l) if l >= l_in + a_t => (l, false),
        _ => (l_in + a_t, a_t == 0.0),
    };
    let set = f.set;
    slice_ahead(
        &set.surfaces,
        f.view.eye,
        dir,
        (l0, l1),
        closed,
        set.newton_tol,
    )
}

/// Marches one ray of a grid method through its segments (`segs`, by depth; the voxelized
/// method ignores them and marches the grid box) and composites it, with its isosurfaces and
/// slices found on the samples the method takes. Twin of `march_pixels`.
fn march_ray(f: &GridFrame, dir: DVec3, segs: &[Segment], out: &mut RayAcc) {
    let (set, view) = (f.set, f.view);
    let eye = view.eye;
    let voxelized = f.method == Method::Voxelized;
    let surfaces = &set.surfaces;
    let clip = set.clip.interval(eye, dir);
    let grid_box = clip_span_pair(f.grid.ray_grid_box(eye, dir), clip);
    let n_segs = if voxelized {
        (grid_box.0 < grid_box.1) as usize
    } else {
        segs.len()
    };
    let delta = if set.adaptive_supersampling || f.pre.is_some() {
        f.tf.feature_size()
    } else {
        0.0
    };
    let comp = Compositor::new(f.model, f.tf, set, f.pre, delta);
    let radius = |x: DVec3| view.pixel_radius(x);
    let frustum_at: Option<&dyn Fn(DVec3) -> f64> = set.frustum_stop.then_some(&radius);
    let (acc, stats) = (&mut out.acc, &mut out.stats);
    let mut ray = GridRay {
        level: matches!(
            f.method,
            Method::Voxelized | Method::ThinBoundaryAccurate | Method::ThickBoundaryAccurate
        ) as u32,
        p: [0.0; 3],
        block: 0,
        uvw_out: [0.0; 3],
        cut_in: false,
        cut_out: false,
        after_grid: false,
    };
    let (mut seg, mut i) = (0usize, 0u32);
    let mut prev: Option<Probe> = None;
    let mut span = (0.0, 0.0);
    // A slice whose sample had no grid data: the next one is searched beyond it.
    let mut slice_after: Option<f64> = None;
    loop {
        if seg >= n_segs || acc.alpha >= set.early_alpha {
            break;
        }
        if stats.samples >= set.max_samples {
            stats.capped = true;
            break;
        }
        if i == 0 {
            prev = None;
            slice_after = None;
            if voxelized {
                // The grid box has no in point from the spline: start at its first sample.
                span = grid_box;
                i = 1;
            } else {
                let sg = &segs[seg];
                span = clip_span(sg.lambda_in, sg.lambda_out, clip);
                ray.cut_in = span.0 > sg.lambda_in;
                ray.cut_out = span.1 < sg.lambda_out;
                ray.block = sg.block as usize;
                ray.p = sg.uvw_in;
                ray.uvw_out = sg.uvw_out;
                ray.after_grid = false;
                if span.0 > span.1 || span.0.is_nan() || span.1.is_nan() {
                    // Clipped away.
                    seg += 1;
                    continue;
                }
            }
        }
        let first = i == 0;
        let along = i as f64 * set.step;
        let length = span.1 - span.0;
        let mut last = !first && along >= length;
        let mut t = along.min(length);
        // A slice before this sample: the sample moves onto it (the ray ends there).
        let a_t = prev.map_or(0.0, |a| a.t);
        let slice = if surfaces.slice_count > 0 && !first {
            grid_slice_ahead(f, dir, (span.0, a_t), slice_after, span.0 + t)
        } else {
            None
        };
        if let Some((l, _)) = slice {
            t = (l - span.0).clamp(a_t, t);
            last = false;
        }
        let at = SampleAt {
            g: eye + (span.0 + t) * dir,
            t,
            first,
            last,
            on_slice: slice.is_some(),
        };
        let cur = take_sample(f, &mut ray, at, dir, stats);
        stats.samples += 1;
        if let Some(c) = cur {
            if let Some(a) = prev {
                if surfaces.iso_count > 0 {
                    let ends = (eye + span.0 * dir, dir);
                    let mut probe =
                        |t: f64, stats: &mut RayStats| grid_probe(f, ends, t, (&a, &c), stats);
                    composite_isosurfaces(&comp, view, span.0, dir, a, c, acc, &mut probe, stats);
                } else {
                    comp.between(acc, &a, &c);
                }
            }
            if let Some((_, k)) = slice {
                composite_slice(acc, surfaces, f.tf, k, c.s, dir);
                return;
            }
            prev = Some(c);
        } else if slice.is_some() {
            // No data on the slice here: the same sample again, the slice passed.
            slice_after = slice.map(|(l, _)| l);
            continue;
        }
        if last {
            seg += 1;
            i = 0;
        } else {
            let mut next = i + 1;
            if let Some(eb) = f.skip {
                // How far the sample's point may lie from g: Newton's tolerance, or the voxel
                // diagonal of a grid sample from level 0 (coarser levels do not jump).
                let bound = match cur {
                    Some(c) if c.level == 0 => set.newton_tol,
                    Some(c) if c.level == 1 => f.grid.voxel_diagonal(0),
                    _ => f64::MAX,
                };
                let target = eb.skip_target(
                    at.g,
                    eye,
                    dir,
                    span.0,
                    length,
                    set.step,
                    i,
                    bound,
                    cur.is_some(),
                    frustum_at,
                );
                next = next.max(target);
            }
            i = next;
        }
    }
}

/// [`clip_span`] of a `(lambda in, lambda out)` pair.
fn clip_span_pair(span: (f64, f64), clip: (f64, f64)) -> (f64, f64) {
    clip_span(span.0, span.1, clip)
}

/// Renders one pixel with a grid method (f64): its colour over `background` and statistics.
/// The direct method and the reference go to [`render_pixel`].
#[allow(clippy::too_many_arguments)]
pub fn render_pixel_grid(
    f: &GridFrame,
    patches: &PatchSet,
    px: u32,
    py: u32,
    iopts: &IntersectOptions,
    background: [f32; 4],
    starts: &[StartPoint],
    scratch: &mut (Vec<Hit>, Vec<Segment>),
) -> ([f32; 4], RayStats) {
    if matches!(f.method, Method::Direct | Method::Reference) {
        return render_pixel(
            f.model, patches, f.tf, f.view, px, py, f.set, iopts, background, starts, f.skip,
            f.pre, scratch,
        );
    }
    let (origin, dir) = f.view.ray(px, py);
    let (hits, segs) = scratch;
    hits.clear();
    segs.clear();
    let mut out = RayAcc {
        acc: Accum::new(f.set.early_alpha),
        stats: RayStats::default(),
    };
    if f.method != Method::Voxelized {
        // The grid methods' segments end at every face: their spline samples near a segment's
        // ends are Newton runs in that segment's block.
        let iopts = IntersectOptions {
            boundary_only: false,
            ..*iopts
        };
        intersect_ray(patches, origin, dir, &iopts, starts, hits);
        out.stats.unpaired = pair_segments(hits, segs).unpaired;
    }
    march_ray(f, dir, segs, &mut out);
    (out.acc.over(background), out.stats)
}

/// Renders the whole image with `method` on the CPU over `threads` threads: the grid methods
/// sample `grid` (with as many mip levels as the method can select: the hierarchy all of them,
/// the others level 0), the direct method and the reference only the spline ([`super::render_cpu`]).
#[allow(clippy::too_many_arguments)]
pub fn render_cpu_grid(
    model: &Model,
    grid: &GridLevels,
    method: Method,
    tf: &TransferFunction,
    view: &View,
    set: &MarchSettings,
    iopts: &IntersectOptions,
    background: [f32; 4],
    threads: usize,
) -> CpuImage {
    let patches = PatchSet::new(model, &Default::default());
    let starts = start_points(model, view.eye);
    let bricks = super::frame_bricks(model, set, tf);
    let table = set
        .pre_integrated()
        .then(|| PreIntegrated::for_settings(tf, set, threads));
    let frame = GridFrame {
        model,
        grid,
        // `auto` as the method it runs (its settings are the caller's:
        // `RenderSettings::resolved` makes them).
        method: method.resolved(),
        tf,
        view,
        set,
        skip: bricks.as_ref(),
        pre: table.as_ref(),
    };
    super::render_rows(view, threads, |px, py, scratch| {
        render_pixel_grid(
            &frame, &patches, px, py, iopts, background, &starts, scratch,
        )
    })
}
