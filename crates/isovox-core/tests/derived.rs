//! The derived fields against closed forms: an affine block (det J = det A, the scaled Jacobian
//! det A / (|a1| |a2| |a3|), a linear field's gradient magnitude |c|), the built-in collapsed
//! cylinder (orthogonal columns: scaled Jacobian 1 inside, det J and the scaled Jacobian 0 on the
//! axis face w = 0) and the left-handed block (negative throughout); their central-difference
//! gradients against the exact ones; a vector field's magnitude against the distance it is
//! (u = phi - c); and the shown field and its range following the choice.
#![allow(clippy::unwrap_used)]

#[path = "support/offset_vector.rs"]
mod offset_vector;

use glam::{DMat3, DVec3};
use isovox_core::derived::{
    DERIVED_STEP, DerivedField, derived_gradient, derived_range, derived_value,
};
use isovox_core::knots::KnotVector;
use isovox_core::model::Block;
use isovox_core::scene::Scene;
use isovox_core::voxel::{shown_field, shown_field_gradient};
use isovox_core::{SplineVolume, builtin};

/// The affine map's matrix (columns a1, a2, a3) and offset, and the linear field's gradient.
const A: [[f64; 3]; 3] = [[0.8, 0.1, -0.2], [0.3, 1.2, 0.1], [-0.1, 0.2, 0.5]];
const B: [f64; 3] = [0.2, -0.4, 1.0];
const C: [f64; 3] = [3.0, -1.5, 2.0];

/// Deterministic points in the unit cube.
fn points(n: usize) -> impl Iterator<Item = [f64; 3]> {
    (0..n).map(|i| [0.37, 0.61, 0.13].map(|c: f64| (i as f64 * c + 0.05).fract()))
}

/// The block x = A u + b on the unit cube (trilinear control net), with the field rho = c . x
/// given on the same trilinear basis (exact: both are affine in u).
fn affine_block() -> Block {
    let kv = || KnotVector::open_uniform(2, 2, 0.0, 1.0).unwrap();
    let a = DMat3::from_cols_array_2d(&A);
    let (b, c) = (DVec3::from_array(B), DVec3::from_array(C));
    let (mut coefs, mut field) = (Vec::new(), Vec::new());
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                let x = a * DVec3::new(i as f64, j as f64, k as f64) + b;
                coefs.extend(x.to_array());
                field.push(c.dot(x));
            }
        }
    }
    let g = SplineVolume::new([kv(), kv(), kv()], 3, coefs, None).unwrap();
    let f = SplineVolume::new([kv(), kv(), kv()], 1, field, None).unwrap();
    Block::new("affine", g, Some(f)).unwrap()
}

#[test]
fn the_affine_block_matches_its_closed_forms() {
    let block = affine_block();
    let a = DMat3::from_cols_array_2d(&A);
    let det = a.determinant();
    let scaled = det / (a.x_axis.length() * a.y_axis.length() * a.z_axis.length());
    let grad = DVec3::from_array(C).length();
    for p in points(200) {
        let dj = derived_value(&block, DerivedField::DetJacobian, p);
        let sj = derived_value(&block, DerivedField::ScaledJacobian, p);
        let gm = derived_value(&block, DerivedField::GradientMagnitude, p);
        assert!((dj - det).abs() < 1e-12, "det J {dj} at {p:?}, want {det}");
        assert!(
            (sj - scaled).abs() < 1e-12,
            "scaled {sj} at {p:?}, want {scaled}"
        );
        assert!(
            (gm - grad).abs() < 1e-12,
            "|grad| {gm} at {p:?}, want {grad}"
        );
        // Constant fields: the central differences give zero to rounding.
        for d in DerivedField::ALL {
            let (_, g) = derived_gradient(&block, d, p);
            assert!(g.length() < 1e-9, "{d:?} gradient {g} at {p:?}");
        }
    }
}

