//! `isovox diff`: CIEDE2000 between two images.

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct DiffArgs {
    /// The first image (PNG).
    pub a: PathBuf,
    /// The second image (PNG), of the same size.
    pub b: PathBuf,
    /// Write the colour-coded dE map (thesis table 3.1: grey <= 1, blue <= 5, green <= 10, red).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(d: &DiffArgs) -> Result<()> {
    let a = isovox_eval::read_png(&d.a)?;
    let b = isovox_eval::read_png(&d.b)?;
    let de = isovox_eval::delta_e_image(&a, &b)?;
    if let Some(o) = &d.output {
        isovox_eval::write_png8(&de.color_map(), o)?;
    }
    let pass = de.passes(isovox_eval::MEAN_GATE, isovox_eval::MAX_GATE);
    let worst = de
        .argmax()
        .map_or(String::new(), |(x, y)| format!(" at pixel ({x}, {y})"));
    println!(
        "dE (CIEDE2000, {} pixels): max {:.4}{worst}, mean {:.4}, variance {:.4}; {} pixels above {}; gates mean < {} and max < {}: {}",
        de.count,
        de.max,
        de.mean,
        de.variance,
        de.count_above(isovox_eval::MAX_GATE),
        isovox_eval::MAX_GATE,
        isovox_eval::MEAN_GATE,
        isovox_eval::MAX_GATE,
        if pass { "pass" } else { "fail" }
    );
    Ok(())
}
