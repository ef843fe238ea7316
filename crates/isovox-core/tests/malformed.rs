//! Malformed input: every reader fails with a message that names the file, the object, the line
//! and the problem, and never panics (a proptest feeds it mutated and random text).
#![allow(clippy::unwrap_used)]

mod common;

use common::{CUBE, data_dir, ifem_file};

use isovox_core::formats::g2::{read_g2, read_g2_file};
use isovox_core::formats::gismo::{read_gismo, write_gismo};
use isovox_core::formats::ifem::{list_fields, read_ifem};
use isovox_core::formats::{LoadOptions, load_model};
use isovox_core::{KnotVector, SplineVolume};
use proptest::prelude::*;
use std::path::Path;
use std::time::{Duration, Instant};

/// The same cube, rational (homogeneous coefficients, weight last); points on lines 9..=16.
const RCUBE: &str = "700 1 0 0
3 1
2 2
0 0 1 1
2 2
0 0 1 1
2 2
0 0 1 1
0 0 0 1
1 0 0 1
0 1 0 1
1 1 0 1
0 0 1 1
1 0 1 1
0 1 1 1
1 1 1 1
";

/// Replaces the `idx`-th whitespace token of line `line` (1-based) with `with`.
fn replace(text: &str, line: usize, idx: usize, with: &str) -> String {
    let mut out: Vec<String> = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 == line {
            let mut toks: Vec<&str> = l.split_whitespace().collect();
            toks[idx] = with;
            out.push(toks.join(" "));
        } else {
            out.push(l.to_string());
        }
    }
    out.join("\n") + "\n"
}

fn g2_err(text: &str) -> String {
    let e = read_g2(text, Path::new("bad.g2"))
        .expect_err("must fail")
        .to_string();
    println!("{e}");
    e
}

fn check(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message lacks {p:?}:\n{msg}");
    }
}

#[test]
fn the_cubes_are_valid() {
    assert!(read_g2(CUBE, Path::new("ok.g2")).is_ok());
    assert!(read_g2(RCUBE, Path::new("ok.g2")).is_ok());
}

#[test]
fn truncated() {
    let cut = &CUBE[..CUBE.find("1 1 0\n").expect("line 12")];
    let e = g2_err(cut);
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 12",
            "unexpected end of file",
            "control point 3 of 8",
        ],
    );
    let e = g2_err("700 1 0 0\n3 0\n2 2\n0 0 1");
    check(
        &e,
        &[
            "bad.g2: object 0, line 4",
            "unexpected end of file while reading knot 3 of 4 in direction 0 of object 0",
        ],
    );
    let e = g2_err(&format!("{CUBE}\n700 1 0"));
    check(
        &e,
        &[
            "object 1",
            "line 18",
            "unexpected end of file while reading the auxiliary data count of object 1",
        ],
    );
}

#[test]
fn bad_token() {
    let e = g2_err(&replace(CUBE, 11, 1, "abc"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 11",
            "token 'abc'",
            "expected a number for coordinate 1 of control point 2 of 8",
        ],
    );
    let e = g2_err(&replace(CUBE, 3, 0, "two"));
    check(
        &e,
        &[
            "line 3",
            "token 'two'",
            "expected a non-negative integer for the control point count of direction 0",
        ],
    );
    let e = g2_err(&replace(CUBE, 1, 3, "x"));
    check(&e, &["line 1", "token 'x'", "auxiliary data count"]);
}

#[test]
fn nan() {
    let e = g2_err(&replace(CUBE, 13, 2, "nan"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 13",
            "token 'nan'",
            "coordinate 2 of control point 4 of 8 is 'nan', not a finite number",
        ],
    );
    let e = g2_err(&replace(CUBE, 6, 2, "NaN"));
    check(
        &e,
        &[
            "line 6",
            "knot 2 of 4 in direction 1 is 'NaN', not a finite number",
        ],
    );
}

#[test]
fn inf() {
    let e = g2_err(&replace(CUBE, 16, 0, "inf"));
    check(
        &e,
        &[
            "object 0",
            "line 16",
            "token 'inf'",
            "not a finite number (NaN/Inf)",
        ],
    );
    let e = g2_err(&replace(CUBE, 8, 3, "-infinity"));
    check(
        &e,
        &["line 8", "token '-infinity'", "knot 3 of 4 in direction 2"],
    );
}

#[test]
fn non_monotone_knots() {
    let e = g2_err(&replace(&replace(CUBE, 6, 1, "1"), 6, 2, "0.5"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 6",
            "token '0.5'",
            "knots are not non-decreasing: knot 2 is 0.5 after 1",
        ],
    );
}

