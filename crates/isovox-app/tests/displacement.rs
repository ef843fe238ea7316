//! The Model panel's displacement as the app applies it: a vector field of an IFEM result at a
//! scale reloads the model deformed, the saved scene carries it, and one that folds the
//! geometry keeps the shown model with the error.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox_core::deform::VectorFields;
use isovox_core::scene::{ModelSource, Scene};

#[test]
fn a_displacement_applies_round_trips_and_a_fold_keeps_the_model() {
    let Some(data) = shared_data() else { return };
    let mut app = headless_app();
    app.open_path(data.join("ifem__Field3D-1P.hdf5"), Some("p-rec".into()));
    assert_eq!(app.messages.error, None);
    assert_eq!(app.displacement.fields, ["u"]);
    let undeformed = app.doc.model.model.bbox();
    app.choose_displacement(Some(VectorFields::Named("u".into())));
    // |u| <= 0.8165 on the unit cube (diagonal 1.732): 0.5 * 1.732 / 0.8165 = 1.06, up to 2.
    assert_eq!(app.displacement.max_scale, 2.0);
    app.displacement.scale = 0.5;
    let generation = app.doc.model.generation;
    app.apply_displacement();
    app.wait_idle();
    assert_eq!(app.messages.error, None);
    assert!(app.doc.model.generation > generation);
    let deformed = app.doc.model.model.bbox();
    assert!(deformed.max.x > undeformed.max.x + 0.1, "{deformed:?}");
    // The saved scene reproduces the shape.
    let text = app.current_scene().to_toml();
    assert!(
        text.contains("displacement = \"u\"") && text.contains("displacement_scale = 0.5"),
        "{text}"
    );
    let scene = Scene::from_str(&text, "/elsewhere/s.toml").unwrap();
    assert_eq!(scene.load_model().unwrap().model.bbox(), deformed);
    // At 1.5 u folds the cube (det J < 0 near the corner (1, 1, 1)): the model stays.
    let generation = app.doc.model.generation;
    app.displacement.scale = 1.5;
    app.apply_displacement();
    app.wait_idle();
    let err = app.messages.error.clone().expect("an error");
    assert!(
        err.contains("the displacement 'u' at scale 1.5 folds the geometry"),
        "{err}"
    );
    assert_eq!(app.doc.model.generation, generation);
    assert_eq!(app.displacement.scale, 0.5, "the controls show the model");
    // None: the undeformed shape again.
    app.choose_displacement(None);
    app.apply_displacement();
    app.wait_idle();
    assert_eq!(app.doc.model.model.bbox(), undeformed);
    assert!(matches!(
        &app.doc.scene.model,
        ModelSource::File {
            displacement: None,
            ..
        }
    ));
}
