//! Hash grids that find nearby faces without comparing every pair: points within a distance
//! (face centres, for interfaces) and overlapping boxes (face boxes, for contacts).
//!
//! Why hashing and uniform cells: a model's faces often share coordinates (a grid of blocks has
//! thousands of face centres on one plane), which defeats a sort along one axis; a uniform grid
//! only cares how many faces share a cell.

use crate::volume::Aabb;
use glam::DVec3;
use std::collections::HashMap;

type Cell = [i64; 3];

fn cell_of(p: DVec3, cell: f64) -> Cell {
    [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64)
}

/// Points hashed by a cubic cell of side `cell`.
pub struct PointGrid {
    points: Vec<DVec3>,
    cells: HashMap<Cell, Vec<usize>>,
    cell: f64,
}

impl PointGrid {
    /// The grid of `points` with cells of side `cell` (> 0).
    pub fn new(points: impl Iterator<Item = DVec3>, cell: f64) -> PointGrid {
        let points: Vec<DVec3> = points.collect();
        let mut cells: HashMap<Cell, Vec<usize>> = HashMap::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            cells.entry(cell_of(*p, cell)).or_default().push(i);
        }
        PointGrid {
            points,
            cells,
            cell,
        }
    }

    /// Appends to `out` the indices of the points within `radius` (at most the cell side) of
    /// `p`, in no particular order.
    pub fn within(&self, p: DVec3, radius: f64, out: &mut Vec<usize>) {
        debug_assert!(radius <= self.cell);
        let c = cell_of(p, self.cell);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let key = [c[0] + dx, c[1] + dy, c[2] + dz];
                    let Some(list) = self.cells.get(&key) else {
                        continue;
                    };
                    out.extend(
                        list.iter()
                            .copied()
                            .filter(|&i| self.points[i].distance(p) <= radius),
                    );
                }
            }
        }
    }
}

/// The most cells one box is entered into; a larger box is compared with every box instead.
const MAX_CELLS_PER_BOX: i64 = 512;

/// The pairs `(i, j)`, `i < j`, of `boxes` that overlap (closed boxes: touching counts), each
/// once, sorted. The cell side is the median of the boxes' largest extents (at least
/// `min_cell`), so that a typical box enters a few cells.
pub fn overlapping_pairs(boxes: &[Aabb], min_cell: f64) -> Vec<(usize, usize)> {
    let mut extents: Vec<f64> = boxes.iter().map(|b| b.size().max_element()).collect();
    extents.sort_unstable_by(f64::total_cmp);
    let cell = extents
        .get(extents.len() / 2)
        .copied()
        .unwrap_or(0.0)
        .max(min_cell);
    let mut cells: HashMap<Cell, Vec<usize>> = HashMap::new();
    let mut large = Vec::new();
    let ranges: Vec<(Cell, Cell)> = boxes
        .iter()
        .map(|b| (cell_of(b.min, cell), cell_of(b.max, cell)))
        .collect();
    for (i, (lo, hi)) in ranges.iter().enumerate() {
        let count: i64 = (0..3).map(|a| hi[a] - lo[a] + 1).product();
        if !(1..=MAX_CELLS_PER_BOX).contains(&count) {
            large.push(i);
            continue;
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    cells.entry([x, y, z]).or_default().push(i);
                }
            }
        }
    }
    let overlap = |i: usize, j: usize| {
        let (a, b) = (&boxes[i], &boxes[j]);
        (0..3).all(|k| a.min[k] <= b.max[k] && b.min[k] <= a.max[k])
    };
    let mut pairs = Vec::new();
    for (key, list) in &cells {
        for (n, &i) in list.iter().enumerate() {
            for &j in &list[n + 1..] {
                // A pair shares every cell of its boxes' common range: report it in the first.
                let first = [0, 1, 2].map(|a| ranges[i].0[a].max(ranges[j].0[a]));
                if first == *key && overlap(i, j) {
                    pairs.push((i.min(j), i.max(j)));
                }
            }
        }
    }
    for &i in &large {
        for j in (0..boxes.len()).filter(|&j| j != i && overlap(i, j)) {
            pairs.push((i.min(j), i.max(j)));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}
