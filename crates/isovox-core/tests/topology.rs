//! Multi-block topology found from the geometry ([`Topology::find`]): the exact [`FaceMap`] of
//! every face pair and orientation, [`Topology::across`] landing on the same world point, exact
//! counts on the built-ins and the real files in `../shared/data`, faces that touch without a
//! conforming map (kept as boundary faces, reported as contacts), and a 10,000-block grid.
#![allow(clippy::unwrap_used)]

mod common;

use glam::DVec3;
use isovox_core::topology::{Contact, FaceKind, FaceMap, FaceRef, Topology};
use isovox_core::{Block, Face, KnotVector, Model, SplineVolume};

/// A trilinear block with the 8 corners `corner(i, j, k)` (`i, j, k` in {0, 1}) on the
/// parameter box `dom`.
fn trilinear(dom: [(f64, f64); 3], corner: impl Fn(usize, usize, usize) -> DVec3) -> SplineVolume {
    let knots = dom.map(|(a, b)| KnotVector::new(vec![a, a, b, b], 2).unwrap());
    let mut coefs = Vec::with_capacity(24);
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                let p = corner(i, j, k);
                coefs.extend([p.x, p.y, p.z]);
            }
        }
    }
    SplineVolume::new(knots, 3, coefs, None).unwrap()
}

/// The blocks `volumes`, each with the field `x` (the geometry's first coordinate, on its own
/// basis): continuous wherever two faces conform, so every interface is one the segments run on
/// across ([`isovox_core::topology::Interface::field_continuous`]).
fn model(volumes: Vec<SplineVolume>) -> Model {
    let blocks = volumes
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            let x: Vec<f64> = v.coefs().iter().step_by(3).copied().collect();
            let field =
                SplineVolume::new(v.knots().clone(), 1, x, v.weights().map(<[f64]>::to_vec));
            Block::new(format!("block {i}"), v, Some(field.unwrap())).unwrap()
        })
        .collect();
    Model {
        blocks,
        field_name: Some("x".into()),
        vector_name: None,
        derived: None,
    }
}

/// A trilinear map of `[0, 2] x [0, 1] x [0, 1]` with perturbed corners: no symmetry, so
/// exactly one map between two of its faces makes them coincide pointwise.
fn warp(x: DVec3) -> DVec3 {
    let corner = |i: usize, j: usize, k: usize| {
        let c = DVec3::new(2.0 * i as f64, j as f64, k as f64);
        let h = (i * 4 + j * 2 + k) as f64;
        c + 0.1 * DVec3::new((h * 1.3).sin(), (h * 2.1).cos(), (h * 0.7).sin())
    };
    let t = DVec3::new(x.x / 2.0, x.y, x.z);
    let mut p = DVec3::ZERO;
    for (i, wi) in [(0, 1.0 - t.x), (1, t.x)] {
        for (j, wj) in [(0, 1.0 - t.y), (1, t.y)] {
            for (k, wk) in [(0, 1.0 - t.z), (1, t.z)] {
                p += wi * wj * wk * corner(i, j, k);
            }
        }
    }
    p
}

/// Block 0 is the warp of `[0, 1]^3` (its umax face at x = 1); block 1, on the parameter box
/// `[2, 5] x [-1, 0] x [0, 0.5]`, is the warp of `[1, 2] x [0, 1]^2` parametrised so that its
/// `face` is the shared face and block 0's umax unit parameter `(v, w)` is its `map.apply`.
fn pair(face: Face, map: FaceMap) -> Model {
    let a = trilinear([(0.0, 1.0); 3], |i, j, k| {
        warp(DVec3::new(i as f64, j as f64, k as f64))
    });
    let dom = [(2.0, 5.0), (-1.0, 0.0), (0.0, 0.5)];
    let b = trilinear(dom, |i, j, k| {
        let unit = [i as f64, j as f64, k as f64];
        let along = if face.is_max() {
            1.0 - unit[face.axis()]
        } else {
            unit[face.axis()]
        };
        let [f0, f1] = face.free_axes();
        let st = map.inverse().apply([unit[f0], unit[f1]]);
        warp(DVec3::new(1.0 + along, st[0], st[1]))
    });
    model(vec![a, b])
}

