// Isosurfaces and slices between two samples of a segment: raycast/surfaces.rs line for line
// (crossing tests, the refinement's next move, the first slice ahead, the surfaces' colour). The
// march (march.wgsl) takes each probe the refinement asks for as a turn of its loop.

//#import spline
//#import raycast
//#import shading
//#import composite

// Isosurfaces and slices in use (surfaces.rs `Surfaces`): 0 and 0 remove all their code.
override ISOSURFACES: u32 = 0u;
override SLICES: u32 = 0u;
// With surfaces: the transfer function is transparent everywhere, so the volume composites
// nothing and its sub-steps are left out (march.rs `Compositor::interval`).
override TRANSPARENT_VOLUME: bool = false;

// surfaces.rs `Probe`: a point of the ray as the refinement knows it.
struct Probe {
    x: vec3<f32>,
    t: f32,
    grad: vec3<f32>,
    s: f32,
    param: vec3<f32>,
    slope: f32,
    light: vec2<f32>,
    block: u32,
    level: u32,
}

// surfaces.rs `Step`: the kind (STEP_*), the isosurface, the ray distance.
struct Step {
    kind: u32,
    iso: u32,
    t: f32,
}

// surfaces.rs `MAX_PROBES`: probes per interval.
const MAX_PROBES: u32 = 32u;

const STEP_VOLUME: u32 = 0u;
const STEP_SURFACE: u32 = 1u;
const STEP_PROBE: u32 = 2u;

// surfaces.rs `crossing`.
fn crossing(v: f32, sa: f32, sb: f32) -> bool {
    let da = sa - v;
    let db = sb - v;
    return da != 0.0 && da * db <= 0.0;
}

// surfaces.rs `turns_towards`.
fn turns_towards(v: f32, a: Probe, b: Probe) -> bool {
    let sigma = sign(a.s - v);
    let m = max(abs(a.slope), abs(b.slope));
    return a.s != v && sigma * a.slope < 0.0 && sigma * b.slope > 0.0
        && abs(a.s - v) + abs(b.s - v) <= m * (b.t - a.t);
}

// surfaces.rs `surface_tolerance`.
fn surface_tolerance(radius: f32, lambda: f32) -> f32 {
    return max(1e-3 * radius, 2e-6 * abs(lambda));
}

// surfaces.rs `element_field_bounds`: the range of the shown field's Bezier control values on
// the element of block `b` holding `uvw`.
fn element_field_bounds(b: u32, uvw_in: vec3<f32>) -> vec2<f32> {
    if DERIVED != 0u {
        // No control values bound a derived field.
        return vec2<f32>(-3.4e38, 3.4e38);
    }
    let blk = blocks[b];
    if blk.field.n.w == 0u {
        let s = blk.geometry;
        let lo = domain_lo(s, 2u);
        let hi = domain_hi(s, 2u);
        let e = find_element(s, 2u, clamp(uvw_in.z, lo, hi));
        return (vec2<f32>(breakpoint(s, 2u, e), breakpoint(s, 2u, e + 1u)) - lo) / (hi - lo);
    }
    let s = blk.field;
    let uvw = clamp_param(s, uvw_in);
    let o = field_orders();
    let e = vec3<u32>(find_element(s, 0u, uvw.x), find_element(s, 1u, uvw.y), find_element(s, 2u, uvw.z));
    let per = o.x * o.y * o.z;
    let first = s.offs.w + (e.x + s.n.x * (e.y + s.n.y * e.z)) * per;
    var r = vec2<f32>(3.4e38, -3.4e38);
    for (var k = 0u; k < per; k++) {
        let h = coef(first + k);
        let v = h.x / h.w;
        r = vec2<f32>(min(r.x, v), max(r.y, v));
    }
    return r;
}

// march.rs `Compositor::may_hold`: the element's bounds at a spline probe; a grid probe has none.
fn probe_field_bounds(p: Probe) -> vec2<f32> {
    if p.level > 0u {
        return vec2<f32>(-3.4e38, 3.4e38);
    }
    return element_field_bounds(p.block, p.param);
}

// march.rs `Compositor::may_hold`.
fn may_hold(v: f32, ba: vec2<f32>, bb: vec2<f32>) -> bool {
    return (v >= ba.x && v <= ba.y) || (v >= bb.x && v <= bb.y);
}

