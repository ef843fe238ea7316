//! G+Smo's `<MultiPatch parDim="3">`: the patches, the interfaces and the boundary a file
//! states, as G+Smo reads them:
//! ```xml
//! <MultiPatch parDim="3">
//!   <patches type="id_range">0 1</patches>            (or type="id_index": 0 1 ...)
//!   <interfaces>0 2 1 1  0 1 2  1 1 1</interfaces>    (p1 s1 p2 s2, dirMap x3, dirOrientation x3)
//!   <boundary>0 1  0 3 ...</boundary>                 (patch side pairs)
//! </MultiPatch>
//! ```
//! Patches are `<Geometry>` ids. Sides are 1..6 = west, east, south, north, front, back =
//! umin, umax, vmin, vmax, wmin, wmax. `dirMap[i]` is the direction of patch 2 that direction
//! `i` of patch 1 runs along, `dirOrientation[i]` whether they run the same way (the entries of
//! the sides' normal direction are implied by the sides). The numbers are read as one stream
//! (interfaces need not be one a line), and several `<interfaces>` or `<boundary>` elements add
//! up. A missing `parDim` is taken as 3; other `parDim`s (surface and curve multipatches) are
//! skipped with a warning. Bad indices are errors naming the line.

use super::{Cx, GismoVolume};
use crate::error::{LoadError, Location};
use crate::topology::{FaceMap, FaceRef, StatedBoundary, StatedInterface, StatedTopology};
use crate::volume::Face;
use roxmltree::Node;
use std::collections::HashMap;

/// Numbers per stated interface in 3D: two patch sides, `dirMap` and `dirOrientation`.
const INTERFACE_LEN: usize = 4 + 2 * 3;

/// One integer and its line.
#[derive(Clone, Copy)]
struct Int<'a> {
    value: i64,
    line: usize,
    text: &'a str,
}

/// The stated topology of the file's first `<MultiPatch parDim="3">`, with patches as indices
/// into `volumes`, or `None` where there is none.
pub(super) fn read(
    cx: &Cx,
    geometries: &[Node],
    volumes: &[GismoVolume],
    warnings: &mut Vec<String>,
) -> Result<Option<StatedTopology>, LoadError> {
    let mut stated = None;
    for mp in cx
        .doc
        .descendants()
        .filter(|n| n.has_tag_name("MultiPatch"))
    {
        let line = cx.line(mp);
        match mp.attribute("parDim").map(str::trim) {
            None | Some("3") => {}
            Some(d) => {
                warnings.push(format!(
                    "{}: line {line}: skipped a <MultiPatch> with parDim=\"{d}\"; only volume multipatches (parDim 3) are read",
                    cx.path.display()
                ));
                continue;
            }
        }
        if stated.is_some() {
            warnings.push(format!(
                "{}: line {line}: a second volume <MultiPatch> is ignored; the first states the topology",
                cx.path.display()
            ));
            continue;
        }
        stated = Some(MultiPatch::read(cx, mp, geometries, volumes)?);
    }
    Ok(stated)
}

struct MultiPatch<'c, 'd, 'i, 'p> {
    cx: &'c Cx<'d, 'i, 'p>,
    /// Geometry id of each patch -> its index into the file's volumes.
    patches: HashMap<i64, u32>,
}

impl<'c, 'd, 'i, 'p> MultiPatch<'c, 'd, 'i, 'p> {
    fn err(&self, line: usize, token: Option<&str>, message: String) -> LoadError {
        LoadError::parse(
            self.cx.path,
            Location {
                object: None,
                line: Some(line),
                token: token.map(str::to_string),
            },
            format!("<MultiPatch>: {message}"),
        )
    }

