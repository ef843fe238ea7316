//! Splitting blocks (`isovox_core::split`) and the parametrised built-in names: the pieces are
//! the same functions as their block, they tile it, adjacent pieces share their face control
//! points bit for bit (so the topology finds them conforming), and names that are malformed or
//! too large are errors that say why.
#![allow(clippy::unwrap_used)]

use isovox_core::builtin::{self, BuiltinError};
use isovox_core::split::{split_block, split_block_count, split_model};
use isovox_core::topology::Topology;
use isovox_core::{Block, Model, SplineVolume};

/// A deterministic stream of numbers in [0, 1) (xorshift64*).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn model(name: &str) -> Model {
    builtin::resolve(name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn elements(v: &SplineVolume) -> [usize; 3] {
    v.knots().each_ref().map(|k| k.elements().len())
}

/// The largest difference between `a` and `b` at `samples` random parameters of `a`'s domain
/// (the definition, `eval_derivs`), over the first `dim` components.
fn max_difference(a: &SplineVolume, b: &SplineVolume, rng: &mut Rng, samples: usize) -> f64 {
    let dom = a.domain();
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let uvw = [0, 1, 2].map(|d| dom[d].0 + rng.next() * (dom[d].1 - dom[d].0));
        let (x, y) = (a.eval_derivs(uvw, 0), b.eval_derivs(uvw, 0));
        for d in 0..a.dim() {
            worst = worst.max((x.value[d] - y.value[d]).abs());
        }
    }
    worst
}

/// The control values and weights of layer `index` along `axis` (u fastest in the other two).
fn layer(v: &SplineVolume, axis: usize, index: usize) -> Vec<f64> {
    let n = v.n_ctrl();
    let [a, b] = match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    };
    let mut out = Vec::new();
    for jb in 0..n[b] {
        for ia in 0..n[a] {
            let mut ijk = [0; 3];
            ijk[axis] = index;
            ijk[a] = ia;
            ijk[b] = jb;
            let idx = v.index(ijk[0], ijk[1], ijk[2]);
            out.extend_from_slice(v.control_value(idx));
            out.push(v.weight(idx));
        }
    }
    out
}

/// Pieces of `block` evaluate as the block: geometry to 1e-12 of the block's size, the field to
/// 1e-12 of its largest magnitude (knot insertion is exact; what remains is the rounding of a
/// few dozen affine combinations of values of that size). The pieces tile the block's domain.
fn assert_pieces_are_the_block(block: &Block, k: usize) {
    let pieces = split_block(block, k).unwrap();
    let e = elements(&block.geometry);
    let expected: usize = e.iter().map(|n| n.div_ceil(k)).product();
    assert_eq!(pieces.len(), expected, "{} k={k}", block.name);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let size = block.bbox().diagonal();
    let field_scale = block
        .field_range
        .map_or(1.0, |(lo, hi)| lo.abs().max(hi.abs()));
    let dom = block.geometry.domain();
    let measure = |d: [(f64, f64); 3]| d.iter().map(|(a, b)| b - a).product::<f64>();
    let mut covered = 0.0;
    for p in &pieces {
        for d in 0..3 {
            let (lo, hi) = p.geometry.domain()[d];
            assert!(lo >= dom[d].0 && hi <= dom[d].1, "{} in the block", p.name);
        }
        covered += measure(p.geometry.domain());
        let dg = max_difference(&p.geometry, &block.geometry, &mut rng, 40);
        assert!(dg <= 1e-12 * size, "{} geometry differs by {dg:e}", p.name);
        if let (Some(pf), Some(bf)) = (&p.field, &block.field) {
            let df = max_difference(pf, bf, &mut rng, 40);
            assert!(
                df <= 1e-12 * field_scale,
                "{} field differs by {df:e}",
                p.name
            );
        }
    }
    let whole = measure(dom);
    assert!(
        (covered - whole).abs() <= 1e-12 * whole,
        "{}: pieces cover {covered} of {whole}",
        block.name
    );
}

#[test]
fn pieces_are_the_same_functions_as_their_block() {
    // Polynomial on a field of another basis (twisted bar: field order 4 on 3 x 2 x 8 elements,
    // geometry cut at u = 0.5, not a field knot), C0 knots, rational geometry (NURBS circles) on
    // a domain that is not [0, 1], mirrored u, and many blocks.
    for name in [
        "twisted_bar",
        "c0_block",
        "rational_annulus",
        "collapsed_cylinder",
        "left_handed_block",
        "multi_block_part",
    ] {
        for block in &model(name).blocks {
            for k in [1, 2] {
                assert_pieces_are_the_block(block, k);
            }
        }
    }
}

