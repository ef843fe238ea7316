//! Multi-block topology: which block faces are shared with another block (conforming
//! interfaces) and which are the model's boundary.
//!
//! Why: a ray through a model of many blocks crosses every internal face, so intersecting every
//! face makes pass 1's cost and the per-pixel hit list grow with the block count. With the
//! interfaces known, pass 1 intersects the boundary alone, a segment runs through the union of
//! blocks of one conforming [`Topology::component`], and the march hands a sample over to the
//! neighbour across an interface ([`Topology::across`]).
//!
//! GoTools and IFEM files carry no topology, so it is found from the geometry
//! ([`Topology::find`]): two faces form an interface where they coincide pointwise under one of
//! the 8 maps between their unit parameter squares ([`FaceMap`]), within [`Topology::tolerance`]
//! (relative to the model's size). That is the conforming case of IGA (the blocks share the
//! face's control net, up to orientation, or a refinement of it). Faces that touch over an area
//! without such a map (a neighbour split into smaller blocks, a shifted or differently
//! parametrised face) keep per-block handling: each stays a boundary face of its own block, and
//! the pair is reported as a [`Contact`] so that `isovox info` can say where the model is not
//! conforming.
//!
//! A segment runs on across an interface only where the shown field is continuous there
//! ([`Interface::field_continuous`]): where it jumps, the jump must be at a segment's end (the
//! field sampled on each side of it), not between two samples, so such an interface stays a
//! boundary face of both blocks for pass 1 and splits the component.
//!
//! Candidates are found through hash grids (the `grid` module), not by sorting along one axis:
//! the faces of a grid of blocks share their centres' coordinates by the thousand, and a sweep
//! along one axis then compares each face with every other face of its slice.
//!
//! G+Smo files state their interfaces ([`StatedTopology`]); [`Topology::check_stated`] holds
//! them against the geometry.

mod contacts;
mod grid;
mod stated;

pub use contacts::Contact;
pub use stated::{Mismatch, StatedBoundary, StatedInterface, StatedTopology};

use crate::model::Model;
use crate::volume::{Face, SplineSurface};
use glam::DVec3;

/// Relative tolerance (of the model's size) within which two faces coincide.
pub const INTERFACE_TOLERANCE: f64 = 1e-6;

/// Samples per direction (corners included) at which two faces are compared.
const MATCH_SAMPLES: usize = 5;

/// One of the 8 maps of the unit square onto itself (the dihedral group): how the face parameter
/// of one side of an interface becomes the other's. Applied to `(s, t)` in `[0, 1]^2`: first
/// swapped (if `swap`), then each output coordinate flipped (`x -> 1 - x`) where `flip` says so.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FaceMap {
    pub swap: bool,
    pub flip: [bool; 2],
}

impl FaceMap {
    /// The identity.
    pub const IDENTITY: FaceMap = FaceMap {
        swap: false,
        flip: [false, false],
    };

    /// All 8 maps, in the order of [`FaceMap::code`].
    pub const ALL: [FaceMap; 8] = [
        FaceMap::from_code(0),
        FaceMap::from_code(1),
        FaceMap::from_code(2),
        FaceMap::from_code(3),
        FaceMap::from_code(4),
        FaceMap::from_code(5),
        FaceMap::from_code(6),
        FaceMap::from_code(7),
    ];

    /// The map of a 3-bit code: bit 0 swap, bit 1 flip of the first output, bit 2 of the second
    /// (the code the GPU's neighbour table stores).
    pub const fn from_code(code: u32) -> FaceMap {
        FaceMap {
            swap: code & 1 != 0,
            flip: [code & 2 != 0, code & 4 != 0],
        }
    }

    /// The 3-bit code of [`FaceMap::from_code`].
    pub fn code(self) -> u32 {
        self.swap as u32 | (self.flip[0] as u32) << 1 | (self.flip[1] as u32) << 2
    }

    /// The map applied to `unit` in `[0, 1]^2`.
    pub fn apply(self, unit: [f64; 2]) -> [f64; 2] {
        let [x, y] = if self.swap { [unit[1], unit[0]] } else { unit };
        [
            if self.flip[0] { 1.0 - x } else { x },
            if self.flip[1] { 1.0 - y } else { y },
        ]
    }

