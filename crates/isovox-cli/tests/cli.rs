//! The command line as a user runs it: `isovox info` on every file in `../shared/data` and on
//! every built-in model and scene; bad input exits non-zero with the file, place and problem.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use std::path::Path;

#[test]
fn info_on_every_shared_file() {
    let Some(dir) = shared_data() else { return };
    // (file, blocks, total control points), from ../shared/data/SOURCES.md; (interfaces,
    // boundary faces, components), counted by the core's topology test, here with the field
    // these files show, their scaled Jacobian: an interface it jumps across splits a component
    // (the cubes' is 1 everywhere; 3d_uneven's two parametrisations meet at an angle).
    let expect = [
        ("gotools-data__two_vols.g2", 2, 16, (1, 10, 1)),
        ("gotools-data__vols.g2", 6, 48, (5, 26, 1)),
        ("ifem-elasticity__annulus3D.g2", 1, 20, (0, 6, 1)),
        ("ifem-elasticity__cylinder.g2", 1, 630, (1, 4, 1)),
        ("ifem__3d_uneven.g2", 2, 126, (1, 10, 2)),
        ("ifem__backstep-4.g2", 4, 32, (3, 18, 1)),
    ];
    for (file, blocks, ctrl, (interfaces, boundary, components)) in expect {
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
        let topology = format!(
            "topology: {blocks} block(s), {interfaces} interface(s), {boundary} boundary face(s), 0 degenerate face(s), {components} component(s), 0 non-conforming contact(s)"
        );
        assert!(out.contains(&topology), "{file}: {out}");
        assert_eq!(
            out.contains("the shown field jumps across 1 of the interfaces"),
            components == 2,
            "{file}: {out}"
        );
        // The point-location hierarchy holds every block.
        let index = format!("spatial index, blocks (with their seed grids): {blocks} item(s)");
        assert!(out.contains(&index), "{file}: {out}");
        assert!(
            out.contains("spatial index, boundary sub-patches"),
            "{file}: {out}"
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
        if *name == "multi_block_part" {
            assert!(
                out.contains("topology: 22 block(s), 34 interface(s), 64 boundary face(s), 0 degenerate face(s), 1 component(s), 0 non-conforming contact(s)"),
                "{out}"
            );
        }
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

/// `isovox sweep --quick` on case A with three methods: the tables (2 rows per method), the CSV,
/// the plots, the row-5 images and the summary; the second run reads the cached reference and
/// measures the same dE (the renders are deterministic).
#[test]
fn sweep_quick_writes_tables_plots_and_images() {
    let out = std::env::temp_dir().join(format!("isovox-cli-{}-sweep", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = [
        "sweep",
        "a",
        "--quick",
        "--methods",
        "direct,voxelized,hybrid_direct_thin",
        "-o",
        out.to_str().unwrap(),
    ];
    let (ok, stdout, err) = isovox(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("rendered in"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("case_a_switchover.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 3 * 2, "{csv}");
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[0], "case_a_switchover");
        assert_eq!(f[14], "0", "non-finite pixels: {l}");
        assert_eq!(f[10], "3072", "pixels: {l}");
        let de_mean: f64 = f[7].parse().unwrap();
        assert!(de_mean.is_finite() && de_mean >= 0.0, "{l}");
    }
    // Steps 2x and 1x the scene's 0.008.
    assert!(lines[1].contains(",direct,0.016,") && lines[2].contains(",direct,0.008,"));
    for f in [
        "case_a_switchover.md",
        "case_a_switchover_de_vs_step.png",
        "case_a_switchover_de_vs_time.png",
        "summary.md",
        "case_a_switchover/reference.png",
        "case_a_switchover/direct.png",
        "case_a_switchover/direct_dE.png",
        "case_a_switchover/hybrid_direct_thin_ratio.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("case_a_switchover/direct_ratio.png").exists());
    let (ok, stdout2, err) = isovox(&args);
    assert!(ok, "{err}");
    assert!(stdout2.contains("cached"), "{stdout2}");
    let csv2 = std::fs::read_to_string(out.join("case_a_switchover.csv")).unwrap();
    let de = |c: &str| -> Vec<String> {
        c.lines()
            .skip(1)
            .map(|l| l.split(',').skip(6).take(3).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(de(&csv), de(&csv2));
    let _ = std::fs::remove_dir_all(&out);
}

/// `isovox sweep --isosurface` on case A at 32x24, 2 rows, with the direct method and two grid
/// methods: every method has its rows, with finite dE against a reference that draws the
/// isosurface too (it differs from the volume's reference), the direct rows meet the gates, and
/// the table, CSV and summary name the isosurface; a run without it names none.
#[test]
fn sweep_with_an_isosurface_times_every_method() {
    let out = std::env::temp_dir().join(format!("isovox-cli-{}-sweep-iso", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    let quick = ["sweep", "a", "--quick", "--size", "32x24", "-o", o];
    let methods = ["direct", "voxelized", "thick_boundary_accurate"];
    let (ok, stdout, err) = isovox(
        &[
            &quick[..],
            &["--isosurface", "55", "--methods", &methods.join(",")],
        ]
        .concat(),
    );
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(out.join("case_a_switchover.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2 * methods.len(), "{csv}");
    for m in methods {
        assert_eq!(rows.iter().filter(|f| f[1] == m).count(), 2, "{m}: {csv}");
    }
    for f in &rows {
        let (de_max, de_mean): (f64, f64) = (f[6].parse().unwrap(), f[7].parse().unwrap());
        assert!(de_max.is_finite() && de_mean.is_finite(), "{csv}");
        if f[1] == "direct" {
            assert!(de_max < 5.0 && de_mean < 1.0, "{csv}");
        }
        assert_eq!((f[14], f[18]), ("0", "isosurface 55 (opaque)"), "{csv}");
    }
    let md = std::fs::read_to_string(out.join("case_a_switchover.md")).unwrap();
    for part in [
        "Surfaces: every frame and the reference draw isosurface 55 (opaque).",
        "### direct, with isosurface 55 (opaque)",
        "### voxelized, with isosurface 55 (opaque)",
        "### thick_boundary_accurate, with isosurface 55 (opaque)",
    ] {
        assert!(
            md.contains(part) && stdout.contains(part),
            "lacks {part:?}:\n{md}"
        );
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("draw isosurface 55 (opaque)"), "{summary}");
    for m in methods {
        assert!(summary.contains(&format!("| {m} |")), "{m}: {summary}");
    }
    let with_iso = out.join("with_isosurface.png");
    std::fs::rename(out.join("case_a_switchover/reference.png"), &with_iso).unwrap();
    let (ok, _, err) = isovox(&[&quick[..], &["--methods", "direct"]].concat());
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(out.join("case_a_switchover.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",none")), "{csv}");
    let md = std::fs::read_to_string(out.join("case_a_switchover.md")).unwrap();
    assert!(!md.contains("Surfaces:") && !md.contains(", with "), "{md}");
    let volume = out.join("case_a_switchover/reference.png");
    let diff = out.join("diff.png");
    let (ok, text, err) = isovox(&[
        "diff",
        with_iso.to_str().unwrap(),
        volume.to_str().unwrap(),
        "-o",
        diff.to_str().unwrap(),
    ]);
    assert!(
        ok && text.contains(": fail"),
        "the references agree: {text}{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sweep_rejects_bad_arguments() {
    let o = std::env::temp_dir().join(format!("isovox-cli-{}-sweep-bad", std::process::id()));
    let o = o.to_str().unwrap();
    let (ok, _, err) = isovox(&["sweep", "e", "-o", o]);
    assert!(!ok && err.contains("unknown case 'e'"), "{err}");
    let (ok, _, err) = isovox(&["sweep", "a", "--methods", "reference", "-o", o]);
    assert!(
        !ok && err.contains("the reference is what every row is compared against"),
        "{err}"
    );
    let (ok, _, err) = isovox(&["sweep", "a", "--frames", "0", "-o", o]);
    assert!(!ok && err.contains("--frames"), "{err}");
    let (ok, _, err) = isovox(&["sweep", "missing.toml", "-o", o]);
    assert!(!ok && err.contains("missing.toml"), "{err}");
    let (ok, _, err) = isovox(&["sweep", "a", "--transparent-volume", "-o", o]);
    assert!(
        !ok && err
            .contains("--transparent-volume: case case_a_switchover draws no isosurface or slice"),
        "{err}"
    );
    let (ok, _, err) = isovox(&["sweep", "a", "--isosurface", "55,1,0", "-o", o]);
    assert!(
        !ok && err.contains("'55,1,0' for '--isosurface <VALUE[,R,G,B,A]>'"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(o);
}

/// The boundary layer is built for thin (the default), not with `--no-boundary-layer`, and never
/// for the voxelized method; `render` says which, with the layer's voxel count.
#[test]
fn render_builds_the_boundary_layer_only_where_it_is_taken() {
    let dir = std::env::temp_dir().join(format!("isovox-cli-layer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "--size", "64x48", "--grid", "16", "-o", out];
        args.extend_from_slice(extra);
        let (ok, stdout, stderr) = isovox(&args);
        assert!(ok, "render {extra:?} failed: {stderr}");
        format!("{stdout}{stderr}")
    };
    let layered = run(&["--method", "thin_boundary_accurate"]);
    let count: u64 = layered
        .split("boundary layer of ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no layer reported: {layered}"));
    assert!(count > 0, "{layered}");
    for extra in [
        &["--method", "thin_boundary_accurate", "--no-boundary-layer"][..],
        &["--method", "voxelized"][..],
        &["--method", "thick_boundary_accurate"][..],
    ] {
        let text = run(extra);
        assert!(text.contains("no boundary layer"), "{extra:?}: {text}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn generate_writes_builtins_as_g2_that_info_reads_back() {
    let dir = std::env::temp_dir().join(format!("isovox-cli-generate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A fixed name: the same bytes as its committed asset.
    let part = dir.join("part.g2");
    let (ok, _, err) = isovox(&[
        "generate",
        "builtin:multi_block_part",
        part.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let assets = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models"));
    for (written, asset) in [
        ("part.g2", "multi_block_part.g2"),
        ("part.field.g2", "multi_block_part.field.g2"),
    ] {
        assert!(
            std::fs::read(dir.join(written)).unwrap() == std::fs::read(assets.join(asset)).unwrap(),
            "{written} differs from {asset}"
        );
    }
    // A parametrised one: 2 x 2 x 3 one-element trilinear blocks, 8 control points each.
    let beam = dir.join("beam.g2");
    let (ok, out, err) = isovox(&[
        "generate",
        "twisted_beam_2x2x3_blocks",
        beam.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("12 block(s), 96 control points"), "{out}");
    let field = dir.join("beam.field.g2");
    let (ok, out, err) = isovox(&[
        "info",
        beam.to_str().unwrap(),
        "--field-file",
        field.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("12 block(s), 96 control points") && out.contains("field '"),
        "{out}"
    );
    let (ok, _, err) = isovox(&["generate", "twisted_beam_0x8x8", beam.to_str().unwrap()]);
    assert!(
        !ok && err.contains("twisted_beam_0x8x8") && err.contains("'0'"),
        "{err}"
    );
    let (ok, _, err) = isovox(&["info", "builtin:twisted_beam_8x8"]);
    assert!(!ok && err.contains("NXxNYxNZ"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn info_checks_a_stated_topology_against_the_geometry() {
    // Two unit cubes side by side along x, written by the core's G+Smo writer; the file states
    // their interface with v reversed (face map 2: the first face direction flipped), and an interface that is not there.
    let cube = |x0: f64| {
        let knots =
            [0, 1, 2].map(|_| isovox_core::KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], 2).unwrap());
        let mut c = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    c.extend([x0 + i as f64, j as f64, k as f64]);
                }
            }
        }
        isovox_core::SplineVolume::new(knots, 3, c, None).unwrap()
    };
    let xml = isovox_core::formats::gismo::write_gismo([&cube(0.0), &cube(1.0)]);
    let mp = "<MultiPatch parDim=\"3\">\n<patches type=\"id_range\">0 1</patches>\n<interfaces>0 2 1 1 0 1 2 1 0 1\n0 1 1 2 0 1 2 1 1 1</interfaces>\n</MultiPatch>\n";
    let lines = xml.lines().count();
    let text = format!(
        "<!-- comment first, as in G+Smo's fichera.xml -->\n<?xml version=\"1.0\"?>\n{}",
        xml.replace("</xml>\n", &format!("{mp}</xml>\n"))
    );
    let path = std::env::temp_dir().join(format!("isovox-cli-{}-stated.xml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let (ok, out, err) = isovox(&["info", path.to_str().unwrap()]);
    std::fs::remove_file(&path).unwrap();
    assert!(ok, "{err}");
    assert!(
        out.contains("topology: 2 block(s), 1 interface(s), 10 boundary face(s)"),
        "{out}"
    );
    // The <MultiPatch> is on line lines + 2 (two lines before the writer's text, whose last
    // line `</xml>` follows it); the interfaces one and two lines further.
    let at = lines + 2;
    assert!(
        out.contains(&format!("stated topology (line {at}): 2 interface(s), 0 boundary face(s): 2 disagreement(s) with the geometry")),
        "{out}"
    );
    assert!(
        out.contains(&format!("line {}: stated interface block 0 umax - block 1 umin (face map 2) coincides only under face map 0", at + 2)),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "line {}: stated interface block 0 umin - block 1 umax: the faces do not coincide",
            at + 3
        )),
        "{out}"
    );
}

#[test]
fn derived_fields_on_the_command_line() {
    let out_dir = std::env::temp_dir().join("isovox-cli-derived");
    std::fs::create_dir_all(&out_dir).unwrap();
    let png = out_dir.join("sj.png");
    let (ok, out, err) = isovox(&[
        "render",
        "builtin:twisted_bar",
        "--derived",
        "scaled_jacobian",
        "--legend",
        "--size",
        "64x48",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("0 non-finite pixels"), "{out}");
    let (ok, out, err) = isovox(&[
        "info",
        "builtin:left_handed_block",
        "--derived",
        "det_jacobian",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("shown: det J (det_jacobian), range [-"),
        "{out}"
    );
    let (ok, _, err) = isovox(&["info", "builtin:twisted_bar", "--derived", "quality"]);
    assert!(
        !ok && err.contains("'quality' is not a derived field") && err.contains("scaled_jacobian"),
        "{err}"
    );
    // Every shared file renders with its default shown field and a legend, without a
    // non-finite pixel; one without a field shows its scaled Jacobian, and says so.
    let Some(dir) = shared_data() else { return };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "g2" || e == "hdf5"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "{files:?}");
    for f in files {
        let mut args = vec!["render", f.to_str().unwrap(), "--legend", "--size", "48x36"];
        let hdf5 = f.extension().is_some_and(|e| e == "hdf5");
        if hdf5 {
            args.extend(["--field", "p-rec"]);
        }
        args.extend(["-o", png.to_str().unwrap()]);
        let (ok, out, err) = isovox(&args);
        assert!(ok, "{f:?}: {err}");
        assert!(out.contains("0 non-finite pixels"), "{f:?}: {out}");
        assert_eq!(
            err.contains("showing its scaled Jacobian"),
            !hdf5,
            "{f:?}: {err}"
        );
    }
}
