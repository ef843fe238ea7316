//! Non-conforming contacts: boundary faces that touch over an area without a conforming map (a
//! neighbour split into smaller blocks, a T-junction, a shifted or differently parametrised
//! face).
//!
//! Why: such faces keep per-block handling (each is intersected as a boundary face of its own
//! block), which is correct but costs what the interfaces save; `isovox info` lists them so that a
//! user sees where a model is not conforming.
//!
//! How, cheaply: candidate pairs are faces whose control-point boxes (which hold the faces)
//! overlap within the tolerance ([`super::grid::overlapping_pairs`]); a pair touches where an
//! interior probe point of one face lies on the other within the tolerance (a closest-point
//! Newton on [`SplineSurface::eval`]) with parallel normals. Interior probes keep faces that
//! only share an edge apart (an edge is all their common points); parallel normals keep faces
//! that cross each other apart.

use super::{FaceRef, FaceSamples, MATCH_SAMPLES, grid, sample_unit, unit_to_face};
use crate::volume::{Aabb, SplineSurface};
use glam::DVec3;

/// Two boundary faces that touch over an area without a conforming map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Contact {
    pub a: FaceRef,
    pub b: FaceRef,
}

/// Interior probes per direction, at the midpoints `(i + 0.5) / PROBES` of the unit square.
const PROBES: usize = 4;

/// The sine of the largest angle between the normals of two faces that touch.
const PARALLEL: f64 = 1e-3;

/// Gauss-Newton steps of the closest-point search (it converges quadratically onto a face a
/// point lies on; a point off the face only needs to be told apart from one on it).
const NEWTON_STEPS: usize = 16;

/// A point inside a face and its unit normal.
struct Probe {
    point: DVec3,
    normal: DVec3,
}

/// The contacts among `faces` (the boundary faces), sorted by their faces.
pub(super) fn find(faces: &[&FaceSamples], tol: f64) -> Vec<Contact> {
    let boxes: Vec<Aabb> = faces
        .iter()
        .map(|f| control_box(&f.surface).expanded(tol))
        .collect();
    let probes: Vec<Vec<Probe>> = faces.iter().map(|f| probes(&f.surface)).collect();
    let key = |f: FaceRef| (f.block, f.face as u32);
    let mut out: Vec<Contact> = grid::overlapping_pairs(&boxes, 16.0 * tol)
        .into_iter()
        .filter(|&(i, j)| {
            touches(&probes[i], faces[j], &boxes[j], tol)
                || touches(&probes[j], faces[i], &boxes[i], tol)
        })
        .map(|(i, j)| {
            let (a, b) = (faces[i].at, faces[j].at);
            if key(a) <= key(b) {
                Contact { a, b }
            } else {
                Contact { a: b, b: a }
            }
        })
        .collect();
    out.sort_by_key(|c| (key(c.a), key(c.b)));
    out
}

/// The box of a face's control points (the face lies in their convex hull).
fn control_box(surface: &SplineSurface) -> Aabb {
    let mut b = Aabb::EMPTY;
    for c in surface.coefs().chunks_exact(surface.dim()) {
        b.include(DVec3::new(c[0], c[1], c[2]));
    }
    b
}

fn unit_normal(ds: DVec3, dt: DVec3) -> DVec3 {
    ds.cross(dt).normalize_or_zero()
}

fn probes(surface: &SplineSurface) -> Vec<Probe> {
    (0..PROBES * PROBES)
        .map(|k| {
            let unit = [
                ((k % PROBES) as f64 + 0.5) / PROBES as f64,
                ((k / PROBES) as f64 + 0.5) / PROBES as f64,
            ];
            let e = surface.eval(unit_to_face(surface, unit));
            Probe {
                point: e.point,
                normal: unit_normal(e.ds, e.dt),
            }
        })
        .collect()
}

/// Whether a probe of one face lies on `face` (whose box, expanded by `tol`, is `bbox`).
fn touches(probes: &[Probe], face: &FaceSamples, bbox: &Aabb, tol: f64) -> bool {
    probes.iter().any(|p| {
        if !bbox.contains(p.point) || p.normal == DVec3::ZERO {
            return false;
        }
        let (on, normal) = closest_point(face, p.point);
        on.distance(p.point) <= tol && p.normal.cross(normal).length() <= PARALLEL
    })
}

/// The point of `face` closest to `x` (locally, from the nearest of its samples) and the unit
/// normal there.
fn closest_point(face: &FaceSamples, x: DVec3) -> (DVec3, DVec3) {
    let s = &face.surface;
    let nearest = (0..MATCH_SAMPLES * MATCH_SAMPLES)
        .min_by(|&i, &j| {
            face.points[i]
                .distance_squared(x)
                .total_cmp(&face.points[j].distance_squared(x))
        })
        .unwrap_or(0);
    let dom = s.domain();
    let mut st = unit_to_face(s, sample_unit(nearest));
    for _ in 0..NEWTON_STEPS {
        let e = s.eval(st);
        let r = e.point - x;
        let (a11, a12, a22) = (e.ds.dot(e.ds), e.ds.dot(e.dt), e.dt.dot(e.dt));
        let det = a11 * a22 - a12 * a12;
        if det <= 1e-14 * a11 * a22 || !det.is_finite() {
            break;
        }
        let (b1, b2) = (-e.ds.dot(r), -e.dt.dot(r));
        let step = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        let next = [0, 1].map(|k| (st[k] + step[k]).clamp(dom[k].0, dom[k].1));
        let settled = (0..2).all(|k| (next[k] - st[k]).abs() <= 1e-15 * (dom[k].1 - dom[k].0));
        st = next;
        if settled {
            break;
        }
    }
    let e = s.eval(st);
    (e.point, unit_normal(e.ds, e.dt))
}
