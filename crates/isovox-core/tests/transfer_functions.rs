//! Transfer functions of scenes: piecewise-linear evaluation, typed errors when resolving,
//! normalised points over the field or an explicit range, and the presets.
#![allow(clippy::unwrap_used)]

use isovox_core::scene::{
    self, RangeError, TfDomain, TfPoint, TransferFunction, TransferFunctionError,
    TransferFunctionSpec,
};

mod scene_common;

use scene_common::*;

fn tf(points: &[(f64, [f32; 4])]) -> TransferFunction {
    TransferFunction::from_pairs(points).expect("valid")
}

#[test]
fn transfer_function_evaluates_piecewise_linearly() {
    let t = tf(&[
        (1.0, [0.0, 0.0, 0.0, 0.0]),
        (2.0, [1.0, 0.5, 0.0, 0.25]),
        (4.0, [0.0, 1.0, 1.0, 1.0]),
    ]);
    assert_eq!(t.domain(), (1.0, 4.0));
    // At the control points.
    assert_eq!(t.eval(1.0), [0.0, 0.0, 0.0, 0.0]);
    assert_eq!(t.eval(2.0), [1.0, 0.5, 0.0, 0.25]);
    assert_eq!(t.eval(4.0), [0.0, 1.0, 1.0, 1.0]);
    // Between them: linear.
    assert_eq!(t.eval(1.5), [0.5, 0.25, 0.0, 0.125]);
    let m = t.eval(3.0);
    for (got, want) in m.iter().zip([0.5f32, 0.75, 0.5, 0.625]) {
        assert!((got - want).abs() < 1e-7, "{m:?}");
    }
    // Beyond the ends: clamped; NaN: the first colour.
    assert_eq!(t.eval(-10.0), t.eval(1.0));
    assert_eq!(t.eval(10.0), t.eval(4.0));
    assert_eq!(t.eval(f64::NAN), t.eval(1.0));
    // Baking samples the domain evenly, ends included.
    let table = t.bake(7);
    assert_eq!(table.len(), 7);
    assert_eq!(table[0], t.eval(1.0));
    assert_eq!(table[2], t.eval(2.0));
    assert_eq!(table[6], t.eval(4.0));
    assert_eq!(table[1], t.eval(1.5));
    // Equal values make a right-continuous step.
    let s = tf(&[
        (0.0, [0.0; 4]),
        (0.5, [0.0; 4]),
        (0.5, [1.0; 4]),
        (1.0, [1.0; 4]),
    ]);
    assert_eq!(s.eval(0.4999), [0.0; 4]);
    assert_eq!(s.eval(0.5), [1.0; 4]);
    // Invalid tables are refused, each with its reason.
    let p = |value: f64, c: f32| TfPoint {
        value,
        rgba: [c; 4],
    };
    let refused = |points: Vec<TfPoint>| TransferFunction::new(points).unwrap_err();
    for (e, expected, message) in [
        (
            refused(vec![p(0.0, 0.0)]),
            TransferFunctionError::TooFewPoints(1),
            "needs at least 2 points, got 1",
        ),
        (
            refused(vec![p(0.0, 0.0), p(f64::NAN, 0.0)]),
            TransferFunctionError::NonFiniteValue {
                index: 1,
                value: f64::NAN,
            },
            "point 1: value NaN is not finite",
        ),
        (
            refused(vec![p(1.0, 0.0), p(0.0, 0.0)]),
            TransferFunctionError::Unsorted {
                index: 1,
                value: 0.0,
                previous: 1.0,
            },
            "point 1: value 0 is below the previous 1",
        ),
        (
            refused(vec![p(0.0, 2.0), p(1.0, 0.0)]),
            TransferFunctionError::ChannelOutOfRange {
                index: 0,
                channel: 2.0,
            },
            "point 0: channel 2 is outside [0, 1]",
        ),
        (
            refused(vec![p(0.5, 0.0), p(0.5, 0.0)]),
            TransferFunctionError::EmptySpan { lo: 0.5, hi: 0.5 },
            "the values span nothing (0.5 .. 0.5)",
        ),
    ] {
        assert_eq!(e.to_string(), message);
        // NaN != NaN: compare the variant by its message for that one.
        if !matches!(expected, TransferFunctionError::NonFiniteValue { .. }) {
            assert_eq!(e, expected);
        }
    }
}

