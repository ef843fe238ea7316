//! The CPU spline core against an independent oracle: `../shared/oracles/bspline_volume_fixture.json`
//! (scipy `NdBSpline`, cross-checked against geomdl to 7e-16). Values and first/second
//! derivatives must agree to 1e-12 (relative to max(1, |value|)); inversion must find every
//! fixture point (the collapsed axis by position, since u is not unique there) and must report the
//! six points 0.05 outside a face as outside, with the nearest boundary point as its answer.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::inversion::{InversionOptions, InversionStatus, SeedGrid, invert, invert_seeded};
use isovox_core::volume::d2_index;
use isovox_core::{KnotVector, SplineVolume};
use serde_json::Value;

fn fixture() -> Option<Value> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/oracles/bspline_volume_fixture.json"
    );
    match std::fs::read_to_string(path) {
        Ok(text) => Some(serde_json::from_str(&text).expect("fixture is valid JSON")),
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set but the oracle {path} is missing: {e}"
            );
            eprintln!("skipped: ../shared not found ({path})");
            None
        }
    }
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}
fn vec3(v: &Value) -> DVec3 {
    let a = f64s(v);
    DVec3::new(a[0], a[1], a[2])
}

/// Builds (geometry, optional field) from one fixture volume.
fn build(vol: &Value) -> (SplineVolume, Option<SplineVolume>) {
    let deg: Vec<usize> = vol["degrees"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_u64().unwrap() as usize)
        .collect();
    let knots: [KnotVector; 3] = [0, 1, 2]
        .map(|d| KnotVector::new(f64s(&vol["knots"][d]), deg[d] + 1).expect("fixture knots valid"));
    let n = [knots[0].n(), knots[1].n(), knots[2].n()];
    let mut coefs = vec![0.0; n[0] * n[1] * n[2] * 3];
    let mut field = vec![0.0; n[0] * n[1] * n[2]];
    let has_field = vol.get("field_coeffs").is_some();
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let idx = i + n[0] * (j + n[1] * k);
                let p = f64s(&vol["control_points"][i][j][k]);
                coefs[idx * 3..idx * 3 + 3].copy_from_slice(&p);
                if has_field {
                    field[idx] = vol["field_coeffs"][i][j][k].as_f64().unwrap();
                }
            }
        }
    }
    let geo = SplineVolume::new(knots.clone(), 3, coefs, None).unwrap();
    let f = has_field.then(|| SplineVolume::new(knots, 1, field, None).unwrap());
    (geo, f)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

const KEYS2: [(&str, usize, usize); 6] = [
    ("uu", 0, 0),
    ("uv", 0, 1),
    ("uw", 0, 2),
    ("vv", 1, 1),
    ("vw", 1, 2),
    ("ww", 2, 2),
];

#[test]
fn values_and_derivatives_match_scipy_to_1e12() {
    let Some(fx) = fixture() else { return };
    let mut checked = 0;
    for vol in fx["volumes"].as_array().unwrap() {
        let (geo, field) = build(vol);
        let name = vol["name"].as_str().unwrap();
        for p in vol["points"].as_array().unwrap() {
            let tag = p["tag"].as_str().unwrap();
            let uvw: [f64; 3] = f64s(&p["uvw"]).try_into().unwrap();
            let e = geo.eval_derivs(uvw, 2);
            let mut cmp = |what: &str, got: &[f64], want: DVec3| {
                for c in 0..3 {
                    assert!(
                        close(got[c], want[c], 1e-12),
                        "{name}/{tag}: {what}[{c}] = {} vs scipy {}",
                        got[c],
                        want[c]
                    );
                }
                checked += 1;
            };
            cmp("x", &e.value, vec3(&p["x"]));
            for (q, key) in ["x_du", "x_dv", "x_dw"].iter().enumerate() {
                cmp(key, &e.d1[q], vec3(&p[*key]));
            }
            for (key, a, b) in KEYS2 {
                if let Some(want) = p.get(format!("x_d{key}")) {
                    cmp(&format!("x_d{key}"), &e.d2[d2_index(a, b)], vec3(want));
                }
            }
            let (_, j) = geo.point_jacobian(uvw);
            let det = p["jacobian_det"].as_f64().unwrap();
            assert!(
                (j.determinant() - det).abs() <= 1e-12 * det.abs().max(1.0),
                "{name}/{tag}: det J"
            );
            if let Some(f) = &field {
                let fe = f.eval_derivs(uvw, 2);
                assert!(
                    close(fe.value[0], p["f"].as_f64().unwrap(), 1e-12),
                    "{name}/{tag}: f"
                );
                for (q, key) in ["f_du", "f_dv", "f_dw"].iter().enumerate() {
                    assert!(
                        close(fe.d1[q][0], p[*key].as_f64().unwrap(), 1e-12),
                        "{name}/{tag}: {key}"
                    );
                }
                for (key, a, b) in KEYS2 {
                    let want = p[format!("f_d{key}")].as_f64().unwrap();
                    assert!(
                        close(fe.d2[d2_index(a, b)][0], want, 1e-12),
                        "{name}/{tag}: f_d{key}"
                    );
                }
            }
        }
    }
    assert!(checked > 600, "only {checked} comparisons");
}

