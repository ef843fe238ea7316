// The ray-caster's shared part: the view, the per-frame parameters and the frame's bindings
// (group 1), read by every stage. The twin of crates/isovox-core/src/raycast.rs and intersect.rs
// (the direct method line for line; the grid methods are held to it by image tests). Two passes,
// one invocation per pixel each (a third level of loops around Newton miscompiles on lavapipe, so
// intersections and marching are separate kernels):
// 1. `intersect_pixels` (intersect.wgsl): all ray/face intersections, refined by Newton on the
//    exact face, sorted by depth, de-duplicated per block and paired into in/out segments per
//    block (never by face orientation); written to `segments`, with the overflow and unpaired
//    counts. `segment_fields` (boundary_fields.wgsl) then evaluates the field at the segments' in
//    and out points for the march variants that read it there.
// 2. `march_pixels` (march.wgsl): the segments front to back, trimmed by the clipping planes
//    (clip.wgsl); per sample Newton (cap, tolerance, pixel-frustum stop) from the seed the
//    previous sample predicted by one more Newton step, which also moves the field's parameter
//    onto the sample's point (inversion.rs `refine`), or the grid (grid_sample.wgsl, lod.wgsl);
//    rho (and its gradient for shading or Hermite), the transfer function, eq. 2.8 compositing
//    over the real distance between approximated sample points, supersampling (composite.wgsl,
//    interpolation.wgsl, shading.wgsl, preintegration.wgsl), early termination, empty-space
//    skipping (empty_space.wgsl), the out point's scalar ends a segment; the background under the
//    result. One kernel for every method, specialised by override constants (METHOD,
//    CLIP_PLANES, SHADING, ...).
//
// Why compute over sub-patch bounds rather than rasterising a tessellation into per-pixel
// fragment lists: wgpu has no tessellation shaders, and a fixed tessellation misses pixels at
// silhouettes (the exact face reaches past its polygon), which gives unpaired hits exactly where
// accuracy matters; the conservative Bezier bounds of the sub-patches (intersect.rs) never miss a
// face, every candidate is refined on the exact spline, and the same loop runs on the CPU in f64.
// Per screen tile only the sub-patches whose box projects into it are tested.
//
// Rows are rendered in bands (of whole tile rows) so long renders report progress and no dispatch
// runs long enough to trip a driver watchdog. Each kernel runs one 16x16 workgroup per *active*
// tile (`tile_pixel`): a tile no patch box projects into has no segment to find or march, and
// lavapipe runs every instruction of a kernel for an invocation that returns early (a masked
// return), so an early-out per pixel saves nothing there.
//
// The layouts of the structs shared with Rust (crates/isovox-gpu/src/raycast/params.rs) and the
// constants shared with it are held together by crates/isovox-gpu/tests/layouts.rs.

const MAX_SEGMENTS: u32 = 16u;
// Blocks the eye can lie in at once (a corner shared by 8 blocks).
const MAX_STARTS: u32 = 8u;
const MAX_CLIP_PLANES: u32 = 6u;
const MAX_ISOSURFACES: u32 = 8u;
const MAX_SLICES: u32 = 6u;

// intersect.rs `StartPoint`: the eye inside a block.
struct StartPoint {
    uvw: vec3<f32>,
    // the block (f32)
    block: f32,
}

// A clipping plane (model-local): kept where dot(normal, x) <= offset.
struct ClipPlane {
    normal: vec3<f32>,
    offset: f32,
}

// An isosurface (surfaces.rs `IsoSurface`): colour and opacity, value, 1 in from_tf where the
// colour is the transfer function's at the value.
struct IsoSurface {
    color: vec4<f32>,
    value: f32,
    from_tf: f32,
}

