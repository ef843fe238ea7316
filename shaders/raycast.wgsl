// The ray-caster: the twin of crates/isovox-core/src/raycast.rs and intersect.rs (the direct
// method line for line; the grid methods are held to it by image tests). Two passes, one
// invocation per pixel each (a third level of loops around Newton miscompiles on lavapipe, so
// intersections and marching are separate kernels):
// 1. `intersect_pixels`: all ray/face intersections, refined by Newton on the exact face, sorted
//    by depth, de-duplicated per block and paired into in/out segments per block (never by face
//    orientation); written to `segments`, with the overflow and unpaired counts.
// 2. `march_pixels`: the segments front to back, trimmed by the clipping planes; per sample
//    Newton (cap, tolerance, pixel-frustum stop) from the seed the previous sample predicted by
//    one more Newton step, which also moves the field's parameter onto the sample's point
//    (inversion.rs `refine`), or the grid; rho (and its gradient for shading or Hermite), the
//    transfer function, eq. 2.8 compositing over
//    the real distance between approximated sample points, supersampling, early termination, the
//    out point's scalar ends a segment; the background under the result. One kernel for every
//    method, specialised by override constants (METHOD, CLIP_PLANES, SHADING).
//
// Why compute over sub-patch bounds rather than rasterising a tessellation into per-pixel
// fragment lists: wgpu has no tessellation shaders, and a fixed tessellation misses pixels at
// silhouettes (the exact face reaches past its polygon), which gives unpaired hits exactly where
// accuracy matters; the conservative Bezier bounds of the sub-patches (intersect.rs) never miss a
// face, every candidate is refined on the exact spline, and the same loop runs on the CPU in f64.
// Per screen tile only the sub-patches whose box projects into it are tested.
//
// The GPU runs intersect.rs's algorithm with the tangent seeds as a second pass, only for pixels
// where the centre seeds left a block with an odd hit count: in f32 the extra seeds at a fold also
// converge to near-misses (rays passing within the f32 tolerance of a silhouette), so running them
// everywhere raised the unpaired hits of case C from 55 to 320; the CPU reference runs them
// everywhere (f64, tolerance 1e-10 of the model size).
//
// Rows are rendered in bands (of whole tile rows) so long renders report progress and no dispatch
// runs long enough to trip a driver watchdog. Each kernel runs one 16x16 workgroup per *active*
// tile (`tile_pixel`): a tile no patch box projects into has no segment to find or march, and
// lavapipe runs every instruction of a kernel for an invocation that returns early (a masked
// return), so an early-out per pixel saved nothing there (case B: 12 of 192 tiles active).

//#import faces

const MAX_HITS: u32 = 32u;
// Patches whose box a ray crosses, per batch of the intersection pass.
const CANDIDATES: u32 = 16u;
const MAX_SEGMENTS: u32 = 16u;
// raycast.rs `MAX_STARTS`: keep in sync.
const MAX_STARTS: u32 = 8u;

struct ViewParams {
    // model-local eye; w = blocks containing the eye (entries of `starts`)
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    // tan(fov_y / 2), aspect, width, height
    lens: vec4<f32>,
    // A, C (eq. 5.1), 2 / width, 2 / height (pixel size in clip space)
    pixel: vec4<f32>,
    background: vec4<f32>,
    // intersect.rs `StartPoint`s (the eye inside blocks): xyz = parameter, w = block
    starts: array<vec4<f32>, MAX_STARTS>,
    // The point of the view axis nearest the model-local origin (eye + w forward, from f64):
    // rays are anchored there, so that a camera far away keeps f32 precision at the model.
    anchor: vec4<f32>,
    // Clipping planes (model-local): xyz = unit normal n, w = c; kept where dot(n, x) <= c. The
    // first CLIP_PLANES are used.
    clip: array<vec4<f32>, MAX_CLIP_PLANES>,
}

// Clipping planes in use (raycast.rs `Clip`): 0 removes all clipping code.
override CLIP_PLANES: u32 = 0u;
const MAX_CLIP_PLANES: u32 = 6u;
// raycast.rs `CUT_NEWTON_ITERS`: Newton at a cut face, from the boundary's parameter.
const CUT_NEWTON_ITERS: u32 = 16u;

// raycast.rs `Clip::interval`: the ray interval [t0, t1] every clipping plane keeps.
fn clip_interval(o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    var t = vec2<f32>(-3.4e38, 3.4e38);
    for (var k = 0u; k < CLIP_PLANES; k++) {
        let pl = view.clip[k];
        let den = dot(pl.xyz, d);
        let num = pl.w - dot(pl.xyz, o);
        if den > 0.0 {
            t.y = min(t.y, num / den);
        } else if den < 0.0 {
            t.x = max(t.x, num / den);
        } else if num < 0.0 {
            t.x = 3.4e38;
        }
    }
    return t;
}

// The part of a span the clipping planes keep (empty when x > y).
fn clip_span(span: vec2<f32>, clip: vec2<f32>) -> vec2<f32> {
    if CLIP_PLANES == 0u {
        return span;
    }
    return vec2<f32>(max(span.x, clip.x), min(span.y, clip.y));
}

struct MarchParams {
    // step, early termination alpha, standard length, Newton tolerance (model units)
    f: vec4<f32>,
    // supersampling, Newton iterations, frustum stop (0/1), max samples per ray
    u: vec4<u32>,
    // intersection tolerance, merge tolerance, near distance, 1 = stop at stationary points
    isect: vec4<f32>,
    // intersection Newton iterations, tiles per row, the blocks' criteria in `tile_patches`
    // (`CRITERION_*`), 1 = tangent seeds
    isect_u: vec4<u32>,
    // transfer-function table: lo, hi, entries, adaptive supersampling's sub-step (adaptive or
    // pre-integrated, else 0)
    tf: vec4<f32>,
    // y = samples per ray in one march chunk, z = the band's first active tile in `tile_patches`,
    // w = the band's first pixel (x unused)
    chunk: vec4<u32>,
    // shading: ambient, diffuse, specular, shininess (SHADING)
    shade: vec4<f32>,
    // empty-space bricks (SKIP_EMPTY): model-local min corner, brick size
    skip: vec4<f32>,
    // bricks per axis, the first brick flag in `tile_patches`
    skip_n: vec4<u32>,
    // pre-integrated table (PRE_INTEGRATED): entries per axis n, the interval length it
    // integrates, its axis pieces (in `pre_texels` from row n on), unused
    pre: vec4<f32>,
}

// A ray's marching state between chunks. The march kernels run in chunks of `mp.chunk.y` samples
// per ray, resumed from here, because lavapipe ends every loop of an invocation after 65535
// iterations in all (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS, shared by all loops): a ray of a few
// hundred samples would otherwise stop short, silently. Keep in sync with raycast.rs.
struct MarchState {
    // accumulated rgb, alpha
    acc: vec4<f32>,
    // parameter of the last spline sample, w = the previous sample's field value
    p: vec4<f32>,
    // the previous sample's point, w = 1 if there is one (grid methods)
    x_prev: vec4<f32>,
    // segment, sample index in it, samples, flags (MS_*)
    cursor: vec4<u32>,
    // spline samples, grid samples, current level, coarsest level used (grid methods)
    counts: vec4<u32>,
    // xy = the previous sample's lighting (SHADING)
    light: vec4<f32>,
}

// raycast.rs `BlockCriterion`: how a hybrid decides the criterion for a block's samples.
const CRITERION_PER_SAMPLE: u32 = 0u;
const CRITERION_GRID: u32 = 1u;

const MS_CAPPED: u32 = 1u;
const MS_DONE: u32 = 2u;
const MS_AFTER_GRID: u32 = 4u;
// ray_stats.w: set where a loop ended without any of its reasons (the driver's loop limit).
const STATS_TRUNCATED: u32 = 0x80000000u;

// A segment: x = lambda in, y = lambda out, z = block (f32), w unused; then uvw in, uvw out, their
// w the shown field there where `segment_fields` evaluated it, else 0.
struct GpuSegment {
    span: vec4<f32>,
    uvw_in: vec4<f32>,
    uvw_out: vec4<f32>,
}

