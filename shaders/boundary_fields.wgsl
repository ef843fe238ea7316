//#import spline
//#import derived
//#import raycast

// `segment_fields`: the shown field at every segment's in and out points (GpuSegment field_in,
// field_out), after pass 1, for the march variants with BOUNDARY_POINTS_ONLY, which read it there:
// their march loop then carries no spline code (lavapipe runs the whole loop body for every sample
// of a lane group where one lane takes a branch, so a field evaluation that only the in and out
// points need would cost the grid samples too). A kernel of its own, not the end of pass 1, so that
// pass 1 stays one pipeline for every method.
@compute @workgroup_size(16, 16)
fn segment_fields(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.width);
    if gid.x >= w || gid.y >= u32(view.height) {
        return;
    }
    let pixel = gid.x + w * gid.y;
    let slot = pixel - mp.band_first_pixel;
    let n = seg_info[pixel].segments;
    // One evaluation site: 2 per segment.
    for (var k = 0u; k < 2u * n; k++) {
        let at = slot * MAX_SEGMENTS + k / 2u;
        let sg = segments[at];
        let out = (k & 1u) != 0u;
        let f = shown_field(blocks[u32(sg.block)], select(sg.uvw_in, sg.uvw_out, out));
        if out {
            segments[at].field_out = f;
        } else {
            segments[at].field_in = f;
        }
    }
}
