//! The hierarchy's queries against brute force over every box, and its layout's promises.

use super::*;

/// SplitMix64: a fixed-seed generator, so every run tests the same cases.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
}

/// Boxes of sizes over three decades in [-10, 10]^3, some flat (zero extent on an axis).
fn random_boxes(rng: &mut Rng, n: usize) -> Vec<Aabb> {
    (0..n)
        .map(|i| {
            let c = rng.vec(-10.0, 10.0);
            let mut h = rng.vec(0.0, 1.0) * 10f64.powf(rng.range(-2.0, 1.0));
            if i % 17 == 0 {
                h[i % 3] = 0.0;
            }
            Aabb {
                min: c - h,
                max: c + h,
            }
        })
        .collect()
}

/// The brute-force ray test, written with divisions (the hierarchy multiplies by
/// reciprocals): the interval of `t` in `[t0, t1]` inside `b`.
fn ray_crosses(b: &Aabb, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
    let (mut a, mut e) = (t0, t1);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < b.min[k] || o[k] > b.max[k] {
                return None;
            }
            continue;
        }
        let (p, q) = ((b.min[k] - o[k]) / d[k], (b.max[k] - o[k]) / d[k]);
        a = a.max(p.min(q));
        e = e.min(p.max(q));
    }
    (a <= e).then_some((a, e))
}

