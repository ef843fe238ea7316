//! Empty-space skipping (thesis 6.3, future work): a coarse brick grid over the model holds, per
//! brick, an interval that contains every value the field takes in the brick; where the transfer
//! function is transparent (alpha exactly 0, in the exact function and in the GPU's table) over
//! that whole interval, a ray's samples there contribute nothing, and the march jumps to the last
//! sample before the brick's exit.
//!
//! Why the skip changes nothing but the sample count: both ends of the jump lie in the brick, so
//! both scalars lie in its interval, and so does every scalar the linear sub-steps take between
//! them: the jumped-over interval composites with alpha 0 exactly, as every interval it replaces
//! did. That holds when each sample's scalar is the field at a point within the bricks' margin
//! ([`EMPTY_MARGIN_CELLS`]) of its ray position: a spline sample's Newton stop (tolerance or
//! pixel-frustum radius), a grid sample's voxel diagonal (its voxels are the field at their
//! centres). The march checks that bound before each jump, and skips only with linear
//! interpolation (a cubic through two values can leave the interval they bound). What can still
//! differ: Newton's warm start after a jump (a spline sample converges from further away, to
//! within the same tolerance), a thin or voxelized sample without grid data at a jump's end, and
//! a thin sample that touches the grid's boundary layer (its voxels outside the model hold the
//! field's first-order extension, which can leave the interval by its second-order error).
//!
//! The intervals are bounds, never samples: per block, the geometry and the field are refined by
//! knot insertion until each element is about a brick, and an element's world box (its control
//! points' box: convex hull, positive weights) widened by the margin adds the range of its field
//! coefficients (convex hull again) to every brick it touches. Built once per model, on the CPU;
//! the transparency test per transfer function is O(1) per brick.

use crate::error::SplineError;
use crate::model::Model;
use crate::scene::TransferFunction;
use crate::volume::{Aabb, SplineVolume};
use glam::DVec3;

/// Bricks along the model box's longest side.
pub const BRICKS_ALONG_LONGEST: u32 = 32;
/// The bricks' intervals hold the field within this many brick sizes of the brick; a jump needs
/// its samples' positions to be that accurate. Half a brick is wider than a voxel diagonal of
/// the cases' grids, so grid samples can jump, and still keeps the bounds tight enough that
/// most of a transparent region's bricks stay transparent. The WGSL twin is
/// `EMPTY_MARGIN_CELLS` in the ray-caster's shaders.
pub const EMPTY_MARGIN_CELLS: f64 = 0.5;
/// Most refined elements per block (bounds the build's time and memory for blocks of many
/// elements).
const MAX_REFINED_ELEMENTS: usize = 1 << 18;
/// Brick flags: the transfer function is transparent over the brick's interval, or the brick
/// holds no material (no element's box within the margin). The same flags in the WGSL twin.
pub const FLAG_NO_MATERIAL: u32 = 1;
/// Transparent bricks carry this plus the number of the table's transparent run their interval
/// lies in (the opaque table entries below it): a jump may cross bricks of one run, whose
/// intervals all lie in one transparent interval of the function.
pub const FLAG_TRANSPARENT: u32 = 2;
/// Most bricks one jump crosses (a loop in the march loop: lavapipe runs it to the longest
/// lane's count). The same constant in the WGSL twin.
pub const MAX_RUN_BRICKS: u32 = 8;
/// Most knot-span subdivisions per element and axis when refining towards elements of half a
/// brick (past that, finer elements hardly narrow a brick's interval).
const MAX_SUBDIVISION: usize = 16;

/// Per brick the interval of field values that the model can take there (`[inf, -inf]`: no
/// material).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldRanges {
    /// The grid's min corner (model coordinates).
    pub lo: DVec3,
    /// Brick edge length.
    pub cell: f64,
    pub dims: [u32; 3],
    /// `[min, max]` per brick, x fastest.
    pub ranges: Vec<[f64; 2]>,
}

