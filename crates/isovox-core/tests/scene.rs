//! Scene files: every committed scene parses and validates, `to_toml` round-trips, every parse
//! and validation error names its key path, and transfer functions evaluate as specified.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::LoadError;
use isovox_core::scene::{
    self, Camera, Method, ModelSource, RangeError, RenderSettings, Scene, TfDomain, TfPoint,
    TransferFunction, TransferFunctionError, TransferFunctionSpec, VoxelResolution,
};
use std::path::{Path, PathBuf};

const NAME: &str = "scenes/a.toml";

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
}

fn scene_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("assets/scenes exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// A small valid scene to mutate in the error tests.
const BASE: &str = r#"background = [1.0, 1.0, 1.0, 1.0]

[model]
builtin = "twisted_bar"

[camera]
eye = [1.0, 0.2, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 45.0
resolution = [256, 192]
near = 0.01
far = 100.0

[transfer_function]
points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]

[render]
method = "direct"
step = 0.008
supersampling = 20
early_termination_alpha = 0.99
newton_max_iters = 8
newton_tolerance = 1e-5
voxel_resolution = 512
standard_length = 0.008
"#;

fn parse(text: &str) -> Result<Scene, LoadError> {
    Scene::from_str(text, NAME)
}

/// `BASE` with `from` replaced by `to` (which must occur).
fn variant(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "BASE contains {from:?}");
    BASE.replacen(from, to, 1)
}

/// Parses `text`, expects a parse error at `key` whose message contains `fragment`.
fn expect_error(text: &str, key: &str, fragment: &str) -> String {
    let err = parse(text).expect_err(&format!("expected an error at {key}"));
    let shown = err.to_string();
    match &err {
        LoadError::Parse {
            path,
            location,
            message,
        } => {
            assert_eq!(path, Path::new(NAME));
            assert_eq!(location.token.as_deref(), Some(key), "{shown}");
            assert!(
                message.contains(fragment),
                "message {message:?} lacks {fragment:?}"
            );
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    assert!(
        shown.starts_with(NAME) && shown.contains(key) && shown.contains(fragment),
        "{shown}"
    );
    shown
}

#[test]
fn base_scene_is_valid() {
    let s = parse(BASE).expect("BASE parses");
    assert_eq!(
        s.model,
        ModelSource::Builtin {
            name: "twisted_bar".into()
        }
    );
    assert_eq!(s.base_dir, Path::new("scenes"));
}

#[test]
fn every_scene_file_parses_and_validates() {
    let files = scene_files();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().expect("name").to_string_lossy().into_owned())
        .collect();
    for expected in [
        "twisted_bar.toml",
        "case_a_switchover.toml",
        "case_b_far.toml",
        "case_c_artifacts.toml",
        "case_d_multiblock.toml",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "assets/scenes/{expected} exists"
        );
    }
    for f in &files {
        let s = Scene::load(f).unwrap_or_else(|e| panic!("{e}"));
        s.validate().expect("valid");
        assert_eq!(
            s.camera.resolution,
            scene::DEFAULT_RESOLUTION,
            "{}",
            f.display()
        );
        let text = std::fs::read_to_string(f).expect("read");
        assert!(
            text.starts_with('#'),
            "{} starts with a comment saying what it shows",
            f.display()
        );
        assert_eq!(s.base_dir, f.parent().expect("parent"));
        if let ModelSource::Builtin { name } = &s.model {
            let m = isovox_core::builtin::by_name(name).expect("built-in exists");
            s.transfer_function(m.field_range())
                .expect("transfer function resolves");
        }
    }
}

