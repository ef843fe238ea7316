// The march loop per segment, `march_pixels`: every method's samples front to back, in chunks.

//#import spline
//#import derived
//#import raycast
//#import clip
//#import interpolation
//#import shading
//#import composite
//#import preintegration
//#import empty_space
//#import grid_sample
//#import lod
//#import surfaces

// A ray's marching state between chunks. The march kernel runs in chunks of `mp.chunk_samples`
// samples per ray, resumed from here, because lavapipe ends every loop of an invocation after 65535
// iterations in all (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS, shared by all loops): a ray of a few
// hundred samples would otherwise stop short, silently.
struct MarchState {
    // accumulated colour and opacity
    rgb: vec3<f32>,
    alpha: f32,
    // the parameter of the last spline sample, and the previous sample's field value
    param: vec3<f32>,
    s_prev: f32,
    // the previous sample's point, and 1 if there is one (grid methods)
    x_prev: vec3<f32>,
    have_prev: f32,
    // the segment, the sample's index in it, the ray's samples, MS_* flags
    seg: u32,
    sample_index: u32,
    samples: u32,
    flags: u32,
    // the ray's spline and grid samples, the grid level in use, the coarsest level used (grid
    // methods)
    spline_samples: u32,
    grid_samples: u32,
    level: u32,
    max_level: u32,
    // the previous sample's lighting (SHADING) and slope along the ray (HERMITE)
    light_prev: vec2<f32>,
    slope_prev: f32,
    // the block the last spline sample was taken in (segments cross interfaces)
    block: u32,
    // isosurfaces and slices: the previous sample's world gradient, distance from its segment's
    // start, parameter and block (surfaces.rs `Probe`)
    grad_prev: vec3<f32>,
    t_prev: f32,
    param_prev: vec3<f32>,
    block_prev: u32,
}

@group(1) @binding(9) var<storage, read_write> march_state: array<MarchState>;
// Rays that paused at the end of their chunk (cleared by the host before the last chunk it
// checks).
@group(1) @binding(10) var<storage, read_write> active_rays: atomic<u32>;

const MS_CAPPED: u32 = 1u;
const MS_DONE: u32 = 2u;
const MS_AFTER_GRID: u32 = 4u;
// Bits 8 and up: the source of the previous sample (`Probe::level`).
const MS_LEVEL_SHIFT: u32 = 8u;

// The state a chunk starts from: the last chunk's; the host clears the buffer at the start of
// a frame, and a zero state is a ray before its first sample.
fn resume_state(slot: u32) -> MarchState {
    return march_state[slot];
}

fn length_of(v: vec3<f32>) -> f32 {
    return length(v);
}

// The thin method without cut faces, shading or Hermite slopes takes the spline only at the in
// and out points and needs only the field there: no evaluation of phi in its kernel. Set by the
// host (raycast/pipelines.rs `MarchVariant::boundary_points_only`).
override BOUNDARY_POINTS_ONLY: bool = false;

// march.rs `MAX_CROSSINGS`: interfaces a sample may cross from the previous one.
const MAX_CROSSINGS: u32 = 64u;

// march.rs `exit_face`: the interface face of block `b` that the parameter `uvw` lies on
// (clamped by Newton) and that the unclamped Newton step `step` leaves most steeply, relative to
// the domain's extent (ties: the lowest-numbered), never the face `entered` the sample came in
// by; 6 for none. Straight-line code: every loop turn counts towards lavapipe's loop limit.
fn exit_face(b: u32, uvw: vec3<f32>, step: vec3<f32>, entered: u32) -> u32 {
    let t = blocks[b].topology;
    let s = blocks[b].geometry;
    let lo = vec3<f32>(domain_lo(s, 0u), domain_lo(s, 1u), domain_lo(s, 2u));
    let hi = vec3<f32>(domain_hi(s, 0u), domain_hi(s, 1u), domain_hi(s, 2u));
    let rel = step / (hi - lo);
    // (face, its outward step) of the steepest exit so far.
    var best = vec2<f32>(6.0, 0.0);
    best = exit_candidate(best, 0u, uvw.x <= lo.x, -rel.x, t[0], entered);
    best = exit_candidate(best, 1u, uvw.x >= hi.x, rel.x, t[1], entered);
    best = exit_candidate(best, 2u, uvw.y <= lo.y, -rel.y, t[2], entered);
    best = exit_candidate(best, 3u, uvw.y >= hi.y, rel.y, t[3], entered);
    best = exit_candidate(best, 4u, uvw.z <= lo.z, -rel.z, t[4], entered);
    best = exit_candidate(best, 5u, uvw.z >= hi.z, rel.z, t[5], entered);
    return u32(best.x);
}

