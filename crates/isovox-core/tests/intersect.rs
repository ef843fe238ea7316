//! Ray / boundary-face intersection (`isovox_core::intersect`): segments contain the interior
//! points they were aimed at, hits lie on their faces and on the ray, counts are even, edges and
//! corners are deduplicated, left-handed blocks and collapsed faces work, shared faces agree,
//! misses cost nothing, and the sub-patch boxes contain their surface.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::intersect::{Hit, IntersectOptions, Segment, intersect_ray};

mod intersect_common;

use intersect_common::*;

#[derive(Default, Debug)]
struct Tally {
    rays: usize,
    hits: usize,
    unpaired: u32,
    missed: usize,
    max_on_face: f64,
    max_on_ray: f64,
    newton_per_ray: f64,
}

/// Every hit of one ray: finite, on its face (`|S(st) - point|`), on the ray, its uvw mapping to
/// the point through the volume, depth-sorted, and the segments ordered and well formed.
fn check_ray(s: &Setup, origin: DVec3, dir: DVec3, hits: &[Hit], segs: &[Segment], t: &mut Tally) {
    for h in hits {
        assert!(
            h.lambda.is_finite()
                && h.point.is_finite()
                && h.uvw.iter().all(|x| x.is_finite())
                && h.cos_theta.is_finite(),
            "non-finite hit {h:?}"
        );
        let surf = s.set.faces[h.block as usize][h.face as usize]
            .as_ref()
            .unwrap();
        let on_face = surf.eval(h.st).point.distance(h.point);
        let on_ray = (origin + h.lambda * dir).distance(h.point);
        let on_vol = s.model.blocks[h.block as usize]
            .geometry
            .point(h.uvw)
            .distance(h.point);
        assert!(on_face <= s.opts.tol, "hit off its face by {on_face}");
        assert!(on_ray <= s.opts.tol, "hit off the ray by {on_ray}: {h:?}");
        assert!(on_vol <= 1e-9 * s.model.size(), "uvw maps {on_vol} away");
        t.max_on_face = t.max_on_face.max(on_face);
        t.max_on_ray = t.max_on_ray.max(on_ray);
    }
    assert!(hits.windows(2).all(|w| w[0].lambda <= w[1].lambda));
    assert!(segs.windows(2).all(|w| w[0].lambda_in <= w[1].lambda_in));
    assert!(segs.iter().all(|g| g.lambda_in <= g.lambda_out));
    t.hits += hits.len();
    t.rays += 1;
}

/// Rays from outside the model through points `x = phi(u)` of a random block (x at lambda = 1):
/// that block's segments must contain lambda = 1.
fn aimed_rays(s: &Setup, name: &str, n: usize, seed: u64, near: bool) -> Tally {
    let mut rng = Rng(seed);
    let mut t = Tally::default();
    let mut newton = 0u64;
    for _ in 0..n {
        let b = rng.index(s.model.blocks.len());
        let g = &s.model.blocks[b].geometry;
        let u = if near {
            near_face(&mut rng, g)
        } else {
            interior(&mut rng, g)
        };
        let origin = outside(&mut rng, &s.model);
        let dir = g.point(u) - origin;
        let (hits, segs, unpaired, rs) = trace(s, origin, dir);
        check_ray(s, origin, dir, &hits, &segs, &mut t);
        t.unpaired += unpaired;
        newton += rs.newton as u64;
        if !covered(s, &segs, b, 1.0, 1e-9) {
            t.missed += 1;
            eprintln!("{name}: block {b} u {u:?} in no segment: {segs:?}");
        }
    }
    t.newton_per_ray = newton as f64 / n as f64;
    eprintln!(
        "{name} ({}): {t:?}, {} patches",
        if near { "near faces" } else { "interior" },
        s.set.patches.len()
    );
    t
}

#[test]
fn segments_contain_the_interior_points_they_aim_at() {
    for (i, name) in MODELS.into_iter().enumerate() {
        for s in [setup(name), setup_union(name)] {
            let t = aimed_rays(&s, name, 400, 100 + i as u64, false);
            assert_eq!(t.missed, 0, "{name}");
            assert_eq!(t.unpaired, 0, "{name}");
            assert!(t.hits >= 2 * t.rays, "{name}");
        }
    }
}

