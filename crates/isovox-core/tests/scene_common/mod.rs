//! Helpers of the scene tests (`scene*.rs`): the committed scene files, a base scene text and
//! its variants, and a parse error expected at a key path.
#![allow(dead_code, clippy::unwrap_used)]

use isovox_core::LoadError;
use isovox_core::scene::Scene;
use std::path::{Path, PathBuf};

pub const NAME: &str = "scenes/a.toml";

pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
}

pub fn scene_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("assets/scenes exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// A small valid scene to mutate in the error tests.
pub const BASE: &str = r#"background = [1.0, 1.0, 1.0, 1.0]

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

pub fn parse(text: &str) -> Result<Scene, LoadError> {
    Scene::from_str(text, NAME)
}

/// `BASE` with `from` replaced by `to` (which must occur).
pub fn variant(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "BASE contains {from:?}");
    BASE.replacen(from, to, 1)
}

/// `BASE` with `tables` after its `[render]` table (its last): sub-tables of `render`, such as
/// `[[render.isosurface]]`, need no place of their own in it.
pub fn with_render_tables(tables: &str) -> String {
    format!("{BASE}\n{tables}")
}

/// Parses `text`, expects a parse error at `key` whose message contains `fragment`.
pub fn expect_error(text: &str, key: &str, fragment: &str) -> String {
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
