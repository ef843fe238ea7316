//! An IFEM result's time levels as a series: a two-level file (written here, see
//! `support/two_level_ifem.rs`) loads at each level, a missing level is an error listing the
//! levels the file has, and a scene's `model.level` and fixed `transfer_function.range`
//! round-trip and hold the colours across levels.
#![allow(clippy::unwrap_used)]

mod scene_common;
#[path = "support/two_level_ifem.rs"]
mod two_level_ifem;

use isovox_core::Model;
use isovox_core::formats::ifem::{field_levels, read_ifem, read_ifem_with_warnings};
use isovox_core::scene::{ModelSource, Scene, TransferFunctionSpec};
use two_level_ifem::{CHANGED_FROM_X, FIELD, LEVEL_0_RANGE, LEVEL_1_OFFSET, LEVEL_1_RANGE};

fn field_at(m: &Model, u: [f64; 3]) -> f64 {
    m.blocks[0].field.as_ref().unwrap().eval_scalar(u)
}

fn assert_range(m: &Model, expected: (f64, f64)) {
    let (lo, hi) = m.field_range().unwrap();
    assert!(
        (lo - expected.0).abs() < 1e-9 && (hi - expected.1).abs() < 1e-9,
        "range ({lo}, {hi}), expected {expected:?}"
    );
}

#[test]
fn the_two_level_file_loads_at_each_level_and_differs_only_where_it_was_changed() {
    let path = two_level_ifem::write("levels-core");
    let levels = field_levels(&path, FIELD);
    let first = read_ifem_with_warnings(&path, FIELD, None, None);
    let l0 = read_ifem(&path, FIELD, Some(0), None);
    let l1 = read_ifem(&path, FIELD, Some(1), None);
    two_level_ifem::remove(&path);
    assert_eq!(levels.unwrap(), vec![0, 1]);
    let (first, warnings) = first.unwrap();
    assert!(
        warnings.iter().any(|w| w.contains("more than once")),
        "{warnings:?}"
    );
    let (l0, l1) = (l0.unwrap(), l1.unwrap());
    assert_eq!(first, l0, "no level: the first");
    assert_eq!(l0.blocks[0].geometry, l1.blocks[0].geometry, "one basis");
    assert_range(&l0, LEVEL_0_RANGE);
    assert_range(&l1, LEVEL_1_RANGE);
    for u in [0.0, 0.1, 0.3, 0.45, CHANGED_FROM_X] {
        for vw in [0.0, 0.3, 1.0] {
            let p = [u, vw, 1.0 - vw];
            assert_eq!(field_at(&l0, p), field_at(&l1, p), "unchanged at {p:?}");
        }
    }
    // Beyond 7/8 every basis function is a changed one.
    for u in [0.9, 1.0] {
        let p = [u, 0.5, 0.5];
        let d = field_at(&l1, p) - field_at(&l0, p);
        assert!((d - LEVEL_1_OFFSET).abs() < 1e-12, "{d} at {p:?}");
    }
    let d = field_at(&l1, [0.55, 0.5, 0.5]) - field_at(&l0, [0.55, 0.5, 0.5]);
    assert!(d > 0.0 && d < LEVEL_1_OFFSET, "partly changed: {d}");
}

#[test]
fn a_missing_level_is_an_error_listing_the_levels() {
    let path = two_level_ifem::write("levels-missing");
    let direct = read_ifem(&path, FIELD, Some(5), None);
    let scene = Scene::from_str(
        &format!(
            "[model]\npath = {:?}\nfield_name = \"s\"\nlevel = 7\n[camera]\neye = [3.0, 2.0, 1.0]\n",
            path.display().to_string()
        ),
        "/scenes/levels.toml",
    )
    .unwrap();
    let through_scene = scene.load_model();
    let no_field = field_levels(&path, "p");
    two_level_ifem::remove(&path);
    let e = direct.unwrap_err().to_string();
    assert!(
        e.contains("two_levels.hdf5")
            && e.contains("'/5'")
            && e.contains("level 5 does not exist; the file has levels 0, 1"),
        "{e}"
    );
    let e = through_scene.unwrap_err().to_string();
    assert!(
        e.contains("level 7 does not exist; the file has levels 0, 1"),
        "{e}"
    );
    let e = no_field.unwrap_err().to_string();
    assert!(
        e.contains("field 'p' not found") && e.contains("'s' (level 1"),
        "{e}"
    );
}