    /// The map of a G+Smo interface from face `a` to face `b`: `dir_map[i]` is the parameter
    /// direction of `b`'s block that direction `i` of `a`'s runs along, `same[i]` whether they
    /// run the same way (the entries of `a`'s normal direction are not used).
    pub fn from_gismo(a: Face, b: Face, dir_map: [usize; 3], same: [bool; 3]) -> FaceMap {
        let [a0, a1] = a.free_axes();
        let swap = dir_map[a0] != b.free_axes()[0];
        let (first, second) = if swap { (a1, a0) } else { (a0, a1) };
        FaceMap {
            swap,
            flip: [!same[first], !same[second]],
        }
    }

    /// The inverse map: `m.inverse().apply(m.apply(u)) == u`.
    pub fn inverse(self) -> FaceMap {
        if self.swap {
            FaceMap {
                swap: true,
                flip: [self.flip[1], self.flip[0]],
            }
        } else {
            self
        }
    }
}

/// One face of one block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FaceRef {
    pub block: u32,
    pub face: Face,
}

/// Two faces that coincide: `a`'s unit face parameter `u` is `b`'s `map.apply(u)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Interface {
    pub a: FaceRef,
    pub b: FaceRef,
    pub map: FaceMap,
    /// The shown field agrees on both sides ([`FIELD_MATCH_REL`]): the march crosses it and a
    /// segment runs on. Where it jumps (a model without a field shows each block's parameter
    /// `w`; results of separate analyses), the face stays a boundary of both blocks for pass 1,
    /// so that the jump is at a segment's end, as the field is sampled at it.
    pub field_continuous: bool,
}

/// Largest difference of the shown field across an interface, relative to the larger of the
/// field's range and its magnitude there, that still counts as continuous.
pub const FIELD_MATCH_REL: f64 = 1e-6;

/// What a face is, topologically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceKind {
    /// On the model's boundary: pass 1 intersects it.
    Boundary,
    /// Shared with another face (an interface, index into [`Topology::interfaces`]).
    Interface(u32),
    /// Collapsed to a curve or a point (a cylinder axis): no boundary of positive area.
    Degenerate,
}

/// The topology of a model: per block and face its [`FaceKind`], the interfaces, and the
/// conforming components (blocks linked by interfaces).
#[derive(Clone, Debug, PartialEq)]
pub struct Topology {
    pub interfaces: Vec<Interface>,
    /// Per block, per face ([`Face`] order).
    pub faces: Vec<[FaceKind; 6]>,
    /// Per block: the smallest block index of its component (blocks joined by interfaces). A
    /// segment of a ray runs through one component; pass 1 pairs hits per component.
    pub component: Vec<u32>,
    /// Pairs of boundary faces that touch over an area without a conforming map, each pair once
    /// (`a` before `b` in block and face order).
    pub contacts: Vec<Contact>,
    /// The absolute tolerance the faces were matched with.
    pub tolerance: f64,
}

/// A face's samples: the exact surface at a `MATCH_SAMPLES^2` grid of its unit square.
struct FaceSamples {
    at: FaceRef,
    surface: SplineSurface,
    points: Vec<DVec3>,
    centre: DVec3,
    /// One polynomial piece of degree below `MATCH_SAMPLES` per direction: the samples
    /// determine it (tensor-product interpolation is unique), so two such faces that agree at
    /// the samples agree everywhere.
    one_piece: bool,
}

fn unit_to_face(surface: &SplineSurface, unit: [f64; 2]) -> [f64; 2] {
    let d = surface.domain();
    [
        d[0].0 + unit[0] * (d[0].1 - d[0].0),
        d[1].0 + unit[1] * (d[1].1 - d[1].0),
    ]
}

fn sample_unit(i: usize) -> [f64; 2] {
    let n = (MATCH_SAMPLES - 1) as f64;
    [
        (i % MATCH_SAMPLES) as f64 / n,
        (i / MATCH_SAMPLES) as f64 / n,
    ]
}

fn sample_index(unit: [f64; 2]) -> usize {
    let n = (MATCH_SAMPLES - 1) as f64;
    let i = (unit[0] * n).round() as usize;
    let j = (unit[1] * n).round() as usize;
    i + MATCH_SAMPLES * j
}

impl Topology {
    /// Every face a boundary face of its own block, every block its own component: per-block
    /// handling (what pass 1 did before topology, and what a model without interfaces gets).
    pub fn per_block(model: &Model) -> Topology {
        Topology {
            interfaces: Vec::new(),
            faces: vec![[FaceKind::Boundary; 6]; model.blocks.len()],
            component: (0..model.blocks.len() as u32).collect(),
            contacts: Vec::new(),
            tolerance: 0.0,
        }
    }

