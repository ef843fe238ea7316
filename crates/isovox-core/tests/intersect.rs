//! Ray / boundary-face intersection (`isovox_core::intersect`): segments contain the interior
//! points they were aimed at, hits lie on their faces and on the ray, counts are even, edges and
//! corners are deduplicated, left-handed blocks and collapsed faces work, shared faces agree,
//! misses cost nothing, and the sub-patch boxes contain their surface.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::intersect::{
    Hit, IntersectOptions, IntersectStats, PatchOptions, PatchSet, Segment, SkipReason,
    TANGENT_COS, element_point, hit_normal, intersect_ray, pair_segments, patch_point, ray_box,
    sub_patch_bezier,
};
use isovox_core::knots::KnotVector;
use isovox_core::model::{Block, Model};
use isovox_core::{Face, SplineVolume, builtin};

/// SplitMix64: deterministic, dependency-free.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

const MODELS: [&str; 6] = [
    "twisted_bar",
    "multi_block_part",
    "collapsed_cylinder",
    "thin_shell",
    "left_handed_block",
    "rational_annulus",
];

struct Setup {
    model: Model,
    set: PatchSet,
    opts: IntersectOptions,
}

/// Every face intersected, hits paired per block (the grid methods' pass 1).
fn setup_model(model: Model) -> Setup {
    let set = PatchSet::new(&model, &PatchOptions::default());
    let opts = IntersectOptions {
        boundary_only: false,
        ..IntersectOptions::reference(model.size())
    };
    Setup { model, set, opts }
}

fn setup(name: &str) -> Setup {
    setup_model(builtin::by_name(name).unwrap())
}

/// The boundary alone intersected, hits paired per conforming component (the direct method).
fn setup_union(name: &str) -> Setup {
    let s = setup(name);
    Setup {
        opts: IntersectOptions::reference(s.model.size()),
        ..s
    }
}

/// A random parameter strictly inside a block's domain (1 % away from every face).
fn interior(rng: &mut Rng, v: &SplineVolume) -> [f64; 3] {
    let d = v.domain();
    [0, 1, 2].map(|k| d[k].0 + (d[k].1 - d[k].0) * rng.range(0.01, 0.99))
}

/// Like [`interior`], but one coordinate within 1e-6 .. 1e-2 (relative) of a face: rays aimed at
/// such points often graze the surface.
fn near_face(rng: &mut Rng, v: &SplineVolume) -> [f64; 3] {
    let mut u = interior(rng, v);
    let d = v.domain();
    let k = rng.index(3);
    let e = 10f64.powf(rng.range(-6.0, -2.0)) * (d[k].1 - d[k].0);
    u[k] = if rng.f64() < 0.5 {
        d[k].0 + e
    } else {
        d[k].1 - e
    };
    u
}

/// A ray origin outside the model's bounding box.
fn outside(rng: &mut Rng, m: &Model) -> DVec3 {
    let b = m.bbox();
    b.center() + rng.unit() * (0.75 * b.diagonal() + 0.1)
}

fn trace(s: &Setup, origin: DVec3, dir: DVec3) -> (Vec<Hit>, Vec<Segment>, u32, IntersectStats) {
    let mut hits = Vec::new();
    let mut segs = Vec::new();
    let rs = intersect_ray(&s.set, origin, dir, &s.opts, &[], &mut hits);
    let stats = pair_segments(&hits, &mut segs);
    (hits, segs, stats.unpaired, rs)
}

#[derive(Default, Debug)]
struct Tally {
    rays: usize,
    hits: usize,
    unpaired: u32,
    missed: usize,
    max_on_face: f64,
    max_on_ray: f64,
    newton_per_ray: f64,
}

/// Every hit of one ray: finite, on its face (`|S(st) - point|`), on the ray, its uvw mapping to
/// the point through the volume, depth-sorted, and the segments ordered and well formed.
fn check_ray(s: &Setup, origin: DVec3, dir: DVec3, hits: &[Hit], segs: &[Segment], t: &mut Tally) {
    for h in hits {
        assert!(
            h.lambda.is_finite()
                && h.point.is_finite()
                && h.uvw.iter().all(|x| x.is_finite())
                && h.cos_theta.is_finite(),
            "non-finite hit {h:?}"
        );
        let surf = s.set.faces[h.block as usize][h.face as usize]
            .as_ref()
            .unwrap();
        let on_face = surf.eval(h.st).point.distance(h.point);
        let on_ray = (origin + h.lambda * dir).distance(h.point);
        let on_vol = s.model.blocks[h.block as usize]
            .geometry
            .point(h.uvw)
            .distance(h.point);
        assert!(on_face <= s.opts.tol, "hit off its face by {on_face}");
        assert!(on_ray <= s.opts.tol, "hit off the ray by {on_ray}: {h:?}");
        assert!(on_vol <= 1e-9 * s.model.size(), "uvw maps {on_vol} away");
        t.max_on_face = t.max_on_face.max(on_face);
        t.max_on_ray = t.max_on_ray.max(on_ray);
    }
    assert!(hits.windows(2).all(|w| w[0].lambda <= w[1].lambda));
    assert!(segs.windows(2).all(|w| w[0].lambda_in <= w[1].lambda_in));
    assert!(segs.iter().all(|g| g.lambda_in <= g.lambda_out));
    t.hits += hits.len();
    t.rays += 1;
}

/// Whether `lambda` lies in a segment that holds `block` (to `eps`): one of the block's own, or
/// one through its component where the boundary alone was intersected.
fn covered(s: &Setup, segs: &[Segment], block: usize, lambda: f64, eps: f64) -> bool {
    let key = |b: u32| s.opts.pairing_key(&s.set.topology, b);
    segs.iter().any(|g| {
        key(g.block) == key(block as u32)
            && g.lambda_in - eps <= lambda
            && lambda <= g.lambda_out + eps
    })
}

