//! Opening files as the app does: scenes, model files with a fitted camera, IFEM results with
//! a field chosen from the list the loader reports, and errors that name the file.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox_app::loading::{OpenError, default_scene, open};
use isovox_core::scene::Method;
use std::path::{Path, PathBuf};

#[test]
fn an_ifem_result_offers_its_fields_then_opens_the_chosen_one() {
    let Some(data) = shared_data() else { return };
    let path = data.join("ifem__Field3D-1P.hdf5");
    let err = open(&path, None).unwrap_err();
    let OpenError::ChooseField { fields, .. } = &err else {
        panic!("{err}");
    };
    assert!(fields.iter().any(|f| f.name == "p"), "{err}");
    let opened = open(&path, Some("p")).unwrap();
    assert!(opened.model.has_field());
    // The saved scene names the file absolutely and the field, so the CLI reopens it.
    let text = isovox_app::loading::portable_scene(&opened.scene).to_toml();
    let scene = isovox_core::scene::Scene::from_str(&text, "/elsewhere/s.toml").unwrap();
    assert_eq!(
        scene.load_model().unwrap().model.blocks.len(),
        opened.model.blocks.len()
    );
}

#[test]
fn a_g2_model_opens_with_a_fitted_camera() {
    let Some(data) = shared_data() else { return };
    let opened = open(&data.join("ifem-elasticity__cylinder.g2"), None).unwrap();
    let bbox = opened.model.bbox();
    let cam = &opened.scene.camera;
    assert_eq!(cam.target, bbox.center().to_array());
    assert!((opened.scene.render.step - opened.model.size() / 200.0).abs() < 1e-12);
}

