//! The per-tile patch lists are conservative: every sub-patch whose bound a pixel's ray enters
//! is listed for that pixel's tile (on every built-in scene camera, at two resolutions), so the
//! lists change which patches a ray tests but never its hits.
#![allow(clippy::unwrap_used)]

use isovox_core::intersect::{IntersectOptions, PatchSet, patch_interval};
use isovox_core::raycast::{TILE, TileLists, View};
use isovox_core::scene::Scene;

#[test]
fn tile_lists_hold_every_patch_a_ray_can_enter() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenes");
    let mut checked = 0u64;
    for e in std::fs::read_dir(dir).unwrap() {
        let scene = Scene::load(e.unwrap().path()).unwrap();
        let model = scene.load_model().unwrap().model;
        let set = PatchSet::new(&model, &Default::default());
        let opts = IntersectOptions::reference(model.size());
        for (w, h) in [(64, 48), (97, 61)] {
            let view = View::with_size(&scene.camera, w, h);
            let tiles = TileLists::new(&view, set.patches.iter().map(|p| p.bbox));
            assert_eq!(
                tiles.ranges.len() as u32,
                w.div_ceil(TILE) * h.div_ceil(TILE)
            );
            for py in 0..h {
                for px in 0..w {
                    let (o, d) = view.ray(px, py);
                    let [start, count] =
                        tiles.ranges[(px / TILE + tiles.tiles_x * (py / TILE)) as usize];
                    let list = &tiles.patches[start as usize..(start + count) as usize];
                    for (k, p) in set.patches.iter().enumerate() {
                        if patch_interval(p, o, d, &opts).is_some() {
                            assert!(
                                list.contains(&(k as u32)),
                                "pixel ({px},{py}): patch {k} entered but not listed"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "only {checked} ray/box entries checked");
}