#[test]
fn thesis_cases_use_their_models_and_transfer_functions() {
    let load = |n: &str| Scene::load(scenes_dir().join(n)).unwrap_or_else(|e| panic!("{e}"));
    let preset = |s: &Scene| match &s.transfer_function {
        TransferFunctionSpec::Preset { name, .. } => name.clone(),
        other => panic!("{other:?}"),
    };
    let builtin = |s: &Scene| match &s.model {
        ModelSource::Builtin { name } => name.clone(),
        other => panic!("{other:?}"),
    };
    let (a, b, c, d) = (
        load("case_a_switchover.toml"),
        load("case_b_far.toml"),
        load("case_c_artifacts.toml"),
        load("case_d_multiblock.toml"),
    );
    assert_eq!(preset(&a), "case_a_sparse");
    assert_eq!(preset(&b), "case_a_sparse");
    assert_eq!(preset(&c), "case_c_black_peaks");
    for s in [&a, &b, &c] {
        assert_eq!(builtin(s), "twisted_bar");
    }
    assert_eq!(builtin(&d), "multi_block_part");
    let dist = |s: &Scene| s.camera.eye().distance(s.camera.target());
    assert!(
        dist(&c) < dist(&a) && dist(&a) < dist(&b),
        "C near, A at the switchover, B far"
    );
    assert!(a.render.method.is_hybrid());
}

#[test]
fn to_toml_round_trips() {
    for f in scene_files() {
        let s = Scene::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let again =
            Scene::from_str(&s.to_toml(), &f).unwrap_or_else(|e| panic!("{e}\n{}", s.to_toml()));
        assert_eq!(again, s, "{}", f.display());
    }
    // The other variants: explicit points in field units, a file model, per-axis voxels.
    let text = r#"
background = [0.1, 0.2, 0.3, 0.5]
[model]
path = "../models/part.g2"
field_path = "../models/part.field.g2"
field_name = "von Mises"
level = 2
[camera]
eye = [3.0, 2.0, 1.0]
[transfer_function]
domain = "field"
points = [[10.0, 0.0, 0.0, 0.0, 0.0], [12.5, 1.0, 0.5, 0.25, 0.125]]
[render]
method = "lod_hierarchy"
voxel_resolution = [128, 256, 512]
"#;
    let s = parse(text).expect("parses");
    assert_eq!(
        s.render.voxel_resolution,
        VoxelResolution::PerAxis([128, 256, 512])
    );
    let again = parse(&s.to_toml()).expect("round trip parses");
    assert_eq!(again, s);
    let preset = parse(&variant(
        "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
        "preset = \"grey\"\nrange = [-1.5, 2.5]",
    ))
    .expect("parses");
    assert_eq!(parse(&preset.to_toml()).expect("round trip"), preset);
}

#[test]
fn defaults_fill_a_minimal_scene() {
    let s = parse("[model]\nbuiltin = \"c0_block\"\n[camera]\neye = [2.0, 1.0, 1.0]\n")
        .expect("minimal scene");
    assert_eq!(s.camera.target, [0.0; 3]);
    assert_eq!(s.camera.up, [0.0, 1.0, 0.0]);
    assert_eq!(s.camera.fov_y_deg, 45.0);
    assert_eq!(s.camera.resolution, [256, 192]);
    assert_eq!(s.background, [1.0; 4]);
    assert_eq!(
        s.transfer_function,
        TransferFunctionSpec::Preset {
            name: "rainbow".into(),
            range: None
        }
    );
    let r = &s.render;
    assert_eq!(r.method, Method::Direct);
    assert_eq!(
        (
            r.step,
            r.supersampling,
            r.early_termination_alpha,
            r.newton_max_iters
        ),
        (0.008, 20, 0.99, 8)
    );
    assert_eq!(r.voxel_resolution.dims(), [512; 3]);
    assert_eq!(r.standard_length, 0.008);
}