/// The bricks a transfer function makes transparent: the input of a skipping march.
#[derive(Clone, Debug, PartialEq)]
pub struct EmptyBricks {
    pub lo: DVec3,
    pub cell: f64,
    pub dims: [u32; 3],
    /// [`FLAG_TRANSPARENT`] plus the transparent run, [`FLAG_NO_MATERIAL`], or 0 (samples there
    /// may show).
    pub flags: Vec<u32>,
    /// Bricks with material that are transparent.
    pub transparent: usize,
    /// Bricks with material.
    pub occupied: usize,
}

impl FieldRanges {
    /// The ranges of `model` (its blocks' shown field: the field, or the normalized w parameter
    /// where a block has none, as the shaders show it).
    pub fn build(model: &Model) -> Result<Self, SplineError> {
        let bbox = model.bbox();
        let size = bbox.size();
        let longest = size.max_element();
        if !(longest > 0.0 && longest.is_finite()) {
            return Err(SplineError::Other(format!(
                "the model box {bbox:?} has no extent for empty-space bricks"
            )));
        }
        let cell = brick_size(model);
        let margin = EMPTY_MARGIN_CELLS * cell;
        let lo = bbox.min - DVec3::splat(margin);
        let dims = [0, 1, 2].map(|a| (((size[a] + 2.0 * margin) / cell).ceil() as u32).max(1));
        let mut ranges =
            vec![[f64::INFINITY, f64::NEG_INFINITY]; (dims[0] * dims[1] * dims[2]) as usize];
        for block in &model.blocks {
            for (bbox, range) in element_bounds(&block.geometry, block.field.as_ref(), cell)? {
                let b = bbox.expanded(margin);
                let c0 = brick_of(lo, cell, dims, b.min);
                let c1 = brick_of(lo, cell, dims, b.max);
                for z in c0[2]..=c1[2] {
                    for y in c0[1]..=c1[1] {
                        for x in c0[0]..=c1[0] {
                            let r = &mut ranges[(x + dims[0] * (y + dims[1] * z)) as usize];
                            r[0] = r[0].min(range[0]);
                            r[1] = r[1].max(range[1]);
                        }
                    }
                }
            }
        }
        Ok(Self {
            lo,
            cell,
            dims,
            ranges,
        })
    }

    /// The bricks a frame with `tf` skips, `None` where none is transparent (the GPU's table:
    /// [`crate::scene::TF_TABLE_ENTRIES`] entries).
    pub fn empty_bricks(&self, tf: &TransferFunction) -> Option<EmptyBricks> {
        let bricks = self.transparent_bricks(tf, &tf.bake(crate::scene::TF_TABLE_ENTRIES));
        bricks.any().then_some(bricks)
    }

    /// The bricks over which `tf` is transparent: its exact alpha and its baked `table` (the
    /// GPU's, [`TransferFunction::bake`]) are 0 over the whole interval.
    pub fn transparent_bricks(&self, tf: &TransferFunction, table: &[[f32; 4]]) -> EmptyBricks {
        let test = TransparencyTest::new(tf, table);
        let mut transparent = 0;
        let mut occupied = 0;
        let flags = self
            .ranges
            .iter()
            .map(|&[a, b]| {
                if a.partial_cmp(&b).is_none_or(|o| o.is_gt()) {
                    return FLAG_NO_MATERIAL;
                }
                occupied += 1;
                let run = test.transparent_run(a, b);
                transparent += run.is_some() as usize;
                run.map_or(0, |r| FLAG_TRANSPARENT + r)
            })
            .collect();
        EmptyBricks {
            lo: self.lo,
            cell: self.cell,
            dims: self.dims,
            flags,
            transparent,
            occupied,
        }
    }
}

