//! Fuzzing the scene TOML parser and the IFEM HDF5 reader: mutated, truncated and random input
//! never panics, never hangs, and every error names the file and says something; plus the
//! hand-made scene cases that `tests/scene*.rs` do not already cover, with their exact text.
//! (`tests/malformed.rs` fuzzes the `.g2` and G+Smo readers.)
#![allow(clippy::unwrap_used)]

mod common;

use common::{data_dir, ifem_file};

use isovox_core::LoadError;
use isovox_core::formats::ifem::{list_fields, read_ifem};
use isovox_core::scene::{CASES, Scene, TfDomain, TransferFunctionSpec};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const SCENE: &str = "m.toml";

/// Parses scene text as `m.toml`, checking the properties every input must have: bounded time,
/// an error that names the file and says something, and (for an accepted scene) a TOML form
/// that parses back to the same scene and a transfer function that resolves to a finite domain
/// even on a constant field.
fn parse_checked(text: &str) -> Result<Scene, String> {
    let t = Instant::now();
    let r = Scene::from_str(text, SCENE);
    let elapsed = t.elapsed();
    assert!(elapsed < Duration::from_secs(1), "{elapsed:?} for {text:?}");
    match r {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("m.toml: ") && msg.len() > "m.toml: ".len() + 3,
                "{msg:?} for {text:?}"
            );
            Err(msg)
        }
        Ok(s) => {
            let again = Scene::from_str(&s.to_toml(), SCENE)
                .unwrap_or_else(|e| panic!("{e}\n{}\nfrom {text:?}", s.to_toml()));
            assert_eq!(again, s, "round trip of {text:?}");
            for range in [
                Some((0.0, 1.0)),
                Some((3.0, 3.0)),
                Some((-1e300, 1e300)),
                None,
            ] {
                let tf = s
                    .transfer_function(range)
                    .unwrap_or_else(|e| panic!("{range:?}: {e} for {text:?}"));
                let (lo, hi) = tf.domain();
                assert!(lo.is_finite() && hi.is_finite() && hi > lo, "{lo} {hi}");
            }
            Ok(s)
        }
    }
}

/// Byte spans of the numbers in `text` (`-1.5e-3`, `512`), outside comments and strings.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    let (mut in_comment, mut in_string) = (false, false);
    while i < b.len() {
        let c = b[i];
        if in_comment {
            in_comment = c != b'\n';
        } else if in_string {
            in_string = c != b'"';
        } else if c == b'#' {
            in_comment = true;
        } else if c == b'"' {
            in_string = true;
        } else if c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            // Not inside a key such as `case_a` (the previous byte is a separator).
            let prev = if i == 0 { b' ' } else { b[i - 1] };
            if !(prev.is_ascii_alphanumeric() || prev == b'_') {
                let start = i;
                i += 1;
                while i < b.len()
                    && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'+' | b'-'))
                {
                    i += 1;
                }
                spans.push((start, i));
                continue;
            }
        }
        i += 1;
    }
    spans
}

const SCENE_REPLACEMENTS: [&str; 20] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "0.0",
    "1",
    "1e308",
    "-1e308",
    "1e-320",
    "18446744073709551616",
    "4294967296",
    "100000",
    "4096",
    "\"x\"",
    "[]",
    "[[]]",
    "{}",
    "true",
    "180.0",
];

fn scene_texts() -> Vec<&'static str> {
    CASES.iter().map(|c| c.3).collect()
}