#[test]
fn unknown_keys_name_their_path() {
    let shown = expect_error(
        &variant("fov_y_deg = 45.0", "fovy = 45.0"),
        "camera.fovy",
        "unknown field `fovy`",
    );
    assert!(shown.contains("line 10"), "{shown}");
    expect_error(
        &variant("[render]\n", "[render]\nfoo = 1\n"),
        "render.foo",
        "unknown field",
    );
    expect_error(
        &variant("[render]\n", "[rendr]\n"),
        "rendr",
        "unknown field",
    );
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_bar\"\nlevl = 1",
        ),
        "model.levl",
        "unknown field",
    );
    expect_error(
        &variant("points = [[0.0", "colour = 1\npoints = [[0.0"),
        "transfer_function.colour",
        "unknown field",
    );
}

#[test]
fn bad_values_name_their_path() {
    expect_error(
        &variant("fov_y_deg = 45.0", "fov_y_deg = \"wide\""),
        "camera.fov_y_deg",
        "invalid type",
    );
    expect_error(
        &variant("resolution = [256, 192]", "resolution = [256, -1]"),
        "camera.resolution[1]",
        "invalid value",
    );
    expect_error(
        &variant("eye = [1.0, 0.2, 0.0]", "eye = [1.0, 0.2]"),
        "camera.eye",
        "invalid length",
    );
    expect_error(
        &variant("method = \"direct\"", "method = \"fast\""),
        "render.method",
        "unknown variant `fast`",
    );
    expect_error(
        &variant("voxel_resolution = 512", "voxel_resolution = \"big\""),
        "render.voxel_resolution",
        "a voxel count N",
    );
    expect_error(
        &variant("[0.5, 0.0, 1.0, 0.0, 0.5]", "[0.5, 0.0, 1.0, 0.0, \"a\"]"),
        "transfer_function.points[1][4]",
        "invalid type",
    );
    expect_error(
        &variant(
            "background = [1.0, 1.0, 1.0, 1.0]",
            "background = \"white\"",
        ),
        "background",
        "invalid type",
    );
    let missing = parse("[camera]\neye = [1.0, 0.0, 0.0]\n").expect_err("no model");
    assert!(
        missing.to_string().contains("missing field `model`"),
        "{missing}"
    );
    let syntax = parse("[camera\neye = 1").expect_err("bad TOML");
    assert!(
        matches!(syntax, LoadError::Parse { ref location, .. } if location.line == Some(1)),
        "{syntax}"
    );
}

#[test]
fn model_and_transfer_function_forms_are_exclusive() {
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_bar\"\npath = \"x.g2\"",
        ),
        "model",
        "not both",
    );
    expect_error(
        &variant("builtin = \"twisted_bar\"", "field_name = \"x\""),
        "model",
        "needs `builtin",
    );
    expect_error(
        &variant(
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_bar\"\nfield_path = \"f.g2\"",
        ),
        "model",
        "`field_path` applies to `path`",
    );
    expect_error(
        &variant("points = [[0.0", "preset = \"grey\"\npoints = [[0.0"),
        "transfer_function",
        "not both",
    );
    expect_error(
        &variant(
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "domain = \"field\"",
        ),
        "transfer_function",
        "needs `preset",
    );
    expect_error(
        &variant(
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "preset = \"grey\"\ndomain = \"field\"",
        ),
        "transfer_function",
        "`domain` applies to `points`",
    );
}

