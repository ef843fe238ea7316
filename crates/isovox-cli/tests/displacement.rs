//! `--displacement NAME[,NAME,NAME] --displacement-scale S` on the command line: `info` lists
//! the vector fields, prints the deformed bounding box and a vector field shown by its magnitude, `render` draws the deformed shape,
//! and bad input (a missing field, a fold, a scale without a field, a model without vector
//! fields) exits non-zero naming the problem.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;

/// `../shared/data/ifem__Field3D-1P.hdf5`, or `None` (with a message) without `../shared`.
fn field3d() -> Option<String> {
    shared_data().map(|p| p.join("ifem__Field3D-1P.hdf5").display().to_string())
}

#[test]
fn info_lists_vector_fields_and_the_deformed_box() {
    let Some(f) = field3d() else { return };
    let (ok, out, err) = isovox(&["info", &f, "--field", "p-rec"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("vector fields (--field or --displacement NAME, or three scalar fields X,Y,Z): 'u' (level 0, basis Stokes-1, 1 patch, 3 components)"),
        "{out}"
    );
    let (ok, out, err) = isovox(&[
        "info",
        &f,
        "--field",
        "p-rec",
        "--displacement",
        "u",
        "--displacement-scale",
        "0.5",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("displaced by 'u' at scale 0.5: bounding box [0.000000, 1.166667] x [0.000000, 1.166667] x [0.000000, 1.000000] (undeformed [0.000000, 1.000000] x [0.000000, 1.000000] x [0.000000, 1.000000]), largest |u| 8.164966e-1"),
        "{out}"
    );
    // The vector field itself, shown by its magnitude: |(1, 1, -2)| / 3 at the corner.
    let (ok, out, err) = isovox(&["info", &f, "--field", "u"]);
    assert!(ok, "{err}");
    for line in [
        "shown: |u| (magnitude), range [0.000000e0, 8.164966e-1]",
        "field: the vector field 'u' (3 components)",
        "vector field: degrees 4x4x4, control points 9x9x9",
    ] {
        assert!(out.contains(line), "{line} not in {out}");
    }
}

#[test]
fn render_draws_the_deformed_shape() {
    let Some(f) = field3d() else { return };
    let dir = std::env::temp_dir().join(format!("isovox-cli-displacement-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("d.png");
    let (ok, out, err) = isovox(&[
        "render",
        &f,
        "--field",
        "p-rec",
        "--displacement",
        "f_x,f_y,f_z",
        "--displacement-scale",
        "0.02",
        "--size",
        "48x36",
        "-o",
        png.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(ok, "{err}");
    assert!(
        format!("{out}{err}").contains("0 non-finite pixels"),
        "{out}{err}"
    );
}

#[test]
fn bad_displacements_name_the_problem() {
    let Some(f) = field3d() else { return };
    let run = |extra: &[&str]| {
        let mut args = vec!["info", f.as_str(), "--field", "p-rec"];
        args.extend_from_slice(extra);
        let (ok, _, err) = isovox(&args);
        assert!(!ok, "{extra:?} succeeded");
        err
    };
    let e = run(&["--displacement", "w"]);
    assert!(
        e.contains("the displacement field 'w' is not in the file")
            && e.contains("vector fields: 'u'"),
        "{e}"
    );
    let e = run(&["--displacement", "u", "--displacement-scale", "2"]);
    assert!(
        e.contains("block 0 'patch 1': the displacement 'u' at scale 2 folds the geometry"),
        "{e}"
    );
    let e = run(&["--displacement-scale", "2"]);
    assert!(
        e.contains("--displacement-scale needs --displacement"),
        "{e}"
    );
    let e = run(&["--displacement", "u", "--displacement-scale", "nan"]);
    assert!(e.contains("not finite"), "{e}");
    let (ok, _, e) = isovox(&["info", "builtin:twisted_bar", "--displacement", "u"]);
    assert!(!ok && e.contains("carries no vector field"), "{e}");
}
