//! GoTools `.g2` files: SplineVolume (class 700) reader and writer.
//!
//! Layout of one object: `700 1 0 naux [aux...]`, `dim rational`, then per parametric direction
//! `n order` and `n + order` knots, then `n1*n2*n3` control points with the first index fastest.
//! Rational coefficients are homogeneous: `w*x w*y w*z w`.

use crate::volume::SplineVolume;
use std::fmt::Write as _;

/// Writes volumes as a `.g2` text, deterministically (shortest round-trip float formatting), one
/// object per volume. Rational volumes are written homogeneous, as GoTools stores them.
pub fn write_volumes<'a>(volumes: impl IntoIterator<Item = &'a SplineVolume>) -> String {
    let mut s = String::new();
    for v in volumes {
        let _ = writeln!(s, "700 1 0 0");
        let _ = writeln!(s, "{} {}", v.dim(), v.is_rational() as u8);
        for kv in v.knots() {
            let _ = writeln!(s, "{} {}", kv.n(), kv.order());
            let _ = writeln!(s, "{}", join(kv.knots().iter().copied()));
        }
        for p in 0..v.num_ctrl() {
            let w = v.weight(p);
            let c = v.control_value(p);
            if v.is_rational() {
                let _ = writeln!(s, "{}", join(c.iter().map(|x| x * w).chain([w])));
            } else {
                let _ = writeln!(s, "{}", join(c.iter().copied()));
            }
        }
        s.push('\n');
    }
    s
}

fn join(it: impl Iterator<Item = f64>) -> String {
    let mut s = String::new();
    for (i, x) in it.enumerate() {
        if i > 0 {
            s.push(' ');
        }
        // `{}` on f64 is the shortest string that parses back to the same value. Normalise -0.
        let x = if x == 0.0 { 0.0 } else { x };
        let _ = write!(s, "{x}");
    }
    s
}
