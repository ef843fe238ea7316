//! The deformed shape (`phi + s u`, `isovox_core::deform`) on the adapter `GpuContext` finds
//! (lavapipe in CI), through the render facade:
//!
//! - a model displaced by a constant vector on another basis (order 1: the geometry is rebuilt
//!   in its C0 form) renders like the translated model built directly, and a left-handed block
//!   displaced by a linear field `u = A x` like its control points mapped by `I + A`: the GPU's
//!   image of the displaced model against the CPU f64 reference of the direct one under the
//!   thesis gates (mean dE < 1, max dE < 5), and against the GPU's image of the direct one;
//! - IFEM's `Field3D-1P` result displaced by its `u` renders with no non-finite pixel, no
//!   truncated ray, and meets the gates against the CPU f64 twin.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use glam::{DMat3, DVec3};
use isovox::core::deform::{Displacement, VectorFields, displace_model};
use isovox::core::formats::{LoadOptions, load_model};
use isovox::core::knots::KnotVector;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{ModelSource, Scene};
use isovox::core::{Block, Model, SplineVolume, builtin};
use isovox_eval::delta_e_image;

const SMALL: [u32; 2] = [96, 72];

/// The default scene's settings with a camera fitted to `model` at [`SMALL`].
fn scene_for(model: &Model) -> Scene {
    let mut s = Scene::for_model(
        ModelSource::Builtin {
            name: "x".into(),
            derived: None,
        },
        model,
    );
    s.camera.resolution = SMALL;
    s
}

/// The GPU's direct image of `displaced` against the CPU f64 reference of `direct` and against
/// the GPU's image of `direct`, with one camera and transfer function: both dE, printed.
fn displaced_against_direct(gpu: &Gpu, displaced: &Model, direct: &Model, name: &str) {
    let scene = scene_for(direct);
    let view = View::new(&scene.camera);
    let tf = scene.transfer_function(direct.field_range()).unwrap();
    let set = MarchSettings::direct(&scene.render, direct.size());
    let frame = gpu.render(displaced, &view, &set, &tf, scene.background);
    assert_eq!(frame.non_finite(), 0, "{name}: non-finite pixels");
    assert_eq!(frame.truncated_pixels, 0, "{name}: truncated rays");
    let image = frame_image(&frame).to_srgb8();
    let reference = MarchSettings::reference(&scene.render, direct.size(), 0.5 * scene.render.step);
    let cpu = cpu_render(direct, &view, &reference, &tf, scene.background);
    let de = delta_e_image(&image, &cpu.to_srgb8()).unwrap();
    let same = gpu.render(direct, &view, &set, &tf, scene.background);
    let twin = delta_e_image(&image, &frame_image(&same).to_srgb8()).unwrap();
    eprintln!(
        "{name}: displaced (GPU) vs direct (CPU reference): mean dE {:.4}, max {:.3}; vs direct (GPU): mean {:.5}, max {:.4}",
        de.mean, de.max, twin.mean, twin.max
    );
    gates(&de, name);
    gates(&twin, &format!("{name}, GPU vs GPU"));
}

#[test]
fn a_constant_displacement_renders_like_the_translated_model() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let model = builtin::twisted_bar();
    let c = DVec3::new(0.04, -0.03, 0.05);
    let one = KnotVector::new(vec![0.0, 1.0], 1).unwrap();
    let u = SplineVolume::new(
        [one.clone(), one.clone(), one],
        3,
        c.to_array().to_vec(),
        None,
    )
    .unwrap();
    let displaced = displace_model(&model, &[u], "'c'", 1.0).unwrap();
    // The geometry is now on another basis (C0 at every breakpoint), the same function.
    assert_ne!(
        displaced.blocks[0].geometry.knots(),
        model.blocks[0].geometry.knots()
    );
    let direct = model.transformed(1.0, c).unwrap();
    displaced_against_direct(&gpu, &displaced, &direct, "twisted bar + constant");
}