#[test]
fn every_face_pair_and_orientation_is_found_with_its_map() {
    for face in Face::ALL {
        for map in FaceMap::ALL {
            let m = pair(face, map);
            let topo = Topology::find(&m);
            let a = FaceRef {
                block: 0,
                face: Face::UMax,
            };
            let b = FaceRef { block: 1, face };
            assert_eq!(
                topo.interfaces
                    .iter()
                    .map(|f| (f.a, f.b, f.map))
                    .collect::<Vec<_>>(),
                vec![(a, b, map)],
                "block 1's {} under map {}",
                face.name(),
                map.code()
            );
            assert_eq!(topo.kind(0, Face::UMax), FaceKind::Interface(0));
            assert_eq!(topo.kind(1, face), FaceKind::Interface(0));
            assert_eq!(topo.boundary_faces(), 10);
            assert_eq!(topo.component, vec![0, 0]);
            assert!(topo.contacts.is_empty(), "{:?}", topo.contacts);
            assert_across_lands_on_the_same_point(&m, &topo, a);
            assert_across_lands_on_the_same_point(&m, &topo, b);
        }
    }
}

/// `across` from `from` maps a 7x7 grid of face points (corners included) to the neighbour's
/// parameter of the same world point, within `1e-12` of the model's size (both sides are exact
/// trilinear maps of the same points: only rounding separates them).
fn assert_across_lands_on_the_same_point(m: &Model, topo: &Topology, from: FaceRef) {
    let size = m.size();
    let g = &m.blocks[from.block as usize].geometry;
    let dom = g.domain();
    let [f0, f1] = from.face.free_axes();
    for j in 0..7 {
        for i in 0..7 {
            let mut uvw = [0.0; 3];
            let ax = from.face.axis();
            uvw[ax] = if from.face.is_max() {
                dom[ax].1
            } else {
                dom[ax].0
            };
            uvw[f0] = dom[f0].0 + (dom[f0].1 - dom[f0].0) * i as f64 / 6.0;
            uvw[f1] = dom[f1].0 + (dom[f1].1 - dom[f1].0) * j as f64 / 6.0;
            let (other, there) = topo.across(m, from.block, from.face, uvw).unwrap();
            let d = g
                .point(uvw)
                .distance(m.blocks[other as usize].geometry.point(there));
            assert!(
                d < 1e-12 * size,
                "{from:?} at {uvw:?} -> block {other} {there:?}: {d}"
            );
        }
    }
}

/// The unit cube translated by `offset`.
fn cube(offset: DVec3) -> SplineVolume {
    trilinear([(0.0, 1.0); 3], |i, j, k| {
        offset + DVec3::new(i as f64, j as f64, k as f64)
    })
}

fn face_ref(block: u32, face: Face) -> FaceRef {
    FaceRef { block, face }
}

#[test]
fn a_half_shifted_neighbour_is_a_contact_not_an_interface() {
    let m = model(vec![cube(DVec3::ZERO), cube(DVec3::new(1.0, 0.5, 0.0))]);
    let topo = Topology::find(&m);
    assert!(topo.interfaces.is_empty(), "{:?}", topo.interfaces);
    assert_eq!(topo.boundary_faces(), 12);
    assert_eq!(topo.component, vec![0, 1]);
    assert_eq!(
        topo.contacts,
        vec![Contact {
            a: face_ref(0, Face::UMax),
            b: face_ref(1, Face::UMin)
        }]
    );
}

#[test]
fn a_neighbour_parametrised_differently_is_a_contact_not_an_interface() {
    // The same unit cube at x in [1, 2], but v runs through an interior knot at 0.3 with the
    // control points evenly spaced: the face is the same square, its points at a given
    // parameter are not.
    let knots = [
        KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap(),
        KnotVector::new(vec![0.0, 0.0, 0.3, 1.0, 1.0], 2).unwrap(),
        KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap(),
    ];
    let mut coefs = Vec::new();
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..2 {
                coefs.extend([1.0 + i as f64, j as f64 / 2.0, k as f64]);
            }
        }
    }
    let b = SplineVolume::new(knots, 3, coefs, None).unwrap();
    let m = model(vec![cube(DVec3::ZERO), b]);
    let topo = Topology::find(&m);
    assert!(topo.interfaces.is_empty(), "{:?}", topo.interfaces);
    assert!(topo.is_boundary(0, Face::UMax) && topo.is_boundary(1, Face::UMin));
    assert_eq!(
        topo.contacts,
        vec![Contact {
            a: face_ref(0, Face::UMax),
            b: face_ref(1, Face::UMin)
        }]
    );
}