#[test]
fn the_collapsed_cylinder_is_orthogonal_inside_and_degenerate_on_its_axis() {
    let model = builtin::collapsed_cylinder();
    let block = &model.blocks[0];
    let dom = block.geometry.domain();
    let at = |p: [f64; 3]| [0, 1, 2].map(|k| dom[k].0 + p[k] * (dom[k].1 - dom[k].0));
    for p in points(200) {
        let mut q = at(p);
        // Inside: w > 0. The columns (tangent, axial, radial) are orthogonal.
        q[2] = dom[2].0 + (0.05 + 0.95 * p[2]) * (dom[2].1 - dom[2].0);
        let sj = derived_value(block, DerivedField::ScaledJacobian, q);
        assert!((sj - 1.0).abs() < 1e-9, "scaled Jacobian {sj} at {q:?}");
        assert!(derived_value(block, DerivedField::DetJacobian, q) > 0.0);
        // The axis face w = 0.
        q[2] = dom[2].0;
        for d in [DerivedField::DetJacobian, DerivedField::ScaledJacobian] {
            let v = derived_value(block, d, q);
            assert!(v.abs() < 1e-9, "{d:?} {v} on the axis at {q:?}");
        }
    }
    let (lo, hi) = derived_range(&model, DerivedField::ScaledJacobian);
    assert!(
        lo.abs() < 1e-9 && (hi - 1.0).abs() < 1e-9,
        "range ({lo}, {hi})"
    );
}

#[test]
fn the_left_handed_block_is_negative_throughout() {
    let model = builtin::left_handed_block();
    let (lo, hi) = derived_range(&model, DerivedField::ScaledJacobian);
    assert!(-1.0 <= lo && hi < 0.0, "scaled Jacobian range ({lo}, {hi})");
    let (lo, hi) = derived_range(&model, DerivedField::DetJacobian);
    assert!(lo < hi && hi < 0.0, "det J range ({lo}, {hi})");
}

#[test]
fn central_differences_match_the_exact_gradient() {
    // The twisted bar's det J varies along and across the bar: its central differences against
    // the derivative of the closed-form det J's own differences at a hundredth of the step.
    let model = builtin::twisted_bar();
    let block = &model.blocks[0];
    for p in points(50) {
        let q = p.map(|c| 0.1 + 0.8 * c);
        let (v, g) = derived_gradient(block, DerivedField::DetJacobian, q);
        assert_eq!(v, derived_value(block, DerivedField::DetJacobian, q));
        for k in 0..3 {
            let h = 1e-6;
            let (mut a, mut b) = (q, q);
            a[k] -= h;
            b[k] += h;
            let fine = (derived_value(block, DerivedField::DetJacobian, b)
                - derived_value(block, DerivedField::DetJacobian, a))
                / (2.0 * h);
            let scale = g.length().max(v.abs()).max(1e-12);
            assert!(
                (g[k] - fine).abs() < 1e-5 * scale,
                "d/du{k} {} against {fine} at {q:?}",
                g[k]
            );
        }
    }
}

#[test]
fn the_shown_field_follows_the_derived_choice() {
    let model = builtin::twisted_bar();
    let field_range = model.field_range().unwrap();
    let d = model
        .clone()
        .with_derived(Some(DerivedField::ScaledJacobian))
        .unwrap();
    let p = [0.3, 0.6, 0.4];
    assert_eq!(
        shown_field(&d, 0, p),
        derived_value(&d.blocks[0], DerivedField::ScaledJacobian, p)
    );
    assert_eq!(
        shown_field_gradient(&d, 0, p),
        derived_gradient(&d.blocks[0], DerivedField::ScaledJacobian, p)
    );
    let (lo, hi) = d.field_range().unwrap();
    assert!(0.0 < lo && lo < hi && hi <= 1.0, "({lo}, {hi})");
    assert_eq!(d.shown_name().as_deref(), Some("scaled Jacobian"));
    // And back.
    let back = d.with_derived(None).unwrap();
    assert_eq!(back.field_range(), Some(field_range));
    assert_eq!(shown_field(&back, 0, p), shown_field(&model, 0, p));
    // A field's gradient needs the field: the collapsed cylinder has one, the cube below none.
    let mut bare = builtin::collapsed_cylinder();
    bare.blocks[0].field = None;
    let e = bare
        .with_derived(Some(DerivedField::GradientMagnitude))
        .unwrap_err();
    assert!(e.to_string().contains("needs a scalar field"), "{e}");
    let e = builtin::collapsed_cylinder()
        .with_derived(Some(DerivedField::Magnitude))
        .unwrap_err();
    assert!(e.to_string().contains("needs a vector field"), "{e}");
}

