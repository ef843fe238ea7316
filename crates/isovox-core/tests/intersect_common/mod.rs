//! Helpers of the intersection tests (`intersect*.rs`): a deterministic random source, the
//! built-in models, patch sets with their options, random parameters and ray origins, one ray
//! traced and paired.
#![allow(dead_code, clippy::unwrap_used)]

use glam::DVec3;
use isovox_core::SplineVolume;
use isovox_core::builtin;
use isovox_core::intersect::{
    Hit, IntersectOptions, IntersectStats, PatchOptions, PatchSet, Segment, intersect_ray,
    pair_segments,
};
use isovox_core::model::Model;

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    pub fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

pub const MODELS: [&str; 6] = [
    "twisted_bar",
    "multi_block_part",
    "collapsed_cylinder",
    "thin_shell",
    "left_handed_block",
    "rational_annulus",
];

pub struct Setup {
    pub model: Model,
    pub set: PatchSet,
    pub opts: IntersectOptions,
}

/// Every face intersected, hits paired per block (the grid methods' pass 1).
pub fn setup_model(model: Model) -> Setup {
    let set = PatchSet::new(&model, &PatchOptions::default());
    let opts = IntersectOptions {
        boundary_only: false,
        ..IntersectOptions::reference(model.size())
    };
    Setup { model, set, opts }
}

pub fn setup(name: &str) -> Setup {
    setup_model(builtin::by_name(name).unwrap())
}

/// The boundary alone intersected, hits paired per conforming component (the direct method).
pub fn setup_union(name: &str) -> Setup {
    let s = setup(name);
    Setup {
        opts: IntersectOptions::reference(s.model.size()),
        ..s
    }
}

/// A random parameter strictly inside a block's domain (1 % away from every face).
pub fn interior(rng: &mut Rng, v: &SplineVolume) -> [f64; 3] {
    let d = v.domain();
    [0, 1, 2].map(|k| d[k].0 + (d[k].1 - d[k].0) * rng.range(0.01, 0.99))
}

/// Like [`interior`], but one coordinate within 1e-6 .. 1e-2 (relative) of a face: rays aimed at
/// such points often graze the surface.
pub fn near_face(rng: &mut Rng, v: &SplineVolume) -> [f64; 3] {
    let mut u = interior(rng, v);
    let d = v.domain();
    let k = rng.index(3);
    let e = 10f64.powf(rng.range(-6.0, -2.0)) * (d[k].1 - d[k].0);
    u[k] = if rng.f64() < 0.5 {
        d[k].0 + e
    } else {
        d[k].1 - e
    };
    u
}

/// A ray origin outside the model's bounding box.
pub fn outside(rng: &mut Rng, m: &Model) -> DVec3 {
    let b = m.bbox();
    b.center() + rng.unit() * (0.75 * b.diagonal() + 0.1)
}

pub fn trace(
    s: &Setup,
    origin: DVec3,
    dir: DVec3,
) -> (Vec<Hit>, Vec<Segment>, u32, IntersectStats) {
    let mut hits = Vec::new();
    let mut segs = Vec::new();
    let rs = intersect_ray(&s.set, origin, dir, &s.opts, &[], &mut hits);
    let stats = pair_segments(&hits, &mut segs);
    (hits, segs, stats.unpaired, rs)
}

/// Whether `lambda` lies in a segment that holds `block` (to `eps`): one of the block's own, or
/// one through its component where the boundary alone was intersected.
pub fn covered(s: &Setup, segs: &[Segment], block: usize, lambda: f64, eps: f64) -> bool {
    let key = |b: u32| s.opts.pairing_key(&s.set.topology, b);
    segs.iter().any(|g| {
        key(g.block) == key(block as u32)
            && g.lambda_in - eps <= lambda
            && lambda <= g.lambda_out + eps
    })
}