// Per pixel: x = segments, y = hits beyond MAX_HITS (overflow), z = unpaired hits, w = segments
// beyond MAX_SEGMENTS.
@group(1) @binding(0) var<uniform> view: ViewParams;
@group(1) @binding(1) var<uniform> mp: MarchParams;
@group(1) @binding(2) var<storage, read_write> segments: array<GpuSegment>;
@group(1) @binding(3) var<storage, read_write> seg_info: array<vec4<u32>>;
// The pre-integrated table (PRE_INTEGRATED; one zero texel otherwise), read once per interval:
// the bits of f32s (raycast.rs `PreTable`), rows 0 .. n - 1 the entries [front][back] at texel
// (back, front), from row n on the axis pieces, n a row (n = mp.pre.x). Texels, not a storage
// buffer: on lavapipe a texel fetch gathers the eight lanes at once.
@group(1) @binding(4) var pre_texels: texture_2d<u32>;

fn pre_texel(x: u32, y: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(pre_texels, vec2<u32>(x, y), 0));
}

// Axis piece k: (start value, first index, cells per unit value, 0).
fn pre_axis(k: u32) -> vec4<f32> {
    let n = u32(mp.pre.x);
    return pre_texel(k % n, n + k / n);
}
// The transfer function's 1D table (mp.tf.z entries) as a texture, read texel by texel: on
// lavapipe a texel fetch gathers the eight lanes at once where a storage read loads lane by lane,
// and the lookup at every supersampling sub-step was three quarters of the voxelized frame.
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
@group(1) @binding(9) var<storage, read_write> march_state: array<MarchState>;
// Rays that paused at the end of their chunk (cleared by the host before the last chunk it
// checks).
@group(1) @binding(10) var<storage, read_write> active_rays: atomic<u32>;

const TILE: u32 = 16u;

// The pixel of invocation `lid` of a band's workgroup `k`: one workgroup per *active* tile (a
// patch box or the grid box projects into it, or the eye is inside a block). The active tiles,
// ascending, follow the patch lists in `tile_patches`; the band's first is entry mp.chunk.z.
// Pixels of the other tiles keep the host's background, zero statistics and zero segments.
fn tile_pixel(k: u32, lid: vec2<u32>) -> vec2<u32> {
    let t = tile_patches[mp.chunk.z + k];
    let tiles_x = mp.isect_u.y;
    return vec2<u32>((t % tiles_x) * TILE + lid.x, (t / tiles_x) * TILE + lid.y);
}

fn pixel_ray(px: u32, py: u32) -> vec3<f32> {
    return normalize(view.forward.xyz + pixel_offset(px, py));
}

// The pixel's offset from the view axis on the plane at distance 1: d = normalize(forward + q).
fn pixel_offset(px: u32, py: u32) -> vec3<f32> {
    let w = view.lens.z;
    let h = view.lens.w;
    let x = (2.0 * (f32(px) + 0.5) / w - 1.0) * view.lens.x * view.lens.y;
    let y = (1.0 - 2.0 * (f32(py) + 0.5) / h) * view.lens.x;
    return x * view.right.xyz + y * view.up.xyz;
}

// raycast.rs `View::pixel_radius`: 0.5 min(eps_w, eps_h) of eq. 5.6/5.7, 0 at or behind the eye.
fn pixel_radius(x: vec3<f32>) -> f32 {
    let d = x - view.eye.xyz;
    let e = vec3<f32>(dot(d, view.right.xyz), dot(d, view.up.xyz), -dot(d, view.forward.xyz));
    let z = e.z;
    if !(z < 0.0) {
        return 0.0;
    }
    let den_w = view.pixel.x * (abs(e.x) - z) - view.pixel.z * z;
    let den_h = view.pixel.y * (abs(e.y) - z) - view.pixel.w * z;
    let ew = select(0.0, view.pixel.z * z * z / den_w, den_w > 0.0);
    let eh = select(0.0, view.pixel.w * z * z / den_h, den_h > 0.0);
    return 0.5 * min(ew, eh);
}

// intersect.rs constants: keep in sync.
const POLISH_ITERS: u32 = 2u;
const MAX_HALVINGS: u32 = 6u;
const RESIDUAL_FLOOR_ULPS: f32 = 8.0;
const TANGENT_COS: f32 = 1e-4;
// intersect.rs `DEGENERATE_NORMAL`.
const DEGENERATE_NORMAL: f32 = 1e-6;
// f32::EPSILON (2^-23).
const F32_EPSILON: f32 = 1.1920929e-7;
const BORDER_EPS: f32 = 1e-6;

// intersect.rs `patch_interval` (`ray_box` and `OrientedBox::ray_interval`): (lambda in,
// lambda out, 1) or z = 0 for no hit. `o` is any point of the ray (lambda measured from it),
// `near` relative to it.
fn patch_interval(pa: Patch, o: vec3<f32>, d: vec3<f32>, near: f32) -> vec3<f32> {
    let b = slab_interval(pa.bbox_min.xyz, pa.bbox_max.xyz, o, d);
    // The oriented box, in its frame.
    let e2 = pa.normal.xyz;
    let e0 = pa.obb_axis.xyz;
    let frame = transpose(mat3x3<f32>(e0, cross(e2, e0), e2));
    let lo = vec3<f32>(pa.obb_centre.w, pa.obb_extent.x, pa.obb_extent.z);
    let hi = vec3<f32>(pa.obb_axis.w, pa.obb_extent.y, pa.obb_extent.w);
    let ob = slab_interval(lo, hi, frame * (o - pa.obb_centre.xyz), frame * d);
    let l_in = max(max(b.x, ob.x), near);
    let l_out = min(b.y, ob.y);
    return vec3<f32>(l_in, l_out, select(0.0, 1.0, l_out >= l_in));
}

// intersect.rs `ray_box`: the ray's (lambda in, lambda out) in the box [lo, hi] (in > out: none).
fn slab_interval(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-30), d == vec3<f32>(0.0));
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    return vec2<f32>(
        max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z)),
        min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z)),
    );
}

// intersect.rs `owns`: closed below, open above except at the face's upper end, widened by
// BORDER_EPS of the extent (f32: larger than the CPU's 1e-9).
fn owns(pa: Patch, st: vec2<f32>) -> bool {
    let eps = BORDER_EPS * (pa.st.zw - pa.st.xy);
    let at_end = vec2<bool>((pa.info.w & 1u) != 0u, (pa.info.w & 2u) != 0u);
    let below_hi = select(st < pa.st.zw + eps, st <= pa.st.zw + eps, at_end);
    return all(st >= pa.st.xy - eps) && all(below_hi);
}

// intersect.rs `near_tangent`.
fn near_tangent(pa: Patch, d: vec3<f32>) -> bool {
    return pa.normal.w >= 1.0 || abs(dot(pa.normal.xyz, d)) <= pa.normal.w;
}

// intersect.rs `TANGENT_SEEDS`: corners and edge midpoints, in the sub-patch's local coordinates.
fn tangent_seed(j: u32) -> vec2<f32> {
    var seeds = array<vec2<f32>, 8>(
        vec2<f32>(0.0, 0.0), vec2<f32>(0.5, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 0.5),
        vec2<f32>(1.0, 0.5), vec2<f32>(0.0, 1.0), vec2<f32>(0.5, 1.0), vec2<f32>(1.0, 1.0),
    );
    return seeds[j];
}

// intersect.rs `newton`: F(a, b, lambda) = P(a, b) - (o + lambda d) on the Bezier form of patch
// k's element in the element's coordinates (`seed` in the sub-patch's), damped, (a, b) clamped to
// the element [0, 1]^2 with frozen coordinates,
// POLISH_ITERS more steps after convergence, ended at a stationary point that is no root
// (mp.isect.w, intersect.rs `stop_at_stationary`), one evaluation site. Returns (lambda, s, t, 1) (face
// parameters), or w = 0 if it did not converge, and the surface there (the caller's normal; no
// second evaluation).
// `o` is a point on the ray near the patch (the caller's origin moved to the patch box), so that
// f32 keeps its precision for a camera far away; `near` is relative to it.
struct RayRoot {
    root: vec4<f32>,
    at: SurfacePoint,
}

