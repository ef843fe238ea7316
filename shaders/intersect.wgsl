// Pass 1, `intersect_pixels`: every pixel's ray against the boundary faces' sub-patches (the
// twin of crates/isovox-core/src/intersect.rs), the hits refined by Newton on the exact face,
// sorted by depth, de-duplicated per block and paired into in/out segments per block.
//
// The GPU runs intersect.rs's algorithm with the tangent seeds as a second pass, only for pixels
// where the centre seeds left a block with an odd hit count: in f32 the extra seeds at a fold also
// converge to near-misses (rays passing within the f32 tolerance of a silhouette), so running them
// everywhere adds unpaired hits; the CPU reference runs them everywhere (f64, tolerance 1e-10 of
// the model size).

//#import faces
//#import raycast

const MAX_HITS: u32 = 32u;
// Patches whose box a ray crosses, per batch of the intersection pass.
const CANDIDATES: u32 = 16u;

// intersect.rs constants.
const POLISH_ITERS: u32 = 2u;
const MAX_HALVINGS: u32 = 6u;
const RESIDUAL_FLOOR_ULPS: f32 = 8.0;
const TANGENT_COS: f32 = 1e-4;
// intersect.rs `DEGENERATE_NORMAL`.
const DEGENERATE_NORMAL: f32 = 1e-6;
// f32::EPSILON (2^-23).
const F32_EPSILON: f32 = 1.1920929e-7;
// intersect.rs `BORDER_EPS` for f32 (the CPU's is 1e-9).
const BORDER_EPS: f32 = 1e-6;

// intersect.rs `patch_interval` (`ray_box` and `OrientedBox::ray_interval`): (lambda in,
// lambda out, 1) or z = 0 for no hit. `o` is any point of the ray (lambda measured from it),
// `near` relative to it.
fn patch_interval(pa: Patch, o: vec3<f32>, d: vec3<f32>, near: f32) -> vec3<f32> {
    let b = slab_interval(pa.bbox_min.xyz, pa.bbox_max.xyz, o, d);
    // The oriented box, in its frame.
    let e2 = pa.normal.xyz;
    let e0 = pa.obb_axis.xyz;
    let frame = transpose(mat3x3<f32>(e0, cross(e2, e0), e2));
    let lo = vec3<f32>(pa.obb_centre.w, pa.obb_extent.x, pa.obb_extent.z);
    let hi = vec3<f32>(pa.obb_axis.w, pa.obb_extent.y, pa.obb_extent.w);
    let ob = slab_interval(lo, hi, frame * (o - pa.obb_centre.xyz), frame * d);
    let l_in = max(max(b.x, ob.x), near);
    let l_out = min(b.y, ob.y);
    return vec3<f32>(l_in, l_out, select(0.0, 1.0, l_out >= l_in));
}

// intersect.rs `ray_box`: the ray's (lambda in, lambda out) in the box [lo, hi] (in > out: none).
fn slab_interval(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-30), d == vec3<f32>(0.0));
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    return vec2<f32>(
        max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z)),
        min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z)),
    );
}

// intersect.rs `owns`: closed below, open above except at the face's upper end, widened by
// BORDER_EPS of the extent (f32: larger than the CPU's 1e-9).
fn owns(pa: Patch, st: vec2<f32>) -> bool {
    let eps = BORDER_EPS * (pa.st.zw - pa.st.xy);
    let at_end = vec2<bool>((pa.info.w & 1u) != 0u, (pa.info.w & 2u) != 0u);
    let below_hi = select(st < pa.st.zw + eps, st <= pa.st.zw + eps, at_end);
    return all(st >= pa.st.xy - eps) && all(below_hi);
}

// intersect.rs `near_tangent`.
fn near_tangent(pa: Patch, d: vec3<f32>) -> bool {
    return pa.normal.w >= 1.0 || abs(dot(pa.normal.xyz, d)) <= pa.normal.w;
}

