//! `isovox animate` as a user runs it, on a two-level IFEM result written here
//! (`isovox-core/tests/support/two_level_ifem.rs`): a frame per level in one colour range,
//! differing exactly where the levels differ; an orbit's frames; bad levels as clear errors.
#![allow(clippy::unwrap_used)]

#[path = "../../isovox-core/tests/support/two_level_ifem.rs"]
mod two_level_ifem;

mod common;

use common::*;
use glam::DVec3;
use isovox_core::formats::ifem::read_ifem;
use isovox_core::raycast::View;
use isovox_core::scene::{ModelSource, Scene};
use std::path::{Path, PathBuf};
use two_level_ifem::{CHANGED_FROM_X, FIELD};

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `frames.txt` without its `#` header lines, and the header.
fn frame_list(dir: &Path) -> (Vec<String>, String) {
    let text = std::fs::read_to_string(dir.join("frames.txt")).unwrap();
    let (header, lines): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with('#'));
    (
        lines.into_iter().map(str::to_string).collect(),
        header.join("\n"),
    )
}

fn pixels(path: PathBuf) -> Vec<[u8; 4]> {
    isovox_eval::read_png(path)
        .unwrap()
        .pixels()
        .map(|p| p.0)
        .collect()
}

/// The ray parameters where `o + t d` is inside the unit cube, or `None` where it misses.
fn unit_cube_span(o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (lo, hi) = ((0.0 - o[a]) / d[a], (1.0 - o[a]) / d[a]);
        t0 = t0.max(lo.min(hi));
        t1 = t1.min(lo.max(hi));
    }
    (t0 < t1).then_some((t0, t1))
}

/// Where a pixel's ray runs in the model: nowhere, only where both levels' fields agree
/// (x <= 0.5 - margin everywhere inside), or into the changed part first (it enters at
/// x >= 0.5 + margin). Rays between are neither.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Seen {
    Nothing,
    Unchanged,
    ChangedFirst,
    Between,
}

#[test]
fn levels_make_a_frame_each_that_differ_exactly_where_the_levels_differ() {
    let file = two_level_ifem::write("animate-levels");
    let dir = file.parent().unwrap().join("frames");
    let (f, d) = (file.to_str().unwrap(), dir.to_str().unwrap());
    let (ok, out, err) = isovox(&["animate", f, "--levels", "0..1", "--size", "64x48", "-o", d]);
    let level_0 = read_ifem(&file, FIELD, Some(0), None).unwrap();
    let names = files_in(&dir);
    let (list, header) = frame_list(&dir);
    let (a, b) = (
        pixels(dir.join("frame_0000.png")),
        pixels(dir.join("frame_0001.png")),
    );
    two_level_ifem::remove(&file);
    assert!(ok, "{err}");
    assert_eq!(names, ["frame_0000.png", "frame_0001.png", "frames.txt"]);
    assert_eq!(list, ["frame_0000.png 0 0", "frame_0001.png 1 1"]);
    let union = "colour range [0, 3.75]";
    assert!(
        header.contains(union) && header.contains("union of the levels' field ranges"),
        "{header}"
    );
    for line in [
        "frame 1/2: level 0 ->",
        "frame 2/2: level 1 ->",
        "make a video: ffmpeg -framerate 10 -i '",
        "frame_%04d.png'",
    ] {
        assert!(out.contains(line), "{line}: {out}");
    }
    assert!(out.contains(union), "the colour range is said: {out}");

    // The frames' camera: the one `animate` fits to the model ([`Scene::for_model`]). The
    // model is the unit cube with x = u, and the fields agree exactly (the same Bezier
    // coefficients, the same transfer function) on the elements with x <= 0.5. The geometry,
    // and so every ray's segments and samples, is the same at both levels; a sample's point
    // lies within the pixel's frustum of the ray (the direct method's Newton stop), well
    // within `margin` here. So a pixel whose ray stays at x < 0.5 - margin composites the same
    // values in the same order: bit for bit the same colour. One whose ray enters at
    // x > 0.5 + margin sees the changed field first, 2 higher on most of it, which the
    // transfer function over the union of the ranges shows in other colours.
    let source = ModelSource::Builtin {
        name: "x".into(),
        derived: None,
    };
    let scene = Scene::for_model(source, &level_0);
    let view = View::with_size(&scene.camera, 64, 48);
    let margin = 0.08;
    let count = |want: Seen| {
        let mut n = (0, 0);
        for py in 0..48 {
            for px in 0..64 {
                let (o, dir) = view.ray(px, py);
                let seen = match unit_cube_span(o, dir) {
                    None => Seen::Nothing,
                    Some((t0, t1)) => {
                        let (x0, x1) = ((o + t0 * dir).x, (o + t1 * dir).x);
                        if x0.max(x1) < CHANGED_FROM_X - margin {
                            Seen::Unchanged
                        } else if x0 > CHANGED_FROM_X + margin {
                            Seen::ChangedFirst
                        } else {
                            Seen::Between
                        }
                    }
                };
                if seen == want {
                    let i = (px + 64 * py) as usize;
                    n.0 += 1;
                    n.1 += usize::from(a[i] != b[i]);
                }
            }
        }
        n
    };
    let (nothing, unchanged, changed) = (
        count(Seen::Nothing),
        count(Seen::Unchanged),
        count(Seen::ChangedFirst),
    );
    assert_eq!(nothing.1, 0, "background: {nothing:?}");
    assert!(unchanged.0 > 150, "{unchanged:?} pixels see only x < 0.42");
    assert_eq!(unchanged.1, 0, "{unchanged:?}: bit for bit the same");
    assert!(changed.0 > 150, "{changed:?} pixels see x > 0.58 first");
    assert!(
        changed.1 * 10 >= changed.0 * 9,
        "{changed:?}: most of the changed part looks different"
    );
}

