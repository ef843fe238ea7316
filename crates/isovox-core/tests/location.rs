//! Point location through the BVH gives the answers a scan of every block (and, in the
//! voxelizer, of every element) gives: on the built-in models and on a model of 10,000 blocks.
//!
//! The reference scans are the straightforward loops, written here: every block whose grown box
//! contains the point, in block order, inverted with the locator's own seeds and settings; every
//! element whose box grown by the margin contains the point, in element order.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::inversion::{InversionStatus, SeedGrid, invert_seeded};
use isovox_core::knots::KnotVector;
use isovox_core::model::{Block, Located, Locator};
use isovox_core::voxel::{ElementIndex, GridSpec};
use isovox_core::{Aabb, Model, SplineVolume, builtin};
use std::time::{Duration, Instant};

/// SplitMix64: a fixed-seed generator, so every run tests the same points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A uniform point in `b`.
    fn point_in(&mut self, b: &Aabb) -> DVec3 {
        let s = b.size();
        b.min + DVec3::new(s.x * self.unit(), s.y * self.unit(), s.z * self.unit())
    }
}

/// `nx * ny * nz` trilinear blocks (one element each), the unit cubes of a grid twisted about
/// the z axis through the grid's centre by `twist` radians per unit of z: neighbours share their
/// corners exactly, and no block is a box.
fn twisted_grid(n: [usize; 3], twist: f64) -> Model {
    let c = DVec3::new(n[0] as f64 / 2.0, n[1] as f64 / 2.0, 0.0);
    let map = |p: DVec3| {
        let (s, co) = (twist * p.z).sin_cos();
        let q = p - c;
        c + DVec3::new(co * q.x - s * q.y, s * q.x + co * q.y, q.z)
    };
    let knots = || KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap();
    let mut blocks = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let mut coefs = Vec::with_capacity(24);
                for dk in 0..2 {
                    for dj in 0..2 {
                        for di in 0..2 {
                            let p = DVec3::new((i + di) as f64, (j + dj) as f64, (k + dk) as f64);
                            coefs.extend(map(p).to_array());
                        }
                    }
                }
                let g = SplineVolume::new([knots(), knots(), knots()], 3, coefs, None).unwrap();
                blocks.push(Block::new(format!("b{i}_{j}_{k}"), g, None).unwrap());
            }
        }
    }
    Model {
        blocks,
        field_name: None,
        vector_name: None,
        derived: None,
    }
}

/// The block scan [`Locator`] replaces: per block its seed grid and box grown by 1e-9 of the
/// model size, inverted with the locator's settings.
struct ScanLocator<'a> {
    model: &'a Model,
    seeds: Vec<SeedGrid>,
    boxes: Vec<Aabb>,
    locator: Locator<'a>,
}

impl<'a> ScanLocator<'a> {
    fn new(model: &'a Model) -> Self {
        let size = model.size();
        Self {
            model,
            seeds: model
                .blocks
                .iter()
                .map(|b| SeedGrid::new(&b.geometry))
                .collect(),
            boxes: model
                .blocks
                .iter()
                .map(|b| b.bbox().expanded(1e-9 * size))
                .collect(),
            locator: Locator::new(model),
        }
    }

    fn try_block(&self, b: usize, x: DVec3, guess: Option<[f64; 3]>) -> Option<Located> {
        if !self.boxes[b].contains(x) {
            return None;
        }
        let l = &self.locator;
        let inv = invert_seeded(
            &self.model.blocks[b].geometry,
            &self.seeds[b],
            x,
            guess,
            &l.opts,
            l.max_seeds,
        );
        (inv.status == InversionStatus::Inside).then_some(Located {
            block: b,
            uvw: inv.uvw,
            distance: inv.distance,
            iterations: inv.iterations,
        })
    }

