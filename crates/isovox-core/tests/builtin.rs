//! The built-in models: they build, are deterministic, and have the geometric properties each
//! one exists for (det J signs and zeros, thickness, exact radius, conforming shared faces), and
//! the committed `assets/models` files equal the generator's output byte for byte.
#![allow(clippy::unwrap_used)]

use isovox_core::builtin::{self, dmath};
use isovox_core::model::Locator;
use isovox_core::{Face, Model, SplineVolume};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// `n` parameters spread over `[lo, hi]`, ends included.
fn spread((lo, hi): (f64, f64), n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Parameter grid over a volume's domain, `n` per direction, boundaries included.
fn grid(v: &SplineVolume, n: usize) -> Vec<[f64; 3]> {
    let d = v.domain();
    let (a, b, c) = (spread(d[0], n), spread(d[1], n), spread(d[2], n));
    let mut out = Vec::new();
    for &w in &c {
        for &vv in &b {
            for &u in &a {
                out.push([u, vv, w]);
            }
        }
    }
    out
}

fn det(v: &SplineVolume, uvw: [f64; 3]) -> f64 {
    v.point_jacobian(uvw).1.determinant()
}

fn model(name: &str) -> Model {
    builtin::by_name(name).unwrap_or_else(|| panic!("built-in model {name} exists"))
}

#[test]
fn every_model_builds_with_a_field_on_every_block() {
    assert_eq!(builtin::names().len(), 7);
    for &name in builtin::names() {
        let m = model(name);
        assert!(!m.blocks.is_empty(), "{name}");
        assert!(m.field_name.is_some(), "{name} has a field name");
        assert!(
            builtin::summary(name).is_some_and(|s| s.len() > 40),
            "{name} has a summary"
        );
        for b in &m.blocks {
            assert!(b.field.is_some(), "{name}/{} has a field", b.name);
            assert_eq!(b.geometry.dim(), 3);
        }
        let (lo, hi) = m.field_range().expect("field range");
        assert!(
            lo.is_finite() && hi.is_finite() && hi > lo,
            "{name}: field range {lo}..{hi}"
        );
        let size = m.size();
        assert!(
            size.is_finite() && (0.5..=3.5).contains(&size),
            "{name}: size {size}"
        );
        let fields: usize = m
            .blocks
            .iter()
            .filter_map(|b| b.field.as_ref())
            .map(SplineVolume::num_ctrl)
            .sum();
        assert!(
            m.num_control_points() <= 4000 && fields <= 4000,
            "{name}: {} + {fields} control points",
            m.num_control_points()
        );
    }
    assert!(builtin::by_name("no_such_model").is_none());
    assert!(builtin::summary("no_such_model").is_none());
}

#[test]
fn models_are_deterministic() {
    for &name in builtin::names() {
        assert_eq!(model(name), model(name), "{name}");
    }
}

#[test]
fn block_counts() {
    for &name in builtin::names() {
        let n = model(name).blocks.len();
        if name == "multi_block_part" {
            assert!(n >= 15, "{n}");
            assert_eq!(n, builtin::multi_block_part_cells().len());
        } else {
            assert_eq!(n, 1, "{name}");
        }
    }
}

#[test]
fn right_handed_models_have_positive_det_j() {
    for name in [
        "twisted_bar",
        "multi_block_part",
        "thin_shell",
        "c0_block",
        "rational_annulus",
    ] {
        for b in &model(name).blocks {
            for uvw in grid(&b.geometry, 5) {
                let d = det(&b.geometry, uvw);
                assert!(d > 0.0, "{name}/{} det J = {d} at {uvw:?}", b.name);
            }
        }
    }
}

#[test]
fn left_handed_block_has_negative_det_j_everywhere() {
    let m = model("left_handed_block");
    let g = &m.blocks[0].geometry;
    for uvw in grid(g, 7) {
        let d = det(g, uvw);
        assert!(d < 0.0, "det J = {d} at {uvw:?}");
    }
}

#[test]
fn collapsed_cylinder_has_zero_det_j_on_w0_only() {
    let m = model("collapsed_cylinder");
    let g = &m.blocks[0].geometry;
    let [radius, height] = builtin::COLLAPSED_CYLINDER_SIZE;
    for u in spread((0.0, 1.0), 13) {
        for v in spread((0.0, 1.0), 5) {
            let d = det(g, [u, v, 0.0]);
            assert!(d.abs() < 1e-12, "det J = {d} on w = 0 at u={u} v={v}");
            let p = g.point([u, v, 0.0]);
            assert!(
                p.x.abs() < 1e-15 && p.y.abs() < 1e-15,
                "w = 0 is the axis: {p}"
            );
            for w in [0.1, 0.5, 1.0] {
                let d = det(g, [u, v, w]);
                assert!(d > 1e-3, "det J = {d} inside at {:?}", [u, v, w]);
            }
            // The mantle is an exact circle.
            let q = g.point([u, v, 1.0]);
            assert!((q.truncate().length() - radius).abs() < 1e-14, "{q}");
            assert!((q.z - height * v).abs() < 1e-14);
        }
    }
    assert!(g.is_rational());
}

#[test]
fn thin_shell_is_1e4_of_its_size_thick() {
    let m = model("thin_shell");
    let g = &m.blocks[0].geometry;
    let size = m.size();
    for u in spread((0.0, 1.0), 7) {
        for v in spread((0.0, 1.0), 7) {
            let t = g.point([u, v, 1.0]).distance(g.point([u, v, 0.0]));
            let ratio = t / size;
            assert!(
                (0.9e-4..1.1e-4).contains(&ratio),
                "thickness {t} / size {size} = {ratio} at {u},{v}"
            );
            assert!(
                (t - builtin::THIN_SHELL_THICKNESS).abs() < 1e-9,
                "thickness {t}"
            );
        }
    }
}

#[test]
fn c0_block_has_c0_knots_and_a_kink() {
    let m = model("c0_block");
    let g = &m.blocks[0].geometry;
    for d in 0..2 {
        let kv = &g.knots()[d];
        let mult = kv.knots().iter().filter(|&&k| k == 0.5).count();
        assert_eq!(
            mult,
            kv.degree(),
            "direction {d}: the interior knot has multiplicity = degree"
        );
    }
    let e = 1e-9;
    for v in [0.2, 0.7] {
        for w in [0.3, 1.0] {
            let (pl, jl) = g.point_jacobian([0.5 - e, v, w]);
            let (pr, jr) = g.point_jacobian([0.5 + e, v, w]);
            assert!(pl.distance(pr) < 1e-8, "C0: continuous across u = 0.5");
            assert!(
                (jl.x_axis - jr.x_axis).length() > 0.1 * w,
                "a kink in d/du across u = 0.5: {} vs {}",
                jl.x_axis,
                jr.x_axis
            );
        }
    }
    let (_, jl) = g.point_jacobian([0.3, 0.5 - e, 0.5]);
    let (_, jr) = g.point_jacobian([0.3, 0.5 + e, 0.5]);
    assert!(
        (jl.y_axis - jr.y_axis).length() > 0.1,
        "a kink in d/dv across v = 0.5"
    );
}

#[test]
fn rational_annulus_points_lie_at_the_exact_radius() {
    let m = model("rational_annulus");
    let g = &m.blocks[0].geometry;
    let [ri, ro, h] = builtin::RATIONAL_ANNULUS_SIZE;
    assert!(g.is_rational());
    assert!(
        g.weights()
            .is_some_and(|w| w.contains(&std::f64::consts::FRAC_1_SQRT_2))
    );
    assert_eq!(g.domain()[0], (0.0, std::f64::consts::PI));
    for uvw in grid(g, 9) {
        let p = g.point(uvw);
        let r = p.truncate().length();
        let expect = ri + (ro - ri) * uvw[1];
        assert!(
            (r - expect).abs() < 1e-14,
            "radius {r} vs {expect} at {uvw:?}"
        );
        assert!(p.y <= 1e-15, "lower half: {p}");
        assert!((p.z - h * (1.0 - uvw[2])).abs() < 1e-15, "{p}");
    }
    // u = pi/2 (the C0 knot) is the point straight down.
    let p = g.point([std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
    assert!(p.x.abs() < 1e-15 && (p.y + ri).abs() < 1e-15, "{p}");
}

#[test]
fn twisted_bar_is_twisted() {
    let m = model("twisted_bar");
    let g = &m.blocks[0].geometry;
    let [w, _, l] = builtin::TWISTED_BAR_SIZE;
    for t in spread((0.0, 1.0), 17) {
        // The middle of the +x side of the cross-section, at angle twist * (t - 0.5).
        let p = g.point([1.0, 0.5, t]);
        let angle = builtin::TWISTED_BAR_TWIST * (t - 0.5);
        let expect = glam::DVec3::new(0.5 * w * angle.cos(), 0.5 * w * angle.sin(), l * (t - 0.5));
        assert!(p.distance(expect) < 2e-4, "{p} vs {expect}");
    }
    let o = g.orders();
    assert_eq!(o[2], 4, "cubic along the bar");
    assert!(o[0] >= 3 && o[1] >= 3);
}

/// Shared faces of the multi-block part: points sampled on one block's face are found (by the
/// model's own point locator) in exactly one neighbour, on that neighbour's boundary, and the two
/// fields agree there to within 1e-6 of the field's range.
#[test]
fn multi_block_part_faces_are_shared_conformingly() {
    let m = model("multi_block_part");
    let (lo, hi) = m.field_range().expect("range");
    let field_tol = 1e-6 * (hi - lo);
    let size = m.size();
    let mut pairs = BTreeSet::new();
    let mut worst_field = 0.0f64;
    for b in 0..m.blocks.len() {
        let others: Vec<usize> = (0..m.blocks.len()).filter(|&i| i != b).collect();
        let rest = Model {
            blocks: others.iter().map(|&i| m.blocks[i].clone()).collect(),
            field_name: None,
            vector_name: None,
            derived: None,
        };
        let locator = Locator::new(&rest);
        let geo = &m.blocks[b].geometry;
        let field = m.blocks[b].field.as_ref().expect("field");
        let dom = geo.domain();
        for face in Face::ALL {
            let axis = face.axis();
            let fixed = if face.is_max() {
                dom[axis].1
            } else {
                dom[axis].0
            };
            let [fa, fb] = face.free_axes();
            let mut hits = Vec::new();
            let mut misses = 0;
            for s in [0.2, 0.5, 0.8] {
                for t in [0.2, 0.5, 0.8] {
                    let mut uvw = [0.0; 3];
                    uvw[axis] = fixed;
                    uvw[fa] = dom[fa].0 + s * (dom[fa].1 - dom[fa].0);
                    uvw[fb] = dom[fb].0 + t * (dom[fb].1 - dom[fb].0);
                    let x = geo.point(uvw);
                    match locator.locate(x, None) {
                        Some(l) => hits.push((uvw, l)),
                        None => misses += 1,
                    }
                }
            }
            if hits.is_empty() {
                continue; // a boundary face
            }
            assert_eq!(
                misses,
                0,
                "block {} face {}: partly shared",
                m.blocks[b].name,
                face.name()
            );
            let n = others[hits[0].1.block];
            for (uvw, l) in &hits {
                assert_eq!(
                    others[l.block],
                    n,
                    "block {} face {}: one neighbour",
                    m.blocks[b].name,
                    face.name()
                );
                assert!(
                    l.distance <= 1e-9 * size,
                    "geometry coincides: distance {}",
                    l.distance
                );
                let nd = m.blocks[n].geometry.domain();
                let on_boundary = (0..3).any(|d| {
                    (l.uvw[d] - nd[d].0).abs() < 1e-9 || (l.uvw[d] - nd[d].1).abs() < 1e-9
                });
                assert!(
                    on_boundary,
                    "found on the neighbour's boundary: {:?}",
                    l.uvw
                );
                let fb_val = field.eval_scalar(*uvw);
                let fn_val = m.blocks[n]
                    .field
                    .as_ref()
                    .expect("field")
                    .eval_scalar(l.uvw);
                let diff = (fb_val - fn_val).abs();
                worst_field = worst_field.max(diff);
                assert!(
                    diff <= field_tol,
                    "field jump {diff} across {} / {}",
                    m.blocks[b].name,
                    m.blocks[n].name
                );
            }
            pairs.insert((b.min(n), b.max(n)));
        }
    }
    assert_eq!(
        pairs.len(),
        builtin::MULTI_BLOCK_PART_SHARED_FACES,
        "shared faces: {pairs:?}"
    );
    assert!(worst_field <= field_tol, "{worst_field}");
}

#[test]
fn dmath_matches_std_closely() {
    for i in -2000..=2000 {
        let x = i as f64 * 0.00731;
        let (s, c) = dmath::sin_cos(x);
        assert!((s - x.sin()).abs() <= 4e-16, "sin {x}: {s} vs {}", x.sin());
        assert!((c - x.cos()).abs() <= 4e-16, "cos {x}: {c} vs {}", x.cos());
        let y = i as f64 * 0.01;
        let e = dmath::exp(y);
        assert!(
            (e - y.exp()).abs() <= 3e-15 * y.exp(),
            "exp {y}: {e} vs {}",
            y.exp()
        );
    }
    assert_eq!(dmath::exp(0.0), 1.0);
    assert_eq!(dmath::sin_cos(0.0), (0.0, 1.0));
    assert_eq!(dmath::exp(-1000.0), 0.0);
}

fn repo_assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models")
}

/// The committed `assets/models` are exactly what `write_assets` writes. With `ISOVOX_BLESS=1`
/// the test rewrites them instead.
#[test]
fn assets_match_the_generator() {
    let committed = repo_assets();
    if std::env::var_os("ISOVOX_BLESS").is_some_and(|v| v == "1") {
        builtin::write_assets(&committed).expect("rewrite assets/models");
        return;
    }
    let tmp = std::env::temp_dir().join(format!("isovox-assets-{}", std::process::id()));
    let written = builtin::write_assets(&tmp).expect("write assets");
    assert_eq!(written.len(), 2 * builtin::names().len() + 1);
    for p in &written {
        let name = p.file_name().expect("file name");
        let fresh = std::fs::read(p).expect("read generated");
        let old = std::fs::read(committed.join(name)).unwrap_or_else(|e| {
            panic!("assets/models/{}: {e} (run ISOVOX_BLESS=1 cargo test -p isovox-core --test builtin)", name.to_string_lossy())
        });
        assert!(
            fresh == old,
            "assets/models/{} differs from the generator (run ISOVOX_BLESS=1 cargo test -p isovox-core --test builtin)",
            name.to_string_lossy()
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn written_g2_files_hold_one_volume_per_block() {
    let tmp = std::env::temp_dir().join(format!("isovox-assets-count-{}", std::process::id()));
    builtin::write_assets(&tmp).expect("write assets");
    for &name in builtin::names() {
        let m = model(name);
        for suffix in ["g2", "field.g2"] {
            let text = std::fs::read_to_string(tmp.join(format!("{name}.{suffix}"))).expect("read");
            let objects = text.lines().filter(|l| l.trim() == "700 1 0 0").count();
            assert_eq!(objects, m.blocks.len(), "{name}.{suffix}");
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