#[test]
fn semantic_errors_name_their_path() {
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            "fov_y_deg = 45.0",
            "fov_y_deg = 0.0",
            "camera.fov_y_deg",
            "must be in (0, 180) degrees",
        ),
        (
            "fov_y_deg = 45.0",
            "fov_y_deg = 180.0",
            "camera.fov_y_deg",
            "must be in (0, 180) degrees",
        ),
        (
            "fov_y_deg = 45.0",
            "fov_y_deg = nan",
            "camera.fov_y_deg",
            "must be in (0, 180) degrees",
        ),
        (
            "resolution = [256, 192]",
            "resolution = [0, 192]",
            "camera.resolution[0]",
            "outside 1..=16384",
        ),
        (
            "resolution = [256, 192]",
            "resolution = [256, 16385]",
            "camera.resolution[1]",
            "outside 1..=16384",
        ),
        (
            "eye = [1.0, 0.2, 0.0]",
            "eye = [0.0, 0.0, 0.0]",
            "camera.target",
            "equals the eye",
        ),
        (
            "eye = [1.0, 0.2, 0.0]",
            "eye = [1.0, inf, 0.0]",
            "camera.eye[1]",
            "not finite",
        ),
        (
            "up = [0.0, 1.0, 0.0]",
            "up = [-2.0, -0.4, 0.0]",
            "camera.up",
            "parallel to the view direction",
        ),
        (
            "up = [0.0, 1.0, 0.0]",
            "up = [0.0, 0.0, 0.0]",
            "camera.up",
            "zero",
        ),
        ("near = 0.01", "near = 0.0", "camera.near", "finite and > 0"),
        ("far = 100.0", "far = 0.005", "camera.far", "> near"),
        (
            "background = [1.0, 1.0, 1.0, 1.0]",
            "background = [1.0, 1.5, 1.0, 1.0]",
            "background[1]",
            "outside [0, 1]",
        ),
        (
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_rod\"",
            "model.builtin",
            "unknown built-in model 'twisted_rod'",
        ),
        (
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_beam_8x8\"",
            "model.builtin",
            "'8x8' is not NXxNYxNZ",
        ),
        (
            "builtin = \"twisted_bar\"",
            "builtin = \"twisted_beam_1000x1000x1\"",
            "model.builtin",
            "element count 1000000 is past the limit of 100000",
        ),
        (
            "builtin = \"twisted_bar\"",
            "path = \"\"",
            "model.path",
            "empty",
        ),
        (
            "[0.5, 0.0, 1.0, 0.0, 0.5]",
            "[-0.5, 0.0, 1.0, 0.0, 0.5]",
            "transfer_function.points[1][0]",
            "outside [0, 1]",
        ),
        (
            "[0.5, 0.0, 1.0, 0.0, 0.5]",
            "[1.5, 0.0, 1.0, 0.0, 0.5]",
            "transfer_function.points[1][0]",
            "outside [0, 1]",
        ),
        (
            "[1.0, 1.0, 0.0, 0.0, 1.0]",
            "[0.25, 1.0, 0.0, 0.0, 1.0]",
            "transfer_function.points[2][0]",
            "sorted by value",
        ),
        (
            "[0.5, 0.0, 1.0, 0.0, 0.5]",
            "[0.5, 0.0, 1.2, 0.0, 0.5]",
            "transfer_function.points[1][2]",
            "colour channel 1.2 is outside [0, 1]",
        ),
        (
            "[0.5, 0.0, 1.0, 0.0, 0.5]",
            "[0.5, 0.0, 1.0, 0.0, -0.5]",
            "transfer_function.points[1][4]",
            "alpha -0.5 is outside [0, 1]",
        ),
        (
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0]]",
            "transfer_function.points",
            "at least 2 points",
        ),
        (
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "points = [[0.5, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5]]",
            "transfer_function.points",
            "span nothing",
        ),
        (
            "points = [[0.0",
            "range = [2.0, 1.0]\npoints = [[0.0",
            "transfer_function.range",
            "lo < hi",
        ),
        (
            "points = [[0.0",
            "domain = \"field\"\nrange = [1.0, 2.0]\npoints = [[0.0",
            "transfer_function.range",
            "normalized points only",
        ),
        (
            "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0, 0.5], [1.0, 1.0, 0.0, 0.0, 1.0]]",
            "preset = \"plasma\"",
            "transfer_function.preset",
            "unknown preset 'plasma'",
        ),
        (
            "step = 0.008",
            "step = 0.0",
            "render.step",
            "finite and > 0",
        ),
        (
            "step = 0.008",
            "step = -0.1",
            "render.step",
            "finite and > 0",
        ),
        (
            "step = 0.008",
            "step = inf",
            "render.step",
            "finite and > 0",
        ),
        (
            "supersampling = 20",
            "supersampling = 1001",
            "render.supersampling",
            "above the limit",
        ),
        (
            "early_termination_alpha = 0.99",
            "early_termination_alpha = 0.0",
            "render.early_termination_alpha",
            "(0, 1]",
        ),
        (
            "early_termination_alpha = 0.99",
            "early_termination_alpha = 1.01",
            "render.early_termination_alpha",
            "(0, 1]",
        ),
        (
            "newton_max_iters = 8",
            "newton_max_iters = 0",
            "render.newton_max_iters",
            "outside 1..=256",
        ),
        (
            "newton_tolerance = 1e-5",
            "newton_tolerance = 0.0",
            "render.newton_tolerance",
            "(0, 1)",
        ),
        (
            "voxel_resolution = 512",
            "voxel_resolution = 0",
            "render.voxel_resolution",
            "outside 1..=4096",
        ),
        (
            "voxel_resolution = 512",
            "voxel_resolution = [512, 5000, 512]",
            "render.voxel_resolution[1]",
            "outside 1..=4096",
        ),
        (
            "standard_length = 0.008",
            "standard_length = -1.0",
            "render.standard_length",
            "finite and > 0",
        ),
        (
            "standard_length = 0.008",
            "standard_length = 0.008\npre_integration = true\ninterpolation = \"cubic_hermite\"",
            "render.pre_integration",
            "needs interpolation = \"linear\"",
        ),
    ];
    for (from, to, key, fragment) in cases {
        expect_error(&variant(from, to), key, fragment);
    }
    // Validation errors carry the line of the key where the file sets it.
    let err = parse(&variant("fov_y_deg = 45.0", "fov_y_deg = 190.0")).expect_err("fov");
    assert!(
        matches!(err, LoadError::Parse { ref location, .. } if location.line == Some(10)),
        "{err}"
    );
}

