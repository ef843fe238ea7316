//! The accuracy/time sweep's results (thesis chapter 5, tables 5.1-5.4): per case and method,
//! rows of halving sampling distance with samples per ray, colour difference against the
//! reference and frame time; the tables as Markdown and CSV, and the cross-case summary.
//!
//! Pure data: the renders come from the caller (the CLI's `isovox sweep` drives the GPU), so
//! tables, pass marks and speedups are unit-tested without an adapter.

use crate::delta::{DeltaE, MAX_GATE, MEAN_GATE};
use std::fmt::Write as _;

/// The share of pixels [`SweepRow::passes_with_outliers`] lets exceed the max gate (0.1%).
pub const OUTLIER_SHARE: f64 = 1e-3;

/// One row of a thesis table: one method at one sampling distance.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The method's scene name (`direct`, `hybrid_direct_thin`, ...).
    pub method: String,
    /// Sampling distance in model units.
    pub step: f64,
    /// max(#S): the most samples any ray took.
    pub max_samples: u32,
    /// Mean samples per ray (over all pixels).
    pub mean_samples: f64,
    /// Share of the samples taken from the voxel grid.
    pub grid_share: f64,
    /// dE (CIEDE2000) against the reference over all pixels.
    pub de_max: f64,
    pub de_mean: f64,
    pub de_var: f64,
    /// Pixels with dE above the max gate, of `pixels`.
    pub de_above_max: usize,
    pub pixels: usize,
    /// Median frame time by GPU timestamps, where the adapter has them (seconds).
    pub gpu_seconds: Option<f64>,
    /// Of the GPU time, the median frame's boundary work: the rays' intersections with the
    /// blocks' faces and the field at those points (seconds; 0 for the voxelized method, which
    /// has none). The rest is the march. No method that is accurate at the boundary can be
    /// faster than this.
    pub boundary_seconds: Option<f64>,
    /// Median wall time of a frame, submit to readback (seconds).
    pub wall_seconds: f64,
    /// Rays that hit the sample cap, non-finite pixels (both must be 0 for a fair row).
    pub capped: usize,
    pub non_finite: usize,
}

impl SweepRow {
    /// Fills the dE columns from a dE image.
    pub fn with_delta_e(mut self, de: &DeltaE) -> Self {
        self.de_max = de.max;
        self.de_mean = de.mean;
        self.de_var = de.variance;
        self.de_above_max = de.count_above(MAX_GATE);
        self.pixels = de.count;
        self
    }
    /// Both of the thesis' gates: mean dE < 1 and max dE < 5.
    pub fn passes(&self) -> bool {
        self.de_mean < MEAN_GATE && self.de_max < MAX_GATE && self.non_finite == 0
    }
    /// The gates with up to [`OUTLIER_SHARE`] of the pixels above the max gate: the tolerance
    /// the image tests allow for silhouette pixels, where f32 ray/face intersections flip
    /// between hit and miss (the mean gate stays strict).
    pub fn passes_with_outliers(&self) -> bool {
        self.de_mean < MEAN_GATE
            && self.non_finite == 0
            && (self.de_max < MAX_GATE
                || (self.de_above_max as f64) <= OUTLIER_SHARE * self.pixels as f64)
    }
    /// The frame time the tables compare: GPU time where there is one, else wall time.
    pub fn frame_seconds(&self) -> f64 {
        self.gpu_seconds.unwrap_or(self.wall_seconds)
    }
}

/// Which pass criterion a summary uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gate {
    /// The thesis' gates: mean dE < 1 and max dE < 5 over all pixels.
    Strict,
    /// Mean dE < 1 and max dE < 5 except on up to [`OUTLIER_SHARE`] of the pixels.
    WithOutliers,
}

impl Gate {
    pub fn admits(self, r: &SweepRow) -> bool {
        match self {
            Gate::Strict => r.passes(),
            Gate::WithOutliers => r.passes_with_outliers(),
        }
    }
}

