//! Numerically hard cases, on the adapter `GpuContext` finds (lavapipe in CI), small images.
//!
//! Every case renders with the direct method and with hybrid direct/thick (a 32^3 grid), each
//! twice, and asserts:
//! - no NaN/Inf pixel, no overflowed hit list, no unpaired hit, no ray cut by the driver;
//! - the two runs are bit-identical (colour and per-pixel statistics);
//! - against the CPU f64 reference (half the step, 40 supersampling steps, tight Newton, the
//!   camera located in f64): mean dE < 1 and max dE < 5, the thesis gates.
//!
//! Where the method itself misses the gates (stated per case: `Case::method_limit`), the GPU is
//! gated against the f64 CPU twin of the same method instead, and the method's own error is
//! printed; `Case::outliers` allows the sweep's pass* rule (0.1% of the pixels) with a reason.
//!
//! The cases (one test per group below): collapsed faces and a degenerate axis, a 1e-4 thin
//! shell, C0 knots, tensor-product weights from 0.05 to 20, a left-handed block, shared faces,
//! 12 stacked blocks (24 hits along a ray), grazing silhouettes, rays along a face, the camera
//! inside a block and on a face, the criterion at the image centre, just past the near plane
//! and 1e4 model sizes away, the same model at 1e-3, 1e4 and 1e6 from the origin, spiky,
//! transparent and opaque transfer functions, steps larger than the model and 1e-5 of it (capped
//! rays counted, samples per ray equal to the CPU twin's and to thin's, whose chunks are longer),
//! and every file in `../shared/data`.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use glam::DVec3;
use isovox::core::raycast::{MarchSettings, View};
use isovox::core::scene::{
    Camera, Method, ModelSource, RenderSettings, Scene, TfPoint, TransferFunction,
};
use isovox::core::{Block, KnotVector, Model, SplineVolume, builtin};
use isovox::gpu::GpuContext;
use isovox::gpu::raycast::Frame;
use isovox_eval::delta_e_image;

/// Image size of the cases: odd, so that the centre pixel's ray is the view axis (x = 0 in eq.
/// 5.6) and the centre row lies in the camera's horizontal plane.
const SIZE: [u32; 2] = [65, 49];
/// Voxel grid of the hybrid: coarse, so that it builds in about a second on lavapipe.
const GRID: u32 = 32;

struct Case {
    name: String,
    model: Model,
    camera: Camera,
    tf: TransferFunction,
    render: RenderSettings,
    /// Where the method's own error exceeds the gates (documented per case), the GPU is gated
    /// against its CPU f64 twin with the same settings instead of the reference.
    method_limit: Option<&'static str>,
    /// Where a few pixels legitimately differ (documented per case): up to 0.1% of the pixels may
    /// be unpaired or above the max gate (the sweep's pass* rule).
    outliers: Option<&'static str>,
}

/// What one case gave.
struct Outcome {
    direct: Frame,
    hybrid: Frame,
}

impl Case {
    fn new(name: impl Into<String>, model: Model, camera: Camera) -> Self {
        let tf = rainbow(&model);
        let size = model.size();
        Self {
            name: name.into(),
            camera,
            tf,
            render: RenderSettings {
                step: 0.008 * size,
                standard_length: 0.008 * size,
                ..Default::default()
            },
            model,
            method_limit: None,
            outliers: None,
        }
    }

    /// Allows 0.1% outlier pixels, for the stated reason.
    fn outliers(mut self, why: &'static str) -> Self {
        self.outliers = Some(why);
        self
    }

    /// Gates against the CPU direct twin, for the stated reason.
    fn method_limit(mut self, why: &'static str) -> Self {
        self.method_limit = Some(why);
        self
    }

    /// The step as a fraction of the model size (the standard length stays: the same volume,
    /// sampled more finely).
    fn with_step(mut self, fraction: f64) -> Self {
        let size = self.model.size();
        self.render.step = fraction * size;
        self
    }

    fn scene(&self) -> Scene {
        Scene {
            background: [1.0, 1.0, 1.0, 1.0],
            model: ModelSource::Builtin {
                name: self.name.clone(),
                derived: None,
            },
            camera: self.camera.clone(),
            transfer_function: Default::default(),
            render: self.render.clone(),
            base_dir: Default::default(),
        }
    }