#[test]
fn wrong_counts() {
    // n < order.
    let e = g2_err(&CUBE.replacen("2 2\n0 0 1 1\n", "1 2\n0 0 1\n", 1));
    check(
        &e,
        &[
            "object 0",
            "line 3",
            "token '1'",
            "direction 0 has 1 control points, fewer than its order 2",
        ],
    );
    // Too few knots for n + order: the next `n order` is read as knots, and the count runs out.
    let e = g2_err(&CUBE.replacen("2 2\n0 0 1 1\n2 2\n", "2 2\n0 0 1\n2 2\n", 1));
    assert!(e.contains("bad.g2") && e.contains("object 0"), "{e}");
    // Too few control points: the file ends early.
    let short = CUBE
        .trim_end()
        .rsplit_once('\n')
        .map(|(a, _)| a.to_string())
        .expect("lines");
    let e = g2_err(&short);
    check(
        &e,
        &[
            "line 15",
            "unexpected end of file while reading coordinate 0 of control point 7 of 8",
        ],
    );
    // Empty domain: all knots equal.
    let e = g2_err(&CUBE.replacen("0 0 1 1", "1 1 1 1", 1));
    check(&e, &["line 4", "the parameter domain [1, 1] is empty"]);
    // Multiplicity above the order.
    let e = g2_err(&CUBE.replacen("2 2\n0 0 1 1", "5 2\n0 0 0.5 0.5 0.5 1 1", 1));
    check(
        &e,
        &[
            "line 4",
            "token '0.5'",
            "knot 0.5 at index 4 has multiplicity above the order 2",
        ],
    );
}

#[test]
fn zero_weight() {
    let e = g2_err(&replace(RCUBE, 12, 3, "0"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 12",
            "token '0'",
            "weight of control point 3 is 0; weights must be finite and > 0",
        ],
    );
}

#[test]
fn negative_weight() {
    let e = g2_err(&replace(RCUBE, 14, 3, "-0.5"));
    check(
        &e,
        &[
            "object 0",
            "line 14",
            "token '-0.5'",
            "weight of control point 5 is -0.5",
        ],
    );
}

#[test]
fn lr_spline_class_793() {
    let e = g2_err(&format!("{CUBE}\n793 1 0 0\n3 0\n"));
    check(
        &e,
        &[
            "bad.g2",
            "object 1",
            "line 18",
            "token '793'",
            "class 793 (LRSplineVolume) is not supported",
        ],
    );
}

#[test]
fn unknown_class_999() {
    let e = g2_err(&CUBE.replacen("700", "999", 1));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 1",
            "token '999'",
            "unknown class number 999",
        ],
    );
}

#[test]
fn absurd_size_fails_fast() {
    let t = Instant::now();
    let e = g2_err(&CUBE.replacen("2 2", "1000000000000 2", 1));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 3",
            "token '1000000000000'",
            "too large (limit 16777216)",
        ],
    );
    // Each direction within the cap, but the product is not: caught before the points are read.
    let knots = |n: usize| {
        let mut s = String::from("0 0");
        for i in 1..n - 1 {
            s.push_str(&format!(" {i}"));
        }
        s.push_str(&format!(" {0} {0}", n - 1));
        s
    };
    let k = knots(300);
    let big = format!("700 1 0 0\n3 0\n300 2\n{k}\n300 2\n{k}\n300 2\n{k}\n0 0 0\n");
    let e = g2_err(&big);
    check(
        &e,
        &[
            "object 0",
            "line 7",
            "control point count of 27000000 is past the limit of 16777216",
        ],
    );
    // A header promising the largest allowed size with no data: ends at once, allocates nothing big.
    let e = g2_err("700 1 0 0\n3 0\n16777216 2\n0 0 0");
    check(&e, &["unexpected end of file"]);
    let e = g2_err("700 1 0 1000000000\n");
    check(&e, &["auxiliary data count is 1000000000, too large"]);
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
}

#[test]
fn dim_7() {
    let e = g2_err(&replace(CUBE, 2, 0, "7"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 2",
            "token '7'",
            "dimension '7' is not supported (1..=4)",
        ],
    );
}

#[test]
fn rational_flag_2() {
    let e = g2_err(&replace(CUBE, 2, 1, "2"));
    check(&e, &["line 2", "token '2'", "rational flag must be 0 or 1"]);
}

