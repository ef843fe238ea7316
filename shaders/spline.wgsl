// Spline volume evaluation (the Bezier form) and Newton point inversion: the line-for-line twin
// of crates/isovox-core/src/bezier.rs (`bernstein`, `BezierVolume::find_element`,
// `BezierVolume::eval_d1`) and inversion.rs (`newton_step`, `invert`). The
// GPU-vs-CPU tests in crates/isovox-gpu/tests hold them together, and
// crates/isovox-core/tests/volume.rs holds the Bezier form to the B-spline.

//#import model

const MAX_ORDER: u32 = 8u;

// The orders per direction that every geometry map and every field is elevated to in the packed
// Bezier form (`PackedModel::geometry_order`, `field_order`, passed by `GpuModel::constants`):
// the trip counts of the evaluation loops. As constants after specialisation they let the driver
// unroll every loop and keep the bases in registers (with dynamic bounds lavapipe keeps them in
// memory and runs far slower), and no term is masked.
override GEOMETRY_ORDER_U: u32 = 4u;
override GEOMETRY_ORDER_V: u32 = 4u;
override GEOMETRY_ORDER_W: u32 = 4u;
override FIELD_ORDER_U: u32 = 4u;
override FIELD_ORDER_V: u32 = 4u;
override FIELD_ORDER_W: u32 = 4u;
// The derived field the model shows (derived.rs `DerivedField::kernel_id`; 0: its field), a
// model constant beside the orders; shown_field (derived.wgsl) reads it.
override DERIVED: u32 = 0u;

fn geometry_orders() -> vec3<u32> {
    return vec3<u32>(GEOMETRY_ORDER_U, GEOMETRY_ORDER_V, GEOMETRY_ORDER_W);
}

fn field_orders() -> vec3<u32> {
    return vec3<u32>(FIELD_ORDER_U, FIELD_ORDER_V, FIELD_ORDER_W);
}

// Status codes of `Inversion.status`: `InversionStatus` (inversion.rs).
const INV_INSIDE: u32 = 0u;
const INV_OUTSIDE: u32 = 1u;
const INV_NOT_CONVERGED: u32 = 2u;

// inversion.rs `STATIONARY_RATIO`.
const STATIONARY_RATIO: f32 = 1e-3;

// Hadamard ratio under which J counts as singular (inversion.rs SINGULAR_RATIO, scaled for f32).
const SINGULAR_RATIO: f32 = 1e-6;

// Breakpoint i (0 ..= n) of a spline along an axis.
fn breakpoint(s: SplineDesc, axis: u32, i: u32) -> f32 {
    return knots[s.offs[axis] + i];
}

fn domain_lo(s: SplineDesc, axis: u32) -> f32 {
    return breakpoint(s, axis, 0u);
}

fn domain_hi(s: SplineDesc, axis: u32) -> f32 {
    return breakpoint(s, axis, s.n[axis]);
}

fn clamp_param(s: SplineDesc, uvw: vec3<f32>) -> vec3<f32> {
    let lo = vec3<f32>(domain_lo(s, 0u), domain_lo(s, 1u), domain_lo(s, 2u));
    let hi = vec3<f32>(domain_hi(s, 0u), domain_hi(s, 1u), domain_hi(s, 2u));
    // NaN fails both comparisons in max/min on some backends: map it to lo explicitly.
    return select(clamp(uvw, lo, hi), lo, uvw != uvw);
}

