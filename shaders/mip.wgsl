// One mip level of the voxel grid from the level above: each coarse voxel averages the
// premultiplied (rho * valid, valid) pairs of the fine voxels whose centres it covers, so the
// second channel stays the valid fraction and coarse samples near the boundary stay recognisable.
// Twin of `downsample` in crates/isovox-core/src/voxel.rs (tests/voxelize.rs holds them together).

@group(0) @binding(0) var src: texture_3d<f32>;
@group(0) @binding(1) var dst: texture_storage_3d<rg32float, write>;

// Fine-voxel range [lo, hi) covered by coarse voxel i (sizes need not be powers of two).
fn cover(i: u32, fine: u32, coarse: u32) -> vec2<u32> {
    let lo = (i * fine) / coarse;
    let hi = ((i + 1u) * fine + coarse - 1u) / coarse;
    return vec2<u32>(lo, max(hi, lo + 1u));
}

@compute @workgroup_size(4, 4, 4)
fn downsample(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dsize = textureDimensions(dst);
    if any(gid >= dsize) {
        return;
    }
    let ssize = textureDimensions(src, 0);
    let cx = cover(gid.x, ssize.x, dsize.x);
    let cy = cover(gid.y, ssize.y, dsize.y);
    let cz = cover(gid.z, ssize.z, dsize.z);
    var acc = vec2<f32>(0.0);
    var n = 0.0;
    for (var z = cz.x; z < cz.y; z++) {
        for (var y = cy.x; y < cy.y; y++) {
            for (var x = cx.x; x < cx.y; x++) {
                acc += textureLoad(src, vec3<u32>(x, y, z), 0).xy;
                n += 1.0;
            }
        }
    }
    textureStore(dst, gid, vec4<f32>(acc / n, 0.0, 0.0));
}
