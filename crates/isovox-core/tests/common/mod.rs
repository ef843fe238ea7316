//! Helpers shared by the CPU crate's integration tests: the shared data folder, the unit cube
//! as `.g2` text, and small IFEM-like HDF5 files built in memory.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;

/// The shared data folder, or `None` (test skipped) where it is absent; with `CI` set, an absent
/// folder fails the test.
pub fn data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "../shared/data not found at {} and CI is set",
            dir.display()
        );
    }
    println!("skipped: ../shared not found");
    None
}

/// A trilinear unit cube; line numbers: 1 header, 2 `dim rational`, 3/5/7 `n order`,
/// 4/6/8 knots, 9..=16 the control points.
pub const CUBE: &str = "700 1 0 0
3 0
2 2
0 0 1 1
2 2
0 0 1 1
2 2
0 0 1 1
0 0 0
1 0 0
0 1 0
1 1 0
0 0 1
1 0 1
0 1 1
1 1 1
";

/// Builds a small IFEM-like HDF5 file in memory: basis B (the unit cube) and fields.
pub fn ifem_file(fields: &[(&str, Vec<f64>)]) -> Vec<u8> {
    let mut fb = hdf5_pure::FileBuilder::new();
    let mut level = fb.create_group("0");
    let mut basis = level.create_group("B");
    let mut bg = basis.create_group("basis");
    let text: Vec<i8> = CUBE.bytes().map(|b| b as i8).collect();
    bg.create_dataset("1").with_i8_data(&text);
    basis.add_group(bg.finish());
    let mut fg = basis.create_group("fields");
    for (name, values) in fields {
        let mut g = fg.create_group(name);
        g.create_dataset("1").with_f64_data(values);
        fg.add_group(g.finish());
    }
    basis.add_group(fg.finish());
    level.add_group(basis.finish());
    fb.add_group(level.finish());
    fb.finish().expect("hdf5 bytes")
}
