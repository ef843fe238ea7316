// Samples the voxel grid the way the ray-caster's grid methods will: textureSampleLevel with the
// grid sampler (trilinear where FLOAT32_FILTERABLE is available, clamp-to-border with a
// transparent = invalid border). The result is premultiplied (rho * valid, valid): a sample that
// touches an invalid voxel, or the border, has valid < 1.

@group(0) @binding(0) var grid: texture_3d<f32>;
@group(0) @binding(1) var grid_sampler: sampler;
// xyz = texture coordinate in [0, 1]^3 (voxel centres at (i + 0.5) / n), w = mip level
@group(0) @binding(2) var<storage, read> sample_at: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> sampled: array<vec4<f32>>;

@compute @workgroup_size(64)
fn sample_grid(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= arrayLength(&sample_at) {
        return;
    }
    let q = sample_at[i];
    sampled[i] = textureSampleLevel(grid, grid_sampler, q.xyz, q.w);
}
