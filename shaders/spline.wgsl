// B-spline volume evaluation and Newton point inversion: the line-for-line twin of
// crates/isovox-core/src/knots.rs (`find_span`, `basis_d1`), volume.rs (`eval_derivs` with one
// derivative) and inversion.rs (`newton_step`, `invert`). Keep in sync; the GPU-vs-CPU tests in
// crates/isovox-gpu/tests hold them together.

//#import model

const MAX_ORDER: u32 = 8u;

// The largest order in the model, specialised per pipeline (`GpuModel::constants`). Every loop
// below is bounded by it and masked by the spline's own order, so after specialisation the trip
// counts are constants: the driver unrolls them and keeps the basis arrays in registers (with
// dynamic bounds lavapipe keeps them in memory and runs about 10x slower).
override SPLINE_ORDER: u32 = 8u;
// The largest order per direction of the model's geometry maps and of its fields
// (`GpuModel::constants`): the bounds of the loops of a geometry or a field evaluation. The twisted
// bar's map has orders 3x3x4 and its field 4x4x4: bounded by SPLINE_ORDER alone, the map's sum
// ran 64 masked iterations for its 36 terms.
override GEOMETRY_ORDER_U: u32 = SPLINE_ORDER;
override GEOMETRY_ORDER_V: u32 = SPLINE_ORDER;
override GEOMETRY_ORDER_W: u32 = SPLINE_ORDER;
override FIELD_ORDER_U: u32 = SPLINE_ORDER;
override FIELD_ORDER_V: u32 = SPLINE_ORDER;
override FIELD_ORDER_W: u32 = SPLINE_ORDER;

fn geometry_bounds() -> vec3<u32> {
    return vec3<u32>(GEOMETRY_ORDER_U, GEOMETRY_ORDER_V, GEOMETRY_ORDER_W);
}

fn field_bounds() -> vec3<u32> {
    return vec3<u32>(FIELD_ORDER_U, FIELD_ORDER_V, FIELD_ORDER_W);
}

// Status codes of `Inversion.status`; keep in sync with `InversionStatus` (inversion.rs).
const INV_INSIDE: u32 = 0u;
const INV_OUTSIDE: u32 = 1u;
const INV_NOT_CONVERGED: u32 = 2u;

// Hadamard ratio under which J counts as singular (inversion.rs SINGULAR_RATIO, scaled for f32).
const SINGULAR_RATIO: f32 = 1e-6;

fn knot(s: SplineDesc, axis: u32, i: u32) -> f32 {
    return knots[s.offs[axis] + i];
}

fn domain_lo(s: SplineDesc, axis: u32) -> f32 {
    return knot(s, axis, s.order[axis] - 1u);
}

fn domain_hi(s: SplineDesc, axis: u32) -> f32 {
    return knot(s, axis, s.n[axis]);
}

fn clamp_param(s: SplineDesc, uvw: vec3<f32>) -> vec3<f32> {
    let lo = vec3<f32>(domain_lo(s, 0u), domain_lo(s, 1u), domain_lo(s, 2u));
    let hi = vec3<f32>(domain_hi(s, 0u), domain_hi(s, 1u), domain_hi(s, 2u));
    // NaN fails both comparisons in max/min on some backends: map it to lo explicitly.
    return select(clamp(uvw, lo, hi), lo, uvw != uvw);
}

