//! Every parse and validation error of a scene names its key path: unknown keys, bad values,
//! exclusive forms, semantic errors.
#![allow(clippy::unwrap_used)]

use isovox_core::LoadError;

mod scene_common;

use scene_common::*;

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

/// Isosurfaces and slices: every bad value named by its key path, with what is wrong; too many
/// of them; an unknown key in their tables.
#[test]
fn isosurface_and_slice_errors_name_their_path() {
    let iso = |body: &str| {
        with_render_tables(&format!(
            "[[render.isosurface]]\nvalue = 0.5\n\n[[render.isosurface]]\nvalue = 0.6\n\n\
             [[render.isosurface]]\n{body}\n"
        ))
    };
    for (body, key, fragment) in [
        (
            "value = nan",
            "render.isosurface[2].value",
            "NaN is not finite",
        ),
        (
            "value = inf",
            "render.isosurface[2].value",
            "inf is not finite",
        ),
        (
            "value = 0.5\ncolor = [0.0, 1.5, 0.0]",
            "render.isosurface[2].color[1]",
            "colour channel 1.5 is outside [0, 1]",
        ),
        (
            "value = 0.5\ncolor = [0.0, 0.0, nan]",
            "render.isosurface[2].color[2]",
            "colour channel NaN is outside [0, 1]",
        ),
        (
            "value = 0.5\nopacity = 1.5",
            "render.isosurface[2].opacity",
            "opacity 1.5 is outside [0, 1]",
        ),
        (
            "value = 0.5\nopacity = -0.1",
            "render.isosurface[2].opacity",
            "opacity -0.1 is outside [0, 1]",
        ),
        (
            "value = 0.5\nopacity = nan",
            "render.isosurface[2].opacity",
            "opacity NaN is outside [0, 1]",
        ),
        (
            "value = 0.5\ncolour = [1.0, 0.0, 0.0]",
            "render.isosurface[2].colour",
            "unknown field `colour`",
        ),
        (
            "opacity = 0.5",
            "render.isosurface[2]",
            "missing field `value`",
        ),
        (
            "value = 0.5\ncolor = [1.0, 0.0]",
            "render.isosurface[2].color",
            "invalid length",
        ),
    ] {
        expect_error(&iso(body), key, fragment);
    }
    let nine: String = (0..9)
        .map(|k| format!("[[render.isosurface]]\nvalue = {k}.0\n"))
        .collect();
    expect_error(
        &with_render_tables(&nine),
        "render.isosurface",
        "9 isosurfaces; at most 8 are supported",
    );

    let slice = |o: &str, n: &str| {
        with_render_tables(&format!("[[render.slice]]\norigin = {o}\nnormal = {n}\n"))
    };
    expect_error(
        &slice("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0]"),
        "render.slice[0].normal",
        "the normal is zero",
    );
    expect_error(
        &slice("[0.0, 0.0, 0.0]", "[0.0, -inf, 1.0]"),
        "render.slice[0].normal[1]",
        "-inf is not finite",
    );
    expect_error(
        &slice("[0.0, 0.0, nan]", "[0.0, 0.0, 1.0]"),
        "render.slice[0].origin[2]",
        "NaN is not finite",
    );
    expect_error(
        &with_render_tables(
            "[[render.slice]]\norigin = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\nthickness = 1.0\n",
        ),
        "render.slice[0].thickness",
        "unknown field `thickness`",
    );
    let seven: String = (0..7)
        .map(|_| "[[render.slice]]\norigin = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n")
        .collect();
    expect_error(
        &with_render_tables(&seven),
        "render.slice",
        "7 slices; at most 6 are supported",
    );
}