/// Whether a frame of `model` with `set` and `tf` skips at all: the settings ask for it with
/// linear interpolation, `tf` is transparent over an interval of the field's values (else no
/// bounds are built), the frame has no isosurface or slice (either can lie in a brick the volume
/// leaves empty), the model shows its own field (the bricks' bounds are its control values'; a
/// derived field has none), and jumps pay at the step. The one decision of the CPU twin and the GPU.
pub fn skipping_wanted(
    model: &Model,
    set: &crate::raycast::MarchSettings,
    tf: &TransferFunction,
) -> bool {
    let (lo, hi) = model.field_range().unwrap_or((0.0, 1.0));
    set.empty_space_skipping
        && set.surfaces.is_empty()
        && model.derived.is_none()
        && set.interpolation == crate::scene::ScalarInterpolation::Linear
        && transparent_within(tf, lo, hi)
        && jumps_pay(brick_size(model), set.step)
}

/// The brick edge length of `model`'s bounds ([`FieldRanges::cell`]).
pub fn brick_size(model: &Model) -> f64 {
    model.bbox().size().max_element() / BRICKS_ALONG_LONGEST as f64
}

/// Whether jumps save more than their test costs at `step`: a run of bricks must hold lattice
/// points besides a jump's two ends, so the step is at most two bricks; at coarser steps a
/// jump saves too few samples to pay for its test.
pub fn jumps_pay(cell: f64, step: f64) -> bool {
    step <= 2.0 * cell
}

/// Whether `tf` is transparent (alpha 0) over an interval of positive length within [lo, hi]:
/// the function is linear between its points, so on a piece it is 0 where it is 0 at two inner
/// points.
pub fn transparent_within(tf: &TransferFunction, lo: f64, hi: f64) -> bool {
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        return false;
    }
    let mut cuts: Vec<f64> = tf
        .points()
        .iter()
        .map(|p| p.value)
        .filter(|v| *v > lo && *v < hi)
        .collect();
    cuts.insert(0, lo);
    cuts.push(hi);
    cuts.windows(2).any(|w| {
        let zero = |f: f64| tf.eval(w[0] + f * (w[1] - w[0]))[3] == 0.0;
        w[1] > w[0] && zero(1.0 / 3.0) && zero(2.0 / 3.0)
    })
}

/// Clamped brick coordinates of a point.
fn brick_of(lo: DVec3, cell: f64, dims: [u32; 3], x: DVec3) -> [u32; 3] {
    [0, 1, 2].map(|a| {
        let c = ((x[a] - lo[a]) / cell).floor();
        c.clamp(0.0, (dims[a] - 1) as f64) as u32
    })
}

/// Per element of the refined block: its world box and its field range.
fn element_bounds(
    geometry: &SplineVolume,
    field: Option<&SplineVolume>,
    cell: f64,
) -> Result<Vec<(Aabb, [f64; 2])>, SplineError> {
    // Subdivide every knot span so that an element's box is about half a brick, within
    // MAX_REFINED_ELEMENTS per block (a block of many elements has small ones already).
    let elements = geometry.elements();
    let widest = elements
        .iter()
        .map(|e| e.bbox.diagonal())
        .fold(0.0, f64::max);
    let budget = (MAX_REFINED_ELEMENTS as f64 / elements.len().max(1) as f64).cbrt();
    let m = ((2.0 * widest / cell).ceil() as usize)
        .min(budget.floor() as usize)
        .clamp(1, MAX_SUBDIVISION);
    let mut geo = geometry.clone();
    let mut fld = field.cloned();
    for axis in 0..3 {
        let mut breaks = geometry.knots()[axis].breakpoints();
        if let Some(f) = field {
            breaks.extend(f.knots()[axis].breakpoints());
        }
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let mut targets = Vec::new();
        for w in breaks.windows(2) {
            targets.push(w[0]);
            for j in 1..m {
                targets.push(w[0] + (w[1] - w[0]) * j as f64 / m as f64);
            }
        }
        for vol in std::iter::once(&mut geo).chain(fld.as_mut()) {
            let have = vol.knots()[axis].breakpoints();
            let (d0, d1) = vol.knots()[axis].domain();
            for &t in &targets {
                if t > d0 && t < d1 && !have.contains(&t) {
                    *vol = vol.with_knot(axis, t)?;
                }
            }
        }
    }
    let elements = geo.elements();
    let (w_lo, w_hi) = geo.domain()[2];
    let ranges: Vec<[f64; 2]> = match &fld {
        Some(f) => value_ranges(f),
        None => elements
            .iter()
            .map(|e| {
                let n = |w: f64| (w - w_lo) / (w_hi - w_lo);
                [n(e.param[2].0), n(e.param[2].1)]
            })
            .collect(),
    };
    if ranges.len() != elements.len() {
        return Err(SplineError::Other(format!(
            "refined geometry has {} elements, the field {}",
            elements.len(),
            ranges.len()
        )));
    }
    Ok(elements.into_iter().map(|e| e.bbox).zip(ranges).collect())
}