#[test]
fn a_scene_level_and_fixed_range_round_trip_and_fix_the_colours() {
    let path = two_level_ifem::write("levels-scene");
    let text = format!(
        "[model]\npath = {:?}\nfield_name = \"s\"\nlevel = 1\n[camera]\neye = [3.0, 2.0, 1.0]\n\
         [transfer_function]\npreset = \"rainbow\"\nrange = [0.0, 3.75]\n",
        path.display().to_string()
    );
    let scene = Scene::from_str(&text, "/scenes/levels.toml").unwrap();
    let model = scene.load_model().map(|l| l.model);
    let mut at_0 = scene.clone();
    if let ModelSource::File { level, .. } = &mut at_0.model {
        *level = Some(0);
    }
    let model_0 = at_0.load_model().map(|l| l.model);
    two_level_ifem::remove(&path);
    match &scene.model {
        ModelSource::File { level, .. } => assert_eq!(*level, Some(1)),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        scene.transfer_function,
        TransferFunctionSpec::Preset {
            name: "rainbow".into(),
            range: Some([0.0, 3.75])
        }
    );
    let again = Scene::from_str(&scene.to_toml(), "/scenes/levels.toml").unwrap();
    assert_eq!(again, scene);
    let (model, model_0) = (model.unwrap(), model_0.unwrap());
    assert_range(&model, LEVEL_1_RANGE);
    assert_range(&model_0, LEVEL_0_RANGE);
    // The fixed range, not each level's field range, is the transfer function's domain.
    let tf_1 = scene.transfer_function(model.field_range()).unwrap();
    let tf_0 = scene.transfer_function(model_0.field_range()).unwrap();
    assert_eq!(tf_0, tf_1);
    assert_eq!(tf_0.domain(), (0.0, 3.75));
    // Without it, each level refits the colours.
    let mut refit = scene.clone();
    refit.transfer_function = TransferFunctionSpec::default();
    let r0 = refit.transfer_function(model_0.field_range()).unwrap();
    let r1 = refit.transfer_function(model.field_range()).unwrap();
    assert_ne!(r0.domain(), r1.domain());
}

#[test]
fn level_errors_name_their_key() {
    use scene_common::{expect_error, variant};
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "path = \"r.hdf5\"\nfield_name = \"s\"\nlevel = -1",
        ),
        "model.level",
        "invalid value",
    );
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "path = \"r.hdf5\"\nlevel = \"last\"",
        ),
        "model.level",
        "invalid type",
    );
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_bar\"\nlevel = 1",
        ),
        "model",
        "`level` applies to `path` models only",
    );
    expect_error(
        &variant(
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "preset = \"rainbow\"\nrange = [2.0, 1.0]",
        ),
        "transfer_function.range",
        "must be finite with lo < hi",
    );
}

#[test]
fn the_levels_range_is_the_union_of_the_levels_ranges() {
    let path = two_level_ifem::write("levels-range");
    let source = ModelSource::File {
        path: path.clone(),
        field_path: None,
        field_name: Some(FIELD.into()),
        level: None,
        displacement: None,
        derived: None,
    };
    let mut calls = Vec::new();
    let union = source.levels_range(&[0, 1], None, &mut |done, of| calls.push((done, of)));
    // A level already loaded is taken as it is: a stand-in with another range shows it was.
    let mut stand_in = read_ifem(&path, FIELD, Some(1), None).unwrap();
    stand_in.blocks[0].field_range = Some((-2.0, 0.5));
    let with_loaded = source.levels_range(&[0, 1], Some((1, &stand_in)), &mut |_, _| {});
    let missing = source.levels_range(&[0, 7], None, &mut |_, _| {});
    two_level_ifem::remove(&path);
    let (lo, hi) = union.unwrap().unwrap();
    assert_eq!(
        (lo, hi),
        (
            LEVEL_0_RANGE.0.min(LEVEL_1_RANGE.0),
            LEVEL_1_RANGE.1.max(LEVEL_0_RANGE.1)
        )
    );
    assert_eq!(calls, [(1, 2), (2, 2)]);
    assert_eq!(with_loaded.unwrap(), Some((-2.0, LEVEL_0_RANGE.1)));
    let e = missing.unwrap_err().to_string();
    assert!(e.contains("level 7 does not exist"), "{e}");
}
