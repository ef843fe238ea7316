//! A two-level IFEM result for the time-series tests (the core's reader, `isovox animate`, the
//! app's time slider), written with hdf5-pure in the layout `formats::ifem` reads:
//! `/0/Cube-1/basis/1` (the `.g2` text of the volume, int8), `/0/Cube-1/fields/s/1` and
//! `/1/Cube-1/fields/s/1` (level 1 stores no basis: it uses level 0's).
//!
//! The volume is the identity map of the unit cube, quadratic with 8 elements in u (linear with
//! 2 in v and w), so x = u. Level 1's field differs from level 0's only at the control points
//! whose Greville abscissa in u exceeds 0.6 (indices 6..=9); their basis functions are
//! supported on u >= 4/8, so the two fields agree exactly (the same Bezier coefficients) on
//! every element with u <= [`CHANGED_FROM_X`] and differ beyond it, by [`LEVEL_1_OFFSET`].
//! Included by path from each crate's tests (`#[path = ...] mod two_level_ifem;`).
#![allow(dead_code, clippy::unwrap_used)]

use isovox_core::formats::g2::write_volumes;
use isovox_core::knots::KnotVector;
use isovox_core::volume::SplineVolume;
use std::path::{Path, PathBuf};

/// The basis group's name.
pub const BASIS: &str = "Cube-1";
/// The field's name.
pub const FIELD: &str = "s";
/// The fields agree where x (= u) <= this and differ beyond it.
pub const CHANGED_FROM_X: f64 = 0.5;
/// What level 1 adds to the changed control values.
pub const LEVEL_1_OFFSET: f64 = 2.0;
/// The control points' field at level 0 is `x + 0.5 y + 0.25 z`: this range.
pub const LEVEL_0_RANGE: (f64, f64) = (0.0, 1.75);
/// Level 1's range: the changed control values reach `1 + 0.5 + 0.25 + 2`.
pub const LEVEL_1_RANGE: (f64, f64) = (0.0, 3.75);
/// Greville abscissae in u above this mark the changed control points.
const CHANGED_GREVILLE: f64 = 0.6;

/// The unit cube as the identity map (control points at the Greville abscissae).
pub fn cube() -> SplineVolume {
    let knots = [
        KnotVector::open_uniform(10, 3, 0.0, 1.0).unwrap(),
        KnotVector::open_uniform(3, 2, 0.0, 1.0).unwrap(),
        KnotVector::open_uniform(3, 2, 0.0, 1.0).unwrap(),
    ];
    let mut coefs = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..10 {
                coefs.extend([
                    knots[0].greville(i),
                    knots[1].greville(j),
                    knots[2].greville(k),
                ]);
            }
        }
    }
    SplineVolume::new(knots, 3, coefs, None).unwrap()
}

/// The field's control values at `level` (0 or 1), in the cube's control-point order.
pub fn field_values(level: usize) -> Vec<f64> {
    let cube = cube();
    let [nu, nv, nw] = cube.n_ctrl();
    let mut values = Vec::with_capacity(nu * nv * nw);
    for k in 0..nw {
        for j in 0..nv {
            for i in 0..nu {
                let [u, v, w] = cube.greville(i, j, k);
                let changed = level == 1 && u > CHANGED_GREVILLE;
                let offset = if changed { LEVEL_1_OFFSET } else { 0.0 };
                values.push(u + 0.5 * v + 0.25 * w + offset);
            }
        }
    }
    values
}

/// The file's bytes.
pub fn bytes() -> Vec<u8> {
    let mut fb = hdf5_pure::FileBuilder::new();
    for level in 0..2 {
        let mut lg = fb.create_group(&level.to_string());
        let mut bg = lg.create_group(BASIS);
        if level == 0 {
            let mut basis = bg.create_group("basis");
            let text: Vec<i8> = write_volumes([&cube()]).bytes().map(|b| b as i8).collect();
            basis.create_dataset("1").with_i8_data(&text);
            bg.add_group(basis.finish());
        }
        let mut fields = bg.create_group("fields");
        let mut f = fields.create_group(FIELD);
        f.create_dataset("1").with_f64_data(&field_values(level));
        fields.add_group(f.finish());
        bg.add_group(fields.finish());
        lg.add_group(bg.finish());
        fb.add_group(lg.finish());
    }
    fb.finish().unwrap()
}

/// Writes the file as `two_levels.hdf5` in a fresh temporary directory named after `tag` and
/// the process; returns the file's path (remove its directory when done).
pub fn write(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isovox-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two_levels.hdf5");
    std::fs::write(&path, bytes()).unwrap();
    path
}

/// Removes the directory [`write`] made.
pub fn remove(path: &Path) {
    if let Some(dir) = path.parent() {
        std::fs::remove_dir_all(dir).ok();
    }
}