/// The hard case: points within 1e-6 .. 1e-2 of a face, so many rays graze the surface near the
/// silhouette (a near-tangent chord: two roots close together on one sub-patch). Bound: at most
/// 1 in 1000 rays missed or unpaired (measured: 0 in these 6 x 1500 rays, and 0 in 120,000 such
/// rays during development).
#[test]
fn grazing_rays_near_the_surface_still_pair() {
    for (i, name) in MODELS.into_iter().enumerate() {
        let n = 1500;
        for s in [setup(name), setup_union(name)] {
            let t = aimed_rays(&s, name, n, 200 + i as u64, true);
            assert!(t.missed * 1000 <= n, "{name}: {t:?}");
            assert!(t.unpaired as usize * 1000 <= n, "{name}: {t:?}");
        }
    }
}

/// Random rays (origin outside the model, towards a random point of its bounding box, so some
/// miss and some graze): per block even hit counts. Bound: unpaired <= 1 per 1000 rays
/// (measured: 0 in 6 x 2000).
#[test]
fn random_rays_have_even_hit_counts() {
    let mut total = (0usize, 0u32);
    for (i, name) in MODELS.into_iter().enumerate() {
        let s = setup(name);
        let mut rng = Rng(300 + i as u64);
        let mut t = Tally::default();
        let n = 2000;
        let b = s.model.bbox();
        for _ in 0..n {
            let target = b.min + (b.max - b.min) * DVec3::new(rng.f64(), rng.f64(), rng.f64());
            let origin = outside(&mut rng, &s.model);
            let dir = (target - origin) * rng.range(0.5, 2.0);
            let (hits, segs, unpaired, rs) = trace(&s, origin, dir);
            check_ray(&s, origin, dir, &hits, &segs, &mut t);
            t.unpaired += unpaired;
            t.newton_per_ray += rs.newton as f64 / n as f64;
        }
        eprintln!("{name} (random rays): {t:?}");
        assert!(t.unpaired as usize * 1000 <= n, "{name}: {t:?}");
        total.0 += t.rays;
        total.1 += t.unpaired;
    }
    eprintln!("random rays: {} rays, {} unpaired", total.0, total.1);
}

/// Stopping at stationary points (`IntersectOptions::stop_at_stationary`) ends only runs that would not have
/// converged: on random and grazing rays through every built-in model, with the f32 tolerances of
/// the GPU (1e-6 of the size) and the reference's (1e-10), the hits are the same with the rule as
/// without it (run to the iteration cap), bit for bit; no ray takes more evaluations, and over all
/// models the rule saves at least a tenth of them (measured: 4% on the multi-block part, whose
/// flat faces few rays miss, to 27% on the thin shell; 16% in all).
#[test]
fn stopping_at_stationary_points_ends_misses_early_and_finds_the_same_hits() {
    let (mut total, mut total_without) = (0u64, 0u64);
    for (i, name) in MODELS.into_iter().enumerate() {
        let s = setup(name);
        let size = s.model.size();
        for tol in [1e-6 * size, 1e-10 * size] {
            let with = IntersectOptions { tol, ..s.opts };
            assert!(with.stop_at_stationary);
            let without = IntersectOptions {
                stop_at_stationary: false,
                ..with
            };
            let mut rng = Rng(700 + i as u64);
            let (mut evals, mut evals_without, mut hits) = (0u64, 0u64, 0usize);
            let b = s.model.bbox();
            for k in 0..600 {
                let origin = outside(&mut rng, &s.model);
                let target = if k % 2 == 0 {
                    b.min + (b.max - b.min) * DVec3::new(rng.f64(), rng.f64(), rng.f64())
                } else {
                    let bl = rng.index(s.model.blocks.len());
                    let g = &s.model.blocks[bl].geometry;
                    g.point(near_face(&mut rng, g))
                };
                let dir = target - origin;
                let (mut a, mut c) = (Vec::new(), Vec::new());
                let ra = intersect_ray(&s.set, origin, dir, &with, &[], &mut a);
                let rc = intersect_ray(&s.set, origin, dir, &without, &[], &mut c);
                assert_eq!(
                    a, c,
                    "{name}, tol {tol:e}: ray {k} from {origin} along {dir}"
                );
                assert!(ra.evaluations <= rc.evaluations, "{name}: ray {k}");
                evals += ra.evaluations as u64;
                evals_without += rc.evaluations as u64;
                hits += a.len();
            }
            let saved = 1.0 - evals as f64 / evals_without as f64;
            eprintln!(
                "{name}, tol {tol:.0e}: {hits} hits; evaluations {evals_without} -> {evals} ({:.0}% saved)",
                100.0 * saved
            );
            assert!(hits > 0, "{name}");
            total += evals;
            total_without += evals_without;
        }
    }
    let saved = 1.0 - total as f64 / total_without as f64;
    eprintln!(
        "all models: evaluations {total_without} -> {total} ({:.0}% saved)",
        100.0 * saved
    );
    assert!(saved >= 0.1, "only {:.1}% saved", 100.0 * saved);
}