    /// The conforming interfaces of `model`, found from its geometry within
    /// [`INTERFACE_TOLERANCE`] of its size: two faces whose `MATCH_SAMPLES^2` samples coincide
    /// under one [`FaceMap`], and whose element midpoints (between the samples) do too.
    /// Candidates are the faces whose centres lie within the tolerance, found through a hash
    /// grid of the centres, so this is `O(faces)` for a model whose faces do not pile up at one
    /// place. Degenerate faces ([`crate::intersect::is_degenerate`]) take part in no interface.
    /// The boundary faces left over are then searched for [`Topology::contacts`].
    pub fn find(model: &Model) -> Topology {
        let size = model.size().max(f64::MIN_POSITIVE);
        let tol = INTERFACE_TOLERANCE * size;
        let mut topo = Topology::per_block(model);
        topo.tolerance = tol;
        let samples = sample_faces(model, &mut topo.faces);
        let centres = grid::PointGrid::new(samples.iter().map(|s| s.centre), 16.0 * tol);
        let mut matched = vec![false; samples.len()];
        let mut near = Vec::new();
        for i in 0..samples.len() {
            if matched[i] {
                continue;
            }
            near.clear();
            centres.within(samples[i].centre, tol, &mut near);
            near.retain(|&j| j > i && !matched[j]);
            near.sort_unstable();
            for &j in &near {
                let Some(map) = face_map(&samples[i], &samples[j], tol) else {
                    continue;
                };
                matched[i] = true;
                matched[j] = true;
                topo.interfaces.push(Interface {
                    a: samples[i].at,
                    b: samples[j].at,
                    map,
                    field_continuous: true,
                });
                break;
            }
        }
        topo.interfaces
            .sort_by_key(|f| (f.a.block, f.a.face as u32, f.b.block, f.b.face as u32));
        for (k, f) in topo.interfaces.iter().enumerate() {
            topo.faces[f.a.block as usize][f.a.face as usize] = FaceKind::Interface(k as u32);
            topo.faces[f.b.block as usize][f.b.face as usize] = FaceKind::Interface(k as u32);
        }
        let span = model.field_range().map_or(1.0, |(lo, hi)| hi - lo);
        let continuous: Vec<bool> = topo
            .interfaces
            .iter()
            .map(|f| field_matches(model, &topo, f, span))
            .collect();
        for (f, c) in topo.interfaces.iter_mut().zip(continuous) {
            f.field_continuous = c;
        }
        topo.component = components(model.blocks.len(), &topo.interfaces);
        let boundary: Vec<&FaceSamples> = samples
            .iter()
            .zip(&matched)
            .filter(|(_, m)| !**m)
            .map(|(s, _)| s)
            .collect();
        topo.contacts = contacts::find(&boundary, tol);
        topo
    }

    /// The kind of `face` of `block`.
    pub fn kind(&self, block: u32, face: Face) -> FaceKind {
        self.faces
            .get(block as usize)
            .map_or(FaceKind::Boundary, |f| f[face as usize])
    }

    /// Whether `face` of `block` is on the model's boundary.
    pub fn is_boundary(&self, block: u32, face: Face) -> bool {
        self.kind(block, face) == FaceKind::Boundary
    }

    /// The face across the interface at `face` of `block`, and the map from this side's unit face
    /// parameter to the other's, where a segment runs on across it (the field continuous there,
    /// [`Interface::field_continuous`]); `None` at a boundary or degenerate face, or where the
    /// field jumps: pass 1 intersects such a face.
    pub fn neighbour(&self, block: u32, face: Face) -> Option<(FaceRef, FaceMap)> {
        let FaceKind::Interface(k) = self.kind(block, face) else {
            return None;
        };
        let f = &self.interfaces[k as usize];
        if !f.field_continuous {
            return None;
        }
        let here = FaceRef { block, face };
        if f.a == here {
            Some((f.b, f.map))
        } else {
            Some((f.a, f.map.inverse()))
        }
    }

