//! Voxelization time (compute shader) of the twisted bar and the multi-block part at 128 and
//! 256 voxels along the longest axis (cubic voxels), on the adapter `GpuContext` picks; Newton
//! iterations per voxel (mean, max) are printed beside the timings.
//!
//! The 128 grids are criterion benchmarks (10 samples). A 256 grid takes minutes on lavapipe, so
//! it is timed once (after the 128 runs warmed the pipelines) and printed, not sampled; set
//! `ISOVOX_BENCH_SAMPLE_ALL=1` to sample it too (on a real GPU).
//!
//! `cargo bench --bench voxelize` runs it; `ISOVOX_BENCH_SMALL=1` shrinks the grids to 16 and 32
//! (what CI runs, once, through `cargo test --benches`).

use criterion::{Criterion, criterion_group, criterion_main};
use isovox::core::voxel::GridSpec;
use isovox::gpu::GpuModel;
use isovox::gpu::voxelize::{VoxelizeOptions, Voxelizer};
use std::time::Duration;

fn voxelize(c: &mut Criterion) {
    // The one device helper of the tests: prints the adapter; no adapter fails under CI.
    let Some(ctx) = isovox::gpu::device::test_context() else {
        return;
    };
    let small = std::env::var_os("ISOVOX_BENCH_SMALL").is_some();
    let sizes: &[u32] = if small { &[16, 32] } else { &[128, 256] };
    let mut group = c.benchmark_group("voxelize");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for name in ["twisted_bar", "multi_block_part"] {
        let model = isovox::core::builtin::by_name(name).expect("built-in model");
        let gm = GpuModel::upload(&ctx, &model).expect("upload");
        let vox = Voxelizer::new(&ctx, &gm).expect("pipelines");
        for &n in sizes {
            let spec = GridSpec::cubic(&model, n);
            let opts = VoxelizeOptions {
                levels: Some(1),
                ..Default::default()
            };
            let grid = vox
                .voxelize(&ctx, &gm, &spec, &opts, &mut |_| {})
                .expect("voxelize");
            let [nx, ny, nz] = spec.res;
            eprintln!(
                "{name} {nx}x{ny}x{nz}: {:.3} s, {:.1} MiB, {} valid; Newton iterations per voxel mean {:.2} max {}; {} capped",
                grid.seconds,
                grid.bytes as f64 / (1 << 20) as f64,
                grid.stats.valid,
                grid.stats.mean_iterations(),
                grid.stats.max_iterations,
                grid.stats.failed
            );
            let sample = n == sizes[0] || std::env::var_os("ISOVOX_BENCH_SAMPLE_ALL").is_some();
            if sample {
                group.bench_function(format!("{name}/{n}"), |b| {
                    b.iter(|| {
                        vox.voxelize(&ctx, &gm, &spec, &opts, &mut |_| {})
                            .expect("voxelize")
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, voxelize);
criterion_main!(benches);
