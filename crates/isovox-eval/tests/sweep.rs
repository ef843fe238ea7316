//! The sweep's tables, pass marks, summary speedups and plots on a synthetic sweep (no GPU).
#![allow(clippy::unwrap_used)]

use isovox_eval::sweep::{
    CaseSweep, Gate, SweepRow, boundary_bounds, fmt_step, summary, summary_markdown,
    surfaces_markdown,
};

fn row(method: &str, step: f64, de_max: f64, de_mean: f64, seconds: f64) -> SweepRow {
    SweepRow {
        method: method.into(),
        step,
        max_samples: (1.0 / step) as u32,
        mean_samples: 0.5 / step,
        grid_share: 0.25,
        de_max,
        de_mean,
        de_var: 0.1,
        de_above_max: usize::from(de_max >= 5.0),
        pixels: 3072,
        gpu_seconds: Some(seconds),
        // A tenth of the frame at the boundary, except for the hybrid's.
        boundary_seconds: Some(if method == "direct" {
            seconds / 10.0
        } else {
            seconds / 4.0
        }),
        wall_seconds: seconds * 1.1,
        capped: 0,
        non_finite: 0,
    }
}

fn case() -> CaseSweep {
    CaseSweep {
        case: "case_x".into(),
        title: "synthetic".into(),
        adapter: "test adapter".into(),
        size: [64, 48],
        frames: 3,
        setup: vec!["grid: none".into()],
        surfaces: None,
        rows: vec![
            row("direct", 0.008, 9.0, 0.9, 0.2),
            row("direct", 0.004, 4.0, 0.5, 0.4),
            row("direct", 0.002, 2.0, 0.2, 0.8),
            row("hybrid_direct_thin", 0.008, 6.0, 0.9, 0.05),
            row("hybrid_direct_thin", 0.004, 4.9, 0.99, 0.1),
            // Passes the gates on dE but has a NaN pixel: never a pass.
            SweepRow {
                non_finite: 1,
                ..row("hybrid_direct_thin", 0.002, 1.0, 0.1, 0.01)
            },
        ],
    }
}

#[test]
fn gates_fastest_passing_rows_and_speedups() {
    let c = case();
    assert_eq!(c.methods(), ["direct", "hybrid_direct_thin"]);
    let passes: Vec<bool> = c.rows.iter().map(|r| r.passes()).collect();
    assert_eq!(passes, [false, true, true, false, true, false]);
    assert_eq!(c.fastest_passing("direct").unwrap().step, 0.004);
    assert_eq!(c.fastest_passing("hybrid_direct_thin").unwrap().step, 0.004);
    // A mean of exactly the gate fails (strict inequality as in the thesis).
    assert!(!row("m", 0.1, 1.0, 1.0, 1.0).passes());
    assert!(!row("m", 0.1, 5.0, 0.5, 1.0).passes());
    let s = summary(std::slice::from_ref(&c), Gate::Strict);
    let cells = &s[0].1;
    let thin = cells[1].1.as_ref().unwrap();
    assert!((thin.speedup.unwrap() - 4.0).abs() < 1e-12);
    assert!((cells[0].1.as_ref().unwrap().speedup.unwrap() - 1.0).abs() < 1e-12);
    // Without timestamps the wall time is compared.
    let mut no_ts = c;
    for r in &mut no_ts.rows {
        r.gpu_seconds = None;
    }
    assert!((no_ts.fastest_passing("direct").unwrap().frame_seconds() - 0.44).abs() < 1e-12);
}

#[test]
fn the_boundary_bounds_every_method_that_runs_pass_1() {
    let c = case();
    let b = boundary_bounds(std::slice::from_ref(&c), Gate::Strict);
    assert_eq!(b.len(), 1);
    assert_eq!((b[0].case.as_str(), b[0].step), ("case_x", 0.004));
    assert!((b[0].max_speedup() - 10.0).abs() < 1e-12);
    // The hybrid's passing row (4.0x) is within it.
    let s = summary(std::slice::from_ref(&c), Gate::Strict);
    assert!(s[0].1[1].1.as_ref().unwrap().speedup.unwrap() <= b[0].max_speedup());
    // No bound without boundary times (no timestamps) or without a passing direct row.
    let mut untimed = c.clone();
    for r in &mut untimed.rows {
        r.boundary_seconds = None;
    }
    assert!(boundary_bounds(&[untimed], Gate::Strict).is_empty());
    let mut failing = c;
    failing.rows.retain(|r| r.method != "direct");
    assert!(boundary_bounds(&[failing], Gate::Strict).is_empty());
    assert!(!summary_markdown(&[], Gate::Strict).contains("largest possible speedup"));
}