    /// Renders and checks everything in the module doc; failures are collected (so that one run
    /// reports every case) and the frames returned for extra checks.
    fn check(&self, ctx: &GpuContext, failures: &mut Vec<String>) -> Outcome {
        let name = &self.name;
        let scene = self.scene();
        let view = View::new(&self.camera);
        let mut setup = Setup::new(ctx, self.model.clone());
        let res = [GRID; 3];
        let method = Method::HybridDirectThick;
        let direct = setup.direct(&scene, &view, &self.tf);
        let hybrid = setup.grid(&scene, &view, &self.tf, method, res);
        let mut fail = |m: String| failures.push(format!("{name}: {m}"));
        for (what, a, b) in [
            ("direct", &direct, setup.direct(&scene, &view, &self.tf)),
            (
                "hybrid",
                &hybrid,
                setup.grid(&scene, &view, &self.tf, method, res),
            ),
        ] {
            let allowed = if self.outliers.is_some() {
                (a.rgba.len() / 1000) as u32
            } else {
                0
            };
            let counts = (a.non_finite(), a.overflow_pixels, a.unpaired);
            if counts.0 > 0 || counts.1 > 0 || counts.2 > allowed || a.truncated_pixels > 0 {
                fail(format!(
                    "{what}: {} non-finite pixels, {} overflowed, {} unpaired hits, {} truncated",
                    counts.0, counts.1, counts.2, a.truncated_pixels
                ));
            }
            if a.rgba != b.rgba || a.stats != b.stats {
                fail(format!("{what}: two runs differ"));
            }
        }
        let size = self.model.size();
        let set = MarchSettings::reference(&self.render, size, 0.5 * self.render.step);
        let reference = cpu_render(&self.model, &view, &set, &self.tf, scene.background);
        let reference = reference.to_srgb8();
        let de = |f: &Frame| delta_e_image(&frame_image(f).to_srgb8(), &reference).unwrap();
        let (mut de_direct, mut de_hybrid) = (de(&direct), de(&hybrid));
        if let Some(why) = self.method_limit {
            let set = MarchSettings::direct(&self.render, size);
            let twin = cpu_render(&self.model, &view, &set, &self.tf, scene.background).to_srgb8();
            let method = delta_e_image(&twin, &reference).unwrap();
            eprintln!(
                "{name}: the direct method itself (CPU f64) against the reference: mean dE {:.3} max {:.3} ({why}); gated against the CPU twin",
                method.mean, method.max
            );
            let de = |f: &Frame| delta_e_image(&frame_image(f).to_srgb8(), &twin).unwrap();
            (de_direct, de_hybrid) = (de(&direct), de(&hybrid));
        }
        eprintln!(
            "{name:<44} direct: mean dE {:.3} max {:6.3}, {} unpaired | hybrid: mean {:.3} max {:6.3}, grid {:5.1}% | max #S {}",
            de_direct.mean,
            de_direct.max,
            direct.unpaired,
            de_hybrid.mean,
            de_hybrid.max,
            100.0 * grid_share(&hybrid),
            direct.max_samples()
        );
        for (what, d) in [("direct", &de_direct), ("hybrid", &de_hybrid)] {
            let outliers = d.count_above(5.0);
            let allowed = match self.outliers {
                Some(why) if outliers > 0 => {
                    eprintln!("{name}, {what}: {outliers} pixels above max dE 5 ({why})");
                    d.values.len() / 1000
                }
                _ => 0,
            };
            if !(d.mean < 1.0 && (d.max < 5.0 || outliers <= allowed)) {
                fail(format!(
                    "{what}: mean dE {:.3} max dE {:.3} (at {:?}) against the CPU reference",
                    d.mean,
                    d.max,
                    d.argmax()
                ));
            }
        }
        Outcome { direct, hybrid }
    }
}

/// The share of a frame's samples taken from the grid.
fn grid_share(f: &Frame) -> f64 {
    f.stats.iter().map(|s| s[2] as f64).sum::<f64>()
        / f.stats.iter().map(|s| s[0] as f64).sum::<f64>().max(1.0)
}

/// Checks every case and fails with the list of what failed.
fn check_all(ctx: &GpuContext, cases: &[Case]) -> Vec<Outcome> {
    let mut failures = Vec::new();
    let out = cases.iter().map(|c| c.check(ctx, &mut failures)).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    out
}

/// A rainbow over the model's field range (blue to red), alpha 0.2 per standard length.
fn rainbow(model: &Model) -> TransferFunction {
    let (lo, hi) = model.field_range().unwrap_or((0.0, 1.0));
    let colours = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
    ];
    TransferFunction::new(
        colours
            .iter()
            .enumerate()
            .map(|(i, c)| TfPoint {
                value: lo + (hi - lo) * i as f64 / 4.0,
                rgba: [c[0], c[1], c[2], 0.2],
            })
            .collect(),
    )
    .unwrap()
}

/// A camera framing the model from direction `dir` at the cases' size.
fn framing(model: &Model, dir: [f64; 3], up: [f64; 3]) -> Camera {
    Camera::fit(
        &model.bbox(),
        DVec3::from_array(dir),
        DVec3::from_array(up),
        45.0,
        SIZE,
    )
}

