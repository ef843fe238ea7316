//! The deformed shape through the loaders and scenes: IFEM's `u` (3 components) and three
//! scalar fields as a displacement, exact against `phi + s u` evaluated from the file's own
//! volumes; the errors (a missing field listing those there are, a wrong component count, a
//! file without vector fields, a fold naming the block and the scale); and the scene's
//! `model.displacement` / `model.displacement_scale`, validated and round-tripped.
#![allow(clippy::unwrap_used)]

use isovox_core::deform::{Displacement, VectorFields};
use isovox_core::formats::ifem::read_displacement;
use isovox_core::formats::{LoadOptions, load_model};
use isovox_core::scene::{ModelSource, Scene};
use std::path::{Path, PathBuf};

fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but {} is missing",
        dir.display()
    );
    eprintln!("skipped: {} is absent", dir.display());
    None
}

fn displaced(field: &str, names: VectorFields, scale: f64) -> LoadOptions {
    LoadOptions {
        field_name: Some(field.into()),
        displacement: Some(Displacement {
            fields: names,
            scale,
        }),
        ..Default::default()
    }
}

/// The largest distance between the displaced model's block 0 and `phi + s u` at a grid of
/// parameters, `phi` the undeformed block 0 and `u` the displacement as the file holds it.
fn error_against_pointwise(path: &Path, field: &str, names: VectorFields, s: f64) -> f64 {
    let plain = LoadOptions {
        field_name: Some(field.into()),
        ..Default::default()
    };
    let g = load_model(path, &plain)
        .unwrap()
        .model
        .blocks
        .remove(0)
        .geometry;
    let d = load_model(path, &displaced(field, names.clone(), s))
        .unwrap_or_else(|e| panic!("{e}"))
        .model
        .blocks
        .remove(0)
        .geometry;
    let (u, _) = read_displacement(path, &names, None).unwrap();
    let u = &u[0].1;
    let mut worst: f64 = 0.0;
    for k in 0..=8 {
        for j in 0..=8 {
            for i in 0..=8 {
                let x = [i as f64 / 8.0, j as f64 / 8.0, k as f64 / 8.0];
                let want = g.point(x) + s * u.point(x);
                worst = worst.max((d.point(x) - want).length());
            }
        }
    }
    worst
}

#[test]
fn ifem_u_displaces_the_geometry_exactly_on_either_basis() {
    let Some(data) = shared_data() else { return };
    let path = data.join("ifem__Field3D-1P.hdf5");
    let u = || VectorFields::Named("u".into());
    // p-rec lives on u's basis (Stokes-1): control points added.
    let e = error_against_pointwise(&path, "p-rec", u(), 0.5);
    assert!(e < 1e-12, "{e:e}");
    // p lives on Stokes-2 (order 4, 6^3): geometry and u meet on a common basis.
    let e = error_against_pointwise(&path, "p", u(), 0.5);
    assert!(e < 1e-10, "{e:e}");
    // The closed form: u(0.5, 0.5, 0.5) = (1/384, 1/384, -1/192) on the identity cube.
    let m = load_model(&path, &displaced("p-rec", u(), 0.5)).unwrap();
    let p = m.model.blocks[0].geometry.point([0.5, 0.5, 0.5]);
    let want = glam::DVec3::new(0.5 + 0.5 / 384.0, 0.5 + 0.5 / 384.0, 0.5 - 0.5 / 192.0);
    assert!((p - want).length() < 1e-12, "{p}");
    assert_eq!(m.model.field_name.as_deref(), Some("p-rec"));
    // Three scalar fields, by a list or by commas.
    let names = ["f_x", "f_y", "f_z"].map(String::from);
    let e = error_against_pointwise(&path, "p", VectorFields::Components(names), 0.01);
    assert!(e < 1e-10, "{e:e}");
    let joined = VectorFields::Named("f_x,f_y,f_z".into());
    assert!(error_against_pointwise(&path, "p", joined, 0.01) < 1e-10);
}

