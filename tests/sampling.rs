//! What lets a scene meet the thesis gates with fewer samples per ray, on the adapter
//! `GpuContext` finds (lavapipe in CI), small images, against the CPU f64 reference:
//!
//! - Early ray termination that lets no background through (the sample that reaches
//!   `early_alpha` takes all the transparency left): in case C (opaque and black) the image no
//!   longer depends on how far a coarse step overshoots, and the direct method meets the gates
//!   at step 0.002 (before: only at 0.001).
//! - Cubic Hermite scalar interpolation (`render.interpolation = "cubic_hermite"`): the GPU
//!   agrees with its CPU twin, a grid method's slopes (central differences) stay within the
//!   gates of the spline's, and at twice the scene's step it is closer to the reference than
//!   linear interpolation in case A.
//! - Adaptive supersampling (more sub-steps where the scalar crosses the transfer function's
//!   narrow pieces): case C meets the gates at step 0.004, and the GPU agrees with its CPU twin.
//! - The refined frustum stop (one unchecked Newton step after Newton stops at the pixel
//!   frustum) with Hermite and adaptive supersampling: case A meets the gates at four times
//!   the scene's step.
//! - Pre-integration (one table lookup per interval): in case C at step 0.004 closer to the
//!   reference than 20 fixed sub-steps, the GPU agrees with its CPU twin (also shaded), and a
//!   frame that does not ask for it builds no table.
//! - `auto`: the thin method pre-integrated, within the gates.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::Model;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Method, ScalarInterpolation, Scene, TransferFunction};
use isovox_eval::{DeltaE, RgbaImage, delta_e_image};

const SMALL: [u32; 2] = [128, 96];

/// The CPU f64 reference of scene `s` (step 0.0005, as the sweep's, 40 supersampling steps,
/// tight Newton, linear).
fn reference(model: &Model, view: &View, tf: &TransferFunction, s: &Scene) -> RgbaImage {
    let set = MarchSettings::reference(&s.render, model.size(), 0.0005);
    cpu_render(model, view, &set, tf, s.background)
}

/// Case C at [`SMALL`] with its reference.
fn case_c_small() -> (Scene, Model, TransferFunction, View, RgbaImage) {
    let (scene, model, tf) = scene("case_c_artifacts.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let reference = reference(&model, &view, &tf, &scene);
    (scene, model, tf, view, reference)
}

fn with(scene: &Scene, step: f64, interpolation: ScalarInterpolation) -> Scene {
    let mut s = scene.clone();
    s.render.step = step;
    s.render.interpolation = interpolation;
    s.validate().unwrap();
    s
}

/// The GPU direct method of `s` against `reference` (8-bit sRGB, CIEDE2000 over all pixels).
fn gpu_direct_de(
    gpu: &Gpu,
    model: &Model,
    view: &View,
    tf: &TransferFunction,
    s: &Scene,
    reference: &RgbaImage,
) -> DeltaE {
    let set = MarchSettings::direct(&s.render, model.size());
    let frame = gpu.render(model, view, &set, tf, s.background);
    assert_eq!(frame.non_finite(), 0);
    assert_eq!(frame.truncated_pixels, 0);
    delta_e_image(&frame_image(&frame).to_srgb8(), &reference.to_srgb8()).unwrap()
}

/// Prints `de` and asserts mean dE < `mean` and max dE < `max` (the callers say what bounds
/// them).
fn assert_within(de: &DeltaE, mean: f64, max: f64, what: &str) {
    eprintln!("{what}: mean dE {:.4}, max {:.3}", de.mean, de.max);
    assert!(
        de.mean < mean && de.max < max,
        "{what}: mean dE {}, max {}",
        de.mean,
        de.max
    );
}

#[test]
fn case_c_meets_the_gates_at_twice_the_step_and_with_adaptive_supersampling_at_four_times() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf, view, reference) = case_c_small();
    // The thesis gates at 0.002. When a stopped ray let the background through its last
    // 1 - alpha, this row had max dE 6.4 and 55 pixels above 5 at 256x192: at step 0.002 a
    // stopped ray showed 0.3% to 1% of the white background, the reference about 1% (sRGB is
    // steep near black).
    let s = with(&scene, 0.002, ScalarInterpolation::Linear);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &reference);
    assert_within(&de, 1.0, 5.0, "case C, direct at step 0.002");
    // At 0.004 the narrow peaks (0.02 of the field range) need more than 20 sub-steps where
    // the scalar crosses them within one sampling interval.
    let mut s = with(&scene, 0.004, ScalarInterpolation::Linear);
    let fixed = gpu_direct_de(&gpu, &model, &view, &tf, &s, &reference);
    eprintln!(
        "case C at step 0.004, 20 sub-steps: mean dE {:.4}, max {:.3}",
        fixed.mean, fixed.max
    );
    s.render.adaptive_supersampling = true;
    let adaptive = gpu_direct_de(&gpu, &model, &view, &tf, &s, &reference);
    assert_within(&adaptive, 1.0, 5.0, "case C at step 0.004, adaptive");
    assert!(adaptive.mean < fixed.mean && adaptive.max < fixed.max);
    // The GPU agrees with its CPU twin under adaptive sub-steps and Hermite together (f32
    // against f64 and the 4096-entry table against the exact function bound the difference).
    s.render.interpolation = ScalarInterpolation::CubicHermite;
    let set = MarchSettings::direct(&s.render, model.size());
    let cpu = cpu_render(&model, &view, &set, &tf, s.background);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &cpu);
    assert_within(&de, 0.1, 5.0, "adaptive and Hermite, GPU vs CPU twin");
}