/// Rays from outside the model through points `x = phi(u)` of a random block (x at lambda = 1):
/// that block's segments must contain lambda = 1.
fn aimed_rays(s: &Setup, name: &str, n: usize, seed: u64, near: bool) -> Tally {
    let mut rng = Rng(seed);
    let mut t = Tally::default();
    let mut newton = 0u64;
    for _ in 0..n {
        let b = rng.index(s.model.blocks.len());
        let g = &s.model.blocks[b].geometry;
        let u = if near {
            near_face(&mut rng, g)
        } else {
            interior(&mut rng, g)
        };
        let origin = outside(&mut rng, &s.model);
        let dir = g.point(u) - origin;
        let (hits, segs, unpaired, rs) = trace(s, origin, dir);
        check_ray(s, origin, dir, &hits, &segs, &mut t);
        t.unpaired += unpaired;
        newton += rs.newton as u64;
        if !covered(s, &segs, b, 1.0, 1e-9) {
            t.missed += 1;
            eprintln!("{name}: block {b} u {u:?} in no segment: {segs:?}");
        }
    }
    t.newton_per_ray = newton as f64 / n as f64;
    eprintln!(
        "{name} ({}): {t:?}, {} patches",
        if near { "near faces" } else { "interior" },
        s.set.patches.len()
    );
    t
}

#[test]
fn segments_contain_the_interior_points_they_aim_at() {
    for (i, name) in MODELS.into_iter().enumerate() {
        for s in [setup(name), setup_union(name)] {
            let t = aimed_rays(&s, name, 400, 100 + i as u64, false);
            assert_eq!(t.missed, 0, "{name}");
            assert_eq!(t.unpaired, 0, "{name}");
            assert!(t.hits >= 2 * t.rays, "{name}");
        }
    }
}

/// The hard case: points within 1e-6 .. 1e-2 of a face, so many rays graze the surface near the
/// silhouette (a near-tangent chord: two roots close together on one sub-patch). Bound: at most
/// 1 in 1000 rays missed or unpaired (measured: 0 in these 6 x 1500 rays, and 0 in 120,000 such
/// rays during development).
#[test]
fn grazing_rays_near_the_surface_still_pair() {
    for (i, name) in MODELS.into_iter().enumerate() {
        let n = 1500;
        for s in [setup(name), setup_union(name)] {
            let t = aimed_rays(&s, name, n, 200 + i as u64, true);
            assert!(t.missed * 1000 <= n, "{name}: {t:?}");
            assert!(t.unpaired as usize * 1000 <= n, "{name}: {t:?}");
        }
    }
}

/// Random rays (origin outside the model, towards a random point of its bounding box, so some
/// miss and some graze): per block even hit counts. Bound: unpaired <= 1 per 1000 rays
/// (measured: 0 in 6 x 2000).
#[test]
fn random_rays_have_even_hit_counts() {
    let mut total = (0usize, 0u32);
    for (i, name) in MODELS.into_iter().enumerate() {
        let s = setup(name);
        let mut rng = Rng(300 + i as u64);
        let mut t = Tally::default();
        let n = 2000;
        let b = s.model.bbox();
        for _ in 0..n {
            let target = b.min + (b.max - b.min) * DVec3::new(rng.f64(), rng.f64(), rng.f64());
            let origin = outside(&mut rng, &s.model);
            let dir = (target - origin) * rng.range(0.5, 2.0);
            let (hits, segs, unpaired, rs) = trace(&s, origin, dir);
            check_ray(&s, origin, dir, &hits, &segs, &mut t);
            t.unpaired += unpaired;
            t.newton_per_ray += rs.newton as f64 / n as f64;
        }
        eprintln!("{name} (random rays): {t:?}");
        assert!(t.unpaired as usize * 1000 <= n, "{name}: {t:?}");
        total.0 += t.rays;
        total.1 += t.unpaired;
    }
    eprintln!("random rays: {} rays, {} unpaired", total.0, total.1);
}

/// Stopping at stationary points (`IntersectOptions::stop_at_stationary`) ends only runs that would not have
/// converged: on random and grazing rays through every built-in model, with the f32 tolerances of
/// the GPU (1e-6 of the size) and the reference's (1e-10), the hits are the same with the rule as
/// without it (run to the iteration cap), bit for bit; no ray takes more evaluations, and over all
/// models the rule saves at least a tenth of them (measured: 4% on the multi-block part, whose
/// flat faces few rays miss, to 27% on the thin shell; 16% in all).
#[test]
fn stopping_at_stationary_points_ends_misses_early_and_finds_the_same_hits() {
    let (mut total, mut total_without) = (0u64, 0u64);
    for (i, name) in MODELS.into_iter().enumerate() {
        let s = setup(name);
        let size = s.model.size();
        for tol in [1e-6 * size, 1e-10 * size] {
            let with = IntersectOptions { tol, ..s.opts };
            assert!(with.stop_at_stationary);
            let without = IntersectOptions {
                stop_at_stationary: false,
                ..with
            };
            let mut rng = Rng(700 + i as u64);
            let (mut evals, mut evals_without, mut hits) = (0u64, 0u64, 0usize);
            let b = s.model.bbox();
            for k in 0..600 {
                let origin = outside(&mut rng, &s.model);
                let target = if k % 2 == 0 {
                    b.min + (b.max - b.min) * DVec3::new(rng.f64(), rng.f64(), rng.f64())
                } else {
                    let bl = rng.index(s.model.blocks.len());
                    let g = &s.model.blocks[bl].geometry;
                    g.point(near_face(&mut rng, g))
                };
                let dir = target - origin;
                let (mut a, mut c) = (Vec::new(), Vec::new());
                let ra = intersect_ray(&s.set, origin, dir, &with, &[], &mut a);
                let rc = intersect_ray(&s.set, origin, dir, &without, &[], &mut c);
                assert_eq!(
                    a, c,
                    "{name}, tol {tol:e}: ray {k} from {origin} along {dir}"
                );
                assert!(ra.evaluations <= rc.evaluations, "{name}: ray {k}");
                evals += ra.evaluations as u64;
                evals_without += rc.evaluations as u64;
                hits += a.len();
            }
            let saved = 1.0 - evals as f64 / evals_without as f64;
            eprintln!(
                "{name}, tol {tol:.0e}: {hits} hits; evaluations {evals_without} -> {evals} ({:.0}% saved)",
                100.0 * saved
            );
            assert!(hits > 0, "{name}");
            total += evals;
            total_without += evals_without;
        }
    }
    let saved = 1.0 - total as f64 / total_without as f64;
    eprintln!(
        "all models: evaluations {total_without} -> {total} ({:.0}% saved)",
        100.0 * saved
    );
    assert!(saved >= 0.1, "only {:.1}% saved", 100.0 * saved);
}

