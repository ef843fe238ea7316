// Front-to-back emission-absorption compositing (eq. 2.8) through the transfer function, with
// supersampling sub-steps between samples.

//#import raycast
//#import interpolation
//#import shading

// The transfer function: the baked table with linear interpolation (a 1D texture's filtering,
// done by hand so that it needs no float-filterable feature).
fn transfer(s: f32) -> vec4<f32> {
    let n = mp.tf_entries;
    let x = clamp((s - mp.tf_lo) / max(mp.tf_hi - mp.tf_lo, 1e-30), 0.0, 1.0) * (n - 1.0);
    let i = min(u32(floor(x)), u32(n) - 2u);
    let f = x - f32(i);
    return mix(textureLoad(tf_texels, i, 0), textureLoad(tf_texels, i + 1u, 0), f);
}

struct Accum {
    rgb: vec3<f32>,
    alpha: f32,
}

// raycast.rs `Accum::add` (eq. 2.8), with early termination at mp.early_alpha: the sample that
// carries the opacity there takes all the transparency left.
fn composite(acc: Accum, c: vec4<f32>, ds: f32) -> Accum {
    let a_src = clamp(c.a, 0.0, 1.0);
    let t = pow(max(1.0 - a_src, 0.0), ds / mp.standard_length);
    var w = (1.0 - acc.alpha) * (1.0 - t);
    var out: Accum;
    if acc.alpha + w >= mp.early_alpha {
        w = 1.0 - acc.alpha;
        out.alpha = 1.0;
    } else {
        out.alpha = acc.alpha + w;
    }
    out.rgb = acc.rgb + w * c.rgb;
    return out;
}

// composite.rs `Accum::add_surface`: a surface of lit colour `rgb` and opacity `opacity` over the
// ray so far; one that carries the opacity to mp.early_alpha ends the ray as a sample does.
fn composite_surface(acc: Accum, rgb: vec3<f32>, opacity: f32) -> Accum {
    var w = (1.0 - acc.alpha) * clamp(opacity, 0.0, 1.0);
    var out: Accum;
    if acc.alpha + w >= mp.early_alpha {
        w = 1.0 - acc.alpha;
        out.alpha = 1.0;
    } else {
        out.alpha = acc.alpha + w;
    }
    out.rgb = acc.rgb + w * rgb;
    return out;
}

// raycast.rs `sub_steps`: mp.supersampling + 1, or with adaptive supersampling (ADAPTIVE_SUPERSAMPLING,
// set by the host for adaptive and pre-integrated frames; mp.feature_size = the transfer function's
// feature size) more where that keeps the scalar's change per sub-step within it.
override ADAPTIVE_SUPERSAMPLING: bool = false;
const ADAPTIVE_MAX_STEPS: f32 = 256.0;

fn sub_steps(s0: f32, s1: f32, d0: f32, d1: f32) -> u32 {
    if !ADAPTIVE_SUPERSAMPLING {
        return mp.supersampling + 1u;
    }
    let change = max(max(abs(s1 - s0), abs(d0)), abs(d1));
    let k = ceil(change / mp.feature_size);
    // No feature size (mp.feature_size <= 0 or NaN): the fixed count, as on the CPU. `&`, not `&&`: a
    // branch on the uniform alone would be specialised per dispatch by lavapipe.
    if (mp.feature_size > 0.0) & (k > f32(mp.supersampling + 1u)) {
        return u32(min(k, ADAPTIVE_MAX_STEPS));
    }
    return mp.supersampling + 1u;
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