#[test]
fn hermite_interpolation_on_the_gpu_agrees_with_its_cpu_twin() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("twisted_bar.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let s = with(
        &scene,
        2.0 * scene.render.step,
        ScalarInterpolation::CubicHermite,
    );
    // The same settings on both: the f64 twin of the direct method with Hermite.
    let set = MarchSettings::direct(&s.render, model.size());
    let cpu = cpu_render(&model, &view, &set, &tf, s.background);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &cpu);
    // Bounded by f32 against f64 (Newton's frustum stop lands on slightly different points)
    // and the 4096-entry transfer-function table against the exact one.
    assert_within(&de, 0.1, 5.0, "Hermite, GPU vs CPU twin");
    // Hermite changes the image at this step (it is not linear under another name).
    let linear = with(&scene, 2.0 * scene.render.step, ScalarInterpolation::Linear);
    let lin = gpu_direct_de(&gpu, &model, &view, &tf, &linear, &cpu);
    assert!(
        lin.mean > 2.0 * de.mean,
        "linear vs the Hermite twin: mean dE {} (Hermite's GPU: {})",
        lin.mean,
        de.mean
    );

    // A grid method takes its slopes from the grid (central differences): within the gates of
    // the direct method's spline slopes.
    let mut setup = Setup::new(&gpu.ctx, model);
    let direct = setup.direct(&s, &view, &tf);
    let thick = setup.grid(&s, &view, &tf, Method::ThickBoundaryAccurate, [48, 48, 160]);
    assert_eq!(thick.non_finite(), 0);
    let de = delta_e_image(
        &frame_image(&thick).to_srgb8(),
        &frame_image(&direct).to_srgb8(),
    )
    .unwrap();
    assert_within(
        &de,
        1.0,
        5.0,
        "Hermite, thick (grid slopes) vs direct (spline slopes)",
    );
}

#[test]
fn hermite_at_twice_the_step_is_closer_to_the_reference_than_linear() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("case_a_switchover.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let reference = reference(&model, &view, &tf, &scene);
    for step in [2.0 * scene.render.step, 4.0 * scene.render.step] {
        let [lin, her] = [
            ScalarInterpolation::Linear,
            ScalarInterpolation::CubicHermite,
        ]
        .map(|i| gpu_direct_de(&gpu, &model, &view, &tf, &with(&scene, step, i), &reference));
        eprintln!(
            "case A at step {step}: linear mean dE {:.4} max {:.3}; Hermite mean {:.4} max {:.3}",
            lin.mean, lin.max, her.mean, her.max
        );
        assert!(
            her.mean < lin.mean && her.max < lin.max,
            "step {step}: linear mean dE {} max {}, Hermite mean {} max {}",
            lin.mean,
            lin.max,
            her.mean,
            her.max
        );
    }
}

#[test]
fn case_a_meets_the_gates_at_four_times_the_step_with_hermite_adaptive_and_the_refined_frustum_stop()
 {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf) = scene("case_a_switchover.toml");
    let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
    let reference = reference(&model, &view, &tf, &scene);
    // At 4x the scene's step a sample's Newton starts 0.032 from its point and stops at the
    // pixel frustum, up to its radius (about 0.0075 here) away: across case A's field (gradient
    // ~700 per model unit) that read the scalar up to ~2 off, more than the transfer
    // function's peaks are wide (0.3). Measured before the one refining Newton step: max dE
    // 6.78, 2 pixels above 5; with it: max 0.81.
    let mut s = with(
        &scene,
        4.0 * scene.render.step,
        ScalarInterpolation::CubicHermite,
    );
    s.render.adaptive_supersampling = true;
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &reference);
    assert_within(&de, 1.0, 5.0, "case A at 4x the step, Hermite and adaptive");
    // The GPU agrees with its CPU twin, which refines by the same rule.
    let set = MarchSettings::direct(&s.render, model.size());
    let cpu = cpu_render(&model, &view, &set, &tf, s.background);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &cpu);
    assert_within(&de, 0.1, 5.0, "case A at 4x the step, GPU vs CPU twin");
}

