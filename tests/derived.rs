//! Derived fields on the adapter `GpuContext` finds (lavapipe in CI), through the render facade:
//! the GPU's direct method against its CPU f64 twin (the same settings) under the thesis gates
//! (mean dE < 1, max dE < 5) for each derived field, with and without shading (whose normal is
//! the central-difference gradient), an isosurface of each, and no non-finite pixel; and the
//! image differs from the model's own field. The magnitude is that of u = phi - c, the vector
//! field packed in the field's place.
#![allow(clippy::unwrap_used)]

mod common;
#[path = "../crates/isovox-core/tests/support/offset_vector.rs"]
mod offset_vector;

use common::*;
use isovox::core::derived::DerivedField;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{Isosurface, Scene, Shading};

/// GPU against the CPU twin for the scene `s` on `model` at 96x72, under the gates.
fn against_twin(gpu: &Gpu, model: &isovox::core::Model, s: &Scene, name: &str) {
    let tf = s.transfer_function(model.field_range()).unwrap();
    let view = View::with_size(&s.camera, 96, 72);
    gates(
        &direct_against_twin(gpu, model, &view, &tf, s, name).1,
        name,
    );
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
        ("twisted_bar.toml", DerivedField::Magnitude),
    ] {
        let (scene, model, _) = scene(file);
        // The magnitude of u = phi - c: the distance to a point beside the bar's middle.
        let model = match d {
            DerivedField::Magnitude => offset_vector::with_offset_vector(&model, [0.4, 0.0, 0.0]),
            _ => model,
        };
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