    fn locate(&self, x: DVec3, hint: Option<(usize, [f64; 3])>) -> Option<Located> {
        if let Some((b, uvw)) = hint
            && b < self.boxes.len()
            && let Some(l) = self.try_block(b, x, Some(uvw))
        {
            return Some(l);
        }
        (0..self.boxes.len())
            .filter(|&b| Some(b) != hint.map(|h| h.0))
            .find_map(|b| self.try_block(b, x, None))
    }

    fn containing(&self, x: DVec3) -> Vec<Located> {
        (0..self.boxes.len())
            .filter_map(|b| self.try_block(b, x, None))
            .collect()
    }
}

/// `n` points uniform in the model's box grown by 5% (so some lie outside every block).
fn sample_points(model: &Model, n: usize, seed: u64) -> Vec<DVec3> {
    let b = model.bbox();
    let grown = b.expanded(0.05 * b.diagonal());
    let mut rng = Rng(seed);
    (0..n).map(|_| rng.point_in(&grown)).collect()
}

/// `n` points on and near the blocks (a thin shell fills little of its box): a random block's
/// image of a random parameter, every other one moved by up to 2% of the model size, so that
/// the points lie inside, on shared faces and just outside.
fn points_near_blocks(model: &Model, n: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = Rng(seed);
    let size = model.size();
    (0..n)
        .map(|p| {
            let g = &model.blocks[(rng.next() % model.blocks.len() as u64) as usize].geometry;
            let uvw = g.domain().map(|(lo, hi)| match rng.next() % 4 {
                0 => lo,
                _ => lo + (hi - lo) * rng.unit(),
            });
            let x = g.point(uvw);
            if p % 2 == 0 {
                x
            } else {
                let d = DVec3::new(rng.unit(), rng.unit(), rng.unit()) - 0.5;
                x + d * (0.04 * size * rng.unit())
            }
        })
        .collect()
}

/// Locate, located-with-hint and containing equal the scan's at every point; returns how many
/// points lay in a block.
fn check_against_scan(model: &Model, points: &[DVec3], name: &str) -> usize {
    let (scan, locator) = (ScanLocator::new(model), Locator::new(model));
    let mut found = 0;
    let mut prev: Option<Located> = None;
    for (p, &x) in points.iter().enumerate() {
        let got = locator.locate(x, None);
        assert_eq!(got, scan.locate(x, None), "{name}: point {p} at {x}");
        // The previous point's answer as the hint: the coherent march's use.
        let hint = prev.map(|l| (l.block, l.uvw));
        assert_eq!(
            locator.locate(x, hint),
            scan.locate(x, hint),
            "{name}: point {p} at {x}, hint {hint:?}"
        );
        if p % 4 == 0 {
            assert_eq!(
                locator.containing(x),
                scan.containing(x),
                "{name}: point {p}"
            );
        }
        found += usize::from(got.is_some());
        prev = got.or(prev);
    }
    found
}

#[test]
fn the_locator_answers_as_a_scan_of_every_block_on_the_builtins() {
    for &name in builtin::names() {
        let model = builtin::by_name(name).unwrap();
        let mut points = points_near_blocks(&model, 600, 11);
        points.extend(sample_points(&model, 200, 12));
        let found = check_against_scan(&model, &points, name);
        // Half of the near points are block points (faces included), all of them locatable.
        assert!(found >= 300, "{name}: only {found} of 800 points located");
    }
}