#[test]
fn the_embedded_cases_pass_the_checks() {
    for text in scene_texts() {
        parse_checked(text).unwrap();
        assert!(number_spans(text).len() > 10);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::with_cases(256) })]

    #[test]
    fn scene_number_replacements_never_panic(
        case in 0usize..4,
        ops in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..20), 1..4),
    ) {
        let mut text = scene_texts()[case].to_string();
        for (at, r) in ops {
            let spans = number_spans(&text);
            if spans.is_empty() { break; }
            let (a, b) = spans[at.index(spans.len())];
            text.replace_range(a..b, SCENE_REPLACEMENTS[r]);
        }
        let _ = parse_checked(&text);
    }

    #[test]
    fn scene_token_replacements_never_panic(
        case in 0usize..4,
        ops in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..20), 1..4),
    ) {
        // Pieces between spaces: keys, `=`, values, array parts, headers.
        let mut toks: Vec<String> = scene_texts()[case].split(' ').map(str::to_string).collect();
        for (at, r) in ops {
            let i = at.index(toks.len());
            toks[i] = SCENE_REPLACEMENTS[r].to_string();
        }
        let _ = parse_checked(&toks.join(" "));
    }

    #[test]
    fn scene_truncations_and_random_bytes_never_panic(
        case in 0usize..4,
        cut in any::<prop::sample::Index>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..256),
        tail in "[\\[\\]a-z_=.,0-9\" \n-]{0,120}",
    ) {
        let text = scene_texts()[case];
        let mut at = cut.index(text.len() + 1);
        while !text.is_char_boundary(at) { at -= 1; }
        let _ = parse_checked(&text[..at]);
        let _ = parse_checked(&String::from_utf8_lossy(&bytes));
        let _ = parse_checked(&format!("{}{tail}", &text[..at]));
        let _ = parse_checked(&format!("[model]\nbuiltin = \"twisted_bar\"\n[camera]\neye = [1.0, 0.0, 0.0]\n{tail}"));
    }
}

// ---- Hand-made scene cases (those `tests/scene*.rs` lack) ----

const BASE: &str = r#"[model]
builtin = "twisted_bar"

[camera]
eye = [1.0, 0.2, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 45.0

[transfer_function]
points = [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0, 1.0]]

[render]
step = 0.008
supersampling = 20
voxel_resolution = 512
"#;

fn variant(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?}");
    BASE.replacen(from, to, 1)
}

/// The error of `BASE` with `from` replaced by `to`, which must read exactly `expected`.
fn expect(from: &str, to: &str, expected: &str) {
    let e = parse_checked(&variant(from, to)).expect_err(to);
    assert_eq!(e, expected, "for {to:?}");
}

#[test]
fn bad_render_values_are_exact_errors() {
    parse_checked(BASE).unwrap();
    let step = "step = 0.008";
    expect(
        step,
        "step = nan",
        "m.toml: line 14, token 'render.step': step NaN must be finite and > 0",
    );
    expect(
        step,
        "step = -inf",
        "m.toml: line 14, token 'render.step': step -inf must be finite and > 0",
    );
    expect(
        step,
        "step = \"fine\"",
        "m.toml: line 14, token 'render.step': invalid type: string \"fine\", expected f64",
    );
    let vr = "voxel_resolution = 512";
    expect(
        vr,
        "voxel_resolution = 100000",
        "m.toml: line 16, token 'render.voxel_resolution': 100000 voxels is outside 1..=4096",
    );
    expect(
        vr,
        "voxel_resolution = -1",
        "m.toml: line 16, token 'render.voxel_resolution': a voxel count N or [nx, ny, nz]",
    );
    expect(
        vr,
        "voxel_resolution = [64, 0, 64]",
        "m.toml: line 16, token 'render.voxel_resolution[1]': 0 voxels is outside 1..=4096",
    );
    expect(
        vr,
        "voxel_resolution = [64, 64]",
        "m.toml: line 16, token 'render.voxel_resolution': a voxel count N or [nx, ny, nz]",
    );
    expect(
        "supersampling = 20",
        "supersampling = -1",
        "m.toml: line 15, token 'render.supersampling': invalid value: integer `-1`, expected u32",
    );
    // No extra samples between two samples is a valid choice (plain ray marching).
    let s = parse_checked(&variant("supersampling = 20", "supersampling = 0")).unwrap();
    assert_eq!(s.render.supersampling, 0);
}

