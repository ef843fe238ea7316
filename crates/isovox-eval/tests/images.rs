//! Per-image dE, the colour map, PNG / EXR I/O and non-finite pixels.
#![allow(clippy::unwrap_used)]

use isovox_eval::{
    COLOR_BLUE, COLOR_GREEN, COLOR_GREY, COLOR_RED, DeltaE, EvalError, MAX_GATE, MEAN_GATE,
    RgbaImage, ciede2000_srgb8, delta_e_image, linear_to_srgb, read_png,
};

fn gradient8(w: u32, h: u32) -> image::RgbaImage {
    image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([
            (x * 7 % 256) as u8,
            (y * 13 % 256) as u8,
            ((x + y) * 5 % 256) as u8,
            255,
        ])
    })
}

#[test]
fn identical_images_give_zero() {
    let a = gradient8(37, 23);
    let de = delta_e_image(&a, &a).unwrap();
    assert_eq!((de.width, de.height, de.count), (37, 23, 37 * 23));
    assert!(de.values.iter().all(|&v| v == 0.0));
    assert_eq!((de.max, de.mean, de.variance), (0.0, 0.0, 0.0));
    assert!(de.passes(MEAN_GATE, MAX_GATE));
}

#[test]
fn alpha_is_ignored() {
    let a = gradient8(8, 8);
    let mut b = a.clone();
    for p in b.pixels_mut() {
        p.0[3] = 17;
    }
    assert_eq!(delta_e_image(&a, &b).unwrap().max, 0.0);
}

#[test]
fn per_pixel_values_and_statistics() {
    // One pixel differs: (255,0,0) vs (250,5,5), dE00 = 1.0532564600071876 (scikit-image).
    let mut a = image::RgbaImage::from_pixel(4, 3, image::Rgba([255, 0, 0, 255]));
    let b = a.clone();
    a.put_pixel(2, 1, image::Rgba([250, 5, 5, 255]));
    let de = delta_e_image(&a, &b).unwrap();
    let d = 1.0532564600071876;
    assert!((de.max - d).abs() < 1e-9);
    assert!((de.mean - d / 12.0).abs() < 1e-12);
    // Population variance: (d^2 / n) - mean^2.
    let var = d * d / 12.0 - (d / 12.0) * (d / 12.0);
    assert!(
        (de.variance - var).abs() < 1e-12,
        "{} vs {var}",
        de.variance
    );
    assert_eq!(de.get(2, 1).unwrap(), d as f32);
    assert_eq!(de.argmax(), Some((2, 1)));
    assert_eq!(de.count_above(1.0), 1);
    assert_eq!(de.class_counts(), [11, 1, 0, 0]);
    assert_eq!(de.values[4 + 2], d as f32);
    // Gate semantics: strict.
    assert!(de.passes(1.0, 5.0));
    assert!(!de.passes(1.0, d));
    assert!(!de.passes(d / 12.0, 5.0));
}

#[test]
fn many_pixels_agree_with_the_pairwise_function() {
    let a = gradient8(64, 48);
    let b = image::RgbaImage::from_fn(64, 48, |x, y| {
        let p = a.get_pixel(x, y).0;
        image::Rgba([
            p[0].saturating_add((x % 5) as u8),
            p[1],
            p[2].saturating_sub((y % 3) as u8),
            255,
        ])
    });
    let de = delta_e_image(&a, &b).unwrap();
    let mut sum = 0.0;
    for (i, (pa, pb)) in a.pixels().zip(b.pixels()).enumerate() {
        let d = ciede2000_srgb8([pa.0[0], pa.0[1], pa.0[2]], [pb.0[0], pb.0[1], pb.0[2]]);
        assert_eq!(de.values[i], d as f32);
        sum += d;
    }
    assert!((de.mean - sum / de.count as f64).abs() < 1e-12);
    // Symmetric as a whole.
    assert_eq!(delta_e_image(&b, &a).unwrap(), de);
}