struct ViewParams {
    // model-local eye
    eye: vec3<f32>,
    // entries of `starts` (f32)
    start_count: f32,
    forward: vec3<f32>,
    right: vec3<f32>,
    up: vec3<f32>,
    tan_half_fov_y: f32,
    aspect: f32,
    width: f32,
    height: f32,
    // A, C (eq. 5.1), 2 / width, 2 / height (pixel size in clip space)
    projection_a: f32,
    projection_c: f32,
    pixel_clip_width: f32,
    pixel_clip_height: f32,
    background: vec4<f32>,
    starts: array<StartPoint, MAX_STARTS>,
    // The point of the view axis nearest the model-local origin (eye + anchor_distance forward,
    // from f64): rays are anchored there, so that a camera far away keeps f32 precision at the
    // model.
    anchor: vec3<f32>,
    anchor_distance: f32,
    // The first CLIP_PLANES are used.
    clip: array<ClipPlane, MAX_CLIP_PLANES>,
    // The first ISOSURFACES are used.
    isosurfaces: array<IsoSurface, MAX_ISOSURFACES>,
    // The first SLICES are used: the planes dot(normal, x) = offset.
    slices: array<ClipPlane, MAX_SLICES>,
}

struct MarchParams {
    // Model units: the step, the standard length of the opacity correction, Newton's tolerance.
    step: f32,
    early_alpha: f32,
    standard_length: f32,
    newton_tol: f32,
    supersampling: u32,
    newton_iters: u32,
    // 0/1: Newton stops at the pixel frustum
    frustum_stop: u32,
    max_samples: u32,
    // pass 1: Newton's tolerance, the merge tolerance, the near distance
    isect_tol: f32,
    merge_tol: f32,
    near: f32,
    // 1 = Newton stops at stationary points
    stop_at_stationary: f32,
    isect_iters: u32,
    tiles_x: u32,
    // the blocks' criteria in `tile_patches` (`CRITERION_*`)
    criteria_at: u32,
    // 1 = tangent seeds
    tangent_seeds: u32,
    // the transfer-function table's domain and entries
    tf_lo: f32,
    tf_hi: f32,
    tf_entries: f32,
    // adaptive supersampling's scalar change per sub-step (adaptive or pre-integrated, else 0)
    feature_size: f32,
    // empty-space bricks (SKIP_EMPTY): model-local min corner, brick size
    bricks_lo: vec3<f32>,
    brick_size: f32,
    brick_counts: vec3<u32>,
    // the first brick flag in `tile_patches`
    bricks_at: u32,
    // samples per ray in one march chunk
    chunk_samples: u32,
    // the band's first active tile in `tile_patches`, and its first pixel
    band_first_tile: u32,
    band_first_pixel: u32,
    // shading (SHADING)
    ambient: f32,
    diffuse: f32,
    specular: f32,
    shininess: f32,
    // pre-integrated table (PRE_INTEGRATED): entries per axis n, the interval length it
    // integrates, its axis pieces (in `pre_texels` from row n on)
    pre_entries: f32,
    pre_length: f32,
    pre_pieces: f32,
    // 1: pass 1 intersects the boundary alone and pairs hits per conforming component
    // (intersect.rs `IntersectOptions::boundary_only`)
    boundary_only: u32,
}

// A segment: lambda in, lambda out, the blocks it is entered in and left from (f32; different
// where it runs through a conforming component); the parameters of the in and out points and the
// shown field there where `segment_fields` evaluated it, else 0.
struct GpuSegment {
    lambda_in: f32,
    lambda_out: f32,
    block: f32,
    block_out: f32,
    uvw_in: vec3<f32>,
    field_in: f32,
    uvw_out: vec3<f32>,
    field_out: f32,
}

// Per pixel, after pass 1: segments, hits beyond MAX_HITS (overflow), unpaired hits, segments
// beyond MAX_SEGMENTS (bit 31: STATS_TRUNCATED).
struct SegmentInfo {
    segments: u32,
    overflow: u32,
    unpaired: u32,
    lost: u32,
}

// ray_stats.w, seg_info.lost: set where a loop ended without any of its reasons (the driver's
// loop limit).
const STATS_TRUNCATED: u32 = 0x80000000u;