#[test]
fn a_refined_neighbour_is_two_contacts_and_its_halves_conform() {
    // A T-junction: block 0's umax face is covered by the umin faces of blocks 1 and 2 (each
    // half of it), and blocks 1 and 2 share a conforming face.
    let half = |y0: f64| {
        trilinear([(0.0, 1.0); 3], move |i, j, k| {
            DVec3::new(1.0 + i as f64, y0 + 0.5 * j as f64, k as f64)
        })
    };
    let m = model(vec![cube(DVec3::ZERO), half(0.0), half(0.5)]);
    let topo = Topology::find(&m);
    assert_eq!(
        topo.interfaces
            .iter()
            .map(|f| (f.a, f.b, f.map))
            .collect::<Vec<_>>(),
        vec![(
            face_ref(1, Face::VMax),
            face_ref(2, Face::VMin),
            FaceMap::IDENTITY
        )]
    );
    assert!(topo.is_boundary(0, Face::UMax));
    assert_eq!(topo.component, vec![0, 1, 1]);
    assert_eq!(
        topo.contacts,
        vec![
            Contact {
                a: face_ref(0, Face::UMax),
                b: face_ref(1, Face::UMin)
            },
            Contact {
                a: face_ref(0, Face::UMax),
                b: face_ref(2, Face::UMin)
            },
        ]
    );
}

#[test]
fn a_neighbour_with_an_inserted_knot_conforms() {
    // Knot insertion keeps the geometry pointwise, so the face correspondence (all `across`
    // needs) is the same as without it.
    let b = cube(DVec3::X).with_knot(1, 0.3).unwrap();
    assert_eq!(b.n_ctrl(), [2, 3, 2]);
    let m = model(vec![cube(DVec3::ZERO), b]);
    let topo = Topology::find(&m);
    assert_eq!(
        topo.interfaces
            .iter()
            .map(|f| (f.a, f.b, f.map))
            .collect::<Vec<_>>(),
        vec![(
            face_ref(0, Face::UMax),
            face_ref(1, Face::UMin),
            FaceMap::IDENTITY
        )]
    );
    assert!(topo.contacts.is_empty());
}

/// (blocks, interfaces, boundary faces, degenerate faces, components)
type Counts = (usize, usize, usize, usize, usize);

fn counts(m: &Model) -> (Counts, Topology) {
    let t = Topology::find(m);
    let c = (
        m.blocks.len(),
        t.interfaces.len(),
        t.boundary_faces(),
        t.degenerate_faces(),
        t.components(),
    );
    (c, t)
}

#[test]
fn built_in_models_have_their_interfaces() {
    let part = isovox_core::builtin::by_name("multi_block_part").unwrap();
    let (c, t) = counts(&part);
    assert_eq!(c, (22, 34, 64, 0, 1));
    assert!(t.contacts.is_empty(), "{:?}", t.contacts);
    // The solid cylinder: its periodic seam is an interface of block 0 with itself, its axis
    // face is collapsed.
    let cyl = isovox_core::builtin::by_name("collapsed_cylinder").unwrap();
    let (c, t) = counts(&cyl);
    assert_eq!(c, (1, 1, 3, 1, 1));
    let seam = t.interfaces[0];
    assert_eq!((seam.a.block, seam.b.block), (0, 0));
    assert_ne!(seam.a.face, seam.b.face);
    assert!(t.contacts.is_empty(), "{:?}", t.contacts);
    for name in isovox_core::builtin::names() {
        if !["multi_block_part", "collapsed_cylinder"].contains(name) {
            let m = isovox_core::builtin::by_name(name).unwrap();
            let (c, t) = counts(&m);
            assert_eq!(c, (1, 0, 6, 0, 1), "{name}");
            assert!(t.contacts.is_empty(), "{name}: {:?}", t.contacts);
        }
    }
}

