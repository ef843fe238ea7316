//! CIEDE2000 and the colour conversion against Sharma's table and scikit-image's values.
#![allow(clippy::unwrap_used)]

use isovox_eval::{ciede2000, ciede2000_srgb8, linear_to_srgb, srgb_to_linear, srgb8_to_lab};

const SHARMA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/oracles/ciede2000_sharma.csv"
);

/// (pair, lab1, lab2, dE00).
type SharmaRow = (u32, [f64; 3], [f64; 3], f64);
/// (sRGB 1, sRGB 2, Lab 1, Lab 2, dE00).
type SkimageRow = ([u8; 3], [u8; 3], [f64; 3], [f64; 3], f64);

/// The rows of Sharma's table, or `None` (skip) where ../shared is absent.
fn sharma() -> Option<Vec<SharmaRow>> {
    let Ok(text) = std::fs::read_to_string(SHARMA) else {
        if std::env::var_os("CI").is_some() {
            panic!("{SHARMA} not found (CI is set)");
        }
        println!("skipped: ../shared not found");
        return None;
    };
    let mut rows = Vec::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let f: Vec<f64> = line.split(',').map(|t| t.trim().parse().unwrap()).collect();
        assert_eq!(f.len(), 8, "{line}");
        rows.push((f[0] as u32, [f[1], f[2], f[3]], [f[4], f[5], f[6]], f[7]));
    }
    assert_eq!(rows.len(), 34);
    Some(rows)
}

/// scikit-image 0.26's `deltaE_ciede2000` on Sharma's pairs, full f64, in table order.
const SKIMAGE_SHARMA: [f64; 34] = [
    2.0424596801565738,
    2.861510174747512,
    3.441190598690717,
    0.9999988647524645,
    1.0000047010743318,
    1.0000129676235767,
    2.3668588191717523,
    2.3668588191717523,
    7.179172011348979,
    7.179162640001563,
    7.219472152285755,
    7.2194742124714,
    4.804521685774752,
    4.8045245082117685,
    4.746071113806684,
    4.306482095827058,
    27.14923130074626,
    22.897692469806906,
    31.903004646863888,
    19.453521433392584,
    1.0000263433702568,
    0.999972872973027,
    1.0000494989772715,
    1.0000347617151735,
    1.2644200135991874,
    1.262959298262236,
    1.8730705001183587,
    1.8644952341594676,
    2.037258269709003,
    1.4145779224938053,
    1.4441290780930238,
    1.538117005439684,
    0.6377276718841145,
    0.9082328396025248,
];

#[test]
fn sharma_pairs_to_four_decimals() {
    let Some(rows) = sharma() else { return };
    let mut worst_table = 0.0f64;
    let mut worst_skimage = 0.0f64;
    for (i, (pair, l1, l2, want)) in rows.into_iter().enumerate() {
        let got = ciede2000(l1, l2);
        let rounded = (got * 1e4).round();
        if pair == 14 {
            // Hue difference of exactly 180 degrees: rounding picks either branch.
            assert!(rounded == 48045.0 || rounded == 47461.0, "pair 14: {got}");
        } else {
            assert_eq!(
                rounded,
                (want * 1e4).round(),
                "pair {pair}: got {got:.6}, table {want}"
            );
        }
        worst_table = worst_table.max((got - want).abs());
        let e = (got - SKIMAGE_SHARMA[i]).abs();
        assert!(
            e < 1e-9,
            "pair {pair}: {got} vs scikit-image {}",
            SKIMAGE_SHARMA[i]
        );
        worst_skimage = worst_skimage.max(e);
    }
    println!(
        "Sharma's 34 pairs: all equal to the table at 4 decimals; max |dE00 - table| \
         {worst_table:.2e} (the table's rounding), max |dE00 - scikit-image| {worst_skimage:.1e}"
    );
}

#[test]
fn symmetric_on_sharma_pairs() {
    let Some(rows) = sharma() else { return };
    for (pair, l1, l2, _) in rows {
        assert_eq!(ciede2000(l1, l2), ciede2000(l2, l1), "pair {pair}");
    }
}

/// A small deterministic generator (no dependency).
struct Lcg(u64);
impl Lcg {
    fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn lab(&mut self) -> [f64; 3] {
        [
            100.0 * self.next_f64(),
            256.0 * self.next_f64() - 128.0,
            256.0 * self.next_f64() - 128.0,
        ]
    }
}

#[test]
fn symmetric_and_sane_on_random_lab() {
    let mut rng = Lcg(0x0150_70c5);
    for i in 0..20_000 {
        let a = rng.lab();
        // Mix in near-neutral colours, opposite hues and tiny differences.
        let b = match i % 4 {
            0 => rng.lab(),
            1 => [a[0] + rng.next_f64() - 0.5, -a[1], -a[2]],
            2 => [a[0], a[1] * 1e-3, a[2] * 1e-3],
            _ => [a[0] + 1e-3 * rng.next_f64(), a[1] + 1e-3, a[2] - 1e-3],
        };
        let d = ciede2000(a, b);
        assert!(d.is_finite() && d >= 0.0, "{a:?} {b:?}: {d}");
        assert_eq!(d, ciede2000(b, a), "{a:?} {b:?}");
        assert_eq!(ciede2000(a, a), 0.0);
    }
}

