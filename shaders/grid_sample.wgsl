// Voxel-grid sampling (group 3): trilinear samples, their validity, gradients by differences,
// the grid box.

// Whether the grid texture can be filtered by the sampler (FLOAT32_FILTERABLE); if not, the
// shader interpolates trilinearly by hand from eight texel loads (the same weights).
override GRID_FILTERABLE: bool = true;

struct GridParams {
    // the grid box (model-local): min corner and size
    grid_min: vec3<f32>,
    grid_size: vec3<f32>,
    // mip levels (f32)
    levels: f32,
    // voxel diagonal V_d of level l in voxel_diagonals[l / 4][l % 4]
    voxel_diagonals: array<vec4<f32>, 4>,
    // level 0's voxels per axis (f32)
    dims: vec3<f32>,
    // the validity a sample needs (all eight voxels valid: 1 - 1e-4)
    valid_min: f32,
}

@group(3) @binding(0) var grid_tex: texture_3d<f32>;
@group(3) @binding(1) var grid_sampler: sampler;
@group(3) @binding(2) var<uniform> gp: GridParams;

fn voxel_diagonal(level: u32) -> f32 {
    return gp.voxel_diagonals[level / 4u][level % 4u];
}

// A grid sample at model-local x: (scalar, 1) if every voxel it touches is valid, else (0, 0).
// Outside the grid box is invalid explicitly (so clamp-to-edge samplers behave like the border).
fn grid_sample(x: vec3<f32>, level: u32) -> vec2<f32> {
    let tc = (x - gp.grid_min) / gp.grid_size;
    if any(tc < vec3<f32>(0.0)) || any(tc > vec3<f32>(1.0)) {
        return vec2<f32>(0.0);
    }
    var v: vec2<f32>;
    if GRID_FILTERABLE {
        v = textureSampleLevel(grid_tex, grid_sampler, tc, f32(level)).xy;
    } else {
        v = trilinear_by_hand(tc, level);
    }
    if v.y >= gp.valid_min {
        return vec2<f32>(v.x / v.y, 1.0);
    }
    return vec2<f32>(0.0);
}

// Trilinear interpolation from texel loads, texels outside the grid reading as the invalid border.
// The level's size comes from the mip rule, not `textureDimensions`: in the one-site march loop
// lavapipe's size query returned wrong sizes (this path then differed from the sampler by max dE
// 19, grid samples lost). Unrolled: no loop inside the march loop.
fn trilinear_by_hand(tc: vec3<f32>, level: u32) -> vec2<f32> {
    // The mip size rule, from level 0's size in the grid parameters (no size query in the loop).
    let dims = max(vec3<i32>(gp.dims) >> vec3<u32>(level), vec3<i32>(1));
    let p = tc * vec3<f32>(dims) - 0.5;
    let i0 = vec3<i32>(floor(p));
    let f = p - floor(p);
    let g = 1.0 - f;
    let l = i32(level);
    return g.x * g.y * g.z * texel_or_border(i0, dims, l)
        + f.x * g.y * g.z * texel_or_border(i0 + vec3<i32>(1, 0, 0), dims, l)
        + g.x * f.y * g.z * texel_or_border(i0 + vec3<i32>(0, 1, 0), dims, l)
        + f.x * f.y * g.z * texel_or_border(i0 + vec3<i32>(1, 1, 0), dims, l)
        + g.x * g.y * f.z * texel_or_border(i0 + vec3<i32>(0, 0, 1), dims, l)
        + f.x * g.y * f.z * texel_or_border(i0 + vec3<i32>(1, 0, 1), dims, l)
        + g.x * f.y * f.z * texel_or_border(i0 + vec3<i32>(0, 1, 1), dims, l)
        + f.x * f.y * f.z * texel_or_border(i0 + vec3<i32>(1, 1, 1), dims, l);
}

fn texel_or_border(q: vec3<i32>, dims: vec3<i32>, level: i32) -> vec2<f32> {
    if all(q >= vec3<i32>(0)) && all(q < dims) {
        return textureLoad(grid_tex, q, level).xy;
    }
    return vec2<f32>(0.0);
}

// The grid's gradient at x by differences at level `level`, one voxel each way: central where
// both neighbours have data, one-sided where one has (at the boundary), zero on an axis where
// neither has (a zero gradient is lit as facing the light). `s` is the sample at x itself.
fn grid_gradient(x: vec3<f32>, s: f32, level: u32) -> vec3<f32> {
    let dims = max(vec3<i32>(gp.dims) >> vec3<u32>(level), vec3<i32>(1));
    let h = gp.grid_size / vec3<f32>(dims);
    var g = vec3<f32>(0.0);
    for (var axis = 0u; axis < 3u; axis++) {
        var e = vec3<f32>(0.0);
        e[axis] = h[axis];
        let plus = grid_sample(x + e, level);
        let minus = grid_sample(x - e, level);
        var d = 0.0;
        if plus.y > 0.0 && minus.y > 0.0 {
            d = (plus.x - minus.x) / (2.0 * h[axis]);
        } else if plus.y > 0.0 {
            d = (plus.x - s) / h[axis];
        } else if minus.y > 0.0 {
            d = (s - minus.x) / h[axis];
        }
        g[axis] = d;
    }
    return g;
}

// Ray / axis-aligned box (model-local): (lambda in, lambda out), empty when in > out.
fn ray_grid_box(o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-30), d == vec3<f32>(0.0));
    let t0 = (gp.grid_min - o) * inv;
    let t1 = (gp.grid_min + gp.grid_size - o) * inv;
    let l_in = max(max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z)), 0.0);
    let l_out = min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z));
    return vec2<f32>(l_in, l_out);
}