#[test]
fn markdown_and_csv_have_one_line_per_row() {
    let c = case();
    let md = c.markdown();
    assert_eq!(md.matches("| **pass**").count(), 3, "{md}");
    assert_eq!(md.matches("1 non-finite").count(), 1);
    assert!(md.contains("### direct") && md.contains("### hybrid_direct_thin"));
    // Thesis formatting of the steps and the FPS of the first row (1 / 0.2 s).
    // One pixel of 3072 above 5 is within the 0.1% outlier share: pass*.
    assert!(
        md.contains(
            "| 0.008 | 125 | 62.5 | 25% | 9.00 | 0.900 | 0.100 | 1 | 200.0 | 20.0 | 220.0 | 5.00 | pass* |"
        ),
        "{md}"
    );
    let csv = c.csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + c.rows.len());
    let header = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == header));
    assert!(lines[0].ends_with(",boundary_s,surfaces"), "{}", lines[0]);
    assert!(
        lines[2].ends_with(",true,true,0.040000,none"),
        "{}",
        lines[2]
    );
    assert!(
        lines[1].ends_with(",false,true,0.020000,none"),
        "{}",
        lines[1]
    );
    assert!(!md.contains("Surfaces:") && !md.contains(", with "), "{md}");
    assert!(surfaces_markdown(std::slice::from_ref(&c)).is_empty());
    let sm = summary_markdown(std::slice::from_ref(&c), Gate::Strict);
    assert!(
        sm.contains("| hybrid_direct_thin | 100.0 @ 0.004 (4.0x) |"),
        "{sm}"
    );
    // With outliers allowed, the 0.008 rows pass: direct 200 ms, the hybrid 50 ms.
    let relaxed = summary_markdown(&[c], Gate::WithOutliers);
    assert!(
        relaxed.contains("| direct | 200.0 @ 0.008 (1.0x) |"),
        "{relaxed}"
    );
    assert!(
        relaxed.contains("| hybrid_direct_thin | 50.0 @ 0.008 (4.0x) |"),
        "{relaxed}"
    );
    // The bound: the direct method's fastest passing row, 400 ms with 40 ms at the boundary.
    assert!(
        sm.contains("| case_x | 0.004 | 400.0 | 40.0 | 10.0x |"),
        "{sm}"
    );
    assert_eq!(fmt_step(0.128), "0.128");
    assert_eq!(fmt_step(0.0005), "0.0005");
    assert_eq!(fmt_step(1.0), "1.0");
}

/// A case with surfaces says so in its head line, every method's heading, every CSV row (quoted
/// where the words hold a comma), the plots and the summary's head; every method keeps its rows
/// and its summary cell.
#[test]
fn surfaces_are_named_everywhere() {
    let mut c = case();
    c.surfaces = Some("isosurface 55 (RGB 1 0 0, opacity 0.5); the volume transparent".into());
    let md = c.markdown();
    for part in [
        "Surfaces: every frame and the reference draw isosurface 55 (RGB 1 0 0, opacity 0.5); the volume transparent.",
        "### direct, with isosurface 55 (RGB 1 0 0, opacity 0.5); the volume transparent\n",
        "### hybrid_direct_thin, with isosurface 55 (RGB 1 0 0, opacity 0.5); the volume transparent\n",
    ] {
        assert!(md.contains(part), "lacks {part:?}:\n{md}");
    }
    assert_eq!(md.matches("### ").count(), 2, "{md}");
    let csv = c.csv();
    assert_eq!(csv.lines().count(), 1 + c.rows.len());
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l
                .ends_with(",\"isosurface 55 (RGB 1 0 0, opacity 0.5); the volume transparent\"")),
        "{csv}"
    );
    let dir = tempfile::tempdir().unwrap();
    isovox_eval::plot::plot_de_vs_step(&c, dir.path().join("step.png")).unwrap();
    isovox_eval::plot::plot_de_vs_time(&c, dir.path().join("time.png")).unwrap();
    c.surfaces = Some("a, b \"c\"".into());
    assert!(
        c.csv()
            .lines()
            .nth(1)
            .unwrap()
            .ends_with(",\"a, b \"\"c\"\"\"")
    );
    let head = surfaces_markdown(std::slice::from_ref(&c));
    assert_eq!(
        head, "- case_x: every frame and the reference draw a, b \"c\"\n",
        "{head}"
    );
    let sm = summary_markdown(&[c], Gate::Strict);
    assert!(sm.contains("| direct | 400.0 @ 0.004 (1.0x) |"), "{sm}");
    assert!(
        sm.contains("| hybrid_direct_thin | 100.0 @ 0.004 (4.0x) |"),
        "{sm}"
    );
}

#[test]
fn plots_draw_every_method_and_the_gates() {
    let dir = tempfile::tempdir().unwrap();
    let c = case();
    type Plot = fn(&CaseSweep, &std::path::Path) -> Result<(), isovox_eval::EvalError>;
    let plots: [(&str, Plot); 2] = [
        ("step.png", |c, p| isovox_eval::plot::plot_de_vs_step(c, p)),
        ("time.png", |c, p| isovox_eval::plot::plot_de_vs_time(c, p)),
    ];
    for (name, f) in plots {
        let p = dir.path().join(name);
        f(&c, &p).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 480));
        let count = |rgb: [u8; 3]| img.pixels().filter(|p| p.0 == rgb).count();
        // The first two palette colours (one per method) and black (gates, axes, text).
        assert!(count([31, 119, 180]) > 50, "{name}: no direct line");
        assert!(count([255, 127, 14]) > 50, "{name}: no hybrid line");
        assert!(count([0, 0, 0]) > 500, "{name}: no axes or gates");
    }
    let empty = CaseSweep {
        rows: Vec::new(),
        ..c
    };
    let e = isovox_eval::plot::plot_de_vs_step(&empty, dir.path().join("e.png")).unwrap_err();
    assert!(e.to_string().contains("no rows"), "{e}");
}
