// Clipping planes (raycast.rs `Clip`): the ray interval every plane keeps, the spans it trims;
// a segment that starts or ends on a plane takes a Newton sample there (a cut face).

//#import raycast

// Clipping planes in use (raycast.rs `Clip`): 0 removes all clipping code.
override CLIP_PLANES: u32 = 0u;
// raycast.rs `CUT_NEWTON_ITERS`: Newton at a cut face, from the boundary's parameter.
const CUT_NEWTON_ITERS: u32 = 16u;

// raycast.rs `Clip::interval`: the ray interval [t0, t1] every clipping plane keeps.
fn clip_interval(o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    var t = vec2<f32>(-3.4e38, 3.4e38);
    for (var k = 0u; k < CLIP_PLANES; k++) {
        let pl = view.clip[k];
        let den = dot(pl.normal, d);
        let num = pl.offset - dot(pl.normal, o);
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
