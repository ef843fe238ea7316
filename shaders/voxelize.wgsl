// Voxelization of rho(phi^-1(x)) into a 3D texture of premultiplied (rho * valid, valid): the
// twin of `voxelize_cpu` in crates/isovox-core/src/voxel.rs. Keep in sync.
//
// One invocation per x-line of the grid: each voxel starts Newton from the parameter of the last
// voxel found on its line (coherent seeds: a few iterations), else from the parameter-box centre
// of every Bezier element whose control-point bound contains the voxel.

//#import spline

struct VoxelParams {
    // model-local centre of voxel (0, 0, 0) minus half a spacing: the grid's min corner
    grid_min: vec4<f32>,
    spacing: vec4<f32>,
    // nx, ny, nz, first z of this slab
    res: vec4<u32>,
    // max_iters, max_halvings, lines in this slab, unused
    newton: vec4<u32>,
    // x = absolute Newton tolerance (model units)
    tol: vec4<f32>,
}

@group(1) @binding(0) var<uniform> vp: VoxelParams;
@group(1) @binding(1) var grid: texture_storage_3d<rg32float, write>;
// [0] iterations, [1] max iterations per voxel, [2] valid voxels, [3] failed voxels, [4] Newton runs
@group(1) @binding(2) var<storage, read_write> stats: array<atomic<u32>, 8>;

// voxel.rs `shown_field`: the field, or the parameter w normalised to its domain.
fn shown_field(b: Block, uvw: vec3<f32>) -> f32 {
    if b.field.n.w > 0u {
        return spline_eval(b.field, uvw).value.x;
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return (uvw.z - lo) / (hi - lo);
}

@compute @workgroup_size(64)
fn voxelize_lines(@builtin(global_invocation_id) gid: vec3<u32>) {
    let line = gid.x;
    if line >= vp.newton.z {
        return;
    }
    let nx = vp.res.x;
    let ny = vp.res.y;
    let j = line % ny;
    let k = vp.res.w + line / ny;
    if k >= vp.res.z {
        return;
    }
    let tol = vp.tol.x;
    let max_iters = vp.newton.x;
    let max_halvings = vp.newton.y;
    let n_elements = model_info.counts.y;
    var have_prev = false;
    var prev_b = 0u;
    var prev_u = vec3<f32>(0.0);
    var total = 0u;
    var most = 0u;
    var valid = 0u;
    var failed = 0u;
    var runs = 0u;
    for (var i = 0u; i < nx; i++) {
        let x = vp.grid_min.xyz + (vec3<f32>(f32(i), f32(j), f32(k)) + 0.5) * vp.spacing.xyz;
        var iters = 0u;
        var capped = false;
        var found = false;
        var fb = 0u;
        var fu = vec3<f32>(0.0);
        if have_prev {
            let inv = invert_newton(blocks[prev_b].geometry, x, prev_u, max_iters, tol, max_halvings);
            iters += inv.iterations;
            runs += 1u;
            capped = capped || inv.status == INV_NOT_CONVERGED;
            if inv.status == INV_INSIDE {
                found = true;
                fb = prev_b;
                fu = inv.uvw;
            }
        }
        if !found {
            for (var e = 0u; e < n_elements; e++) {
                let el = elements[e];
                if any(x < el.bbox_min.xyz - tol) || any(x > el.bbox_max.xyz + tol) {
                    continue;
                }
                let b = bitcast<u32>(el.bbox_min.w);
                let inv = invert_newton(blocks[b].geometry, x, el.centre.xyz, max_iters, tol, max_halvings);
                iters += inv.iterations;
                runs += 1u;
                capped = capped || inv.status == INV_NOT_CONVERGED;
                if inv.status == INV_INSIDE {
                    found = true;
                    fb = b;
                    fu = inv.uvw;
                    break;
                }
            }
        }
        total += iters;
        most = max(most, iters);
        var value = vec4<f32>(0.0);
        if found {
            var fv = 0.0;
            if blocks[fb].field.n.w > 0u { fv = spline_eval(blocks[fb].field, fu).value.x; }
            value = vec4<f32>(fv, 1.0, 0.0, 0.0);
            valid += 1u;
            have_prev = true;
            prev_b = fb;
            prev_u = fu;
        } else if capped {
            failed += 1u;
        }
        textureStore(grid, vec3<u32>(i, j, k), value);
    }
    atomicAdd(&stats[0], total);
    atomicMax(&stats[1], most);
    atomicAdd(&stats[2], valid);
    atomicAdd(&stats[3], failed);
    atomicAdd(&stats[4], runs);
}