#[test]
fn scenes_open_and_errors_name_the_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let opened = open(&root.join("assets/scenes/twisted_bar.toml"), None).unwrap();
    assert_eq!(opened.model.blocks.len(), 1);
    // A scene file keeps the method it names; what the app makes opens with `auto`.
    assert_eq!(opened.scene.render.method, Method::Direct);
    assert_eq!(default_scene().unwrap().scene.render.method, Method::Auto);
    let builtin = open(Path::new("builtin:twisted_bar"), None).unwrap();
    assert_eq!(builtin.scene.render.method, Method::Auto);
    let err = open(Path::new("tests/data/broken.g2"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("broken.g2") && err.contains("line 4"), "{err}");
    let err = open(Path::new("no/such/file.g2"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no/such/file.g2"), "{err}");
}

#[test]
fn builtin_names_open_and_malformed_ones_name_the_problem() {
    let opened = open(Path::new("builtin:twisted_beam_2x2x3_blocks"), None).unwrap();
    assert_eq!(opened.model.blocks.len(), 12);
    assert_eq!(
        opened.scene.camera.target,
        opened.model.bbox().center().to_array()
    );
    let err = open(Path::new("builtin:twisted_beam_8x8"), None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("builtin:twisted_beam_8x8") && err.contains("NXxNYxNZ"),
        "{err}"
    );
}

// ---- Bad input: the error names the file and the problem, and the app keeps its model ----

const CUBE: &str = "700 1 0 0\n3 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
/// A field that is 3 everywhere, on the cube's basis.
const CONST_FIELD: &str =
    "700 1 0 0\n1 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n3\n3\n3\n3\n3\n3\n3\n3\n";
const CAMERA: &str = "[camera]\neye = [2.5, 1.9, 2.2]\ntarget = [0.5, 0.5, 0.5]\n";

/// A scratch directory with `files` (name, text) written into it.
fn scratch(tag: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isovox-app-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    dir
}

/// The app on the default scene, without a window (nothing is rendered until it is shown).
fn app() -> isovox_app::IsovoxApp {
    headless_app()
}

/// Opens `path` in `app`: the error must contain every one of `parts`, and the model (the
/// default scene's twisted bar) must stay.
fn open_fails_keeping_the_model(app: &mut isovox_app::IsovoxApp, path: &Path, parts: &[&str]) {
    let generation = app.doc.model.generation;
    let source = app.doc.source.clone();
    app.open_path(path.to_path_buf(), None);
    let err = app.messages.error.clone().expect("an error is shown");
    assert!(err.starts_with("cannot open: "), "{err}");
    for p in parts {
        assert!(
            err.contains(p),
            "{} : error lacks {p:?}:\n{err}",
            path.display()
        );
    }
    assert_eq!(
        app.doc.model.generation, generation,
        "the model was replaced"
    );
    assert_eq!(app.doc.model.model.blocks.len(), 1);
    assert_eq!(app.doc.source, source);
}

#[test]
fn a_scene_naming_a_missing_file_keeps_the_model() {
    let dir = scratch(
        "missing",
        &[
            (
                "gone.toml",
                &format!("[model]\npath = \"models/gone.g2\"\n{CAMERA}"),
            ),
            (
                "gone_field.toml",
                &format!("[model]\npath = \"cube.g2\"\nfield_path = \"gone.field.g2\"\n{CAMERA}"),
            ),
            ("cube.g2", CUBE),
        ],
    );
    let err = open(&dir.join("gone.toml"), None).unwrap_err();
    assert!(
        matches!(&err, OpenError::Load(isovox_core::LoadError::Io { path, .. }) if *path == dir.join("models/gone.g2")),
        "{err:?}"
    );
    let mut app = app();
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("gone.toml"),
        &[&format!(
            "{}: cannot read: ",
            dir.join("models/gone.g2").display()
        )],
    );
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("gone_field.toml"),
        &[&format!(
            "{}: cannot read: ",
            dir.join("gone.field.g2").display()
        )],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_empty_model_keeps_the_model() {
    let dir = scratch(
        "empty",
        &[
            ("empty.g2", ""),
            ("curve.g2", "100 1 0 0\n2 0\n2 2\n0 0 1 1\n0 0\n1 1\n"),
            (
                "empty.toml",
                &format!("[model]\npath = \"empty.g2\"\n{CAMERA}"),
            ),
            ("empty.xml", "<xml></xml>"),
        ],
    );
    let mut app = app();
    let p = |n: &str| dir.join(n).display().to_string();
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("empty.g2"),
        &[&format!(
            "{}: line 1: the file holds no objects",
            p("empty.g2")
        )],
    );
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("curve.g2"),
        &[&format!(
            "{}: the file holds no dim-3 spline volume to use as geometry",
            p("curve.g2")
        )],
    );
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("empty.toml"),
        &[&format!(
            "{}: line 1: the file holds no objects",
            p("empty.g2")
        )],
    );
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("empty.xml"),
        &[&format!("{}: ", p("empty.xml")), "holds no <Geometry>"],
    );
    // A scene with a bad value keeps the model too, and names the key.
    std::fs::write(
        dir.join("bad_step.toml"),
        format!("[model]\nbuiltin = \"twisted_bar\"\n{CAMERA}[render]\nstep = -1.0\n"),
    )
    .unwrap();
    open_fails_keeping_the_model(
        &mut app,
        &dir.join("bad_step.toml"),
        &[&format!(
            "{}: line 7, token 'render.step': step -1 must be finite and > 0",
            p("bad_step.toml")
        )],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A constant field opens (it is not an error): the transfer-function range is widened upwards
/// to a finite, non-empty one, the function resolves, and a warning says what shows.
#[test]
fn a_constant_field_opens_with_a_finite_range_and_a_warning() {
    let dir = scratch(
        "const",
        &[
            ("cube.g2", CUBE),
            ("const.g2", CONST_FIELD),
            (
                "const.toml",
                &format!("[model]\npath = \"cube.g2\"\nfield_path = \"const.g2\"\n{CAMERA}"),
            ),
        ],
    );
    let mut app = app();
    let generation = app.doc.model.generation;
    app.open_path(dir.join("const.toml"), None);
    assert_eq!(app.messages.error, None);
    assert_eq!(app.doc.model.generation, generation + 1);
    assert_eq!(app.doc.model.model.field_range(), Some((3.0, 3.0)));
    let (lo, hi) = app.doc.tf.range;
    assert!(lo == 3.0 && (hi - 3.00003).abs() < 1e-12, "{lo} {hi}");
    let tf = app.doc.tf.resolve().unwrap();
    assert_eq!(tf.domain(), app.doc.tf.range);
    // The rainbow preset's low end: blue, transparent.
    assert_eq!(tf.eval(3.0), [0.0, 0.0, 1.0, 0.0]);
    let want = format!(
        "{}: the field is constant (3); it shows the transfer function's colour at the low end of its range",
        dir.join("const.toml").display()
    );
    assert!(
        app.messages.warnings.contains(&want),
        "{:?}",
        app.messages.warnings
    );
    // The saved scene keeps the widened range and reopens.
    let text = isovox_app::loading::portable_scene(&app.current_scene()).to_toml();
    let again = isovox_core::scene::Scene::from_str(&text, dir.join("again.toml")).unwrap();
    assert_eq!(again.transfer_function(Some((3.0, 3.0))).unwrap(), tf);
    let _ = std::fs::remove_dir_all(&dir);
}