fn ray_set(bvh: &Bvh, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Vec<(u32, f64, f64)> {
    let mut got = Vec::new();
    bvh.ray(o, d, t0, t1, |i, a, b| {
        got.push((i, a, b));
        RayStep::Continue
    });
    got.sort_by_key(|g| g.0);
    got
}

fn point_set(bvh: &Bvh, x: DVec3, margin: f64) -> Vec<u32> {
    let mut got = Vec::new();
    bvh.point_within(x, margin, |i| got.push(i));
    got.sort_unstable();
    got
}

/// A random ray: origin inside or outside the boxes' region, a direction with an axis
/// zeroed on every fifth ray, an interval from before the origin or from it.
fn random_ray(rng: &mut Rng, r: usize) -> (DVec3, DVec3, f64, f64) {
    let o = rng.vec(-15.0, 15.0);
    let mut d = rng.vec(-1.0, 1.0);
    if r.is_multiple_of(5) {
        d[r % 3] = 0.0;
    }
    let t0 = if r.is_multiple_of(3) {
        rng.range(-5.0, 0.0)
    } else {
        0.0
    };
    let t1 = if r.is_multiple_of(4) {
        f64::INFINITY
    } else {
        rng.range(1.0, 40.0)
    };
    (o, d, t0, t1)
}

/// The layout's promises: every indexed item once, leaves of at most LEAF_SIZE, adjacent
/// children whose boxes lie in their parent's, the reported depth the deepest leaf's.
fn check_structure(bvh: &Bvh, boxes: &[Aabb]) {
    let mut seen = vec![0u32; boxes.len()];
    for &i in bvh.items() {
        seen[i as usize] += 1;
    }
    for (i, b) in boxes.iter().enumerate() {
        assert_eq!(seen[i], u32::from(!b.is_empty()), "item {i}");
    }
    let mut deepest = 0;
    let mut stack = vec![(0usize, 0u32)];
    if bvh.nodes().is_empty() {
        stack.clear();
    }
    while let Some((n, d)) = stack.pop() {
        let node = bvh.nodes()[n];
        if node.is_leaf() {
            deepest = deepest.max(d);
            assert!(node.count as usize <= LEAF_SIZE);
            for k in node.first..node.first + node.count {
                let b = boxes[bvh.items()[k as usize] as usize];
                assert!(b.min.cmpge(node.min).all() && b.max.cmple(node.max).all());
            }
            continue;
        }
        for c in [node.first as usize, node.first as usize + 1] {
            let child = bvh.nodes()[c];
            assert!(child.min.cmpge(node.min).all() && child.max.cmple(node.max).all());
            stack.push((c, d + 1));
        }
    }
    assert_eq!(bvh.stats().depth, deepest);
    assert!(deepest as usize <= MAX_DEPTH);
}

#[test]
fn queries_return_exactly_the_brute_force_sets() {
    let mut rng = Rng(27);
    let boxes = random_boxes(&mut rng, 2000);
    let bvh = Bvh::new(&boxes).unwrap();
    check_structure(&bvh, &boxes);
    let (mut rays_hit, mut total) = (0, 0);
    for r in 0..3000 {
        let (o, d, t0, t1) = random_ray(&mut rng, r);
        let want: Vec<(u32, f64, f64)> = (0..boxes.len() as u32)
            .filter_map(|i| ray_crosses(&boxes[i as usize], o, d, t0, t1).map(|(a, b)| (i, a, b)))
            .collect();
        let got = ray_set(&bvh, o, d, t0, t1);
        let ids = |v: &[(u32, f64, f64)]| v.iter().map(|g| g.0).collect::<Vec<_>>();
        assert_eq!(
            ids(&got),
            ids(&want),
            "ray {r}: {o} + t {d}, t in [{t0}, {t1}]"
        );
        // The intervals agree to the rounding of a division against a reciprocal.
        for (g, w) in got.iter().zip(&want) {
            let tol = 1e-12 * (1.0 + w.1.abs().max(w.2.abs()));
            assert!(
                (g.1 - w.1).abs() <= tol && (g.2 - w.2).abs() <= tol,
                "ray {r}"
            );
        }
        rays_hit += usize::from(!want.is_empty());
        total += want.len();
    }
    // The rays must exercise the tree: most hit something, many hit several boxes.
    assert!(
        rays_hit > 1500 && total > 10_000,
        "{rays_hit} rays hit, {total} hits"
    );
    let mut inside = 0;
    for p in 0..3000 {
        let x = rng.vec(-11.0, 11.0);
        let margin = if p % 2 == 0 { 0.0 } else { rng.range(0.0, 0.5) };
        let want: Vec<u32> = (0..boxes.len() as u32)
            .filter(|&i| boxes[i as usize].expanded(margin).contains(x))
            .collect();
        assert_eq!(
            point_set(&bvh, x, margin),
            want,
            "point {p}: {x}, margin {margin}"
        );
        if margin == 0.0 {
            let mut plain = Vec::new();
            bvh.point(x, |i| plain.push(i));
            plain.sort_unstable();
            assert_eq!(plain, want, "point {p}");
        }
        inside += want.len();
    }
    assert!(inside > 1000, "{inside} point hits");
}

#[test]
fn a_shortened_interval_still_finds_the_nearest_box() {
    let mut rng = Rng(5);
    let boxes = random_boxes(&mut rng, 1500);
    let bvh = Bvh::new(&boxes).unwrap();
    let mut culled = 0;
    for r in 0..2000 {
        let (o, d, t0, t1) = random_ray(&mut rng, r);
        let want = (0..boxes.len())
            .filter_map(|i| ray_crosses(&boxes[i], o, d, t0, t1).map(|(a, _)| a))
            .reduce(f64::min);
        let (mut nearest, mut visits) = (None::<f64>, 0);
        bvh.ray(o, d, t0, t1, |_, t_in, _| {
            visits += 1;
            nearest = Some(nearest.map_or(t_in, |n| n.min(t_in)));
            RayStep::ShortenTo(t_in)
        });
        match (nearest, want) {
            (Some(g), Some(w)) => assert!((g - w).abs() <= 1e-12 * (1.0 + w.abs()), "ray {r}"),
            (g, w) => assert_eq!(g, w, "ray {r}"),
        }
        let all = ray_set(&bvh, o, d, t0, t1).len();
        assert!(
            visits <= all,
            "ray {r}: {visits} visits, {all} boxes crossed"
        );
        culled += all - visits;
    }
    assert!(culled > 1000, "shortening skipped only {culled} visits");
    let (o, d, t0, t1) = (DVec3::splat(-20.0), DVec3::ONE, 0.0, f64::INFINITY);
    assert!(ray_set(&bvh, o, d, t0, t1).len() > 2);
    let mut visits = 0;
    bvh.ray(o, d, t0, t1, |_, _, _| {
        visits += 1;
        RayStep::Stop
    });
    assert_eq!(visits, 1);
}

#[test]
fn empty_input_and_empty_boxes_index_nothing() {
    let nan = Aabb {
        min: DVec3::new(f64::NAN, 0.0, 0.0),
        max: DVec3::ONE,
    };
    for boxes in [vec![], vec![Aabb::EMPTY, nan]] {
        let bvh = Bvh::new(&boxes).unwrap();
        assert!(bvh.is_empty());
        assert_eq!(bvh.stats().nodes, 0);
        assert_eq!(bvh.stats().bytes, 0);
        assert!(
            ray_set(
                &bvh,
                DVec3::ZERO,
                DVec3::X,
                f64::NEG_INFINITY,
                f64::INFINITY
            )
            .is_empty()
        );
        assert!(point_set(&bvh, DVec3::splat(0.5), 1.0).is_empty());
    }
}

#[test]
fn one_item() {
    let b = Aabb {
        min: DVec3::new(1.0, 2.0, 3.0),
        max: DVec3::new(2.0, 3.0, 4.0),
    };
    let bvh = Bvh::new(&[Aabb::EMPTY, b]).unwrap();
    let s = bvh.stats();
    assert_eq!((s.items, s.nodes, s.leaves, s.depth), (1, 1, 1, 0));
    let x = DVec3::new(1.5, 2.5, 3.5);
    assert_eq!(point_set(&bvh, x, 0.0), vec![1]);
    assert_eq!(
        point_set(&bvh, b.max, 0.0),
        vec![1],
        "the boundary is inside"
    );
    assert!(point_set(&bvh, DVec3::new(2.1, 2.5, 3.5), 0.0).is_empty());
    assert_eq!(point_set(&bvh, DVec3::new(2.1, 2.5, 3.5), 0.2), vec![1]);
    let hit = ray_set(&bvh, DVec3::new(0.0, 2.5, 3.5), DVec3::X, 0.0, 10.0);
    assert_eq!(hit, vec![(1, 1.0, 2.0)]);
    assert!(ray_set(&bvh, DVec3::new(0.0, 2.5, 3.5), DVec3::X, 0.0, 0.5).is_empty());
    assert!(ray_set(&bvh, DVec3::new(0.0, 2.5, 3.5), -DVec3::X, 0.0, 10.0).is_empty());
    // Non-finite rays visit nothing (a NaN would otherwise pass every slab).
    let nan = DVec3::new(f64::NAN, 2.5, 3.5);
    assert!(ray_set(&bvh, nan, DVec3::X, 0.0, 10.0).is_empty());
    assert!(ray_set(&bvh, x, nan, 0.0, 10.0).is_empty());
}

#[test]
fn many_equal_boxes_split_to_small_leaves() {
    let b = Aabb {
        min: DVec3::splat(-1.0),
        max: DVec3::splat(1.0),
    };
    let boxes = vec![b; 5000];
    let bvh = Bvh::new(&boxes).unwrap();
    check_structure(&bvh, &boxes);
    // Halving 5000 items down to leaves of at most 4: ceil(log2(5000 / 4)) = 11 levels.
    assert_eq!(bvh.stats().depth, 11);
    let all: Vec<u32> = (0..5000).collect();
    assert_eq!(point_set(&bvh, DVec3::ZERO, 0.0), all);
    let ids: Vec<u32> = ray_set(&bvh, DVec3::splat(-3.0), DVec3::ONE, 0.0, 9.0)
        .iter()
        .map(|g| g.0)
        .collect();
    assert_eq!(ids, all);
}

#[test]
fn the_build_is_deterministic_and_the_gpu_nodes_contain_the_boxes() {
    let mut rng = Rng(9);
    let boxes = random_boxes(&mut rng, 700);
    let bvh = Bvh::new(&boxes).unwrap();
    assert_eq!(bvh, Bvh::new(&boxes).unwrap());
    let origin = DVec3::new(41.7, -91.1, 4.5);
    let gpu = bvh.gpu_nodes(origin);
    assert_eq!(gpu.len(), bvh.nodes().len());
    for (g, n) in gpu.iter().zip(bvh.nodes()) {
        assert_eq!((g.first, g.count), (n.first, n.count));
        for k in 0..3 {
            assert!(f64::from(g.bbox_min[k]) <= n.min[k] - origin[k]);
            assert!(f64::from(g.bbox_max[k]) >= n.max[k] - origin[k]);
        }
    }
    let layout = GpuBvhNode::layout();
    assert_eq!(layout.size, 32);
    let offsets: Vec<usize> = layout.members.iter().map(|m| m.1).collect();
    assert_eq!(offsets, vec![0, 12, 16, 28]);
}
