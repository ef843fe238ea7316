//! Derived fields on the adapter `GpuContext` finds (lavapipe in CI), through the render facade:
//! the GPU's direct method against its CPU f64 twin (the same settings) under the thesis gates
//! (mean dE < 1, max dE < 5) for each derived field, with and without shading (whose normal is
//! the central-difference gradient), an isosurface of the scaled Jacobian, and no non-finite
//! pixel; and the image differs from the model's own field.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use isovox::core::derived::DerivedField;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Isosurface, Scene, Shading};
use isovox_eval::delta_e_image;

/// GPU against the CPU twin for the scene `s` on `model`; returns the mean dE.
fn against_twin(gpu: &Gpu, model: &isovox::core::Model, s: &Scene, name: &str) -> f64 {
    let tf = s.transfer_function(model.field_range()).unwrap();
    let view = View::with_size(&s.camera, 96, 72);
    let set = MarchSettings::direct(&s.render, model.size());
    let frame = gpu.render(model, &view, &set, &tf, s.background);
    assert_eq!(frame.non_finite(), 0, "{name}: non-finite pixels");
    assert_eq!(frame.truncated_pixels, 0, "{name}: truncated rays");
    let cpu = cpu_render(model, &view, &set, &tf, s.background);
    let de = delta_e_image(&frame_image(&frame).to_srgb8(), &cpu.to_srgb8()).unwrap();
    eprintln!(
        "{name}: GPU direct vs CPU twin: mean dE {:.4}, max {:.3}",
        de.mean, de.max
    );
    assert!(
        de.mean < 1.0 && de.max < 5.0,
        "{name}: mean dE {:.4}, max {:.3}",
        de.mean,
        de.max
    );
    de.mean
}

#[test]
fn derived_fields_render_as_their_cpu_twin() {
    let Some(gpu) = Gpu::new() else {
        panic!("no GPU adapter");
    };
    for (file, d) in [
        ("twisted_bar.toml", DerivedField::ScaledJacobian),
        ("twisted_bar.toml", DerivedField::GradientMagnitude),
        ("case_d_multiblock.toml", DerivedField::DetJacobian),
    ] {
        let (scene, model, _) = scene(file);
        let derived = model.clone().with_derived(Some(d)).unwrap();
        let mut s = scene.clone();
        s.render.empty_space_skipping = false;
        for shading in [false, true] {
            s.render.shading = shading.then(Shading::default);
            let name = format!(
                "{file}, {}{}",
                d.name(),
                if shading { ", shaded" } else { "" }
            );
            against_twin(&gpu, &derived, &s, &name);
        }
        // An isosurface of the derived field, through its middle.
        let (lo, hi) = derived.field_range().unwrap();
        s.render.shading = None;
        s.render.isosurfaces = vec![Isosurface::at(0.5 * (lo + hi))];
        against_twin(
            &gpu,
            &derived,
            &s,
            &format!("{file}, {} isosurface", d.name()),
        );
        // The derived image is not the field's.
        let view = View::with_size(&scene.camera, 48, 36);
        let set = MarchSettings::direct(&scene.render, model.size());
        let own = cpu_render(
            &model,
            &view,
            &set,
            &scene.transfer_function(model.field_range()).unwrap(),
            scene.background,
        );
        let tf = scene.transfer_function(derived.field_range()).unwrap();
        let shown = cpu_render(&derived, &view, &set, &tf, scene.background);
        let changed = own
            .data
            .iter()
            .zip(&shown.data)
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            changed > 100,
            "{file}, {}: {changed} pixels differ",
            d.name()
        );
    }
}