/// The sweep of one case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSweep {
    /// Short name (`case_a_switchover`).
    pub case: String,
    /// One line on what the case is.
    pub title: String,
    /// The adapter the frames ran on.
    pub adapter: String,
    /// Image size.
    pub size: [u32; 2],
    /// Frames timed per row (after one warm-up frame).
    pub frames: u32,
    /// Free-form lines on the set-up (grid, reference, voxelizer, times).
    pub setup: Vec<String>,
    /// What the frames draw besides the volume (isosurfaces, slices), in words; `None` for the
    /// volume alone. Every table, the CSV and the plots carry it, so a run with surfaces is
    /// never read as a volume-only one.
    pub surfaces: Option<String>,
    /// The rows, grouped by method in the order they were run.
    pub rows: Vec<SweepRow>,
}

impl CaseSweep {
    /// Method names in the order they first appear.
    pub fn methods(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !out.contains(&r.method.as_str()) {
                out.push(&r.method);
            }
        }
        out
    }
    /// `text` followed by ", with SURFACES" where the frames draw surfaces (headings, titles).
    pub fn with_surfaces(&self, text: &str) -> String {
        match &self.surfaces {
            Some(d) => format!("{text}, with {d}"),
            None => text.to_string(),
        }
    }
    /// The rows of `method`, in sweep order.
    pub fn rows_of<'a, 'm>(&'a self, method: &'m str) -> impl Iterator<Item = &'a SweepRow> + 'm
    where
        'a: 'm,
    {
        self.rows.iter().filter(move |r| r.method == method)
    }
    /// The fastest row of `method` meeting both gates.
    pub fn fastest_passing(&self, method: &str) -> Option<&SweepRow> {
        self.fastest(method, Gate::Strict)
    }
    /// The fastest row of `method` meeting `gate`.
    pub fn fastest(&self, method: &str, gate: Gate) -> Option<&SweepRow> {
        self.rows
            .iter()
            .filter(|r| r.method == method)
            .filter(|r| gate.admits(r))
            .min_by(|a, b| a.frame_seconds().total_cmp(&b.frame_seconds()))
    }

    /// The case as Markdown: the set-up, then one thesis-style table per method.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let [w, h] = self.size;
        let _ = writeln!(s, "## {}: {}\n", self.case, self.title);
        let _ = writeln!(
            s,
            "{w}x{h} pixels on {}; frame time = median of {} frame(s) after a warm-up frame{}.",
            self.adapter,
            self.frames,
            if self.rows.iter().any(|r| r.gpu_seconds.is_some()) {
                ", by GPU timestamps (wall time beside it)"
            } else {
                ", wall time (the adapter has no timestamps)"
            }
        );
        if let Some(d) = &self.surfaces {
            let _ = writeln!(s, "Surfaces: every frame and the reference draw {d}.");
        }
        for l in &self.setup {
            let _ = writeln!(s, "- {l}");
        }
        let _ = writeln!(
            s,
            "\nRows marked **pass** meet both gates (mean dE < {MEAN_GATE}, max dE < {MAX_GATE}); pass* meets them except on at most {}% of the pixels (column dE > 5).\n",
            100.0 * OUTLIER_SHARE
        );
        for m in self.methods() {
            let _ = writeln!(s, "### {}\n", self.with_surfaces(m));
            let _ = writeln!(
                s,
                "| step | max #S | mean #S | grid | max dE | mean dE | var dE | dE > 5 | frame ms | boundary ms | wall ms | FPS | gates |"
            );
            let _ = writeln!(
                s,
                "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|"
            );
            for r in self.rows_of(m) {
                let gpu = r
                    .gpu_seconds
                    .map_or("-".to_string(), |g| format!("{:.1}", 1e3 * g));
                let boundary = r
                    .boundary_seconds
                    .map_or("-".to_string(), |g| format!("{:.1}", 1e3 * g));
                let mut flags = String::new();
                if r.passes() {
                    flags.push_str("**pass**");
                } else if r.passes_with_outliers() {
                    flags.push_str("pass*");
                }
                if r.capped > 0 {
                    let _ = write!(flags, " {} capped", r.capped);
                }
                if r.non_finite > 0 {
                    let _ = write!(flags, " {} non-finite", r.non_finite);
                }
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.1} | {:.0}% | {:.2} | {:.3} | {:.3} | {} | {gpu} | {boundary} | {:.1} | {:.2} | {} |",
                    fmt_step(r.step),
                    r.max_samples,
                    r.mean_samples,
                    100.0 * r.grid_share,
                    r.de_max,
                    r.de_mean,
                    r.de_var,
                    r.de_above_max,
                    1e3 * r.wall_seconds,
                    1.0 / r.frame_seconds().max(1e-12),
                    flags.trim()
                );
            }
            let _ = writeln!(s);
        }
        s
    }

    /// The rows as CSV (one header line; times in seconds; empty `gpu_s` and `boundary_s`
    /// without timestamps; `surfaces` is `none` for the volume alone).
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "case,method,step,max_samples,mean_samples,grid_share,de_max,de_mean,de_var,de_above_max,pixels,gpu_s,wall_s,capped,non_finite,passes,passes_with_outliers,boundary_s,surfaces\n",
        );
        let surfaces = csv_field(self.surfaces.as_deref().unwrap_or("none"));
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{},{},{},{},{:.4},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.6},{},{},{},{},{},{surfaces}",
                self.case,
                r.method,
                r.step,
                r.max_samples,
                r.mean_samples,
                r.grid_share,
                r.de_max,
                r.de_mean,
                r.de_var,
                r.de_above_max,
                r.pixels,
                r.gpu_seconds.map_or(String::new(), |g| format!("{g:.6}")),
                r.wall_seconds,
                r.capped,
                r.non_finite,
                r.passes(),
                r.passes_with_outliers(),
                r.boundary_seconds
                    .map_or(String::new(), |g| format!("{g:.6}"))
            );
        }
        s
    }
}