fn ray_newton(k: u32, o: vec3<f32>, d: vec3<f32>, seed: vec2<f32>, lambda0: f32, near: f32) -> RayRoot {
    let lo = vec2<f32>(0.0);
    let hi = vec2<f32>(1.0);
    let pk = patch_at(k);
    let ext = max(pk.element.zw - pk.element.xy, vec2<f32>(1e-30));
    var tol = mp.isect.x;
    // The seed (sub-patch coordinates) in the element's coordinates.
    let local = (mix(pk.st.xy, pk.st.zw, seed) - pk.element.xy) / ext;
    var x = vec3<f32>(clamp(local, lo, hi), lambda0);
    var fr = 3.4e38;
    var step = vec3<f32>(0.0);
    var h = 0.0;
    var halvings = 0u;
    var iterations = 0u;
    var polish = 0u;
    var best: SurfacePoint;
    var cp: PatchCoefs;
    load_patch(k, &cp);
    loop {
        let cand = vec3<f32>(clamp(x.xy + h * step.xy, lo, hi), x.z + h * step.z);
        let e = patch_eval(k, &cp, cand.xy);
        let r = o + cand.z * d - e.point;
        let fc = dot(r, r);
        if fc < fr {
            x = cand;
            fr = fc;
            best = e;
            // In the face parameters st = mix(element lo, element hi, ab) (S_s = P_a / extent).
            let st = mix(pk.element.xy, pk.element.zw, x.xy);
            let floor = RESIDUAL_FLOOR_ULPS * F32_EPSILON
                * (length(e.ds) / ext.x * max(abs(st.x), 1.0) + length(e.dt) / ext.y * max(abs(st.y), 1.0) + length(e.point));
            tol = max(mp.isect.x, floor);
            let converged = sqrt(fr) <= tol;
            if converged {
                polish += 1u;
            }
            if polish > POLISH_ITERS || (!converged && iterations >= mp.isect_u.x) {
                break;
            }
            iterations += 1u;
            let jac = mat3x3<f32>(e.ds, e.dt, -d);
            var free = vec3<bool>(true);
            step = newton_step(jac, r, free);
            for (var sweep = 0u; sweep < 2u; sweep++) {
                let at_lo = (x.xy <= lo) & (step.xy < vec2<f32>(0.0));
                let at_hi = (x.xy >= hi) & (step.xy > vec2<f32>(0.0));
                let freeze = free.xy & (at_lo | at_hi);
                if !any(freeze) {
                    break;
                }
                free = vec3<bool>(free.xy & !freeze, true);
                step = newton_step(jac, r, free);
            }
            // intersect.rs `stop_at_stationary` (mp.isect.w): a step that would move the residual
            // by at most tol and at most STATIONARY_RATIO of it ends a run that has not
            // converged (a miss). `&`, not `&&`: a branch on the uniform alone would be
            // specialised per dispatch by lavapipe (tests/shaders.rs).
            let still = length(jac * step) <= min(tol, STATIONARY_RATIO * length(r));
            if (mp.isect.w > 0.0) & !converged & still {
                break;
            }
            h = 1.0;
            halvings = 0u;
        } else {
            halvings += 1u;
            if halvings > MAX_HALVINGS || sqrt(fr) <= tol {
                break;
            }
            h *= 0.5;
        }
    }
    let ok = sqrt(fr) <= tol && x.z >= near;
    return RayRoot(vec4<f32>(x.z, mix(pk.element.xy, pk.element.zw, x.xy), select(0.0, 1.0, ok)), best);
}

// The volume parameter of a face point: the face's axis at its domain end, (s, t) on the others.
fn face_uvw(b: Block, face: u32, st: vec2<f32>) -> vec3<f32> {
    let axis = face / 2u;
    let at_max = (face % 2u) == 1u;
    let fixed = select(domain_lo(b.geometry, axis), domain_hi(b.geometry, axis), at_max);
    if axis == 0u {
        return vec3<f32>(fixed, st.x, st.y);
    }
    if axis == 1u {
        return vec3<f32>(st.x, fixed, st.y);
    }
    return vec3<f32>(st.x, st.y, fixed);
}