// bezier.rs `BezierVolume::find_element`: the element of t (in the domain) along an axis,
// right-continuous, the upper end in the last element.
fn find_element(s: SplineDesc, axis: u32, t: f32) -> u32 {
    var lo = 0u;
    var hi = s.n[axis];
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if t < breakpoint(s, axis, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return lo;
}

struct Bernstein {
    b: array<f32, 8>,
    db: array<f32, 8>,
}

// bezier.rs `bernstein`: the basis of one degree less by the triangle, then the last level and
// its derivative. `order`: a constant at every call site (an override), so the compiler unrolls
// every loop and the arrays stay in registers.
fn bernstein(u: f32, order: u32) -> Bernstein {
    let v = 1.0 - u;
    var c: array<f32, 8>;
    c[0] = 1.0;
    for (var r = 1u; r + 1u < order; r++) {
        var prev = 0.0;
        for (var i = 0u; i < order; i++) {
            if i <= r {
                let cur = c[i];
                c[i] = v * cur + u * prev;
                prev = cur;
            }
        }
    }
    var out: Bernstein;
    if order <= 1u {
        out.b[0] = 1.0;
        return out;
    }
    let p = f32(order - 1u);
    for (var i = 0u; i < order; i++) {
        let lo = select(0.0, c[max(i, 1u) - 1u], i > 0u);
        let hi = select(0.0, c[i], i + 1u < order);
        out.b[i] = v * hi + u * lo;
        out.db[i] = p * (lo - hi);
    }
    return out;
}

// One direction of an evaluation: the element of t and the Bernstein basis at its local
// coordinate, derivatives scaled to the spline's parameter.
struct AxisBasis {
    element: u32,
    basis: Bernstein,
}

fn axis_basis(s: SplineDesc, axis: u32, t: f32, order: u32) -> AxisBasis {
    let e = find_element(s, axis, t);
    let lo = breakpoint(s, axis, e);
    let inv_len = 1.0 / (breakpoint(s, axis, e + 1u) - lo);
    var out = AxisBasis(e, bernstein(clamp((t - lo) * inv_len, 0.0, 1.0), order));
    for (var i = 0u; i < order; i++) {
        out.basis.db[i] *= inv_len;
    }
    return out;
}

// Value and first partial derivatives of a spline (Euclidean, quotient rule for rational ones).
struct SplinePoint {
    value: vec3<f32>,
    du: vec3<f32>,
    dv: vec3<f32>,
    dw: vec3<f32>,
}

// bezier.rs `BezierVolume::eval_d1`: clamp, elements, bases, the homogeneous sum row by row, the
// quotient rule. `order`: the orders the spline's role is packed at (`geometry_orders`,
// `field_orders`), constants at every call site. The control values are texel fetches
// (model.wgsl `coef`), read where they are used: with texel fetches a copy of the element's
// values in private memory costs more than it saves.
fn spline_eval(s: SplineDesc, uvw_in: vec3<f32>, order: vec3<u32>) -> SplinePoint {
    let uvw = clamp_param(s, uvw_in);
    let eu = axis_basis(s, 0u, uvw.x, order.x);
    let ev = axis_basis(s, 1u, uvw.y, order.y);
    let ew = axis_basis(s, 2u, uvw.z, order.z);
    let bu = eu.basis;
    let bv = ev.basis;
    let bw = ew.basis;
    let first = s.offs.w
        + (eu.element + s.n.x * (ev.element + s.n.y * ew.element)) * (order.x * order.y * order.z);
    var a0 = vec4<f32>(0.0);
    var au = vec4<f32>(0.0);
    var av = vec4<f32>(0.0);
    var aw = vec4<f32>(0.0);
    for (var c = 0u; c < order.z; c++) {
        var p0 = vec4<f32>(0.0);
        var pu = vec4<f32>(0.0);
        var pv = vec4<f32>(0.0);
        for (var b = 0u; b < order.y; b++) {
            var r0 = vec4<f32>(0.0);
            var ru = vec4<f32>(0.0);
            let row = order.x * (b + order.y * c);
            for (var a = 0u; a < order.x; a++) {
                let h = coef(first + row + a);
                r0 += bu.b[a] * h;
                ru += bu.db[a] * h;
            }
            p0 += bv.b[b] * r0;
            pu += bv.b[b] * ru;
            pv += bv.db[b] * r0;
        }
        a0 += bw.b[c] * p0;
        au += bw.b[c] * pu;
        av += bw.b[c] * pv;
        aw += bw.db[c] * p0;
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
        let e = spline_eval(s, cand, geometry_orders());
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
            // inversion.rs `stop_at_stationary`: a step that would move phi by at most tol and at
            // most STATIONARY_RATIO of the residual ends a run that has not converged, as outside.
            if length(jac * step) <= min(tol, STATIONARY_RATIO * length(rc)) {
                stalled = true;
                break;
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