@group(1) @binding(0) var<uniform> view: ViewParams;
@group(1) @binding(1) var<uniform> mp: MarchParams;
@group(1) @binding(2) var<storage, read_write> segments: array<GpuSegment>;
@group(1) @binding(3) var<storage, read_write> seg_info: array<SegmentInfo>;
// The pre-integrated table (preintegration.wgsl; one zero texel otherwise).
@group(1) @binding(4) var pre_texels: texture_2d<u32>;
// The transfer function's 1D table (mp.tf_entries entries) as a texture, read texel by texel: on
// lavapipe a texel fetch gathers the eight lanes at once where a storage read loads lane by lane.
@group(1) @binding(11) var tf_texels: texture_1d<f32>;
// Per pixel: linear RGBA over the background.
@group(1) @binding(5) var<storage, read_write> colors: array<vec4<f32>>;
// Per pixel: samples, spline samples, grid samples, and bit 0 = capped, bits 1.. = the coarsest
// level a grid sample came from (0 none, l >= 1 grid mip l - 1).
@group(1) @binding(6) var<storage, read_write> ray_stats: array<vec4<u32>>;
// Screen tiles of TILE x TILE pixels: (first index into tile_patches, count) per tile, and the
// sub-patches whose projected bound touches the tile (raycast.rs `TileLists`). Which patches a
// ray tests changes, not what a test does: the lists are conservative.
@group(1) @binding(7) var<storage, read> tile_ranges: array<vec2<u32>>;
@group(1) @binding(8) var<storage, read> tile_patches: array<u32>;
// Bindings 9 and 10, the march's state between chunks: march.wgsl.

const TILE: u32 = 16u;

// The pixel of invocation `lid` of a band's workgroup `k`: one workgroup per *active* tile (a
// patch box or the grid box projects into it, or the eye is inside a block). The active tiles,
// ascending, follow the patch lists in `tile_patches`; the band's first is entry
// mp.band_first_tile. Pixels of the other tiles keep the host's background, zero statistics and
// zero segments.
fn tile_pixel(k: u32, lid: vec2<u32>) -> vec2<u32> {
    let t = tile_patches[mp.band_first_tile + k];
    let tiles_x = mp.tiles_x;
    return vec2<u32>((t % tiles_x) * TILE + lid.x, (t / tiles_x) * TILE + lid.y);
}

fn pixel_ray(px: u32, py: u32) -> vec3<f32> {
    return normalize(view.forward + pixel_offset(px, py));
}

// The pixel's offset from the view axis on the plane at distance 1: d = normalize(forward + q).
fn pixel_offset(px: u32, py: u32) -> vec3<f32> {
    let w = view.width;
    let h = view.height;
    let x = (2.0 * (f32(px) + 0.5) / w - 1.0) * view.tan_half_fov_y * view.aspect;
    let y = (1.0 - 2.0 * (f32(py) + 0.5) / h) * view.tan_half_fov_y;
    return x * view.right + y * view.up;
}

// raycast.rs `View::pixel_radius`: 0.5 min(eps_w, eps_h) of eq. 5.6/5.7, 0 at or behind the eye.
fn pixel_radius(x: vec3<f32>) -> f32 {
    let d = x - view.eye;
    let e = vec3<f32>(dot(d, view.right), dot(d, view.up), -dot(d, view.forward));
    let z = e.z;
    if !(z < 0.0) {
        return 0.0;
    }
    let den_w = view.projection_a * (abs(e.x) - z) - view.pixel_clip_width * z;
    let den_h = view.projection_c * (abs(e.y) - z) - view.pixel_clip_height * z;
    let ew = select(0.0, view.pixel_clip_width * z * z / den_w, den_w > 0.0);
    let eh = select(0.0, view.pixel_clip_height * z * z / den_h, den_h > 0.0);
    return 0.5 * min(ew, eh);
}
