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
    // The oriented box (intersect.rs `OrientedBox`; axis 2 = normal.xyz, axis 1 = axis 2 x
    // axis 0): centre and lo along axis 0; axis 0 and hi along it; (lo, hi) along axes 1 and 2.
    obb_centre: vec4<f32>,
    obb_axis: vec4<f32>,
    obb_extent: vec4<f32>,
}

@group(2) @binding(0) var<storage, read> patches: array<Patch>;
@group(2) @binding(1) var<storage, read> surfaces: array<SurfaceDesc>;
// Homogeneous (w x, w y, w z, w), model-local coordinates. The knots are in the model's `knots`.
@group(2) @binding(2) var<storage, read> face_coefs: array<vec4<f32>>;

// One face surface: n = (ns, nt, _, _), order = (os, ot, rational, _),
// offs = (knots s, knots t, first control point, _) into `knots` / `face_coefs`.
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

// The surface as a `SplineDesc` (same layout: n, order, offs per axis), so that the volume's
// `find_span`, `basis_d1` and domain functions serve the faces too.
fn as_spline(f: SurfaceDesc) -> SplineDesc {
    return SplineDesc(f.n, f.order, f.offs);
}

fn face_domain_lo(f: SurfaceDesc) -> vec2<f32> {
    return vec2<f32>(domain_lo(as_spline(f), 0u), domain_lo(as_spline(f), 1u));
}

fn face_domain_hi(f: SurfaceDesc) -> vec2<f32> {
    return vec2<f32>(domain_hi(as_spline(f), 0u), domain_hi(as_spline(f), 1u));
}

fn surface_eval(f: SurfaceDesc, st_in: vec2<f32>) -> SurfacePoint {
    let lo = face_domain_lo(f);
    let hi = face_domain_hi(f);
    let st = select(clamp(st_in, lo, hi), lo, st_in != st_in);
    let sd = as_spline(f);
    let ss = find_span(sd, 0u, st.x);
    let ts = find_span(sd, 1u, st.y);
    let bs = basis_d1(sd, 0u, ss, st.x);
    let bt = basis_d1(sd, 1u, ts, st.y);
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