@compute @workgroup_size(16, 16)
fn intersect_pixels(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.lens.z);
    let h = u32(view.lens.w);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    // The band's own index of the pixel: segments and march states are kept per band.
    let slot = pixel - mp.chunk.w;
    let o = view.eye.xyz;
    let d = pixel_ray(gid.x, gid.y);
    // The ray's point at lambda = l0 (the anchor's distance), from the anchor without
    // cancellation: eye + l0 d = anchor + l0 (d - forward), d - forward = q / n - forward |q|^2 /
    // (n (1 + n)). A camera 1e4 model sizes away would otherwise round o + l d to 1e-3 of the
    // model. The patch tests and Newton measure lambda from o0.
    let q = pixel_offset(gid.x, gid.y);
    let qq = dot(q, q);
    let nq = sqrt(1.0 + qq);
    let l0 = view.anchor.w;
    let o0 = view.anchor.xyz + l0 * (q / nq - view.forward.xyz * (qq / (nq * (1.0 + nq))));
    // The hits, de-duplicated on insertion (sorted by depth after the loop).
    var hit_l: array<f32, 32>;
    var hit_b: array<u32, 32>;
    var hit_cos: array<f32, 32>;
    var hit_p: array<vec3<f32>, 32>;
    var hit_uvw: array<vec3<f32>, 32>;
    var hit_f: array<u32, 32>;
    var hit_st: array<vec2<f32>, 32>;
    var n_hits = 0u;
    var overflow = 0u;
    let merge = mp.isect.y;
    // intersect.rs `start_hit`: a hit at `near` for each block that contains the eye (sorted by
    // block on the host), never the most grazing one; face 0xffffffff matches no real face.
    // `select(.., gid.y < h)` is the count itself (every invocation here has gid.y < h), but a
    // per-invocation value: a loop bound from the uniform alone makes lavapipe specialise and
    // look up the whole pass per dispatch (10 ms a band here; tests/shaders.rs).
    let n_starts = select(0u, min(u32(view.eye.w), MAX_STARTS), gid.y < h);
    for (var q = 0u; q < n_starts; q++) {
        let sp = view.starts[q];
        hit_l[q] = mp.isect.z;
        hit_b[q] = u32(sp.w);
        hit_cos[q] = 3.4e38;
        hit_p[q] = o + mp.isect.z * d;
        hit_uvw[q] = sp.xyz;
        hit_f[q] = 0xffffffffu;
        hit_st[q] = sp.yz;
    }
    n_hits = n_starts;
    // One flat loop over (candidate c, seed j), fed in batches of up to CANDIDATES patches whose
    // boxes the ray crosses: j = 0 is the centre (kept if the patch owns the root), j = 0..7 in
    // the tangent pass the tangent seeds (any root on the face). A single Newton call site: a loop
    // around Newton inside another loop miscompiles on lavapipe. The box tests run in their own
    // tight loop: lavapipe executes a divergent loop body for every lane whatever its mask, so a
    // box test that shared the Newton body cost a whole Newton iteration (case B: 145 of 200 ms).
    // Pass 0 runs the centre seeds of every patch; pass 1 (only where pass 0 left a block with
    // an odd hit count, and `tangent_seeds` is on) the tangent seeds of the nearly tangent
    // patches. The CPU reference runs both everywhere; in f32 the extra seeds also converge to
    // near-misses at folds, so the GPU pays for them (and risks them) only where a root is
    // evidently missing.
    let range = tile_ranges[gid.x / TILE + mp.isect_u.y * (gid.y / TILE)];
    if range.y == 0u && n_starts == 0u {
        // No patch near this pixel's tile and the eye outside every block: no segment.
        seg_info[pixel] = vec4<u32>(0u);
        return;
    }
    var cand_k: array<u32, CANDIDATES>;
    var cand_l: array<f32, CANDIDATES>;
    var n_cand = 0u;
    var c = 0u;
    var k = 0u;
    var j = 0u;
    var tangent_pass = false;
    var finished = false;
    loop {
        if c >= n_cand {
            if k >= range.y {
                if tangent_pass || mp.isect_u.w == 0u {
                    finished = true;
                    break;
                }
                var odd = false;
                for (var q = 0u; q < n_hits; q++) {
                    var count = 0u;
                    for (var r = 0u; r < n_hits; r++) {
                        count += select(0u, 1u, hit_b[r] == hit_b[q]);
                    }
                    odd = odd || (count % 2u) == 1u;
                }
                if !odd {
                    finished = true;
                    break;
                }
                tangent_pass = true;
                k = 0u;
            }
            // The next batch: the patches after k whose box the ray crosses (in the tangent pass
            // only the nearly tangent ones), in tile-list order.
            n_cand = 0u;
            c = 0u;
            j = 0u;
            while k < range.y && n_cand < CANDIDATES {
                let pb = patch_at(tile_patches[range.x + k]);
                let iv = patch_interval(pb, o0, d, mp.isect.z - l0);
                if iv.z != 0.0 && (!tangent_pass || near_tangent(pb, d)) {
                    cand_k[n_cand] = k;
                    cand_l[n_cand] = 0.5 * (iv.x + iv.y);
                    n_cand += 1u;
                }
                k += 1u;
            }
            continue;
        }
        let pk = tile_patches[range.x + cand_k[c]];
        let pa = patch_at(pk);
        let l_mid = cand_l[c];
        let seed = select(vec2<f32>(0.5), tangent_seed(j), tangent_pass);
        let centre = !tangent_pass;
        j += 1u;
        if centre || j >= 8u {
            c += 1u;
            j = 0u;
        }
        // Newton from a ray origin moved to the patch (f32 precision for distant cameras).
        // l_mid is relative to o0: the patch box test, Newton and its near limit all work on
        // model-sized distances from o0.
        let local = ray_newton(pk, o0 + l_mid * d, d, seed, 0.0, mp.isect.z - l0 - l_mid);
        let root = vec4<f32>(l0 + l_mid + local.root.x, local.root.yzw);
        // intersect.rs: the centre seed's root only where the patch owns it, a tangent seed's
        // anywhere on the face.
        let keep = root.w != 0.0 && (!centre || owns(pa, root.yz));
        if !keep {
            continue;
        }
        let b = pa.info.y;
        let e = local.at;
        let point = e.point;
        // intersect.rs `hit_normal`: at a collapsed point (a cap's centre) the sub-patch's normal
        // at its centre.
        let raw = cross(e.ds, e.dt);
        let scale = length(e.ds) + length(e.dt);
        let n = select(pa.normal.xyz, raw, length(raw) > DEGENERATE_NORMAL * scale * scale);
        let nl = length(n);
        let cos_theta = select(0.0, dot(n, d) / nl, nl > 0.0);
        // Duplicates: the same block within merge_tol, or the same face at (nearly) the same
        // (s, t) (f32: two runs that converge to one grazing root can lie further apart along the
        // ray than merge_tol, but not in (s, t)).
        let st_merge = 1e-5 * vec2<f32>(pa.bbox_min.w, pa.bbox_max.w);
        let fid = pa.info.x;
        // intersect.rs: a duplicate keeps the least grazing |cos theta| of the two (a ray
        // through an edge of a face it runs along is transversal to the other face).
        var dup = false;
        for (var q = 0u; q < n_hits; q++) {
            if hit_b[q] == b && (length(hit_p[q] - point) <= merge || (hit_f[q] == fid && all(abs(hit_st[q] - root.yz) <= st_merge))) {
                dup = true;
                if abs(cos_theta) > abs(hit_cos[q]) {
                    hit_cos[q] = cos_theta;
                }
            }
        }
        if dup {
            continue;
        }
        if n_hits >= MAX_HITS {
            overflow += 1u;
            continue;
        }
        let uvw = face_uvw(blocks[b], pa.info.z, root.yz);
        hit_f[n_hits] = fid;
        hit_st[n_hits] = root.yz;
        hit_l[n_hits] = root.x;
        hit_b[n_hits] = b;
        hit_cos[n_hits] = cos_theta;
        hit_p[n_hits] = point;
        hit_uvw[n_hits] = uvw;
        n_hits += 1u;
    }
    // Hits in depth order, ties: lower block first (stable: a tie keeps the order found, as
    // intersect.rs's insertion). Sorted once here, not on every insertion: lavapipe runs the
    // loop body above in full for each (patch, seed) of any lane.
    for (var a = 1u; a < n_hits; a++) {
        let kl = hit_l[a];
        let kb = hit_b[a];
        let kc = hit_cos[a];
        let kp = hit_p[a];
        let ku = hit_uvw[a];
        let kf = hit_f[a];
        let ks = hit_st[a];
        var pos = a;
        while pos > 0u && (hit_l[pos - 1u] > kl || (hit_l[pos - 1u] == kl && hit_b[pos - 1u] > kb)) {
            hit_l[pos] = hit_l[pos - 1u];
            hit_b[pos] = hit_b[pos - 1u];
            hit_cos[pos] = hit_cos[pos - 1u];
            hit_p[pos] = hit_p[pos - 1u];
            hit_uvw[pos] = hit_uvw[pos - 1u];
            hit_f[pos] = hit_f[pos - 1u];
            hit_st[pos] = hit_st[pos - 1u];
            pos -= 1u;
        }
        hit_l[pos] = kl;
        hit_b[pos] = kb;
        hit_cos[pos] = kc;
        hit_p[pos] = kp;
        hit_uvw[pos] = ku;
        hit_f[pos] = kf;
        hit_st[pos] = ks;
    }
    // The loop above ends only once every patch is done: anything else is the driver's loop
    // limit (lavapipe), reported in bit 31 of seg_info.w.
    let cut = select(STATS_TRUNCATED, 0u, finished);
    // intersect.rs `pair_segments`: per block in depth order. Where the transversal hits
    // (|cos theta| > TANGENT_COS) are even, the tangent ones are touches and dropped; else an
    // odd count drops the most grazing hit (smallest |cos theta|, ties: the later one) and
    // counts it.
    var used: array<bool, 32>;
    // Per hit: 1 + the hit that closes the segment it opens (0, WGSL's initial value: none).
    var closer: array<u32, 32>;
    var unpaired = 0u;
    for (var q = 0u; q < n_hits; q++) {
        if used[q] {
            continue;
        }
        var count = 0u;
        var transversal = 0u;
        var drop = MAX_HITS;
        var drop_cos = 3.4e38;
        for (var r = q; r < n_hits; r++) {
            if hit_b[r] == hit_b[q] {
                count += 1u;
                let c = abs(hit_cos[r]);
                transversal += select(0u, 1u, c > TANGENT_COS);
                if c <= drop_cos {
                    drop = r;
                    drop_cos = c;
                }
            }
        }
        if (transversal % 2u) == 0u {
            for (var r = q; r < n_hits; r++) {
                if hit_b[r] == hit_b[q] && abs(hit_cos[r]) <= TANGENT_COS {
                    used[r] = true;
                }
            }
        } else if (count % 2u) == 1u {
            used[drop] = true;
            unpaired += 1u;
        }
        // Mark this block's hits as handled by pairing them now: (1st, 2nd), (3rd, 4th), ...
        var open = MAX_HITS;
        for (var r = q; r < n_hits; r++) {
            if hit_b[r] != hit_b[q] || used[r] {
                continue;
            }
            used[r] = true;
            if open == MAX_HITS {
                open = r;
            } else {
                closer[open] = r + 1u;
                open = MAX_HITS;
            }
        }
    }
    // The segments in the order of the hits that open them: the hits are sorted by (lambda,
    // block), so this is intersect.rs's order (lambda in, ties by block) with no sort of the
    // segments (a sort in the storage buffer cost a quarter of the pass on lavapipe), and past
    // MAX_SEGMENTS the nearest ones are kept.
    for (var r = 0u; r < n_hits; r++) {
        if closer[r] != 0u {
            let e = closer[r] - 1u;
            pair_store(slot, hit_l[r], hit_l[e], hit_b[r], hit_uvw[r], hit_uvw[e]);
        }
    }
    let n_segs = min(n_pairs, MAX_SEGMENTS);
    seg_info[pixel] = vec4<u32>(n_segs, overflow, unpaired, (n_pairs - n_segs) | cut);
    n_pairs = 0u;
}

// The shown field at every segment's in and out points (GpuSegment uvw_in.w, uvw_out.w), after
// pass 1, for the march variants with BOUNDARY_POINTS_ONLY, which read it there: their march loop
// then carries no spline code (lavapipe runs the whole loop body for every sample of a lane group
// where one lane takes a branch, so a field evaluation that only the in and out points need cost
// the grid samples too; case B: the thin march 2x the voxelized one). A kernel of its own, not the
// end of pass 1: measured about the same there (3.3 ms against 3.7, case B, with the control
// values still storage reads), and pass 1 stays one pipeline for every method.
@compute @workgroup_size(16, 16)
fn segment_fields(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.lens.z);
    if gid.x >= w || gid.y >= u32(view.lens.w) {
        return;
    }
    let pixel = gid.x + w * gid.y;
    let slot = pixel - mp.chunk.w;
    let n = seg_info[pixel].x;
    // One evaluation site: 2 per segment.
    for (var k = 0u; k < 2u * n; k++) {
        let at = slot * MAX_SEGMENTS + k / 2u;
        let sg = segments[at];
        let out = (k & 1u) != 0u;
        let f = shown_field(blocks[u32(sg.span.z)], select(sg.uvw_in.xyz, sg.uvw_out.xyz, out));
        if out {
            segments[at].uvw_out.w = f;
        } else {
            segments[at].uvw_in.w = f;
        }
    }
}