#[test]
fn bad_cameras_are_exact_errors() {
    let eye = "eye = [1.0, 0.2, 0.0]";
    expect(
        eye,
        "eye = [1e308, 1e308, 0.0]",
        "m.toml: line 6, token 'camera.target': the distance from the eye [1e308, 1e308, 0.0] to the target [0.0, 0.0, 0.0] is not finite: the coordinates are too large",
    );
    // Each coordinate finite, the difference not.
    let e = parse_checked(&BASE.replacen(
        &format!("{eye}\ntarget = [0.0, 0.0, 0.0]"),
        "eye = [-1e308, 0.0, 0.0]\ntarget = [1e308, 0.0, 0.0]",
        1,
    ))
    .expect_err("overflow");
    assert_eq!(
        e,
        "m.toml: line 6, token 'camera.target': the distance from the eye [-1e308, 0.0, 0.0] to the target [1e308, 0.0, 0.0] is not finite: the coordinates are too large"
    );
    // The eye far out: a valid (if useless) camera, not "equals the eye"; but from 1e154 on
    // the distance overflows in f64 (and the view direction with it).
    let s = parse_checked(&variant(eye, "eye = [1e100, 1e100, 1e100]")).unwrap();
    assert_eq!(s.camera.eye, [1e100; 3]);
    expect(
        eye,
        "eye = [1e160, 0.0, 0.0]",
        "m.toml: line 6, token 'camera.target': the distance from the eye [1e160, 0.0, 0.0] to the target [0.0, 0.0, 0.0] is not finite: the coordinates are too large",
    );
    // Eye == target far from the origin.
    let far = "eye = [1e300, 1e300, 1e300]\ntarget = [1e300, 1e300, 1e300]";
    let e = parse_checked(&BASE.replacen(&format!("{eye}\ntarget = [0.0, 0.0, 0.0]"), far, 1))
        .expect_err("eye == target");
    assert_eq!(
        e,
        "m.toml: line 6, token 'camera.target': the target [1e300, 1e300, 1e300] equals the eye: no view direction"
    );
    // A huge up vector is a direction like any other.
    let s = parse_checked(&variant("up = [0.0, 1.0, 0.0]", "up = [0.0, 1e308, 1e308]")).unwrap();
    assert_eq!(s.camera.up, [0.0, 1e308, 1e308]);
    expect(
        "up = [0.0, 1.0, 0.0]",
        "up = [1e308, 2e307, 0.0]",
        "m.toml: line 7, token 'camera.up': the up vector [1e308, 2e307, 0.0] is parallel to the view direction [-0.9805806756909201, -0.19611613513818404, 0.0]",
    );
    expect(
        "fov_y_deg = 45.0",
        "fov_y_deg = -45.0",
        "m.toml: line 8, token 'camera.fov_y_deg': the field of view -45 must be in (0, 180) degrees",
    );
    expect(
        "fov_y_deg = 45.0",
        "fov_y_deg = 180.0",
        "m.toml: line 8, token 'camera.fov_y_deg': the field of view 180 must be in (0, 180) degrees",
    );
    expect(
        "fov_y_deg = 45.0",
        "fov_y_deg = 0",
        "m.toml: line 8, token 'camera.fov_y_deg': the field of view 0 must be in (0, 180) degrees",
    );
}

#[test]
fn bad_transfer_functions_are_exact_errors() {
    let pts = "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0, 1.0]]";
    expect(
        pts,
        "points = [[0.5, 0.0, 0.0, 1.0, 0.0], [0.2, 1.0, 0.0, 0.0, 1.0]]",
        "m.toml: line 11, token 'transfer_function.points[1][0]': value 0.2 is below the previous 0.5: points must be sorted by value",
    );
    expect(
        pts,
        "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, nan, 0.0, 0.0, 1.0]]",
        "m.toml: line 11, token 'transfer_function.points[1][1]': colour channel NaN is outside [0, 1]",
    );
    expect(
        pts,
        "points = [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0, 2.0]]",
        "m.toml: line 11, token 'transfer_function.points[1][4]': alpha 2 is outside [0, 1]",
    );
    expect(
        pts,
        "points = []",
        "m.toml: line 11, token 'transfer_function.points': needs at least 2 points, got 0",
    );
    expect(
        pts,
        "points = [[0.0, 0.0, 0.0, 1.0]]",
        "m.toml: line 11, token 'transfer_function.points[0]': invalid length 4, expected an array of length 5",
    );
    expect(
        pts,
        &format!("range = [nan, 1.0]\n{pts}"),
        "m.toml: line 11, token 'transfer_function.range': range [NaN, 1] must be finite with lo < hi",
    );
    // The widest finite range still maps the points to finite values (`hi - lo` overflows).
    let s = parse_checked(&variant(pts, &format!("range = [-1e308, 1e308]\n{pts}"))).unwrap();
    assert_eq!(s.transfer_function(None).unwrap().domain(), (-1e308, 1e308));
}