/// A CSV field: quoted (inner quotes doubled) where it holds a comma or a quote.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// A step as the thesis prints it (0.128 ... 0.001), more digits for other values.
pub fn fmt_step(step: f64) -> String {
    let s = format!("{step:.6}");
    let s = s.trim_end_matches('0');
    if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    }
}

/// One cell of the summary: a method's fastest passing row in a case and its speedup over the
/// direct method's fastest passing row.
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryCell {
    pub step: f64,
    pub frame_seconds: f64,
    /// `None` where the direct method never passes in this case.
    pub speedup: Option<f64>,
}

/// One case's column of the summary: (case, per method (method, its cell)).
pub type SummaryColumn = (String, Vec<(String, Option<SummaryCell>)>);

/// For each case and method, the fastest passing row and its speedup over direct.
pub fn summary(cases: &[CaseSweep], gate: Gate) -> Vec<SummaryColumn> {
    cases
        .iter()
        .map(|c| {
            let direct = c.fastest("direct", gate).map(|r| r.frame_seconds());
            let cells = c
                .methods()
                .into_iter()
                .map(|m| {
                    let cell = c.fastest(m, gate).map(|r| SummaryCell {
                        step: r.step,
                        frame_seconds: r.frame_seconds(),
                        speedup: direct.map(|d| d / r.frame_seconds().max(1e-12)),
                    });
                    (m.to_string(), cell)
                })
                .collect();
            (c.case.clone(), cells)
        })
        .collect()
}

/// What boundary accuracy leaves to gain in a case: the direct method's fastest row meeting
/// `gate`, its frame and boundary seconds. Every method but the voxelized one (thin, thick, the
/// hybrids, the hierarchy) runs the same pass 1, so none of them can be faster than the direct
/// method by more than `frame / boundary`, however cheap its samples.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryBound {
    pub case: String,
    pub step: f64,
    pub frame_seconds: f64,
    pub boundary_seconds: f64,
}