#[test]
fn a_linear_displacement_renders_like_the_mapped_left_handed_block() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let model = builtin::left_handed_block();
    let b = &model.blocks[0];
    let g = &b.geometry;
    let a = DMat3::from_cols_array(&[0.25, -0.1, 0.05, 0.2, 0.15, -0.1, 0.0, 0.1, -0.2]);
    let on_basis = |f: &dyn Fn(DVec3) -> DVec3| {
        let coefs = (0..g.num_ctrl())
            .flat_map(|i| f(g.control_point(i)).to_array())
            .collect();
        SplineVolume::new(g.knots().clone(), 3, coefs, None).unwrap()
    };
    let u = on_basis(&|p| a * p);
    let displaced = displace_model(&model, &[u], "'A x'", 1.0).unwrap();
    let m = DMat3::IDENTITY + a;
    let direct = Model {
        blocks: vec![Block::new(b.name.clone(), on_basis(&|p| m * p), b.field.clone()).unwrap()],
        field_name: model.field_name.clone(),
        ..Model::default()
    };
    displaced_against_direct(&gpu, &displaced, &direct, "left-handed block + A x");
}

/// The Field3D result showing `field`, displaced by its `u` at `scale`.
fn field3d(data: &std::path::Path, field: &str, scale: f64) -> Model {
    let opts = LoadOptions {
        field_name: Some(field.into()),
        displacement: Some(Displacement {
            fields: VectorFields::Named("u".into()),
            scale,
        }),
        ..Default::default()
    };
    let model = load_model(&data.join("ifem__Field3D-1P.hdf5"), &opts)
        .unwrap()
        .model;
    isovox::core::derived::shown(model, None).unwrap()
}

/// The GPU's direct frame of `model` in `scene` against the CPU twin, under the gates.
fn against_twin(
    gpu: &Gpu,
    model: &Model,
    scene: &Scene,
    name: &str,
) -> isovox::gpu::raycast::Frame {
    let view = View::new(&scene.camera);
    let tf = scene.transfer_function(model.field_range()).unwrap();
    let (frame, de) = direct_against_twin(gpu, model, &view, &tf, scene, name);
    gates(&de, name);
    frame
}

#[test]
fn the_field3d_result_displaced_by_its_u_renders_finite() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let Some(data) = shared_data() else { return };
    let (undeformed, model) = (field3d(&data, "p-rec", 0.0), field3d(&data, "p-rec", 0.5));
    assert!(model.bbox().max.x > undeformed.bbox().max.x + 0.1);
    let scene = scene_for(&undeformed);
    let frame = against_twin(&gpu, &model, &scene, "Field3D + 0.5 u");
    let view = View::new(&scene.camera);
    let tf = scene.transfer_function(model.field_range()).unwrap();
    let set = MarchSettings::direct(&scene.render, model.size());
    // The shape moved: the images of the undeformed and the deformed result differ.
    let before = gpu.render(&undeformed, &view, &set, &tf, scene.background);
    let moved = delta_e_image(
        &frame_image(&frame).to_srgb8(),
        &frame_image(&before).to_srgb8(),
    )
    .unwrap();
    assert!(moved.max > 10.0, "the deformation does not show: {moved:?}");
}

#[test]
fn the_field3d_velocity_shows_its_magnitude_undeformed_and_deformed() {
    // `u` has 3 components: the model holds it as a vector field and shows |u| (ParaView's
    // default for a vector array), on the undeformed and on the phi + 0.5 u shape.
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    let Some(data) = shared_data() else { return };
    for scale in [0.0, 0.5] {
        let model = field3d(&data, "u", scale);
        let name = format!("Field3D + {scale} u, |u|");
        assert_eq!(model.shown_name().as_deref(), Some("|u|"), "{name}");
        let (lo, hi) = model.field_range().unwrap();
        // |u| at the corner (1, 1, 1) is |(1, 1, -2)| / 3 = sqrt(6) / 3, its largest value.
        assert!(
            lo.abs() < 1e-12 && (hi - 6f64.sqrt() / 3.0).abs() < 1e-9,
            "{name}: ({lo}, {hi})"
        );
        against_twin(&gpu, &model, &scene_for(&model), &name);
    }
}