#[test]
fn model_paths_resolve_against_the_scene_directory() {
    let text = "[model]\npath = \"../models/part.g2\"\nfield_path = \"part.field.g2\"\n[camera]\neye = [1.0, 1.0, 1.0]\n";
    let s = Scene::from_str(text, "/data/scenes/x.toml").expect("parses");
    assert_eq!(s.base_dir, Path::new("/data/scenes"));
    match s.resolved_model() {
        ModelSource::File {
            path, field_path, ..
        } => {
            assert_eq!(path, Path::new("/data/scenes/../models/part.g2"));
            assert_eq!(
                field_path.as_deref(),
                Some(Path::new("/data/scenes/part.field.g2"))
            );
        }
        other => panic!("{other:?}"),
    }
    // As written in the scene itself, so that to_toml round-trips.
    assert!(
        matches!(&s.model, ModelSource::File { path, .. } if path == Path::new("../models/part.g2"))
    );
    assert_eq!(
        s.resolve_path(Path::new("/abs/m.g2")),
        Path::new("/abs/m.g2")
    );
}

#[test]
fn loading_a_missing_file_is_an_io_error() {
    let err = Scene::load("/nonexistent/scene.toml").expect_err("missing");
    assert!(matches!(err, LoadError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("/nonexistent/scene.toml"));
}

#[test]
fn default_scene_is_the_committed_file_with_a_fitted_camera() {
    let d = Scene::default_scene();
    let mut f = Scene::load(scenes_dir().join("twisted_bar.toml")).expect("loads");
    f.base_dir = d.base_dir.clone();
    assert_eq!(d, f);
    assert_eq!(
        d.model,
        ModelSource::Builtin {
            name: "twisted_bar".into()
        }
    );
    // Every corner of the bar's bounding box is in front of the camera and inside the image.
    let bar = isovox_core::builtin::twisted_bar();
    let bb = bar.bbox();
    let c = &d.camera;
    let fwd = c.direction();
    let right = fwd.cross(c.up()).normalize();
    let up = right.cross(fwd);
    let ty = (0.5 * c.fov_y_deg.to_radians()).tan();
    for i in 0..8 {
        let p = DVec3::new(
            if i & 1 == 0 { bb.min.x } else { bb.max.x },
            if i & 2 == 0 { bb.min.y } else { bb.max.y },
            if i & 4 == 0 { bb.min.z } else { bb.max.z },
        );
        let v = p - c.eye();
        let z = v.dot(fwd);
        assert!(z > c.near && z < c.far, "corner {p} at depth {z}");
        assert!(
            (v.dot(right) / z).abs() <= ty * c.aspect() && (v.dot(up) / z).abs() <= ty,
            "corner {p} off screen"
        );
    }
    // It is Camera::fit of the bar, rounded.
    let fit = Camera::fit(
        &bb,
        DVec3::new(-1.0, -0.35, -0.25),
        DVec3::Y,
        45.0,
        [256, 192],
    );
    assert!(
        fit.eye().distance(c.eye()) < 1e-3,
        "{:?} vs {:?}",
        fit.eye,
        c.eye
    );
}

#[test]
fn for_model_fits_the_camera_and_scales_the_step_to_the_model() {
    let part = isovox_core::builtin::multi_block_part();
    let bb = part.bbox();
    let source = ModelSource::File {
        path: "part.g2".into(),
        field_path: Some("part.field.g2".into()),
        field_name: None,
        level: Some(2),
    };
    let s = Scene::for_model(source.clone(), &part);
    s.validate().expect("valid");
    assert_eq!(s.model, source);
    assert_eq!(s.base_dir, PathBuf::new());
    // Paths stay as given: relative to the working directory.
    assert_eq!(s.resolved_model(), source);
    let d = Scene::default_scene();
    assert_eq!(s.background, d.background);
    assert_eq!(s.transfer_function, TransferFunctionSpec::default());
    assert_eq!(
        s.camera,
        Camera::fit(
            &bb,
            DVec3::new(-1.0, -0.6, -0.8),
            DVec3::Z,
            35.0,
            scene::DEFAULT_RESOLUTION
        )
    );
    assert_eq!(s.camera.target, bb.center().to_array());
    assert_eq!(s.camera.up, [0.0, 0.0, 1.0]);
    let dir = DVec3::new(-1.0, -0.6, -0.8).normalize();
    assert!(s.camera.direction().distance(dir) < 1e-12);
    // Only the step and the standard length differ from the default settings.
    let step = part.size() / 200.0;
    assert_eq!(s.render.step, step);
    assert_eq!(s.render.standard_length, step);
    assert_eq!(
        s.render,
        RenderSettings {
            step,
            standard_length: step,
            ..d.render.clone()
        }
    );
    // The scene round-trips as a file.
    let again = Scene::from_str(&s.to_toml(), "part.toml").expect("parses");
    assert_eq!(again, s);

    let bar = isovox_core::builtin::twisted_bar();
    let b = Scene::for_model(
        ModelSource::Builtin {
            name: "twisted_bar".into(),
        },
        &bar,
    );
    assert_eq!(b.render.step, bar.size() / 200.0);
    assert!(b.camera.eye().distance(bar.bbox().center()) > 0.5 * bar.bbox().diagonal());
    b.load_model().expect("the built-in loads");
}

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

#[test]
fn methods_parse_by_their_names() {
    for m in Method::ALL {
        assert_eq!(Method::from_name(m.name()), Some(m));
        let s = parse(&variant(
            "method = \"direct\"",
            &format!("method = \"{}\"", m.name()),
        ))
        .expect("parses");
        assert_eq!(s.render.method, m);
        assert_eq!(s.to_toml().matches(&format!("method = \"{m}\"")).count(), 1);
    }
    assert!(!Method::Direct.uses_voxel_grid() && Method::ThinBoundaryAccurate.uses_voxel_grid());
    assert!(Method::HybridDirectThick.is_hybrid() && !Method::Voxelized.is_hybrid());
}

#[test]
fn scenes_load_built_in_and_file_models() {
    let s = Scene::load(scenes_dir().join("case_d_multiblock.toml")).expect("loads");
    let loaded = s.load_model().expect("built-in loads");
    assert_eq!(loaded.model, isovox_core::builtin::multi_block_part());
    // The generated asset files, through the file readers, relative to the scene's directory.
    for name in ["twisted_bar", "rational_annulus", "multi_block_part"] {
        let text = format!(
            "[model]\npath = \"../models/{name}.g2\"\nfield_path = \"../models/{name}.field.g2\"\n[camera]\neye = [3.0, 1.0, 1.0]\n"
        );
        let s = Scene::from_str(&text, scenes_dir().join("generated.toml")).expect("parses");
        let file = s.load_model().unwrap_or_else(|e| panic!("{e}")).model;
        let built = isovox_core::builtin::by_name(name).expect("built-in");
        assert_eq!(file.blocks.len(), built.blocks.len(), "{name}");
        for (f, b) in file.blocks.iter().zip(&built.blocks) {
            let (fg, bg) = (&f.geometry, &b.geometry);
            assert_eq!(
                (fg.n_ctrl(), fg.orders(), fg.is_rational()),
                (bg.n_ctrl(), bg.orders(), bg.is_rational()),
                "{name}"
            );
            let d = bg.domain();
            for uvw in [
                [d[0].0, d[1].0, d[2].0],
                [d[0].1, d[1].1, d[2].1],
                [0.5 * (d[0].0 + d[0].1), 0.3 * d[1].1, 0.7 * d[2].1],
            ] {
                assert!(
                    fg.point(uvw).distance(bg.point(uvw)) < 1e-14,
                    "{name} geometry at {uvw:?}"
                );
                let (ff, bf) = (
                    f.field.as_ref().expect("field"),
                    b.field.as_ref().expect("field"),
                );
                assert!(
                    (ff.eval_scalar(uvw) - bf.eval_scalar(uvw)).abs() < 1e-12,
                    "{name} field at {uvw:?}"
                );
            }
        }
    }
    let beam = ModelSource::Builtin {
        name: "twisted_beam_2x2x3_blocks".into(),
    }
    .load()
    .expect("a parametrised built-in loads");
    assert_eq!(beam.model.blocks.len(), 12);
    let unknown = ModelSource::Builtin {
        name: "nope".into(),
    }
    .load()
    .expect_err("unknown built-in");
    assert!(
        unknown
            .to_string()
            .contains("unknown built-in model 'nope'"),
        "{unknown}"
    );
}

/// The embedded cases are the committed files, byte for byte, and each parses to the same scene
/// as the file on disk (up to its path).
#[test]
fn embedded_cases_are_the_committed_scene_files() {
    for (short, stem, _, text) in scene::CASES {
        let file = scenes_dir().join(format!("{stem}.toml"));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text, "{stem}");
        let (s, _, embedded) = scene::case(short).unwrap();
        assert_eq!(s, stem);
        let on_disk = Scene::load(&file).unwrap();
        assert_eq!(embedded.camera, on_disk.camera, "{stem}");
        assert_eq!(embedded.to_toml(), on_disk.to_toml(), "{stem}");
        assert!(scene::case(stem).is_some());
    }
    assert!(scene::case("e").is_none());
}

