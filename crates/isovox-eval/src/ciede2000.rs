//! The CIEDE2000 colour difference (Sharma, Wu & Dalal 2005), with kL = kC = kH = 1.
//!
//! A transcription of scikit-image's `deltaE_ciede2000` (the implementation the thesis used),
//! in f64. Checked on Sharma's 34 test pairs. It is symmetric in its arguments bit for bit:
//! every step is either commutative or flips sign and is squared (or, in the rotation term,
//! flips sign twice).

use std::f64::consts::PI;

/// CIEDE2000 difference of two CIELAB colours `[L*, a*, b*]`.
pub fn ciede2000(lab1: [f64; 3], lab2: [f64; 3]) -> f64 {
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    const K_L: f64 = 1.0;
    const K_C: f64 = 1.0;
    const K_H: f64 = 1.0;
    const POW25_7: f64 = 6_103_515_625.0; // 25^7

    // Distort a* by the mean chroma, then work in the polar coordinates of (a', b).
    let cbar = 0.5 * (a1.hypot(b1) + a2.hypot(b2));
    let c7 = cbar.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + POW25_7)).sqrt());
    let scale = 1.0 + g;
    let (c1, h1) = cart2polar_2pi(a1 * scale, b1);
    let (c2, h2) = cart2polar_2pi(a2 * scale, b2);

    // Lightness.
    let lbar = 0.5 * (l1 + l2);
    let tmp = (lbar - 50.0) * (lbar - 50.0);
    let sl = 1.0 + 0.015 * tmp / (20.0 + tmp).sqrt();
    let l_term = (l2 - l1) / (K_L * sl);

    // Chroma.
    let cbar = 0.5 * (c1 + c2);
    let sc = 1.0 + 0.045 * cbar;
    let c_term = (c2 - c1) / (K_C * sc);

    // Hue.
    let h_diff = h2 - h1;
    let h_sum = h1 + h2;
    let cc = c1 * c2;
    let mut dh = h_diff;
    if h_diff > PI {
        dh -= 2.0 * PI;
    }
    if h_diff < -PI {
        dh += 2.0 * PI;
    }
    if cc == 0.0 {
        dh = 0.0;
    }
    let dh_term = 2.0 * cc.sqrt() * (dh / 2.0).sin();

    let mut hbar = h_sum;
    if cc != 0.0 && h_diff.abs() > PI {
        if h_sum < 2.0 * PI {
            hbar += 2.0 * PI;
        } else {
            hbar -= 2.0 * PI;
        }
    }
    if cc == 0.0 {
        hbar *= 2.0;
    }
    hbar *= 0.5;

    let t = 1.0 - 0.17 * (hbar - 30f64.to_radians()).cos()
        + 0.24 * (2.0 * hbar).cos()
        + 0.32 * (3.0 * hbar + 6f64.to_radians()).cos()
        - 0.20 * (4.0 * hbar - 63f64.to_radians()).cos();
    let sh = 1.0 + 0.015 * cbar * t;
    let h_term = dh_term / (K_H * sh);

    // Hue rotation.
    let c7 = cbar.powi(7);
    let rc = 2.0 * (c7 / (c7 + POW25_7)).sqrt();
    let z = (hbar.to_degrees() - 275.0) / 25.0;
    let dtheta = 30f64.to_radians() * (-(z * z)).exp();
    let r_term = -(2.0 * dtheta).sin() * rc * c_term * h_term;

    let de2 = l_term * l_term + c_term * c_term + h_term * h_term + r_term;
    de2.max(0.0).sqrt()
}

/// CIEDE2000 difference of two 8-bit sRGB colours (via [`crate::srgb8_to_lab`]).
pub fn ciede2000_srgb8(rgb1: [u8; 3], rgb2: [u8; 3]) -> f64 {
    ciede2000(crate::srgb8_to_lab(rgb1), crate::srgb8_to_lab(rgb2))
}

/// Radius and angle in [0, 2 pi).
#[inline]
fn cart2polar_2pi(x: f64, y: f64) -> (f64, f64) {
    let r = x.hypot(y);
    let mut t = y.atan2(x);
    if t < 0.0 {
        t += 2.0 * PI;
    }
    (r, t)
}
