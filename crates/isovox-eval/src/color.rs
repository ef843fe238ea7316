//! Colour conversion exactly as scikit-image's `rgb2lab` / `lab2rgb` (the conversion the
//! thesis' dE values were computed with).
//!
//! 8-bit values are divided by 255, decoded with the sRGB curve (threshold 0.04045), taken to
//! XYZ with scikit-image's matrix [`XYZ_FROM_RGB`], normalised by its D65 white [`D65_WHITE`]
//! and mapped to CIELAB with the constants 0.008856 and 7.787 (not the exact CIE fractions
//! 216/24389 and 24389/3132: other conventions differ by up to about 0.01 dE00).

/// scikit-image's `xyz_from_rgb`: linear sRGB (rows: X, Y, Z) from linear R, G, B.
pub const XYZ_FROM_RGB: [[f64; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];

/// scikit-image's reference white for illuminant D65, 2 degree observer (X, Y, Z).
pub const D65_WHITE: [f64; 3] = [0.95047, 1.0, 1.08883];

/// sRGB-encoded value in [0, 1] to linear light: `c / 12.92` up to 0.04045, else
/// `((c + 0.055) / 1.055)^2.4` (scikit-image's thresholds).
#[inline]
pub fn srgb_to_linear(c: f64) -> f64 {
    if c > 0.04045 {
        ((c + 0.055) / 1.055).powf(2.4)
    } else {
        c / 12.92
    }
}

/// Linear light to the sRGB encoding (IEC 61966-2-1 piecewise curve, as scikit-image's
/// `lab2rgb`): `12.92 c` up to 0.0031308, else `1.055 c^(1/2.4) - 0.055`. Not clamped.
#[inline]
pub fn linear_to_srgb(c: f64) -> f64 {
    if c > 0.0031308 {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    } else {
        12.92 * c
    }
}

/// Linear RGB to CIE XYZ with [`XYZ_FROM_RGB`].
#[inline]
pub fn linear_rgb_to_xyz(rgb: [f64; 3]) -> [f64; 3] {
    let m = &XYZ_FROM_RGB;
    [
        m[0][0] * rgb[0] + m[0][1] * rgb[1] + m[0][2] * rgb[2],
        m[1][0] * rgb[0] + m[1][1] * rgb[1] + m[1][2] * rgb[2],
        m[2][0] * rgb[0] + m[2][1] * rgb[1] + m[2][2] * rgb[2],
    ]
}

/// CIE XYZ to CIELAB (L*, a*, b*) relative to [`D65_WHITE`], as scikit-image's `xyz2lab`.
#[inline]
pub fn xyz_to_lab(xyz: [f64; 3]) -> [f64; 3] {
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let x = f(xyz[0] / D65_WHITE[0]);
    let y = f(xyz[1] / D65_WHITE[1]);
    let z = f(xyz[2] / D65_WHITE[2]);
    [116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)]
}

/// Linear RGB (not sRGB-encoded; 1.0 = white) to CIELAB.
#[inline]
pub fn linear_rgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    xyz_to_lab(linear_rgb_to_xyz(rgb))
}

/// 8-bit sRGB to CIELAB, as scikit-image's `rgb2lab` on a `uint8` image.
#[inline]
pub fn srgb8_to_lab(rgb: [u8; 3]) -> [f64; 3] {
    let lin = rgb.map(|c| srgb_to_linear(f64::from(c) / 255.0));
    linear_rgb_to_lab(lin)
}

/// The 256 decoded values `srgb_to_linear(i / 255)`.
pub(crate) fn srgb8_decode_table() -> [f64; 256] {
    let mut t = [0.0; 256];
    for (i, v) in t.iter_mut().enumerate() {
        *v = srgb_to_linear(i as f64 / 255.0);
    }
    t
}