#[test]
fn constant_and_non_finite_field_ranges() {
    let spec = TransferFunctionSpec::Points {
        points: vec![[0.0, 0.2, 0.4, 0.6, 0.5], [1.0, 1.0, 1.0, 1.0, 1.0]],
        domain: TfDomain::Normalized,
        range: None,
    };
    // A constant field shows the low end's colour; the domain stays finite and non-empty, also
    // in f32 and for large magnitudes (2e20 + 0.5 == 2e20 in f64).
    for c in [0.0, 3.0, -7.5, 2e20, -1e300, 1e-30] {
        let tf = spec.resolve(Some((c, c))).unwrap();
        let (lo, hi) = tf.domain();
        assert_eq!(lo, c);
        assert!(hi > lo, "{c}: {lo} {hi}");
        if c.abs() < f32::MAX as f64 {
            assert!((hi as f32) > (lo as f32), "{c}: {lo} {hi} in f32");
        }
        assert_eq!(tf.eval(c), [0.2, 0.4, 0.6, 0.5], "{c}");
        // Widening is idempotent: the widened range, given back, stays as it is.
        assert_eq!(
            spec.resolve(Some((lo, hi))).unwrap().domain(),
            (lo, hi),
            "{c}"
        );
    }
    // At the top of the f64 range the widening goes downwards.
    let tf = spec.resolve(Some((f64::MAX, f64::MAX))).unwrap();
    assert!(tf.domain().0 < f64::MAX && tf.domain().1 == f64::MAX);
    // A range narrow for its magnitude (f32 would see nothing) is widened the same way.
    let (lo, hi) = spec.resolve(Some((1e6, 1e6 + 1e-6))).unwrap().domain();
    assert!(lo == 1e6 && (hi - (1e6 + 10.0)).abs() < 1e-6, "{lo} {hi}");
    // Half that width is kept as it is.
    assert_eq!(
        spec.resolve(Some((1e6, 1e6 + 6.0))).unwrap().domain(),
        (1e6, 1e6 + 6.0)
    );
    let e = spec.resolve(Some((f64::NAN, 1.0))).unwrap_err();
    assert_eq!(e.to_string(), "the value range [NaN, 1] is not finite");
    let e = spec.resolve(Some((2.0, 1.0))).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the value range [2, 1] is reversed (lo > hi)"
    );
}

#[test]
fn a_scene_naming_a_missing_model_names_the_path() {
    let dir = std::env::temp_dir().join(format!("isovox-fuzz-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        BASE.replacen(
            "builtin = \"twisted_bar\"",
            "path = \"models/gone.g2\"\nfield_path = \"gone.field.g2\"",
            1,
        ),
    )
    .unwrap();
    let s = Scene::load(&scene).unwrap();
    let e = s.load_model().unwrap_err();
    let _ = std::fs::remove_dir_all(&dir);
    let want = dir.join("models/gone.g2");
    assert!(
        matches!(&e, LoadError::Io { path, .. } if *path == want),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with(&format!("{}: cannot read: ", want.display())),
        "{e}"
    );
}

// ---- IFEM HDF5 ----

fn small_file() -> Vec<u8> {
    ifem_file(&[
        ("good", (0..8).map(f64::from).collect()),
        ("bad", vec![1.0; 7]),
    ])
}

/// A scratch directory for this process and `tag`.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isovox-fuzz-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `bytes` as `dir/m.hdf5`, lists its fields and reads `field`: bounded time, and every
/// error names the file and says something. Returns the two results' texts.
fn read_checked(
    dir: &Path,
    bytes: &[u8],
    field: &str,
) -> (Result<usize, String>, Result<usize, String>) {
    let p = dir.join("m.hdf5");
    std::fs::write(&p, bytes).unwrap();
    let t = Instant::now();
    let listed = list_fields(&p).map(|f| f.len());
    let read = read_ifem(&p, field, None, None).map(|m| m.blocks.len());
    let elapsed = t.elapsed();
    assert!(elapsed < Duration::from_secs(2), "{elapsed:?}");
    let text = |r: Result<usize, LoadError>| {
        r.map_err(|e| {
            let m = e.to_string();
            assert!(
                m.starts_with(&p.display().to_string())
                    && m.len() > p.display().to_string().len() + 5,
                "{m}"
            );
            m
        })
    };
    (text(listed), text(read))
}