// Pairs written by `pair_store` for the current invocation (reset at the end of the pass).
var<private> n_pairs: u32 = 0u;

fn pair_store(slot: u32, l_in: f32, l_out: f32, block: u32, uvw_in: vec3<f32>, uvw_out: vec3<f32>) {
    if n_pairs < MAX_SEGMENTS {
        segments[slot * MAX_SEGMENTS + n_pairs] = GpuSegment(
            vec4<f32>(l_in, l_out, f32(block), 0.0),
            vec4<f32>(uvw_in, 0.0),
            vec4<f32>(uvw_out, 0.0),
        );
    }
    n_pairs += 1u;
}

// The transfer function: the baked table with linear interpolation (a 1D texture's filtering,
// done by hand so that it needs no float-filterable feature).
fn transfer(s: f32) -> vec4<f32> {
    let n = mp.tf.z;
    let x = clamp((s - mp.tf.x) / max(mp.tf.y - mp.tf.x, 1e-30), 0.0, 1.0) * (n - 1.0);
    let i = min(u32(floor(x)), u32(n) - 2u);
    let f = x - f32(i);
    return mix(textureLoad(tf_texels, i, 0), textureLoad(tf_texels, i + 1u, 0), f);
}

struct Accum {
    rgb: vec3<f32>,
    alpha: f32,
}

// raycast.rs `Accum::add` (eq. 2.8), with early termination at mp.f.y: the sample that
// carries the opacity there takes all the transparency left.
fn composite(acc: Accum, c: vec4<f32>, ds: f32) -> Accum {
    let a_src = clamp(c.a, 0.0, 1.0);
    let t = pow(max(1.0 - a_src, 0.0), ds / mp.f.z);
    var w = (1.0 - acc.alpha) * (1.0 - t);
    var out: Accum;
    if acc.alpha + w >= mp.f.y {
        w = 1.0 - acc.alpha;
        out.alpha = 1.0;
    } else {
        out.alpha = acc.alpha + w;
    }
    out.rgb = acc.rgb + w * c.rgb;
    return out;
}

// The scalar between two samples (raycast.rs `ScalarInterpolation`): linear unless the scene
// asks for cubic Hermite, which needs the field's derivative along the ray at every sample.
override HERMITE: bool = false;

// raycast.rs `sub_steps`: mp.u.x + 1, or with adaptive supersampling (ADAPTIVE_SUPERSAMPLING,
// set by the host for adaptive and pre-integrated frames; mp.tf.w = the transfer function's
// feature size) more where that keeps the scalar's change per sub-step within it.
override ADAPTIVE_SUPERSAMPLING: bool = false;
const ADAPTIVE_MAX_STEPS: f32 = 256.0;

fn sub_steps(s0: f32, s1: f32, d0: f32, d1: f32) -> u32 {
    if !ADAPTIVE_SUPERSAMPLING {
        return mp.u.x + 1u;
    }
    let change = max(max(abs(s1 - s0), abs(d0)), abs(d1));
    let k = ceil(change / mp.tf.w);
    // No feature size (mp.tf.w <= 0 or NaN): the fixed count, as on the CPU. `&`, not `&&`: a
    // branch on the uniform alone would be specialised per dispatch by lavapipe.
    if (mp.tf.w > 0.0) & (k > f32(mp.u.x + 1u)) {
        return u32(min(k, ADAPTIVE_MAX_STEPS));
    }
    return mp.u.x + 1u;
}

// raycast.rs `cubic_hermite`: at f in [0, 1], end derivatives d0, d1 scaled by the length.
fn cubic_hermite(s0: f32, s1: f32, d0: f32, d1: f32, f: f32) -> f32 {
    let f2 = f * f;
    let f3 = f2 * f;
    return (2.0 * f3 - 3.0 * f2 + 1.0) * s0 + (f3 - 2.0 * f2 + f) * d0 + (3.0 * f2 - 2.0 * f3) * s1
        + (f3 - f2) * d1;
}

// raycast.rs `Accum::add_interval`: n + 1 sub-steps, the scalar interpolated linearly or (HERMITE)
// from the end slopes m0, m1 (derivatives along the ray). With SHADING the lighting (`light_of`)
// is interpolated linearly and applies to the colour.
fn composite_interval(acc_in: Accum, s0: f32, s1: f32, m0: f32, m1: f32, l0: vec2<f32>, l1: vec2<f32>, ds: f32) -> Accum {
    var acc = acc_in;
    var d0 = 0.0;
    var d1 = 0.0;
    if HERMITE {
        d0 = m0 * ds;
        d1 = m1 * ds;
    }
    let k = sub_steps(s0, s1, d0, d1);
    let sub = ds / f32(k);
    for (var j = 1u; j <= k; j++) {
        let f = f32(j) / f32(k);
        var s = s0 + (s1 - s0) * f;
        if HERMITE {
            s = cubic_hermite(s0, s1, d0, d1, f);
        }
        var c = transfer(s);
        if SHADING {
            let lt = l0 + (l1 - l0) * f;
            c = vec4<f32>(clamp(c.rgb * lt.x + lt.y, vec3<f32>(0.0), vec3<f32>(1.0)), c.a);
        }
        acc = composite(acc, c, sub);
    }
    return acc;
}

// Pre-integrated classification (preintegration.rs), off unless the scene asks: one lookup
// per interval in `pre_texels`, in place of sub-steps.
override PRE_INTEGRATED: bool = false;

// preintegration.rs `MIN_ALPHA`; keep in sync.
const PRE_MIN_ALPHA: f32 = 1e-6;

// preintegration.rs `axis_coordinate`: the table coordinate of s in [0, n - 1], its axis piece
// by binary search over the mp.pre.z pieces (vec4: start value, first index, cells per unit
// value, `pre_axis`).
fn pre_coordinate(s: f32) -> f32 {
    var base = 0u;
    var size = u32(mp.pre.z);
    while size > 1u {
        let half = size / 2u;
        base = select(base, base + half, pre_axis(base + half).x <= s);
        size -= half;
    }
    let p = pre_axis(base);
    return clamp(p.y + (s - p.x) * p.z, 0.0, mp.pre.x - 1.0);
}

// preintegration.rs `PreIntegrated::lookup`: bilinear between the four nearest entries of the
// interval from s0 (front) to s1 (back), entry [front][back] at texel (back, front).
fn preintegrated(s0: f32, s1: f32) -> vec4<f32> {
    let n = u32(mp.pre.x);
    let x = vec2<f32>(pre_coordinate(s0), pre_coordinate(s1));
    let ij = min(vec2<u32>(floor(x)), vec2<u32>(n - 2u));
    let f = x - vec2<f32>(ij);
    let near = mix(pre_texel(ij.y, ij.x), pre_texel(ij.y + 1u, ij.x), f.y);
    let far = mix(pre_texel(ij.y, ij.x + 1u), pre_texel(ij.y + 1u, ij.x + 1u), f.y);
    return mix(near, far, f.x);
}

// preintegration.rs `Accum::add_segment`: the accumulation after the table's interval
// (premultiplied rgb, optical depth over mp.pre.y) over a length ds, lit by lt (SHADING). Where its
// opacity reaches the limit mp.f.y the caller supersamples the interval instead.
fn composite_segment(acc: Accum, e: vec4<f32>, lt: vec2<f32>, ds: f32) -> Accum {
    let a = 1.0 - exp(-max(e.a, 0.0));
    let ratio = ds / mp.pre.y;
    let a_ds = 1.0 - exp(-max(e.a, 0.0) * ratio);
    var c = e.rgb;
    if SHADING {
        c = clamp(e.rgb * lt.x + lt.y * a, vec3<f32>(0.0), vec3<f32>(a));
    }
    let weight = (1.0 - acc.alpha) * select(ratio, a_ds / max(a, 1e-30), a > PRE_MIN_ALPHA);
    var out: Accum;
    out.alpha = acc.alpha + (1.0 - acc.alpha) * a_ds;
    out.rgb = acc.rgb + weight * c;
    return out;
}

// Local illumination (raycast.rs `light`), off unless the scene has `[render.shading]`:
// mp.shade = (ambient, diffuse, specular, shininess).
override SHADING: bool = false;