// ---------------------------------------------------------------------------------------------
// Exact cases: unit cubes.
// ---------------------------------------------------------------------------------------------

/// A trilinear box block `[lo, hi]` (8 control points, open uniform linear knots on [0, 1]).
fn box_block(name: &str, lo: DVec3, hi: DVec3) -> Block {
    let kv = || KnotVector::open_uniform(2, 2, 0.0, 1.0).unwrap();
    let mut coefs = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                let t = DVec3::new(i as f64, j as f64, k as f64);
                let p = lo + (hi - lo) * t;
                coefs.extend([p.x, p.y, p.z]);
            }
        }
    }
    let g = SplineVolume::new([kv(), kv(), kv()], 3, coefs, None).unwrap();
    Block::new(name, g, None).unwrap()
}

fn cube_model() -> Model {
    Model {
        blocks: vec![box_block("cube", DVec3::ZERO, DVec3::ONE)],
        field_name: None,
    }
}

/// Expects exactly the hits `(lambda, face)` and one segment between them.
fn expect_two(s: &Setup, origin: DVec3, dir: DVec3, want: [(f64, Face); 2], what: &str) {
    let (hits, segs, unpaired, _) = trace(s, origin, dir);
    assert_eq!(hits.len(), 2, "{what}: {hits:?}");
    assert_eq!(unpaired, 0, "{what}");
    for (h, (l, f)) in hits.iter().zip(want) {
        assert!((h.lambda - l).abs() <= 1e-12, "{what}: {h:?} want {l}");
        // At an edge or corner any of the faces meeting there may be the one kept.
        let p = origin + l * dir;
        let on_face = match f.axis() {
            a if f.is_max() => (p[a] - 1.0).abs() < 1e-12,
            a => p[a].abs() < 1e-12,
        };
        assert!(on_face, "{what}: {p} not on {f:?}");
        for a in 0..3 {
            assert!((h.uvw[a] - p[a]).abs() < 1e-12, "{what}: uvw {:?}", h.uvw);
        }
    }
    assert_eq!(segs.len(), 1, "{what}");
    assert!((segs[0].lambda_in - want[0].0).abs() <= 1e-12);
    assert!((segs[0].lambda_out - want[1].0).abs() <= 1e-12);
}

#[test]
fn unit_cube_axis_rays_edges_and_corners_give_exactly_two_hits() {
    let s = setup_model(cube_model());
    assert_eq!(
        s.set.patches.len(),
        6 * 4,
        "one element per face, 2 x 2 sub-patches"
    );
    let mut rng = Rng(5);
    // Axis-aligned rays at random points and at sub-patch borders and corners (0.5 is a border).
    let mut offsets = vec![[0.5, 0.5], [0.5, 0.3], [0.25, 0.5], [1e-9, 0.5]];
    for _ in 0..20 {
        offsets.push([rng.range(0.0, 1.0), rng.range(0.0, 1.0)]);
    }
    for [a, b] in offsets {
        for axis in 0..3 {
            let [fa, fb] = Face::ALL[2 * axis].free_axes();
            let mut o = DVec3::ZERO;
            o[fa] = a;
            o[fb] = b;
            for sign in [1.0, -1.0] {
                let mut origin = o;
                origin[axis] = if sign > 0.0 { -1.0 } else { 2.0 };
                let mut dir = DVec3::ZERO;
                dir[axis] = sign * 0.5; // non-unit direction: lambdas are 2 and 4
                let (first, second) = (Face::ALL[2 * axis], Face::ALL[2 * axis + 1]);
                let want = if sign > 0.0 {
                    [(2.0, first), (4.0, second)]
                } else {
                    [(2.0, second), (4.0, first)]
                };
                expect_two(&s, origin, dir, want, &format!("axis {axis} at {a},{b}"));
            }
        }
    }
    // Through an edge (x = y = 0) and out through the opposite edge, and out through a face.
    let o = DVec3::new(-1.0, -1.0, 0.3);
    expect_two(
        &s,
        o,
        DVec3::new(1.0, 1.0, 0.0),
        [(1.0, Face::UMin), (2.0, Face::UMax)],
        "edge",
    );
    let o = DVec3::new(-1.0, -0.5, 0.5);
    let d = DVec3::new(1.0, 0.5, 0.0);
    expect_two(
        &s,
        o,
        d,
        [(1.0, Face::UMin), (2.0, Face::UMax)],
        "edge to face",
    );
    // Through a corner (0, 0, 0) and out through the opposite corner.
    let o = DVec3::splat(-1.0);
    expect_two(
        &s,
        o,
        DVec3::ONE,
        [(1.0, Face::UMin), (2.0, Face::UMax)],
        "corner",
    );
    // Through a corner and out through an edge midpoint... of the top face (x = 1, z = 1).
    let o = DVec3::new(-1.0, -0.5, -1.0);
    expect_two(
        &s,
        o,
        DVec3::new(1.0, 0.5, 1.0),
        [(1.0, Face::UMin), (2.0, Face::UMax)],
        "corner to edge",
    );
}