#[test]
fn an_orbit_makes_frames_that_differ_from_each_other() {
    let file = two_level_ifem::write("animate-orbit");
    let dir = file.parent().unwrap().join("orbit");
    let (f, d) = (file.to_str().unwrap(), dir.to_str().unwrap());
    let (ok, out, err) = isovox(&["animate", f, "--orbit", "4", "--size", "64x48", "-o", d]);
    let names = files_in(&dir);
    let (list, header) = frame_list(&dir);
    let frames: Vec<Vec<[u8; 4]>> = (0..4)
        .map(|k| pixels(dir.join(format!("frame_{k:04}.png"))))
        .collect();
    two_level_ifem::remove(&file);
    assert!(ok, "{err}");
    assert_eq!(
        names,
        [
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "frame_0003.png",
            "frames.txt"
        ]
    );
    assert_eq!(
        list,
        [
            "frame_0000.png 0 0",
            "frame_0001.png 1 90",
            "frame_0002.png 2 180",
            "frame_0003.png 3 270"
        ]
    );
    assert!(header.contains("angle_deg"), "{header}");
    assert!(out.contains("frame 4/4: 270.0 degrees"), "{out}");
    for i in 0..4 {
        for j in i + 1..4 {
            let differ = frames[i]
                .iter()
                .zip(&frames[j])
                .filter(|(p, q)| p != q)
                .count();
            assert!(differ > 100, "frames {i} and {j}: {differ} pixels differ");
        }
    }
}

#[test]
fn bad_levels_are_clear_errors() {
    let file = two_level_ifem::write("animate-errors");
    let dir = file.parent().unwrap().join("bad");
    let (f, d) = (file.to_str().unwrap(), dir.to_str().unwrap());
    let runs = [
        (
            vec!["--levels", "0..3"],
            "--levels: field 's' has no level 3; its levels are 0, 1",
        ),
        (
            vec!["--orbit", "2", "--level", "5"],
            "level 5 does not exist; the file has levels 0, 1",
        ),
        (vec!["--levels", "1..0"], "comes before the first"),
        (
            vec!["--levels", "0..1", "--orbit", "2"],
            "cannot be used with",
        ),
    ];
    let outcomes: Vec<_> = runs
        .iter()
        .map(|(extra, _)| {
            let mut args = vec!["animate", f, "-o", d, "--size", "16x12"];
            args.extend(extra);
            isovox(&args)
        })
        .collect();
    let builtin = isovox(&["animate", "builtin:c0_block", "-o", d]);
    two_level_ifem::remove(&file);
    for ((extra, expected), (ok, _, err)) in runs.iter().zip(outcomes) {
        assert!(!ok && err.contains(expected), "{extra:?}: {err}");
    }
    let (ok, _, err) = builtin;
    assert!(
        !ok && err.contains("not an IFEM HDF5 result") && err.contains("--orbit N"),
        "{err}"
    );
}
