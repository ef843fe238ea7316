mod common;
use isovox_core::voxel::*;
use isovox_gpu::voxelize::*;
use isovox_gpu::{GpuModel, device::test_context};
#[test]
fn dbg() {
    let ctx = test_context().unwrap();
    let model = isovox_core::builtin::by_name("twisted_bar").unwrap();
    let spec = GridSpec::for_model(&model, [40, 36, 32]);
    let gm = GpuModel::upload(&ctx, &model).unwrap();
    let vox = Voxelizer::new(&ctx, &gm).unwrap();
    let newton = VoxelNewton::default();
    let grid = vox.voxelize(&ctx, &gm, &spec, &VoxelizeOptions { newton, levels: Some(1), memory_budget: None }, &mut |_| {}).unwrap();
    let gpu = grid.read_level(&ctx, 0).unwrap();
    let cpu = voxelize_cpu(&model, &spec, &newton, 2);
    let mut n = 0;
    for id in 0..gpu.len() { if (gpu[id][1] > 0.5) != (cpu.data[id][1] > 0.5) { n += 1; } }
    let nan = gpu.iter().filter(|v| !v[0].is_finite()).count();
    println!("{n} differ; {nan} nan; gpu stats {:?} cpu valid {}", grid.stats, cpu.stats.valid);
}