#[test]
fn near_plane_and_degenerate_rays() {
    let s = setup_model(cube_model());
    let origin = DVec3::new(-1.0, 0.4, 0.6);
    let dir = DVec3::X;
    // near between entry and exit: only the exit remains (an unpaired hit).
    let mut opts = s.opts;
    opts.near = 1.5;
    let mut hits = Vec::new();
    intersect_ray(&s.set, origin, dir, &opts, &[], &mut hits);
    assert_eq!(hits.len(), 1);
    assert!((hits[0].lambda - 2.0).abs() < 1e-12);
    let mut segs = Vec::new();
    assert_eq!(pair_segments(&hits, &mut segs).unpaired, 1);
    assert!(segs.is_empty());
    // Rays lying in a face's plane (J singular on that face) and along an edge: finite output.
    for (o, d) in [
        (DVec3::new(-1.0, 0.5, 0.0), DVec3::X),
        (DVec3::new(-1.0, 0.0, 0.0), DVec3::X),
        (DVec3::new(-1.0, 1.0, 1.0), DVec3::new(1.0, 0.0, 1e-12)),
    ] {
        let (hits, segs, _, _) = trace(&s, o, d);
        assert!(
            hits.iter()
                .all(|h| h.lambda.is_finite() && h.point.is_finite())
        );
        assert!(
            segs.iter()
                .all(|g| g.lambda_in.is_finite() && g.lambda_out.is_finite())
        );
    }
}