    /// The parameter in the neighbouring block of the point `uvw` on `face` of `block` (the
    /// face's fixed coordinate is taken to be at its end): the face parameter mapped through the
    /// interface, the neighbour's fixed coordinate at its face. `None` where `face` is no
    /// interface.
    pub fn across(
        &self,
        model: &Model,
        block: u32,
        face: Face,
        uvw: [f64; 3],
    ) -> Option<(u32, [f64; 3])> {
        let (other, map) = self.neighbour(block, face)?;
        let from = model.blocks[block as usize].geometry.domain();
        let to = model.blocks[other.block as usize].geometry.domain();
        let unit = face.free_axes().map(|a| {
            let (lo, hi) = from[a];
            ((uvw[a] - lo) / (hi - lo)).clamp(0.0, 1.0)
        });
        let mapped = map.apply(unit);
        let mut out = [0.0; 3];
        for (k, a) in other.face.free_axes().into_iter().enumerate() {
            let (lo, hi) = to[a];
            out[a] = lo + mapped[k] * (hi - lo);
        }
        let (lo, hi) = to[other.face.axis()];
        out[other.face.axis()] = if other.face.is_max() { hi } else { lo };
        Some((other.block, out))
    }

    /// The number of boundary faces.
    pub fn boundary_faces(&self) -> usize {
        self.faces
            .iter()
            .flatten()
            .filter(|k| **k == FaceKind::Boundary)
            .count()
    }

    /// The number of degenerate faces.
    pub fn degenerate_faces(&self) -> usize {
        self.faces
            .iter()
            .flatten()
            .filter(|k| **k == FaceKind::Degenerate)
            .count()
    }

    /// The number of conforming components.
    pub fn components(&self) -> usize {
        self.component
            .iter()
            .enumerate()
            .filter(|(b, c)| **c == *b as u32)
            .count()
    }
}

