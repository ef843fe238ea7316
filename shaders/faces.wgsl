// Boundary faces of the blocks as their exact sub-patches (rational Bezier pieces of the face
// splines) with their bounds: the ray-caster's first pass. Twin of
// crates/isovox-core/src/intersect.rs (`BezierPatch::eval`; the Bernstein basis is spline.wgsl's,
// bezier.rs `bernstein`). `Patch` is gpu_types.rs `GpuPatch` (its layout held by
// crates/isovox-gpu/tests/layouts.rs), packed by `PackedFaces`.

//#import spline

// A sub-patch of a face: a conservative bound (from its Bezier control points) and its (s, t)
// box. info = (face id, block, face 0..5, 1 if the box is closed at the face's upper s/t
// end: bit 0 for s, bit 1 for t). bbox_min.w, bbox_max.w: the face's (s, t) domain extent.
struct Patch {
    bbox_min: vec4<f32>,
    bbox_max: vec4<f32>,
    st: vec4<f32>,
    info: vec4<u32>,
    // xyz = unit normal at the centre, w = sin(cone + margin) (2: always nearly tangent)
    normal: vec4<f32>,
    // The oriented box (intersect.rs `OrientedBox`; axis 2 = normal.xyz, axis 1 = axis 2 x
    // axis 0): centre and lo along axis 0; axis 0 and hi along it; (lo, hi) along axes 1 and 2.
    obb_centre: vec4<f32>,
    obb_axis: vec4<f32>,
    obb_extent: vec4<f32>,
    // The element's (s lo, t lo, s hi, t hi): the patch's control points are the element's.
    element: vec4<f32>,
}

// The patches (PATCH_TEXELS texels each), then from texel PATCH_COEFS_AT their PATCH_ORDER^2
// homogeneous control points (w x, w y, w z, w) each (the element's), model-local, s fastest,
// all as the bits of their f32s, in rows of FACE_TEXELS_WIDTH texels (gpu_types.rs
// `PackedFaces::texels`: every patch elevated to one order). A texture, not storage: on lavapipe
// a texel fetch gathers the lanes at once, a storage read loads them one by one.
@group(2) @binding(0) var face_texels: texture_2d<u32>;
const FACE_TEXELS_WIDTH: u32 = 4096u;
const PATCH_TEXELS: u32 = 9u;

// Control points per direction of every packed patch, and where they start: set by the
// ray-caster from the model.
override PATCH_ORDER: u32 = 4u;
override PATCH_COEFS_AT: u32 = 0u;

fn face_texel(t: u32) -> vec4<u32> {
    return textureLoad(face_texels, vec2<u32>(t % FACE_TEXELS_WIDTH, t / FACE_TEXELS_WIDTH), 0);
}

fn patch_at(k: u32) -> Patch {
    let t = PATCH_TEXELS * k;
    return Patch(
        bitcast<vec4<f32>>(face_texel(t)),
        bitcast<vec4<f32>>(face_texel(t + 1u)),
        bitcast<vec4<f32>>(face_texel(t + 2u)),
        face_texel(t + 3u),
        bitcast<vec4<f32>>(face_texel(t + 4u)),
        bitcast<vec4<f32>>(face_texel(t + 5u)),
        bitcast<vec4<f32>>(face_texel(t + 6u)),
        bitcast<vec4<f32>>(face_texel(t + 7u)),
        bitcast<vec4<f32>>(face_texel(t + 8u)),
    );
}

fn patch_coef(q: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(face_texel(PATCH_COEFS_AT + q));
}

struct SurfacePoint {
    point: vec3<f32>,
    ds: vec3<f32>,
    dt: vec3<f32>,
}

// One patch's control points: PATCH_ORDER^2 of at most MAX_ORDER^2 (spline.wgsl).
alias PatchCoefs = array<vec4<f32>, MAX_ORDER * MAX_ORDER>;

// Patch k's control points, read once per Newton run where PATCH_CACHE is on: the host sets it
// on a CPU adapter (raycast/pipelines.rs), where reading them at every iteration costs more than
// the copy. Off on GPUs.
override PATCH_CACHE: bool = false;

fn load_patch(k: u32, cp: ptr<function, PatchCoefs>) {
    if PATCH_CACHE {
        let first = k * PATCH_ORDER * PATCH_ORDER;
        for (var q = 0u; q < PATCH_ORDER * PATCH_ORDER; q++) {
            (*cp)[q] = patch_coef(first + q);
        }
    }
}

// intersect.rs `BezierPatch::eval`: point and derivatives along the local (a, b) of patch k's
// element, its control points from `cp` (`load_patch`) or, without PATCH_CACHE, the buffer.
fn patch_eval(k: u32, cp: ptr<function, PatchCoefs>, ab_in: vec2<f32>) -> SurfacePoint {
    let ab = clamp(ab_in, vec2<f32>(0.0), vec2<f32>(1.0));
    let bs = bernstein(ab.x, PATCH_ORDER);
    let bt = bernstein(ab.y, PATCH_ORDER);
    let first = k * PATCH_ORDER * PATCH_ORDER;
    var a0 = vec4<f32>(0.0);
    var aa = vec4<f32>(0.0);
    var ab_ = vec4<f32>(0.0);
    for (var j = 0u; j < PATCH_ORDER; j++) {
        var row = vec4<f32>(0.0);
        var drow = vec4<f32>(0.0);
        for (var i = 0u; i < PATCH_ORDER; i++) {
            var h: vec4<f32>;
            if PATCH_CACHE {
                h = (*cp)[i + PATCH_ORDER * j];
            } else {
                h = patch_coef(first + i + PATCH_ORDER * j);
            }
            row += bs.b[i] * h;
            drow += bs.db[i] * h;
        }
        a0 += bt.b[j] * row;
        aa += bt.b[j] * drow;
        ab_ += bt.db[j] * row;
    }
    let inv_w = 1.0 / select(1.0, a0.w, a0.w != 0.0);
    var out: SurfacePoint;
    out.point = a0.xyz * inv_w;
    out.ds = (aa.xyz - aa.w * out.point) * inv_w;
    out.dt = (ab_.xyz - ab_.w * out.point) * inv_w;
    return out;
}