#[test]
fn inversion_finds_every_fixture_point() {
    let Some(fx) = fixture() else { return };
    for vol in fx["volumes"].as_array().unwrap() {
        let (geo, _) = build(vol);
        let name = vol["name"].as_str().unwrap();
        let size = geo.bbox().diagonal();
        let opts = InversionOptions::tight(size);
        let seeds = SeedGrid::new(&geo);
        for p in vol["points"].as_array().unwrap() {
            let tag = p["tag"].as_str().unwrap();
            let want: [f64; 3] = f64s(&p["uvw"]).try_into().unwrap();
            let x = vec3(&p["x"]);
            let inv = invert_seeded(&geo, &seeds, x, None, &opts, 8);
            assert_eq!(inv.status, InversionStatus::Inside, "{name}/{tag}: {inv:?}");
            assert!(inv.uvw.iter().all(|u| u.is_finite()));
            assert!(
                inv.distance <= opts.tol,
                "{name}/{tag}: residual {}",
                inv.distance
            );
            // Positions always; parameters where the map is locally invertible and well-conditioned.
            assert!(
                (geo.point(inv.uvw) - x).length() <= 1e-9 * size,
                "{name}/{tag}"
            );
            let det = p["jacobian_det"].as_f64().unwrap();
            if name != "collapsed_axis" && det.abs() > 1e-6 {
                // First-order bound: |du| <= |J^-1| * residual (Frobenius norm bounds the 2-norm).
                let (_, j) = geo.point_jacobian(want);
                let jinv = j.inverse();
                let norm = (jinv.x_axis.length_squared()
                    + jinv.y_axis.length_squared()
                    + jinv.z_axis.length_squared())
                .sqrt();
                let bound = 2.0 * norm * opts.tol + 1e-13;
                for d in 0..3 {
                    assert!(
                        (inv.uvw[d] - want[d]).abs() <= bound,
                        "{name}/{tag}: u[{d}] {} vs {} (bound {bound:e})",
                        inv.uvw[d],
                        want[d]
                    );
                }
            }
        }
    }
}

#[test]
fn points_outside_are_reported_outside_with_the_nearest_boundary_point() {
    let Some(fx) = fixture() else { return };
    let vol = &fx["volumes"][0];
    assert_eq!(vol["name"], "curved_shell");
    let (geo, _) = build(vol);
    let opts = InversionOptions::tight(geo.bbox().diagonal());
    let seeds = SeedGrid::new(&geo);
    let cases = vol["inversion_outside"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    for c in cases {
        let tag = c["tag"].as_str().unwrap();
        let x = vec3(&c["x_query"]);
        let inv = invert_seeded(&geo, &seeds, x, None, &opts, 8);
        assert_ne!(
            inv.status,
            InversionStatus::Inside,
            "{tag}: an outside point was forced inside: {inv:?}"
        );
        let dom = geo.domain();
        for d in 0..3 {
            assert!(
                inv.uvw[d] >= dom[d].0 && inv.uvw[d] <= dom[d].1,
                "{tag}: parameter left the domain"
            );
        }
        let want_d = c["least_squares_distance"].as_f64().unwrap();
        assert!(
            (inv.distance - want_d).abs() < 1e-8,
            "{tag}: distance {} vs {}",
            inv.distance,
            want_d
        );
        let want: Vec<f64> = f64s(&c["least_squares_uvw"]);
        for d in 0..3 {
            assert!(
                (inv.uvw[d] - want[d]).abs() < 1e-6,
                "{tag}: u[{d}] {} vs {}",
                inv.uvw[d],
                want[d]
            );
        }
    }
}

#[test]
fn collapsed_face_gives_no_nan() {
    let Some(fx) = fixture() else { return };
    let vol = &fx["volumes"][1];
    assert_eq!(vol["name"], "collapsed_axis");
    let (geo, _) = build(vol);
    let opts = InversionOptions::tight(geo.bbox().diagonal());
    // Seeds directly on the collapsed face (det J = 0, x_du = 0) and targets on and near the axis.
    for s in 0..=10 {
        let seed = [s as f64 / 10.0, 0.5, 0.0];
        for target in [[0.3, 0.5, 0.0], [0.7, 0.2, 1e-6], [0.1, 0.9, 0.5]] {
            let x = geo.point(target);
            let inv = invert(&geo, x, seed, &opts);
            assert!(
                inv.uvw.iter().all(|u| u.is_finite()) && inv.distance.is_finite(),
                "{seed:?} -> {target:?}: {inv:?}"
            );
            let e = geo.eval_derivs(inv.uvw, 2);
            assert!(
                e.value
                    .iter()
                    .chain(e.d1.iter().flatten())
                    .all(|v| v.is_finite())
            );
        }
    }
}
