//! Measures the WGSL spline evaluation rate (points + Jacobian + field) on the current adapter.
use isovox_gpu::probe::SplineProbe;
use isovox_gpu::{GpuContext, GpuModel};
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ctx = GpuContext::headless()?;
    let model = isovox_core::builtin::twisted_bar();
    let gm = GpuModel::upload(&ctx, &model)?;
    let probe = SplineProbe::new(&ctx, &gm)?;
    let n = 1 << 20;
    let q: Vec<(usize, [f64; 3])> = (0..n)
        .map(|i| {
            (
                0,
                [
                    (i % 97) as f64 / 97.0,
                    (i % 89) as f64 / 89.0,
                    (i % 83) as f64 / 83.0,
                ],
            )
        })
        .collect();
    probe.eval(&ctx, &gm, &q[..1024])?;
    let t = std::time::Instant::now();
    probe.eval(&ctx, &gm, &q)?;
    let s = t.elapsed().as_secs_f64();
    println!(
        "{}: {n} evaluations (geometry + Jacobian + field) in {s:.3} s = {:.2} M/s",
        ctx.describe(),
        n as f64 / s / 1e6
    );
    Ok(())
}
