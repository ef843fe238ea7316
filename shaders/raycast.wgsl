// The ray-caster, direct method: the twin of crates/isovox-core/src/raycast.rs and
// intersect.rs. Two passes, one invocation per pixel each (a third level of loops around Newton
// miscompiles on lavapipe, so intersections and marching are separate kernels):
// 1. `intersect_pixels`: all ray/face intersections, refined by Newton on the exact face, sorted
//    by depth, de-duplicated per block and paired into in/out segments per block (never by face
//    orientation); written to `segments`, with the overflow and unpaired counts.
//
// Why compute over sub-patch bounds rather than rasterising a tessellation into per-pixel
// fragment lists: wgpu has no tessellation shaders, and a fixed tessellation misses pixels at
// silhouettes (the exact face reaches past its polygon), which gives unpaired hits exactly where
// accuracy matters; the conservative Bezier bounds of the sub-patches (intersect.rs) never miss a
// face, every candidate is refined on the exact spline, and the same loop runs on the CPU in f64.
// The cost is a loop over all sub-patches per pixel (a BVH or screen tiles are the optimisation).
//
// Rows are rendered in bands (`mp.isect_u.z` = first row) so long renders report progress and no
// dispatch runs long enough to trip a driver watchdog.
// 2. `march_pixels`: the segments front to back; per sample Newton from the previous sample's
//    parameter (cap, tolerance, pixel-frustum stop), rho, the transfer function, eq. 2.8
//    compositing over the real distance between approximated sample points, supersampling, early
//    termination, the out point's scalar ends a segment; the background under the result.

//#import faces

const MAX_HITS: u32 = 32u;
const MAX_SEGMENTS: u32 = 16u;

struct ViewParams {
    // model-local eye
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    // tan(fov_y / 2), aspect, width, height
    lens: vec4<f32>,
    // A, C (eq. 5.1), 2 / width, 2 / height (pixel size in clip space)
    pixel: vec4<f32>,
    background: vec4<f32>,
}

struct MarchParams {
    // step, early termination alpha, standard length, Newton tolerance (model units)
    f: vec4<f32>,
    // supersampling, Newton iterations, frustum stop (0/1), max samples per ray
    u: vec4<u32>,
    // intersection tolerance, merge tolerance, near distance, unused
    isect: vec4<f32>,
    // intersection Newton iterations, patch count, first row of this band, unused
    isect_u: vec4<u32>,
    // transfer-function table: lo, hi, entries, unused
    tf: vec4<f32>,
}

// A segment: x = lambda in, y = lambda out, z = block (f32), w unused; then uvw in, uvw out.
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
@group(1) @binding(4) var<storage, read> tf_table: array<vec4<f32>>;
// Per pixel: linear RGBA over the background.
@group(1) @binding(5) var<storage, read_write> colors: array<vec4<f32>>;
// Per pixel: samples, spline samples, grid samples, 1 if capped.
@group(1) @binding(6) var<storage, read_write> ray_stats: array<vec4<u32>>;