/// Per element (the order of [`SplineVolume::elements`]): min and max of its `order^3` active
/// control values (first component), which bound the element's values.
fn value_ranges(v: &SplineVolume) -> Vec<[f64; 2]> {
    let e = [0, 1, 2].map(|d| v.knots()[d].elements());
    let ord = v.orders();
    let mut out = Vec::with_capacity(e[0].len() * e[1].len() * e[2].len());
    for &(sw, ..) in &e[2] {
        for &(sv, ..) in &e[1] {
            for &(su, ..) in &e[0] {
                let mut r = [f64::INFINITY, f64::NEG_INFINITY];
                for k in sw + 1 - ord[2]..=sw {
                    for j in sv + 1 - ord[1]..=sv {
                        for i in su + 1 - ord[0]..=su {
                            let c = v.control_value(v.index(i, j, k))[0];
                            r = [r[0].min(c), r[1].max(c)];
                        }
                    }
                }
                out.push(r);
            }
        }
    }
    out
}

/// Whether a transfer function is transparent over a value interval, in the exact function and in
/// its baked table, with a prefix count of the table's opaque entries.
struct TransparencyTest<'a> {
    tf: &'a TransferFunction,
    /// opaque[i] = table entries below i with alpha > 0.
    opaque: Vec<u32>,
    lo: f64,
    hi: f64,
}

impl<'a> TransparencyTest<'a> {
    fn new(tf: &'a TransferFunction, table: &[[f32; 4]]) -> Self {
        let mut opaque = Vec::with_capacity(table.len() + 1);
        let mut count = 0;
        opaque.push(count);
        for e in table {
            count += (e[3] > 0.0) as u32;
            opaque.push(count);
        }
        let (lo, hi) = tf.domain();
        Self { tf, opaque, lo, hi }
    }

    /// The table's transparent run that [a, b] lies in (the count of opaque entries below it),
    /// where the function is transparent over [a, b].
    fn transparent_run(&self, a: f64, b: f64) -> Option<u32> {
        if !self.transparent(a, b) {
            return None;
        }
        let n = self.opaque.len() - 1;
        Some(self.opaque[self.index(a).min(n)])
    }

    /// The table position's entry at or below `v` (the first entry `transfer` reads in WGSL).
    fn index(&self, v: f64) -> usize {
        let n = self.opaque.len() - 1;
        (((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0) * (n.max(2) - 1) as f64).floor()
            as usize
    }

    fn transparent(&self, a: f64, b: f64) -> bool {
        let alpha_zero = |v: f64| self.tf.eval(v)[3] == 0.0;
        let exact = alpha_zero(a)
            && alpha_zero(b)
            && self
                .tf
                .points()
                .iter()
                .filter(|p| p.value > a && p.value < b)
                .all(|p| p.rgba[3] == 0.0);
        let n = self.opaque.len() - 1;
        if !exact || n < 2 {
            return exact && n < 2;
        }
        // The GPU's `transfer` reads entries floor(x) and floor(x) + 1 at x = the value's table
        // position; one more each way for f32 rounding.
        let x = |v: f64| ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0) * (n - 1) as f64;
        let i0 = (x(a).floor() as usize).saturating_sub(1);
        let i1 = (x(b).floor() as usize + 2).min(n - 1);
        self.opaque[i1 + 1] == self.opaque[i0]
    }
}