#[test]
fn truncated_and_overwritten_hdf5_are_clear_errors() {
    let dir = scratch("h5-hand");
    let full = small_file();
    let (l, r) = read_checked(&dir, &full, "good");
    assert_eq!((l, r), (Ok(2), Ok(1)));
    // Cut in the middle (the signature is there, the structure is not).
    let (l, _) = read_checked(&dir, &full[..full.len() / 2], "good");
    let e = l.unwrap_err();
    println!("{e}");
    assert!(e.contains("m.hdf5: "), "{e}");
    // Cut inside the signature.
    let (l, r) = read_checked(&dir, &full[..4], "good");
    let _ = std::fs::remove_dir_all(&dir);
    let want = "token '/': not an HDF5 file (no HDF5 signature)";
    assert!(l.as_ref().unwrap_err().ends_with(want), "{l:?}");
    assert!(r.as_ref().unwrap_err().ends_with(want), "{r:?}");
}

/// Bob Jenkins' lookup3 `hashlittle` (initval 0), the checksum of HDF5 metadata.
fn lookup3(k: &[u8]) -> u32 {
    let rot = |x: u32, n: u32| x.rotate_left(n);
    let (mut a, mut b, mut c) = {
        let v = 0xdead_beefu32.wrapping_add(k.len() as u32);
        (v, v, v)
    };
    let word = |s: &[u8]| {
        let mut w = [0u8; 4];
        w[..s.len()].copy_from_slice(s);
        u32::from_le_bytes(w)
    };
    let mut k = k;
    while k.len() > 12 {
        a = a.wrapping_add(word(&k[0..4]));
        b = b.wrapping_add(word(&k[4..8]));
        c = c.wrapping_add(word(&k[8..12]));
        // mix
        a = a.wrapping_sub(c);
        a ^= rot(c, 4);
        c = c.wrapping_add(b);
        b = b.wrapping_sub(a);
        b ^= rot(a, 6);
        a = a.wrapping_add(c);
        c = c.wrapping_sub(b);
        c ^= rot(b, 8);
        b = b.wrapping_add(a);
        a = a.wrapping_sub(c);
        a ^= rot(c, 16);
        c = c.wrapping_add(b);
        b = b.wrapping_sub(a);
        b ^= rot(a, 19);
        a = a.wrapping_add(c);
        c = c.wrapping_sub(b);
        c ^= rot(b, 4);
        b = b.wrapping_add(a);
        k = &k[12..];
    }
    if k.is_empty() {
        return c;
    }
    a = a.wrapping_add(word(&k[..k.len().min(4)]));
    if k.len() > 4 {
        b = b.wrapping_add(word(&k[4..k.len().min(8)]));
    }
    if k.len() > 8 {
        c = c.wrapping_add(word(&k[8..]));
    }
    // final
    c ^= b;
    c = c.wrapping_sub(rot(b, 14));
    a ^= c;
    a = a.wrapping_sub(rot(c, 11));
    b ^= a;
    b = b.wrapping_sub(rot(a, 25));
    c ^= b;
    c = c.wrapping_sub(rot(b, 16));
    a ^= c;
    a = a.wrapping_sub(rot(c, 4));
    b ^= a;
    b = b.wrapping_sub(rot(a, 14));
    c ^= b;
    c = c.wrapping_sub(rot(b, 24));
    c
}

/// Rewrites the checksum of the version-2 object header (`OHDR`, chunk 0) holding byte `at`,
/// so that an edited message inside it reads as intact.
fn restamp_object_header(b: &mut [u8], at: usize) {
    let starts: Vec<usize> = b
        .windows(4)
        .enumerate()
        .filter(|(i, w)| *w == b"OHDR" && *i <= at)
        .map(|(i, _)| i)
        .collect();
    for s in starts.into_iter().rev() {
        let flags = b[s + 5];
        let mut p = s + 6;
        if flags & 0x20 != 0 {
            p += 16;
        }
        if flags & 0x10 != 0 {
            p += 4;
        }
        let n = 1usize << (flags & 3);
        let mut size = [0u8; 8];
        size[..n].copy_from_slice(&b[p..p + n]);
        let end = p + n + u64::from_le_bytes(size) as usize;
        if at < end && end + 4 <= b.len() {
            let sum = lookup3(&b[s..end]);
            b[end..end + 4].copy_from_slice(&sum.to_le_bytes());
            return;
        }
    }
}