#[test]
fn real_files_have_their_interfaces() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    // No file has a field, so each block shows its parameter w: it jumps (0 to 1) across an
    // interface between a w = min and a w = max face, which then splits the components.
    let expected: [(&str, Counts, usize); 6] = [
        ("gotools-data__two_vols.g2", (2, 1, 10, 0, 1), 0),
        ("gotools-data__vols.g2", (6, 5, 26, 0, 2), 1),
        ("ifem__backstep-4.g2", (4, 3, 18, 0, 2), 1),
        ("ifem__3d_uneven.g2", (2, 1, 10, 0, 2), 1),
        ("ifem-elasticity__cylinder.g2", (1, 1, 4, 0, 1), 0),
        ("ifem-elasticity__annulus3D.g2", (1, 0, 6, 0, 1), 0),
    ];
    for (file, want, jumps) in expected {
        let loaded = isovox_core::load_model(&dir.join(file), &Default::default()).unwrap();
        let (c, t) = counts(&loaded.model);
        assert_eq!(c, want, "{file}");
        let found = t.interfaces.iter().filter(|f| !f.field_continuous).count();
        assert_eq!(
            found, jumps,
            "{file}: interfaces the shown field jumps across"
        );
        for f in t.interfaces.iter().filter(|f| !f.field_continuous) {
            assert_eq!(
                t.neighbour(f.a.block, f.a.face),
                None,
                "{file}: crossed a jump"
            );
            assert!(!t.is_boundary(f.a.block, f.a.face));
        }
        assert!(t.contacts.is_empty(), "{file}: {:?}", t.contacts);
        if file.contains("cylinder") {
            let seam = t.interfaces[0];
            assert_eq!((seam.a.block, seam.b.block), (0, 0), "{file}");
        }
    }
}

/// `nx x ny x nz` trilinear unit cubes, one block each.
fn grid(nx: usize, ny: usize, nz: usize) -> Model {
    let mut v = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                v.push(cube(DVec3::new(i as f64, j as f64, k as f64)));
            }
        }
    }
    model(v)
}

#[test]
fn a_grid_of_ten_thousand_blocks() {
    let m = grid(10, 10, 100);
    let start = std::time::Instant::now();
    let t = Topology::find(&m);
    let took = start.elapsed();
    println!("Topology::find on 10x10x100 blocks: {took:?}");
    let c = (
        m.blocks.len(),
        t.interfaces.len(),
        t.boundary_faces(),
        t.degenerate_faces(),
        t.components(),
    );
    // Internal faces: 9*10*100 + 10*9*100 + 10*10*99; boundary 2*(10*10 + 2*10*100).
    assert_eq!(c, (10_000, 27_900, 4_200, 0, 1));
    assert!(
        t.contacts.is_empty(),
        "{:?}",
        &t.contacts[..t.contacts.len().min(4)]
    );
    assert!(t.interfaces.iter().all(|f| f.map == FaceMap::IDENTITY));
}

// ---- G+Smo: stated topology, checked against the geometry ----

use isovox_core::formats::gismo::{read_gismo_full, write_gismo};
use isovox_core::topology::{Mismatch, StatedTopology};
use std::path::Path;

/// The volumes of `m` as G+Smo XML (ids 0, 1, ...) with `multipatch` before the end.
fn gismo_text(m: &Model, multipatch: &str) -> String {
    let xml = write_gismo(m.blocks.iter().map(|b| &b.geometry));
    xml.replace("</xml>\n", &format!("{multipatch}</xml>\n"))
}

fn stated(m: &Model, multipatch: &str) -> StatedTopology {
    let text = gismo_text(m, multipatch);
    read_gismo_full(&text, Path::new("inline.xml"))
        .unwrap()
        .stated_topology
        .unwrap()
}

/// G+Smo's own reading of an interface (`dirMap`, `dirOrientation`), applied to parameters:
/// whether it sends 7x7 points of `a`'s face to the same world points of `b`'s.
fn gismo_map_matches(
    m: &Model,
    a: FaceRef,
    b: FaceRef,
    dir_map: [usize; 3],
    same: [bool; 3],
) -> bool {
    let (ga, gb) = (
        &m.blocks[a.block as usize].geometry,
        &m.blocks[b.block as usize].geometry,
    );
    let (da, db) = (ga.domain(), gb.domain());
    let at = |d: (f64, f64), x: f64| d.0 + x * (d.1 - d.0);
    (0..49).all(|k| {
        let mut x = [0.0; 3];
        let [f0, f1] = a.face.free_axes();
        x[f0] = (k % 7) as f64 / 6.0;
        x[f1] = (k / 7) as f64 / 6.0;
        x[a.face.axis()] = if a.face.is_max() { 1.0 } else { 0.0 };
        let mut y = [0.0; 3];
        for i in [f0, f1] {
            y[dir_map[i]] = if same[i] { x[i] } else { 1.0 - x[i] };
        }
        y[b.face.axis()] = if b.face.is_max() { 1.0 } else { 0.0 };
        let pa = ga.point([0, 1, 2].map(|i| at(da[i], x[i])));
        let pb = gb.point([0, 1, 2].map(|i| at(db[i], y[i])));
        pa.distance(pb) < 1e-9
    })
}

