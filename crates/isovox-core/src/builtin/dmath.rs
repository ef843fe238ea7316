//! Platform-independent `sin`, `cos`, `exp`: only IEEE-exact operations (`+ - * /`, `round`,
//! `sqrt`), so every platform computes the same bits. Accurate to a few ulp on the ranges used.

use std::f64::consts::{FRAC_PI_2, LN_2};

/// pi/2 - FRAC_PI_2, the low part for two-step range reduction.
const FRAC_PI_2_LO: f64 = 6.123_233_995_736_766e-17;
/// ln 2 - LN_2.
const LN_2_LO: f64 = 2.319_046_813_846_299_6e-17;

/// `(sin x, cos x)`. Reduces to `|r| <= pi/4` and sums Taylor series to r^17 / r^18.
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !x.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let k = (x / FRAC_PI_2).round();
    let r = (x - k * FRAC_PI_2) - k * FRAC_PI_2_LO;
    let r2 = r * r;
    // Horner form of the Taylor series: sin r = r (1 - r2/(2*3) (1 - r2/(4*5) (...))).
    let mut s = 1.0;
    let mut c = 1.0;
    for n in (1..=9).rev() {
        let (a, b) = ((2 * n) as f64, (2 * n + 1) as f64);
        s = 1.0 - r2 / (a * b) * s;
        c = 1.0 - r2 / ((a - 1.0) * a) * c;
    }
    let s = r * s;
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

pub fn sin(x: f64) -> f64 {
    sin_cos(x).0
}

pub fn cos(x: f64) -> f64 {
    sin_cos(x).1
}

/// `e^x`: `x = k ln 2 + r`, `|r| <= ln2 / 2`, Taylor series to r^17, times `2^k` built from bits.
pub fn exp(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    if x < -708.0 {
        return 0.0;
    }
    if x > 709.0 {
        return f64::INFINITY;
    }
    let k = (x / LN_2).round();
    let r = (x - k * LN_2) - k * LN_2_LO;
    let mut sum = 1.0;
    for n in (1..=17).rev() {
        sum = 1.0 + r / n as f64 * sum;
    }
    let k = k as i64;
    // 2^k for k in -1022..=1023 (k >= -1022 here since x >= -708 > -1022 ln 2).
    let (k1, k2) = if k > 1000 { (1000, k - 1000) } else { (k, 0) };
    sum * f64::from_bits(((k1 + 1023) as u64) << 52) * f64::from_bits(((k2 + 1023) as u64) << 52)
}