    fn read(
        cx: &'c Cx<'d, 'i, 'p>,
        mp: Node<'d, 'i>,
        geometries: &[Node],
        volumes: &[GismoVolume],
    ) -> Result<StatedTopology, LoadError> {
        let mut this = MultiPatch {
            cx,
            patches: HashMap::new(),
        };
        let line = cx.line(mp);
        let pn = mp
            .children()
            .find(|c| c.has_tag_name("patches"))
            .ok_or_else(|| this.err(line, None, "has no <patches> child".into()))?;
        let ids = this.patch_ids(pn, geometries.len())?;
        let volume_of: HashMap<i64, usize> = volumes
            .iter()
            .enumerate()
            .filter_map(|(vi, v)| Some((v.id.as_deref()?.trim().parse::<i64>().ok()?, vi)))
            .collect();
        for id in ids {
            let Some(&vi) = volume_of.get(&id.value) else {
                let other = geometries
                    .iter()
                    .find(|g| g.attribute("id").map(str::trim) == Some(id.text));
                let why = match other.and_then(|g| g.attribute("type")) {
                    Some(ty) => format!("is a {ty} geometry, not a volume"),
                    None => "is the id of no <Geometry>".to_string(),
                };
                return Err(this.err(id.line, Some(id.text), format!("patch {} {why}", id.value)));
            };
            if this.patches.insert(id.value, vi as u32).is_some() {
                return Err(this.err(
                    id.line,
                    Some(id.text),
                    format!("patch {} is listed twice", id.value),
                ));
            }
        }
        let mut stated = StatedTopology {
            line,
            ..StatedTopology::default()
        };
        for node in mp.children().filter(|c| c.has_tag_name("interfaces")) {
            let ints = this.integers(node, "interfaces")?;
            let groups = ints.chunks(INTERFACE_LEN);
            for g in groups {
                stated.interfaces.push(this.interface(g)?);
            }
        }
        for node in mp.children().filter(|c| c.has_tag_name("boundary")) {
            let ints = this.integers(node, "boundary")?;
            for g in ints.chunks(2) {
                let [p, s] = g else {
                    return Err(this.err(
                        g[0].line,
                        Some(g[0].text),
                        "boundary: the last patch has no side (the numbers are patch side pairs)"
                            .into(),
                    ));
                };
                stated.boundary.push(StatedBoundary {
                    face: this.side(p, s)?,
                    line: p.line,
                });
            }
        }
        Ok(stated)
    }