#[test]
fn stated_interfaces_are_confirmed_exactly_where_gismo_would_glue_the_faces() {
    for face in Face::ALL {
        for map in FaceMap::ALL {
            let m = pair(face, map);
            let topo = Topology::find(&m);
            let a = face_ref(0, Face::UMax);
            let b = face_ref(1, face);
            // The two ways to map a's free directions (v, w) onto b's, each way round.
            let [b0, b1] = face.free_axes();
            let mut confirmed = 0;
            for (mv, mw) in [(b0, b1), (b1, b0)] {
                for same in [
                    [true, true, true],
                    [true, false, true],
                    [true, true, false],
                    [true, false, false],
                ] {
                    let dir_map = [face.axis(), mv, mw];
                    let o = same.map(|s| s as u8);
                    let mp = format!(
                        "<MultiPatch parDim=\"3\">\n<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 {}\n{} {} {} {} {} {}</interfaces>\n</MultiPatch>\n",
                        face as usize + 1,
                        dir_map[0],
                        dir_map[1],
                        dir_map[2],
                        o[0],
                        o[1],
                        o[2]
                    );
                    let s = stated(&m, &mp);
                    assert_eq!((s.interfaces[0].a, s.interfaces[0].b), (a, b));
                    let mismatches = topo.check_stated(&m, &s);
                    if gismo_map_matches(&m, a, b, dir_map, same) {
                        confirmed += 1;
                        assert_eq!(s.interfaces[0].map, map);
                        assert!(mismatches.is_empty(), "{face:?} {map:?}: {mismatches:?}");
                    } else {
                        assert_eq!(
                            mismatches,
                            vec![
                                // The faces are stated, so the geometric interface is not
                                // reported again as unstated.
                                Mismatch::NotConfirmed {
                                    stated: s.interfaces[0],
                                    coincide_under: Some(map)
                                },
                            ],
                            "{face:?} {map:?} dirMap {dir_map:?} {same:?}"
                        );
                    }
                }
            }
            assert_eq!(confirmed, 1, "{face:?} {map:?}");
        }
    }
}

#[test]
fn stated_boundary_and_missing_or_false_interfaces_are_mismatches() {
    let m = model(vec![
        cube(DVec3::ZERO),
        cube(DVec3::X),
        cube(DVec3::new(5.0, 0.0, 0.0)),
    ]);
    let topo = Topology::find(&m);
    let mp = "<MultiPatch parDim=\"3\">
<patches type=\"id_index\">0 1 2</patches>
<interfaces>1 2 2 1 0 1 2 1 1 1</interfaces>
<boundary>0 2
0 1</boundary>
</MultiPatch>
";
    let s = stated(&m, mp);
    let lines: Vec<usize> = s.boundary.iter().map(|b| b.line).collect();
    let found = topo.interfaces[0];
    assert_eq!(
        topo.check_stated(&m, &s),
        vec![
            Mismatch::NotConfirmed {
                stated: s.interfaces[0],
                coincide_under: None
            },
            Mismatch::NotStated { interface: found },
            Mismatch::BoundaryIsInterface {
                stated: s.boundary[0],
                interface: found
            },
        ]
    );
    let base = gismo_text(&m, "").lines().count() - 1;
    assert_eq!(s.interfaces[0].line, base + 3);
    assert_eq!(lines, vec![base + 4, base + 5]);
    let text: Vec<String> = topo
        .check_stated(&m, &s)
        .iter()
        .map(|x| x.to_string())
        .collect();
    assert!(
        text[0].contains("block 1 umax - block 2 umin: the faces do not coincide"),
        "{text:?}"
    );
    assert!(
        text[2].contains("block 0 umax is stated as boundary"),
        "{text:?}"
    );
}