fn pixel_ray(px: u32, py: u32) -> vec3<f32> {
    let w = view.lens.z;
    let h = view.lens.w;
    let x = (2.0 * (f32(px) + 0.5) / w - 1.0) * view.lens.x * view.lens.y;
    let y = (1.0 - 2.0 * (f32(py) + 0.5) / h) * view.lens.x;
    return normalize(view.forward.xyz + x * view.right.xyz + y * view.up.xyz);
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

// intersect.rs `intersect_patch`: slab test, then damped, domain-clamped Newton on
// S(s, t) - (o + lambda d) = 0. Returns (lambda, s, t, 1) or w = 0 for no root in this patch.
fn intersect_patch(pa: Patch, o: vec3<f32>, d: vec3<f32>) -> vec4<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-30), d == vec3<f32>(0.0));
    let t0 = (pa.bbox_min.xyz - o) * inv;
    let t1 = (pa.bbox_max.xyz - o) * inv;
    let tmin = max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z));
    let tmax = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z));
    let near = mp.isect.z;
    if tmax < tmin || tmax < near {
        return vec4<f32>(0.0);
    }
    let f = surfaces[pa.info.x];
    let lo = face_domain_lo(f);
    let hi = face_domain_hi(f);
    var st = 0.5 * (pa.st.xy + pa.st.zw);
    var lambda = 0.5 * (max(tmin, near) + tmax);
    var e = surface_eval(f, st);
    var r = (o + lambda * d) - e.point;
    var fr = dot(r, r);
    let tol = mp.isect.x;
    for (var it = 0u; it < mp.isect_u.x; it++) {
        if sqrt(fr) <= tol {
            break;
        }
        let step = newton_step(mat3x3<f32>(e.ds, e.dt, -d), r, vec3<bool>(true));
        var t = 1.0;
        var accepted = false;
        for (var hv = 0u; hv <= 6u; hv++) {
            let stn = clamp(st + t * step.xy, lo, hi);
            let ln = lambda + t * step.z;
            let en = surface_eval(f, stn);
            let rn = (o + ln * d) - en.point;
            let fnew = dot(rn, rn);
            if fnew < fr {
                st = stn;
                lambda = ln;
                e = en;
                r = rn;
                fr = fnew;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    if !(sqrt(fr) <= tol) || lambda < near {
        return vec4<f32>(0.0);
    }
    // Inside this sub-patch's box: closed below, open above except at the face's upper end.
    let upper_s = (pa.info.w & 1u) != 0u;
    let upper_t = (pa.info.w & 2u) != 0u;
    let in_s = st.x >= pa.st.x && (st.x < pa.st.z || (upper_s && st.x <= pa.st.z));
    let in_t = st.y >= pa.st.y && (st.y < pa.st.w || (upper_t && st.y <= pa.st.w));
    if !(in_s && in_t) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(lambda, st, 1.0);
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

@compute @workgroup_size(8, 8)
fn intersect_pixels(@builtin(global_invocation_id) gid_band: vec3<u32>) {
    let gid = vec3<u32>(gid_band.x, gid_band.y + mp.isect_u.z, gid_band.z);
    let w = u32(view.lens.z);
    let h = u32(view.lens.w);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    let o = view.eye.xyz;
    let d = pixel_ray(gid.x, gid.y);
    // Hits sorted by lambda: x = lambda, y = block, z = face, w = unused; uvw beside.
    var hit_l: array<f32, 32>;
    var hit_b: array<u32, 32>;
    var hit_uvw: array<vec3<f32>, 32>;
    var n_hits = 0u;
    var overflow = 0u;
    let merge = mp.isect.y;
    for (var k = 0u; k < mp.isect_u.y; k++) {
        let pa = patches[k];
        let res = intersect_patch(pa, o, d);
        if res.w == 0.0 {
            continue;
        }
        let b = pa.info.y;
        let uvw = face_uvw(blocks[b], pa.info.z, res.yz);
        // De-duplicate: the same block's hit at the same point (an edge or corner of two faces).
        var dup = false;
        for (var q = 0u; q < n_hits; q++) {
            if hit_b[q] == b && abs(hit_l[q] - res.x) <= merge {
                dup = true;
            }
        }
        if dup {
            continue;
        }
        if n_hits >= MAX_HITS {
            overflow += 1u;
            continue;
        }
        // Insertion into depth order (ties: lower block first).
        var pos = n_hits;
        while pos > 0u && (hit_l[pos - 1u] > res.x || (hit_l[pos - 1u] == res.x && hit_b[pos - 1u] > b)) {
            hit_l[pos] = hit_l[pos - 1u];
            hit_b[pos] = hit_b[pos - 1u];
            hit_uvw[pos] = hit_uvw[pos - 1u];
            pos -= 1u;
        }
        hit_l[pos] = res.x;
        hit_b[pos] = b;
        hit_uvw[pos] = uvw;
        n_hits += 1u;
    }
    // Pair per block in depth order: each unused hit with the next unused hit of its block.
    var used: array<bool, 32>;
    var n_segs = 0u;
    var seg_overflow = 0u;
    var unpaired = 0u;
    for (var q = 0u; q < n_hits; q++) {
        if used[q] {
            continue;
        }
        used[q] = true;
        var partner = MAX_HITS;
        for (var r = q + 1u; r < n_hits; r++) {
            if !used[r] && hit_b[r] == hit_b[q] {
                partner = r;
                break;
            }
        }
        if partner == MAX_HITS {
            unpaired += 1u;
            continue;
        }
        used[partner] = true;
        if n_segs >= MAX_SEGMENTS {
            seg_overflow += 1u;
            continue;
        }
        segments[pixel * MAX_SEGMENTS + n_segs] = GpuSegment(
            vec4<f32>(hit_l[q], hit_l[partner], f32(hit_b[q]), 0.0),
            vec4<f32>(hit_uvw[q], 0.0),
            vec4<f32>(hit_uvw[partner], 0.0),
        );
        n_segs += 1u;
    }
    seg_info[pixel] = vec4<u32>(n_segs, overflow, unpaired, seg_overflow);
}

// The transfer function: the baked table with linear interpolation (a 1D texture's filtering,
// done by hand so that it needs no float-filterable feature).
fn transfer(s: f32) -> vec4<f32> {
    let n = mp.tf.z;
    let x = clamp((s - mp.tf.x) / max(mp.tf.y - mp.tf.x, 1e-30), 0.0, 1.0) * (n - 1.0);
    let i = min(u32(floor(x)), u32(n) - 2u);
    let f = x - f32(i);
    return mix(tf_table[i], tf_table[i + 1u], f);
}

struct Accum {
    rgb: vec3<f32>,
    alpha: f32,
}

// raycast.rs `Accum::add` (eq. 2.8).
fn composite(acc: Accum, c: vec4<f32>, ds: f32) -> Accum {
    let a_src = clamp(c.a, 0.0, 1.0);
    let t = pow(max(1.0 - a_src, 0.0), ds / mp.f.z);
    let w = (1.0 - acc.alpha) * (1.0 - t);
    var out: Accum;
    out.rgb = acc.rgb + w * c.rgb;
    out.alpha = acc.alpha + w;
    return out;
}

// raycast.rs `Accum::add_interval`: n + 1 linearly interpolated sub-steps.
fn composite_interval(acc_in: Accum, s0: f32, s1: f32, ds: f32) -> Accum {
    var acc = acc_in;
    let k = mp.u.x + 1u;
    let sub = ds / f32(k);
    for (var j = 1u; j <= k; j++) {
        let s = s0 + (s1 - s0) * f32(j) / f32(k);
        acc = composite(acc, transfer(s), sub);
    }
    return acc;
}

fn shown_field(b: Block, uvw: vec3<f32>) -> f32 {
    if b.field.n.w > 0u {
        return spline_eval(b.field, uvw).value.x;
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return (uvw.z - lo) / (hi - lo);
}

@compute @workgroup_size(8, 8)
fn march_pixels(@builtin(global_invocation_id) gid_band: vec3<u32>) {
    let gid = vec3<u32>(gid_band.x, gid_band.y + mp.isect_u.z, gid_band.z);
    let w = u32(view.lens.z);
    let h = u32(view.lens.w);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    let d = pixel_ray(gid.x, gid.y);
    let n_segs = seg_info[pixel].x;
    let step = mp.f.x;
    let early = mp.f.y;
    var acc: Accum;
    acc.rgb = vec3<f32>(0.0);
    acc.alpha = 0.0;
    var samples = 0u;
    var capped = 0u;
    // One flat loop over (segment, sample): `i == 0` starts a segment at its in point.
    var seg = 0u;
    var i = 0u;
    var p = vec3<f32>(0.0);
    var x_prev = vec3<f32>(0.0);
    var s_prev = 0.0;
    var b = 0u;
    var sg: GpuSegment;
    loop {
        if seg >= n_segs || acc.alpha >= early {
            break;
        }
        if samples >= mp.u.w {
            capped = 1u;
            break;
        }
        if i == 0u {
            sg = segments[pixel * MAX_SEGMENTS + seg];
            b = u32(sg.span.z);
            p = sg.uvw_in.xyz;
            x_prev = spline_eval(blocks[b].geometry, p).value;
            s_prev = shown_field(blocks[b], p);
            samples += 1u;
            i = 1u;
            continue;
        }
        let length = sg.span.y - sg.span.x;
        let along = f32(i) * step;
        let last = along >= length;
        var x: vec3<f32>;
        var s: f32;
        if last {
            x = spline_eval(blocks[b].geometry, sg.uvw_out.xyz).value;
            s = shown_field(blocks[b], sg.uvw_out.xyz);
        } else {
            let g = view.eye.xyz + (sg.span.x + along) * d;
            let frustum = select(0.0, pixel_radius(g), mp.u.z != 0u);
            let inv = invert_newton(blocks[b].geometry, g, p, mp.u.y, max(mp.f.w, frustum), 4u);
            p = inv.uvw;
            x = inv.point;
            s = shown_field(blocks[b], p);
        }
        samples += 1u;
        acc = composite_interval(acc, s_prev, s, length_of(x - x_prev));
        x_prev = x;
        s_prev = s;
        if last {
            seg += 1u;
            i = 0u;
        } else {
            i += 1u;
        }
    }
    let bg = view.background;
    let rest = 1.0 - acc.alpha;
    colors[pixel] = vec4<f32>(acc.rgb + rest * bg.rgb, acc.alpha + rest * bg.a);
    ray_stats[pixel] = vec4<u32>(samples, samples, 0u, capped);
}

fn length_of(v: vec3<f32>) -> f32 {
    return length(v);
}