// One face of `exit_face`: face `f` replaces `best` where the parameter is on it, it is an
// interface other than `entered` and the step leaves it more steeply.
fn exit_candidate(best: vec2<f32>, f: u32, on: bool, outward: f32, code: u32, entered: u32) -> vec2<f32> {
    let take = on && f != entered && outward > best.y && code != NO_NEIGHBOUR;
    return select(best, vec2<f32>(f32(f), outward), take);
}

// The free axes of face `f` (volume.rs `Face::free_axes`).
fn free_axes(f: u32) -> vec2<u32> {
    let a = f / 2u;
    return select(select(vec2<u32>(0u, 1u), vec2<u32>(0u, 2u), a == 1u), vec2<u32>(1u, 2u), a == 0u);
}

// topology.rs `Topology::across`: the parameter in the neighbour across face `f` of block `b`
// of the point `uvw` on that face (the face parameter through the interface's map).
fn across_param(b: u32, f: u32, uvw: vec3<f32>) -> vec3<f32> {
    let code = blocks[b].topology[f];
    let nf = (code >> 3u) & 7u;
    let map = code & 7u;
    let s = blocks[b].geometry;
    let o = blocks[code >> 6u].geometry;
    let fa = free_axes(f);
    var unit = vec2<f32>(
        clamp((uvw[fa.x] - domain_lo(s, fa.x)) / (domain_hi(s, fa.x) - domain_lo(s, fa.x)), 0.0, 1.0),
        clamp((uvw[fa.y] - domain_lo(s, fa.y)) / (domain_hi(s, fa.y) - domain_lo(s, fa.y)), 0.0, 1.0),
    );
    unit = select(unit, unit.yx, (map & 1u) != 0u);
    unit.x = select(unit.x, 1.0 - unit.x, (map & 2u) != 0u);
    unit.y = select(unit.y, 1.0 - unit.y, (map & 4u) != 0u);
    let ga = free_axes(nf);
    var out = vec3<f32>(0.0);
    out[ga.x] = domain_lo(o, ga.x) + unit.x * (domain_hi(o, ga.x) - domain_lo(o, ga.x));
    out[ga.y] = domain_lo(o, ga.y) + unit.y * (domain_hi(o, ga.y) - domain_lo(o, ga.y));
    let ax = nf / 2u;
    out[ax] = select(domain_lo(o, ax), domain_hi(o, ax), (nf & 1u) == 1u);
    return out;
}

// march.rs `Compositor::between`: the volume from probe `a` to probe `b`, as between two samples.
fn composite_probes(acc: Accum, a: Probe, b: Probe) -> Accum {
    if TRANSPARENT_VOLUME {
        return acc;
    }
    let ds = length_of(b.x - a.x);
    if PRE_INTEGRATED {
        let next = composite_segment(acc, preintegrated(a.s, b.s), 0.5 * (a.light + b.light), ds);
        if next.alpha < mp.early_alpha {
            return next;
        }
    }
    return composite_interval(acc, a.s, b.s, a.slope, b.slope, a.light, b.light, ds);
}

