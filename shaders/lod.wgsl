// Level of detail: the grid methods (thesis 3.5-3.7, 5.2), the criterion (eq. 5.6/5.7) and the
// per-sample choice of the method.
//
// `march_pixels` marches every method, specialised by the override METHOD (only the chosen
// method's branches remain after specialisation, so the direct method carries no grid code and
// a hybrid no test it never needs): 0 direct (the spline only; the grid binding is a 1-voxel
// placeholder), 1 voxelized (grid box in/out, grid only), 2 thin and 3 thick boundary-accurate,
// 4-6 the hybrids direct/thin, direct/thick, direct/voxelized (per sample, the geometric criterion
// 0.5 min(eps_w, eps_h) > V_d switches to the grid and stays switched), 7 the LOD hierarchy
// (level 0 the spline, level l >= 1 mip l - 1 of the grid, each chosen by the same criterion with
// that level's V_d). The numbers are `kernel_id`'s (crates/isovox-gpu/src/raycast/method.rs).

//#import raycast
//#import grid_sample

override METHOD: u32 = 0u;

const M_DIRECT: u32 = 0u;
const M_VOXELIZED: u32 = 1u;
const M_THIN: u32 = 2u;
const M_THICK: u32 = 3u;
const M_HYBRID_THIN: u32 = 4u;
const M_HYBRID_THICK: u32 = 5u;
const M_HYBRID_VOXELIZED: u32 = 6u;
const M_LOD: u32 = 7u;

// raycast.rs `BlockCriterion`: how a hybrid decides the criterion for a block's samples.
const CRITERION_PER_SAMPLE: u32 = 0u;
const CRITERION_GRID: u32 = 1u;

// The grid level the criterion allows at x (0 = the spline; l >= 1 = mip l - 1), never below
// `current` (once met along a ray it stays met).
fn lod_level(x: vec3<f32>, current: u32) -> u32 {
    let r = pixel_radius(x);
    var level = current;
    let levels = u32(gp.levels);
    for (var l = current; l < levels; l++) {
        if r > voxel_diagonal(l) {
            level = l + 1u;
        }
    }
    return level;
}
