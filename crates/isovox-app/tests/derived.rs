//! The Model panel's derived fields as the app shows them: the default scene's twisted bar
//! switched to its scaled Jacobian reloads the model showing it (in the background, the shown
//! model kept until then), fits the transfer function's
//! range to it, and the saved scene carries `derived`; switching back restores the field. A
//! vector field opens showing its magnitude, and the choice offers what the model can show.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox_core::derived::DerivedField;
use isovox_core::scene::Scene;

#[test]
fn a_derived_field_shows_refits_the_range_and_round_trips() {
    let mut app = headless_app();
    let field_range = app.doc.tf.range;
    let generation = app.doc.model.generation;
    app.show_derived(Some(DerivedField::ScaledJacobian));
    // Read in the background: the shown model stays until the new one is read.
    assert!(app.is_reloading());
    assert_eq!(app.doc.model.generation, generation);
    app.wait_idle();
    assert!(!app.is_reloading());
    assert_eq!(app.messages.error, None);
    assert!(app.doc.model.generation > generation);
    let d = app.doc.model.model.derived.expect("a derived field");
    assert_eq!(d.field, DerivedField::ScaledJacobian);
    // The twisted bar's parametrisation is nearly orthogonal: its scaled Jacobian lies in
    // (0.9, 1], and the transfer function's range follows it.
    assert!(0.9 < d.range.0 && d.range.1 <= 1.0, "{:?}", d.range);
    let (lo, hi) = app.doc.tf.range;
    assert!(
        lo <= d.range.0 && d.range.1 <= hi && hi - lo < 0.2,
        "{:?}",
        app.doc.tf.range
    );
    let text = app.current_scene().to_toml();
    assert!(text.contains("derived = \"scaled_jacobian\""), "{text}");
    let scene = Scene::from_str(&text, "/elsewhere/s.toml").unwrap();
    assert_eq!(scene.load_model().unwrap().model.derived, Some(d));
    app.show_derived(None);
    app.wait_idle();
    assert_eq!(app.doc.model.model.derived, None);
    assert_eq!(app.doc.tf.range, field_range);
}

#[test]
fn a_vector_field_opens_as_its_magnitude_and_offers_what_it_can_show() {
    let Some(data) = shared_data() else { return };
    let mut app = headless_app();
    app.open_path(data.join("ifem__Field3D-1P.hdf5"), Some("u".into()));
    assert_eq!(app.messages.error, None);
    let model = &app.doc.model.model;
    assert_eq!(
        model.derived.map(|d| d.field),
        Some(DerivedField::Magnitude)
    );
    assert_eq!(model.shown_name().as_deref(), Some("|u|"));
    // |u| on the unit cube: 0 at the origin's faces, sqrt(6) / 3 at the corner (1, 1, 1).
    let (lo, hi) = app.doc.tf.range;
    assert!(
        lo.abs() < 1e-9 && (hi - 6f64.sqrt() / 3.0).abs() < 1e-6,
        "{lo} {hi}"
    );
    // No scalar field: no gradient magnitude to offer, the geometry's fields and |u| are.
    assert_eq!(
        DerivedField::available(model),
        [
            DerivedField::DetJacobian,
            DerivedField::ScaledJacobian,
            DerivedField::Magnitude
        ]
    );
    app.show_derived(Some(DerivedField::ScaledJacobian));
    app.wait_idle();
    assert_eq!(app.messages.error, None);
    assert_eq!(
        app.doc.model.model.derived.map(|d| d.field),
        Some(DerivedField::ScaledJacobian)
    );
    app.show_derived(Some(DerivedField::Magnitude));
    app.wait_idle();
    assert_eq!(app.doc.tf.range, (lo, hi));
    let text = app.current_scene().to_toml();
    assert!(
        text.contains("field_name = \"u\"") && text.contains("derived = \"magnitude\""),
        "{text}"
    );
}