#[test]
fn a_scene_names_its_derived_field_and_round_trips_it() {
    let text = |derived: &str| {
        format!(
            "[model]\nbuiltin = \"twisted_bar\"\n{derived}\n[camera]\neye = [2.0, 0.0, 0.0]\n\
             target = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 40.0\n"
        )
    };
    let scene = Scene::from_str(&text("derived = \"det_jacobian\""), "s.toml").unwrap();
    assert_eq!(scene.model.derived(), Some(DerivedField::DetJacobian));
    let model = scene.load_model().unwrap().model;
    assert_eq!(
        model.derived.map(|d| d.field),
        Some(DerivedField::DetJacobian)
    );
    let again = Scene::from_str(&scene.to_toml(), "s.toml").unwrap();
    assert_eq!(again.model, scene.model);
    // An unknown name: the key and the names there are.
    let e = Scene::from_str(&text("derived = \"quality\""), "s.toml").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("model") && msg.contains("quality") && msg.contains("scaled_jacobian"),
        "{msg}"
    );
    // Without a field a model shows its scaled Jacobian; a gradient of no field is an error
    // naming the key.
    let mut bare = builtin::collapsed_cylinder();
    bare.blocks[0].field = None;
    let shown = isovox_core::derived::shown(bare.clone(), None).unwrap();
    assert_eq!(
        shown.derived.map(|d| d.field),
        Some(DerivedField::ScaledJacobian)
    );
    assert!(isovox_core::derived::shown(bare, Some(DerivedField::GradientMagnitude)).is_err());
}

#[test]
fn a_vector_fields_magnitude_is_its_length() {
    // u = phi - c on every block: |u| is the distance from phi(uvw) to c, on a polynomial and a
    // rational model, where the vector lives on the geometry's basis.
    let c = [0.3, -0.2, 0.1];
    for name in ["twisted_bar", "rational_annulus", "multi_block_part"] {
        let model = offset_vector::with_offset_vector(&builtin::by_name(name).unwrap(), c);
        assert_eq!(
            isovox_core::derived::default_for(&model),
            None,
            "{name} keeps its own scalar field unless asked"
        );
        let shown = model.with_derived(Some(DerivedField::Magnitude)).unwrap();
        assert_eq!(shown.shown_name().as_deref(), Some("|phi - c|"));
        for (bi, b) in shown.blocks.iter().enumerate() {
            let dom = b.geometry.domain();
            for p in points(50) {
                let uvw = [0, 1, 2].map(|k| dom[k].0 + p[k] * (dom[k].1 - dom[k].0));
                let x = b.geometry.point(uvw);
                let want = (x - DVec3::from_array(c)).length();
                let got = shown_field(&shown, bi, uvw);
                assert!(
                    (got - want).abs() < 1e-12,
                    "{name} block {bi}: |u| {got} at {uvw:?}, want {want}"
                );
                // The central-difference gradient against the exact one, J^T (x - c) / |x - c|.
                let (_, j) = b.geometry.point_jacobian(uvw);
                let exact = j.transpose() * (x - DVec3::from_array(c)) / want;
                let (_, g) = shown_field_gradient(&shown, bi, uvw);
                // Second order inside, first order (error O(h)) where the step leaves the domain.
                let h = DERIVED_STEP;
                let one_sided = p.iter().any(|&t| t < h || t > 1.0 - h);
                let tol = if one_sided { 2.0 * h } else { 0.1 * h };
                let scale = exact.length().max(1.0);
                assert!(
                    (g - exact).length() < tol * scale,
                    "{name} block {bi}: grad |u| {g} at {uvw:?}, want {exact}"
                );
            }
        }
        let (lo, hi) = shown.field_range().unwrap();
        assert!(0.0 <= lo && lo < hi, "{name}: range ({lo}, {hi})");
    }
    // Without its scalar field, a model shows its vector's magnitude by default.
    let mut bare = offset_vector::with_offset_vector(&builtin::twisted_bar(), c);
    for b in &mut bare.blocks {
        b.field = None;
    }
    assert_eq!(
        isovox_core::derived::default_for(&bare),
        Some(DerivedField::Magnitude)
    );
    let e = bare
        .with_derived(Some(DerivedField::GradientMagnitude))
        .unwrap_err()
        .to_string();
    assert!(e.contains("is a vector: show its magnitude"), "{e}");
}
