//! Multi-block topology found from the geometry ([`Topology::find`]): the exact [`FaceMap`] of
//! every face pair and orientation, [`Topology::across`] landing on the same world point, exact
//! counts on the built-ins and the real files in `../shared/data`, faces that touch without a
//! conforming map (kept as boundary faces, reported as contacts), and a 10,000-block grid.
#![allow(clippy::unwrap_used)]

mod common;

use glam::DVec3;
use isovox_core::topology::{Contact, FaceKind, FaceMap, FaceRef, Interface, Topology};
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

fn model(volumes: Vec<SplineVolume>) -> Model {
    let blocks = volumes
        .into_iter()
        .enumerate()
        .map(|(i, v)| Block::new(format!("block {i}"), v, None).unwrap())
        .collect();
    Model {
        blocks,
        field_name: None,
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
                topo.interfaces,
                vec![Interface { a, b, map }],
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
        topo.interfaces,
        vec![Interface {
            a: face_ref(1, Face::VMax),
            b: face_ref(2, Face::VMin),
            map: FaceMap::IDENTITY
        }]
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
        topo.interfaces,
        vec![Interface {
            a: face_ref(0, Face::UMax),
            b: face_ref(1, Face::UMin),
            map: FaceMap::IDENTITY
        }]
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
    let expected: [(&str, Counts); 6] = [
        ("gotools-data__two_vols.g2", (2, 1, 10, 0, 1)),
        ("gotools-data__vols.g2", (6, 5, 26, 0, 1)),
        ("ifem__backstep-4.g2", (4, 3, 18, 0, 1)),
        ("ifem__3d_uneven.g2", (2, 1, 10, 0, 1)),
        ("ifem-elasticity__cylinder.g2", (1, 1, 4, 0, 1)),
        ("ifem-elasticity__annulus3D.g2", (1, 0, 6, 0, 1)),
    ];
    for (file, want) in expected {
        let loaded = isovox_core::load_model(&dir.join(file), &Default::default()).unwrap();
        let (c, t) = counts(&loaded.model);
        assert_eq!(c, want, "{file}");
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
