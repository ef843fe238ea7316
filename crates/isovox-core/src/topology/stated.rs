//! Interfaces and boundary faces a file states (G+Smo's `<MultiPatch>`), held against the
//! geometry.
//!
//! Why: a stated topology is what the file's author meant; where it and the geometry disagree,
//! one of them is wrong (a mislabelled side, an orientation flag, a patch moved after the
//! topology was written), and the renderer follows the geometry. [`Topology::check_stated`]
//! lists the disagreements so that `isovox info` can show them.

use super::{FaceKind, FaceMap, FaceRef, INTERFACE_TOLERANCE, Interface, Topology, face_map};
use crate::model::Model;
use std::fmt;

/// One interface as a file states it: `a`'s unit face parameter is `b`'s `map.apply`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatedInterface {
    pub a: FaceRef,
    pub b: FaceRef,
    pub map: FaceMap,
    /// 1-based line of the interface in the file.
    pub line: usize,
}

/// A stated boundary face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatedBoundary {
    pub face: FaceRef,
    /// 1-based line of the entry in the file.
    pub line: usize,
}

/// The topology a file states, in block indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StatedTopology {
    pub interfaces: Vec<StatedInterface>,
    pub boundary: Vec<StatedBoundary>,
    /// 1-based line of the element that states it (`<MultiPatch>`).
    pub line: usize,
}

/// A disagreement between a stated topology and the geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mismatch {
    /// The stated faces do not coincide under the stated map; `coincide_under` is the map they
    /// coincide under where there is one (a wrong orientation), `None` where they do not
    /// coincide at all.
    NotConfirmed {
        stated: StatedInterface,
        coincide_under: Option<FaceMap>,
    },
    /// The geometry has this interface; the file does not state it.
    NotStated { interface: Interface },
    /// The file states this face as boundary; the geometry shares it with another face.
    BoundaryIsInterface {
        stated: StatedBoundary,
        interface: Interface,
    },
}

fn side(f: FaceRef) -> String {
    format!("block {} {}", f.block, f.face.name())
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mismatch::NotConfirmed {
                stated,
                coincide_under: Some(m),
            } => write!(
                f,
                "line {}: stated interface {} - {} (face map {}) coincides only under face map {}",
                stated.line,
                side(stated.a),
                side(stated.b),
                stated.map.code(),
                m.code()
            ),
            Mismatch::NotConfirmed {
                stated,
                coincide_under: None,
            } => write!(
                f,
                "line {}: stated interface {} - {}: the faces do not coincide",
                stated.line,
                side(stated.a),
                side(stated.b)
            ),
            Mismatch::NotStated { interface } => write!(
                f,
                "interface {} - {} (face map {}) is not stated",
                side(interface.a),
                side(interface.b),
                interface.map.code()
            ),
            Mismatch::BoundaryIsInterface { stated, interface } => write!(
                f,
                "line {}: {} is stated as boundary but is an interface {} - {}",
                stated.line,
                side(stated.face),
                side(interface.a),
                side(interface.b)
            ),
        }
    }
}

impl Topology {
    /// Where `stated` and the geometry disagree: stated interfaces whose faces do not coincide
    /// under the stated map (tested directly, within [`Topology::tolerance`]), interfaces found
    /// here that are not stated, and stated boundary faces found to be interfaces. Empty where
    /// they agree. Stated faces outside the model count as not coinciding.
    pub fn check_stated(&self, model: &Model, stated: &StatedTopology) -> Vec<Mismatch> {
        let tol = if self.tolerance > 0.0 {
            self.tolerance
        } else {
            INTERFACE_TOLERANCE * model.size()
        };
        let mut out = Vec::new();
        for s in &stated.interfaces {
            let samples = [s.a, s.b].map(|f| super::sample_face(model, f));
            let (Some(a), Some(b)) = (&samples[0], &samples[1]) else {
                out.push(Mismatch::NotConfirmed {
                    stated: *s,
                    coincide_under: None,
                });
                continue;
            };
            if super::faces_coincide(a, b, s.map, tol) {
                continue;
            }
            out.push(Mismatch::NotConfirmed {
                stated: *s,
                coincide_under: face_map(a, b, tol),
            });
        }
        let is_stated = |f: &Interface| {
            stated
                .interfaces
                .iter()
                .any(|s| (s.a, s.b) == (f.a, f.b) || (s.a, s.b) == (f.b, f.a))
        };
        for f in self.interfaces.iter().filter(|f| !is_stated(f)) {
            out.push(Mismatch::NotStated { interface: *f });
        }
        for b in &stated.boundary {
            if let FaceKind::Interface(k) = self.kind(b.face.block, b.face.face)
                && let Some(interface) = self.interfaces.get(k as usize)
            {
                out.push(Mismatch::BoundaryIsInterface {
                    stated: *b,
                    interface: *interface,
                });
            }
        }
        out
    }
}