/// The faces of every block, sampled (on all cores: sampling is most of [`Topology::find`]'s
/// work); degenerate faces are marked in `faces` and left out.
fn sample_faces(model: &Model, faces: &mut [[FaceKind; 6]]) -> Vec<FaceSamples> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = model.blocks.len().div_ceil(threads).max(64);
    let parts: Vec<Vec<Result<FaceSamples, FaceRef>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..model.blocks.len())
            .step_by(chunk)
            .map(|first| {
                scope.spawn(move || {
                    let last = (first + chunk).min(model.blocks.len());
                    (first..last)
                        .flat_map(|bi| Face::ALL.map(|face| (bi, face)))
                        .map(|(bi, face)| sample_or_degenerate(model, bi, face))
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut samples = Vec::with_capacity(6 * model.blocks.len());
    for r in parts.into_iter().flatten() {
        match r {
            Ok(s) => samples.push(s),
            Err(at) => faces[at.block as usize][at.face as usize] = FaceKind::Degenerate,
        }
    }
    samples
}

/// The samples of `face` of block `bi`, or the face itself where it is degenerate.
fn sample_or_degenerate(model: &Model, bi: usize, face: Face) -> Result<FaceSamples, FaceRef> {
    let block = &model.blocks[bi];
    let at = FaceRef {
        block: bi as u32,
        face,
    };
    let bsize = block.bbox().diagonal().max(f64::MIN_POSITIVE);
    let surface = block.geometry.face(face);
    if crate::intersect::is_degenerate(&surface, bsize) {
        return Err(at);
    }
    Ok(FaceSamples::new(at, surface))
}

impl FaceSamples {
    fn new(at: FaceRef, surface: SplineSurface) -> FaceSamples {
        let points: Vec<DVec3> = (0..MATCH_SAMPLES * MATCH_SAMPLES)
            .map(|i| eval_unit(&surface, sample_unit(i)))
            .collect();
        let centre = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let one_piece = surface.weights().is_none()
            && surface
                .knots()
                .iter()
                .all(|k| k.n() == k.order() && k.order() <= MATCH_SAMPLES);
        FaceSamples {
            at,
            surface,
            points,
            centre,
            one_piece,
        }
    }
}

/// The samples of one face of `model`, `None` where its block is not in the model.
fn sample_face(model: &Model, at: FaceRef) -> Option<FaceSamples> {
    let block = model.blocks.get(at.block as usize)?;
    Some(FaceSamples::new(at, block.geometry.face(at.face)))
}

/// The point of `surface` at `unit` in its unit square.
fn eval_unit(surface: &SplineSurface, unit: [f64; 2]) -> DVec3 {
    surface.eval(unit_to_face(surface, unit)).point
}

/// The map under which `b`'s samples coincide with `a`'s within `tol`, if any: on the
/// `MATCH_SAMPLES^2` grid, then (for the map found) at the midpoints between the grid points,
/// where two faces that agree at the grid alone (a parametrisation that differs inside its
/// elements) part.
fn face_map(a: &FaceSamples, b: &FaceSamples, tol: f64) -> Option<FaceMap> {
    FaceMap::ALL
        .into_iter()
        .find(|map| faces_coincide(a, b, *map, tol))
}

/// Whether `a` and `b` coincide under `map`, at the samples and between them.
fn faces_coincide(a: &FaceSamples, b: &FaceSamples, map: FaceMap, tol: f64) -> bool {
    (0..a.points.len()).all(|i| {
        let j = sample_index(map.apply(sample_unit(i)));
        a.points[i].distance(b.points[j]) <= tol
    }) && ((a.one_piece && b.one_piece)
        || coincide_between_samples(&a.surface, &b.surface, map, tol))
}

/// Whether `a` and `b` coincide under `map` at the midpoints of the sample grid's cells.
fn coincide_between_samples(a: &SplineSurface, b: &SplineSurface, map: FaceMap, tol: f64) -> bool {
    let n = (MATCH_SAMPLES - 1) as f64;
    (0..(MATCH_SAMPLES - 1) * (MATCH_SAMPLES - 1)).all(|k| {
        let unit = [
            ((k % (MATCH_SAMPLES - 1)) as f64 + 0.5) / n,
            ((k / (MATCH_SAMPLES - 1)) as f64 + 0.5) / n,
        ];
        eval_unit(a, unit).distance(eval_unit(b, map.apply(unit))) <= tol
    })
}

/// Whether the shown field ([`crate::voxel::shown_field`]) agrees on both sides of `f` at the
/// face sample grid, within [`FIELD_MATCH_REL`] of the larger of `span` (the field's range) and
/// the values.
fn field_matches(model: &Model, topo: &Topology, f: &Interface, span: f64) -> bool {
    let dom = model.blocks[f.a.block as usize].geometry.domain();
    let pairs: Vec<(f64, f64)> = (0..MATCH_SAMPLES * MATCH_SAMPLES)
        .filter_map(|i| {
            let unit = sample_unit(i);
            let mut uvw = [0.0; 3];
            for (k, a) in f.a.face.free_axes().into_iter().enumerate() {
                let (lo, hi) = dom[a];
                uvw[a] = lo + unit[k] * (hi - lo);
            }
            let (lo, hi) = dom[f.a.face.axis()];
            uvw[f.a.face.axis()] = if f.a.face.is_max() { hi } else { lo };
            let (other, there) = topo.across(model, f.a.block, f.a.face, uvw)?;
            Some((
                crate::voxel::shown_field(model, f.a.block as usize, uvw),
                crate::voxel::shown_field(model, other as usize, there),
            ))
        })
        .collect();
    pairs.iter().all(|&(x, y)| {
        let scale = span.max(x.abs()).max(y.abs()).max(f64::MIN_POSITIVE);
        (x - y).abs() <= FIELD_MATCH_REL * scale
    })
}

/// Per block the smallest block index of its component under `interfaces` (union-find): the
/// blocks a segment runs through (interfaces the field is continuous across).
fn components(n: usize, interfaces: &[Interface]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let p = parent[parent[x as usize] as usize];
            parent[x as usize] = p;
            x = p;
        }
        x
    }
    for f in interfaces.iter().filter(|f| f.field_continuous) {
        let (ra, rb) = (root(&mut parent, f.a.block), root(&mut parent, f.b.block));
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
    (0..n as u32).map(|b| root(&mut parent, b)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_maps_invert_and_round_trip_their_codes() {
        for (c, m) in FaceMap::ALL.into_iter().enumerate() {
            assert_eq!(m.code(), c as u32);
            for u in [[0.0, 0.0], [0.25, 0.75], [1.0, 0.5]] {
                let back = m.inverse().apply(m.apply(u));
                assert!((back[0] - u[0]).abs() < 1e-15 && (back[1] - u[1]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn the_multi_block_part_has_conforming_interfaces() {
        let model = crate::builtin::by_name("multi_block_part").unwrap();
        let topo = Topology::find(&model);
        assert_eq!(topo.components(), 1, "{:?}", topo.component);
        assert!(!topo.interfaces.is_empty());
        let n = model.blocks.len();
        assert_eq!(
            topo.boundary_faces() + topo.degenerate_faces() + 2 * topo.interfaces.len(),
            6 * n
        );
    }
}
