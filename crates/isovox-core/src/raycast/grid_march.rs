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
use super::march::{CUT_NEWTON_ITERS, RayStats, render_pixel};
use super::shading::{light_of, world_gradient};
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
use crate::voxel::{shown_field, shown_field_gradient};
use glam::{DMat3, DVec3};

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

/// A sample's value for the compositing.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    x: DVec3,
    s: f64,
    light: [f64; 2],
    slope: f64,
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

/// A spline sample of the grid march at ideal point `g` of `block`: Newton from `seed` with
/// `iters` iterations (0: the point of the known parameter, an in or out point), stopping at
/// Newton's tolerance or the pixel frustum `frustum` (0: off). An in or out point (`boundary`,
/// not a cut face) is its hit `g`; where Newton stopped at the frustum, elsewhere than at an out
/// point, the next seed is one Newton step ahead and (not at an in point) the field is read one
/// unchecked step closer to `g`, whose point the sample then is. Returns the sample and the next
/// seed.
#[allow(clippy::too_many_arguments)]
fn spline_sample(
    f: &GridFrame,
    block: usize,
    g: DVec3,
    dir: DVec3,
    seed: [f64; 3],
    iters: u32,
    frustum: f64,
    at: (bool, bool, bool),
) -> (Sample, [f64; 3]) {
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
    let (s, light, slope) = field_with_gradient(f, block, field_p, inv.jac, dir);
    (Sample { x, s, light, slope }, p)
}

/// The shown field at parameter `p` of `block`, with its lighting and slope along `dir` where
/// shading or Hermite interpolation needs the gradient (through the Jacobian `jac`).
fn field_with_gradient(
    f: &GridFrame,
    block: usize,
    p: [f64; 3],
    jac: DMat3,
    dir: DVec3,
) -> (f64, [f64; 2], f64) {
    let hermite = f.set.interpolation == ScalarInterpolation::CubicHermite;
    if f.set.shading.is_none() && !hermite {
        return (shown_field(f.model, block, p), [1.0, 0.0], 0.0);
    }
    let (s, gu) = shown_field_gradient(f.model, block, p);
    let grad = world_gradient(jac, gu);
    let light = f
        .set
        .shading
        .map_or([1.0, 0.0], |sh| light_of(&sh, grad, dir));
    (s, light, grad.dot(dir))
}