impl EmptyBricks {
    /// Whether any brick with material is transparent (else a march has nothing to skip).
    pub fn any(&self) -> bool {
        self.transparent > 0
    }

    /// The lattice index the march goes on from after the sample at index `i` of a segment that
    /// starts at `lambda_in` on the ray `eye + lambda dir` and is `length` long: the last lattice
    /// point before the exit of the sample's brick if that brick is transparent, else `i`.
    /// `bound` is how far a sample's point may lie from its ray position (Newton's stop or the
    /// voxel diagonal), `valid` whether the sample has a value (grid methods: grid data there),
    /// `frustum` the pixel-frustum radius at a point where Newton stops at it.
    /// Twin of `skip_target` in `shaders/`.
    #[allow(clippy::too_many_arguments)]
    pub fn skip_target(
        &self,
        g: DVec3,
        eye: DVec3,
        dir: DVec3,
        lambda_in: f64,
        length: f64,
        step: f64,
        i: u32,
        bound: f64,
        valid: bool,
        frustum: Option<&dyn Fn(DVec3) -> f64>,
    ) -> u32 {
        let n = DVec3::new(
            self.dims[0] as f64,
            self.dims[1] as f64,
            self.dims[2] as f64,
        );
        let flag_at = |c: DVec3| {
            let inside = c.cmpge(DVec3::ZERO).all() && c.cmplt(n).all();
            inside.then(|| self.flags[(c.x + n.x * (c.y + n.y * c.z)) as usize])
        };
        let mut c = ((g - self.lo) / self.cell).floor();
        let Some(flag) = flag_at(c) else {
            return i;
        };
        // A sample with a value jumps in a transparent brick, one without (a grid sample without
        // data) only where no material is near: a jump over samples with values would change
        // the interval the next one closes.
        let brick_ok = if valid {
            flag >= FLAG_TRANSPARENT
        } else {
            flag == FLAG_NO_MATERIAL
        };
        if !brick_ok {
            return i;
        }
        // On through the next bricks of the same run (or without material, for a sample
        // without a value), at most MAX_RUN_BRICKS in all.
        let (mut exit, mut axis) = brick_exit(self.lo + c * self.cell, self.cell, eye, dir);
        for _ in 1..MAX_RUN_BRICKS {
            let mut next = c;
            next[axis] += dir[axis].signum();
            if flag_at(next) != Some(flag) {
                break;
            }
            c = next;
            (exit, axis) = brick_exit(self.lo + c * self.cell, self.cell, eye, dir);
        }
        let reach = frustum.map_or(0.0, |r| r(eye + exit * dir));
        let accurate = bound.max(reach) <= EMPTY_MARGIN_CELLS * self.cell;
        if !accurate {
            return i;
        }
        // The last lattice point in the run, and before the segment's out point.
        let k = ((exit - lambda_in) / step)
            .floor()
            .min((length / step).ceil() - 1.0);
        if k > i as f64 { k as u32 } else { i }
    }
}

