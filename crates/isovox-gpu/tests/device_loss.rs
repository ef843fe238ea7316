//! A device lost during work is an error from every entry point, never a panic: the device is
//! destroyed (what a driver reset or a removed GPU does to wgpu) between frames and in the middle
//! of a voxelization, and each call afterwards must return `Err` naming what it was doing.
#![allow(clippy::unwrap_used)]

use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::{Camera, RenderSettings, TfPoint, TransferFunction};
use isovox_core::voxel::GridSpec;
use isovox_gpu::voxelize::{VoxelizeOptions, Voxelizer};
use isovox_gpu::{GpuModel, RenderParams, Renderer};

#[test]
fn a_lost_device_is_an_error_not_a_panic() {
    let Some(ctx) = isovox_gpu::device::test_context() else {
        return;
    };
    let model = std::sync::Arc::new(isovox_core::builtin::twisted_bar());
    let mut renderer = Renderer::new(&ctx, model.clone()).unwrap();
    let vox = Voxelizer::new(&ctx, renderer.gpu_model()).unwrap();
    let camera = Camera::fit(
        &model.bbox(),
        glam::DVec3::new(0.6, -0.5, -1.0),
        glam::DVec3::Y,
        45.0,
        [32, 24],
    );
    let view = View::new(&camera);
    let set = MarchSettings::direct(&RenderSettings::default(), model.size());
    let tf = TransferFunction::new(vec![
        TfPoint {
            value: 0.0,
            rgba: [0.0, 0.0, 1.0, 0.2],
        },
        TfPoint {
            value: 1.0,
            rgba: [1.0, 0.0, 0.0, 0.2],
        },
    ])
    .unwrap();
    let params = RenderParams::new(&model, view, set, tf, [1.0; 4]);
    // Works before.
    let frame = renderer.render(&params).unwrap().frame;
    assert_eq!(frame.non_finite(), 0);
    ctx.device.destroy();
    let err = renderer
        .render(&params)
        .expect_err("rendering on a destroyed device");
    let msg = err.to_string();
    eprintln!("render after loss: {msg}");
    assert!(
        msg.contains("lost") || msg.contains("invalid") || msg.contains("destroyed"),
        "{msg}"
    );
    let spec = GridSpec::for_model(&model, [8, 8, 8]);
    let err = vox
        .voxelize(
            &ctx,
            renderer.gpu_model(),
            &spec,
            &VoxelizeOptions::default(),
            &mut |_| {},
        )
        .expect_err("voxelizing on a destroyed device");
    eprintln!("voxelize after loss: {err}");
    assert!(GpuModel::upload(&ctx, &model).is_err(), "upload after loss");
}
