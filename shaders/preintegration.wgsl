// Pre-integrated classification (preintegration.rs): one table lookup per interval in place of
// supersampling sub-steps.

//#import raycast
//#import composite
//#import shading

// The pre-integrated table `pre_texels` (PRE_INTEGRATED; one zero texel otherwise), read once per
// interval: the bits of f32s (raycast.rs `PreTable`), rows 0 .. n - 1 the entries [front][back] at texel
// (back, front), from row n on the axis pieces, n a row (n = mp.pre_entries). Texels, not a
// storage buffer: on lavapipe a texel fetch gathers the eight lanes at once.

fn pre_texel(x: u32, y: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(pre_texels, vec2<u32>(x, y), 0));
}

// Axis piece k: (start value, first index, cells per unit value, 0).
fn pre_axis(k: u32) -> vec4<f32> {
    let n = u32(mp.pre_entries);
    return pre_texel(k % n, n + k / n);
}

// Pre-integrated classification (preintegration.rs), off unless the scene asks: one lookup
// per interval in `pre_texels`, in place of sub-steps.
override PRE_INTEGRATED: bool = false;

// preintegration.rs `MIN_ALPHA`.
const PRE_MIN_ALPHA: f32 = 1e-6;

// preintegration.rs `axis_coordinate`: the table coordinate of s in [0, n - 1], its axis piece
// by binary search over the mp.pre_pieces pieces (vec4: start value, first index, cells per unit
// value, `pre_axis`).
fn pre_coordinate(s: f32) -> f32 {
    var base = 0u;
    var size = u32(mp.pre_pieces);
    while size > 1u {
        let half = size / 2u;
        base = select(base, base + half, pre_axis(base + half).x <= s);
        size -= half;
    }
    let p = pre_axis(base);
    return clamp(p.y + (s - p.x) * p.z, 0.0, mp.pre_entries - 1.0);
}

// preintegration.rs `PreIntegrated::lookup`: bilinear between the four nearest entries of the
// interval from s0 (front) to s1 (back), entry [front][back] at texel (back, front).
fn preintegrated(s0: f32, s1: f32) -> vec4<f32> {
    return preintegrated_at(vec2<f32>(pre_coordinate(s0), pre_coordinate(s1)));
}

// `preintegrated` from the table coordinates x = (front, back) of the interval's ends
// (`pre_coordinate`), which a march can carry from one interval to the next.
fn preintegrated_at(x: vec2<f32>) -> vec4<f32> {
    let n = u32(mp.pre_entries);
    let ij = min(vec2<u32>(floor(x)), vec2<u32>(n - 2u));
    let f = x - vec2<f32>(ij);
    let near = mix(pre_texel(ij.y, ij.x), pre_texel(ij.y + 1u, ij.x), f.y);
    let far = mix(pre_texel(ij.y, ij.x + 1u), pre_texel(ij.y + 1u, ij.x + 1u), f.y);
    return mix(near, far, f.x);
}

// preintegration.rs `Accum::add_segment`: the accumulation after the table's interval
// (premultiplied rgb, optical depth over mp.pre_length) over a length ds, lit by lt (SHADING). Where its
// opacity reaches the limit mp.early_alpha the caller supersamples the interval instead.
fn composite_segment(acc: Accum, e: vec4<f32>, lt: vec2<f32>, ds: f32) -> Accum {
    let a = 1.0 - exp(-max(e.a, 0.0));
    let ratio = ds / mp.pre_length;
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