#[test]
fn lookup3_matches_the_reference() {
    // Bob Jenkins' lookup3.c driver: hashlittle("", 0) and "Four score and seven years ago".
    assert_eq!(lookup3(b""), 0xdeadbeef);
    assert_eq!(lookup3(b"Four score and seven years ago"), 0x17770551);
}

/// The byte offsets of `value` as a little-endian u64 in `bytes`.
fn offsets_of(bytes: &[u8], value: u64) -> Vec<usize> {
    let pat = value.to_le_bytes();
    bytes
        .windows(8)
        .enumerate()
        .filter(|(_, w)| *w == pat)
        .map(|(i, _)| i)
        .collect()
}

#[test]
fn an_absurd_dataset_shape_is_an_error_not_an_allocation() {
    // The field "big" holds 13 values (a count found nowhere else in the file); its dataspace
    // then claims 2^60.
    let bytes = ifem_file(&[("big", vec![0.5; 13])]);
    let at = offsets_of(&bytes, 13);
    assert!(!at.is_empty(), "the dataspace dimension 13 is in the file");
    let dir = scratch("h5-shape");
    let mut seen = Vec::new();
    for a in at {
        let mut b = bytes.clone();
        b[a..a + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
        restamp_object_header(&mut b, a);
        let (_, r) = read_checked(&dir, &b, "big");
        seen.push(r.unwrap_err());
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{seen:#?}");
    assert!(
        seen.iter().any(|e| e.contains(
            "token '/0/B/fields/big/1': the dataset claims 1152921504606846976 values (9223372036854775808 bytes), more than the file of"
        ) && e.ends_with("bytes can hold: the HDF5 structure is corrupt")),
        "{seen:#?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::with_cases(256) })]

    #[test]
    fn small_hdf5_mutations_never_panic(
        cut in any::<prop::sample::Index>(),
        writes in proptest::collection::vec(
            (any::<prop::sample::Index>(), proptest::collection::vec(any::<u8>(), 1..16)),
            1..4,
        ),
    ) {
        let dir = scratch("h5-small");
        let full = small_file();
        let _ = read_checked(&dir, &full[..cut.index(full.len() + 1)], "good");
        let mut b = full.clone();
        for (at, bytes) in writes {
            let a = at.index(b.len());
            let n = bytes.len().min(b.len() - a);
            b[a..a + n].copy_from_slice(&bytes[..n]);
        }
        let _ = read_checked(&dir, &b, "good");
        let _ = read_checked(&dir, &b, "bad");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The real IFEM result, mutated: 256 truncations and overwrites, no panic, bounded time.
#[test]
fn real_hdf5_mutations_never_panic() {
    let Some(data) = data_dir() else { return };
    let full = std::fs::read(data.join("ifem__Field3D-1P.hdf5")).unwrap();
    let dir = scratch("h5-real");
    let (l, r) = read_checked(&dir, &full, "p");
    assert_eq!((l, r), (Ok(24), Ok(1)));
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::with_cases(256)
    });
    let strategy = (
        any::<prop::sample::Index>(),
        any::<bool>(),
        proptest::collection::vec(
            (
                any::<prop::sample::Index>(),
                proptest::collection::vec(any::<u8>(), 1..32),
            ),
            1..4,
        ),
    );
    let result = runner.run(&strategy, |(at, truncate, writes)| {
        let b = if truncate {
            full[..at.index(full.len() + 1)].to_vec()
        } else {
            let mut b = full.clone();
            for (at, bytes) in writes {
                let a = at.index(b.len());
                let n = bytes.len().min(b.len() - a);
                b[a..a + n].copy_from_slice(&bytes[..n]);
            }
            b
        };
        let _ = read_checked(&dir, &b, "u");
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&dir);
    result.unwrap();
}
