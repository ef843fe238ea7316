//! Scene files: every committed scene parses and validates, `to_toml` round-trips, defaults,
//! model paths, the default and fitted scenes, methods, built-in and file models, clipping
//! planes, shading, isosurfaces and slices, scalar interpolation and the colour legend.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::LoadError;
use isovox_core::scene::{
    self, Camera, Method, ModelSource, RenderSettings, Scene, TransferFunctionSpec, VoxelResolution,
};
use std::path::{Path, PathBuf};

mod scene_common;

use scene_common::*;

#[test]
fn base_scene_is_valid() {
    let s = parse(BASE).expect("BASE parses");
    assert_eq!(
        s.model,
        ModelSource::Builtin {
            name: "twisted_bar".into(),
            derived: None,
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
        if let ModelSource::Builtin { name, .. } = &s.model {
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
        ModelSource::Builtin { name, .. } => name.clone(),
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
            name: "twisted_bar".into(),
            derived: None,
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
        displacement: None,
        derived: None,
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
            derived: None,
        },
        &bar,
    );
    assert_eq!(b.render.step, bar.size() / 200.0);
    assert!(b.camera.eye().distance(bar.bbox().center()) > 0.5 * bar.bbox().diagonal());
    b.load_model().expect("the built-in loads");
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
fn auto_runs_the_thin_method_pre_integrated() {
    let auto = RenderSettings {
        method: Method::Auto,
        ..Default::default()
    };
    let run = auto.resolved();
    assert_eq!(run.method, Method::ThinBoundaryAccurate);
    assert!(run.pre_integration);
    // Nothing else changes, and every other method runs as given.
    let thin = RenderSettings {
        method: Method::ThinBoundaryAccurate,
        pre_integration: true,
        ..auto.clone()
    };
    assert_eq!(run, thin);
    for m in Method::ALL.into_iter().filter(|&m| m != Method::Auto) {
        let s = RenderSettings {
            method: m,
            ..Default::default()
        };
        assert_eq!(s.resolved(), s, "{m}");
        assert_eq!(m.resolved(), m);
    }
    // The policies treat `auto` as the method it runs.
    let a = Method::Auto;
    let t = Method::AUTO;
    assert_eq!(
        (
            a.samples_grid(),
            a.needs_intersections(),
            a.takes_boundary_layer()
        ),
        (
            t.samples_grid(),
            t.needs_intersections(),
            t.takes_boundary_layer()
        )
    );
    assert_eq!(
        (a.is_hybrid(), a.levels_needed(6)),
        (t.is_hybrid(), t.levels_needed(6))
    );
    assert_eq!(a.specialised((1e-3, 2e-3), 1.5e-3), t);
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
        derived: None,
    }
    .load()
    .expect("a parametrised built-in loads");
    assert_eq!(beam.model.blocks.len(), 12);
    let unknown = ModelSource::Builtin {
        name: "nope".into(),
        derived: None,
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

/// Isosurfaces (`[[render.isosurface]]`) and slices (`[[render.slice]]`): parsed with their
/// defaults (the transfer function's colour, opaque), round-tripped through `to_toml`, and not
/// written where there are none. Their errors are in `scene_errors.rs`.
#[test]
fn isosurfaces_and_slices_parse_and_round_trip() {
    use isovox_core::scene::{Isosurface, Slice};
    let text = with_render_tables(
        "[[render.isosurface]]\nvalue = 0.25\ncolor = [1.0, 0.5, 0.0]\nopacity = 0.4\n\n\
         [[render.isosurface]]\nvalue = -3.5e2\n\n\
         [[render.slice]]\norigin = [0.0, 0.1, 0.0]\nnormal = [0.0, 2.0, 0.0]\n",
    );
    let s = parse(&text).expect("parses");
    assert_eq!(
        s.render.isosurfaces,
        [
            Isosurface {
                value: 0.25,
                color: Some([1.0, 0.5, 0.0]),
                opacity: 0.4,
            },
            Isosurface::at(-350.0),
        ]
    );
    assert_eq!(
        s.render.slices,
        [Slice {
            origin: [0.0, 0.1, 0.0],
            normal: [0.0, 2.0, 0.0],
        }]
    );
    let (n, c) = s.render.slices[0].unit();
    assert!((n - DVec3::Y).length() < 1e-15 && (c - 0.1).abs() < 1e-15);
    // The other settings are untouched by the new tables.
    let base = parse(BASE).unwrap();
    assert_eq!(
        RenderSettings {
            isosurfaces: Vec::new(),
            slices: Vec::new(),
            ..s.render.clone()
        },
        base.render
    );
    let written = s.to_toml();
    assert_eq!(parse(&written).expect("round trip"), s, "{written}");
    // The defaults are left out: the second isosurface is its value alone.
    assert_eq!(
        written.matches("[[render.isosurface]]").count(),
        2,
        "{written}"
    );
    assert_eq!(written.matches("opacity").count(), 1, "{written}");
    assert_eq!(written.matches("color").count(), 1, "{written}");
    assert_eq!(written.matches("[[render.slice]]").count(), 1, "{written}");
    // Without them: none, and nothing written.
    assert!(base.render.isosurfaces.is_empty() && base.render.slices.is_empty());
    let plain = base.to_toml();
    assert!(
        !plain.contains("isosurface") && !plain.contains("slice"),
        "{plain}"
    );
    let default = Scene::default_scene().to_toml();
    assert!(
        !default.contains("isosurface") && !default.contains("slice"),
        "{default}"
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

/// The colour legend (`render.legend`): off unless asked, round-tripped, written only when on
/// (so that scene files and the sweep's reference keys stay as they were), and a value that is
/// no boolean named by its key.
#[test]
fn the_legend_parses_round_trips_and_fails_by_key() {
    let base = parse(BASE).unwrap();
    assert!(!base.render.legend);
    assert!(!base.to_toml().contains("legend"), "{}", base.to_toml());
    assert!(!Scene::default_scene().to_toml().contains("legend"));
    let text = variant(
        "standard_length = 0.008\n",
        "standard_length = 0.008\nlegend = true\n",
    );
    let s = parse(&text).expect("parses");
    assert!(s.render.legend);
    let written = s.to_toml();
    assert_eq!(written.matches("legend = true").count(), 1, "{written}");
    assert_eq!(parse(&written).expect("round trip"), s);
    // Nothing else changes with it.
    assert_eq!(
        RenderSettings {
            legend: false,
            ..s.render.clone()
        },
        base.render
    );
    expect_error(
        &variant(
            "standard_length = 0.008\n",
            "standard_length = 0.008\nlegend = \"yes\"\n",
        ),
        "render.legend",
        "invalid type: string \"yes\", expected a boolean",
    );
}
