// Empty-space skipping over bricks (empty_space.rs).
//
// Off unless the scene's transfer function is transparent over some bricks' whole field
// interval (and the interpolation is linear): then a sample in such a brick jumps to the last
// lattice point before the brick's exit, and the interval between the two composites with alpha
// 0, as every interval it replaces would have. The brick flags follow the criteria in
// `tile_patches` (from mp.bricks_at).

//#import raycast

override SKIP_EMPTY: bool = false;
// empty_space.rs `EMPTY_MARGIN_CELLS`.
const EMPTY_MARGIN_CELLS: f32 = 0.5;

// empty_space.rs `FLAG_NO_MATERIAL`, `FLAG_TRANSPARENT`, `MAX_RUN_BRICKS`.
const EMPTY_NO_MATERIAL: u32 = 1u;
const EMPTY_TRANSPARENT: u32 = 2u;
const EMPTY_RUN_BRICKS: u32 = 8u;

// The flag of brick c (0 outside the grid).
fn brick_flag(c: vec3<f32>) -> u32 {
    let n = vec3<f32>(mp.brick_counts);
    let inside = all(c >= vec3<f32>(0.0)) & all(c < n);
    let ci = vec3<u32>(clamp(c, vec3<f32>(0.0), n - 1.0));
    let flag = tile_patches[mp.bricks_at + ci.x + mp.brick_counts.x * (ci.y + mp.brick_counts.y * ci.z)];
    return select(0u, flag, inside);
}

// empty_space.rs `brick_exit`: the ray's exit from brick c (lambda from the eye) and the axis
// of the face it leaves through, as (lambda, axis).
fn brick_exit(c: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let cell = mp.brick_size;
    let lo = mp.bricks_lo + c * cell;
    let face = lo + select(vec3<f32>(0.0), vec3<f32>(cell), d > vec3<f32>(0.0));
    let t = select(vec3<f32>(3.4e38), (face - view.eye) / d, d != vec3<f32>(0.0));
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
    let cell = mp.brick_size;
    var c = floor((g - mp.bricks_lo) / cell);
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
    let reach = select(0.0, pixel_radius(view.eye + exit.x * d), mp.frustum_stop != 0u);
    let step = mp.step;
    let k = min(floor((exit.x - span.x) / step), ceil((span.y - span.x) / step) - 1.0);
    let jump = brick_ok & (max(bound, reach) <= EMPTY_MARGIN_CELLS * cell) & (k > f32(i));
    return select(i, u32(max(k, 0.0)), jump);
}
