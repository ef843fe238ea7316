//! Reference-image checks for tests, in the manner of wgpu's test crate.

use std::path::{Path, PathBuf};

use crate::delta::{DeltaE, MAX_GATE, MEAN_GATE, delta_e_image};
use crate::raster::{read_png, write_png8};

/// The bounds an image comparison must stay strictly below (dE00, see [`DeltaE::passes`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gates {
    /// Bound on the **mean** dE00 over all pixels: how different the image looks as a whole
    /// (thesis: 1.0, a just noticeable difference).
    pub mean: f64,
    /// Bound on the **largest single-pixel** dE00: how bad the worst pixel may be (thesis:
    /// 5.0, "acceptable"; a few such pixels are invisible when the mean is low).
    pub max: f64,
    /// Fraction of pixels allowed at or above `max` (0 for the thesis' gates). Image tests
    /// across adapters allow a few: a ray that grazes a silhouette within f32 rounding can flip
    /// between hit and miss, which changes that one pixel completely.
    pub outliers: f64,
}

impl Gates {
    /// The thesis' gates: mean < [`MEAN_GATE`] (1.0), max < [`MAX_GATE`] (5.0).
    pub const THESIS: Gates = Gates {
        mean: MEAN_GATE,
        max: MAX_GATE,
        outliers: 0.0,
    };

    /// Whether `de` passes: `de.mean < self.mean` and every pixel below `self.max`, except at
    /// most `outliers` of them.
    pub fn admits(&self, de: &DeltaE) -> bool {
        if self.outliers <= 0.0 {
            return de.passes(self.mean, self.max);
        }
        let above = de
            .values
            .iter()
            .filter(|v| f64::from(**v).is_nan() || f64::from(**v) >= self.max)
            .count();
        de.mean < self.mean && above as f64 <= self.outliers * de.count as f64
    }
}

impl Default for Gates {
    fn default() -> Self {
        Self::THESIS
    }
}

/// `<dir>/<stem>.<tag>.png` beside `reference` (`foo/bar.png`, "new" -> `foo/bar.new.png`).
pub fn sibling_path(reference: &Path, tag: &str) -> PathBuf {
    let stem = reference.file_stem().map_or_else(
        || "reference".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    reference.with_file_name(format!("{stem}.{tag}.png"))
}

/// Compares `actual` (8-bit sRGB, composited: alpha is ignored) with the PNG at
/// `reference_path` by per-pixel CIEDE2000 ([`delta_e_image`]).
///
/// - If the environment variable `bless_env` is set (to anything but "" or "0"), `actual` is
///   written to `reference_path` (folders created) and `Ok` of an all-zero [`DeltaE`] is
///   returned.
/// - If the reference is missing, `actual` is written to `<stem>.new.png` beside it and the
///   `Err` says how to bless it.
/// - Otherwise, if the sizes differ or `gates` are not met, `actual` is written to
///   `<stem>.new.png` and (for a gate failure) the colour-coded dE map
///   ([`DeltaE::color_map`]) to `<stem>.diff.png`, and the `Err` gives max / mean / variance,
///   the worst pixel and the paths. On a pass these two files, left by an earlier failure,
///   are removed, and `Ok` holds the statistics.
pub fn compare_to_reference(
    actual: &image::RgbaImage,
    reference_path: &Path,
    gates: Gates,
    bless_env: &str,
) -> Result<DeltaE, String> {
    let new_path = sibling_path(reference_path, "new");
    let diff_path = sibling_path(reference_path, "diff");
    let bless_hint = format!(
        "inspect {} and, if it is right, rerun the test with {bless_env}=1 to bless it",
        new_path.display()
    );
    let write_new = || {
        write_png8(actual, &new_path).map_err(|e| format!("could not write the actual image: {e}"))
    };

    if std::env::var_os(bless_env).is_some_and(|v| !v.is_empty() && v != "0") {
        write_png8(actual, reference_path).map_err(|e| format!("blessing failed: {e}"))?;
        remove_stale(&new_path, &diff_path);
        eprintln!("{bless_env}: blessed {}", reference_path.display());
        return Ok(DeltaE::zero(actual.width(), actual.height()));
    }

    match reference_path.try_exists() {
        Ok(true) => {}
        Ok(false) => {
            write_new()?;
            return Err(format!(
                "reference image {} does not exist; wrote the actual image to {}; {bless_hint}",
                reference_path.display(),
                new_path.display()
            ));
        }
        Err(e) => return Err(format!("{}: {e}", reference_path.display())),
    }

    let reference = match read_png(reference_path) {
        Ok(r) => r,
        Err(e) => {
            write_new()?;
            return Err(format!(
                "could not read the reference image: {e}; wrote the actual image to {}; \
                 {bless_hint}",
                new_path.display()
            ));
        }
    };
    if actual.dimensions() != reference.dimensions() {
        write_new()?;
        return Err(format!(
            "the actual image is {}x{} but reference {} is {}x{}; wrote the actual image to {}; \
             {bless_hint}",
            actual.width(),
            actual.height(),
            reference_path.display(),
            reference.width(),
            reference.height(),
            new_path.display()
        ));
    }
    let de = delta_e_image(actual, &reference).map_err(|e| e.to_string())?;
    if gates.admits(&de) {
        remove_stale(&new_path, &diff_path);
        return Ok(de);
    }
    write_new()?;
    write_png8(&de.color_map(), &diff_path)
        .map_err(|e| format!("could not write the dE map: {e}"))?;
    let [grey, blue, green, red] = de.class_counts();
    let (wx, wy) = de.argmax().unwrap_or((0, 0));
    Err(format!(
        "image differs from reference {}: dE00 max {:.4} (gate < {}), mean {:.4} (gate < {}), \
         var {:.4}, worst pixel ({wx}, {wy}); pixels by dE [0,1] {grey}, (1,5] {blue}, \
         (5,10] {green}, >10 {red} of {}; wrote the actual image to {} and the dE map \
         (grey/blue/green/red) to {}; {bless_hint}",
        reference_path.display(),
        de.max,
        gates.max,
        de.mean,
        gates.mean,
        de.variance,
        de.count,
        new_path.display(),
        diff_path.display()
    ))
}

fn remove_stale(new_path: &Path, diff_path: &Path) {
    for p in [new_path, diff_path] {
        if p.is_file() {
            let _ = std::fs::remove_file(p);
        }
    }
}
