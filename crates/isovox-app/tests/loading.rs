//! Opening files as the app does: scenes, model files with a fitted camera, IFEM results with
//! a field chosen from the list the loader reports, and errors that name the file.
#![allow(clippy::unwrap_used)]

use isovox_app::loading::{OpenError, open};
use std::path::{Path, PathBuf};

/// `../shared/data` (from the repository root), or `None` outside CI with a message.
fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set and ../shared/data is missing"
        );
        eprintln!("skipped: ../shared not found");
        None
    }
}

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
    let err = open(Path::new("tests/data/broken.g2"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("broken.g2") && err.contains("line 4"), "{err}");
    let err = open(Path::new("no/such/file.g2"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no/such/file.g2"), "{err}");
}