#[test]
fn displacement_errors_name_the_file_the_field_and_the_problem() {
    let Some(data) = shared_data() else { return };
    let path = data.join("ifem__Field3D-1P.hdf5");
    let err = |field: &str, names: VectorFields, s: f64| {
        load_model(&path, &displaced(field, names, s))
            .unwrap_err()
            .to_string()
    };
    let named = |n: &str| VectorFields::Named(n.into());
    let e = err("p", named("v"), 1.0);
    assert!(
        e.contains("ifem__Field3D-1P.hdf5")
            && e.contains("the displacement field 'v' is not in the file")
            && e.contains("vector fields: 'u' (level 0, basis Stokes-1, 1 patch, 3 components)"),
        "{e}"
    );
    let e = err("p", named("p-rec"), 1.0);
    assert!(e.contains("has 1 component(s), not 3"), "{e}");
    let e = err(
        "p",
        VectorFields::Components(["f_x", "u", "f_z"].map(String::from)),
        1.0,
    );
    assert!(e.contains("'u'") && e.contains("has 3 components"), "{e}");
    // At scale 0.71 det J turns negative at the corner (1, 1, 1): det(I + s grad u) there is
    // 1 - 5/3 s^2 - 14/27 s^3, zero at s = 0.702.
    let e = err("p-rec", named("u"), 0.71);
    assert!(
        e.contains(
            "block 0 'patch 1': the displacement 'u' at scale 0.71 folds the geometry (det J <= 0 at element (2, 2, 2)"
        ),
        "{e}"
    );
    assert!(load_model(&path, &displaced("p-rec", named("u"), 0.7)).is_ok());
    // A .g2 file carries no vector field.
    let g2 = data.join("ifem__backstep-4.g2");
    let e = load_model(
        &g2,
        &LoadOptions {
            displacement: Some(Displacement {
                fields: named("u"),
                scale: 1.0,
            }),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("backstep-4.g2") && e.contains("only IFEM HDF5 results"),
        "{e}"
    );
}

const SCENE: &str = "[model]\npath = \"r.hdf5\"\nfield_name = \"p\"\n";
const CAMERA: &str = "[camera]\neye = [2.0, 2.0, 2.0]\n";

#[test]
fn the_scene_keys_round_trip_and_bad_values_name_their_key() {
    let text = format!("{SCENE}displacement = \"u\"\ndisplacement_scale = 20.0\n{CAMERA}");
    let s = Scene::from_str(&text, "/d/s.toml").unwrap();
    let ModelSource::File { displacement, .. } = &s.model else {
        panic!("{:?}", s.model)
    };
    assert_eq!(
        displacement,
        &Some(Displacement {
            fields: VectorFields::Named("u".into()),
            scale: 20.0
        })
    );
    assert_eq!(Scene::from_str(&s.to_toml(), "/d/s.toml").unwrap(), s);
    // Three names; the scale defaults to 1.
    let text = format!("{SCENE}displacement = [\"a\", \"b\", \"c\"]\n{CAMERA}");
    let s = Scene::from_str(&text, "/d/s.toml").unwrap();
    let ModelSource::File { displacement, .. } = &s.model else {
        panic!()
    };
    assert_eq!(displacement.as_ref().map(|d| d.scale), Some(1.0));
    let back = Scene::from_str(&s.to_toml(), "/d/s.toml").unwrap();
    assert_eq!(back, s);
    assert!(s.to_toml().contains("displacement_scale = 1.0"));
    let bad = |extra: &str| {
        Scene::from_str(&format!("{SCENE}{extra}\n{CAMERA}"), "/d/s.toml")
            .unwrap_err()
            .to_string()
    };
    let e = bad("displacement = \"u\"\ndisplacement_scale = inf");
    assert!(
        e.contains("token 'model.displacement_scale'") && e.contains("inf is not finite"),
        "{e}"
    );
    let e = bad("displacement = [\"a\", \"\", \"c\"]");
    assert!(
        e.contains("token 'model.displacement[1]'") && e.contains("empty"),
        "{e}"
    );
    let e = bad("displacement = [\"a\", \"b\"]");
    assert!(
        e.contains("token 'model'") && e.contains("lists 2 names"),
        "{e}"
    );
    let e = bad("displacement_scale = 2.0");
    assert!(e.contains("needs a `displacement`"), "{e}");
    let e = bad("displacement = 3");
    assert!(e.contains("a field name (\"u\") or a list of three"), "{e}");
    let e = Scene::from_str(
        &format!("[model]\nbuiltin = \"twisted_bar\"\ndisplacement = \"u\"\n{CAMERA}"),
        "/d/s.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`displacement` applies to `path` models only"),
        "{e}"
    );
}
