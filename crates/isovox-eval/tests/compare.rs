//! `compare_to_reference`: bless, missing reference, pass and fail.
#![allow(clippy::unwrap_used)]

use isovox_eval::{Gates, compare_to_reference, read_png, write_png8};

/// Never set (so no blessing); `PATH` is always set and stands in for a set bless variable
/// (the tests cannot set variables: `std::env::set_var` is unsafe and unsafe code is forbidden).
const UNSET: &str = "ISOVOX_EVAL_TEST_NEVER_SET_7F3A";
const SET: &str = "PATH";

fn flat(w: u32, h: u32, rgb: [u8; 3]) -> image::RgbaImage {
    image::RgbaImage::from_pixel(w, h, image::Rgba([rgb[0], rgb[1], rgb[2], 255]))
}

#[test]
fn missing_reference_writes_new_and_explains() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("scene.png");
    let err = compare_to_reference(&flat(4, 4, [10, 20, 30]), &reference, Gates::THESIS, UNSET)
        .unwrap_err();
    let new = dir.path().join("scene.new.png");
    assert!(new.is_file());
    assert!(!reference.exists());
    assert!(
        err.contains("does not exist") && err.contains(UNSET),
        "{err}"
    );
    assert_eq!(read_png(&new).unwrap(), flat(4, 4, [10, 20, 30]));
}

#[test]
fn bless_writes_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("refs/scene.png");
    let img = flat(3, 2, [200, 100, 50]);
    let de = compare_to_reference(&img, &reference, Gates::THESIS, SET).unwrap();
    assert_eq!((de.count, de.max), (6, 0.0));
    assert_eq!(read_png(&reference).unwrap(), img);
    // And now it passes without blessing.
    let de = compare_to_reference(&img, &reference, Gates::THESIS, UNSET).unwrap();
    assert_eq!(de.max, 0.0);
}

#[test]
fn small_differences_pass_and_clear_stale_files() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("scene.png");
    write_png8(&flat(8, 8, [255, 0, 0]), &reference).unwrap();
    let stale = dir.path().join("scene.diff.png");
    std::fs::write(&stale, b"old").unwrap();
    let mut actual = flat(8, 8, [255, 0, 0]);
    actual.put_pixel(1, 1, image::Rgba([250, 5, 5, 255])); // dE 1.05
    let de = compare_to_reference(&actual, &reference, Gates::default(), UNSET).unwrap();
    assert!((de.max - 1.0532564600071876).abs() < 1e-9);
    assert!(!stale.exists());
}

#[test]
fn failure_writes_new_and_diff() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("scene.png");
    write_png8(&flat(8, 8, [255, 0, 0]), &reference).unwrap();
    let mut actual = flat(8, 8, [255, 0, 0]);
    actual.put_pixel(3, 5, image::Rgba([230, 20, 20, 255])); // dE 5.34 > 5
    let err = compare_to_reference(&actual, &reference, Gates::THESIS, UNSET).unwrap_err();
    let new = dir.path().join("scene.new.png");
    let diff = dir.path().join("scene.diff.png");
    assert!(
        err.contains("max 5.3424") && err.contains("mean") && err.contains("var"),
        "{err}"
    );
    assert!(err.contains("(3, 5)"), "{err}");
    assert!(
        err.contains("scene.new.png") && err.contains("scene.diff.png"),
        "{err}"
    );
    assert_eq!(read_png(&new).unwrap(), actual);
    let map = read_png(&diff).unwrap();
    assert_eq!(map.get_pixel(3, 5).0, isovox_eval::COLOR_GREEN);
    assert_eq!(map.get_pixel(0, 0).0, isovox_eval::COLOR_GREY);
    // The mean gate alone can fail too.
    let tight = Gates {
        mean: 0.01,
        max: 100.0,
        outliers: 0.0,
    };
    assert!(compare_to_reference(&actual, &reference, tight, UNSET).is_err());
    let loose = Gates {
        mean: 1.0,
        max: 6.0,
        outliers: 0.0,
    };
    // One pixel above the max gate is admitted only with an outlier allowance that covers it.
    let strict_max = Gates {
        mean: 1.0,
        max: 1.5,
        outliers: 0.0,
    };
    assert!(compare_to_reference(&actual, &reference, strict_max, UNSET).is_err());
    assert!(compare_to_reference(&actual, &reference, loose, UNSET).is_ok());
    assert!(!new.exists() && !diff.exists());
}

#[test]
fn size_mismatch_fails_and_writes_new() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("scene.png");
    write_png8(&flat(8, 8, [0, 0, 0]), &reference).unwrap();
    let err =
        compare_to_reference(&flat(8, 9, [0, 0, 0]), &reference, Gates::THESIS, UNSET).unwrap_err();
    assert!(
        err.contains("actual image is 8x9 but") && err.contains("is 8x8"),
        "{err}"
    );
    assert!(dir.path().join("scene.new.png").is_file());
}