@compute @workgroup_size(16, 16)
fn march_pixels(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.width);
    let h = u32(view.height);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    // The band's own index of the pixel: segments and march states are kept per band.
    let slot = pixel - mp.band_first_pixel;
    let d = pixel_ray(gid.x, gid.y);
    let step = mp.step;
    let early = mp.early_alpha;
    let voxelized = METHOD == M_VOXELIZED;
    // The voxelized method has one span, the grid box; the others the paired segments.
    var n_segs = seg_info[pixel].segments;
    let clip = clip_interval(view.eye, d);
    var box = vec2<f32>(0.0);
    if voxelized {
        box = clip_span(ray_grid_box(view.eye, d), clip);
        n_segs = select(0u, 1u, box.x < box.y);
    }
    // Resume the ray where its last chunk paused (or start it).
    let st = resume_state(slot);
    if (st.flags & MS_DONE) != 0u {
        return;
    }
    var acc: Accum;
    acc.rgb = st.rgb;
    acc.alpha = st.alpha;
    var samples = st.samples;
    var spline_samples = st.spline_samples;
    var grid_samples = st.grid_samples;
    var capped = st.flags & MS_CAPPED;
    var seg = st.seg;
    var i = st.sample_index;
    var p = st.param;
    var x_prev = st.x_prev;
    var s_prev = st.s_prev;
    var light_prev = st.light_prev;
    var slope_prev = st.slope_prev;
    var have_prev = st.have_prev != 0.0;
    // Isosurfaces and slices: the interval's start `pa`, the bracket's end `pe` and the sample
    // that ends the interval `pc` (march.rs `composite_isosurfaces`).
    let surfaces = ISOSURFACES > 0u || SLICES > 0u;
    var pa = Probe(st.x_prev, st.t_prev, st.grad_prev, st.s_prev, st.param_prev, st.slope_prev, st.light_prev, st.block_prev, st.flags >> MS_LEVEL_SHIFT);
    var pe = pa;
    var pc = pa;
    // The interval's first sample and where the volume's compositing stands in it.
    var pstart = pa;
    var pv = pa;
    // The next sample's seed after `pc` (probes start from pc's parameter).
    var pc_seed = vec3<f32>(0.0);
    // A probe is pending at `probe_t`; `at_end`: pe is pc; probes of this interval.
    var refining = false;
    // The next turn makes moves alone (no sample, no probe).
    var deciding = false;
    var probe_t = 0.0;
    var at_end = true;
    var probes = 0u;
    // pc lies on slice `on_slice` (MAX_SLICES: none), pc is the segment's last sample.
    var on_slice = MAX_SLICES;
    // The slice's distance from the eye, and where its sample lies on the segment.
    var slice_l = 0.0;
    var slice_t = 0.0;
    // A slice whose sample had no grid data: the next one is searched beyond it (a distance).
    var slice_after = -3.4e38;
    var pc_last = false;
    // The block the march is in (handed over across interfaces) and the one the segment leaves.
    var b = st.block;
    var b_out = 0u;
    var span = vec2<f32>(0.0);
    var uvw_out = vec3<f32>(0.0);
    // BOUNDARY_POINTS_ONLY: the field at the segment's in and out points (`segment_fields`).
    var s_in = 0.0;
    var s_out = 0.0;
    // The segment ends on a clipping plane (a Newton sample there, not its out point).
    var cut_out = false;
    if i > 0u {
        if voxelized {
            span = box;
        } else {
            let sg = segments[slot * MAX_SEGMENTS + seg];
            span = clip_span(vec2<f32>(sg.lambda_in, sg.lambda_out), clip);
            cut_out = span.y < sg.lambda_out;
            b_out = u32(sg.block_out);
            uvw_out = sg.uvw_out;
            s_out = sg.field_out;
        }
    }
    // Hybrids and LOD: the grid level in use (0 = spline); thick: the last sample was a grid one.
    var level = st.level;
    if samples == 0u {
        level = select(0u, 1u, METHOD == M_VOXELIZED || METHOD == M_THIN || METHOD == M_THICK);
    }
    var after_grid = (st.flags & MS_AFTER_GRID) != 0u;
    var max_level = st.max_level;
    let budget = samples + mp.chunk_samples;
    var paused = false;
    // This segment starts on a clipping plane.
    var cut_in = false;
    // Interfaces the current sample crossed (march.rs `sample_across`: each crossing a turn of
    // this loop for the same sample), and in this chunk (they count towards its budget).
    var crossings = 0u;
    var turns = 0u;
    // The face of `b` the current sample came in by (6: none), never its way out.
    var entered = 6u;
    // One flat loop, one sample an iteration, with one spline site (Newton, or no iteration at a
    // segment's in and out points) and one grid site: lavapipe runs every instruction of the
    // body for every iteration, so each extra call site would cost every sample.
    loop {
        if seg >= n_segs || acc.alpha >= early {
            break;
        }
        if samples >= mp.max_samples {
            capped = 1u;
            break;
        }
        if samples + turns >= budget && crossings == 0u && !refining {
            paused = true;
            break;
        }
        if i == 0u && crossings == 0u {
            if voxelized {
                // The grid box has no in point from the spline: start at its first sample.
                span = box;
                have_prev = false;
                slice_after = -3.4e38;
                i = 1u;
            } else {
                let sg = segments[slot * MAX_SEGMENTS + seg];
                span = clip_span(vec2<f32>(sg.lambda_in, sg.lambda_out), clip);
                cut_in = span.x > sg.lambda_in;
                cut_out = span.y < sg.lambda_out;
                b = u32(sg.block);
                b_out = u32(sg.block_out);
                p = sg.uvw_in;
                uvw_out = sg.uvw_out;
                s_in = sg.field_in;
                s_out = sg.field_out;
                have_prev = false;
                slice_after = -3.4e38;
                after_grid = false;
                if CLIP_PLANES > 0u && !(span.x <= span.y) {
                    // Clipped away.
                    seg += 1u;
                    continue;
                }
            }
        }
        let first = i == 0u;
        let along = f32(i) * step;
        var last = !first && along >= span.y - span.x;
        var t = min(along, span.y - span.x);
        if surfaces && refining {
            t = probe_t;
            last = false;
        } else if surfaces && SLICES > 0u && !first {
            // A slice before this sample: the sample moves onto it (the ray ends there); found
            // once per sample, not again on its crossings.
            if crossings == 0u {
                // grid_march.rs `grid_slice_ahead`.
                let a_t = select(0.0, pa.t, have_prev);
                var l0 = span.x + a_t;
                var closed = a_t == 0.0;
                if slice_after >= l0 {
                    l0 = slice_after;
                    closed = false;
                }
                let sl = slice_ahead(view.eye, d, l0, span.x + t, closed, mp.newton_tol);
                on_slice = u32(sl.y);
                slice_l = sl.x;
                slice_t = clamp(sl.x - span.x, a_t, t);
            }
            if on_slice < MAX_SLICES {
                t = slice_t;
                last = false;
            }
        }
        let g = view.eye + (span.x + t) * d;
        // Which source this sample uses: 0 = spline (Newton), l >= 1 = grid level l - 1.
        var use_level = 0u;
        if first {
            use_level = 0u;
        } else if surfaces && refining {
            // A probe samples the source of the sample that ends its interval.
            use_level = pc.level;
        } else if METHOD == M_HYBRID_THIN || METHOD == M_HYBRID_THICK || METHOD == M_HYBRID_VOXELIZED {
            if level == 0u {
                // Per block where its bounds decide it, else per sample.
                let decided = tile_patches[mp.criteria_at + b];
                if decided == CRITERION_GRID || (decided == CRITERION_PER_SAMPLE && pixel_radius(g) > voxel_diagonal(0u)) {
                    level = 1u;
                }
            }
            use_level = level;
        } else if METHOD == M_LOD {
            level = lod_level(g, level);
            use_level = level;
        } else if METHOD != M_DIRECT {
            use_level = 1u;
        }
        // The in and out points are the spline's for every method but the voxelized ones (once
        // on the grid).
        let spline_out = last && !voxelized && !cut_out
            && !(METHOD == M_HYBRID_VOXELIZED && use_level > 0u);
        let boundary = first || spline_out;
        var x = g;
        var s = 0.0;
        var light = vec2<f32>(1.0, 0.0);
        // The field's derivative along the ray (HERMITE).
        var slope = 0.0;
        // The field's world gradient (isosurfaces; SHADING and HERMITE use it too).
        var grad = vec3<f32>(0.0);
        // The parameter whose field the sample shows (isosurfaces: a probe's seed).
        var sample_p = p;
        var valid = true;
        // (Never for the voxelized method: with METHOD a constant its kernel then carries no
        // spline code, whose texel fetches would cost it even untaken.)
        var spline = !voxelized && (boundary || use_level == 0u) && !deciding;
        // Thick: a spline sample where the grid has no data.
        var fallback = false;
        if METHOD != M_DIRECT && !spline && !deciding {
            var gs = grid_sample(g, use_level - 1u);
            // The hierarchy: a coarse sample that touches the boundary is invalid; finer levels
            // are tried before the spline (they are pixel-accurate here as well).
            if METHOD == M_LOD {
                while gs.y == 0.0 && use_level > 1u {
                    use_level -= 1u;
                    gs = grid_sample(g, use_level - 1u);
                }
            }
            if gs.y > 0.0 {
                s = gs.x;
                if SHADING || HERMITE || ISOSURFACES > 0u {
                    grad = grid_gradient(g, gs.x, use_level - 1u);
                    if SHADING {
                        light = light_of(grad, d);
                    }
                    slope = dot(grad, d);
                }
                grid_samples += 1u;
                // (A probe leaves the ray's state alone: grid_march.rs `grid_probe`.)
                after_grid = after_grid || !refining;
                max_level = max(max_level, use_level);
            } else if (METHOD == M_THICK || METHOD == M_HYBRID_THICK || METHOD == M_LOD) && !refining {
                spline = true;
                fallback = true;
            } else {
                // Thin and voxelized: skip; the distance joins the next valid sample's interval.
                valid = false;
            }
        }
        if spline {
            // Newton from the last spline parameter (cap, tolerance, pixel-frustum stop); after
            // grid samples (thick) with 16 iterations and no frustum stop (thesis 5.2.1); at the
            // in and out points no iteration: the point of the known parameter.
            var iters = mp.newton_iters;
            var frustum = select(0.0, pixel_radius(g), mp.frustum_stop != 0u);
            if fallback && after_grid {
                iters = 16u;
                frustum = 0.0;
            }
            if first && cut_in {
                // A cut face: Newton from the boundary's parameter onto the plane.
                iters = CUT_NEWTON_ITERS;
                frustum = 0.0;
            } else if boundary {
                iters = 0u;
            } else if surfaces && refining {
                // A probe: the field exactly there (no frustum stop), from a seed within a step.
                frustum = 0.0;
            } else if surfaces && on_slice < MAX_SLICES {
                // A slice: the field exactly there, as at a cut face.
                iters = CUT_NEWTON_ITERS;
                frustum = 0.0;
            }
            let seed = select(p, uvw_out, spline_out);
            if spline_out {
                b = b_out;
            }
            // The parameter whose field the sample shows, and the map's Jacobian there.
            var field_p = seed;
            var jac = mat3x3<f32>();
            if BOUNDARY_POINTS_ONLY {
                // Thin: a spline sample is an in or out point, whose parameter pass 1 found and
                // whose point is the hit (x = g); without a gradient nothing needs phi there,
                // and `segment_fields` evaluated the field there.
                p = seed;
            } else {
                let inv = invert_newton(blocks[b].geometry, g, seed, iters, max(mp.newton_tol, frustum), 4u);
                p = inv.uvw;
                // An in or out point (no iteration) is its hit, as with BOUNDARY_POINTS_ONLY.
                x = select(inv.point, g, boundary && !(first && cut_in));
                jac = inv.jac;
                field_p = p;
                if frustum > 0.0 && !spline_out && inv.status == INV_INSIDE {
                    // Stopped at the pixel frustum: the field one unchecked Newton step closer to
                    // g (not at the in point: its parameter is the boundary's), the next sample
                    // seeded one step ahead (raycast.rs `sample_newton`, `march_segment`).
                    let r = refine_parameter(blocks[b].geometry, g, mp.step * d, inv);
                    if !boundary {
                        // The refined sample is g's: its field and its interval's end (Newton's
                        // point may lag up to the radius behind, a whole step where the seed is
                        // a step away and the radius larger).
                        field_p = r.field;
                        x = g;
                    }
                    p = r.next_seed;
                }
                // Ended on an interface face: the same sample again in the neighbour, from the
                // face point (march.rs `sample_across`).
                // `&`, not `&&`: a branch on the uniform alone would be specialised per dispatch
                // by lavapipe (tests/shaders.rs).
                if (mp.boundary_only != 0u) & (!boundary || (first && cut_in)) & (crossings < MAX_CROSSINGS) {
                    // march.rs `NewtonSample::step`: where the sample was going.
                    let j = inv.jac;
                    let step = inverse3(j, determinant(j)) * (g - inv.point);
                    let f = exit_face(b, field_p, step, entered);
                    if f < 6u {
                        p = across_param(b, f, field_p);
                        entered = (blocks[b].topology[f] >> 3u) & 7u;
                        b = blocks[b].topology[f] >> 6u;
                        crossings += 1u;
                        turns += 1u;
                        continue;
                    }
                }
                crossings = 0u;
                entered = 6u;
            }
            if BOUNDARY_POINTS_ONLY {
                s = select(s_in, s_out, spline_out);
            } else if SHADING || HERMITE || ISOSURFACES > 0u {
                let fg = shown_field_grad(blocks[b], field_p);
                s = fg.x;
                grad = world_gradient(jac, fg.yzw);
                if SHADING {
                    light = light_of(grad, d);
                }
                slope = dot(grad, d);
            } else {
                s = shown_field(blocks[b], field_p);
            }
            sample_p = field_p;
            spline_samples += 1u;
            after_grid = after_grid && refining;
        }
        if (HERMITE || surfaces) && !(abs(slope) < 3.4e38) {
            // A singular Jacobian's overflow: no slope rather than a non-finite scalar.
            slope = 0.0;
        }
        if deciding {
            turns += 1u;
        } else {
            samples += 1u;
        }
        if surfaces && !valid && !refining && on_slice < MAX_SLICES {
            // No grid data on the slice here: the same sample again, the slice passed
            // (grid_march.rs `march_ray`).
            slice_after = slice_l;
            on_slice = MAX_SLICES;
            continue;
        }
        if surfaces && have_prev && (valid || refining) {
            var m = Probe(x, t, grad, s, sample_p, slope, light, b, select(use_level, 0u, spline));
            if !valid {
                // A grid probe without data: the interval's linear interpolation
                // (grid_march.rs `grid_probe`).
                m = volume_point(pstart, pc, t);
            }
            // The refinement's next move; `probed`: its first decision is the probe's, between
            // pa and m (one site of `decide` in the kernel).
            var mv = Step(STEP_VOLUME, 0u, 0.0);
            var probed = false;
            if deciding {
                // A turn of moves alone, after a surface.
                deciding = false;
                refining = false;
            } else if refining {
                refining = false;
                probed = true;
            } else {
                pc = m;
                pstart = pa;
                pv = pa;
                pc_seed = p;
                pc_last = last;
                pe = pc;
                at_end = true;
                probes = 0u;
            }
            // The refinement's moves up to its next probe, a surface, or the interval's end; one
            // compositing a turn (a surface's turn is followed by one of moves alone).
            loop {
                var q = pe;
                if probed {
                    q = m;
                }
                if ISOSURFACES > 0u && (probed || probes < MAX_PROBES) {
                    mv = decide(pa, q, surface_tolerance(pixel_radius(pa.x), span.x + pa.t));
                } else {
                    mv = Step(STEP_VOLUME, 0u, 0.0);
                }
                if probed {
                    // The probe: the bracket's end where the part before it holds a surface (or
                    // a pair of roots), else the bracket's start.
                    probed = false;
                    if mv.kind == STEP_VOLUME {
                        pa = m;
                        continue;
                    }
                    pe = m;
                    at_end = false;
                    if probes >= MAX_PROBES {
                        mv = Step(STEP_VOLUME, 0u, 0.0);
                    }
                }
                if mv.kind != STEP_VOLUME || at_end {
                    break;
                }
                pa = pe;
                pe = pc;
                at_end = true;
            }
            if mv.kind == STEP_PROBE {
                probes += 1u;
                probe_t = mv.t;
                refining = true;
                p = pc.param;
                b = pc.block;
                continue;
            }
            if mv.kind == STEP_SURFACE {
                let e = surface_point(pa, pe, mv.t, view.isosurfaces[mv.iso].value);
                let at = volume_point(pstart, pc, mv.t);
                acc = composite_probes(acc, pv, at);
                pv = at;
                acc = composite_surface(acc, surface_color(isosurface_rgb(mv.iso), e.grad, d), view.isosurfaces[mv.iso].color.a);
                pa = e;
                refining = true;
                deciding = true;
                continue;
            }
            acc = composite_probes(acc, pv, pc);
            // The interval is done: pc is the previous sample, its seed the next one's.
            p = pc_seed;
            b = pc.block;
            if on_slice < MAX_SLICES {
                let sl = view.slices[on_slice];
                acc = composite_surface(acc, surface_color(transfer(pc.s).rgb, sl.normal, d), 1.0);
            }
            pa = pc;
            x_prev = pc.x;
            s_prev = pc.s;
            light_prev = pc.light;
            slope_prev = pc.slope;
            last = pc_last;
        } else if valid {
            if have_prev {
                let ds = length_of(x - x_prev);
                if PRE_INTEGRATED {
                    let lt = 0.5 * (light_prev + light);
                    let next = composite_segment(acc, preintegrated(s_prev, s), lt, ds);
                    if next.alpha < mp.early_alpha {
                        acc = next;
                    } else {
                        // The interval where the ray stops: supersampled (mp.feature_size is the
                        // feature size), so that the sub-step reaching the limit takes the rest.
                        acc = composite_interval(acc, s_prev, s, slope_prev, slope, light_prev, light, ds);
                    }
                } else {
                    acc = composite_interval(acc, s_prev, s, slope_prev, slope, light_prev, light, ds);
                }
            }
            x_prev = x;
            s_prev = s;
            light_prev = light;
            slope_prev = slope;
            have_prev = true;
            pa = Probe(x, t, grad, s, sample_p, slope, light, b, select(use_level, 0u, spline));
            if surfaces && on_slice < MAX_SLICES {
                // The ray's first sample lies on a slice (the voxelized method's, in the grid box).
                let sl = view.slices[on_slice];
                acc = composite_surface(acc, surface_color(transfer(s).rgb, sl.normal, d), 1.0);
            }
        }
        if last {
            seg += 1u;
            i = 0u;
        } else {
            var next = i + 1u;
            if SKIP_EMPTY {
                // How far the sample's point may lie from g: Newton's tolerance (the frustum
                // radius is added at the brick's exit), or the voxel diagonal of a grid sample
                // from level 0 (coarser levels do not jump: their diagonal is at least twice
                // as large, and a dynamic index into the level table costs lavapipe more per
                // sample than the jump saves).
                var bound = mp.newton_tol;
                if !spline {
                    bound = select(3.4e38, gp.voxel_diagonals[0].x, use_level == 1u);
                }
                next = max(next, skip_target(g, d, span, i, bound, valid));
            }
            i = next;
        }
    }
    let flags = capped | select(MS_DONE, 0u, paused) | select(0u, MS_AFTER_GRID, after_grid)
        | (pa.level << MS_LEVEL_SHIFT);
    march_state[slot] = MarchState(
        acc.rgb,
        acc.alpha,
        p,
        s_prev,
        x_prev,
        select(0.0, 1.0, have_prev),
        seg,
        i,
        samples,
        flags,
        spline_samples,
        grid_samples,
        level,
        max_level,
        light_prev,
        slope_prev,
        b,
        pa.grad,
        pa.t,
        pa.param,
        pa.block,
    );
    if paused {
        atomicAdd(&active_rays, 1u);
        return;
    }
    let truncated = select(STATS_TRUNCATED, 0u, seg >= n_segs || acc.alpha >= early || capped != 0u);
    let bg = view.background;
    let rest = 1.0 - acc.alpha;
    colors[pixel] = vec4<f32>(acc.rgb + rest * bg.rgb, acc.alpha + rest * bg.a);
    ray_stats[pixel] = vec4<u32>(samples, spline_samples, grid_samples, capped | (max_level << 1u) | truncated);
}