/// A grid sample at `g` from level `use_level - 1` (the hierarchy: a finer level where that one
/// has no data): the sample and the level it came from, `None` without data.
fn grid_sample_at(
    f: &GridFrame,
    g: DVec3,
    dir: DVec3,
    mut use_level: u32,
) -> Option<(Sample, u32)> {
    let mut gs = f.grid.grid_sample(g, use_level - 1);
    if f.method == Method::LodHierarchy {
        while gs.is_none() && use_level > 1 {
            use_level -= 1;
            gs = f.grid.grid_sample(g, use_level - 1);
        }
    }
    let s = gs?;
    let hermite = f.set.interpolation == ScalarInterpolation::CubicHermite;
    let (mut light, mut slope) = ([1.0, 0.0], 0.0);
    if f.set.shading.is_some() || hermite {
        let grad = f.grid.grid_gradient(g, s, use_level - 1);
        if let Some(sh) = f.set.shading {
            light = light_of(&sh, grad, dir);
        }
        slope = grad.dot(dir);
    }
    Some((
        Sample {
            x: g,
            s,
            light,
            slope,
        },
        use_level,
    ))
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

/// Marches one ray of a grid method through its segments (`segs`, by depth; the voxelized
/// method ignores them and marches the grid box) and composites it. Twin of `march_pixels`.
fn march_ray(f: &GridFrame, dir: DVec3, segs: &[Segment], out: &mut RayAcc) {
    let (set, view) = (f.set, f.view);
    let eye = view.eye;
    let voxelized = f.method == Method::Voxelized;
    let hermite = set.interpolation == ScalarInterpolation::CubicHermite;
    let shading = set.shading.is_some();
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
    let radius = |x: DVec3| view.pixel_radius(x);
    let frustum_at: Option<&dyn Fn(DVec3) -> f64> = set.frustum_stop.then_some(&radius);
    let (acc, stats) = (&mut out.acc, &mut out.stats);
    let mut level = matches!(
        f.method,
        Method::Voxelized | Method::ThinBoundaryAccurate | Method::ThickBoundaryAccurate
    ) as u32;
    let (mut seg, mut i) = (0usize, 0u32);
    let mut p = [0.0; 3];
    let mut prev: Option<Sample> = None;
    let mut span = (0.0, 0.0);
    let (mut block, mut uvw_out) = (0usize, [0.0; 3]);
    let (mut cut_in, mut cut_out) = (false, false);
    let mut after_grid = false;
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
            if voxelized {
                // The grid box has no in point from the spline: start at its first sample.
                span = grid_box;
                i = 1;
            } else {
                let sg = &segs[seg];
                span = clip_span(sg.lambda_in, sg.lambda_out, clip);
                cut_in = span.0 > sg.lambda_in;
                cut_out = span.1 < sg.lambda_out;
                block = sg.block as usize;
                p = sg.uvw_in;
                uvw_out = sg.uvw_out;
                after_grid = false;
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
        let last = !first && along >= length;
        let g = eye + (span.0 + along.min(length)) * dir;
        let mut use_level = choose_level(f, g, first, &mut level);
        // The in and out points are the spline's for every method but the voxelized ones (once
        // on the grid).
        let grid_out = f.method == Method::HybridDirectVoxelized && use_level > 0;
        let spline_out = last && !voxelized && !cut_out && !grid_out;
        let boundary = first || spline_out;
        let mut spline = !voxelized && (boundary || use_level == 0);
        let mut fallback = false;
        let mut cur = None;
        if !spline {
            match grid_sample_at(f, g, dir, use_level) {
                Some((sample, from)) => {
                    use_level = from;
                    cur = Some(sample);
                    stats.grid_samples += 1;
                    stats.max_level = stats.max_level.max(from);
                    after_grid = true;
                }
                None if falls_back_to_spline(f.method) => {
                    spline = true;
                    fallback = true;
                }
                // Thin and voxelized: skipped; the distance joins the next valid interval.
                None => {}
            }
        }
        if spline {
            let mut iters = set.newton_iters;
            let mut frustum = if set.frustum_stop {
                view.pixel_radius(g)
            } else {
                0.0
            };
            if fallback && after_grid {
                iters = AFTER_GRID_NEWTON_ITERS;
                frustum = 0.0;
            }
            let cut_face = first && cut_in;
            if cut_face {
                iters = CUT_NEWTON_ITERS;
                frustum = 0.0;
            } else if boundary {
                iters = 0;
            }
            let seed = if spline_out { uvw_out } else { p };
            let (sample, next) = spline_sample(
                f,
                block,
                g,
                dir,
                seed,
                iters,
                frustum,
                (boundary, spline_out, cut_face),
            );
            p = next;
            cur = Some(sample);
            stats.spline_samples += 1;
            after_grid = false;
        }
        if let Some(c) = cur.as_mut().filter(|_| hermite)
            && !c.slope.is_finite()
        {
            // A singular Jacobian's overflow: no slope rather than a non-finite scalar.
            c.slope = 0.0;
        }
        stats.samples += 1;
        if let Some(c) = cur {
            if let Some(q) = prev {
                composite_pair(f, acc, &q, &c, hermite, shading, delta);
            }
            prev = Some(c);
        }
        if last {
            seg += 1;
            i = 0;
        } else {
            let mut next = i + 1;
            if let Some(eb) = f.skip {
                // How far the sample's point may lie from g: Newton's tolerance, or the voxel
                // diagonal of a grid sample from level 0 (coarser levels do not jump).
                let bound = if spline {
                    set.newton_tol
                } else if use_level == 1 {
                    f.grid.voxel_diagonal(0)
                } else {
                    f64::MAX
                };
                let target = eb.skip_target(
                    g,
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

/// Composites the interval from sample `a` to sample `b`: one pre-integrated lookup where the
/// frame has a table and the ray does not stop in it, else sub-steps.
fn composite_pair(
    f: &GridFrame,
    acc: &mut Accum,
    a: &Sample,
    b: &Sample,
    hermite: bool,
    shading: bool,
    delta: f64,
) {
    let ds = (b.x - a.x).length();
    let looked_up = f.pre.is_some_and(|table| {
        acc.add_segment(
            table.lookup(a.s, b.s),
            shading.then(|| {
                let [l0, l1] = [a.light, b.light];
                [0.5 * (l0[0] + l1[0]), 0.5 * (l0[1] + l1[1])]
            }),
            ds,
            table.length,
        )
    });
    if !looked_up {
        acc.add_interval(
            f.tf,
            a.s,
            b.s,
            hermite.then_some([a.slope, b.slope]),
            shading.then_some([a.light, b.light]),
            ds,
            f.set.supersampling,
            delta,
            f.set.standard_length,
        );
    }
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
        method,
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