// raycast.rs `light`: (factor on the colour, specular term) for the world-space gradient `grad`
// seen along the unit direction `d` (headlight, two-sided; a zero gradient faces the light).
fn light_of(grad: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let g2 = dot(grad, grad);
    var c = 1.0;
    if g2 > 0.0 && g2 < 3.4e38 {
        c = min(abs(dot(grad, d)) * inverseSqrt(g2), 1.0);
    }
    return vec2<f32>(mp.shade.x + mp.shade.y * c, mp.shade.z * pow(c, mp.shade.w));
}

// raycast.rs `world_gradient`: J^-T g (zero where J is singular).
fn world_gradient(j: mat3x3<f32>, g: vec3<f32>) -> vec3<f32> {
    let jt = transpose(j);
    let det = determinant(jt);
    if det == 0.0 {
        return vec3<f32>(0.0);
    }
    return inverse3(jt, det) * g;
}

// The state a chunk starts from: the last chunk's; the host clears the buffer at the start of
// a frame, and a zero state is a ray before its first sample.
fn resume_state(slot: u32) -> MarchState {
    return march_state[slot];
}

fn length_of(v: vec3<f32>) -> f32 {
    return length(v);
}

// ---- Empty-space skipping (empty_space.rs) ----
//
// Off unless the scene's transfer function is transparent over some bricks' whole field
// interval (and the interpolation is linear): then a sample in such a brick jumps to the last
// lattice point before the brick's exit, and the interval between the two composites with alpha
// 0, as every interval it replaces would have. The brick flags follow the criteria in
// `tile_patches` (from mp.skip_n.w).
override SKIP_EMPTY: bool = false;
// empty_space.rs `EMPTY_MARGIN_CELLS`: keep in sync.
const EMPTY_MARGIN_CELLS: f32 = 0.5;

// empty_space.rs `FLAG_NO_MATERIAL`, `FLAG_TRANSPARENT`, `MAX_RUN_BRICKS`: keep in sync.
const EMPTY_NO_MATERIAL: u32 = 1u;
const EMPTY_TRANSPARENT: u32 = 2u;
const EMPTY_RUN_BRICKS: u32 = 8u;

// The flag of brick c (0 outside the grid).
fn brick_flag(c: vec3<f32>) -> u32 {
    let n = vec3<f32>(mp.skip_n.xyz);
    let inside = all(c >= vec3<f32>(0.0)) & all(c < n);
    let ci = vec3<u32>(clamp(c, vec3<f32>(0.0), n - 1.0));
    let flag = tile_patches[mp.skip_n.w + ci.x + mp.skip_n.x * (ci.y + mp.skip_n.y * ci.z)];
    return select(0u, flag, inside);
}

// empty_space.rs `brick_exit`: the ray's exit from brick c (lambda from the eye) and the axis
// of the face it leaves through, as (lambda, axis).
fn brick_exit(c: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let cell = mp.skip.w;
    let lo = mp.skip.xyz + c * cell;
    let face = lo + select(vec3<f32>(0.0), vec3<f32>(cell), d > vec3<f32>(0.0));
    let t = select(vec3<f32>(3.4e38), (face - view.eye.xyz) / d, d != vec3<f32>(0.0));
    var out = vec2<f32>(t.x, 0.0);
    if t.y < out.x {
        out = vec2<f32>(t.y, 1.0);
    }
    if t.z < out.x {
        out = vec2<f32>(t.z, 2.0);
    }
    return out;
}

// empty_space.rs `EmptyBricks::skip_target`: the lattice index to go on from after sample i at
// g of a span (lambda from the eye), or i: the last lattice point of the run of bricks of the
// sample's transparent run (at most EMPTY_RUN_BRICKS); `bound` is how far the sample's point may
// lie from g; the pixel-frustum radius at the run's exit joins it where Newton stops at the
// frustum; `valid`: the sample has a value (grid methods: the grid has data there).
fn skip_target(g: vec3<f32>, d: vec3<f32>, span: vec2<f32>, i: u32, bound: f32, valid: bool) -> u32 {
    // No early return (non-short-circuit `&`): lavapipe runs every branch under masks, and
    // early returns in the march loop's body cost more than the whole test.
    let cell = mp.skip.w;
    var c = floor((g - mp.skip.xyz) / cell);
    let flag = brick_flag(c);
    // A sample with grid data jumps in a transparent brick, one without only where no material
    // is near (a jump over samples with data would change the interval the next one closes).
    let brick_ok = select(flag == EMPTY_NO_MATERIAL, flag >= EMPTY_TRANSPARENT, valid);
    var exit = brick_exit(c, d);
    for (var r = 1u; r < EMPTY_RUN_BRICKS; r++) {
        var next = c;
        let axis = u32(exit.y);
        next[axis] += sign(d[axis]);
        if !brick_ok || brick_flag(next) != flag {
            break;
        }
        c = next;
        exit = brick_exit(c, d);
    }
    let reach = select(0.0, pixel_radius(view.eye.xyz + exit.x * d), mp.u.z != 0u);
    let step = mp.f.x;
    let k = min(floor((exit.x - span.x) / step), ceil((span.y - span.x) / step) - 1.0);
    let jump = brick_ok & (max(bound, reach) <= EMPTY_MARGIN_CELLS * cell) & (k > f32(i));
    return select(i, u32(max(k, 0.0)), jump);
}

// ---- Level of detail: the grid methods (thesis 3.5-3.7, 5.2) ----
//
// `march_pixels` marches every method, specialised by the override METHOD (only the chosen
// method's branches remain after specialisation, so the direct method carries no grid code and
// a hybrid no test it never needs): 0 direct (the spline only; the grid binding is a 1-voxel
// placeholder), 1 voxelized (grid box in/out, grid only), 2 thin and 3 thick boundary-accurate,
// 4-6 the hybrids direct/thin, direct/thick, direct/voxelized (per sample, the geometric criterion
// 0.5 min(eps_w, eps_h) > V_d switches to the grid and stays switched), 7 the LOD hierarchy
// (level 0 the spline, level l >= 1 mip l - 1 of the grid, each chosen by the same criterion with
// that level's V_d). Keep the numbers in sync with `GridMethod` in crates/isovox-gpu/src/raycast.rs.

override METHOD: u32 = 0u;
// Whether the grid texture can be filtered by the sampler (FLOAT32_FILTERABLE); if not, the
// shader interpolates trilinearly by hand from eight texel loads (the same weights).
override GRID_FILTERABLE: bool = true;

const M_DIRECT: u32 = 0u;
const M_VOXELIZED: u32 = 1u;
const M_THIN: u32 = 2u;
const M_THICK: u32 = 3u;
const M_HYBRID_THIN: u32 = 4u;
const M_HYBRID_THICK: u32 = 5u;
const M_HYBRID_VOXELIZED: u32 = 6u;
const M_LOD: u32 = 7u;

// The thin method without cut faces, shading or Hermite slopes takes the spline only at the in
// and out points and needs only the field there: no evaluation of phi in its kernel (case B,
// step 0.008, a 96^3 grid: the frame 64.6 -> 53.3 ms, pass 1 and the march). Set by the host
// (raycast.rs `MarchVariant::boundary_points_only`).
override BOUNDARY_POINTS_ONLY: bool = false;

struct GridParams {
    // model-local min corner of the grid box
    grid_min: vec4<f32>,
    // size of the grid box; w = mip levels
    grid_size: vec4<f32>,
    // voxel diagonal V_d of level l in diag[l / 4][l % 4]
    diag: array<vec4<f32>, 4>,
    // x = validity a sample needs (all eight voxels valid: 1 - 1e-4), yzw = level 0's voxels
    misc: vec4<f32>,
}

@group(3) @binding(0) var grid_tex: texture_3d<f32>;
@group(3) @binding(1) var grid_sampler: sampler;
@group(3) @binding(2) var<uniform> gp: GridParams;

fn voxel_diagonal(level: u32) -> f32 {
    return gp.diag[level / 4u][level % 4u];
}