#[test]
fn resolving_fails_with_a_typed_error() {
    let unknown = TransferFunctionSpec::Preset {
        name: "nope".into(),
        range: None,
    };
    let e = unknown.resolve(None).unwrap_err();
    assert_eq!(
        e,
        TransferFunctionError::UnknownPreset {
            name: "nope".into()
        }
    );
    assert_eq!(e.to_string(), "unknown transfer-function preset");
    let e = TransferFunctionSpec::default()
        .resolve(Some((2.0, 1.0)))
        .unwrap_err();
    assert_eq!(
        e,
        TransferFunctionError::Range(RangeError::Reversed { lo: 2.0, hi: 1.0 })
    );
    assert_eq!(
        e.to_string(),
        "the value range [2, 1] is reversed (lo > hi)"
    );
    assert_eq!(
        scene::widen_range(f64::INFINITY, 1.0),
        Err(RangeError::NotFinite {
            lo: f64::INFINITY,
            hi: 1.0
        })
    );
    assert_eq!(
        scene::widen_range(f64::INFINITY, 1.0)
            .unwrap_err()
            .to_string(),
        "the value range [inf, 1] is not finite"
    );
}

#[test]
fn normalized_points_map_onto_the_field_or_explicit_range() {
    let points = vec![
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.25, 1.0, 0.0, 0.0, 0.5],
        [1.0, 1.0, 1.0, 1.0, 1.0],
    ];
    let spec = TransferFunctionSpec::Points {
        points: points.clone(),
        domain: TfDomain::Normalized,
        range: None,
    };
    let t = spec.resolve(Some((10.0, 30.0))).expect("resolves");
    assert_eq!(t.domain(), (10.0, 30.0));
    assert_eq!(t.eval(15.0), [1.0, 0.0, 0.0, 0.5]);
    let explicit = TransferFunctionSpec::Points {
        points,
        domain: TfDomain::Normalized,
        range: Some([-1.0, 1.0]),
    };
    assert_eq!(
        explicit
            .resolve(Some((10.0, 30.0)))
            .expect("resolves")
            .domain(),
        (-1.0, 1.0)
    );
    // A constant field still gives a usable function, widened upwards (as ParaView does): the
    // field shows the function's low end.
    let constant = spec.resolve(Some((5.0, 5.0))).expect("resolves");
    let (lo, hi) = constant.domain();
    assert!(lo == 5.0 && (hi - 5.00005).abs() < 1e-12, "{lo} {hi}");
    assert_eq!(constant.eval(5.0), [0.0, 0.0, 0.0, 0.0]);
    assert_eq!(spec.resolve(None).expect("resolves").domain(), (0.0, 1.0));
    let field = TransferFunctionSpec::Points {
        points: vec![[100.0, 0.0, 0.0, 0.0, 0.0], [200.0, 1.0, 1.0, 1.0, 1.0]],
        domain: TfDomain::Field,
        range: None,
    };
    assert_eq!(
        field.resolve(Some((0.0, 1.0))).expect("resolves").domain(),
        (100.0, 200.0)
    );
}

#[test]
fn presets_are_valid() {
    assert!(scene::preset_names().len() >= 5);
    for &name in scene::preset_names() {
        let spec = TransferFunctionSpec::Preset {
            name: name.into(),
            range: None,
        };
        let text = variant(
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            &format!("preset = \"{name}\""),
        );
        let s = parse(&text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.transfer_function, spec);
        let t = spec
            .resolve(Some((0.0, 1.0)))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(t.domain(), (0.0, 1.0), "{name} spans the normalized range");
        let points = scene::preset(name).expect("preset");
        assert!(
            points.windows(2).all(|w| w[0][0] <= w[1][0]),
            "{name} sorted"
        );
    }
    assert!(scene::preset("nope").is_none());
}

#[test]
fn thesis_presets_have_their_character() {
    let bake = |name: &str| {
        TransferFunctionSpec::Preset {
            name: name.into(),
            range: None,
        }
        .resolve(Some((0.0, 1.0)))
        .expect("resolves")
        .bake(2001)
    };
    // Case A/B: highly transparent for most values, with sharp transitions into opaque bands.
    let a = bake("case_a_sparse");
    let transparent = a.iter().filter(|c| c[3] < 0.1).count() as f64 / a.len() as f64;
    assert!(transparent > 0.85, "{transparent}");
    let steepest = a
        .windows(2)
        .map(|w| (w[1][3] - w[0][3]).abs() * 2000.0)
        .fold(0.0, f32::max);
    assert!(steepest > 30.0, "alpha slope {steepest} per unit");
    assert!(a.iter().any(|c| c[3] >= 0.9));
    // Case C: largely opaque and black, colour only in narrow peaks.
    let c = bake("case_c_black_peaks");
    let black = c
        .iter()
        .filter(|x| x[0] == 0.0 && x[1] == 0.0 && x[2] == 0.0 && x[3] >= 0.8)
        .count() as f64
        / c.len() as f64;
    assert!(black > 0.9, "{black}");
    let coloured = c.iter().filter(|x| x[0] + x[1] + x[2] > 0.5).count() as f64 / c.len() as f64;
    assert!(coloured > 0.0 && coloured < 0.05, "{coloured}");
}
