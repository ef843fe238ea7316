//! The sub-patches pass 1 intersects: their boxes contain the surface, their Bezier form and its
//! elevation evaluate the face, a cap's collapsed point has the axis as its normal, oriented
//! boxes bound and cull, the patch set's structure, pairing by depth, and the face texels.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::intersect::{
    Hit, PatchOptions, PatchSet, TANGENT_COS, element_point, hit_normal, pair_segments,
    patch_point, ray_box, sub_patch_bezier,
};
use isovox_core::{Face, builtin};

mod intersect_common;

use intersect_common::*;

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
