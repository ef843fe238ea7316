//! The Model panel's time slider, headless (egui_kittest on wgpu, as `window.rs`): absent for
//! a one-level model, present for a two-level IFEM result written here
//! (`isovox-core/tests/support/two_level_ifem.rs`); moving it loads the other level in the
//! background with the colour range kept, "fit to all levels" fixes it to the union of the
//! levels' ranges, and a level that fails to load keeps the model.
#![allow(clippy::unwrap_used)]

#[path = "../../isovox-core/tests/support/two_level_ifem.rs"]
mod two_level_ifem;

mod common;

use common::*;
use egui_kittest::kittest::Queryable;
use isovox_app::IsovoxApp;
use isovox_core::scene::ModelSource;
use two_level_ifem::{FIELD, LEVEL_0_RANGE, LEVEL_1_RANGE};

fn harness() -> egui_kittest::Harness<'static, IsovoxApp> {
    harness_at(0.25)
}

fn close(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-9
}

fn shown_level(app: &IsovoxApp) -> Option<usize> {
    match &app.doc.scene.model {
        ModelSource::File { level, .. } => *level,
        ModelSource::Builtin { .. } => None,
    }
}

#[test]
fn the_time_slider_shows_for_a_multi_level_result_and_loads_the_other_level() {
    if !have_gpu() {
        return;
    }
    let mut h = harness();
    assert!(!h.state().series.is_series(), "the default scene");
    assert!(h.query_by_label("time level").is_none());
    let file = two_level_ifem::write("app-levels");
    h.state_mut().open_path(file.clone(), Some(FIELD.into()));
    settle(&mut h);
    assert_eq!(h.state().series.levels, [0, 1]);
    h.get_by_label("time level");
    h.get_by_label_contains("level 0 (1 of 2)");
    let generation = h.state().doc.model.generation;
    let before = h.state_mut().view_pixels().unwrap();
    assert!(close(h.state().doc.tf.range, LEVEL_0_RANGE));

    h.get_by_label("time level").set_value_accesskit(1.0);
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.messages.error, None);
    assert_eq!((app.series.shown, shown_level(app)), (1, Some(1)));
    assert!(app.doc.model.generation > generation, "a new model");
    let range = app.doc.model.model.field_range().unwrap();
    assert!(close(range, LEVEL_1_RANGE), "{range:?}");
    assert!(
        close(app.doc.tf.range, LEVEL_0_RANGE),
        "the colour range is kept"
    );
    let shown = app.view.shown.as_ref().unwrap();
    assert_eq!(shown.request.model.generation, app.doc.model.generation);
    h.get_by_label_contains("level 1 (2 of 2)");
    let after = h.state_mut().view_pixels().unwrap();
    let differ = before
        .pixels
        .iter()
        .zip(&after.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(differ > 100, "{differ} pixels changed with the level");

    // Off, the range refits to the level shown.
    h.get_by_label("fix colour range across levels")
        .click_accesskit();
    settle(&mut h);
    assert!(close(h.state().doc.tf.range, LEVEL_1_RANGE));

    // Fitted to all levels: the union of both ranges, fixed, whichever level shows.
    h.get_by_label("time level").set_value_accesskit(0.0);
    settle(&mut h);
    assert!(close(h.state().doc.tf.range, LEVEL_0_RANGE));
    h.get_by_label("fit to all levels").click_accesskit();
    settle(&mut h);
    let union = (
        LEVEL_0_RANGE.0.min(LEVEL_1_RANGE.0),
        LEVEL_0_RANGE.1.max(LEVEL_1_RANGE.1),
    );
    let app = h.state();
    assert_eq!(app.messages.error, None);
    assert!(close(app.doc.tf.range, union), "{:?}", app.doc.tf.range);
    assert!(app.series.fix_range && shown_level(app) == Some(0));
    h.get_by_label("time level").set_value_accesskit(1.0);
    settle(&mut h);
    assert!(close(h.state().doc.tf.range, union), "kept at level 1");

    // The file is gone: level 0 fails to load, level 1 stays.
    two_level_ifem::remove(&file);
    let generation = h.state().doc.model.generation;
    h.get_by_label("time level").set_value_accesskit(0.0);
    settle(&mut h);
    let app = h.state();
    let err = app.messages.error.clone().unwrap();
    assert!(
        err.contains("cannot load level 0") && err.contains("still showing level 1"),
        "{err}"
    );
    assert_eq!((app.series.shown, app.series.wanted), (1, 1));
    assert_eq!(app.doc.model.generation, generation);
}
