// The plain grid march, `march_grid_pixels`: the voxelized method, and the thin method where it
// takes only the in and out points from the spline (BOUNDARY_POINTS_ONLY), without clipping
// planes, shading, Hermite slopes, empty-space skipping or surfaces. It composites the same
// samples as `march_pixels` (grid_march.rs `march_ray` on the CPU) in one pass: the host runs it
// only where a ray's samples fit lavapipe's loop limit in full (raycast/dispatch.rs
// `fits_one_pass`), so it keeps no state between chunks. llvmpipe runs every instruction of a
// loop body for every lane of every iteration: this body is a grid sample and one interval.

//#import raycast
//#import composite
//#import preintegration
//#import grid_sample
//#import lod

// march.wgsl's compositing of one valid interval from s0 to s1 over ds, unlit: its sub-steps
// (composite.rs `Accum::add_interval`) or, pre-integrated, the table's entry at the ends' table
// coordinates c0, c1, the interval where the ray stops supersampled.
fn grid_interval(acc: Accum, s0: f32, s1: f32, c0: f32, c1: f32, ds: f32) -> Accum {
    let unlit = vec2<f32>(1.0, 0.0);
    if PRE_INTEGRATED {
        let next = composite_segment(acc, preintegrated_at(vec2<f32>(c0, c1)), unlit, ds);
        if next.alpha < mp.early_alpha {
            return next;
        }
    }
    return composite_interval(acc, s0, s1, 0.0, 0.0, unlit, unlit, ds);
}

@compute @workgroup_size(16, 16)
fn march_grid_pixels(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.width);
    if gid.x >= w || gid.y >= u32(view.height) {
        return;
    }
    let pixel = gid.x + w * gid.y;
    let slot = pixel - mp.band_first_pixel;
    let d = pixel_ray(gid.x, gid.y);
    let voxelized = METHOD == M_VOXELIZED;
    // The voxelized method's one span is the grid box; thin's are pass 1's segments, with the
    // field at their in and out points from `segment_fields`.
    let box = ray_grid_box(view.eye, d);
    var n_segs = seg_info[pixel].segments;
    if voxelized {
        n_segs = select(0u, 1u, box.x < box.y);
    }
    var acc: Accum;
    var samples = 0u;
    var spline_samples = 0u;
    var grid_samples = 0u;
    var capped = 0u;
    var seg = 0u;
    var i = 0u;
    var span = box;
    var s_in = 0.0;
    var s_out = 0.0;
    var x_prev = vec3<f32>(0.0);
    var s_prev = 0.0;
    // Pre-integrated: the previous sample's table coordinate, looked up once per sample.
    var c_prev = 0.0;
    var have_prev = false;
    loop {
        if seg >= n_segs || acc.alpha >= mp.early_alpha {
            break;
        }
        if samples >= mp.max_samples {
            capped = 1u;
            break;
        }
        if i == 0u {
            have_prev = false;
            if voxelized {
                // The grid box has no in point from the spline: start at its first sample.
                i = 1u;
            } else {
                let sg = segments[slot * MAX_SEGMENTS + seg];
                span = vec2<f32>(sg.lambda_in, sg.lambda_out);
                s_in = sg.field_in;
                s_out = sg.field_out;
            }
        }
        let len = span.y - span.x;
        let along = f32(i) * mp.step;
        let first = i == 0u;
        let last = !first && along >= len;
        let x = view.eye + (span.x + min(along, len)) * d;
        var s = s_in;
        var valid = true;
        if last && !voxelized {
            s = s_out;
        }
        if voxelized || !(first || last) {
            let gs = grid_sample(x, 0u);
            s = gs.x;
            valid = gs.y > 0.0;
            grid_samples += select(0u, 1u, valid);
        } else {
            spline_samples += 1u;
        }
        samples += 1u;
        if valid {
            var c = 0.0;
            if PRE_INTEGRATED {
                c = pre_coordinate(s);
            }
            if have_prev {
                acc = grid_interval(acc, s_prev, s, c_prev, c, length(x - x_prev));
            }
            x_prev = x;
            s_prev = s;
            c_prev = c;
            have_prev = true;
        }
        if last {
            seg += 1u;
            i = 0u;
        } else {
            i += 1u;
        }
    }
    let rest = 1.0 - acc.alpha;
    let bg = view.background;
    colors[pixel] = vec4<f32>(acc.rgb + rest * bg.rgb, acc.alpha + rest * bg.a);
    let max_level = select(0u, 1u, grid_samples > 0u);
    ray_stats[pixel] = vec4<u32>(samples, spline_samples, grid_samples, capped | (max_level << 1u));
}