#[test]
fn symmetric_on_random_srgb8() {
    let mut rng = Lcg(42);
    let mut c = || (rng.next_f64() * 256.0) as u8;
    for _ in 0..20_000 {
        let a = [c(), c(), c()];
        let b = [c(), c(), c()];
        assert_eq!(ciede2000_srgb8(a, b), ciede2000_srgb8(b, a), "{a:?} {b:?}");
    }
}

/// Values printed by scikit-image 0.26 (`rgb2lab` on uint8, `deltaE_ciede2000`), full f64.
const SKIMAGE: &[SkimageRow] = &[
    (
        [255, 0, 0],
        [250, 5, 5],
        [53.2405879437449, 80.0923082256922, 67.2027510444287],
        [52.34252108614996, 78.58159801703374, 64.96912065184686],
        1.0532564600071876,
    ),
    (
        [0, 0, 0],
        [1, 1, 1],
        [0.0, 0.0, 0.0],
        [
            0.2741734960237956,
            -1.740712736453265e-05,
            3.2995217102982366e-05,
        ],
        0.15712367644801695,
    ),
    (
        [128, 128, 128],
        [130, 128, 126],
        [
            53.58501345216902,
            -0.0014726455530578164,
            0.0027914514965754478,
        ],
        [53.69717777687109, 0.35836306444930743, 1.3510032782124481],
        1.4103891369221018,
    ),
    (
        [10, 200, 30],
        [12, 190, 40],
        [70.5001319946117, -70.51383107333548, 64.94083996261955],
        [67.3191547638462, -67.05330126220544, 59.328943932836985],
        2.8493626673751447,
    ),
    (
        [255, 255, 255],
        [0, 0, 0],
        [100.0, -0.0024549378620508655, 0.004653421154054982],
        [0.0, 0.0, 0.0],
        100.00000017602524,
    ),
    (
        [0, 0, 255],
        [0, 0, 250],
        [32.29567256501351, 79.18559091176556, -107.85730020669489],
        [31.576243406574036, 78.00601477161557, -106.25062029940504],
        0.6372477334595644,
    ),
    (
        [40, 40, 40],
        [41, 40, 40],
        [
            16.114391511356175,
            -0.0006796451348378696,
            0.0012882912828415805,
        ],
        [16.216515442052106, 0.45438472204312186, 0.16261927144385346],
        0.6938836694305746,
    ),
    (
        [255, 0, 0],
        [245, 10, 10],
        [53.2405879437449, 80.0923082256922, 67.2027510444287],
        [51.44824093770174, 77.0487474355489, 62.74030950524927],
        2.1181846394874886,
    ),
    (
        [255, 0, 0],
        [230, 20, 20],
        [53.2405879437449, 80.0923082256922, 67.2027510444287],
        [48.73454407142549, 72.44198199222163, 56.501615881472645],
        5.342395355443218,
    ),
];

#[test]
fn srgb8_pairs_match_scikit_image() {
    let mut worst_lab = 0.0f64;
    let mut worst_de = 0.0f64;
    for &(c1, c2, lab1, lab2, de) in SKIMAGE {
        for (c, want) in [(c1, lab1), (c2, lab2)] {
            let got = srgb8_to_lab(c);
            for k in 0..3 {
                let e = (got[k] - want[k]).abs();
                assert!(e < 1e-9, "{c:?}: Lab {got:?} vs skimage {want:?}");
                worst_lab = worst_lab.max(e);
            }
        }
        let got = ciede2000_srgb8(c1, c2);
        assert!(
            (got - de).abs() < 1e-9,
            "{c1:?} vs {c2:?}: {got} vs skimage {de}"
        );
        worst_de = worst_de.max((got - de).abs());
    }
    println!("vs scikit-image: max |Lab| error {worst_lab:.1e}, max |dE| error {worst_de:.1e}");
}

#[test]
fn red_drifting_to_grey_is_monotone() {
    // (255 - 3k, 3k, 3k) moves steadily away from pure red: dE must grow.
    let red = [255u8, 0, 0];
    let mut prev = 0.0;
    for k in 1..=40u8 {
        let d = ciede2000_srgb8(red, [255 - 3 * k, 3 * k, 3 * k]);
        assert!(d > prev, "k = {k}: {d} <= {prev}");
        prev = d;
    }
    // And the single step of the brief sits between its neighbours.
    let d5 = ciede2000_srgb8(red, [250, 5, 5]);
    assert!(ciede2000_srgb8(red, [252, 3, 3]) < d5 && d5 < ciede2000_srgb8(red, [248, 7, 7]));
}

#[test]
fn srgb_curve_round_trips_and_is_continuous() {
    for i in 0..=1000 {
        let c = f64::from(i) / 1000.0;
        assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-12, "{c}");
    }
    // The two pieces meet (to the precision of the published thresholds).
    assert!((srgb_to_linear(0.04045) - ((0.04045f64 + 0.055) / 1.055).powf(2.4)).abs() < 1e-6);
    assert!(
        (linear_to_srgb(0.0031308) - (1.055 * 0.0031308f64.powf(1.0 / 2.4) - 0.055)).abs() < 1e-6
    );
    assert_eq!(srgb_to_linear(0.0), 0.0);
    assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-15);
}
