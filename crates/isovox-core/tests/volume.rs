//! Properties of the spline core that do not need an oracle file: rational derivatives against
//! central differences, faces against the volume, element and control-point bounds containing the
//! volume, an outside point on a rational block, the refined frustum stop, and the Bezier form
//! the GPU evaluates against the B-spline.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::inversion::{
    InversionOptions, InversionStatus, SeedGrid, invert, invert_seeded, refine,
};
use isovox_core::volume::d2_index;
use isovox_core::{Face, KnotVector, SplineVolume};

/// A quarter annulus r in [1, 2], z in [0, 1], exact circle (weights 1, 1/sqrt2, 1), with a
/// non-unit domain in u to check that nothing assumes [0, 1].
fn quarter_annulus() -> SplineVolume {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let ku = KnotVector::new(vec![0.0, 0.0, 0.0, 2.0, 2.0, 2.0], 3).unwrap();
    let kv = KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap();
    let kw = KnotVector::new(vec![-1.0, -1.0, 0.0, 1.0, 1.0], 2).unwrap();
    let mut coefs = Vec::new();
    let mut weights = Vec::new();
    for k in 0..3 {
        for j in 0..2 {
            let r = 1.0 + j as f64;
            let z = k as f64 * 0.5;
            for (x, y, w) in [(r, 0.0, 1.0), (r, r, s), (0.0, r, 1.0)] {
                coefs.extend([x, y, z]);
                weights.push(w);
            }
        }
    }
    SplineVolume::new([ku, kv, kw], 3, coefs, Some(weights)).unwrap()
}

#[test]
fn rational_volume_is_an_exact_annulus() {
    let v = quarter_annulus();
    for a in 0..=8 {
        for b in 0..=4 {
            let p = v.point([2.0 * a as f64 / 8.0, b as f64 / 4.0, 0.3]);
            let r = (p.x * p.x + p.y * p.y).sqrt();
            assert!((r - (1.0 + b as f64 / 4.0)).abs() < 1e-14, "r = {r}");
        }
    }
}