// surfaces.rs `decide`: the next move of the refinement between `a` and `b`.
fn decide(a: Probe, b: Probe, tol: f32) -> Step {
    let w = b.t - a.t;
    var k = MAX_ISOSURFACES;
    var t_lin = 0.0;
    for (var j = 0u; j < ISOSURFACES; j++) {
        let v = view.isosurfaces[j].value;
        if crossing(v, a.s, b.s) {
            let t = a.t + (v - a.s) / (b.s - a.s) * w;
            if k == MAX_ISOSURFACES || t < t_lin {
                k = j;
                t_lin = t;
            }
        }
    }
    if k < MAX_ISOSURFACES {
        let v = view.isosurfaces[k].value;
        if w <= tol {
            return Step(STEP_SURFACE, k, t_lin);
        }
        let ta = a.t - (a.s - v) / a.slope;
        if abs(a.s - v) <= abs(a.slope) * tol && ta >= a.t && ta <= b.t {
            return Step(STEP_SURFACE, k, ta);
        }
        let tb = b.t - (b.s - v) / b.slope;
        if abs(b.s - v) <= abs(b.slope) * tol && tb >= a.t && tb <= b.t {
            return Step(STEP_SURFACE, k, tb);
        }
        let t = select(tb, ta, abs(a.s - v) <= abs(b.s - v));
        let inside = t > a.t && t < b.t;
        // Half the tolerance off the ends (w > tol): each probe shrinks the bracket.
        return Step(STEP_PROBE, k, select(a.t + 0.5 * w, clamp(t, a.t + 0.5 * tol, b.t - 0.5 * tol), inside));
    }
    if w > tol {
        var turning = false;
        for (var j = 0u; j < ISOSURFACES; j++) {
            turning = turning || turns_towards(view.isosurfaces[j].value, a, b);
        }
        if turning {
            // One site of the bounds' loop over an element's control values, for both ends.
            var ba = vec2<f32>(0.0);
            var bb = vec2<f32>(0.0);
            for (var k = 0u; k < 2u; k++) {
                var p = a;
                if k == 1u {
                    p = b;
                }
                let r = probe_field_bounds(p);
                ba = select(ba, r, k == 0u);
                bb = select(bb, r, k == 1u);
            }
            for (var j = 0u; j < ISOSURFACES; j++) {
                let v = view.isosurfaces[j].value;
                if turns_towards(v, a, b) && may_hold(v, ba, bb) {
                    return Step(STEP_PROBE, j, a.t + 0.5 * w);
                }
            }
        }
    }
    return Step(STEP_VOLUME, 0u, 0.0);
}

// surfaces.rs `slice_ahead`: the first slice the ray meets with lambda in (l0, l1] ([l0, l1]
// where `closed`), both ends with the hits' slack `tol`, as (lambda, k); k = MAX_SLICES for
// none.
fn slice_ahead(o: vec3<f32>, d: vec3<f32>, l0: f32, l1: f32, closed: bool, tol: f32) -> vec2<f32> {
    let eps = max(tol, 2e-6 * abs(l1));
    var best = vec2<f32>(0.0, f32(MAX_SLICES));
    for (var k = 0u; k < SLICES; k++) {
        let pl = view.slices[k];
        let den = dot(pl.normal, d);
        let l = (pl.offset - dot(pl.normal, o)) / select(1.0, den, den != 0.0);
        let after = select(l > l0, l >= l0 - eps, closed);
        if den != 0.0 && after && l <= l1 + eps && (best.y == f32(MAX_SLICES) || l < best.x) {
            best = vec2<f32>(l, f32(k));
        }
    }
    return best;
}

// surfaces.rs `surface_color`: the lit colour of a surface of colour `rgb` with normal `n`.
fn surface_color(rgb: vec3<f32>, n: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    let lt = light_of(n, d);
    return clamp(rgb * lt.x + lt.y, vec3<f32>(0.0), vec3<f32>(1.0));
}

// surfaces.rs `surface_point`: isosurface value `v` at `t` between `a` and `b`.
fn surface_point(a: Probe, b: Probe, t: f32, v: f32) -> Probe {
    let w = b.t - a.t;
    let f = select(0.0, clamp((t - a.t) / w, 0.0, 1.0), w > 0.0);
    var e = b;
    if f < 0.5 {
        e = a;
    }
    e.t = t;
    e.x = a.x + f * (b.x - a.x);
    e.s = v;
    return e;
}

// surfaces.rs `volume_point`: the interval from `a` to `c` at `t` as the volume sees it.
fn volume_point(a: Probe, c: Probe, t: f32) -> Probe {
    let w = c.t - a.t;
    let f = select(0.0, clamp((t - a.t) / w, 0.0, 1.0), w > 0.0);
    var e = a;
    e.t = t;
    e.x = a.x + f * (c.x - a.x);
    e.s = a.s + f * (c.s - a.s);
    e.slope = a.slope + f * (c.slope - a.slope);
    e.light = a.light + f * (c.light - a.light);
    return e;
}

// The colour isosurface `k` is drawn in: its own, or the transfer function's at its value.
fn isosurface_rgb(k: u32) -> vec3<f32> {
    let iso = view.isosurfaces[k];
    return select(iso.color.rgb, transfer(iso.value).rgb, iso.from_tf != 0.0);
}