// intersect.rs `TANGENT_SEEDS`: corners and edge midpoints, in the sub-patch's local coordinates.
fn tangent_seed(j: u32) -> vec2<f32> {
    var seeds = array<vec2<f32>, 8>(
        vec2<f32>(0.0, 0.0), vec2<f32>(0.5, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 0.5),
        vec2<f32>(1.0, 0.5), vec2<f32>(0.0, 1.0), vec2<f32>(0.5, 1.0), vec2<f32>(1.0, 1.0),
    );
    return seeds[j];
}

// intersect.rs `newton`: F(a, b, lambda) = P(a, b) - (o + lambda d) on the Bezier form of patch
// k's element in the element's coordinates (`seed` in the sub-patch's), damped, (a, b) clamped to
// the element [0, 1]^2 with frozen coordinates,
// POLISH_ITERS more steps after convergence, ended at a stationary point that is no root
// (mp.stop_at_stationary, intersect.rs `stop_at_stationary`), one evaluation site. Returns (lambda, s, t, 1) (face
// parameters), or w = 0 if it did not converge, and the surface there (the caller's normal; no
// second evaluation).
// `o` is a point on the ray near the patch (the caller's origin moved to the patch box), so that
// f32 keeps its precision for a camera far away; `near` is relative to it.
struct RayRoot {
    root: vec4<f32>,
    at: SurfacePoint,
}

fn ray_newton(k: u32, o: vec3<f32>, d: vec3<f32>, seed: vec2<f32>, lambda0: f32, near: f32) -> RayRoot {
    let lo = vec2<f32>(0.0);
    let hi = vec2<f32>(1.0);
    let pk = patch_at(k);
    let ext = max(pk.element.zw - pk.element.xy, vec2<f32>(1e-30));
    var tol = mp.isect_tol;
    // The seed (sub-patch coordinates) in the element's coordinates.
    let local = (mix(pk.st.xy, pk.st.zw, seed) - pk.element.xy) / ext;
    var x = vec3<f32>(clamp(local, lo, hi), lambda0);
    var fr = 3.4e38;
    var step = vec3<f32>(0.0);
    var h = 0.0;
    var halvings = 0u;
    var iterations = 0u;
    var polish = 0u;
    var best: SurfacePoint;
    var cp: PatchCoefs;
    load_patch(k, &cp);
    loop {
        let cand = vec3<f32>(clamp(x.xy + h * step.xy, lo, hi), x.z + h * step.z);
        let e = patch_eval(k, &cp, cand.xy);
        let r = o + cand.z * d - e.point;
        let fc = dot(r, r);
        if fc < fr {
            x = cand;
            fr = fc;
            best = e;
            // In the face parameters st = mix(element lo, element hi, ab) (S_s = P_a / extent).
            let st = mix(pk.element.xy, pk.element.zw, x.xy);
            let floor = RESIDUAL_FLOOR_ULPS * F32_EPSILON
                * (length(e.ds) / ext.x * max(abs(st.x), 1.0) + length(e.dt) / ext.y * max(abs(st.y), 1.0) + length(e.point));
            tol = max(mp.isect_tol, floor);
            let converged = sqrt(fr) <= tol;
            if converged {
                polish += 1u;
            }
            if polish > POLISH_ITERS || (!converged && iterations >= mp.isect_iters) {
                break;
            }
            iterations += 1u;
            let jac = mat3x3<f32>(e.ds, e.dt, -d);
            var free = vec3<bool>(true);
            step = newton_step(jac, r, free);
            for (var sweep = 0u; sweep < 2u; sweep++) {
                let at_lo = (x.xy <= lo) & (step.xy < vec2<f32>(0.0));
                let at_hi = (x.xy >= hi) & (step.xy > vec2<f32>(0.0));
                let freeze = free.xy & (at_lo | at_hi);
                if !any(freeze) {
                    break;
                }
                free = vec3<bool>(free.xy & !freeze, true);
                step = newton_step(jac, r, free);
            }
            // intersect.rs `stop_at_stationary` (mp.stop_at_stationary): a step that would move the residual
            // by at most tol and at most STATIONARY_RATIO of it ends a run that has not
            // converged (a miss). `&`, not `&&`: a branch on the uniform alone would be
            // specialised per dispatch by lavapipe (tests/shaders.rs).
            let still = length(jac * step) <= min(tol, STATIONARY_RATIO * length(r));
            if (mp.stop_at_stationary > 0.0) & !converged & still {
                break;
            }
            h = 1.0;
            halvings = 0u;
        } else {
            halvings += 1u;
            if halvings > MAX_HALVINGS || sqrt(fr) <= tol {
                break;
            }
            h *= 0.5;
        }
    }
    let ok = sqrt(fr) <= tol && x.z >= near;
    return RayRoot(vec4<f32>(x.z, mix(pk.element.xy, pk.element.zw, x.xy), select(0.0, 1.0, ok)), best);
}