#[test]
fn two_boxes_sharing_a_face_meet_exactly() {
    let model = Model {
        blocks: vec![
            box_block("a", DVec3::ZERO, DVec3::ONE),
            box_block("b", DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0)),
        ],
        field_name: None,
    };
    let s = setup_model(model);
    let mut rng = Rng(9);
    for _ in 0..50 {
        let p = DVec3::new(1.0, rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let d = DVec3::new(1.0, rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
        let origin = p - 3.0 * d;
        let (hits, segs, unpaired, _) = trace(&s, origin, d);
        assert_eq!(unpaired, 0);
        let shared: Vec<_> = hits
            .iter()
            .filter(|h| (h.lambda - 3.0).abs() < 1e-9)
            .collect();
        assert_eq!(
            shared.len(),
            2,
            "both blocks keep their hit at the shared face: {hits:?}"
        );
        let a = segs.iter().find(|g| g.block == 0).unwrap();
        let b = segs.iter().find(|g| g.block == 1).unwrap();
        assert!((a.lambda_out - b.lambda_in).abs() * d.length() <= s.opts.merge_tol);
        assert!((a.lambda_out - 3.0).abs() < 1e-12);
    }
}

/// With the boundary alone intersected, the two boxes are one solid: no hit at the shared face,
/// one segment entered in box a and left from box b.
#[test]
fn two_boxes_sharing_a_face_are_one_segment_through_the_union() {
    let model = Model {
        blocks: vec![
            box_block("a", DVec3::ZERO, DVec3::ONE),
            box_block("b", DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0)),
        ],
        field_name: None,
    };
    let set = PatchSet::new(&model, &PatchOptions::default());
    assert_eq!(set.topology.interfaces.len(), 1);
    assert_eq!(set.topology.component, vec![0, 0]);
    let s = Setup {
        opts: IntersectOptions::reference(model.size()),
        model,
        set,
    };
    let mut rng = Rng(9);
    for _ in 0..50 {
        let p = DVec3::new(1.0, rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let d = DVec3::new(1.0, rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
        let origin = p - 3.0 * d;
        let (hits, segs, unpaired, _) = trace(&s, origin, d);
        assert_eq!(unpaired, 0);
        assert!(
            hits.iter().all(|h| (h.lambda - 3.0).abs() > 1e-9),
            "a hit on the interface: {hits:?}"
        );
        assert_eq!(segs.len(), 1, "{segs:?}");
        let g = segs[0];
        assert_eq!((g.block, g.block_out), (0, 1), "{g:?}");
        assert!(g.lambda_in < 3.0 && g.lambda_out > 3.0);
    }
}

/// Rays through points of the multi-block part's 34 interfaces: with the boundary alone
/// intersected, the point lies inside a segment, never at its end.
#[test]
fn multi_block_interfaces_lie_inside_segments_of_the_union() {
    let s = setup_union("multi_block_part");
    let topo = &s.set.topology;
    assert_eq!(
        topo.interfaces.len(),
        builtin::MULTI_BLOCK_PART_SHARED_FACES
    );
    let mut rng = Rng(12);
    for f in &topo.interfaces {
        let surf = s.model.blocks[f.a.block as usize].geometry.face(f.a.face);
        let d = surf.domain();
        for _ in 0..6 {
            let st = [0, 1].map(|k| d[k].0 + (d[k].1 - d[k].0) * rng.range(0.02, 0.98));
            let p = surf.eval(st).point;
            let dir = rng.unit();
            let (hits, segs, unpaired, _) = trace(&s, p - 3.0 * dir, dir);
            assert_eq!(unpaired, 0, "{hits:?}");
            let tol = 1e-6;
            assert!(
                segs.iter()
                    .any(|g| g.lambda_in < 3.0 - tol && g.lambda_out > 3.0 + tol),
                "interface point at lambda 3 in no segment's inside: {segs:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Built-in models: shared faces, left-handed blocks, the collapsed cylinder.
// ---------------------------------------------------------------------------------------------

#[test]
fn multi_block_shared_faces_out_of_one_is_in_of_the_other() {
    let s = setup("multi_block_part");
    let blocks = &s.model.blocks;
    // Shared faces: face centres that coincide.
    let centre = |b: usize, f: Face| {
        let surf = blocks[b].geometry.face(f);
        let d = surf.domain();
        surf.eval([0.5 * (d[0].0 + d[0].1), 0.5 * (d[1].0 + d[1].1)])
            .point
    };
    let mut pairs = Vec::new();
    for a in 0..blocks.len() {
        for b in a + 1..blocks.len() {
            for fa in Face::ALL {
                for fb in Face::ALL {
                    if centre(a, fa).distance(centre(b, fb)) < 1e-9 {
                        pairs.push((a, fa, b, fb));
                    }
                }
            }
        }
    }
    assert_eq!(pairs.len(), builtin::MULTI_BLOCK_PART_SHARED_FACES);
    let mut rng = Rng(11);
    let mut checked = 0;
    for &(a, fa, b, _) in &pairs {
        let surf = blocks[a].geometry.face(fa);
        let d = surf.domain();
        for _ in 0..6 {
            let st = [
                rng.range(d[0].0, d[0].1) * 0.98 + 0.01 * (d[0].0 + d[0].1),
                rng.range(d[1].0, d[1].1) * 0.98 + 0.01 * (d[1].0 + d[1].1),
            ];
            let p = surf.eval(st).point;
            let dir = rng.unit();
            let origin = p - 3.0 * dir;
            let (hits, segs, unpaired, _) = trace(&s, origin, dir);
            assert_eq!(unpaired, 0);
            let end_at = |blk: usize| {
                segs.iter()
                    .filter(|g| g.block == blk as u32)
                    .flat_map(|g| [g.lambda_in, g.lambda_out])
                    .find(|l| (l - 3.0).abs() <= s.opts.merge_tol)
            };
            let (la, lb) = (end_at(a), end_at(b));
            assert!(
                la.is_some() && lb.is_some(),
                "blocks {a}/{b}: no segment end at the shared point: {segs:?} {hits:?}"
            );
            assert!((la.unwrap() - lb.unwrap()).abs() <= s.opts.merge_tol);
            checked += 1;
        }
    }
    eprintln!("{} shared faces, {checked} rays through them", pairs.len());
}

/// The volume with u reversed: the same geometry, the opposite handedness.
fn mirror_u(v: &SplineVolume) -> SplineVolume {
    let [ku, kv, kw] = v.knots().clone();
    let (lo, hi) = ku.domain();
    let knots: Vec<f64> = ku.knots().iter().rev().map(|k| lo + hi - k).collect();
    let ku = KnotVector::new(knots, ku.order()).unwrap();
    let n = v.n_ctrl();
    let mut coefs = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in (0..n[0]).rev() {
                coefs.extend_from_slice(v.control_value(v.index(i, j, k)));
            }
        }
    }
    SplineVolume::new([ku, kv, kw], 3, coefs, None).unwrap()
}

#[test]
fn left_handed_block_matches_its_mirror() {
    let lh = setup("left_handed_block");
    let g = &lh.model.blocks[0].geometry;
    let m = mirror_u(g);
    assert!(g.point_jacobian([0.5; 3]).1.determinant() < 0.0);
    assert!(m.point_jacobian([0.5; 3]).1.determinant() > 0.0);
    let rh = setup_model(Model {
        blocks: vec![Block::new("mirror", m, None).unwrap()],
        field_name: None,
    });
    let mut rng = Rng(13);
    for _ in 0..300 {
        let x = g.point(interior(&mut rng, g));
        let origin = outside(&mut rng, &lh.model);
        let dir = x - origin;
        let (_, s1, u1, _) = trace(&lh, origin, dir);
        let (_, s2, u2, _) = trace(&rh, origin, dir);
        assert_eq!((u1, u2), (0, 0));
        assert_eq!(s1.len(), s2.len());
        for (a, b) in s1.iter().zip(&s2) {
            assert!((a.lambda_in - b.lambda_in).abs() < 1e-9);
            assert!((a.lambda_out - b.lambda_out).abs() < 1e-9);
            for (p, q) in [(a.uvw_in, b.uvw_in), (a.uvw_out, b.uvw_out)] {
                assert!((p[0] - (1.0 - q[0])).abs() < 1e-6, "{p:?} {q:?}");
                assert!((p[1] - q[1]).abs() < 1e-6 && (p[2] - q[2]).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn collapsed_cylinder_axis_rays() {
    let s = setup("collapsed_cylinder");
    // The axis (w = 0) is collapsed, u = 0 and u = 1 are the seam: no patches on them.
    let mut skipped: Vec<_> = s.set.skipped.iter().map(|f| (f.face, f.reason)).collect();
    skipped.sort_by_key(|f| f.0 as usize);
    assert_eq!(
        skipped,
        vec![
            (Face::UMin, SkipReason::Seam),
            (Face::UMax, SkipReason::Seam),
            (Face::WMin, SkipReason::Degenerate),
        ]
    );
    let [r, h] = builtin::COLLAPSED_CYLINDER_SIZE;
    let mut rng = Rng(17);
    let mut rays = 0;
    // Horizontal rays passing at distance `off` from the axis: two mantle hits at the chord.
    for off in [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.05, 0.3] {
        for _ in 0..20 {
            let a = rng.range(0.0, std::f64::consts::TAU);
            let (dir, side) = (
                DVec3::new(a.cos(), a.sin(), 0.0),
                DVec3::new(-a.sin(), a.cos(), 0.0),
            );
            let z = rng.range(0.05, 0.95) * h;
            let origin = side * off + DVec3::new(0.0, 0.0, z) - 2.0 * dir;
            let (hits, segs, unpaired, _) = trace(&s, origin, dir);
            let half = (r * r - off * off).sqrt();
            assert_eq!(hits.len(), 2, "off {off} a {a}: {hits:?}");
            assert_eq!(unpaired, 0);
            assert!(hits.iter().all(|h| h.face == Face::WMax));
            assert!((hits[0].lambda - (2.0 - half)).abs() < 1e-9);
            assert!((hits[1].lambda - (2.0 + half)).abs() < 1e-9);
            assert_eq!(segs.len(), 1);
            rays += 1;
        }
    }
    // Rays along and across the axis through the end disks (centre: a collapsed edge of vmin/vmax).
    for (o, d) in [
        (DVec3::new(0.0, 0.0, -1.0), DVec3::Z),
        (DVec3::new(0.0, 0.0, 2.0), -DVec3::Z),
        (DVec3::new(1e-9, -1e-9, -1.0), DVec3::Z),
        (DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.1, 0.05, 1.0)),
        (DVec3::new(-0.2, 0.1, -1.0), DVec3::new(0.2, -0.1, 1.0)),
    ] {
        let (hits, segs, unpaired, _) = trace(&s, o, d);
        assert_eq!(hits.len(), 2, "{o} {d}: {hits:?}");
        assert_eq!((unpaired, segs.len()), (0, 1));
        for q in [hits[0].point, hits[1].point] {
            let rad = q.x.hypot(q.y);
            let on_disk = (q.z.abs() < 1e-9 || (q.z - h).abs() < 1e-9) && rad <= r + 1e-9;
            assert!(on_disk || (rad - r).abs() < 1e-9, "{o} {d}: {q}");
        }
        assert!(hits.iter().all(|h| h.uvw.iter().all(|x| x.is_finite())));
        rays += 1;
    }
    eprintln!("collapsed cylinder: {rays} axis rays");
}

#[test]
fn rays_that_miss_do_nothing() {
    for name in MODELS {
        let s = setup(name);
        let b = s.model.bbox();
        let mut rng = Rng(19);
        for _ in 0..200 {
            // Away from the box, and parallel to an axis beside the box.
            let origin = outside(&mut rng, &s.model);
            let away = (origin - b.center()).normalize() + 0.3 * rng.unit();
            let (hits, _, _, rs) = trace(&s, origin, away);
            assert!(hits.is_empty() && rs.boxes == 0, "{name}: {hits:?}");
            let axis = rng.index(3);
            let mut o = b.max + DVec3::splat(0.01 * b.diagonal());
            o[axis] = b.min[axis] - 1.0;
            let mut d = DVec3::ZERO;
            d[axis] = 1.0;
            let (hits, segs, unpaired, rs) = trace(&s, o, d);
            assert!(hits.is_empty() && segs.is_empty() && unpaired == 0 && rs.boxes == 0);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Patch set.
// ---------------------------------------------------------------------------------------------

#[test]
fn sub_patch_boxes_contain_the_surface_and_bezier_extraction_is_exact() {
    let mut rng = Rng(23);
    for name in MODELS {
        let s = setup(name);
        let size = s.model.size();
        let mut worst: f64 = 0.0;
        for p in &s.set.patches {
            let surf = s.set.surface(p).unwrap();
            let c = patch_point(p, [0.5, 0.5]);
            let spans = [0, 1].map(|k| surf.knots()[k].find_span(c[k]));
            let bez = sub_patch_bezier(surf, spans, p.st_lo, p.st_hi);
            for i in 0..=5 {
                for j in 0..=5 {
                    let ab = [i as f64 / 5.0, j as f64 / 5.0];
                    let x = surf.eval(patch_point(p, ab)).point;
                    assert!(
                        p.bbox.contains(x),
                        "{name} {:?} {ab:?}: {x} not in box",
                        p.face
                    );
                    assert!(
                        in_oriented_box(&p.obb, x),
                        "{name} {:?} {ab:?}: {x} not in the oriented box",
                        p.face
                    );
                    worst = worst.max(bez.point(ab).distance(x));
                }
            }
            let ab = [rng.f64(), rng.f64()];
            let x = surf.eval(patch_point(p, ab)).point;
            assert!(p.bbox.contains(x) && in_oriented_box(&p.obb, x));
            assert!(p.bbox.min.is_finite() && p.bbox.max.is_finite());
        }
        assert!(
            worst <= 1e-12 * size.max(1.0),
            "{name}: Bezier vs spline {worst}"
        );
        eprintln!(
            "{name}: {} patches, Bezier extraction error {worst:.1e}, skipped {:?}",
            s.set.patches.len(),
            s.set.skipped
        );
    }
}

/// Newton evaluates the Bezier form of each sub-patch's element (`FacePatch::bez`) in the
/// element's coordinates, and the GPU the same patch elevated to one order: both are the face
/// spline there, point and derivatives (d/da = (element_hi - element_lo) d/ds), to rounding.
#[test]
fn sub_patch_bezier_form_and_its_elevation_evaluate_the_face() {
    let mut rng = Rng(29);
    for name in MODELS {
        let s = setup(name);
        let size = s.model.size().max(1.0);
        let order = s
            .set
            .patches
            .iter()
            .flat_map(|p| p.bez.order)
            .max()
            .unwrap_or(2)
            .max(2);
        let (mut worst_point, mut worst_deriv): (f64, f64) = (0.0, 0.0);
        for p in &s.set.patches {
            let surf = s.set.surface(p).unwrap();
            let elevated = p.bez.elevated(order);
            assert_eq!(elevated.order, [order; 2], "{name}");
            let ext = [
                p.element_hi[0] - p.element_lo[0],
                p.element_hi[1] - p.element_lo[1],
            ];
            for k in 0..6 {
                let ab = if k < 4 {
                    [(k % 2) as f64, (k / 2) as f64]
                } else {
                    [rng.f64(), rng.f64()]
                };
                let exact = surf.eval(element_point(p, ab));
                for e in [p.bez.eval(ab), elevated.eval(ab)] {
                    worst_point = worst_point.max(e.point.distance(exact.point));
                    let scale =
                        (exact.ds.length() * ext[0] + exact.dt.length() * ext[1]).max(1e-300);
                    let err =
                        (e.ds - exact.ds * ext[0]).length() + (e.dt - exact.dt * ext[1]).length();
                    worst_deriv = worst_deriv.max(err / scale);
                }
            }
        }
        assert!(
            worst_point <= 1e-12 * size,
            "{name}: point error {worst_point:e}"
        );
        assert!(
            worst_deriv <= 1e-9,
            "{name}: relative derivative error {worst_deriv:e}"
        );
        eprintln!(
            "{name}: order {order}, point error {worst_point:.1e}, derivative {worst_deriv:.1e}"
        );
    }
}

/// The caps of the collapsed cylinder collapse to a point at their centre (`P_a = 0` there, no
/// normal): `hit_normal` takes the sub-patch's normal at its centre, the cap's axis, so that a
/// ray through the centre counts as transversal; and rays along the axis pair into the one
/// segment through the cylinder.
#[test]
fn the_normal_at_a_collapsed_point_of_a_cap_is_the_axis() {
    let s = setup("collapsed_cylinder");
    let mut collapsed = 0;
    for p in &s.set.patches {
        for ab in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]] {
            let e = p.bez.eval(ab);
            if e.point.truncate().length() > 1e-12 {
                continue;
            }
            // A corner of an element on the axis: the cap's centre.
            let raw = e.ds.cross(e.dt);
            let scale = e.ds.length() + e.dt.length();
            assert!(raw.length() <= 1e-6 * scale * scale, "{:?}: {raw}", p.face);
            let n = hit_normal(p, &e);
            assert!(n.normalize().z.abs() > 0.999, "{:?} {ab:?}: {n}", p.face);
            collapsed += 1;
        }
    }
    assert!(collapsed >= 4, "{collapsed} collapsed corners");
    for (x, y) in [(0.0, 0.0), (1e-9, 0.0), (0.0, -1e-12)] {
        let (hits, segs, unpaired, _) =
            trace(&s, DVec3::new(x, y, 3.0), DVec3::new(0.0, 0.0, -1.0));
        assert_eq!(unpaired, 0, "({x}, {y})");
        assert_eq!(segs.len(), 1, "({x}, {y}): {hits:?}");
        assert!(
            (segs[0].lambda_out - segs[0].lambda_in - 1.0).abs() < 1e-9,
            "({x}, {y}): {segs:?}"
        );
        for h in &hits {
            assert!(h.cos_theta.abs() > 0.999, "({x}, {y}): {h:?}");
        }
    }
}

fn in_oriented_box(b: &isovox_core::intersect::OrientedBox, x: DVec3) -> bool {
    (0..3).all(|k| {
        let v = b.axes[k].dot(x - b.centre);
        v >= b.lo[k] && v <= b.hi[k]
    })
}

/// The oriented boxes cull: of random rays through the model's box that cross a sub-patch's
/// axis-aligned box, fewer also cross its oriented box (most where the faces are oblique to the
/// axes), and every sub-patch of these models has a bounded one.
#[test]
fn oriented_boxes_are_bounded_and_cull_rays_the_axis_aligned_boxes_let_through() {
    let mut rng = Rng(5);
    for name in ["twisted_bar", "multi_block_part", "rational_annulus"] {
        let s = setup(name);
        let bb = s.model.bbox();
        let unbounded = s
            .set
            .patches
            .iter()
            .filter(|p| !p.obb.lo[0].is_finite())
            .count();
        assert_eq!(unbounded, 0, "{name}: sub-patches without an oriented box");
        let (mut aabb, mut both) = (0usize, 0usize);
        for _ in 0..2000 {
            let mut pick =
                || DVec3::new(rng.f64(), rng.f64(), rng.f64()) * (bb.max - bb.min) + bb.min;
            let (a, b) = (pick(), pick());
            let (o, d) = (a - 2.0 * (b - a), b - a);
            for p in &s.set.patches {
                if ray_box(&p.bbox, o, d).is_some() {
                    aabb += 1;
                    both += p.obb.ray_interval(o, d).is_some() as usize;
                }
            }
        }
        eprintln!("{name}: {aabb} ray/box crossings, {both} also through the oriented box");
        // The bar's faces are twisted against the axes (measured: 52%); the part's blocks are
        // nearly axis-aligned, where the boxes were tight already (71%).
        let most = if name == "twisted_bar" { 0.6 } else { 0.8 };
        assert!(
            (both as f64) < most * aabb as f64,
            "{name}: {both} of {aabb}"
        );
    }
}

#[test]
fn patch_set_structure() {
    // Ordinary blocks skip nothing; every face is covered by its patches' rectangles.
    for name in [
        "twisted_bar",
        "thin_shell",
        "left_handed_block",
        "rational_annulus",
    ] {
        let s = setup(name);
        assert!(s.set.skipped.is_empty(), "{name}: {:?}", s.set.skipped);
        for f in Face::ALL {
            let surf = s.set.faces[0][f as usize].as_ref().unwrap();
            let d = surf.domain();
            let area: f64 = s
                .set
                .patches
                .iter()
                .filter(|p| p.face == f)
                .map(|p| (p.st_hi[0] - p.st_lo[0]) * (p.st_hi[1] - p.st_lo[1]))
                .sum();
            let full = (d[0].1 - d[0].0) * (d[1].1 - d[1].0);
            assert!((area - full).abs() <= 1e-12 * full, "{name} {f:?}");
        }
    }
    // Adaptive subdivision: the cylinder's quarter arcs turn by 90 degrees per element.
    let m = builtin::by_name("collapsed_cylinder").unwrap();
    let fixed = PatchSet::new(
        &m,
        &PatchOptions {
            max_turn_deg: 1e9,
            ..PatchOptions::default()
        },
    );
    let adaptive = PatchSet::new(&m, &PatchOptions::default());
    assert!(adaptive.patches.len() > fixed.patches.len());
    assert!(fixed.patches.iter().all(|p| p.cone.is_finite()));
}

#[test]
fn pairing_is_per_block_in_depth_order_and_drops_the_most_grazing_odd_hit() {
    let hit = |lambda: f64, block: u32, cos_theta: f64| Hit {
        lambda,
        block,
        key: block,
        face: Face::UMin,
        st: [0.0; 2],
        uvw: [lambda, 0.0, 0.0],
        point: DVec3::new(lambda, 0.0, 0.0),
        cos_theta,
    };
    // Block 0: 1, 2, 5, 6 (two segments); block 1: 1.5, 3, 4 with a grazing hit at 3: above
    // TANGENT_COS it is a crossing whose partner was missed (dropped and counted), at or below
    // it a touch (dropped, not counted, since the transversal hits pair up by themselves).
    for (grazing, unpaired) in [(1e-3, 1), (TANGENT_COS, 0), (0.0, 0)] {
        let hits = [
            hit(1.0, 0, 0.9),
            hit(1.5, 1, -0.8),
            hit(2.0, 0, -0.9),
            hit(3.0, 1, grazing),
            hit(4.0, 1, 0.7),
            hit(5.0, 0, 0.5),
            hit(6.0, 0, -0.5),
        ];
        let mut segs = Vec::new();
        let stats = pair_segments(&hits, &mut segs);
        assert_eq!(stats.unpaired, unpaired, "grazing {grazing}");
        let got: Vec<_> = segs
            .iter()
            .map(|g| (g.block, g.lambda_in, g.lambda_out))
            .collect();
        assert_eq!(got, vec![(0, 1.0, 2.0), (1, 1.5, 4.0), (0, 5.0, 6.0)]);
        assert_eq!(segs[1].uvw_out, [4.0, 0.0, 0.0]);
    }
    // A ray along a face: tangent roots between two transversal edge hits are all dropped.
    let along = [
        hit(1.0, 0, 0.9),
        hit(1.2, 0, 0.0),
        hit(1.4, 0, 1e-7),
        hit(1.6, 0, -1e-6),
        hit(2.0, 0, -0.9),
    ];
    let mut segs = Vec::new();
    assert_eq!(pair_segments(&along, &mut segs).unpaired, 0);
    assert_eq!(segs.len(), 1);
    assert_eq!((segs[0].lambda_in, segs[0].lambda_out), (1.0, 2.0));
    let hits = [hit(1.0, 0, 0.9)];
    // Empty and single-hit lists.
    assert_eq!(pair_segments(&[], &mut segs).unpaired, 0);
    assert!(segs.is_empty());
    assert_eq!(pair_segments(&hits, &mut segs).unpaired, 1);
    assert!(segs.is_empty());
}

/// `PackedFaces::texels`, what `shaders/faces.wgsl` reads (`patch_at`, `patch_coef`): every
/// patch's 9 texels hold its fields' bits in order, the control points start at `coefs_at` with
/// their f32 bits, and the rows are whole (padded with zeros).
#[test]
fn the_face_texels_hold_every_patch_and_control_point_bit_for_bit() {
    use isovox_core::gpu_types::{FACE_TEXELS_WIDTH, PATCH_TEXELS, PackedFaces};
    for name in ["twisted_bar", "multi_block_part"] {
        let model = builtin::by_name(name).unwrap();
        let set = PatchSet::new(&model, &Default::default());
        let packed = PackedFaces::new(&set, DVec3::ZERO);
        let texels = packed.texels();
        assert_eq!(texels.len() % FACE_TEXELS_WIDTH, 0, "{name}: whole rows");
        assert_eq!(PATCH_TEXELS, 9);
        for (k, p) in packed.patches.iter().enumerate() {
            let t = &texels[PATCH_TEXELS * k..PATCH_TEXELS * (k + 1)];
            let f = |i: usize| t[i].map(f32::from_bits);
            assert_eq!(f(0), p.bbox_min, "{name}: patch {k}");
            assert_eq!(f(1), p.bbox_max, "{name}: patch {k}");
            assert_eq!(f(2), p.st, "{name}: patch {k}");
            assert_eq!(t[3], p.info, "{name}: patch {k}");
            assert_eq!(f(4), p.normal, "{name}: patch {k}");
            assert_eq!(f(5), p.obb_centre, "{name}: patch {k}");
            assert_eq!(f(6), p.obb_axis, "{name}: patch {k}");
            assert_eq!(f(7), p.obb_extent, "{name}: patch {k}");
            assert_eq!(f(8), p.element, "{name}: patch {k}");
        }
        let at = packed.coefs_at() as usize;
        assert_eq!(at, PATCH_TEXELS * packed.patches.len());
        for (q, c) in packed.coefs.iter().enumerate() {
            assert_eq!(
                texels[at + q].map(f32::from_bits),
                *c,
                "{name}: control point {q}"
            );
        }
        assert!(
            texels[at + packed.coefs.len()..]
                .iter()
                .all(|t| *t == [0; 4])
        );
    }
}
