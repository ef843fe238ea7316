//! Isosurfaces against a closed form: the field `|phi(u) - c|^2` inside a bent, twisted block
//! (`builtin::analytic`), whose level set `r^2` is the sphere `|x - c| = r`. Per pixel the first
//! surface the CPU f64 direct method finds lies within 1e-3 of the pixel's footprint of the
//! exact sphere, its normal within 1 degree of the sphere's; no pixel whose ray meets the sphere
//! misses it, none that misses it shows one, also where the sphere is so small that both of a
//! ray's crossings fall within one step.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::builtin::analytic::{SPHERE_CENTRE, ray_sphere, sphere_level_set};
use isovox_core::intersect::{IntersectOptions, PatchSet};
use isovox_core::raycast::{MarchSettings, View, first_isosurface};
use isovox_core::scene::{Camera, Isosurface, RenderSettings, TransferFunction};

/// A view of the sphere's centre from (0.3, 0.4, 1) at `distance`, 64 x 48 pixels.
fn camera(distance: f64, fov_y_deg: f64) -> Camera {
    let c = DVec3::from_array(SPHERE_CENTRE);
    let eye = c + distance * DVec3::new(0.3, 0.4, 1.0).normalize();
    Camera {
        eye: eye.to_array(),
        target: SPHERE_CENTRE,
        up: [0.0, 1.0, 0.0],
        fov_y_deg,
        resolution: [64, 48],
        near: 0.1,
        far: 10.0,
    }
}

/// The worst errors over the image: position in units of the pixel footprint, normal angle in
/// degrees, and the pixels where the renderer and the closed form disagree about a hit.
struct Errors {
    position: f64,
    angle_deg: f64,
    disagree: Vec<(u32, u32)>,
    hits: usize,
}

fn errors(radius: f64, cam: &Camera, r: &RenderSettings, frustum_stop: bool) -> Errors {
    let model = sphere_level_set(SPHERE_CENTRE);
    let view = View::new(cam);
    let mut r = r.clone();
    r.isosurfaces = vec![Isosurface::at(radius * radius)];
    let size = model.size();
    let set = if frustum_stop {
        MarchSettings::direct(&r, size)
    } else {
        MarchSettings::reference(&r, size, r.step)
    };
    let iopts = IntersectOptions::reference(size);
    let patches = PatchSet::boundary(&model, &Default::default());
    // Transparent: the isosurface alone.
    let tf =
        TransferFunction::from_pairs(&[(0.0, [0.5, 0.5, 0.5, 0.0]), (1.0, [0.5, 0.5, 0.5, 0.0])])
            .unwrap();
    let c = DVec3::from_array(SPHERE_CENTRE);
    let mut e = Errors {
        position: 0.0,
        angle_deg: 0.0,
        disagree: Vec::new(),
        hits: 0,
    };
    for py in 0..view.height {
        for px in 0..view.width {
            let (o, d) = view.ray(px, py);
            let exact = ray_sphere(o, d, c, radius);
            let found = first_isosurface(&model, &patches, &tf, &view, px, py, &set, &iopts);
            match (exact, found) {
                (Some((t1, t2)), Some(hit)) => {
                    e.hits += 1;
                    let x = o + t1 * d;
                    let (w, h) = view.pixel_footprint(x);
                    e.position = e.position.max((hit.lambda - t1).abs() / w.min(h));
                    let cos = hit
                        .normal
                        .normalize()
                        .dot((x - c).normalize())
                        .clamp(-1.0, 1.0);
                    e.angle_deg = e.angle_deg.max(cos.acos().to_degrees());
                    let _ = t2;
                }
                (None, None) => {}
                _ => e.disagree.push((px, py)),
            }
        }
    }
    e
}

fn check(name: &str, e: &Errors, min_hits: usize) {
    eprintln!(
        "{name}: {} pixels on the sphere, worst position {:.2e} footprints, worst normal {:.4} deg, {} disagreeing pixels {:?}",
        e.hits,
        e.position,
        e.angle_deg,
        e.disagree.len(),
        e.disagree
    );
    assert!(e.hits >= min_hits, "{name}: {} hits", e.hits);
    assert!(
        e.position <= 1e-3,
        "{name}: position {:.3e} footprints",
        e.position
    );
    assert!(
        e.angle_deg <= 1.0,
        "{name}: normal {:.3} degrees",
        e.angle_deg
    );
    assert!(
        e.disagree.is_empty(),
        "{name}: hit disagreements at {:?}",
        e.disagree
    );
}

#[test]
fn the_isosurface_is_the_exact_sphere_at_the_reference_settings() {
    let r = RenderSettings {
        step: 0.02,
        ..Default::default()
    };
    check(
        "reference, r 0.25",
        &errors(0.25, &camera(2.5, 30.0), &r, false),
        200,
    );
}

#[test]
fn the_isosurface_is_the_exact_sphere_at_the_interactive_settings() {
    let r = RenderSettings {
        step: 0.02,
        newton_tolerance: 1e-7,
        ..Default::default()
    };
    check(
        "direct, r 0.25",
        &errors(0.25, &camera(2.5, 30.0), &r, true),
        200,
    );
}

#[test]
fn a_sphere_within_one_step_is_found() {
    // Radius 0.004 at step 0.02: every chord is shorter than half a step, so both crossings of
    // a ray fall between two samples, and most rays have no sample inside the sphere. Seen up
    // close (a footprint of 6.5e-4), the sphere covers about 100 pixels.
    let r = RenderSettings {
        step: 0.02,
        ..Default::default()
    };
    check(
        "reference, r 0.004 (thin)",
        &errors(0.004, &camera(0.61, 3.0), &r, false),
        60,
    );
}
