//! The command line as a user runs it: `isovox info` on every file in `../shared/data` and on
//! every built-in model and scene; bad input exits non-zero with the file, place and problem.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn isovox(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_isovox"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    if p.is_dir() {
        return Some(p);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but {} is missing",
        p.display()
    );
    eprintln!("skipped: ../shared not found");
    None
}

#[test]
fn info_on_every_shared_file() {
    let Some(dir) = shared_data() else { return };
    // (file, blocks, total control points), from ../shared/data/SOURCES.md.
    let expect = [
        ("gotools-data__two_vols.g2", 2, 16),
        ("gotools-data__vols.g2", 6, 48),
        ("ifem-elasticity__annulus3D.g2", 1, 20),
        ("ifem-elasticity__cylinder.g2", 1, 630),
        ("ifem__3d_uneven.g2", 2, 126),
        ("ifem__backstep-4.g2", 4, 32),
    ];
    for (file, blocks, ctrl) in expect {
        let path = dir.join(file);
        let (ok, out, err) = isovox(&["info", path.to_str().unwrap()]);
        assert!(ok, "{file}: {err}");
        assert!(
            out.contains(&format!("{blocks} block(s), {ctrl} control points")),
            "{file}: {out}"
        );
        assert!(
            out.contains("bounding box") && out.contains("domain"),
            "{out}"
        );
    }
    let h5 = dir.join("ifem__Field3D-1P.hdf5");
    let (ok, _, err) = isovox(&["info", h5.to_str().unwrap()]);
    assert!(
        !ok && err.contains("choose a field with --field NAME")
            && err.contains("'p' (level 0, basis Stokes-2"),
        "{err}"
    );
    let (ok, out, err) = isovox(&["info", h5.to_str().unwrap(), "--field", "p"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("1 block(s), 216 control points") && out.contains("field 'p'"),
        "{out}"
    );
    let (ok, _, err) = isovox(&["info", h5.to_str().unwrap(), "--field", "temperature"]);
    assert!(
        !ok && err.contains("field 'temperature' not found"),
        "{err}"
    );
}

#[test]
fn info_on_builtins_and_scenes() {
    for name in isovox_core::builtin::names() {
        let (ok, out, err) = isovox(&["info", &format!("builtin:{name}")]);
        assert!(ok, "{name}: {err}");
        assert!(out.contains("field '"), "{name}: {out}");
    }
    let scenes = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenes"));
    for e in std::fs::read_dir(scenes).unwrap() {
        let p = e.unwrap().path();
        let (ok, _, err) = isovox(&["info", p.to_str().unwrap()]);
        assert!(ok, "{}: {err}", p.display());
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("isovox-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.g2");
    std::fs::write(&bad, "700 1 0 0\n3 0\n2 2\n0 0 1 1\n2 2\n0 1 0.5 1\n").unwrap();
    let (ok, _, err) = isovox(&["info", bad.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("bad.g2: object 0, line 6, token '0.5': knots are not non-decreasing"),
        "{err}"
    );
    assert_eq!(
        err.matches("not non-decreasing").count(),
        1,
        "the cause is printed once: {err}"
    );
    let (ok, _, err) = isovox(&["info", "builtin:nope"]);
    assert!(
        !ok && err.contains("unknown built-in model 'nope'"),
        "{err}"
    );
    let (ok, _, err) = isovox(&["info", dir.join("missing.g2").to_str().unwrap()]);
    assert!(
        !ok && err.contains("missing.g2") && err.contains("cannot read"),
        "{err}"
    );
    for res in ["0", "-3", "abc", "4x4", "0x4x4"] {
        let (ok, _, err) = isovox(&[
            "voxelize",
            "builtin:twisted_bar",
            "--res",
            res,
            "-o",
            "x.vti",
        ]);
        assert!(!ok && err.contains("--res"), "{res}: {err}");
    }
}

#[test]
fn voxelize_writes_a_vti() {
    let out = std::env::temp_dir().join(format!("isovox-cli-{}-bar.vti", std::process::id()));
    let (ok, stdout, err) = isovox(&[
        "voxelize",
        "builtin:twisted_bar",
        "--res",
        "8x8x24",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("8x8x24 voxels") && stdout.contains("Newton iterations per voxel mean"),
        "{stdout}"
    );
    let bytes = std::fs::read(&out).unwrap();
    let text = String::from_utf8_lossy(&bytes[..600.min(bytes.len())]);
    assert!(
        text.contains("WholeExtent=\"0 7 0 7 0 23\"") && text.contains("Name=\"valid\""),
        "{text}"
    );
    // Two raw arrays: 1536 f32 + 1536 u8, each behind an 8-byte count.
    let tail = 8 + 1536 * 4 + 8 + 1536;
    assert!(bytes.len() > tail);
    let _ = std::fs::remove_file(out);
}