/// Clipping planes (`[[render.clip_plane]]`) and shading (`[render.shading]`): parsed, round-tripped
/// through `to_toml`, and every bad value named by its key.
#[test]
fn clip_planes_and_shading_parse_round_trip_and_fail_by_key() {
    let effects = "standard_length = 0.008\n\n[render.shading]\nambient = 0.2\nspecular = 0.5\n\n[[render.clip_plane]]\norigin = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, 2.0]\n\n[[render.clip_plane]]\norigin = [0.1, 0.0, 0.0]\nnormal = [1.0, 1.0, 0.0]\n";
    let text = variant("standard_length = 0.008\n", effects);
    let s = parse(&text).expect("parses");
    assert_eq!(s.render.clip_planes.len(), 2);
    assert_eq!(s.render.clip_planes[0].normal, [0.0, 0.0, 2.0]);
    let sh = s.render.shading.expect("shading");
    // Unset coefficients take their defaults.
    assert_eq!((sh.ambient, sh.diffuse, sh.specular), (0.2, 0.7, 0.5));
    let (n, c) = s.render.clip_planes[0].unit();
    assert!((n - DVec3::Z).length() < 1e-15 && (c - 0.1).abs() < 1e-15);
    assert_eq!(parse(&s.to_toml()).expect("round trip"), s);
    // Without them: none, and nothing written.
    let base = parse(BASE).unwrap();
    assert!(base.render.clip_planes.is_empty() && base.render.shading.is_none());
    assert!(!base.to_toml().contains("clip_plane") && !base.to_toml().contains("shading"));

    let plane = |o: &str, n: &str| {
        variant(
            "standard_length = 0.008\n",
            &format!(
                "standard_length = 0.008\n[[render.clip_plane]]\norigin = {o}\nnormal = {n}\n"
            ),
        )
    };
    expect_error(
        &plane("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0]"),
        "render.clip_plane[0].normal",
        "the normal is zero",
    );
    expect_error(
        &plane("[0.0, nan, 0.0]", "[0.0, 0.0, 1.0]"),
        "render.clip_plane[0].origin[1]",
        "NaN is not finite",
    );
    let seven: String = (0..7)
        .map(|_| "[[render.clip_plane]]\norigin = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n")
        .collect();
    expect_error(
        &variant(
            "standard_length = 0.008\n",
            &format!("standard_length = 0.008\n{seven}"),
        ),
        "render.clip_plane",
        "7 clipping planes; at most 6 are supported",
    );
    let shading = |k: &str, v: &str| {
        variant(
            "standard_length = 0.008\n",
            &format!("standard_length = 0.008\n[render.shading]\n{k} = {v}\n"),
        )
    };
    expect_error(
        &shading("ambient", "-0.1"),
        "render.shading.ambient",
        "-0.1 must be in [0, 10]",
    );
    expect_error(
        &shading("shininess", "0.0"),
        "render.shading.shininess",
        "0 must be in (0, 1000]",
    );
    expect_error(
        &shading("specular", "inf"),
        "render.shading.specular",
        "inf must be in [0, 10]",
    );
    expect_error(
        &shading("glossy", "1.0"),
        "render.shading.glossy",
        "unknown field `glossy`",
    );
}

/// The scalar interpolation (`render.interpolation`): linear unless asked, round-tripped, and a
/// wrong name named by its key.
#[test]
fn scalar_interpolation_parses_and_fails_by_key() {
    use isovox_core::scene::ScalarInterpolation;
    let base = parse(BASE).unwrap();
    assert_eq!(base.render.interpolation, ScalarInterpolation::Linear);
    let text = variant(
        "standard_length = 0.008\n",
        "standard_length = 0.008\ninterpolation = \"cubic_hermite\"\n",
    );
    let s = parse(&text).expect("parses");
    assert_eq!(s.render.interpolation, ScalarInterpolation::CubicHermite);
    assert_eq!(parse(&s.to_toml()).expect("round trip"), s);
    expect_error(
        &variant(
            "standard_length = 0.008\n",
            "standard_length = 0.008\ninterpolation = \"cubic\"\n",
        ),
        "render.interpolation",
        "unknown variant `cubic`, expected `linear` or `cubic_hermite`",
    );
}