#[test]
fn order_0_and_9() {
    let e = g2_err(&replace(CUBE, 5, 1, "0"));
    check(
        &e,
        &[
            "bad.g2",
            "object 0",
            "line 5",
            "token '0'",
            "order 0 of direction 1 is not supported (1..=8",
        ],
    );
    let e = g2_err(&replace(CUBE, 7, 1, "9"));
    check(&e, &["line 7", "order 9 of direction 2 is not supported"]);
}

#[test]
fn trailing_garbage() {
    let e = g2_err(&format!("{CUBE}\nend of file\n"));
    check(
        &e,
        &[
            "bad.g2",
            "object 1",
            "line 18",
            "token 'end'",
            "after the end of object 0",
            "trailing garbage",
        ],
    );
    let e = g2_err(&format!("{CUBE}0.5\n"));
    check(&e, &["object 1", "line 17", "token '0.5'"]);
}

#[test]
fn empty_and_non_utf8() {
    let e = g2_err("  \n\n");
    check(&e, &["bad.g2", "holds no objects"]);
    let dir = std::env::temp_dir().join(format!("isovox-malformed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let p = dir.join("latin1.g2");
    std::fs::write(&p, b"700 1 0 0\n3 0\n\xe9\n").expect("write");
    let e = read_g2_file(&p).expect_err("not utf-8").to_string();
    let missing = read_g2_file(&dir.join("missing.g2"))
        .expect_err("missing")
        .to_string();
    let _ = std::fs::remove_dir_all(&dir);
    println!("{e}\n{missing}");
    check(&e, &["latin1.g2", "line 3", "not UTF-8"]);
    check(&missing, &["missing.g2", "cannot read"]);
}

#[test]
fn curves_and_surfaces_are_skipped_but_checked() {
    let text = format!("100 1 0 0\n2 0\n2 2\n0 0 1 1\n0 0\n1 nan\n{CUBE}");
    let e = g2_err(&text);
    check(&e, &["object 0", "line 6", "token 'nan'"]);
}

#[test]
fn load_model_names_both_files() {
    let dir = std::env::temp_dir().join(format!("isovox-malformed-lm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let geo = dir.join("geo.g2");
    std::fs::write(&geo, CUBE).expect("write");
    // A field on another domain: u in [0, 2].
    let field = dir.join("field.g2");
    let kv = |hi: f64| KnotVector::new(vec![0.0, 0.0, hi, hi], 2).expect("kv");
    let f = SplineVolume::new([kv(2.0), kv(1.0), kv(1.0)], 1, vec![0.0; 8], None).expect("f");
    std::fs::write(&field, isovox_core::formats::g2::write_volumes([&f])).expect("write");
    let opts = LoadOptions {
        field_path: Some(field.clone()),
        ..Default::default()
    };
    let e = load_model(&geo, &opts).expect_err("domain").to_string();
    let e2 = load_model(&dir.join("geo.obj"), &LoadOptions::default())
        .expect_err("ext")
        .to_string();
    let _ = std::fs::remove_dir_all(&dir);
    println!("{e}\n{e2}");
    check(
        &e,
        &[
            "field.g2",
            "geo.g2",
            "object 0",
            "field volume 0 does not fit geometry volume 0",
            "parameter domain",
        ],
    );
    check(&e2, &["geo.obj", "unknown file type '.obj'"]);
}

// ---- G+Smo XML ----

fn cube_xml() -> String {
    let v = read_g2(CUBE, Path::new("c.g2"))
        .expect("cube")
        .volumes
        .remove(0)
        .volume;
    write_gismo([&v])
}

fn xml_err(text: &str) -> String {
    let e = read_gismo(text, Path::new("bad.xml"))
        .expect_err("must fail")
        .to_string();
    println!("{e}");
    e
}

/// Line (1-based) of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text.find(needle).expect("needle");
    1 + text[..at].matches('\n').count()
}

#[test]
fn xml_cube_is_valid() {
    let v = read_gismo(&cube_xml(), Path::new("ok.xml")).expect("ok");
    assert_eq!(v.len(), 1);
    assert_eq!(v[0].n_ctrl(), [2, 2, 2]);
}

#[test]
fn xml_missing_coefs() {
    let x = cube_xml();
    let start = x.find("<coefs").expect("coefs");
    let end = x.find("</coefs>").expect("/coefs") + "</coefs>".len();
    let x = format!("{}{}", &x[..start], &x[end..]);
    let e = xml_err(&x);
    check(
        &e,
        &[
            "bad.xml",
            "object 0",
            &format!("line {}", line_of(&x, "<Geometry")),
            "geometry 0: <Geometry> has no <coefs> child",
        ],
    );
}

#[test]
fn xml_wrong_coef_count() {
    let x = cube_xml().replacen("\n1 1 1</coefs>", "</coefs>", 1);
    let e = xml_err(&x);
    check(
        &e,
        &[
            "bad.xml",
            "object 0",
            &format!("line {}", line_of(&x, "<coefs")),
            "coefs has 21 numbers, expected 24 = 8 control points (2x2x2) x geoDim 3",
        ],
    );
}

#[test]
fn xml_bad_number() {
    let x = cube_xml().replacen("\n1 1 0\n", "\n1 one 0\n", 1);
    let e = xml_err(&x);
    check(
        &e,
        &[
            "bad.xml",
            "object 0",
            &format!("line {}", line_of(&x, "1 one 0")),
            "token 'one'",
            "coefs: value 10 is 'one', not a number",
        ],
    );
    let x = cube_xml().replacen("\n1 1 0\n", "\n1 NaN 0\n", 1);
    let e = xml_err(&x);
    check(&e, &["token 'NaN'", "not a finite number"]);
}

#[test]
fn xml_non_monotone_knots() {
    let x = cube_xml().replacen(">0 0 1 1<", ">0 1 0 1<", 1);
    let e = xml_err(&x);
    check(
        &e,
        &[
            "bad.xml",
            "object 0",
            &format!("line {}", line_of(&x, ">0 1 0 1<")),
            "token '0'",
            "knots are not non-decreasing: knot 2 is 0 after 1",
        ],
    );
}

#[test]
fn xml_other_errors() {
    let e = xml_err("<xml><Geometry type=\"TensorBSpline3\"></xml>");
    check(&e, &["bad.xml", "line 1", "not well-formed XML"]);
    let e = xml_err("<xml></xml>");
    check(&e, &["holds no <Geometry>"]);
    let e = xml_err(&cube_xml().replacen("degree=\"1\"", "degree=\"-1\"", 1));
    check(
        &e,
        &["<KnotVector> degree=\"-1\" is not a non-negative integer"],
    );
    let e = xml_err(&cube_xml().replacen("degree=\"1\"", "degree=\"9\"", 1));
    check(&e, &["order 10 is not supported"]);
    let e = xml_err(&cube_xml().replacen("geoDim=\"3\"", "geoDim=\"7\"", 1));
    check(&e, &["dimension 7 is not supported"]);
    // A NURBS volume with a zero weight, and one with too few weights.
    let v = read_g2(RCUBE, Path::new("c.g2"))
        .expect("cube")
        .volumes
        .remove(0)
        .volume;
    let x = write_gismo([&v]);
    let e = xml_err(&x.replacen("<weights>1 1 1", "<weights>1 1 0", 1));
    check(
        &e,
        &[
            "object 0",
            &format!("line {}", line_of(&x, "<weights>")),
            "token '0'",
            "weight of control point 2 is 0",
        ],
    );
    let e = xml_err(&x.replacen("<weights>1 1 1", "<weights>1 1", 1));
    check(&e, &["weights has 7 numbers, expected 8"]);
}

// ---- IFEM HDF5 ----

#[test]
fn hdf5_field_not_present_lists_names() {
    let Some(dir) = data_dir() else { return };
    let p = dir.join("ifem__Field3D-1P.hdf5");
    let e = read_ifem(&p, "temperature", None, None)
        .expect_err("absent")
        .to_string();
    println!("{e}");
    check(
        &e,
        &[
            "ifem__Field3D-1P.hdf5",
            "field 'temperature' not found; available fields:",
            "'p' (level 0, basis Stokes-2, 1 patch)",
            "'u' (level 0, basis Stokes-1, 1 patch, 3 components)",
            "'u_x,y'",
        ],
    );
    let e = read_ifem(&p, "p", Some(4), None)
        .expect_err("no level 4")
        .to_string();
    check(&e, &["field 'p' not found at level 4"]);
}

#[test]
fn hdf5_count_mismatch_names_the_dataset() {
    let dir = std::env::temp_dir().join(format!("isovox-malformed-h5-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let p = dir.join("small.hdf5");
    std::fs::write(
        &p,
        ifem_file(&[
            ("good", (0..8).map(f64::from).collect()),
            ("bad", vec![1.0; 7]),
            ("nan", vec![f64::NAN; 8]),
        ]),
    )
    .expect("write");
    let listed = list_fields(&p);
    let good = read_ifem(&p, "good", None, None);
    let bad = read_ifem(&p, "bad", None, None);
    let nan = read_ifem(&p, "nan", None, None);
    let not_h5 = dir.join("not.hdf5");
    std::fs::write(&not_h5, CUBE).expect("write");
    let not_h5 = read_ifem(&not_h5, "p", None, None);
    let _ = std::fs::remove_dir_all(&dir);
    let listed = listed.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(listed.len(), 3, "{listed:?}");
    let m = good.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        m.blocks[0]
            .field
            .as_ref()
            .map(|f| f.eval_scalar([1.0, 1.0, 1.0])),
        Some(7.0)
    );
    let e = bad.expect_err("7 values for 8 points").to_string();
    println!("{e}");
    check(
        &e,
        &[
            "small.hdf5",
            "/0/B/fields/bad/1",
            "the dataset has 7 values, which is not a positive multiple of the 8 control points of the basis /0/B/basis/1",
        ],
    );
    let e = nan.expect_err("nan").to_string();
    println!("{e}");
    check(&e, &["small.hdf5", "/0/B/fields/nan/1", "not finite"]);
    let e = not_h5.expect_err("not hdf5").to_string();
    println!("{e}");
    check(&e, &["not.hdf5", "not an HDF5 file"]);
}

// ---- No panics on any input ----

const SEEDS: [&str; 3] = [
    CUBE,
    RCUBE,
    "100 1 0 0\n2 1\n3 3\n0 0 0 1 1 1\n0 0 1\n0.5 0.5 0.7\n1 0 1\n",
];
const REPLACEMENTS: [&str; 16] = [
    "nan",
    "inf",
    "-1",
    "0",
    "1",
    "2",
    "9",
    "1e308",
    "abc",
    "1000000000000",
    "793",
    "999",
    "-0",
    "700",
    "4",
    "18446744073709551616",
];

fn tokens(s: &str) -> Vec<&str> {
    s.split_whitespace().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::with_cases(256) })]

    #[test]
    fn g2_token_mutations_never_panic(
        seed in 0usize..3,
        ops in proptest::collection::vec((0u8..3, any::<prop::sample::Index>(), 0usize..16), 1..6),
    ) {
        let mut toks: Vec<String> = tokens(SEEDS[seed]).into_iter().map(str::to_string).collect();
        for (op, at, r) in ops {
            if toks.is_empty() { break; }
            let i = at.index(toks.len());
            match op {
                0 => { toks.remove(i); }
                1 => toks[i] = REPLACEMENTS[r].to_string(),
                _ => toks.truncate(i),
            }
        }
        let text = toks.join(if seed == 1 { "\n" } else { " " });
        let t = Instant::now();
        let _ = read_g2(&text, Path::new("m.g2"));
        prop_assert!(t.elapsed() < Duration::from_secs(1));
    }

    #[test]
    fn g2_byte_truncations_and_random_bytes_never_panic(
        cut in any::<prop::sample::Index>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..256),
        digits in "[0-9 .e\\-\n]{0,200}",
    ) {
        let s = SEEDS[0];
        let _ = read_g2(&s[..cut.index(s.len() + 1)], Path::new("m.g2"));
        let _ = read_g2(&String::from_utf8_lossy(&bytes), Path::new("m.g2"));
        let _ = read_g2(&format!("700 1 0 0 {digits}"), Path::new("m.g2"));
        let _ = read_g2(&format!("700 1 0 0\n3 0 {digits}"), Path::new("m.g2"));
    }

    #[test]
    fn xml_mutations_never_panic(
        cut in any::<prop::sample::Index>(),
        ops in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..16), 1..4),
        bytes in proptest::collection::vec(any::<u8>(), 0..256),
    ) {
        let x = cube_xml();
        // Truncation at a char boundary.
        let mut at = cut.index(x.len() + 1);
        while !x.is_char_boundary(at) { at -= 1; }
        let _ = read_gismo(&x[..at], Path::new("m.xml"));
        // Replacements of whitespace-separated pieces (numbers, attributes, tags).
        let mut toks: Vec<String> = x.split(' ').map(str::to_string).collect();
        for (i, r) in ops {
            let i = i.index(toks.len());
            toks[i] = REPLACEMENTS[r].to_string();
        }
        let _ = read_gismo(&toks.join(" "), Path::new("m.xml"));
        let _ = read_gismo(&String::from_utf8_lossy(&bytes), Path::new("m.xml"));
        let _ = read_gismo(&format!("<xml>{}</xml>", String::from_utf8_lossy(&bytes)), Path::new("m.xml"));
    }
}