#[test]
fn size_mismatch_is_an_error() {
    let err = delta_e_image(&gradient8(4, 4), &gradient8(4, 5)).unwrap_err();
    assert!(
        matches!(
            err,
            EvalError::SizeMismatch {
                a_width: 4,
                a_height: 4,
                b_width: 4,
                b_height: 5
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("4x4 vs 4x5"), "{err}");
}

#[test]
fn color_map_follows_table_3_1() {
    let vals = [
        0.5,
        3.0,
        7.0,
        20.0,
        0.0,
        1.0,
        5.0,
        10.0,
        1.0001,
        5.0001,
        10.0001,
        f64::NAN,
    ];
    let want = [
        COLOR_GREY,
        COLOR_BLUE,
        COLOR_GREEN,
        COLOR_RED,
        COLOR_GREY,
        COLOR_GREY,
        COLOR_BLUE,
        COLOR_GREEN,
        COLOR_BLUE,
        COLOR_GREEN,
        COLOR_RED,
        COLOR_RED,
    ];
    let de = DeltaE::from_values(4, 3, &vals).unwrap();
    let map = de.color_map();
    assert_eq!(map.dimensions(), (4, 3));
    for (i, w) in want.iter().enumerate() {
        assert_eq!(
            map.get_pixel(i as u32 % 4, i as u32 / 4).0,
            *w,
            "dE {}",
            vals[i]
        );
    }
    assert_eq!(COLOR_GREY, [128, 128, 128, 255]);
    assert_eq!(COLOR_BLUE, [0, 0, 255, 255]);
    assert_eq!(COLOR_GREEN, [0, 255, 0, 255]);
    assert_eq!(COLOR_RED, [255, 0, 0, 255]);
    assert!(matches!(
        DeltaE::from_values(2, 2, &[0.0; 3]),
        Err(EvalError::DataLength { .. })
    ));
}

#[test]
fn png_round_trip_within_one_step() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/round.png");
    let img = RgbaImage::from_fn(50, 20, |x, y| {
        let t = x as f32 / 49.0;
        [t, t * t, 1.0 - t, y as f32 / 19.0]
    });
    img.write_png(&path).unwrap();
    let back = read_png(&path).unwrap();
    assert_eq!(back, img.to_srgb8(), "8-bit PNG is lossless");
    let mut worst = 0.0f64;
    for (p, q) in img.data.iter().zip(back.pixels()) {
        for c in 0..3 {
            let e = (linear_to_srgb(f64::from(p[c])) - f64::from(q.0[c]) / 255.0).abs();
            worst = worst.max(e);
        }
        assert!((f64::from(p[3]) - f64::from(q.0[3]) / 255.0).abs() <= 0.5 / 255.0 + 1e-7);
    }
    assert!(worst <= 0.5 / 255.0 + 1e-7, "sRGB error {worst}");
    // Decoding again gives linear values whose encoding is within one step.
    let lin = RgbaImage::from_srgb8(&back);
    for (p, q) in img.data.iter().zip(&lin.data) {
        for c in 0..3 {
            let e = (linear_to_srgb(f64::from(p[c])) - linear_to_srgb(f64::from(q[c]))).abs();
            assert!(e <= 1.0 / 255.0, "{p:?} {q:?}");
        }
    }
}

#[test]
fn exr_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("round.exr");
    let mut img = RgbaImage::from_fn(33, 17, |x, y| {
        [
            x as f32 * 0.1 - 1.0,
            (y as f32).exp(),
            1.0 / (1.0 + x as f32 * y as f32),
            0.5,
        ]
    });
    *img.get_mut(0, 0).unwrap() = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MIN_POSITIVE,
    ];
    *img.get_mut(32, 16).unwrap() = [1e-40, -0.0, f32::MAX, 1.0];
    img.write_exr(&path).unwrap();
    let back = RgbaImage::read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (33, 17));
    for (p, q) in img.data.iter().zip(&back.data) {
        assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits), "{p:?} vs {q:?}");
    }
}

#[test]
fn non_finite_pixels_are_counted_and_mapped() {
    let mut img = RgbaImage::filled(5, 2, [0.5, 0.5, 0.5, 1.0]);
    assert_eq!(img.non_finite_count(), 0);
    *img.get_mut(0, 0).unwrap() = [f32::NAN, 0.5, 0.5, 1.0];
    *img.get_mut(1, 0).unwrap() = [0.5, f32::NEG_INFINITY, 0.5, 1.0];
    *img.get_mut(4, 1).unwrap() = [0.5, 0.5, 0.5, f32::INFINITY];
    *img.get_mut(3, 1).unwrap() = [2.0, -1.0, 0.5, f32::NAN];
    assert_eq!(img.non_finite_count(), 4);
    let s = img.to_srgb8();
    assert_eq!(s.get_pixel(0, 0).0, [0, 188, 188, 255], "NaN -> 0");
    assert_eq!(s.get_pixel(1, 0).0, [188, 0, 188, 255], "-inf -> 0");
    assert_eq!(
        s.get_pixel(4, 1).0,
        [188, 188, 188, 255],
        "+inf clamps to 1"
    );
    assert_eq!(
        s.get_pixel(3, 1).0,
        [255, 0, 188, 0],
        "clamped; NaN alpha -> 0"
    );
    assert_eq!(
        s.get_pixel(2, 0).0,
        [188, 188, 188, 255],
        "0.5 linear is sRGB 188"
    );
}

#[test]
fn io_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.png");
    let err = read_png(&missing).unwrap_err();
    assert!(matches!(err, EvalError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("nope.png"), "{err}");
    let garbage = dir.path().join("garbage.png");
    std::fs::write(&garbage, b"not a png at all").unwrap();
    let err = read_png(&garbage).unwrap_err();
    assert!(err.to_string().contains("garbage.png"), "{err}");
    let err = RgbaImage::read_exr(&garbage).unwrap_err();
    assert!(matches!(err, EvalError::Exr { .. }), "{err:?}");
    assert!(err.to_string().contains("garbage.png"), "{err}");
    let bad = RgbaImage {
        width: 3,
        height: 3,
        data: vec![[0.0; 4]; 8],
    };
    assert!(matches!(
        bad.write_png(dir.path().join("x.png")),
        Err(EvalError::DataLength { .. })
    ));
    assert!(RgbaImage::from_data(3, 3, vec![[0.0; 4]; 8]).is_err());
}