// A grid sample at model-local x: (scalar, 1) if every voxel it touches is valid, else (0, 0).
// Outside the grid box is invalid explicitly (so clamp-to-edge samplers behave like the border).
fn grid_sample(x: vec3<f32>, level: u32) -> vec2<f32> {
    let tc = (x - gp.grid_min.xyz) / gp.grid_size.xyz;
    if any(tc < vec3<f32>(0.0)) || any(tc > vec3<f32>(1.0)) {
        return vec2<f32>(0.0);
    }
    var v: vec2<f32>;
    if GRID_FILTERABLE {
        v = textureSampleLevel(grid_tex, grid_sampler, tc, f32(level)).xy;
    } else {
        v = trilinear_by_hand(tc, level);
    }
    if v.y >= gp.misc.x {
        return vec2<f32>(v.x / v.y, 1.0);
    }
    return vec2<f32>(0.0);
}

// Trilinear interpolation from texel loads, texels outside the grid reading as the invalid border.
// The level's size comes from the mip rule, not `textureDimensions`: in the one-site march loop
// lavapipe's size query returned wrong sizes (this path then differed from the sampler by max dE
// 19, grid samples lost). Unrolled: no loop inside the march loop.
fn trilinear_by_hand(tc: vec3<f32>, level: u32) -> vec2<f32> {
    // The mip size rule, from level 0's size in the grid parameters (no size query in the loop).
    let dims = max(vec3<i32>(gp.misc.yzw) >> vec3<u32>(level), vec3<i32>(1));
    let p = tc * vec3<f32>(dims) - 0.5;
    let i0 = vec3<i32>(floor(p));
    let f = p - floor(p);
    let g = 1.0 - f;
    let l = i32(level);
    return g.x * g.y * g.z * texel_or_border(i0, dims, l)
        + f.x * g.y * g.z * texel_or_border(i0 + vec3<i32>(1, 0, 0), dims, l)
        + g.x * f.y * g.z * texel_or_border(i0 + vec3<i32>(0, 1, 0), dims, l)
        + f.x * f.y * g.z * texel_or_border(i0 + vec3<i32>(1, 1, 0), dims, l)
        + g.x * g.y * f.z * texel_or_border(i0 + vec3<i32>(0, 0, 1), dims, l)
        + f.x * g.y * f.z * texel_or_border(i0 + vec3<i32>(1, 0, 1), dims, l)
        + g.x * f.y * f.z * texel_or_border(i0 + vec3<i32>(0, 1, 1), dims, l)
        + f.x * f.y * f.z * texel_or_border(i0 + vec3<i32>(1, 1, 1), dims, l);
}

fn texel_or_border(q: vec3<i32>, dims: vec3<i32>, level: i32) -> vec2<f32> {
    if all(q >= vec3<i32>(0)) && all(q < dims) {
        return textureLoad(grid_tex, q, level).xy;
    }
    return vec2<f32>(0.0);
}

// The grid's gradient at x by differences at level `level`, one voxel each way: central where
// both neighbours have data, one-sided where one has (at the boundary), zero on an axis where
// neither has (a zero gradient is lit as facing the light). `s` is the sample at x itself.
fn grid_gradient(x: vec3<f32>, s: f32, level: u32) -> vec3<f32> {
    let dims = max(vec3<i32>(gp.misc.yzw) >> vec3<u32>(level), vec3<i32>(1));
    let h = gp.grid_size.xyz / vec3<f32>(dims);
    var g = vec3<f32>(0.0);
    for (var axis = 0u; axis < 3u; axis++) {
        var e = vec3<f32>(0.0);
        e[axis] = h[axis];
        let plus = grid_sample(x + e, level);
        let minus = grid_sample(x - e, level);
        var d = 0.0;
        if plus.y > 0.0 && minus.y > 0.0 {
            d = (plus.x - minus.x) / (2.0 * h[axis]);
        } else if plus.y > 0.0 {
            d = (plus.x - s) / h[axis];
        } else if minus.y > 0.0 {
            d = (s - minus.x) / h[axis];
        }
        g[axis] = d;
    }
    return g;
}

// The grid level the criterion allows at x (0 = the spline; l >= 1 = mip l - 1), never below
// `current` (once met along a ray it stays met).
fn lod_level(x: vec3<f32>, current: u32) -> u32 {
    let r = pixel_radius(x);
    var level = current;
    let levels = u32(gp.grid_size.w);
    for (var l = current; l < levels; l++) {
        if r > voxel_diagonal(l) {
            level = l + 1u;
        }
    }
    return level;
}

// Ray / axis-aligned box (model-local): (lambda in, lambda out), empty when in > out.
fn ray_grid_box(o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-30), d == vec3<f32>(0.0));
    let t0 = (gp.grid_min.xyz - o) * inv;
    let t1 = (gp.grid_min.xyz + gp.grid_size.xyz - o) * inv;
    let l_in = max(max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z)), 0.0);
    let l_out = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z));
    return vec2<f32>(l_in, l_out);
}