#[test]
fn the_block_count_is_the_product_of_the_element_counts() {
    for name in builtin::names() {
        let m = model(name);
        let per_element: usize = m
            .blocks
            .iter()
            .map(|b| elements(&b.geometry).iter().product::<usize>())
            .sum();
        assert_eq!(split_block_count(&m, 1), per_element, "{name}");
        assert_eq!(
            split_model(&m, 1).unwrap().blocks.len(),
            per_element,
            "{name}"
        );
        for b in &split_model(&m, 1).unwrap().blocks {
            assert_eq!(elements(&b.geometry), [1, 1, 1], "{}", b.name);
        }
    }
}

/// Pieces `(i, j, k)` and `(i + 1, j, k)` (and likewise along v and w) share the layer of
/// control points on their common face, values and weights, bit for bit.
fn assert_shared_faces_are_identical(block: &Block, k: usize) {
    let pieces = split_block(block, k).unwrap();
    let n = elements(&block.geometry).map(|e| e.div_ceil(k));
    let at = |i: usize, j: usize, kk: usize| &pieces[i + n[0] * (j + n[1] * kk)];
    let mut shared = 0;
    for kk in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let here = at(i, j, kk);
                let next = [
                    (i + 1 < n[0]).then(|| at(i + 1, j, kk)),
                    (j + 1 < n[1]).then(|| at(i, j + 1, kk)),
                    (kk + 1 < n[2]).then(|| at(i, j, kk + 1)),
                ];
                for (axis, other) in next.into_iter().enumerate() {
                    let Some(other) = other else { continue };
                    for (a, b) in [(&here.geometry, &other.geometry)]
                        .into_iter()
                        .chain(here.field.as_ref().zip(other.field.as_ref()))
                    {
                        let last = a.n_ctrl()[axis] - 1;
                        assert_eq!(
                            layer(a, axis, last),
                            layer(b, axis, 0),
                            "{} / {}",
                            here.name,
                            other.name
                        );
                    }
                    shared += 1;
                }
            }
        }
    }
    let expected = (n[0] - 1) * n[1] * n[2] + n[0] * (n[1] - 1) * n[2] + n[0] * n[1] * (n[2] - 1);
    assert_eq!(shared, expected, "{}", block.name);
}

#[test]
fn adjacent_pieces_share_their_face_control_points_exactly() {
    for name in [
        "twisted_bar",
        "rational_annulus",
        "c0_block",
        "twisted_beam_2x3x4",
    ] {
        for block in &model(name).blocks {
            assert_shared_faces_are_identical(block, 1);
            assert_shared_faces_are_identical(block, 2);
        }
    }
}

#[test]
fn the_topology_finds_the_pieces_conforming() {
    // 2 x 3 x 4 one-element blocks: (2-1)*3*4 + 2*(3-1)*4 + 2*3*(4-1) = 12 + 16 + 18 interior
    // faces, and 6 * 24 - 2 * 46 = 52 on the boundary.
    let m = model("twisted_beam_2x3x4_blocks");
    assert_eq!(m.blocks.len(), 24);
    let topo = Topology::find(&m);
    assert_eq!(topo.interfaces.len(), 46);
    assert_eq!(topo.boundary_faces(), 52);
    assert_eq!(topo.components(), 1);
    // The twisted bar's 2 x 1 x 8 elements of degree (2, 2, 3): 1*1*8 + 0 + 2*1*7 = 22.
    let bar = model("twisted_bar_blocks");
    assert_eq!(bar.blocks.len(), 16);
    assert_eq!(Topology::find(&bar).interfaces.len(), 22);
}