/// The ray's exit from the brick at `lo` (edge `cell`): its lambda and the axis of the face it
/// leaves through (the smallest far-face lambda; ties: the lower axis).
fn brick_exit(lo: DVec3, cell: f64, o: DVec3, d: DVec3) -> (f64, usize) {
    let mut out = (f64::INFINITY, 0);
    for a in 0..3 {
        if d[a] != 0.0 {
            let face = if d[a] > 0.0 { lo[a] + cell } else { lo[a] };
            let t = (face - o[a]) / d[a];
            if t < out.0 {
                out = (t, a);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::TfPoint;

    fn tf(points: &[[f64; 5]]) -> TransferFunction {
        TransferFunction::new(
            points
                .iter()
                .map(|p| TfPoint {
                    value: p[0],
                    rgba: [p[1] as f32, p[2] as f32, p[3] as f32, p[4] as f32],
                })
                .collect(),
        )
        .unwrap()
    }

    /// Knot insertion changes the control net, never the volume.
    #[test]
    fn knot_insertion_keeps_the_volume() {
        for model in [
            crate::builtin::twisted_bar(),
            crate::builtin::rational_annulus(),
        ] {
            let v = &model.blocks[0].geometry;
            let (d0, d1) = v.domain()[1];
            let r = v.with_knot(1, d0 + 0.37 * (d1 - d0)).unwrap();
            let r = r.with_knot(2, {
                let (a, b) = r.domain()[2];
                a + 0.61 * (b - a)
            });
            let r = r.unwrap();
            assert_eq!(r.n_ctrl()[1], v.n_ctrl()[1] + 1);
            for s in 0..=20 {
                let f = s as f64 / 20.0;
                let uvw = [0, 1, 2].map(|a| {
                    let (lo, hi) = v.domain()[a];
                    lo + (hi - lo) * ((f * (a as f64 + 1.3)) % 1.0)
                });
                let e = (v.point(uvw) - r.point(uvw)).length();
                assert!(e < 1e-12, "at {uvw:?}: {e}");
            }
        }
    }

    /// Every value of the field at points of a brick (and within its margin) lies in the brick's
    /// interval: the bounds hold for the built-in models, including the multi-block part.
    #[test]
    fn brick_intervals_bound_the_field() {
        for model in [
            crate::builtin::twisted_bar(),
            crate::builtin::multi_block_part(),
        ] {
            let fr = FieldRanges::build(&model).unwrap();
            let mut checked = 0;
            for block in &model.blocks {
                let field = block.field.as_ref().unwrap();
                let dom = block.geometry.domain();
                for s in 0..2000u32 {
                    // A low-discrepancy walk over the parameter box.
                    let f = [0.7548776662, 0.5698402910, 0.4173632]
                        .map(|a| ((s as f64 + 0.5) * a) % 1.0);
                    let uvw = [0, 1, 2].map(|a| dom[a].0 + (dom[a].1 - dom[a].0) * f[a]);
                    let x = block.geometry.point(uvw);
                    let v = field.eval_scalar(uvw);
                    let c = brick_of(fr.lo, fr.cell, fr.dims, x);
                    let r = fr.ranges[(c[0] + fr.dims[0] * (c[1] + fr.dims[1] * c[2])) as usize];
                    assert!(
                        r[0] <= v && v <= r[1],
                        "{}: field {v} at {x:?} outside brick {c:?}'s {r:?}",
                        block.name
                    );
                    checked += 1;
                }
            }
            assert!(checked >= 2000);
            if model.blocks.len() == 1 {
                // The bar's field varies by a third of its range within a brick (median).
                continue;
            }
            // The bounds are not vacuous: for the part, most occupied bricks span under half the
            // field range (90% under 0.46, the median 0.15).
            let (lo, hi) = model.field_range().unwrap();
            let narrow = fr
                .ranges
                .iter()
                .filter(|r| r[0] <= r[1] && r[1] - r[0] < 0.5 * (hi - lo))
                .count();
            let occupied = fr.ranges.iter().filter(|r| r[0] <= r[1]).count();
            assert!(
                narrow * 10 >= occupied * 8,
                "{narrow} of {occupied} bricks narrow"
            );
        }
    }

    /// A brick is transparent only where the exact function and the table are both 0 over it.
    #[test]
    fn transparency_needs_the_exact_function_and_the_table() {
        let f = tf(&[
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.5, 0.0, 0.0, 1.0, 0.0],
            [0.6, 1.0, 0.0, 0.0, 0.5],
            [1.0, 1.0, 0.0, 0.0, 0.5],
        ]);
        let table = f.bake(11);
        let t = TransparencyTest::new(&f, &table);
        assert!(t.transparent(0.0, 0.3));
        assert!(
            t.transparent(-1.0, 0.3),
            "below the domain: the first entry"
        );
        assert!(
            !t.transparent(0.3, 0.55),
            "the exact function rises after 0.5"
        );
        // Entries 0.5 (0) and 0.6 (> 0) interpolate: the table is opaque just below 0.5's
        // neighbour, with one entry of slack each way.
        assert!(!t.transparent(0.3, 0.45));
        assert!(t.transparent(0.1, 0.25));
        assert!(!t.transparent(0.7, 0.8));
    }

    /// Only a transparent interval of positive length inside the field's values counts.
    #[test]
    fn transparent_within_needs_an_interval() {
        let rainbow = crate::scene::TransferFunctionSpec::default()
            .resolve(Some((0.0, 1.0)))
            .unwrap();
        assert!(!transparent_within(&rainbow, 0.0, 1.0), "alpha 0 only at 0");
        assert!(
            transparent_within(&rainbow, -0.5, 1.0),
            "clamped below its domain"
        );
        let f = tf(&[
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.5, 0.0, 0.0, 1.0, 0.0],
            [0.6, 1.0, 0.0, 0.0, 0.5],
        ]);
        assert!(transparent_within(&f, 0.4, 0.55));
        assert!(!transparent_within(&f, 0.52, 0.9));
    }

    /// The jump lands on the last lattice point of its run of bricks, never on or past the out point.
    #[test]
    fn skip_target_stays_in_the_run_and_before_the_out_point() {
        let eb = EmptyBricks {
            lo: DVec3::ZERO,
            cell: 1.0,
            dims: [4, 1, 1],
            flags: vec![0, FLAG_TRANSPARENT, FLAG_TRANSPARENT + 1, FLAG_NO_MATERIAL],
            transparent: 2,
            occupied: 4,
        };
        let eye = DVec3::new(-1.0, 0.5, 0.5);
        let dir = DVec3::X;
        // Segments start at lambda 1 (x = 0); step 1/8 (exact in binary).
        let at = |i: u32| eye + (1.0 + 0.125 * i as f64) * dir;
        // Brick 0 is opaque: no jump.
        assert_eq!(
            eb.skip_target(at(3), eye, dir, 1.0, 4.0, 0.125, 3, 0.0, true, None),
            3
        );
        // In brick 1 (x in [1, 2)) the jump goes to x = 2, the exit (within the margin).
        let k = eb.skip_target(at(12), eye, dir, 1.0, 4.0, 0.125, 12, 0.0, true, None);
        assert_eq!(k, 16);
        // Bricks 1 and 2 of one transparent run: one jump crosses both, to x = 3.
        let run = EmptyBricks {
            flags: vec![0, FLAG_TRANSPARENT, FLAG_TRANSPARENT, FLAG_NO_MATERIAL],
            ..eb.clone()
        };
        let k = run.skip_target(at(12), eye, dir, 1.0, 4.0, 0.125, 12, 0.0, true, None);
        assert_eq!(k, 24);
        // The segment ends at x = 1.55: the jump stops one sample before its out point.
        let k = eb.skip_target(at(9), eye, dir, 1.0, 1.55, 0.125, 9, 0.0, true, None);
        assert_eq!(k, 12);
        // A sample without a value jumps only where no material is near (brick 3), up to the
        // last sample before the out point at x = 4.
        assert_eq!(
            eb.skip_target(at(12), eye, dir, 1.0, 4.0, 0.125, 12, 0.0, false, None),
            12
        );
        assert_eq!(
            eb.skip_target(at(25), eye, dir, 1.0, 4.0, 0.125, 25, 0.0, false, None),
            31
        );
        // A sample less accurate than the margin does not jump.
        assert_eq!(
            eb.skip_target(at(12), eye, dir, 1.0, 4.0, 0.125, 12, 0.6, true, None),
            12
        );
        let far = |_x: DVec3| 0.6;
        assert_eq!(
            eb.skip_target(at(12), eye, dir, 1.0, 4.0, 0.125, 12, 0.0, true, Some(&far)),
            12
        );
    }
}