// Right-continuous span; the upper end gives the last non-empty span. `t` is in the domain.
fn find_span(s: SplineDesc, axis: u32, t: f32) -> u32 {
    let p = s.order[axis] - 1u;
    let n = s.n[axis];
    if t >= knot(s, axis, n) {
        var sp = n - 1u;
        while sp > p && knot(s, axis, sp) >= knot(s, axis, sp + 1u) {
            sp -= 1u;
        }
        return sp;
    }
    var lo = p;
    var hi = n;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if t < knot(s, axis, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return lo;
}

struct Basis {
    n: array<f32, 8>,
    dn: array<f32, 8>,
}

// Values and first derivatives of the non-zero basis functions (knots.rs `basis_d1`): the
// in-place Cox-de Boor triangle, keeping the degree p-1 values for the derivative.
// `bound`: a constant at every call site (an override), at least the order.
fn basis_d1(s: SplineDesc, axis: u32, span: u32, t: f32, bound: u32) -> Basis {
    let p = s.order[axis] - 1u;
    var b: Basis;
    var nm1: array<f32, 8>;
    var left: array<f32, 8>;
    var right: array<f32, 8>;
    b.n[0] = 1.0;
    for (var j = 1u; j < bound; j++) {
        if j <= p {
            if j == p {
                nm1 = b.n;
            }
            left[j] = t - knot(s, axis, span + 1u - j);
            right[j] = knot(s, axis, span + j) - t;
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
        for (var r = 0u; r < bound; r++) {
            if r <= p {
                var d = 0.0;
                if r >= 1u {
                    d += nm1[r - 1u] / (knot(s, axis, span + r) - knot(s, axis, span + r - p));
                }
                if r < p {
                    d -= nm1[r] / (knot(s, axis, span + r + 1u) - knot(s, axis, span + r + 1u - p));
                }
                b.dn[r] = d * f32(p);
            }
        }
    }
    return b;
}

// Value and first partial derivatives of a spline (Euclidean, quotient rule for rational ones).
struct SplinePoint {
    value: vec3<f32>,
    du: vec3<f32>,
    dv: vec3<f32>,
    dw: vec3<f32>,
}

// volume.rs `eval_derivs(uvw, 1)`: clamp, spans, basis, homogeneous sums, quotient rule. `bounds`:
// constants at every call site (`geometry_bounds`, `field_bounds`), at least the orders, so the
// driver unrolls every loop.
fn spline_eval(s: SplineDesc, uvw_in: vec3<f32>, bounds: vec3<u32>) -> SplinePoint {
    let uvw = clamp_param(s, uvw_in);
    let su = find_span(s, 0u, uvw.x);
    let sv = find_span(s, 1u, uvw.y);
    let sw = find_span(s, 2u, uvw.z);
    let bu = basis_d1(s, 0u, su, uvw.x, bounds.x);
    let bv = basis_d1(s, 1u, sv, uvw.y, bounds.y);
    let bw = basis_d1(s, 2u, sw, uvw.z, bounds.z);
    let ou = s.order.x;
    let ov = s.order.y;
    let ow = s.order.z;
    var a0 = vec4<f32>(0.0);
    var au = vec4<f32>(0.0);
    var av = vec4<f32>(0.0);
    var aw = vec4<f32>(0.0);
    for (var c = 0u; c < bounds.z; c++) {
        if c < ow {
            let k = sw + c + 1u - ow;
            for (var bb = 0u; bb < bounds.y; bb++) {
                if bb < ov {
                    let j = sv + bb + 1u - ov;
                    let nvw = bv.n[bb] * bw.n[c];
                    let dvw = bv.dn[bb] * bw.n[c];
                    let vdw = bv.n[bb] * bw.dn[c];
                    let row = s.offs.w + s.n.x * (j + s.n.y * k) + su + 1u - ou;
                    for (var aa = 0u; aa < bounds.x; aa++) {
                        if aa < ou {
                            let h = coefs[row + aa];
                            a0 += (bu.n[aa] * nvw) * h;
                            au += (bu.dn[aa] * nvw) * h;
                            av += (bu.n[aa] * dvw) * h;
                            aw += (bu.n[aa] * vdw) * h;
                        }
                    }
                }
            }
        }
    }
    var out: SplinePoint;
    // w > 0 (weights are positive); the select only keeps a zero out of the division.
    let inv_w = 1.0 / select(1.0, a0.w, a0.w != 0.0);
    out.value = a0.xyz * inv_w;
    out.du = (au.xyz - au.w * out.value) * inv_w;
    out.dv = (av.xyz - av.w * out.value) * inv_w;
    out.dw = (aw.xyz - aw.w * out.value) * inv_w;
    return out;
}

// inversion.rs `newton_step`: exact solve where J is regular and all coordinates are free,
// else the Levenberg-Marquardt least-squares step of the free columns.
fn newton_step(j: mat3x3<f32>, r: vec3<f32>, free: vec3<bool>) -> vec3<f32> {
    if all(free) {
        let det = determinant(j);
        let hadamard = length(j[0]) * length(j[1]) * length(j[2]);
        if abs(det) > SINGULAR_RATIO * hadamard {
            // Cramer's rule via the adjugate: J^-1 = adj(J) / det.
            let step = inverse3(j, det) * r;
            if all(step == step) {
                return step;
            }
        }
    }
    let mask = select(vec3<f32>(0.0), vec3<f32>(1.0), free);
    let jm = mat3x3<f32>(j[0] * mask.x, j[1] * mask.y, j[2] * mask.z);
    let jt = transpose(jm);
    var a = jt * jm;
    let g = jt * r;
    let tr = a[0][0] + a[1][1] + a[2][2];
    let lambda = 1e-6 * tr + 1e-30;
    // Frozen coordinates become identity rows (no dynamic matrix indexing: lavapipe-safe).
    let diag = select(vec3<f32>(1.0), vec3<f32>(a[0][0], a[1][1], a[2][2]) + lambda, free);
    a[0][0] = diag.x;
    a[1][1] = diag.y;
    a[2][2] = diag.z;
    let det = determinant(a);
    if !(det > 0.0) {
        return vec3<f32>(0.0);
    }
    let step = inverse3(a, det) * g;
    return select(vec3<f32>(0.0), step * mask, all(step == step));
}

fn inverse3(m: mat3x3<f32>, det: f32) -> mat3x3<f32> {
    let c0 = cross(m[1], m[2]);
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    // Never divide by zero, not even speculatively: lavapipe compiles with no-NaN fast math, so
    // an Inf/NaN that a branch would discard can still leak into the result.
    return transpose(mat3x3<f32>(c0, c1, c2)) * (1.0 / select(1.0, det, det != 0.0));
}

struct Inversion {
    uvw: vec3<f32>,
    point: vec3<f32>,
    // the Jacobian at uvw (columns d/du, d/dv, d/dw)
    jac: mat3x3<f32>,
    distance: f32,
    iterations: u32,
    status: u32,
}

// inversion.rs `invert`: clamped, frozen-coordinate, damped Newton with an iteration cap, its
// result verified by the residual. Written as one loop with a single evaluation site (a trial
// point is either accepted, giving the next Newton step, or halved), which keeps the inlined
// code and its private memory small.
fn invert_newton(s: SplineDesc, x: vec3<f32>, seed: vec3<f32>, max_iters: u32, tol: f32, max_halvings: u32) -> Inversion {
    let lo = vec3<f32>(domain_lo(s, 0u), domain_lo(s, 1u), domain_lo(s, 2u));
    let hi = vec3<f32>(domain_hi(s, 0u), domain_hi(s, 1u), domain_hi(s, 2u));
    var u = clamp_param(s, seed);
    var f = 3.4e38;
    var step = vec3<f32>(0.0);
    var t = 0.0;
    var halvings = 0u;
    var iterations = 0u;
    var stalled = false;
    var point = vec3<f32>(0.0);
    var jac_u = mat3x3<f32>();
    loop {
        let cand = clamp_param(s, u + t * step);
        let e = spline_eval(s, cand, geometry_bounds());
        let rc = x - e.value;
        let fc = dot(rc, rc);
        if fc < f {
            u = cand;
            point = e.value;
            jac_u = mat3x3<f32>(e.du, e.dv, e.dw);
            f = fc;
            if sqrt(f) <= tol || iterations >= max_iters {
                break;
            }
            iterations += 1u;
            let jac = mat3x3<f32>(e.du, e.dv, e.dw);
            var free = vec3<bool>(true);
            step = newton_step(jac, rc, free);
            for (var sweep = 0u; sweep < 3u; sweep++) {
                let at_lo = (u <= lo) & (step < vec3<f32>(0.0));
                let at_hi = (u >= hi) & (step > vec3<f32>(0.0));
                let freeze = free & (at_lo | at_hi);
                if !any(freeze) {
                    break;
                }
                free = free & !freeze;
                step = newton_step(jac, rc, free);
            }
            t = 1.0;
            halvings = 0u;
        } else {
            halvings += 1u;
            if halvings > max_halvings {
                stalled = true;
                break;
            }
            t *= 0.5;
        }
    }
    var out: Inversion;
    out.uvw = u;
    out.point = point;
    out.jac = jac_u;
    out.distance = sqrt(f);
    out.iterations = iterations;
    out.status = select(select(INV_NOT_CONVERGED, INV_OUTSIDE, stalled), INV_INSIDE, out.distance <= tol);
    return out;
}

// inversion.rs `refine`: one more Newton step from a converged inversion of x with the Jacobian
// Newton already has (no evaluation of phi): the parameter of x, and of x + ahead (the next
// sample's seed), both clamped to the domain.
struct Refined {
    field: vec3<f32>,
    next_seed: vec3<f32>,
}

fn refine_parameter(s: SplineDesc, x: vec3<f32>, ahead: vec3<f32>, inv: Inversion) -> Refined {
    let all_free = vec3<bool>(true);
    let d = newton_step(inv.jac, x - inv.point, all_free);
    let a = d + newton_step(inv.jac, ahead, all_free);
    return Refined(clamp_param(s, inv.uvw + d), clamp_param(s, inv.uvw + a));
}

// voxel.rs `shown_field`: the field a block shows at uvw: its field, or the parameter w
// normalised to its domain (the voxelizer and the ray-caster alike).
fn shown_field(b: Block, uvw: vec3<f32>) -> f32 {
    if b.field.n.w > 0u {
        return spline_eval(b.field, uvw, field_bounds()).value.x;
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return (uvw.z - lo) / (hi - lo);
}

// voxel.rs `shown_field_gradient`: the shown field and its parameter gradient (yzw).
fn shown_field_grad(b: Block, uvw: vec3<f32>) -> vec4<f32> {
    if b.field.n.w > 0u {
        let e = spline_eval(b.field, uvw, field_bounds());
        return vec4<f32>(e.value.x, e.du.x, e.dv.x, e.dw.x);
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return vec4<f32>((uvw.z - lo) / (hi - lo), 0.0, 0.0, 1.0 / (hi - lo));
}