#[test]
fn the_locator_answers_as_a_scan_on_10000_blocks() {
    let t = Instant::now();
    let model = twisted_grid([20, 20, 25], 0.02);
    assert_eq!(model.blocks.len(), 10_000);
    let built = t.elapsed();
    let points = sample_points(&model, 10_000, 3);
    let scan = ScanLocator::new(&model);
    let t = Instant::now();
    let locator = Locator::new(&model);
    let t_new = t.elapsed();
    let stats = locator.index().unwrap().stats();
    assert_eq!(stats.items, 10_000);
    // Timed three times each, alternating, keeping the fastest (the machine is shared).
    let (mut want, mut got) = (Vec::new(), Vec::new());
    let (mut t_scan, mut t_bvh) = (Duration::MAX, Duration::MAX);
    for _ in 0..3 {
        let t = Instant::now();
        want = points.iter().map(|&x| scan.locate(x, None)).collect();
        t_scan = t_scan.min(t.elapsed());
        let t = Instant::now();
        got = points.iter().map(|&x| locator.locate(x, None)).collect();
        t_bvh = t_bvh.min(t.elapsed());
    }
    for (p, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "point {p} at {}", points[p]);
    }
    let found = got.iter().filter(|l| l.is_some()).count();
    println!(
        "10,000 blocks (built in {built:.2?}): {found} of 10,000 points located; scan {t_scan:.2?}, \
         locator {t_bvh:.2?} (Locator::new {t_new:.2?}, index {stats:?})"
    );
    // Independently: the grid untwisted is the box [0, 20] x [0, 20] x [0, 25], up to the
    // trilinear blocks' chords of the twist (sagitta under 1e-3), so a point farther than 1e-2
    // from that box's boundary is located exactly when it lies inside.
    let mut decided = 0;
    for (p, (&x, l)) in points.iter().zip(&got).enumerate() {
        let (s, co) = (-0.02 * x.z).sin_cos();
        let q = x - DVec3::new(10.0, 10.0, 0.0);
        let u = DVec3::new(co * q.x - s * q.y + 10.0, s * q.x + co * q.y + 10.0, x.z);
        let hi = DVec3::new(20.0, 20.0, 25.0);
        let depth = u.min(hi - u).min_element();
        if depth.abs() > 1e-2 {
            assert_eq!(l.is_some(), depth > 0.0, "point {p} at {x}, {depth} inside");
            decided += 1;
        }
    }
    assert!(
        found > 2000 && decided > 9000,
        "{found} located, {decided} decided"
    );
    // Hints and multi-block containment at points on and near the blocks (on shared faces).
    let near = points_near_blocks(&model, 1000, 4);
    check_against_scan(&model, &near, "10,000 blocks");
}

/// The elements [`ElementIndex::near`] lists equal a scan of every element box at every voxel
/// centre of a grid (and the seed grid's), with no margin and with the boundary layer's reach.
fn check_elements_against_scan(model: &Model, res: [u32; 3], name: &str) -> usize {
    let index = ElementIndex::new(model);
    let boxes: Vec<Aabb> = model
        .blocks
        .iter()
        .flat_map(|b| b.geometry.elements().into_iter().map(|e| e.bbox))
        .collect();
    assert_eq!(index.len(), boxes.len(), "{name}");
    let spec = GridSpec::for_model(model, res).with_boundary_layer(true);
    let (mut listed, mut got) = (0, Vec::new());
    for margin in [0.0, spec.boundary_layer_reach()] {
        for k in 0..res[2] {
            for j in 0..res[1] {
                for i in 0..res[0] {
                    let x = spec.centre(i, j, k);
                    index.near(x, margin, &mut got);
                    let want: Vec<u32> = (0..boxes.len() as u32)
                        .filter(|&c| boxes[c as usize].expanded(margin).contains(x))
                        .collect();
                    assert_eq!(got, want, "{name}: voxel ({i}, {j}, {k}), margin {margin}");
                    listed += want.len();
                }
            }
        }
    }
    listed
}

#[test]
fn the_voxelizer_lists_the_elements_a_scan_lists() {
    for &name in builtin::names() {
        let model = builtin::by_name(name).unwrap();
        let listed = check_elements_against_scan(&model, [24, 20, 16], name);
        assert!(listed > 24 * 20 * 16, "{name}: {listed} candidates in all");
    }
    let model = twisted_grid([20, 20, 25], 0.02);
    let listed = check_elements_against_scan(&model, [30, 30, 32], "10,000 blocks");
    assert!(listed > 30 * 30 * 32, "{listed} candidates in all");
}