#[test]
fn bad_multipatch_indices_are_errors_naming_the_line() {
    let m = model(vec![cube(DVec3::ZERO), cube(DVec3::X)]);
    let base = gismo_text(&m, "").lines().count() - 1;
    let cases = [
        (
            "<patches type=\"id_range\">0 3</patches>",
            2,
            "id_range 0 3",
        ),
        (
            "<patches type=\"id_index\">0 7</patches>",
            2,
            "patch 7 is the id of no <Geometry>",
        ),
        (
            "<patches type=\"id_index\">0 0</patches>",
            2,
            "patch 0 is listed twice",
        ),
        (
            "<patches type=\"ids\">0 1</patches>",
            2,
            "type 'ids' is not supported",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 4 1 0 1 2 1 1 1</interfaces>",
            3,
            "patch 4 is not among the <patches>",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 7 1 1 0 1 2 1 1 1</interfaces>",
            3,
            "side 7 of patch 0",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 1 0 1 1 1 1 1</interfaces>",
            3,
            "not a permutation",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 1 1 0 2 1 1 1</interfaces>",
            3,
            "normal direction 0 to 1",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 1 0 1 2 1 2 1</interfaces>",
            3,
            "dirOrientation 2 is not 0 or 1",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 1 0 1 2 1 1 1\n0 2 1 1 0 1</interfaces>",
            4,
            "has 6 numbers, expected 10",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<boundary>0 1 1</boundary>",
            3,
            "the last patch has no side",
        ),
        (
            "<patches type=\"id_range\">0 1</patches>\n<boundary>0 x</boundary>",
            3,
            "'x' is not an integer",
        ),
        ("<interfaces/>", 1, "has no <patches> child"),
    ];
    for (body, line, what) in cases {
        let text = gismo_text(
            &m,
            &format!("<MultiPatch parDim=\"3\">\n{body}\n</MultiPatch>\n"),
        );
        let err = read_gismo_full(&text, Path::new("bad.xml"))
            .unwrap_err()
            .to_string();
        let at = format!("line {}", base + line);
        assert!(
            err.contains("bad.xml") && err.contains(&at) && err.contains(what),
            "{body}: {err} (want {at}, {what})"
        );
    }
    // A surface multipatch is not ours to check: skipped with a warning.
    let text = gismo_text(
        &m,
        "<MultiPatch parDim=\"2\"><patches type=\"id_range\">0 9</patches></MultiPatch>\n",
    );
    let f = read_gismo_full(&text, Path::new("surf.xml")).unwrap();
    assert!(f.stated_topology.is_none());
    assert!(
        f.warnings.iter().any(|w| w.contains("parDim=\"2\"")),
        "{:?}",
        f.warnings
    );
}

#[test]
fn a_comment_before_the_declaration_reads_and_keeps_its_lines() {
    let m = model(vec![cube(DVec3::ZERO)]);
    let xml = write_gismo(m.blocks.iter().map(|b| &b.geometry));
    let text = format!(
        "<!-- a volume,\n  written by hand -->\n<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{xml}"
    );
    let f = read_gismo_full(&text, Path::new("c.xml")).unwrap();
    assert_eq!(f.volumes.len(), 1);
    assert_eq!(f.volumes[0].volume, m.blocks[0].geometry);
    // <xml> is on line 4, the Geometry on line 5.
    assert_eq!(f.volumes[0].line, 5);
    let bad = text.replacen("<coefs geoDim=\"3\">", "<coefs geoDim=\"3\">oops ", 1);
    let coefs_line = bad.lines().position(|l| l.contains("oops")).unwrap() + 1;
    let err = read_gismo_full(&bad, Path::new("c.xml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("line {coefs_line}")) && err.contains("'oops'"),
        "{err}"
    );
    // Anything but comments before the declaration is still not XML.
    let junk = format!("junk\n<?xml version=\"1.0\"?>\n{xml}");
    let err = read_gismo_full(&junk, Path::new("j.xml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("not well-formed XML"), "{err}");
}

#[test]
fn load_model_states_the_topology_in_block_indices() {
    // A scalar volume first (id 0) so that the geometry blocks (ids 1, 2) are volumes 1 and 2.
    let field = SplineVolume::new(
        [0, 1, 2].map(|_| KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap()),
        1,
        vec![0.0; 8],
        None,
    )
    .unwrap();
    let m = model(vec![cube(DVec3::ZERO), cube(DVec3::X)]);
    let xml = write_gismo([&field, &m.blocks[0].geometry, &m.blocks[1].geometry]);
    let mp = "<MultiPatch parDim=\"3\"><patches type=\"id_range\">1 2</patches><interfaces>1 2 2 1 0 1 2 1 1 1</interfaces></MultiPatch>\n";
    let text = xml.replace("</xml>\n", &format!("{mp}</xml>\n"));
    let path = std::env::temp_dir().join(format!("isovox-topology-{}.xml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let loaded = isovox_core::load_model(&path, &Default::default());
    std::fs::remove_file(&path).unwrap();
    let loaded = loaded.unwrap();
    let s = loaded.stated_topology.unwrap();
    assert_eq!(
        (s.interfaces[0].a, s.interfaces[0].b),
        (face_ref(0, Face::UMax), face_ref(1, Face::UMin))
    );
    let topo = Topology::find(&loaded.model);
    assert_eq!(topo.check_stated(&loaded.model, &s), vec![]);
}
