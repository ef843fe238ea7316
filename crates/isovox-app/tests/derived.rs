//! The Model panel's derived fields as the app shows them: the default scene's twisted bar
//! switched to its scaled Jacobian reloads the model showing it, fits the transfer function's
//! range to it, and the saved scene carries `derived`; switching back restores the field.
#![allow(clippy::unwrap_used)]

use isovox_core::derived::DerivedField;
use isovox_core::scene::Scene;

#[test]
fn a_derived_field_shows_refits_the_range_and_round_trips() {
    let mut app = isovox_app::IsovoxApp::new(
        &egui::Context::default(),
        &isovox_app::AppOptions::default(),
        None,
    )
    .unwrap();
    let field_range = app.doc.tf.range;
    let generation = app.doc.model.generation;
    app.show_derived(Some(DerivedField::ScaledJacobian));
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
    assert_eq!(app.doc.model.model.derived, None);
    assert_eq!(app.doc.tf.range, field_range);
}
