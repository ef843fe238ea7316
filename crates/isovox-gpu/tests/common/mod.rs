//! Shared helpers of the GPU tests: the models every test runs over, and a deterministic RNG.
#![allow(dead_code)]
#![allow(clippy::unwrap_used)]

use isovox_core::Model;
use isovox_core::formats::{LoadOptions, load_model};
use std::path::PathBuf;

/// `../shared/data` beside the checkout, or `None` (with a message; a failure when `CI` is set).
pub fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    if p.is_dir() {
        Some(p)
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but {} is missing",
            p.display()
        );
        eprintln!("skipped: ../shared not found ({})", p.display());
        None
    }
}

/// Every built-in model and every model file in `../shared/data` (the HDF5 with its field "p").
pub fn all_models() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = isovox_core::builtin::names()
        .iter()
        .map(|n| {
            (
                format!("builtin:{n}"),
                isovox_core::builtin::by_name(n).expect("listed built-in exists"),
            )
        })
        .collect();
    if let Some(dir) = shared_data() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .expect("readable data dir")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "g2" || e == "hdf5"))
            .collect();
        files.sort();
        for f in files {
            let opts = if f.extension().is_some_and(|e| e == "hdf5") {
                LoadOptions {
                    field_name: Some("p".into()),
                    ..Default::default()
                }
            } else {
                LoadOptions::default()
            };
            let loaded = load_model(&f, &opts).unwrap_or_else(|e| panic!("{e}"));
            out.push((
                f.file_name().unwrap().to_string_lossy().into_owned(),
                loaded.model,
            ));
        }
    }
    out
}

/// A small deterministic RNG (SplitMix64), so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
}
