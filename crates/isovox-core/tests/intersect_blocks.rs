//! Intersections on small exact models: a unit cube's axis rays, edges and corners, the near
//! plane and degenerate rays, two boxes and the multi-block part sharing faces (per block and as
//! one union), a left-handed block against its mirror, a collapsed cylinder's axis, misses.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::intersect::{
    IntersectOptions, PatchOptions, PatchSet, SkipReason, intersect_ray, pair_segments,
};
use isovox_core::knots::KnotVector;
use isovox_core::model::{Block, Model};
use isovox_core::{Face, SplineVolume, builtin};
mod intersect_common;

use intersect_common::*;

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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