// The volume parameter of a face point: the face's axis at its domain end, (s, t) on the others.
// intersect.rs `IntersectOptions::pairing_key`.
fn pairing_key(b: u32) -> u32 {
    return select(b, blocks[b].topology[6], mp.boundary_only != 0u);
}

fn face_uvw(b: Block, face: u32, st: vec2<f32>) -> vec3<f32> {
    let axis = face / 2u;
    let at_max = (face % 2u) == 1u;
    let fixed = select(domain_lo(b.geometry, axis), domain_hi(b.geometry, axis), at_max);
    if axis == 0u {
        return vec3<f32>(fixed, st.x, st.y);
    }
    if axis == 1u {
        return vec3<f32>(st.x, fixed, st.y);
    }
    return vec3<f32>(st.x, st.y, fixed);
}

@compute @workgroup_size(16, 16)
fn intersect_pixels(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let gid = tile_pixel(wg.x, lid.xy);
    let w = u32(view.width);
    let h = u32(view.height);
    if gid.x >= w || gid.y >= h {
        return;
    }
    let pixel = gid.x + w * gid.y;
    // The band's own index of the pixel: segments and march states are kept per band.
    let slot = pixel - mp.band_first_pixel;
    let o = view.eye;
    let d = pixel_ray(gid.x, gid.y);
    // The ray's point at lambda = l0 (the anchor's distance), from the anchor without
    // cancellation: eye + l0 d = anchor + l0 (d - forward), d - forward = q / n - forward |q|^2 /
    // (n (1 + n)). A camera 1e4 model sizes away would otherwise round o + l d to 1e-3 of the
    // model. The patch tests and Newton measure lambda from o0.
    let q = pixel_offset(gid.x, gid.y);
    let qq = dot(q, q);
    let nq = sqrt(1.0 + qq);
    let l0 = view.anchor_distance;
    let o0 = view.anchor + l0 * (q / nq - view.forward * (qq / (nq * (1.0 + nq))));
    // The hits, de-duplicated on insertion (sorted by depth after the loop).
    var hit_l: array<f32, 32>;
    var hit_b: array<u32, 32>;
    // What a hit is de-duplicated and paired by (intersect.rs `Hit::key`): its block, or its
    // block's conforming component where pass 1 intersects the boundary alone.
    var hit_k: array<u32, 32>;
    var hit_cos: array<f32, 32>;
    var hit_p: array<vec3<f32>, 32>;
    var hit_uvw: array<vec3<f32>, 32>;
    var hit_f: array<u32, 32>;
    var hit_st: array<vec2<f32>, 32>;
    var n_hits = 0u;
    var overflow = 0u;
    let merge = mp.merge_tol;
    // intersect.rs `start_hit`: a hit at `near` for each block that contains the eye (sorted by
    // block on the host), never the most grazing one; face 0xffffffff matches no real face.
    // `select(.., gid.y < h)` is the count itself (every invocation here has gid.y < h), but a
    // per-invocation value: a loop bound from the uniform alone makes lavapipe specialise and
    // look up the whole pass per dispatch (tests/shaders.rs).
    let n_starts = select(0u, min(u32(view.start_count), MAX_STARTS), gid.y < h);
    for (var q = 0u; q < n_starts; q++) {
        let sp = view.starts[q];
        hit_l[q] = mp.near;
        hit_b[q] = u32(sp.block);
        hit_k[q] = pairing_key(u32(sp.block));
        hit_cos[q] = 3.4e38;
        hit_p[q] = o + mp.near * d;
        hit_uvw[q] = sp.uvw;
        hit_f[q] = 0xffffffffu;
        hit_st[q] = sp.uvw.yz;
    }
    n_hits = n_starts;
    // One flat loop over (candidate c, seed j), fed in batches of up to CANDIDATES patches whose
    // boxes the ray crosses: j = 0 is the centre (kept if the patch owns the root), j = 0..7 in
    // the tangent pass the tangent seeds (any root on the face). A single Newton call site: a loop
    // around Newton inside another loop miscompiles on lavapipe. The box tests run in their own
    // tight loop: lavapipe executes a divergent loop body for every lane whatever its mask, so a
    // box test that shared the Newton body would cost a whole Newton iteration.
    // Pass 0 runs the centre seeds of every patch; pass 1 (only where pass 0 left a block with
    // an odd hit count, and `tangent_seeds` is on) the tangent seeds of the nearly tangent
    // patches. The CPU reference runs both everywhere; in f32 the extra seeds also converge to
    // near-misses at folds, so the GPU pays for them (and risks them) only where a root is
    // evidently missing.
    let range = tile_ranges[gid.x / TILE + mp.tiles_x * (gid.y / TILE)];
    if range.y == 0u && n_starts == 0u {
        // No patch near this pixel's tile and the eye outside every block: no segment.
        seg_info[pixel] = SegmentInfo();
        return;
    }
    var cand_k: array<u32, CANDIDATES>;
    var cand_l: array<f32, CANDIDATES>;
    var n_cand = 0u;
    var c = 0u;
    var k = 0u;
    var j = 0u;
    var tangent_pass = false;
    var finished = false;
    loop {
        if c >= n_cand {
            if k >= range.y {
                if tangent_pass || mp.tangent_seeds == 0u {
                    finished = true;
                    break;
                }
                var odd = false;
                for (var q = 0u; q < n_hits; q++) {
                    var count = 0u;
                    for (var r = 0u; r < n_hits; r++) {
                        count += select(0u, 1u, hit_k[r] == hit_k[q]);
                    }
                    odd = odd || (count % 2u) == 1u;
                }
                if !odd {
                    finished = true;
                    break;
                }
                tangent_pass = true;
                k = 0u;
            }
            // The next batch: the patches after k whose box the ray crosses (in the tangent pass
            // only the nearly tangent ones), in tile-list order.
            n_cand = 0u;
            c = 0u;
            j = 0u;
            while k < range.y && n_cand < CANDIDATES {
                let pb = patch_at(tile_patches[range.x + k]);
                let iv = patch_interval(pb, o0, d, mp.near - l0);
                if iv.z != 0.0 && (!tangent_pass || near_tangent(pb, d)) {
                    cand_k[n_cand] = k;
                    cand_l[n_cand] = 0.5 * (iv.x + iv.y);
                    n_cand += 1u;
                }
                k += 1u;
            }
            continue;
        }
        let pk = tile_patches[range.x + cand_k[c]];
        let pa = patch_at(pk);
        let l_mid = cand_l[c];
        let seed = select(vec2<f32>(0.5), tangent_seed(j), tangent_pass);
        let centre = !tangent_pass;
        j += 1u;
        if centre || j >= 8u {
            c += 1u;
            j = 0u;
        }
        // Newton from a ray origin moved to the patch (f32 precision for distant cameras).
        // l_mid is relative to o0: the patch box test, Newton and its near limit all work on
        // model-sized distances from o0.
        let local = ray_newton(pk, o0 + l_mid * d, d, seed, 0.0, mp.near - l0 - l_mid);
        let root = vec4<f32>(l0 + l_mid + local.root.x, local.root.yzw);
        // intersect.rs: the centre seed's root only where the patch owns it, a tangent seed's
        // anywhere on the face.
        let keep = root.w != 0.0 && (!centre || owns(pa, root.yz));
        if !keep {
            continue;
        }
        let b = pa.info.y;
        let key = pairing_key(b);
        let e = local.at;
        let point = e.point;
        // intersect.rs `hit_normal`: at a collapsed point (a cap's centre) the sub-patch's normal
        // at its centre.
        let raw = cross(e.ds, e.dt);
        let scale = length(e.ds) + length(e.dt);
        let n = select(pa.normal.xyz, raw, length(raw) > DEGENERATE_NORMAL * scale * scale);
        let nl = length(n);
        let cos_theta = select(0.0, dot(n, d) / nl, nl > 0.0);
        // Duplicates: the same block within merge_tol, or the same face at (nearly) the same
        // (s, t) (f32: two runs that converge to one grazing root can lie further apart along the
        // ray than merge_tol, but not in (s, t)).
        let st_merge = 1e-5 * vec2<f32>(pa.bbox_min.w, pa.bbox_max.w);
        let fid = pa.info.x;
        // intersect.rs: a duplicate keeps the least grazing |cos theta| of the two (a ray
        // through an edge of a face it runs along is transversal to the other face).
        var dup = false;
        for (var q = 0u; q < n_hits; q++) {
            if hit_k[q] == key && (length(hit_p[q] - point) <= merge || (hit_f[q] == fid && all(abs(hit_st[q] - root.yz) <= st_merge))) {
                dup = true;
                if abs(cos_theta) > abs(hit_cos[q]) {
                    hit_cos[q] = cos_theta;
                }
            }
        }
        if dup {
            continue;
        }
        if n_hits >= MAX_HITS {
            overflow += 1u;
            continue;
        }
        let uvw = face_uvw(blocks[b], pa.info.z, root.yz);
        hit_f[n_hits] = fid;
        hit_st[n_hits] = root.yz;
        hit_l[n_hits] = root.x;
        hit_b[n_hits] = b;
        hit_k[n_hits] = key;
        hit_cos[n_hits] = cos_theta;
        hit_p[n_hits] = point;
        hit_uvw[n_hits] = uvw;
        n_hits += 1u;
    }
    // Hits in depth order, ties: lower block first (stable: a tie keeps the order found, as
    // intersect.rs's insertion). Sorted once here, not on every insertion: lavapipe runs the
    // loop body above in full for each (patch, seed) of any lane.
    for (var a = 1u; a < n_hits; a++) {
        let kl = hit_l[a];
        let kb = hit_b[a];
        let kk = hit_k[a];
        let kc = hit_cos[a];
        let kp = hit_p[a];
        let ku = hit_uvw[a];
        let kf = hit_f[a];
        let ks = hit_st[a];
        var pos = a;
        while pos > 0u && (hit_l[pos - 1u] > kl || (hit_l[pos - 1u] == kl && hit_b[pos - 1u] > kb)) {
            hit_l[pos] = hit_l[pos - 1u];
            hit_b[pos] = hit_b[pos - 1u];
            hit_k[pos] = hit_k[pos - 1u];
            hit_cos[pos] = hit_cos[pos - 1u];
            hit_p[pos] = hit_p[pos - 1u];
            hit_uvw[pos] = hit_uvw[pos - 1u];
            hit_f[pos] = hit_f[pos - 1u];
            hit_st[pos] = hit_st[pos - 1u];
            pos -= 1u;
        }
        hit_l[pos] = kl;
        hit_b[pos] = kb;
        hit_k[pos] = kk;
        hit_cos[pos] = kc;
        hit_p[pos] = kp;
        hit_uvw[pos] = ku;
        hit_f[pos] = kf;
        hit_st[pos] = ks;
    }
    // The loop above ends only once every patch is done: anything else is the driver's loop
    // limit (lavapipe), reported in bit 31 of seg_info.lost.
    let cut = select(STATS_TRUNCATED, 0u, finished);
    // intersect.rs `pair_segments`: per block in depth order. Where the transversal hits
    // (|cos theta| > TANGENT_COS) are even, the tangent ones are touches and dropped; else an
    // odd count drops the most grazing hit (smallest |cos theta|, ties: the later one) and
    // counts it.
    var used: array<bool, 32>;
    // Per hit: 1 + the hit that closes the segment it opens (0, WGSL's initial value: none).
    var closer: array<u32, 32>;
    var unpaired = 0u;
    for (var q = 0u; q < n_hits; q++) {
        if used[q] {
            continue;
        }
        var count = 0u;
        var transversal = 0u;
        var drop = MAX_HITS;
        var drop_cos = 3.4e38;
        for (var r = q; r < n_hits; r++) {
            if hit_k[r] == hit_k[q] {
                count += 1u;
                let c = abs(hit_cos[r]);
                transversal += select(0u, 1u, c > TANGENT_COS);
                if c <= drop_cos {
                    drop = r;
                    drop_cos = c;
                }
            }
        }
        if (transversal % 2u) == 0u {
            for (var r = q; r < n_hits; r++) {
                if hit_k[r] == hit_k[q] && abs(hit_cos[r]) <= TANGENT_COS {
                    used[r] = true;
                }
            }
        } else if (count % 2u) == 1u {
            used[drop] = true;
            unpaired += 1u;
        }
        // Mark this block's hits as handled by pairing them now: (1st, 2nd), (3rd, 4th), ...
        var open = MAX_HITS;
        for (var r = q; r < n_hits; r++) {
            if hit_k[r] != hit_k[q] || used[r] {
                continue;
            }
            used[r] = true;
            if open == MAX_HITS {
                open = r;
            } else {
                closer[open] = r + 1u;
                open = MAX_HITS;
            }
        }
    }
    // The segments in the order of the hits that open them: the hits are sorted by (lambda,
    // block), so this is intersect.rs's order (lambda in, ties by block) with no sort of the
    // segments (a sort in the storage buffer is slow on lavapipe), and past
    // MAX_SEGMENTS the nearest ones are kept.
    for (var r = 0u; r < n_hits; r++) {
        if closer[r] != 0u {
            let e = closer[r] - 1u;
            pair_store(slot, hit_l[r], hit_l[e], hit_b[r], hit_b[e], hit_uvw[r], hit_uvw[e]);
        }
    }
    let n_segs = min(n_pairs, MAX_SEGMENTS);
    seg_info[pixel] = SegmentInfo(n_segs, overflow, unpaired, (n_pairs - n_segs) | cut);
    n_pairs = 0u;
}

// Pairs written by `pair_store` for the current invocation (reset at the end of the pass).
var<private> n_pairs: u32 = 0u;

fn pair_store(slot: u32, l_in: f32, l_out: f32, block: u32, block_out: u32, uvw_in: vec3<f32>, uvw_out: vec3<f32>) {
    if n_pairs < MAX_SEGMENTS {
        segments[slot * MAX_SEGMENTS + n_pairs] = GpuSegment(l_in, l_out, f32(block), f32(block_out), uvw_in, 0.0, uvw_out, 0.0);
    }
    n_pairs += 1u;
}