#[test]
fn rational_derivatives_match_central_differences() {
    let v = quarter_annulus();
    let h = 1e-5;
    for &uvw in &[[0.3, 0.2, -0.4], [1.7, 0.9, 0.5], [1.0, 0.5, 0.0]] {
        let e = v.eval_derivs(uvw, 2);
        for a in 0..3 {
            let mut up = uvw;
            let mut dn = uvw;
            up[a] += h;
            dn[a] -= h;
            let (eu, ed) = (v.eval_derivs(up, 1), v.eval_derivs(dn, 1));
            for c in 0..3 {
                let fd = (eu.value[c] - ed.value[c]) / (2.0 * h);
                assert!(
                    (fd - e.d1[a][c]).abs() < 1e-8,
                    "d1[{a}][{c}] {} vs fd {fd} at {uvw:?}",
                    e.d1[a][c]
                );
                for b in 0..3 {
                    let fd2 = (eu.d1[b][c] - ed.d1[b][c]) / (2.0 * h);
                    let an = e.d2[d2_index(a, b)][c];
                    assert!(
                        (fd2 - an).abs() < 1e-6,
                        "d2[{a}{b}][{c}] {an} vs fd {fd2} at {uvw:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn faces_coincide_with_the_volume() {
    let v = quarter_annulus();
    let dom = v.domain();
    for face in Face::ALL {
        let s = v.face(face);
        let [fa, fb] = face.free_axes();
        for i in 0..=5 {
            for j in 0..=5 {
                let st = [
                    dom[fa].0 + (dom[fa].1 - dom[fa].0) * i as f64 / 5.0,
                    dom[fb].0 + (dom[fb].1 - dom[fb].0) * j as f64 / 5.0,
                ];
                let mut uvw = [0.0; 3];
                uvw[face.axis()] = if face.is_max() {
                    dom[face.axis()].1
                } else {
                    dom[face.axis()].0
                };
                uvw[fa] = st[0];
                uvw[fb] = st[1];
                let (p, jac) = v.point_jacobian(uvw);
                let e = s.eval(st);
                assert!((e.point - p).length() < 1e-13, "{face:?} at {st:?}");
                assert!(
                    (e.ds - jac.col(fa)).length() < 1e-12 && (e.dt - jac.col(fb)).length() < 1e-12
                );
            }
        }
    }
}

#[test]
fn element_and_control_bounds_contain_the_volume() {
    let v = quarter_annulus();
    let bbox = v.bbox();
    let elements = v.elements();
    assert_eq!(
        elements.len(),
        2,
        "one u element, one v element, two w elements"
    );
    for el in &elements {
        for a in 0..=4 {
            for b in 0..=4 {
                for c in 0..=4 {
                    let f = |d: usize, t: usize| {
                        el.param[d].0 + (el.param[d].1 - el.param[d].0) * t as f64 / 4.0
                    };
                    let p = v.point([f(0, a), f(1, b), f(2, c)]);
                    assert!(
                        el.bbox.expanded(1e-12).contains(p) && bbox.expanded(1e-12).contains(p)
                    );
                }
            }
        }
    }
}

#[test]
fn outside_points_of_a_rational_block_stay_outside() {
    let v = quarter_annulus();
    let opts = InversionOptions::tight(v.bbox().diagonal());
    let seeds = SeedGrid::new(&v);
    // Inside the hole, beyond the outer radius, below and above.
    for x in [
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::new(1.6, 1.6, 0.5),
        DVec3::new(1.2, 0.5, -0.1),
        DVec3::new(1.2, 0.5, 1.2),
    ] {
        let inv = invert_seeded(&v, &seeds, x, None, &opts, 8);
        assert_ne!(
            inv.status,
            InversionStatus::Inside,
            "{x} reported inside: {inv:?}"
        );
        assert!(inv.distance > 0.05);
    }
    // And inside points are found.
    for uvw in [[0.1, 0.1, -0.9], [1.9, 0.5, 0.9], [1.0, 0.99, 0.0]] {
        let x = v.point(uvw);
        let inv = invert_seeded(&v, &seeds, x, None, &opts, 8);
        assert_eq!(inv.status, InversionStatus::Inside);
        assert!((v.point(inv.uvw) - x).length() <= opts.tol);
    }
}

#[test]
fn bad_volumes_are_rejected() {
    let k = || KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap();
    let pts = vec![0.0; 8 * 3];
    assert!(SplineVolume::new([k(), k(), k()], 3, pts.clone(), None).is_ok());
    assert!(SplineVolume::new([k(), k(), k()], 3, vec![0.0; 23], None).is_err());
    let mut nan = pts.clone();
    nan[5] = f64::NAN;
    let e = SplineVolume::new([k(), k(), k()], 3, nan, None).unwrap_err();
    assert!(e.to_string().contains("control point 1"), "{e}");
    let e = SplineVolume::new(
        [k(), k(), k()],
        3,
        pts.clone(),
        Some(vec![1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
    )
    .unwrap_err();
    assert!(e.to_string().contains("weight of control point 2"), "{e}");
    assert!(SplineVolume::new([k(), k(), k()], 3, pts, Some(vec![-1.0; 8])).is_err());
}

/// A sample Newton stopped at a loose tolerance (the pixel frustum: up to its radius from the
/// point) and then refined by one unchecked step with the Jacobian it has lands quadratically
/// closer, and the seed it predicts for a point a step further on lies quadratically close to
/// that point: on the twisted bar, the rational annulus and the collapsed cylinder, from seeds
/// 3% of the domain away, every refined parameter maps to within 5% of the stopped distance of
/// the point, every predicted seed within 10% of the step (Newton's quadratic convergence bounds
/// both: the frustum radius is 1e-2 of the model size, the step about 2e-2; measured: refined at
/// most 5.3e-5 of the size, predicted at most 2.6e-3 of the size).
#[test]
fn a_refined_frustum_stop_lands_quadratically_closer_and_predicts_the_next_seed() {
    for name in ["twisted_bar", "rational_annulus", "collapsed_cylinder"] {
        let model = isovox_core::builtin::by_name(name).unwrap();
        let vol = &model.blocks[0].geometry;
        let dom = vol.domain();
        let radius = 1e-2 * model.size();
        let opts = InversionOptions {
            max_iters: 8,
            tol: radius,
            max_halvings: 4,
            stop_at_stationary: true,
        };
        let (mut stopped_far, mut worst, mut worst_ahead) = (0, 0.0f64, 0.0f64);
        for k in 0..400 {
            // Quasi-random targets inside the domain, seeds 3% of the domain away.
            let f = |m: f64| ((k as f64 + 0.5) * m).fract();
            let at = |d: usize, t: f64| dom[d].0 + (dom[d].1 - dom[d].0) * (0.05 + 0.9 * t);
            let u = [
                at(0, f(0.618_034)),
                at(1, f(0.414_214)),
                at(2, f(0.732_051)),
            ];
            let off = |d: usize, t: f64| u[d] + t * (dom[d].1 - dom[d].0);
            let seed = [0, 1, 2].map(|d| off(d, 0.03));
            let x = vol.point(u);
            // The next point: inside the domain, about 2% of the model size away.
            let next = vol.point([off(0, -0.02), off(1, 0.015), off(2, -0.02)]);
            let inv = invert(vol, x, seed, &opts);
            assert_eq!(inv.status, InversionStatus::Inside, "{name}: target {u:?}");
            let (r, predicted) = refine(vol, x, next - x, &inv);
            let ahead = (vol.point(predicted) - next).length();
            assert!(
                ahead <= 0.1 * (next - x).length(),
                "{name}: target {u:?}: the seed predicted {ahead:.3e} from a point {:.3e} away",
                (next - x).length()
            );
            worst_ahead = worst_ahead.max(ahead / model.size());
            if inv.distance < 0.1 * radius {
                continue;
            }
            stopped_far += 1;
            let refined = (vol.point(r) - x).length();
            assert!(
                refined <= 0.05 * inv.distance,
                "{name}: target {u:?}: stopped {:.3e} from the point, refined {refined:.3e}",
                inv.distance
            );
            worst = worst.max(refined / model.size());
        }
        eprintln!(
            "{name}: {stopped_far} of 400 stopped beyond radius/10; worst refined {worst:.2e}, predicted {worst_ahead:.2e} of the size"
        );
        assert!(
            stopped_far > 20,
            "{name}: only {stopped_far} samples test the refinement"
        );
    }
}

/// The Bezier form the GPU evaluates (`BezierVolume`, native and elevated by one and by two per
/// direction) is every built-in model's geometry and field: value within 1e-12 of the size (of
/// the field's range), first derivatives within 1e-9 relative, at quasi-random parameters, at the
/// element boundaries (where the element lookup switches) and at the domain's corners.
#[test]
fn the_bezier_form_of_every_volume_evaluates_the_spline() {
    use isovox_core::bezier::BezierVolume;
    for &name in isovox_core::builtin::names() {
        let model = isovox_core::builtin::by_name(name).unwrap();
        let (mut worst_value, mut worst_deriv, mut points) = (0.0f64, 0.0f64, 0usize);
        for block in &model.blocks {
            for vol in std::iter::once(&block.geometry).chain(block.field.as_ref()) {
                let native = BezierVolume::new(vol);
                let o = vol.orders();
                assert_eq!(
                    native.elements(),
                    [0, 1, 2].map(|d| vol.knots()[d].elements().len()),
                    "{name}"
                );
                let scale = (0..vol.num_ctrl())
                    .flat_map(|i| vol.control_value(i).to_vec())
                    .fold(0.0f64, |m, c| m.max(c.abs()))
                    .max(1e-300);
                let dom = vol.domain();
                let breaks = [0, 1, 2].map(|d| vol.knots()[d].breakpoints());
                let mut params: Vec<[f64; 3]> = (0..40)
                    .map(|k| {
                        let f = |m: f64| ((k as f64 + 0.5) * m).fract();
                        let t = [f(0.618_034), f(0.414_214), f(0.732_051)];
                        [0, 1, 2].map(|d| dom[d].0 + (dom[d].1 - dom[d].0) * t[d])
                    })
                    .collect();
                params.push([f64::NAN, dom[1].1, f64::NAN]);
                for k in 0..8 {
                    params
                        .push([0, 1, 2].map(|d| if k >> d & 1 == 1 { dom[d].1 } else { dom[d].0 }));
                }
                for (k, u) in params.clone().into_iter().enumerate() {
                    let mut on = u;
                    let d = k % 3;
                    on[d] = breaks[d][k % breaks[d].len()];
                    params.push(on);
                }
                for form in [
                    native.clone(),
                    native.elevated([o[0] + 1, o[1] + 1, o[2] + 1]),
                    native.elevated([o[0] + 2, o[1], o[2] + 1]),
                ] {
                    for &u in &params {
                        let exact = vol.eval_derivs(u, 1);
                        let got = form.eval_d1(u);
                        for c in 0..form.dim {
                            worst_value =
                                worst_value.max((got.value[c] - exact.value[c]).abs() / scale);
                            for q in 0..3 {
                                let s = exact.d1[q].iter().fold(scale, |m, x| m.max(x.abs()));
                                worst_deriv =
                                    worst_deriv.max((got.d1[q][c] - exact.d1[q][c]).abs() / s);
                            }
                        }
                        points += 1;
                    }
                }
            }
        }
        eprintln!(
            "{name}: {points} evaluations, value error {worst_value:.1e}, derivative {worst_deriv:.1e}"
        );
        assert!(worst_value <= 1e-12, "{name}: value error {worst_value:e}");
        assert!(
            worst_deriv <= 1e-9,
            "{name}: derivative error {worst_deriv:e}"
        );
    }
}

/// Stopping at stationary points (`InversionOptions::stop_at_stationary`) ends only runs that would not have converged:
/// at points spread over the bounding box of every block of every built-in model (inside and
/// outside it), from every element centre whose bound holds the point (the voxelizer's
/// candidates), a run that ends inside ends there with the same parameter, bit for bit, as
/// without the rule, none that ended inside is lost, no run takes more iterations, and over all
/// models the rule saves at least a tenth of them (measured: 19%; the runs from seeds that end
/// inside dominate).
#[test]
fn stopping_at_stationary_points_ends_outside_points_early_and_changes_no_inside_one() {
    let (mut total, mut total_without, mut inside) = (0u64, 0u64, 0usize);
    for &name in isovox_core::builtin::names() {
        let model = isovox_core::builtin::by_name(name).unwrap();
        let with = InversionOptions {
            max_iters: 20,
            tol: 1e-7 * model.size(),
            max_halvings: 4,
            stop_at_stationary: true,
        };
        let without = InversionOptions {
            stop_at_stationary: false,
            ..with
        };
        for block in &model.blocks {
            let g = &block.geometry;
            let b = g.bbox();
            let elements = g.elements();
            let n = 9;
            for k in 0..n * n * n {
                let f = |i: usize| (i as f64 + 0.5) / n as f64;
                let x =
                    b.min + (b.max - b.min) * DVec3::new(f(k % n), f(k / n % n), f(k / (n * n)));
                for e in &elements {
                    if !e.bbox.contains(x) {
                        continue;
                    }
                    let seed = e.param.map(|(lo, hi)| 0.5 * (lo + hi));
                    let a = invert(g, x, seed, &with);
                    let c = invert(g, x, seed, &without);
                    assert!(a.iterations <= c.iterations, "{name}: {x}");
                    assert_eq!(
                        a.status == InversionStatus::Inside,
                        c.status == InversionStatus::Inside,
                        "{name}: {x} from {seed:?}"
                    );
                    if a.status == InversionStatus::Inside {
                        assert_eq!(a.uvw, c.uvw, "{name}: {x} from {seed:?}");
                        inside += 1;
                    }
                    total += a.iterations as u64;
                    total_without += c.iterations as u64;
                }
            }
        }
    }
    let saved = 1.0 - total as f64 / total_without as f64;
    eprintln!(
        "{inside} runs inside; iterations {total_without} -> {total} ({:.0}% saved)",
        100.0 * saved
    );
    assert!(inside > 1000, "{inside}");
    assert!(saved >= 0.1, "only {:.1}% saved", 100.0 * saved);
}
