//! Front-to-back compositing (eq. 2.8) and the scalar between two samples, in f64.
//!
//! - Early termination leaves nothing to the background: the sample that carries the opacity to
//!   `early_alpha` takes all the transparency left, so a stopped ray has opacity 1 and, through
//!   a constant colour, exactly that colour at every step, however far its last step would
//!   overshoot.
//! - `cubic_hermite` reproduces cubics exactly and linear data as linear interpolation does.
#![allow(clippy::unwrap_used)]

use isovox_core::raycast::{Accum, cubic_hermite};
use isovox_core::scene::{TfPoint, TransferFunction};

/// Composites a constant colour in steps of `ds` until the ray stops (or 10^5 steps).
fn opaque_ray(ds: f64, limit: f64) -> (Accum, usize) {
    let c = [0.25f32, 0.5, 1.0, 0.8];
    let mut acc = Accum::new(limit);
    let mut n = 0;
    while acc.alpha < limit && n < 100_000 {
        acc.add(c, None, ds, 0.008);
        n += 1;
    }
    (acc, n)
}

#[test]
fn early_termination_stops_at_its_opacity_at_every_step() {
    for limit in [0.99, 0.5, 0.999] {
        let mut first = None;
        for ds in [0.008, 0.0037, 0.001, 0.00013] {
            let (acc, n) = opaque_ray(ds, limit);
            // Opaque: not 1 minus the last step's overshoot (0.8 opacity per 0.008).
            assert_eq!(acc.alpha, 1.0, "ds {ds}: alpha {}", acc.alpha);
            assert!(n < 100_000);
            // A constant colour: the weights sum to 1.
            for (k, c) in [0.25, 0.5, 1.0].into_iter().enumerate() {
                assert!((acc.rgb[k] - c).abs() < 1e-12, "ds {ds}: {:?}", acc.rgb);
            }
            // It stopped at the first sample that reached the limit.
            let before = 1.0 - 0.2f64.powf((n - 1) as f64 * ds / 0.008);
            assert!(
                before < limit,
                "ds {ds}: {n} samples, {before} before the last"
            );
            let f = *first.get_or_insert(acc);
            assert!((acc.rgb[2] - f.rgb[2]).abs() < 1e-12);
        }
    }
    // A limit of 1 stops only at an opaque sample: the opacity approaches 1 from below.
    let mut acc = Accum::new(1.0);
    for _ in 0..10 {
        acc.add([1.0, 1.0, 1.0, 0.8], None, 0.008, 0.008);
    }
    assert!(acc.alpha < 1.0 && acc.alpha > 0.9999);
}

#[test]
fn the_interval_after_the_stop_adds_nothing() {
    let tf = TransferFunction::new(vec![
        TfPoint {
            value: 0.0,
            rgba: [1.0, 0.0, 0.0, 0.9],
        },
        TfPoint {
            value: 1.0,
            rgba: [0.0, 0.0, 1.0, 0.9],
        },
    ])
    .unwrap();
    let mut acc = Accum::new(0.99);
    acc.add_interval(&tf, 0.0, 0.5, None, None, 0.1, 20, 0.0, 0.008);
    assert_eq!(acc.alpha, 1.0);
    let stopped = acc;
    acc.add_interval(
        &tf,
        0.5,
        1.0,
        Some([3.0, -2.0]),
        None,
        0.1,
        20,
        tf.feature_size(),
        0.008,
    );
    assert_eq!(acc, stopped);
}

#[test]
fn cubic_hermite_is_exact_for_cubics_and_linear_for_lines() {
    // s(t) = 1 + 2t - 3t^2 + 0.5t^3 on [t0, t0 + len].
    let s = |t: f64| 1.0 + 2.0 * t - 3.0 * t * t + 0.5 * t * t * t;
    let ds = |t: f64| 2.0 - 6.0 * t + 1.5 * t * t;
    let (t0, len) = (0.3, 0.7);
    for i in 0..=20 {
        let f = i as f64 / 20.0;
        let h = cubic_hermite(s(t0), s(t0 + len), len * ds(t0), len * ds(t0 + len), f);
        assert!((h - s(t0 + f * len)).abs() < 1e-12, "f {f}: {h}");
        // A line, with its slope at both ends: the linear interpolant.
        let l = cubic_hermite(2.0, 5.0, 3.0, 3.0, f);
        assert!((l - (2.0 + 3.0 * f)).abs() < 1e-12);
    }
    // The ends are the samples' values.
    assert_eq!(cubic_hermite(0.2, 0.9, 10.0, -7.0, 0.0), 0.2);
    assert_eq!(cubic_hermite(0.2, 0.9, 10.0, -7.0, 1.0), 0.9);
}

#[test]
fn adaptive_sub_steps_add_where_the_scalar_moves_fast_and_never_remove() {
    use isovox_core::raycast::{ADAPTIVE_MAX_STEPS, sub_steps};
    // Fixed: n + 1 whatever the scalar does.
    assert_eq!(sub_steps(0.0, 5.0, 0.0, 0.0, 20, 0.0), 21);
    // Adaptive with a sub-step of 0.01: never fewer than the fixed count...
    assert_eq!(sub_steps(0.3, 0.3, 0.0, 0.0, 20, 0.01), 21);
    assert_eq!(sub_steps(0.3, 0.35, 0.0, 0.0, 20, 0.01), 21);
    // ... more where the scalar (or a Hermite end slope) moves by more than 21 sub-steps.
    assert_eq!(sub_steps(0.0, 0.5, 0.0, 0.0, 20, 0.01), 50);
    assert_eq!(sub_steps(0.0, 0.1, 0.0, -0.9, 20, 0.01), 90);
    assert_eq!(sub_steps(0.0, 1e9, 0.0, 0.0, 20, 0.01), ADAPTIVE_MAX_STEPS);
    // A non-finite scalar falls back to the fixed count.
    assert_eq!(sub_steps(0.0, f64::NAN, 0.0, 0.0, 20, 0.01), 21);
    assert_eq!(
        sub_steps(0.0, f64::INFINITY, 0.0, 0.0, 20, 0.01),
        ADAPTIVE_MAX_STEPS
    );
}

#[test]
fn the_feature_size_is_the_narrowest_piece_over_sixteen() {
    let p = |value: f64| TfPoint {
        value,
        rgba: [0.0, 0.0, 0.0, 0.5],
    };
    // Pieces 0.3, 0.05, 0 (a step: no width), 0.65.
    let tf = TransferFunction::new(vec![p(0.0), p(0.3), p(0.35), p(0.35), p(1.0)]).unwrap();
    assert!((tf.feature_size() - 0.05 / 16.0).abs() < 1e-15);
    let two = TransferFunction::new(vec![p(2.0), p(6.0)]).unwrap();
    assert_eq!(two.feature_size(), 4.0 / 16.0);
}