#[test]
fn pre_integration_beats_fixed_sub_steps_in_case_c_and_agrees_with_its_cpu_twin() {
    let Some(gpu) = Gpu::new() else { return };
    let (scene, model, tf, view, reference) = case_c_small();
    let mut s = with(&scene, 0.004, ScalarInterpolation::Linear);
    let set = MarchSettings::direct(&s.render, model.size());
    let frame = gpu.render(&model, &view, &set, &tf, s.background);
    assert_eq!(
        frame.pre_integrated, None,
        "a supersampled frame builds no table"
    );
    let fixed = delta_e_image(&frame_image(&frame).to_srgb8(), &reference.to_srgb8()).unwrap();
    s.render.pre_integration = true;
    s.validate().unwrap();
    let set = MarchSettings::direct(&s.render, model.size());
    assert!(set.pre_integration);
    let frame = gpu.render(&model, &view, &set, &tf, s.background);
    let (n, _) = frame
        .pre_integrated
        .expect("the frame looks its intervals up");
    assert_eq!(
        n,
        isovox::core::preintegration::PreIntegrated::entries_for(&tf) as u32
    );
    let pre = gpu_direct_de(&gpu, &model, &view, &tf, &s, &reference);
    // Measured here (128x96): 20 fixed sub-steps mean dE 0.154, max 5.28 (fails); pre-integrated
    // mean 0.070, max 2.01. The table's axis crowds its cells in the peaks' pieces: with a
    // uniform axis of 401 entries the same row had 7 pixels above 5 at 256x192.
    eprintln!(
        "case C at step 0.004: 20 sub-steps mean dE {:.4} max {:.3}; pre-integrated mean {:.4} max {:.3}",
        fixed.mean, fixed.max, pre.mean, pre.max
    );
    assert!(
        pre.mean < 0.75 * fixed.mean,
        "{} vs {}",
        pre.mean,
        fixed.mean
    );
    assert_within(&pre, 1.0, 5.0, "case C at step 0.004, pre-integrated");

    // The CPU twin reads the same table: f32 against f64 bounds the difference (measured mean
    // dE 0.0003, max 0.87).
    let cpu = cpu_render(&model, &view, &set, &tf, s.background);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &cpu);
    assert_within(&de, 0.01, 2.0, "pre-integrated, GPU vs CPU twin");
    // Shaded: the mean lighting of an interval's ends lights its table colour.
    s.render.shading = Some(Default::default());
    let set = MarchSettings::direct(&s.render, model.size());
    let cpu = cpu_render(&model, &view, &set, &tf, s.background);
    let de = gpu_direct_de(&gpu, &model, &view, &tf, &s, &cpu);
    assert_within(&de, 0.01, 2.0, "pre-integrated and shaded, GPU vs CPU twin");
}

#[test]
fn auto_is_thin_pre_integrated_and_meets_the_gates() {
    // `auto` on the default scene and case A (the switchover, where the criterion holds for
    // part of the samples): the same frame as the thin method pre-integrated, one pass, within
    // the gates of the CPU reference on the app's grid (128 per axis).
    let Some(gpu) = Gpu::new() else { return };
    for name in ["twisted_bar.toml", "case_a_switchover.toml"] {
        let (scene, model, tf) = scene(name);
        let view = View::with_size(&scene.camera, SMALL[0], SMALL[1]);
        let reference = reference(&model, &view, &tf, &scene);
        let mut s = Setup::new(&gpu.ctx, model);
        let auto = s.grid(&scene, &view, &tf, Method::Auto, [128; 3]);
        let mut pre = scene.clone();
        pre.render.pre_integration = true;
        let thin = s.grid(&pre, &view, &tf, Method::ThinBoundaryAccurate, [128; 3]);
        assert_eq!(
            auto.rgba, thin.rgba,
            "{name}: auto is not thin pre-integrated"
        );
        assert!(auto.pre_integrated.is_some() && auto.one_pass, "{name}");
        assert_eq!(s.builds(), 1, "{name}: one grid for both");
        let de = delta_e_image(&frame_image(&auto).to_srgb8(), &reference.to_srgb8()).unwrap();
        assert_within(
            &de,
            1.0,
            5.0,
            &format!("{name}: auto against the reference"),
        );
    }
}