/// A camera at `eye` looking at `target`.
fn looking(eye: [f64; 3], target: [f64; 3], up: [f64; 3], size: f64) -> Camera {
    Camera {
        eye,
        target,
        up,
        fov_y_deg: 60.0,
        resolution: SIZE,
        near: 1e-4 * size,
        far: 100.0 * size,
    }
}

/// An open uniform knot vector of `order` with `elements` elements on [0, 1].
fn uniform(order: usize, elements: usize) -> KnotVector {
    KnotVector::open_uniform(order, order + elements - 1, 0.0, 1.0).unwrap()
}

/// A box block `[lo, hi]` of order 3 per direction whose parametrisation has per-direction
/// weights `w` (tensor-product weights keep the box, reparametrise it rationally and make
/// the field warp along), with a smooth field of the parameter and position plus `offset`.
fn box_block(name: &str, lo: DVec3, hi: DVec3, w: [[f64; 3]; 3], offset: f64) -> Block {
    let kv = || uniform(3, 1);
    let mut coefs = Vec::new();
    let mut weights = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                let t = DVec3::new(i as f64, j as f64, k as f64) * 0.5;
                coefs.extend((lo + (hi - lo) * t).to_array());
                weights.push(w[0][i] * w[1][j] * w[2][k]);
            }
        }
    }
    let rational = weights.iter().any(|&x| x != 1.0);
    let g = SplineVolume::new([kv(), kv(), kv()], 3, coefs, rational.then_some(weights)).unwrap();
    let mut fc = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                fc.push(offset + (i * 7 + j * 3 + k * 5) as f64 % 11.0 / 10.0);
            }
        }
    }
    let f = SplineVolume::new([kv(), kv(), kv()], 1, fc, None).unwrap();
    Block::new(name, g, Some(f)).unwrap()
}

const FLAT: [[f64; 3]; 3] = [[1.0; 3]; 3];

/// `n` slabs `[0, 0.5]^2 x [z, z + thickness]`, `z = 0.1 i`, along z, the field of slab `i`
/// offset by `thickness * i` (so it jumps at every face two slabs share).
fn slab_stack(n: usize, thickness: f64) -> Model {
    Model {
        blocks: (0..n)
            .map(|i| {
                let z = i as f64 * 0.1;
                box_block(
                    &format!("slab {i}"),
                    DVec3::new(0.0, 0.0, z),
                    DVec3::new(0.5, 0.5, z + thickness),
                    FLAT,
                    thickness * i as f64,
                )
            })
            .collect(),
        field_name: None,
        vector_name: None,
        derived: None,
    }
}

/// One frame of `params` through the render facade with the CPU fallback on and off, and the
/// CPU twin's whole image of it (the direct method in f64, same settings), as sRGB.
struct FallbackFrames {
    repaired: Frame,
    raw: Frame,
    twin: isovox_eval::image::RgbaImage,
}

fn fallback_frames(
    ctx: &GpuContext,
    model: &std::sync::Arc<Model>,
    params: &isovox::RenderParams,
) -> FallbackFrames {
    let frame = |cpu_fallback| {
        let options = isovox::RendererOptions {
            cpu_fallback,
            ..Default::default()
        };
        let mut r = isovox::Renderer::with_options(ctx, model.clone(), options).unwrap();
        r.render(params).unwrap().frame
    };
    let twin = isovox::core::raycast::render_cpu(
        model,
        &params.transfer_function,
        &params.view,
        &params.march,
        &params.intersect,
        params.background,
        2,
    );
    FallbackFrames {
        repaired: frame(true),
        raw: frame(false),
        twin: srgb(&params.view, &twin.rgba),
    }
}

/// Linear RGBA of `view`'s size as sRGB 8-bit.
fn srgb(view: &View, rgba: &[[f32; 4]]) -> isovox_eval::image::RgbaImage {
    isovox_eval::RgbaImage {
        width: view.width,
        height: view.height,
        data: rgba.to_vec(),
    }
    .to_srgb8()
}

fn unit_box() -> Model {
    Model {
        blocks: vec![box_block("box", DVec3::ZERO, DVec3::ONE, FLAT, 0.0)],
        field_name: None,
        vector_name: None,
        derived: None,
    }
}

fn builtin(name: &str) -> Model {
    builtin::by_name(name).unwrap()
}

fn gpu() -> Option<GpuContext> {
    Gpu::new().map(|g| g.ctx)
}

