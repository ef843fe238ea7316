// Voxelization of rho(phi^-1(x)) into a 3D texture of premultiplied (rho * valid, valid): the
// twin of `voxelize_cpu` in crates/isovox-core/src/voxel.rs (tests/voxelize.rs holds them together).
//
// Two passes, one invocation per voxel:
// 1. `seed_pass` locates the centres of a coarse grid (1/4 of the resolution per axis) from the
//    parameter-box centres of the Bezier elements whose control-point bounds contain them, and
//    stores (uvw, block) per coarse voxel (block = -1: not found).
// 2. `voxelize_voxels` starts Newton at each voxel from its coarse voxel's parameter (a coherent
//    guess: a few iterations), then, if that fails, from the element centres like pass 1. With
//    the boundary layer (vp.tol.y > 0: its reach) the element bounds grow by the reach, and a
//    voxel outside the model within the reach of the nearest run's end point stores the field's
//    first-order extension from there as valid (`boundary_layer_value`).
// (Marching along x-lines and reusing the last parameter would be the other way to be coherent,
// but a loop around Newton inside a loop over voxels miscompiles on lavapipe/LLVM 15.)

//#import spline
//#import derived

struct VoxelParams {
    // model-local min corner of the grid being written (fine grid, or coarse grid in pass 1)
    grid_min: vec4<f32>,
    spacing: vec4<f32>,
    // nx, ny, nz, first z of this slab
    res: vec4<u32>,
    // max_iters, max_halvings, voxels in this dispatch, unused
    newton: vec4<u32>,
    // x = absolute Newton tolerance, y = boundary layer reach (model units; 0: no layer)
    tol: vec4<f32>,
    // resolution of the coarse seed grid
    seed_res: vec4<u32>,
}

@group(1) @binding(0) var<uniform> vp: VoxelParams;
@group(1) @binding(1) var grid: texture_storage_3d<rg32float, write>;
// [0] iterations, [1] max iterations per voxel, [2] valid voxels, [3] failed voxels, [4] Newton runs,
// [5] boundary layer voxels
@group(1) @binding(2) var<storage, read_write> stats: array<atomic<u32>, 8>;
// Coarse seeds: xyz = parameter, w = block (as f32; negative = none).
@group(1) @binding(3) var<storage, read_write> seeds: array<vec4<f32>>;

struct Located {
    uvw: vec3<f32>,
    block: u32,
    found: bool,
    capped: bool,
    iterations: u32,
    runs: u32,
    // Where no run ended inside: the run that ended nearest to x (distance 3.4e38: none).
    nearest: Inversion,
    nearest_block: u32,
}

// voxel.rs `locate_voxel`: candidate 0 is the given seed (if any), candidate c >= 1 is the centre
// of element c - 1 when its bound, grown by `reach` (at least the tolerance), contains x; the
// first run that ends inside wins, else the nearest is kept. One Newton call site.
fn locate_voxel(x: vec3<f32>, have_seed: bool, seed_block: u32, seed_uvw: vec3<f32>, reach: f32) -> Located {
    let tol = vp.tol.x;
    let margin = max(reach, tol);
    var out: Located;
    out.found = false;
    out.capped = false;
    out.iterations = 0u;
    out.runs = 0u;
    out.block = 0u;
    out.uvw = vec3<f32>(0.0);
    out.nearest.distance = 3.4e38;
    out.nearest_block = 0u;
    let n_elements = model_info.counts.y;
    for (var c = select(1u, 0u, have_seed); c <= n_elements; c++) {
        var b = seed_block;
        var seed = seed_uvw;
        if c > 0u {
            let el = elements[c - 1u];
            if any(x < el.bbox_min.xyz - margin) || any(x > el.bbox_max.xyz + margin) {
                continue;
            }
            b = bitcast<u32>(el.bbox_min.w);
            seed = el.centre.xyz;
        }
        let inv = invert_newton(blocks[b].geometry, x, seed, vp.newton.x, tol, vp.newton.y);
        out.iterations += inv.iterations;
        out.runs += 1u;
        out.capped = out.capped || inv.status == INV_NOT_CONVERGED;
        if inv.status == INV_INSIDE {
            out.found = true;
            out.block = b;
            out.uvw = inv.uvw;
            break;
        }
        if inv.distance < out.nearest.distance {
            out.nearest = inv;
            out.nearest_block = b;
        }
    }
    return out;
}

// voxel.rs `boundary_layer_value`: the field's first-order Taylor extension from the nearest
// Newton end point p = phi(u) on the boundary to x, rho(u) + grad_u rho(u) . J(u)^-1 (x - p);
// vec2(value, 1) where it is finite, else vec2(0).
fn boundary_layer_value(b: Block, inv: Inversion, x: vec3<f32>) -> vec2<f32> {
    let f = shown_field_grad(b, inv.uvw);
    let du = newton_step(inv.jac, x - inv.point, vec3<bool>(true));
    let v = f.x + dot(f.yzw, du);
    if abs(v) <= 3.4e38 {
        return vec2<f32>(v, 1.0);
    }
    return vec2<f32>(0.0);
}

// Voxel (i, j, k) of this dispatch from the invocation id (2D dispatch for large counts).
fn voxel_of(gid: vec3<u32>, nwg: vec3<u32>) -> vec4<u32> {
    let id = gid.x + gid.y * nwg.x * 64u;
    let nx = vp.res.x;
    let ny = vp.res.y;
    let valid = select(0u, 1u, id < vp.newton.z);
    return vec4<u32>(id % nx, (id / nx) % ny, vp.res.w + id / (nx * ny), valid);
}

fn centre(v: vec4<u32>) -> vec3<f32> {
    return vp.grid_min.xyz + (vec3<f32>(v.xyz) + 0.5) * vp.spacing.xyz;
}

@compute @workgroup_size(64)
fn seed_pass(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = voxel_of(gid, nwg);
    if v.w == 0u {
        return;
    }
    let loc = locate_voxel(centre(v), false, 0u, vec3<f32>(0.0), 0.0);
    let index = v.x + vp.res.x * (v.y + vp.res.y * v.z);
    seeds[index] = vec4<f32>(loc.uvw, select(-1.0, f32(loc.block), loc.found));
}

@compute @workgroup_size(64)
fn voxelize_voxels(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = voxel_of(gid, nwg);
    if v.w == 0u {
        return;
    }
    // The coarse voxel whose extent holds this voxel's centre.
    let sr = vp.seed_res.xyz;
    let cv = min(v.xyz * sr / vp.res.xyz, sr - 1u);
    let s = seeds[cv.x + sr.x * (cv.y + sr.y * cv.z)];
    let x = centre(v);
    let reach = vp.tol.y;
    let loc = locate_voxel(x, s.w >= 0.0, u32(max(s.w, 0.0)), s.xyz, reach);
    var value = vec4<f32>(0.0);
    if loc.found {
        value = vec4<f32>(shown_field(blocks[loc.block], loc.uvw), 1.0, 0.0, 0.0);
        atomicAdd(&stats[2], 1u);
    } else {
        if loc.capped {
            atomicAdd(&stats[3], 1u);
        }
        if loc.nearest.distance <= reach {
            value = vec4<f32>(boundary_layer_value(blocks[loc.nearest_block], loc.nearest, x), 0.0, 0.0);
            if value.y > 0.0 {
                atomicAdd(&stats[5], 1u);
            }
        }
    }
    atomicAdd(&stats[0], loc.iterations);
    atomicMax(&stats[1], loc.iterations);
    atomicAdd(&stats[4], loc.runs);
    textureStore(grid, v.xyz, value);
}