    /// The geometry ids of `<patches>` (of a file with `geometries` `<Geometry>` elements).
    fn patch_ids(&self, pn: Node<'d, 'i>, geometries: usize) -> Result<Vec<Int<'d>>, LoadError> {
        let line = self.cx.line(pn);
        let ints = self.integers(pn, "patches")?;
        match pn.attribute("type") {
            Some("id_index") => Ok(ints),
            Some("id_range") => {
                let [first, last] = ints[..] else {
                    return Err(self.err(
                        line,
                        None,
                        format!(
                            "<patches type=\"id_range\"> holds {} numbers, expected 2 (first and last id)",
                            ints.len()
                        ),
                    ));
                };
                let count = last
                    .value
                    .checked_sub(first.value)
                    .map(|d| d.saturating_add(1));
                if !count.is_some_and(|c| (1..=geometries as i64).contains(&c)) {
                    return Err(self.err(
                        line,
                        Some(last.text),
                        format!(
                            "id_range {} {} does not name 1 to {geometries} geometries (the file's <Geometry> count)",
                            first.value, last.value
                        ),
                    ));
                }
                Ok((first.value..=last.value)
                    .map(|value| Int { value, ..first })
                    .collect())
            }
            other => Err(self.err(
                line,
                other,
                format!(
                    "<patches> type {} is not supported (expected id_range or id_index)",
                    other.map_or("(none)".to_string(), |t| format!("'{t}'"))
                ),
            )),
        }
    }

    /// A patch side: the patch's geometry id and G+Smo's side number.
    fn side(&self, patch: &Int, side: &Int) -> Result<FaceRef, LoadError> {
        let Some(&block) = self.patches.get(&patch.value) else {
            return Err(self.err(
                patch.line,
                Some(patch.text),
                format!("patch {} is not among the <patches>", patch.value),
            ));
        };
        let face = usize::try_from(side.value)
            .ok()
            .and_then(|s| s.checked_sub(1))
            .and_then(|s| Face::ALL.get(s).copied())
            .ok_or_else(|| {
                self.err(
                    side.line,
                    Some(side.text),
                    format!(
                        "side {} of patch {} is not a side of a volume (1..6: west, east, south, north, front, back)",
                        side.value, patch.value
                    ),
                )
            })?;
        Ok(FaceRef { block, face })
    }

    /// One interface: `p1 s1 p2 s2 dirMap[3] dirOrientation[3]`.
    fn interface(&self, g: &[Int]) -> Result<StatedInterface, LoadError> {
        let &[p1, s1, p2, s2, m0, m1, m2, o0, o1, o2] = g else {
            return Err(self.err(
                g[0].line,
                Some(g[0].text),
                format!(
                    "interfaces: the last interface has {} numbers, expected {INTERFACE_LEN} (patch side patch side, dirMap x3, dirOrientation x3)",
                    g.len()
                ),
            ));
        };
        let (a, b) = (self.side(&p1, &s1)?, self.side(&p2, &s2)?);
        let dir_map = [m0, m1, m2].map(|m| usize::try_from(m.value).unwrap_or(usize::MAX));
        let mut seen = [false; 3];
        for (i, m) in [m0, m1, m2].iter().enumerate() {
            if dir_map[i] > 2 || std::mem::replace(&mut seen[dir_map[i]], true) {
                return Err(self.err(
                    m.line,
                    Some(m.text),
                    format!(
                        "interface of patches {} and {}: dirMap {} {} {} is not a permutation of 0 1 2",
                        p1.value, p2.value, m0.value, m1.value, m2.value
                    ),
                ));
            }
        }
        if dir_map[a.face.axis()] != b.face.axis() {
            return Err(self.err(
                m0.line,
                Some(m0.text),
                format!(
                    "interface of patches {} and {}: dirMap {} {} {} maps side {}'s normal direction {} to {}, not to side {}'s {}",
                    p1.value,
                    p2.value,
                    m0.value,
                    m1.value,
                    m2.value,
                    s1.value,
                    a.face.axis(),
                    dir_map[a.face.axis()],
                    s2.value,
                    b.face.axis()
                ),
            ));
        }
        let mut orient = [true; 3];
        for (i, o) in [o0, o1, o2].iter().enumerate() {
            orient[i] = match o.value {
                0 => false,
                1 => true,
                _ => {
                    return Err(self.err(
                        o.line,
                        Some(o.text),
                        format!(
                            "interface of patches {} and {}: dirOrientation {} is not 0 or 1",
                            p1.value, p2.value, o.value
                        ),
                    ));
                }
            };
        }
        Ok(StatedInterface {
            a,
            b,
            map: FaceMap::from_gismo(a.face, b.face, dir_map, orient),
            line: p1.line,
        })
    }

    /// The integers in the text of `node`, with their lines.
    fn integers(&self, node: Node<'d, 'i>, what: &str) -> Result<Vec<Int<'d>>, LoadError> {
        let mut out = Vec::new();
        for t in node.children().filter(|t| t.is_text()) {
            let Some(text) = t.text() else { continue };
            let mut line = self.cx.line(t);
            for (n, piece) in text.split('\n').enumerate() {
                if n > 0 {
                    line += 1;
                }
                for tok in piece.split_whitespace() {
                    let value = tok.parse::<i64>().map_err(|_| {
                        self.err(
                            line,
                            Some(tok),
                            format!("{what}: '{tok}' is not an integer"),
                        )
                    })?;
                    out.push(Int {
                        value,
                        line,
                        text: tok,
                    });
                }
            }
        }
        Ok(out)
    }
}