@compute @workgroup_size(16, 16)
fn march_pixels(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.lens.z);
    let h = u32(view.lens.w);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    // The band's own index of the pixel: segments and march states are kept per band.
    let slot = pixel - mp.chunk.w;
    let d = pixel_ray(gid.x, gid.y);
    let step = mp.f.x;
    let early = mp.f.y;
    let voxelized = METHOD == M_VOXELIZED;
    // The voxelized method has one span, the grid box; the others the paired segments.
    var n_segs = seg_info[pixel].x;
    let clip = clip_interval(view.eye.xyz, d);
    var box = vec2<f32>(0.0);
    if voxelized {
        box = clip_span(ray_grid_box(view.eye.xyz, d), clip);
        n_segs = select(0u, 1u, box.x < box.y);
    }
    // Resume the ray where its last chunk paused (or start it).
    let st = resume_state(slot);
    if (st.cursor.w & MS_DONE) != 0u {
        return;
    }
    var acc: Accum;
    acc.rgb = st.acc.xyz;
    acc.alpha = st.acc.w;
    var samples = st.cursor.z;
    var spline_samples = st.counts.x;
    var grid_samples = st.counts.y;
    var capped = st.cursor.w & MS_CAPPED;
    var seg = st.cursor.x;
    var i = st.cursor.y;
    var p = st.p.xyz;
    var x_prev = st.x_prev.xyz;
    var s_prev = st.p.w;
    var light_prev = st.light.xy;
    var slope_prev = st.light.z;
    var have_prev = st.x_prev.w != 0.0;
    var b = 0u;
    var span = vec2<f32>(0.0);
    var uvw_out = vec3<f32>(0.0);
    // BOUNDARY_POINTS_ONLY: the field at the segment's in and out points (`segment_fields`).
    var s_in = 0.0;
    var s_out = 0.0;
    // The segment ends on a clipping plane (a Newton sample there, not its out point).
    var cut_out = false;
    if i > 0u {
        if voxelized {
            span = box;
        } else {
            let sg = segments[slot * MAX_SEGMENTS + seg];
            span = clip_span(sg.span.xy, clip);
            cut_out = span.y < sg.span.y;
            b = u32(sg.span.z);
            uvw_out = sg.uvw_out.xyz;
            s_out = sg.uvw_out.w;
        }
    }
    // Hybrids and LOD: the grid level in use (0 = spline); thick: the last sample was a grid one.
    var level = st.counts.z;
    if samples == 0u {
        level = select(0u, 1u, METHOD == M_VOXELIZED || METHOD == M_THIN || METHOD == M_THICK);
    }
    var after_grid = (st.cursor.w & MS_AFTER_GRID) != 0u;
    var max_level = st.counts.w;
    let budget = samples + mp.chunk.y;
    var paused = false;
    // This segment starts on a clipping plane.
    var cut_in = false;
    // One flat loop, one sample an iteration, with one spline site (Newton, or no iteration at a
    // segment's in and out points) and one grid site: lavapipe runs every instruction of the
    // body for every iteration, so each extra call site would cost every sample.
    loop {
        if seg >= n_segs || acc.alpha >= early {
            break;
        }
        if samples >= mp.u.w {
            capped = 1u;
            break;
        }
        if samples >= budget {
            paused = true;
            break;
        }
        if i == 0u {
            if voxelized {
                // The grid box has no in point from the spline: start at its first sample.
                span = box;
                have_prev = false;
                i = 1u;
            } else {
                let sg = segments[slot * MAX_SEGMENTS + seg];
                span = clip_span(sg.span.xy, clip);
                cut_in = span.x > sg.span.x;
                cut_out = span.y < sg.span.y;
                b = u32(sg.span.z);
                p = sg.uvw_in.xyz;
                uvw_out = sg.uvw_out.xyz;
                s_in = sg.uvw_in.w;
                s_out = sg.uvw_out.w;
                have_prev = false;
                after_grid = false;
                if CLIP_PLANES > 0u && !(span.x <= span.y) {
                    // Clipped away.
                    seg += 1u;
                    continue;
                }
            }
        }
        let first = i == 0u;
        let along = f32(i) * step;
        let last = !first && along >= span.y - span.x;
        let g = view.eye.xyz + (span.x + min(along, span.y - span.x)) * d;
        // Which source this sample uses: 0 = spline (Newton), l >= 1 = grid level l - 1.
        var use_level = 0u;
        if first {
            use_level = 0u;
        } else if METHOD == M_HYBRID_THIN || METHOD == M_HYBRID_THICK || METHOD == M_HYBRID_VOXELIZED {
            if level == 0u {
                // Per block where its bounds decide it, else per sample.
                let decided = tile_patches[mp.isect_u.z + b];
                if decided == CRITERION_GRID || (decided == CRITERION_PER_SAMPLE && pixel_radius(g) > voxel_diagonal(0u)) {
                    level = 1u;
                }
            }
            use_level = level;
        } else if METHOD == M_LOD {
            level = lod_level(g, level);
            use_level = level;
        } else if METHOD != M_DIRECT {
            use_level = 1u;
        }
        // The in and out points are the spline's for every method but the voxelized ones (once
        // on the grid).
        let spline_out = last && !voxelized && !cut_out
            && !(METHOD == M_HYBRID_VOXELIZED && use_level > 0u);
        let boundary = first || spline_out;
        var x = g;
        var s = 0.0;
        var light = vec2<f32>(1.0, 0.0);
        // The field's derivative along the ray (HERMITE).
        var slope = 0.0;
        var valid = true;
        // (Never for the voxelized method: with METHOD a constant its kernel then carries no
        // spline code, whose texel fetches would cost it even untaken.)
        var spline = !voxelized && (boundary || use_level == 0u);
        // Thick: a spline sample where the grid has no data.
        var fallback = false;
        if METHOD != M_DIRECT && !spline {
            var gs = grid_sample(g, use_level - 1u);
            // The hierarchy: a coarse sample that touches the boundary is invalid; finer levels
            // are tried before the spline (they are pixel-accurate here as well).
            if METHOD == M_LOD {
                while gs.y == 0.0 && use_level > 1u {
                    use_level -= 1u;
                    gs = grid_sample(g, use_level - 1u);
                }
            }
            if gs.y > 0.0 {
                s = gs.x;
                if SHADING || HERMITE {
                    let grad = grid_gradient(g, gs.x, use_level - 1u);
                    if SHADING {
                        light = light_of(grad, d);
                    }
                    slope = dot(grad, d);
                }
                grid_samples += 1u;
                after_grid = true;
                max_level = max(max_level, use_level);
            } else if METHOD == M_THICK || METHOD == M_HYBRID_THICK || METHOD == M_LOD {
                spline = true;
                fallback = true;
            } else {
                // Thin and voxelized: skip; the distance joins the next valid sample's interval.
                valid = false;
            }
        }
        if spline {
            // Newton from the last spline parameter (cap, tolerance, pixel-frustum stop); after
            // grid samples (thick) with 16 iterations and no frustum stop (thesis 5.2.1); at the
            // in and out points no iteration: the point of the known parameter.
            var iters = mp.u.y;
            var frustum = select(0.0, pixel_radius(g), mp.u.z != 0u);
            if fallback && after_grid {
                iters = 16u;
                frustum = 0.0;
            }
            if first && cut_in {
                // A cut face: Newton from the boundary's parameter onto the plane.
                iters = CUT_NEWTON_ITERS;
                frustum = 0.0;
            } else if boundary {
                iters = 0u;
            }
            let seed = select(p, uvw_out, spline_out);
            // The parameter whose field the sample shows, and the map's Jacobian there.
            var field_p = seed;
            var jac = mat3x3<f32>();
            if BOUNDARY_POINTS_ONLY {
                // Thin: a spline sample is an in or out point, whose parameter pass 1 found and
                // whose point is the hit (x = g); without a gradient nothing needs phi there,
                // and `segment_fields` evaluated the field there.
                p = seed;
            } else {
                let inv = invert_newton(blocks[b].geometry, g, seed, iters, max(mp.f.w, frustum), 4u);
                p = inv.uvw;
                // An in or out point (no iteration) is its hit, as with BOUNDARY_POINTS_ONLY.
                x = select(inv.point, g, boundary && !(first && cut_in));
                jac = inv.jac;
                field_p = p;
                if frustum > 0.0 && !spline_out && inv.status == INV_INSIDE {
                    // Stopped at the pixel frustum: the field one unchecked Newton step closer to
                    // g (not at the in point: its parameter is the boundary's), the next sample
                    // seeded one step ahead (raycast.rs `sample_newton`, `march_segment`).
                    let r = refine_parameter(blocks[b].geometry, g, mp.f.x * d, inv);
                    if !boundary {
                        // The refined sample is g's: its field and its interval's end (Newton's
                        // point may lag up to the radius behind, a whole step where the seed is
                        // a step away and the radius larger).
                        field_p = r.field;
                        x = g;
                    }
                    p = r.next_seed;
                }
            }
            if BOUNDARY_POINTS_ONLY {
                s = select(s_in, s_out, spline_out);
            } else if SHADING || HERMITE {
                let fg = shown_field_grad(blocks[b], field_p);
                s = fg.x;
                let grad = world_gradient(jac, fg.yzw);
                if SHADING {
                    light = light_of(grad, d);
                }
                slope = dot(grad, d);
            } else {
                s = shown_field(blocks[b], field_p);
            }
            spline_samples += 1u;
            after_grid = false;
        }
        if HERMITE && !(abs(slope) < 3.4e38) {
            // A singular Jacobian's overflow: no slope rather than a non-finite scalar.
            slope = 0.0;
        }
        samples += 1u;
        if valid {
            if have_prev {
                let ds = length_of(x - x_prev);
                if PRE_INTEGRATED {
                    let lt = 0.5 * (light_prev + light);
                    let next = composite_segment(acc, preintegrated(s_prev, s), lt, ds);
                    if next.alpha < mp.f.y {
                        acc = next;
                    } else {
                        // The interval where the ray stops: supersampled (mp.tf.w is the
                        // feature size), so that the sub-step reaching the limit takes the rest.
                        acc = composite_interval(acc, s_prev, s, slope_prev, slope, light_prev, light, ds);
                    }
                } else {
                    acc = composite_interval(acc, s_prev, s, slope_prev, slope, light_prev, light, ds);
                }
            }
            x_prev = x;
            s_prev = s;
            light_prev = light;
            slope_prev = slope;
            have_prev = true;
        }
        if last {
            seg += 1u;
            i = 0u;
        } else {
            var next = i + 1u;
            if SKIP_EMPTY {
                // How far the sample's point may lie from g: Newton's tolerance (the frustum
                // radius is added at the brick's exit), or the voxel diagonal of a grid sample
                // from level 0 (coarser levels do not jump: their diagonal is at least twice
                // as large, and a dynamic index into the level table costs lavapipe about
                // 1.5 us a sample, more than the jump saves).
                var bound = mp.f.w;
                if !spline {
                    bound = select(3.4e38, gp.diag[0].x, use_level == 1u);
                }
                next = max(next, skip_target(g, d, span, i, bound, valid));
            }
            i = next;
        }
    }
    let flags = capped | select(MS_DONE, 0u, paused) | select(0u, MS_AFTER_GRID, after_grid);
    march_state[slot] = MarchState(
        vec4<f32>(acc.rgb, acc.alpha),
        vec4<f32>(p, s_prev),
        vec4<f32>(x_prev, select(0.0, 1.0, have_prev)),
        vec4<u32>(seg, i, samples, flags),
        vec4<u32>(spline_samples, grid_samples, level, max_level),
        vec4<f32>(light_prev, slope_prev, 0.0),
    );
    if paused {
        atomicAdd(&active_rays, 1u);
        return;
    }
    let truncated = select(STATS_TRUNCATED, 0u, seg >= n_segs || acc.alpha >= early || capped != 0u);
    let bg = view.background;
    let rest = 1.0 - acc.alpha;
    colors[pixel] = vec4<f32>(acc.rgb + rest * bg.rgb, acc.alpha + rest * bg.a);
    ray_stats[pixel] = vec4<u32>(samples, spline_samples, grid_samples, capped | (max_level << 1u) | truncated);
}
