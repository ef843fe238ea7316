//! Bad input on the command line: every case exits non-zero without a panic, and stderr names
//! the problem (and the file, where there is one). Also the edge cases that must *work*: a
//! constant field renders. Images are tiny (lavapipe renders on the CPU).
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `isovox` with `env` set: (success, stdout, stderr).
fn isovox_env(args: &[&str], env: &[(&str, &str)]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_isovox"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `isovox`, expects failure without a panic and every one of `parts` in stderr.
fn fails(args: &[&str], parts: &[&str]) -> String {
    fails_env(args, &[], parts)
}

fn fails_env(args: &[&str], env: &[(&str, &str)], parts: &[&str]) -> String {
    let (ok, out, err) = isovox_env(args, env);
    assert!(!ok, "{args:?} succeeded:\n{out}\n{err}");
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    for p in parts {
        assert!(err.contains(p), "{args:?}: stderr lacks {p:?}:\n{err}");
    }
    err
}

/// A scratch directory with the test files: the unit cube (`cube.g2`), a constant field on it
/// (`const.g2`, 3 everywhere), an empty file, a file with a curve only, a truncated cube and a
/// directory named like a model.
struct Files {
    dir: PathBuf,
}

const CUBE: &str = "700 1 0 0\n3 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
const CONST_FIELD: &str =
    "700 1 0 0\n1 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n3\n3\n3\n3\n3\n3\n3\n3\n";

impl Files {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("isovox-bad-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("dir.g2")).unwrap();
        std::fs::write(dir.join("cube.g2"), CUBE).unwrap();
        std::fs::write(dir.join("const.g2"), CONST_FIELD).unwrap();
        std::fs::write(dir.join("empty.g2"), "").unwrap();
        std::fs::write(
            dir.join("curve.g2"),
            "100 1 0 0\n2 0\n2 2\n0 0 1 1\n0 0\n1 1\n",
        )
        .unwrap();
        std::fs::write(dir.join("trunc.g2"), &CUBE[..60]).unwrap();
        Self { dir }
    }
    fn path(&self, name: &str) -> String {
        self.dir.join(name).to_str().unwrap().to_string()
    }
}

impl Drop for Files {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A 1 GiB grid budget, so that the memory errors do not depend on the machine.
const BUDGET: [(&str, &str); 1] = [("ISOVOX_GPU_MEMORY", "1073741824")];

#[test]
fn voxel_grids_past_the_device_limits() {
    let f = Files::new("vox");
    let out = f.path("x.vti");
    // 100000 along the bar's long axis: past max_texture_dimension_3d (2048 to 16384 on real
    // devices); the message names the longest axis, in voxels.
    let e = fails(
        &[
            "voxelize",
            "builtin:twisted_bar",
            "--res",
            "100000",
            "-o",
            &out,
        ],
        &[
            "has 100000 voxels on an axis; the device allows",
            "(max_texture_dimension_3d)",
        ],
    );
    assert!(!e.contains("bytes"), "an axis is not bytes: {e}");
    // 4096^3 x 8 bytes = 512 GiB: past the budget (or, on a device with a 2048 limit, the axis).
    let e = fails_env(
        &[
            "voxelize",
            "builtin:twisted_bar",
            "--res",
            "4096x4096x4096",
            "-o",
            &out,
        ],
        &BUDGET,
        &["a voxel grid of 4096x4096x4096"],
    );
    assert!(
        e.contains("needs 549755813888 bytes; the device allows 1073741824 (memory budget (ISOVOX_GPU_MEMORY))")
            || e.contains("has 4096 voxels on an axis"),
        "{e}"
    );
    // The render path voxelizes with the CPU twin on lavapipe: checked before it allocates
    // (this was an abort: "memory allocation of 8000000000000000 bytes failed").
    fails(
        &[
            "render",
            "builtin:twisted_bar",
            "--method",
            "voxelized",
            "--grid",
            "100000",
            "--size",
            "8x6",
            "-o",
            &f.path("x.png"),
        ],
        &["a voxel grid of 100000x100000x100000 has 100000 voxels on an axis"],
    );
    fails_env(
        &[
            "render",
            "builtin:twisted_bar",
            "--method",
            "hybrid_direct_thin",
            "--grid",
            "2000x2000x2000",
            "--size",
            "8x6",
            "-o",
            &f.path("x.png"),
        ],
        &BUDGET,
        &[
            "a voxel grid of 2000x2000x2000 with",
            "(memory budget (ISOVOX_GPU_MEMORY))",
        ],
    );
    // A scene's own grid: 4096 per axis is within the scene limit, not within the budget.
    let scene = f.dir.join("big_grid.toml");
    std::fs::write(
        &scene,
        "[model]\nbuiltin = \"twisted_bar\"\n[camera]\neye = [2.0, 0.5, 0.5]\n[render]\nmethod = \"voxelized\"\nvoxel_resolution = 4096\n",
    )
    .unwrap();
    fails_env(
        &[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "8x6",
            "-o",
            &f.path("x.png"),
        ],
        &BUDGET,
        &["a voxel grid of 4096x4096x4096"],
    );
    assert!(!Path::new(&out).exists());
}

#[test]
fn zero_negative_and_huge_sizes() {
    let f = Files::new("size");
    let png = f.path("x.png");
    let render = |extra: &[&str], parts: &[&str]| {
        let mut a = vec!["render", "builtin:twisted_bar", "-o", png.as_str()];
        a.extend_from_slice(extra);
        fails(&a, parts)
    };
    render(
        &["--size", "0x0"],
        &["'0x0' for '--size <SIZE>': 0 is outside 1..=16384"],
    );
    // A negative number reaches the parser (clap would take `-5x3` for a flag).
    render(
        &["--size", "-5x3"],
        &["'-5x3' for '--size <SIZE>': '-5' is not a positive whole number"],
    );
    render(
        &["--size", "100000x100000"],
        &["'100000x100000' for '--size <SIZE>': 100000 is outside 1..=16384"],
    );
    render(&["--size", "64"], &["'64' is not WxH (e.g. 256x192)"]);
    render(
        &["--size", "4096x4096"],
        &[
            "the colour buffer of a 4096x4096 image needs",
            "(max_storage_buffer_binding_size)",
        ],
    );
    // Within the CLI's limit, but not the device's storage buffers.
    render(
        &["--size", "16384x16384"],
        &[
            "the segment list of a 16384-pixel-wide band needs",
            "(max_storage_buffer_binding_size)",
        ],
    );
    render(
        &["--grid", "0", "--method", "voxelized"],
        &["'0' for '--grid <GRID>': a resolution must be at least 1"],
    );
    render(
        &["--grid", "-4", "--method", "voxelized"],
        &["'-4' for '--grid <GRID>': '-4' is not a positive whole number"],
    );
    render(
        &["--grid", "8x8", "--method", "voxelized"],
        &["'8x8' is neither N nor NXxNYxNZ"],
    );
    render(
        &["--frames", "0"],
        &["'0' for '--frames <FRAMES>'", "not in 1.."],
    );
    fails(
        &[
            "voxelize",
            "builtin:twisted_bar",
            "--res",
            "-8x8x8",
            "-o",
            &f.path("x.vti"),
        ],
        &["'-8x8x8' for '--res <RES>': '-8' is not a positive whole number"],
    );
    fails(
        &["methods", "--size", "0x3", "-o", &f.path("m")],
        &["'0x3' for '--size <SIZE>': 0 is outside 1..=16384"],
    );
    assert!(!Path::new(&png).exists());
}

#[test]
fn bad_steps() {
    let f = Files::new("step");
    let png = f.path("x.png");
    for (step, shown) in [
        ("0", "0"),
        ("nan", "NaN"),
        ("-1", "-1"),
        ("-0.5", "-0.5"),
        ("inf", "inf"),
    ] {
        fails(
            &[
                "render",
                "builtin:twisted_bar",
                "--size",
                "8x6",
                "--step",
                step,
                "-o",
                &png,
            ],
            &[&format!(
                "--step {shown}: the sampling distance must be a positive number"
            )],
        );
    }
    fails(
        &[
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "--step",
            "fine",
            "-o",
            &png,
        ],
        &["invalid value 'fine' for '--step <STEP>'"],
    );
    // Below what f32 ray marching can advance: was silently rendered with another step.
    fails(
        &[
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "--step",
            "1e-300",
            "-o",
            &png,
        ],
        &[
            "--step 1e-300: the sampling distance is below",
            "use a larger step or --cpu",
        ],
    );
    // The scene's own step, named with the scene file and key.
    let scene = f.dir.join("tiny_step.toml");
    std::fs::write(
        &scene,
        "[model]\nbuiltin = \"twisted_bar\"\n[camera]\neye = [2.0, 0.5, 0.5]\n[render]\nstep = 1e-12\n",
    )
    .unwrap();
    fails(
        &[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "8x6",
            "-o",
            &png,
        ],
        &[&format!(
            "{}: render.step 1e-12: the sampling distance is below",
            scene.display()
        )],
    );
    std::fs::write(
        &scene,
        "[model]\nbuiltin = \"twisted_bar\"\n[camera]\neye = [2.0, 0.5, 0.5]\n[render]\nstep = 0.0\n",
    )
    .unwrap();
    fails(
        &[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "8x6",
            "-o",
            &png,
        ],
        &[&format!(
            "{}: line 6, token 'render.step': step 0 must be finite and > 0",
            scene.display()
        )],
    );
    assert!(!Path::new(&png).exists());
}

#[test]
fn empty_truncated_missing_and_directory_models() {
    let f = Files::new("models");
    let png = f.path("x.png");
    for cmd in ["render", "voxelize", "info"] {
        let run = |model: &str, parts: &[&str]| {
            let mut a = vec![cmd, model];
            match cmd {
                "render" => a.extend(["--size", "8x6", "-o", png.as_str()]),
                "voxelize" => a.extend(["--res", "8", "-o", png.as_str()]),
                _ => {}
            }
            fails(&a, parts)
        };
        let empty = f.path("empty.g2");
        run(
            &empty,
            &[&format!(
                "{empty}: line 1: the file holds no objects (expected a GoTools class header"
            )],
        );
        let curve = f.path("curve.g2");
        run(
            &curve,
            &[&format!(
                "{curve}: the file holds no dim-3 spline volume to use as geometry"
            )],
        );
        let trunc = f.path("trunc.g2");
        run(
            &trunc,
            &[&format!(
                "{trunc}: object 0, line 10: unexpected end of file while reading coordinate 2 of control point 1 of 8"
            )],
        );
        let dir = f.path("dir.g2");
        run(&dir, &[&format!("{dir}: cannot read: ")]);
        let missing = f.path("missing.g2");
        run(&missing, &[&format!("{missing}: cannot read: ")]);
    }
    // A scene naming a missing model: the path resolved against the scene's directory.
    let scene = f.dir.join("s.toml");
    std::fs::write(
        &scene,
        "[model]\npath = \"models/gone.g2\"\n[camera]\neye = [2.0, 0.5, 0.5]\n",
    )
    .unwrap();
    let gone = f.dir.join("models/gone.g2");
    for cmd in [
        vec![
            "render",
            scene.to_str().unwrap(),
            "--size",
            "8x6",
            "-o",
            &png,
        ],
        vec!["info", scene.to_str().unwrap()],
    ] {
        fails(&cmd, &[&format!("{}: cannot read: ", gone.display())]);
    }
    // A directory named like a scene, and an output that is a directory.
    let sdir = f.dir.join("scene_dir.toml");
    std::fs::create_dir_all(&sdir).unwrap();
    fails(
        &[
            "render",
            sdir.to_str().unwrap(),
            "--size",
            "8x6",
            "-o",
            &png,
        ],
        &[&format!("{}: cannot read: ", sdir.display())],
    );
    // An output that is a directory: named, with its cause once (it was printed twice).
    let odir = f.dir.join("out_dir");
    std::fs::create_dir_all(&odir).unwrap();
    for args in [
        vec![
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "-o",
            odir.to_str().unwrap(),
        ],
        vec![
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "-o",
            &png,
            "--exr",
            odir.to_str().unwrap(),
        ],
        vec![
            "voxelize",
            "builtin:twisted_bar",
            "--res",
            "8",
            "-o",
            odir.to_str().unwrap(),
        ],
    ] {
        let e = fails(&args, &[&format!("{}: ", odir.display())]);
        let line = e.lines().find(|l| l.starts_with("error: ")).unwrap();
        let parts: Vec<&str> = line.split(": ").collect();
        assert!(
            parts.windows(2).all(|w| w[0] != w[1]),
            "the cause is repeated: {line}"
        );
    }
    let _ = std::fs::remove_file(&png);
    // A truncated IFEM file.
    let h5 = f.dir.join("cut.hdf5");
    std::fs::write(&h5, b"\x89HDF\r\n\x1a\n\x02\x08\x08").unwrap();
    fails(
        &["info", h5.to_str().unwrap(), "--field", "p"],
        &[&format!("{}: token '/': cannot open HDF5: ", h5.display())],
    );
    assert!(!Path::new(&png).exists());
}

/// A constant field (3 everywhere) renders: the transfer function's low-end colour over a
/// widened, finite range, with a warning; no NaN anywhere.
#[test]
fn a_constant_field_renders_with_the_low_end_colour() {
    let f = Files::new("const");
    let png = f.dir.join("c.png");
    let exr = f.dir.join("c.exr");
    // Opaque red at the low end, blue at the high end.
    let scene = f.dir.join("const.toml");
    std::fs::write(
        &scene,
        "[model]\npath = \"cube.g2\"\nfield_path = \"const.g2\"\n[camera]\neye = [2.5, 1.9, 2.2]\ntarget = [0.5, 0.5, 0.5]\nfov_y_deg = 30.0\n[transfer_function]\npoints = [[0.0, 1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0, 1.0]]\n[render]\nstep = 0.01\nstandard_length = 0.01\n",
    )
    .unwrap();
    let (ok, out, err) = isovox_env(
        &[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "32x24",
            "-o",
            png.to_str().unwrap(),
            "--exr",
            exr.to_str().unwrap(),
        ],
        &[],
    );
    assert!(ok, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("the field is constant (3); it shows the transfer function's colour at the low end of its range"),
        "{err}"
    );
    assert!(out.contains("0 non-finite pixels"), "{out}");
    let img = isovox_eval::read_png(&png).unwrap();
    let centre = img.get_pixel(16, 12).0;
    // Red through the cube (opaque), none of the high end's blue.
    assert!(
        centre[0] > 230 && centre[1] < 15 && centre[2] < 15,
        "centre pixel {centre:?}"
    );
    let corner = img.get_pixel(0, 0).0;
    assert!(corner.iter().all(|c| *c > 240), "background {corner:?}");
    // The model file alone (default transfer function, whose low end is transparent) renders
    // the background, with the same warning.
    let (ok, _, err) = isovox_env(
        &[
            "render",
            &f.path("cube.g2"),
            "--field-file",
            &f.path("const.g2"),
            "--size",
            "16x12",
            "-o",
            png.to_str().unwrap(),
        ],
        &[],
    );
    assert!(ok && err.contains("the field is constant (3)"), "{err}");
}

#[test]
fn bad_clipping_planes() {
    let f = Files::new("clip");
    let png = f.path("x.png");
    let render = |extra: &[&str], parts: &[&str]| {
        let mut a = vec![
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "-o",
            png.as_str(),
        ];
        a.extend_from_slice(extra);
        fails(&a, parts)
    };
    render(
        &["--clip", "1,2"],
        &["'1,2' for '--clip <CLIP>': '1,2' is not OX,OY,OZ,NX,NY,NZ (six numbers"],
    );
    render(
        &["--clip", "0,0,0,0,0,0"],
        &["'0,0,0,0,0,0': the normal is zero"],
    );
    render(
        &["--clip", "0,0,0,nan,0,1"],
        &["'nan' is not a finite number"],
    );
    render(&["--clip", "-1,0,0,x,0,1"], &["'x' is not a finite number"]);
    let mut seven = Vec::new();
    for _ in 0..7 {
        seven.extend_from_slice(&["--clip", "0,0,0,0,0,1"]);
    }
    render(
        &seven,
        &["--clip: 7 clipping planes (0 in the scene, 7 given); at most 6 are supported"],
    );
    render(
        &["--interpolation", "cubic"],
        &["unknown interpolation 'cubic' (one of: linear, cubic_hermite)"],
    );
    render(
        &["--pre-integration", "--interpolation", "cubic_hermite"],
        &["pre-integration needs linear interpolation"],
    );
}

/// `--isosurface` and `--slice`: a bad value is a usage error (exit status 2, as for every flag
/// clap rejects) that says what the flag expects; too many in all is an error of the run (exit
/// status 1) before any GPU work. `--help` lists both.
#[test]
fn bad_isosurfaces_and_slices() {
    let f = Files::new("iso");
    let png = f.path("x.png");
    let render = |extra: &[&str], code: i32, parts: &[&str]| {
        let mut a = vec![
            "render",
            "builtin:twisted_bar",
            "--size",
            "8x6",
            "-o",
            png.as_str(),
        ];
        a.extend_from_slice(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_isovox"))
            .args(&a)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{a:?}:\n{err}");
        assert!(!err.contains("panicked"), "{a:?} panicked:\n{err}");
        for p in parts {
            assert!(err.contains(p), "{a:?}: stderr lacks {p:?}:\n{err}");
        }
    };
    render(
        &["--isosurface", "1,2"],
        2,
        &[
            "'1,2' for '--isosurface <VALUE[,R,G,B,A]>'",
            "'1,2' is not VALUE or VALUE,R,G,B,A",
        ],
    );
    render(
        &["--isosurface", "0.5,1,0,0,1,1"],
        2,
        &["is not VALUE or VALUE,R,G,B,A"],
    );
    render(
        &["--isosurface", "0.5,1,2,0,1"],
        2,
        &["'0.5,1,2,0,1': G 2 is outside [0, 1]"],
    );
    render(
        &["--isosurface", "0.5,1,0,0,-0.5"],
        2,
        &["'0.5,1,0,0,-0.5': A -0.5 is outside [0, 1]"],
    );
    render(
        &["--isosurface", "nan"],
        2,
        &["'nan' is not a finite number"],
    );
    render(
        &["--isosurface", "high"],
        2,
        &["'high' is not a finite number"],
    );
    render(&["--isosurface", ""], 2, &["'' is not a finite number"]);
    render(
        &["--slice", "1,2,3"],
        2,
        &[
            "'1,2,3' for '--slice <OX,OY,OZ,NX,NY,NZ>'",
            "'1,2,3' is not OX,OY,OZ,NX,NY,NZ (six numbers",
        ],
    );
    render(
        &["--slice", "0,0,0,0,0,0"],
        2,
        &["'0,0,0,0,0,0': the normal is zero"],
    );
    render(
        &["--slice", "-1,0,0,inf,0,1"],
        2,
        &["'inf' is not a finite number"],
    );
    let mut nine = Vec::new();
    for _ in 0..9 {
        nine.extend_from_slice(&["--isosurface", "-0.5"]);
    }
    render(
        &nine,
        1,
        &["--isosurface: 9 isosurfaces (0 in the scene, 9 given); at most 8 are supported"],
    );
    let mut seven = Vec::new();
    for _ in 0..7 {
        seven.extend_from_slice(&["--slice", "0,0,0,0,0,1"]);
    }
    render(
        &seven,
        1,
        &["--slice: 7 slices (0 in the scene, 7 given); at most 6 are supported"],
    );
    let (ok, help, err) = isovox_env(&["render", "--help"], &[]);
    assert!(ok, "{err}");
    for p in [
        "--isosurface <VALUE[,R,G,B,A]>",
        "--slice <OX,OY,OZ,NX,NY,NZ>",
    ] {
        assert!(help.contains(p), "render --help lacks {p:?}:\n{help}");
    }
}