#[test]
fn degenerate_thin_c0_rational_and_left_handed_blocks() {
    let Some(ctx) = gpu() else { return };
    let cyl = builtin("collapsed_cylinder");
    let strong = Model {
        blocks: vec![box_block(
            "weights 0.05..20",
            DVec3::ZERO,
            DVec3::new(1.0, 0.6, 0.4),
            [[1.0, 20.0, 0.05], [0.05, 1.0, 20.0], [20.0, 0.05, 1.0]],
            0.0,
        )],
        field_name: None,
        vector_name: None,
        derived: None,
    };
    let cases = [
        Case::new(
            "collapsed cylinder, oblique",
            cyl.clone(),
            framing(&cyl, [1.0, -0.6, -0.8], [0.0, 0.0, 1.0]),
        ),
        // Rays along the collapsed face (the axis, det J = 0 there).
        Case::new(
            "collapsed cylinder, along its axis",
            cyl.clone(),
            framing(&cyl, [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ),
        Case::new(
            "thin shell (1e-4 of its size)",
            builtin("thin_shell"),
            framing(&builtin("thin_shell"), [0.3, -1.0, -0.5], [0.0, 0.0, 1.0]),
        ),
        Case::new(
            "C0 interior knots",
            builtin("c0_block"),
            framing(&builtin("c0_block"), [1.0, -0.7, -0.5], [0.0, 1.0, 0.0]),
        ),
        Case::new(
            "rational annulus",
            builtin("rational_annulus"),
            framing(
                &builtin("rational_annulus"),
                [0.4, -0.5, -1.0],
                [0.0, 1.0, 0.0],
            ),
        ),
        Case::new(
            "tensor-product weights 0.05..20",
            strong.clone(),
            framing(&strong, [0.8, -0.6, -1.0], [0.0, 1.0, 0.0]),
        )
        .method_limit(
            "the weights squeeze the parametrisation, so the field changes up to 20x faster in \
             space than in the parameters; the pixel-frustum stop bounds the position error, \
             not the field's: one pixel misses the max gate at steps 0.008 and 0.002 alike",
        ),
        Case::new(
            "left-handed block",
            builtin("left_handed_block"),
            framing(
                &builtin("left_handed_block"),
                [0.7, -0.5, -1.0],
                [0.0, 1.0, 0.0],
            ),
        ),
    ];
    check_all(&ctx, &cases);
}

#[test]
fn shared_faces_and_many_intersections_along_a_ray() {
    let Some(ctx) = gpu() else { return };
    let part = builtin("multi_block_part");
    // 12 blocks stacked along z, each sharing its faces with the next: 24 hits along a ray
    // (pairs at equal depth from two blocks), 12 segments.
    let stack = slab_stack(12, 0.1);
    let cases = [
        Case::new(
            "multi-block part (shared faces)",
            part.clone(),
            framing(&part, [0.6, -0.7, -1.0], [0.0, 1.0, 0.0]),
        ),
        Case::new(
            "12 stacked blocks, 24 hits along the axis",
            stack.clone(),
            looking([0.25, 0.25, 2.0], [0.25, 0.25, 0.6], [0.0, 1.0, 0.0], 1.0),
        ),
    ];
    for (c, out) in cases.iter().zip(check_all(&ctx, &cases)) {
        assert!(out.direct.max_samples() > 0, "{}: nothing rendered", c.name);
    }
    // The centre ray of the stack passes all 12 blocks: check its hits on the CPU exactly. The
    // slabs' fields jump at every shared face (a different offset each), so on the boundary
    // alone as with every face those faces are intersected: 24 hits in 12 segments, each within
    // its slab.
    let patches = isovox::core::intersect::PatchSet::new(&stack, &Default::default());
    for boundary_only in [false, true] {
        let mut hits = Vec::new();
        let mut segs = Vec::new();
        let opts = isovox::core::intersect::IntersectOptions {
            boundary_only,
            ..isovox::core::intersect::IntersectOptions::reference(stack.size())
        };
        isovox::core::intersect::intersect_ray(
            &patches,
            DVec3::new(0.25, 0.25, 2.0),
            DVec3::NEG_Z,
            &opts,
            &[],
            &mut hits,
        );
        let pair = isovox::core::intersect::pair_segments(&hits, &mut segs);
        let got = (hits.len(), segs.len(), pair.unpaired);
        assert_eq!(got, (24, 12, 0), "boundary_only {boundary_only}");
        for (k, s) in segs.iter().enumerate() {
            // Slab 11 - k, from z = 0.1 (12 - k) down to 0.1 (11 - k), from the eye at z = 2.
            let (z_in, z_out) = (0.1 * (12 - k) as f64, 0.1 * (11 - k) as f64);
            assert_eq!((s.block, s.block_out), (11 - k as u32, 11 - k as u32));
            assert!((s.lambda_in - (2.0 - z_in)).abs() < 1e-9, "{s:?}");
            assert!((s.lambda_out - (2.0 - z_out)).abs() < 1e-9, "{s:?}");
        }
    }
}

#[test]
fn grazing_rays_faces_and_cameras_inside_or_on_a_face() {
    let Some(ctx) = gpu() else { return };
    let bar = builtin("twisted_bar");
    let unit = unit_box();
    let (_, _, case_c) = isovox::core::scene::case("c").unwrap();
    let mut c_camera = case_c.camera.clone();
    c_camera.resolution = SIZE;
    let cases = [
        // Case C's camera: the twisted faces seen nearly edge-on along the silhouettes.
        Case::new("grazing silhouettes (case C camera)", bar.clone(), c_camera),
        // The centre row's rays run in the plane of the box's top face (y = 1).
        Case::new(
            "rays along a face",
            unit.clone(),
            looking([-1.5, 1.0, 0.5], [0.5, 1.0, 0.5], [0.0, 1.0, 0.0], 1.7),
        ),
        Case::new(
            "camera inside a block",
            bar.clone(),
            looking(
                [0.0, 0.0, 0.1],
                [0.0, 0.0, 1.0],
                [0.0, 1.0, 0.0],
                bar.size(),
            ),
        ),
        // On the face z = 0, looking up at 45 degrees: half the rays enter, half leave.
        Case::new(
            "camera on a face",
            unit.clone(),
            looking([0.5, 0.5, 0.0], [0.5, 1.5, 1.0], [0.0, 0.0, 1.0], 1.7),
        ),
    ];
    check_all(&ctx, &cases);
}

#[test]
fn criterion_at_the_image_centre_the_near_plane_and_far_away() {
    let Some(ctx) = gpu() else { return };
    let bar = builtin("twisted_bar");
    let size = bar.size();
    let centre = bar.bbox().center();
    // The view axis through the bar's centre: the centre pixel has x = 0 in eq. 5.6.
    let mut axis = framing(&bar, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    axis.target = centre.to_array();
    // The near plane just in front of the bar's nearest point.
    let mut near = axis.clone();
    let eye = DVec3::from_array(axis.eye);
    let nearest = (eye - centre).length() - 0.5 * bar.bbox().size().x.max(bar.bbox().size().z);
    near.near = (nearest - 1e-6 * size).max(1e-9 * size);
    // 1e4 model sizes away, with a field of view that makes the bar about 8 pixels tall: every
    // pixel radius exceeds the 32^3 grid's voxel diagonal, so the hybrid samples the grid.
    let mut far = axis.clone();
    let dir = (eye - centre).normalize();
    far.eye = (centre + dir * 1e4 * size).to_array();
    far.fov_y_deg = (SIZE[1] as f64 / 8.0 * bar.bbox().size().z / (1e4 * size)).to_degrees();
    far.near = 0.5e4 * size;
    far.far = 2e4 * size;
    let cases = [
        Case::new("criterion at the image centre (x = 0)", bar.clone(), axis),
        Case::new("samples right behind the near plane", bar.clone(), near),
        Case::new("camera 1e4 model sizes away", bar.clone(), far)
            .method_limit(
                "at 8 pixels tall the pixel-frustum stop lets a sample sit 0.065 model sizes off \
                 its ray, half the bar's thickness: the f64 direct method misses the max gate on \
                 6 silhouette pixels; the GPU matches its twin (max dE 4.1)",
            )
            .outliers(
                "the hybrid takes 54% of its samples from the 32^3 grid there; 3 silhouette \
                 pixels differ from the direct twin by more than 5",
            ),
    ];
    let out = check_all(&ctx, &cases);
    let share = grid_share(&out[2].hybrid);
    assert!(
        share > 0.5,
        "1e4 sizes away the hybrid should sample the grid: share {share}"
    );
    assert!(
        grid_share(&out[0].hybrid) < share,
        "closer, the hybrid should sample the grid less"
    );
}

#[test]
fn the_same_model_at_1e_3_1e4_and_far_from_the_origin_gives_the_same_image() {
    let Some(ctx) = gpu() else { return };
    let bar = builtin("twisted_bar");
    let camera = framing(&bar, [0.6, -0.5, -1.0], [0.0, 1.0, 0.0]);
    let unit = Case::new("unit", bar.clone(), camera.clone());
    let mut failures = Vec::new();
    let base = unit.check(&ctx, &mut failures).direct;
    for (scale, offset) in [
        (1e-3, DVec3::ZERO),
        (1e4, DVec3::ZERO),
        (1.0, DVec3::new(1e6, -2e6, 5e5)),
        (1e-3, DVec3::new(1e3, 1e3, -1e3)),
    ] {
        let map = |p: [f64; 3]| (DVec3::from_array(p) * scale + offset).to_array();
        let mut cam = camera.clone();
        cam.eye = map(cam.eye);
        cam.target = map(cam.target);
        cam.near *= scale;
        cam.far *= scale;
        let model = bar.transformed(scale, offset).unwrap();
        let case = Case::new(format!("scale {scale:e}, offset {offset}"), model, cam);
        let frame = case.check(&ctx, &mut failures).direct;
        let d = delta_e_image(
            &frame_image(&frame).to_srgb8(),
            &frame_image(&base).to_srgb8(),
        )
        .unwrap();
        eprintln!(
            "  against the unit model: mean dE {:.4} max {:.3}",
            d.mean, d.max
        );
        if !(d.mean < 1.0 && d.max < 5.0) {
            failures.push(format!(
                "{}: mean dE {} max {} against the unit model's image",
                case.name, d.mean, d.max
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn spiky_transparent_and_opaque_transfer_functions() {
    let Some(ctx) = gpu() else { return };
    let bar = builtin("twisted_bar");
    let camera = framing(&bar, [0.6, -0.5, -1.0], [0.0, 1.0, 0.0]);
    let (lo, hi) = bar.field_range().unwrap();
    let at = |t: f64| lo + (hi - lo) * t;
    let point = |t: f64, rgba: [f32; 4]| TfPoint { value: at(t), rgba };
    // A spike as wide as the field changes over about one sample (the bar's field spans its
    // range over its length, about 125 steps): opaque black in a transparent range.
    let w = 1.0 / 125.0;
    let spike = TransferFunction::new(vec![
        point(0.0, [1.0, 1.0, 1.0, 0.0]),
        point(0.5 - 0.5 * w, [1.0, 1.0, 1.0, 0.0]),
        point(0.5, [0.0, 0.0, 0.0, 1.0]),
        point(0.5 + 0.5 * w, [1.0, 1.0, 1.0, 0.0]),
        point(1.0, [1.0, 1.0, 1.0, 0.0]),
    ])
    .unwrap();
    let transparent = TransferFunction::new(vec![
        point(0.0, [0.2, 0.5, 0.9, 0.0]),
        point(1.0, [0.9, 0.1, 0.1, 0.0]),
    ])
    .unwrap();
    let opaque = TransferFunction::new(vec![
        point(0.0, [0.2, 0.5, 0.9, 1.0]),
        point(1.0, [0.9, 0.1, 0.1, 1.0]),
    ])
    .unwrap();
    let with = |name: &str, tf: TransferFunction| {
        let mut c = Case::new(name, bar.clone(), camera.clone());
        c.tf = tf;
        c
    };
    let cases = [
        with("single-sample spike", spike),
        with("fully transparent", transparent),
        with("fully opaque", opaque),
    ];
    let out = check_all(&ctx, &cases);
    // Transparent: exactly the background everywhere, for both methods.
    for f in [&out[1].direct, &out[1].hybrid] {
        assert!(f.rgba.iter().all(|p| *p == [1.0, 1.0, 1.0, 1.0]));
    }
    // Opaque: a ray stops after its first interval (early termination).
    assert!(
        out[2].direct.max_samples() <= 2,
        "{}",
        out[2].direct.max_samples()
    );
    // The spike shows: some pixels are dark.
    let dark = out[0].direct.rgba.iter().filter(|p| p[0] < 0.9).count();
    assert!(dark > 20, "the spike left {dark} dark pixels");
}

#[test]
fn steps_larger_than_the_model_and_1e_5_of_it() {
    let Some(ctx) = gpu() else { return };
    let bar = builtin("twisted_bar");
    let camera = framing(&bar, [0.6, -0.5, -1.0], [0.0, 1.0, 0.0]);
    let big = Case::new("step twice the model size", bar.clone(), camera.clone()).with_step(2.0);
    let out = check_all(&ctx, &[big]);
    // Each segment: its in and out point only.
    assert!(
        out[0].direct.max_samples() <= 4,
        "{}",
        out[0].direct.max_samples()
    );
    // 1e-5 of the size: rays longer than max_samples steps are capped, counted, and the frame
    // still comes back (bounded time). A small image keeps it to seconds.
    let mut tiny = camera;
    tiny.resolution = [16, 12];
    let mut case = Case::new("step 1e-5 of the size", bar.clone(), tiny).with_step(1e-5);
    // Nearly transparent, so that early termination stops no ray before the cap.
    case.tf = TransferFunction::new(
        case.tf
            .points()
            .iter()
            .map(|p| TfPoint {
                rgba: [p.rgba[0], p.rgba[1], p.rgba[2], 0.001],
                ..*p
            })
            .collect(),
    )
    .unwrap();
    let view = View::new(&case.camera);
    let mut setup = Setup::new(&ctx, bar.clone());
    let scene = case.scene();
    let frame = setup.direct(&scene, &view, &case.tf);
    let cap = MarchSettings::direct(&scene.render, bar.size()).max_samples;
    assert_eq!(frame.non_finite(), 0);
    assert!(
        frame.max_samples() <= cap + 1,
        "{} > cap {cap}",
        frame.max_samples()
    );
    // The CPU twin caps the same rays.
    let set = MarchSettings::direct(&scene.render, bar.size());
    let cpu = isovox::core::raycast::render_cpu(
        &bar,
        &case.tf,
        &view,
        &set,
        &isovox::core::intersect::IntersectOptions::reference(bar.size()),
        scene.background,
        2,
    );
    let cpu_capped = cpu.stats.iter().filter(|s| s.capped).count();
    let cpu_max = cpu.stats.iter().map(|s| s.samples).max().unwrap_or(0);
    eprintln!(
        "step 1e-5: GPU {} of 192 rays capped, max {} samples; CPU twin {cpu_capped} capped, max {cpu_max}",
        frame.capped(),
        frame.max_samples(),
    );
    // Both cap the same rays at the same count (on lavapipe the GPU marches in chunks under
    // the driver's loop limit, so a ray is never cut short silently).
    assert!(
        cpu_capped > 0 && cpu_max == cap,
        "CPU: {cpu_capped} capped, max {cpu_max}"
    );
    assert_eq!(frame.truncated_pixels, 0);
    assert_eq!(frame.capped(), cpu_capped, "GPU and CPU cap different rays");
    let gpu_samples: Vec<u32> = frame.stats.iter().map(|s| s[0]).collect();
    let cpu_samples: Vec<u32> = cpu.stats.iter().map(|s| s.samples).collect();
    assert_eq!(gpu_samples, cpu_samples, "samples per ray");
    // Thin, whose kernel evaluates no spline (`BOUNDARY_POINTS_ONLY`), marches in chunks 30x as
    // long as the direct method's: its rays are cut short by the driver nowhere either, and take
    // the direct method's samples (the same segments, step and cap).
    let thin = setup.grid(
        &scene,
        &view,
        &case.tf,
        Method::ThinBoundaryAccurate,
        [16; 3],
    );
    assert_eq!(thin.truncated_pixels, 0, "thin: rays cut by the driver");
    assert_eq!(thin.capped(), cpu_capped, "thin caps other rays");
    let thin_samples: Vec<u32> = thin.stats.iter().map(|s| s[0]).collect();
    assert_eq!(thin_samples, gpu_samples, "thin: samples per ray");
}

#[test]
fn every_shared_file_renders_with_direct_and_hybrid() {
    let Some(ctx) = gpu() else { return };
    let Some(files) = shared_files() else { return };
    let cases: Vec<Case> = files
        .iter()
        .map(|p| {
            // IFEM's result: its pressure field (the file holds 24).
            let opts = isovox::core::formats::LoadOptions {
                field_name: p
                    .extension()
                    .is_some_and(|e| e == "hdf5")
                    .then(|| "p".to_string()),
                ..Default::default()
            };
            let model = isovox::core::formats::load_model(p, &opts)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
                .model;
            let camera = framing(&model, [0.6, -0.5, -1.0], [0.0, 1.0, 0.0]);
            Case::new(p.file_name().unwrap().to_string_lossy(), model, camera)
        })
        .collect();
    check_all(&ctx, &cases);
}

/// Where the f32 pass 1 leaves a hit unpaired (a missed root or a kept near-miss at a grazing
/// ray), the render facade renders that pixel again with the CPU f64 twin of the direct method:
/// GoTools' six-cube cross as `isovox render` frames it, 256x192 (on lavapipe 3 such pixels).
/// Exactly those pixels change, to exactly the twin's colours, and the image meets the gates
/// against the twin's whole image.
#[test]
fn unpaired_hits_are_rendered_again_by_the_cpu_twin() {
    use isovox::core::intersect::{IntersectOptions, PatchSet};
    use isovox::core::raycast::render_cpu_pixels;
    let Some(ctx) = gpu() else { return };
    let Some(dir) = shared_data() else { return };
    let path = dir.join("gotools-data__vols.g2");
    let model = isovox::core::formats::load_model(&path, &Default::default())
        .unwrap()
        .model;
    let scene = Scene::for_model(
        ModelSource::Builtin {
            name: "vols".into(),
            derived: None,
        },
        &model,
    );
    let params = isovox::RenderParams::from_scene(&scene, &model, [256, 192]).unwrap();
    let model = std::sync::Arc::new(model);
    let FallbackFrames {
        repaired,
        raw,
        twin,
    } = fallback_frames(&ctx, &model, &params);
    let pixels = &repaired.suspect_pixels;
    eprintln!(
        "{} unpaired hits in pixels {pixels:?}, {} rendered again",
        repaired.unpaired, repaired.repaired_pixels
    );
    assert_eq!(pixels, &raw.suspect_pixels);
    assert_eq!(repaired.repaired_pixels as usize, pixels.len());
    assert_eq!(raw.repaired_pixels, 0);
    let iopts = IntersectOptions {
        boundary_only: true,
        ..params.intersect
    };
    let twin_pixels = render_cpu_pixels(
        &model,
        &PatchSet::boundary(&model, &Default::default()),
        &params.transfer_function,
        &params.view,
        &params.march,
        &iopts,
        params.background,
        pixels,
    );
    for (p, (a, b)) in repaired.rgba.iter().zip(&raw.rgba).enumerate() {
        match pixels.iter().position(|&q| q as usize == p) {
            Some(k) => assert_eq!(*a, twin_pixels[k].0, "pixel {p}: not the twin's colour"),
            None => assert_eq!(a, b, "pixel {p} changed without an unpaired hit"),
        }
    }
    // The direct method's own step error at the default step of a file (18 pixels above dE 5
    // against the reference on the CPU in f64) is not the subject here: gated against the twin.
    let d = delta_e_image(&srgb(&params.view, &repaired.rgba), &twin).unwrap();
    let before = delta_e_image(&srgb(&params.view, &raw.rgba), &twin).unwrap();
    eprintln!(
        "against the CPU twin: mean dE {:.4}, max {:.3} ({:.3} unrepaired)",
        d.mean, d.max, before.max
    );
    assert!(d.mean < 1.0 && d.max < 5.0, "mean {} max {}", d.mean, d.max);
}

/// The CPU twin's pixels one by one are the whole-image render's.
#[test]
fn cpu_pixels_are_the_whole_images() {
    use isovox::core::intersect::{IntersectOptions, PatchSet};
    use isovox::core::raycast::{MarchSettings, render_cpu, render_cpu_pixels};
    let model = builtin("twisted_bar");
    let camera = framing(&model, [0.6, -0.5, -1.0], [0.0, 1.0, 0.0]);
    let view = View::with_size(&camera, 24, 18);
    let tf = rainbow(&model);
    let render = RenderSettings {
        step: 0.02 * model.size(),
        standard_length: 0.02 * model.size(),
        ..Default::default()
    };
    let set = MarchSettings::direct(&render, model.size());
    let iopts = IntersectOptions::reference(model.size());
    let bg = [1.0, 1.0, 1.0, 1.0];
    let whole = render_cpu(&model, &tf, &view, &set, &iopts, bg, 2);
    let pixels: Vec<u32> = (0..24 * 18).step_by(5).collect();
    let patches = PatchSet::boundary(&model, &Default::default());
    let some = render_cpu_pixels(&model, &patches, &tf, &view, &set, &iopts, bg, &pixels);
    for (&p, (c, s)) in pixels.iter().zip(&some) {
        assert_eq!(*c, whole.rgba[p as usize], "pixel {p}");
        assert_eq!(*s, whole.stats[p as usize], "pixel {p}");
    }
    assert!(
        some.iter().any(|(c, _)| c[3] > 0.0),
        "no pixel shows the model"
    );
}

/// A ray through more blocks than the GPU's per-pixel lists hold (20 separate slabs along the
/// view axis: 40 hits, 20 segments) loses segments on the GPU, counted; the facade renders
/// those pixels again with the CPU twin, whose lists grow, and the image meets the gates against
/// the twin's, where the GPU's own does not.
#[test]
fn a_full_hit_list_is_rendered_again_by_the_cpu_twin() {
    let Some(ctx) = gpu() else { return };
    let slabs = slab_stack(20, 0.05);
    let camera = looking([0.25, 0.25, 3.5], [0.25, 0.25, 1.0], [0.0, 1.0, 0.0], 1.0);
    let case = Case::new("20 slabs", slabs, camera);
    let view = View::with_size(&case.camera, 33, 25);
    let set = MarchSettings::direct(&case.render, case.model.size());
    let params = isovox::RenderParams::new(&case.model, view, set, case.tf.clone(), [1.0; 4]);
    let model = std::sync::Arc::new(case.model.clone());
    let FallbackFrames {
        repaired,
        raw,
        twin,
    } = fallback_frames(&ctx, &model, &params);
    eprintln!(
        "{} overflowed pixels, {} rendered again",
        raw.overflow_pixels, repaired.repaired_pixels
    );
    assert!(raw.overflow_pixels > 0, "the lists held every hit");
    assert_eq!(repaired.repaired_pixels, raw.overflow_pixels);
    let d = delta_e_image(&srgb(&view, &repaired.rgba), &twin).unwrap();
    let before = delta_e_image(&srgb(&view, &raw.rgba), &twin).unwrap();
    eprintln!(
        "against the CPU twin: mean dE {:.4}, max {:.3}; the GPU alone: mean {:.4}, max {:.3}",
        d.mean, d.max, before.mean, before.max
    );
    assert!(d.mean < 1.0 && d.max < 5.0, "mean {} max {}", d.mean, d.max);
    assert!(before.max > 5.0, "losing segments changed no pixel visibly");
}