#[test]
fn the_twisted_beam_is_the_twisted_bar_in_trilinear_elements() {
    let beam = model("twisted_beam_8x8x32");
    let bar = model("twisted_bar");
    assert_eq!(beam.blocks.len(), 1);
    let (g, f) = (
        &beam.blocks[0].geometry,
        beam.blocks[0].field.as_ref().unwrap(),
    );
    assert_eq!(g.orders(), [2, 2, 2]);
    assert_eq!(elements(g), [8, 8, 32]);
    assert_eq!(f.orders(), [2, 2, 2]);
    assert_eq!(elements(f), [8, 8, 32]);
    // At the element corners the beam is the exact twist; the bar reproduces it to 2e-4 (its
    // documented interpolation error), so the two agree to that there.
    let (bg, bf) = (
        &bar.blocks[0].geometry,
        bar.blocks[0].field.as_ref().unwrap(),
    );
    let (lo, hi) = bar.field_range().unwrap();
    let mut worst = [0.0f64; 2];
    for (i, j, k) in [(0, 0, 0), (8, 8, 32), (3, 5, 17), (8, 0, 9), (4, 4, 16)] {
        let uvw = [i as f64 / 8.0, j as f64 / 8.0, k as f64 / 32.0];
        worst[0] = worst[0].max((g.point(uvw) - bg.point(uvw)).length());
        worst[1] = worst[1].max((f.eval_scalar(uvw) - bf.eval_scalar(uvw)).abs());
    }
    assert!(worst[0] <= 2e-4, "geometry {:e}", worst[0]);
    assert!(worst[1] <= 1e-2 * (hi - lo), "field {:e}", worst[1]);
    // Deterministic: the same name builds the same model.
    assert!(model("twisted_beam_3x2x5_blocks") == model("twisted_beam_3x2x5_blocks"));
}

#[test]
fn split_suffixes_compose() {
    let m = model("twisted_beam_8x8x32_blocks");
    assert_eq!(m.blocks.len(), 2048);
    assert!(model("twisted_beam_8x8x32_split1") == m);
    // Split in two steps: the same one-element blocks (named and ordered by the steps).
    let (two, one) = (
        model("twisted_beam_4x4x8_split2_blocks"),
        model("twisted_beam_4x4x8_blocks"),
    );
    assert_eq!(two.blocks.len(), one.blocks.len());
    let key = |b: &Block| b.geometry.domain().map(|(lo, _)| lo.to_bits());
    let by_domain: std::collections::HashMap<_, _> =
        one.blocks.iter().map(|b| (key(b), b)).collect();
    for b in &two.blocks {
        let same = by_domain[&key(b)];
        assert!(
            b.geometry == same.geometry && b.field == same.field,
            "{}",
            b.name
        );
    }
    let part = model("multi_block_part");
    let halves: usize = part
        .blocks
        .iter()
        .map(|b| {
            elements(&b.geometry)
                .iter()
                .map(|e| e.div_ceil(2))
                .product::<usize>()
        })
        .sum();
    assert_eq!(model("multi_block_part_split2").blocks.len(), halves);
    let per_element: usize = part
        .blocks
        .iter()
        .map(|b| elements(&b.geometry).iter().product::<usize>())
        .sum();
    assert_eq!(model("multi_block_part_blocks").blocks.len(), per_element);
    assert!(per_element > part.blocks.len());
}

#[test]
fn malformed_and_oversized_names_say_why() {
    let malformed = |name: &str, needle: &str| {
        for r in [builtin::check(name), builtin::resolve(name).map(|_| ())] {
            match r {
                Err(e @ BuiltinError::Malformed { .. }) => {
                    let s = e.to_string();
                    assert!(s.contains(name) && s.contains(needle), "{name}: {s}");
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    };
    malformed("twisted_beam_0x8x8", "'0'");
    malformed("twisted_beam_8x8", "NXxNYxNZ");
    malformed("twisted_beam_8x8x8x8", "NXxNYxNZ");
    malformed("twisted_beam_8xqx8", "'q'");
    malformed("twisted_beam_x", "NXxNYxNZ");
    malformed(
        "twisted_beam_99999999999999999999x1x1",
        "99999999999999999999",
    );
    malformed("twisted_beam", "NXxNYxNZ");
    malformed("multi_block_part_split0", "_split0");
    malformed("multi_block_part_splitx", "_splitx");
    malformed("twisted_bar_split", "_split");
    for name in [
        "twisted_beam_1000x1000x1",
        "twisted_beam_400x400x400_blocks",
    ] {
        match builtin::check(name) {
            Err(e @ BuiltinError::TooLarge { .. }) => {
                assert!(e.to_string().contains("100000"), "{e}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    for name in ["nope", "nope_split2", "", "_blocks", "twisted_rod_blocks"] {
        match builtin::resolve(name) {
            Err(e @ BuiltinError::Unknown { .. }) => {
                assert!(e.to_string().contains(&format!("'{name}'")), "{e}")
            }
            other => panic!("{name}: {other:?}"),
        }
        assert!(builtin::by_name(name).is_none());
    }
}