impl BoundaryBound {
    /// The largest speedup over the direct method's row that a boundary-accurate method can have.
    pub fn max_speedup(&self) -> f64 {
        self.frame_seconds / self.boundary_seconds.max(1e-12)
    }
}

/// [`BoundaryBound`] per case, where the direct method passes and has boundary times.
pub fn boundary_bounds(cases: &[CaseSweep], gate: Gate) -> Vec<BoundaryBound> {
    cases
        .iter()
        .filter_map(|c| {
            let r = c.fastest("direct", gate)?;
            Some(BoundaryBound {
                case: c.case.clone(),
                step: r.step,
                frame_seconds: r.frame_seconds(),
                boundary_seconds: r.boundary_seconds?,
            })
        })
        .collect()
}

/// What the summary's cases drew besides the volume, one line each (empty for a volume-only
/// run): the head of the summary, once above its tables.
pub fn surfaces_markdown(cases: &[CaseSweep]) -> String {
    let mut s = String::new();
    for c in cases {
        if let Some(d) = &c.surfaces {
            let _ = writeln!(s, "- {}: every frame and the reference draw {d}", c.case);
        }
    }
    s
}

/// The summary as a Markdown table under `gate`: methods as rows, cases as columns, each cell
/// "frame ms @ step (speedup x)", "-" where no row passes.
pub fn summary_markdown(cases: &[CaseSweep], gate: Gate) -> String {
    let sum = summary(cases, gate);
    let mut methods: Vec<String> = Vec::new();
    for (_, cells) in &sum {
        for (m, _) in cells {
            if !methods.contains(m) {
                methods.push(m.clone());
            }
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Fastest row meeting {}: frame time in ms @ sampling distance, and the speedup over the direct method's fastest row meeting the same.\n",
        match gate {
            Gate::Strict => format!("both gates (mean dE < {MEAN_GATE}, max dE < {MAX_GATE})"),
            Gate::WithOutliers => format!(
                "the gates except on at most {}% of the pixels (pass*)",
                100.0 * OUTLIER_SHARE
            ),
        }
    );
    let _ = write!(s, "| method |");
    for (case, _) in &sum {
        let _ = write!(s, " {case} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|{}", "---|".repeat(sum.len()));
    for m in &methods {
        let _ = write!(s, "| {m} |");
        for (_, cells) in &sum {
            let cell = cells
                .iter()
                .find(|(n, _)| n == m)
                .and_then(|(_, c)| c.as_ref());
            match cell {
                Some(c) => {
                    let sp = c.speedup.map_or(String::new(), |x| format!(" ({x:.1}x)"));
                    let _ = write!(
                        s,
                        " {:.1} @ {}{sp} |",
                        1e3 * c.frame_seconds,
                        fmt_step(c.step)
                    );
                }
                None => {
                    let _ = write!(s, " - |");
                }
            }
        }
        let _ = writeln!(s);
    }
    let bounds = boundary_bounds(cases, gate);
    if !bounds.is_empty() {
        let _ = writeln!(
            s,
            "\nThe boundary's share of the direct method's fastest row (pass 1, the rays' intersections with the blocks' faces, by GPU timestamps): every method but the voxelized one runs the same pass 1, so none of them can be faster than that row by more than frame / boundary, however cheap its samples.\n"
        );
        let _ = writeln!(
            s,
            "| case | direct row | frame ms | boundary ms | largest possible speedup |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for b in &bounds {
            let _ = writeln!(
                s,
                "| {} | {} | {:.1} | {:.1} | {:.1}x |",
                b.case,
                fmt_step(b.step),
                1e3 * b.frame_seconds,
                1e3 * b.boundary_seconds,
                b.max_speedup()
            );
        }
    }
    s
}
