// Boundary faces of the blocks as exact spline surfaces, and their sub-patch bounds: the
// ray-caster's first pass. Twin of crates/isovox-core/src/intersect.rs and volume.rs
// (`SplineSurface::eval`). Keep in sync with `GpuSurface` / `GpuPatch` in gpu_types.rs.

//#import spline

// A sub-patch of a face: a conservative bound (from its Bezier control points) and its (s, t)
// box. info = (surface index, block, face 0..5, 1 if the box is closed at the face's upper s/t
// end: bit 0 for s, bit 1 for t).
struct Patch {
    bbox_min: vec4<f32>,
    bbox_max: vec4<f32>,
    st: vec4<f32>,
    info: vec4<u32>,
    // xyz = unit normal at the centre, w = sin(cone + margin) (2: always nearly tangent)
    normal: vec4<f32>,
}

@group(2) @binding(0) var<storage, read> patches: array<Patch>;
@group(2) @binding(1) var<storage, read> surfaces: array<SurfaceDesc>;
@group(2) @binding(2) var<storage, read> face_knots: array<f32>;
// Homogeneous (w x, w y, w z, w), model-local coordinates.
@group(2) @binding(3) var<storage, read> face_coefs: array<vec4<f32>>;

// One face surface: n = (ns, nt, _, _), order = (os, ot, rational, _),
// offs = (knots s, knots t, first control point, _) into `face_knots` / `face_coefs`.
struct SurfaceDesc {
    n: vec4<u32>,
    order: vec4<u32>,
    offs: vec4<u32>,
}

struct SurfacePoint {
    point: vec3<f32>,
    ds: vec3<f32>,
    dt: vec3<f32>,
}

fn face_knot(f: SurfaceDesc, axis: u32, i: u32) -> f32 {
    return face_knots[f.offs[axis] + i];
}

fn face_span(f: SurfaceDesc, axis: u32, t: f32) -> u32 {
    let p = f.order[axis] - 1u;
    let n = f.n[axis];
    if t >= face_knot(f, axis, n) {
        var sp = n - 1u;
        while sp > p && face_knot(f, axis, sp) >= face_knot(f, axis, sp + 1u) {
            sp -= 1u;
        }
        return sp;
    }
    var lo = p;
    var hi = n;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if t < face_knot(f, axis, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return lo;
}

// `basis_d1` on a face's knot vector (same recurrence).
fn face_basis(f: SurfaceDesc, axis: u32, span: u32, t: f32) -> Basis {
    let p = f.order[axis] - 1u;
    var b: Basis;
    var nm1: array<f32, 8>;
    var left: array<f32, 8>;
    var right: array<f32, 8>;
    b.n[0] = 1.0;
    for (var j = 1u; j < SPLINE_ORDER; j++) {
        if j <= p {
            if j == p {
                nm1 = b.n;
            }
            left[j] = t - face_knot(f, axis, span + 1u - j);
            right[j] = face_knot(f, axis, span + j) - t;
            var saved = 0.0;
            for (var r = 0u; r < j; r++) {
                let temp = b.n[r] / (right[r + 1u] + left[j - r]);
                b.n[r] = saved + right[r + 1u] * temp;
                saved = left[j - r] * temp;
            }
            b.n[j] = saved;
        }
    }
    if p > 0u {
        for (var r = 0u; r < SPLINE_ORDER; r++) {
            if r <= p {
                var d = 0.0;
                if r >= 1u {
                    d += nm1[r - 1u] / (face_knot(f, axis, span + r) - face_knot(f, axis, span + r - p));
                }
                if r < p {
                    d -= nm1[r] / (face_knot(f, axis, span + r + 1u) - face_knot(f, axis, span + r + 1u - p));
                }
                b.dn[r] = d * f32(p);
            }
        }
    }
    return b;
}

fn face_domain_lo(f: SurfaceDesc) -> vec2<f32> {
    return vec2<f32>(face_knot(f, 0u, f.order.x - 1u), face_knot(f, 1u, f.order.y - 1u));
}

fn face_domain_hi(f: SurfaceDesc) -> vec2<f32> {
    return vec2<f32>(face_knot(f, 0u, f.n.x), face_knot(f, 1u, f.n.y));
}

fn surface_eval(f: SurfaceDesc, st_in: vec2<f32>) -> SurfacePoint {
    let lo = face_domain_lo(f);
    let hi = face_domain_hi(f);
    let st = select(clamp(st_in, lo, hi), lo, st_in != st_in);
    let ss = face_span(f, 0u, st.x);
    let ts = face_span(f, 1u, st.y);
    let bs = face_basis(f, 0u, ss, st.x);
    let bt = face_basis(f, 1u, ts, st.y);
    let os = f.order.x;
    let ot = f.order.y;
    var a0 = vec4<f32>(0.0);
    var as_ = vec4<f32>(0.0);
    var at = vec4<f32>(0.0);
    for (var bb = 0u; bb < SPLINE_ORDER; bb++) {
        if bb < ot {
            let row = f.offs.z + f.n.x * (ts + bb + 1u - ot) + ss + 1u - os;
            for (var aa = 0u; aa < SPLINE_ORDER; aa++) {
                if aa < os {
                    let h = face_coefs[row + aa];
                    a0 += (bs.n[aa] * bt.n[bb]) * h;
                    as_ += (bs.dn[aa] * bt.n[bb]) * h;
                    at += (bs.n[aa] * bt.dn[bb]) * h;
                }
            }
        }
    }
    let inv_w = 1.0 / select(1.0, a0.w, a0.w != 0.0);
    var out: SurfacePoint;
    out.point = a0.xyz * inv_w;
    out.ds = (as_.xyz - as_.w * out.point) * inv_w;
    out.dt = (at.xyz - at.w * out.point) * inv_w;
    return out;
}
