//! G+Smo XML files: `TensorBSpline3` and `TensorNurbs3` geometries.
//!
//! The layout, as G+Smo writes it:
//! ```xml
//! <xml>
//!   <Geometry type="TensorBSpline3" id="0">
//!     <Basis type="TensorBSplineBasis3">
//!       <Basis type="BSplineBasis" index="0"><KnotVector degree="2">0 0 0 1 1 1</KnotVector></Basis>
//!       <Basis type="BSplineBasis" index="1">...</Basis>
//!       <Basis type="BSplineBasis" index="2">...</Basis>
//!     </Basis>
//!     <coefs geoDim="3">x y z   (one control point per row, u fastest)</coefs>
//!   </Geometry>
//!   <Geometry type="TensorNurbs3" id="1">
//!     <Basis type="TensorNurbsBasis3">
//!       <Basis type="TensorBSplineBasis3">...</Basis>
//!       <weights>w0 w1 ...</weights>
//!     </Basis>
//!     <coefs geoDim="3">...</coefs>   (Euclidean, not homogeneous)
//!   </Geometry>
//! </xml>
//! ```
//! `degree` is the polynomial degree (order = degree + 1). `geoDim="1"` gives a scalar field
//! volume. Other geometry types (curves, surfaces, THB-splines) are skipped with a warning.
//! Errors name the file, the geometry index (counting every `<Geometry>` element in document
//! order), the XML line and the problem.
//!
//! A `<MultiPatch parDim="3">` states which faces are interfaces and which are boundary
//! ([`multipatch`]); it is read into [`GismoFile::stated_topology`] for a check against the
//! geometry ([`crate::topology::Topology::check_stated`]).
//!
//! Some of G+Smo's own files start with a comment before the `<?xml ...?>` declaration, which
//! XML forbids (the declaration must come first) and G+Smo's reader accepts. Such a
//! declaration is blanked out (replaced by spaces, so that lines and columns stay where they
//! are): without it the file is a comment followed by the document, which is well-formed.

mod multipatch;

use crate::error::{LoadError, Location, SplineError};
use crate::knots::KnotVector;
use crate::topology::StatedTopology;
use crate::volume::{MAX_DIM, SplineVolume, checked_point_count};
use roxmltree::{Document, Node};
use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::Path;

/// Volumes read from a G+Smo XML file, with warnings about skipped geometries.
#[derive(Clone, Debug, PartialEq)]
pub struct GismoFile {
    pub volumes: Vec<GismoVolume>,
    pub warnings: Vec<String>,
    /// The interfaces and boundary of the file's first `<MultiPatch parDim="3">`, with
    /// [`crate::topology::FaceRef::block`] an index into `volumes`; `None` without one.
    pub stated_topology: Option<StatedTopology>,
}

/// One trivariate geometry of a G+Smo file.
#[derive(Clone, Debug, PartialEq)]
pub struct GismoVolume {
    pub volume: SplineVolume,
    /// Index among all `<Geometry>` elements of the file.
    pub geometry_index: usize,
    /// The `id` attribute, if any.
    pub id: Option<String>,
    /// 1-based line of the `<Geometry>` element.
    pub line: usize,
}

/// Reads the trivariate geometries (`TensorBSpline3`, `TensorNurbs3`) of a G+Smo XML text, in
/// document order. Other geometry types are skipped (see [`read_gismo_full`] for the
/// warnings). `path` is only used in error messages.
pub fn read_gismo(text: &str, path: &Path) -> Result<Vec<SplineVolume>, LoadError> {
    Ok(read_gismo_full(text, path)?
        .volumes
        .into_iter()
        .map(|v| v.volume)
        .collect())
}

/// Reads a G+Smo XML file from disk, with warnings.
pub fn read_gismo_file(path: &Path) -> Result<GismoFile, LoadError> {
    let text = super::g2::read_text(path)?;
    read_gismo_full(&text, path)
}

/// Like [`read_gismo`], keeping per-volume details and the warnings.
pub fn read_gismo_full(text: &str, path: &Path) -> Result<GismoFile, LoadError> {
    let text = without_late_declaration(text);
    let doc = Document::parse(&text).map_err(|e| {
        let pos = e.pos();
        LoadError::parse(
            path,
            Location {
                object: None,
                line: Some(pos.row as usize),
                token: None,
            },
            format!("not well-formed XML: {e}"),
        )
    })?;
    let cx = Cx { path, doc: &doc };
    let mut volumes = Vec::new();
    let mut warnings = Vec::new();
    let geometries: Vec<Node> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Geometry"))
        .collect();
    for (gi, g) in geometries.iter().enumerate() {
        let ty = g.attribute("type").unwrap_or("");
        let line = cx.line(*g);
        match ty {
            "TensorBSpline3" | "TensorNurbs3" => {
                let volume = cx.geometry(gi, *g, ty == "TensorNurbs3")?;
                volumes.push(GismoVolume { volume, geometry_index: gi, id: g.attribute("id").map(str::to_string), line });
            }
            _ => warnings.push(format!(
                "{}: geometry {gi}, line {line}: skipped a Geometry of type '{ty}'; only TensorBSpline3 and TensorNurbs3 are read",
                path.display()
            )),
        }
    }
    if geometries.is_empty() {
        return Err(LoadError::parse(
            path,
            Location {
                object: None,
                line: Some(cx.line(doc.root_element())),
                token: None,
            },
            "the file holds no <Geometry> element",
        ));
    }
    let stated_topology = multipatch::read(&cx, &geometries, &volumes, &mut warnings)?;
    Ok(GismoFile {
        volumes,
        warnings,
        stated_topology,
    })
}

/// `text` with its XML declaration blanked out where comments (or whitespace) precede it;
/// `text` itself otherwise.
fn without_late_declaration(text: &str) -> Cow<'_, str> {
    let mut at = 0;
    loop {
        let rest = &text[at..];
        let skip = rest.len() - rest.trim_start().len();
        at += skip;
        if !text[at..].starts_with("<!--") {
            break;
        }
        match text[at + 4..].find("-->") {
            Some(end) => at += 4 + end + 3,
            None => return Cow::Borrowed(text),
        }
    }
    let rest = &text[at..];
    let is_declaration =
        rest.starts_with("<?xml") && rest[5..].starts_with(|c: char| c.is_whitespace() || c == '?');
    if at == 0 || !is_declaration {
        return Cow::Borrowed(text);
    }
    let Some(end) = rest.find("?>") else {
        return Cow::Borrowed(text);
    };
    let blank: String = rest[..end + 2]
        .chars()
        .map(|c| if c == '\n' { '\n' } else { ' ' })
        .collect();
    Cow::Owned(format!("{}{blank}{}", &text[..at], &rest[end + 2..]))
}

#[derive(Clone, Copy)]
struct Cx<'d, 'i, 'p> {
    path: &'p Path,
    doc: &'d Document<'i>,
}

/// One number and where it is.
#[derive(Clone, Copy)]
struct Num<'a> {
    value: f64,
    line: usize,
    text: &'a str,
}

impl<'d, 'i> Cx<'d, 'i, '_> {
    fn line(&self, n: Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }

    fn err(&self, gi: usize, line: usize, token: Option<&str>, message: String) -> LoadError {
        LoadError::parse(
            self.path,
            Location {
                object: Some(gi),
                line: Some(line),
                token: token.map(str::to_string),
            },
            format!("geometry {gi}: {message}"),
        )
    }

    fn spline_err(
        &self,
        gi: usize,
        line: usize,
        token: Option<&str>,
        source: SplineError,
    ) -> LoadError {
        LoadError::Spline {
            path: self.path.to_path_buf(),
            location: Box::new(Location {
                object: Some(gi),
                line: Some(line),
                token: token.map(str::to_string),
            }),
            error: source,
        }
    }

    /// The element child of `node` with tag `tag` (and `type` attribute `ty` if given).
    fn child(
        &self,
        gi: usize,
        node: Node<'d, 'i>,
        tag: &str,
        ty: Option<&str>,
    ) -> Result<Node<'d, 'i>, LoadError> {
        node.children()
            .find(|c| c.has_tag_name(tag) && ty.is_none_or(|t| c.attribute("type") == Some(t)))
            .ok_or_else(|| {
                let what = match ty {
                    Some(t) => format!("<{tag} type=\"{t}\">"),
                    None => format!("<{tag}>"),
                };
                self.err(
                    gi,
                    self.line(node),
                    None,
                    format!("<{}> has no {what} child", node.tag_name().name()),
                )
            })
    }

    /// All numbers in the text of `node` (its text children), with their lines.
    fn numbers(
        &self,
        gi: usize,
        node: Node<'d, 'i>,
        what: &str,
    ) -> Result<Vec<Num<'d>>, LoadError> {
        if let Some(f) = node.attribute("format")
            && !f.eq_ignore_ascii_case("ascii")
        {
            return Err(self.err(
                gi,
                self.line(node),
                Some(f),
                format!("{what}: format=\"{f}\" is not supported (only ASCII)"),
            ));
        }
        let mut out = Vec::new();
        for t in node.children() {
            if t.is_element() {
                return Err(self.err(
                    gi,
                    self.line(t),
                    Some(t.tag_name().name()),
                    format!(
                        "{what}: unexpected element <{}> among the numbers",
                        t.tag_name().name()
                    ),
                ));
            }
            if !t.is_text() {
                continue;
            }
            let Some(text) = t.text() else { continue };
            let mut line = self.line(t);
            let mut rest = text;
            loop {
                // Skip whitespace, counting lines.
                let skip = rest
                    .find(|c: char| !c.is_whitespace())
                    .unwrap_or(rest.len());
                line += rest.get(..skip).unwrap_or("").matches('\n').count();
                rest = rest.get(skip..).unwrap_or("");
                if rest.is_empty() {
                    break;
                }
                let len = rest.find(char::is_whitespace).unwrap_or(rest.len());
                let (tok, tail) = rest.split_at(len);
                rest = tail;
                match tok.parse::<f64>() {
                    Ok(v) if v.is_finite() => out.push(Num {
                        value: v,
                        line,
                        text: tok,
                    }),
                    Ok(_) => {
                        return Err(self.err(
                            gi,
                            line,
                            Some(tok),
                            format!(
                                "{what}: value {} is '{tok}', not a finite number (NaN/Inf)",
                                out.len()
                            ),
                        ));
                    }
                    Err(_) => {
                        return Err(self.err(
                            gi,
                            line,
                            Some(tok),
                            format!("{what}: value {} is '{tok}', not a number", out.len()),
                        ));
                    }
                }
            }
        }
        Ok(out)
    }

    fn usize_attr(&self, gi: usize, node: Node<'d, 'i>, name: &str) -> Result<usize, LoadError> {
        let line = self.line(node);
        let tag = node.tag_name().name();
        let v = node
            .attribute(name)
            .ok_or_else(|| self.err(gi, line, None, format!("<{tag}> has no {name} attribute")))?;
        v.trim().parse::<usize>().map_err(|_| {
            self.err(
                gi,
                line,
                Some(v),
                format!("<{tag}> {name}=\"{v}\" is not a non-negative integer"),
            )
        })
    }

    /// The three knot vectors of a `TensorBSplineBasis3`.
    fn tensor_basis(&self, gi: usize, basis: Node<'d, 'i>) -> Result<[KnotVector; 3], LoadError> {
        let mut parts: Vec<(usize, Node)> = Vec::new();
        for (k, b) in basis
            .children()
            .filter(|c| c.has_tag_name("Basis"))
            .enumerate()
        {
            let idx = match b.attribute("index") {
                Some(_) => self.usize_attr(gi, b, "index")?,
                None => k,
            };
            parts.push((idx, b));
        }
        if parts.len() != 3 {
            return Err(self.err(
                gi,
                self.line(basis),
                None,
                format!(
                    "TensorBSplineBasis3 has {} <Basis> children, expected 3",
                    parts.len()
                ),
            ));
        }
        parts.sort_by_key(|p| p.0);
        let mut kvs = Vec::with_capacity(3);
        for (d, (idx, b)) in parts.into_iter().enumerate() {
            if idx != d {
                return Err(self.err(
                    gi,
                    self.line(b),
                    None,
                    format!("the BSplineBasis indices of the TensorBSplineBasis3 are not 0, 1, 2 (found {idx} at place {d})"),
                ));
            }
            let ty = b.attribute("type").unwrap_or("");
            if ty != "BSplineBasis" {
                return Err(self.err(
                    gi,
                    self.line(b),
                    Some(ty),
                    format!(
                        "direction {d}: basis type '{ty}' is not supported (expected BSplineBasis)"
                    ),
                ));
            }
            let kv = self.child(gi, b, "KnotVector", None)?;
            let degree = self.usize_attr(gi, kv, "degree")?;
            let what = format!("KnotVector of direction {d}");
            let nums = self.numbers(gi, kv, &what)?;
            let knots: Vec<f64> = nums.iter().map(|n| n.value).collect();
            let order = degree.saturating_add(1);
            let k = KnotVector::new(knots, order).map_err(|e| {
                let at = match &e {
                    SplineError::DecreasingKnot { index, .. }
                    | SplineError::Multiplicity { index, .. } => nums.get(*index).copied(),
                    _ => None,
                };
                self.spline_err(
                    gi,
                    at.map_or(self.line(kv), |n| n.line),
                    at.map(|n| n.text),
                    e,
                )
            })?;
            kvs.push(k);
        }
        let [a, b, c]: [KnotVector; 3] = kvs.try_into().map_err(|_| {
            self.err(
                gi,
                self.line(basis),
                None,
                "internal: expected three knot vectors".into(),
            )
        })?;
        Ok([a, b, c])
    }

    fn geometry(&self, gi: usize, g: Node<'d, 'i>, nurbs: bool) -> Result<SplineVolume, LoadError> {
        let (knots, weights) = if nurbs {
            let nb = self.child(gi, g, "Basis", Some("TensorNurbsBasis3"))?;
            let tb = self.child(gi, nb, "Basis", Some("TensorBSplineBasis3"))?;
            let knots = self.tensor_basis(gi, tb)?;
            let wn = self.child(gi, nb, "weights", None)?;
            (knots, Some((wn, self.numbers(gi, wn, "weights")?)))
        } else {
            let tb = self.child(gi, g, "Basis", Some("TensorBSplineBasis3"))?;
            (self.tensor_basis(gi, tb)?, None)
        };
        let n = [knots[0].n(), knots[1].n(), knots[2].n()];
        let npts =
            checked_point_count(&n).map_err(|e| self.spline_err(gi, self.line(g), None, e))?;
        let cn = self.child(gi, g, "coefs", None)?;
        let dim = self.usize_attr(gi, cn, "geoDim")?;
        if dim == 0 || dim > MAX_DIM {
            return Err(self.spline_err(gi, self.line(cn), None, SplineError::Dimension(dim)));
        }
        let coefs = self.numbers(gi, cn, "coefs")?;
        if coefs.len() != npts * dim {
            return Err(self.err(
                gi,
                self.line(cn),
                None,
                format!(
                    "coefs has {} numbers, expected {} = {} control points ({}x{}x{}) x geoDim {dim}",
                    coefs.len(),
                    npts * dim,
                    npts,
                    n[0],
                    n[1],
                    n[2]
                ),
            ));
        }
        let w = match &weights {
            Some((wn, w)) => {
                if w.len() != npts {
                    return Err(self.err(
                        gi,
                        self.line(*wn),
                        None,
                        format!(
                            "weights has {} numbers, expected {npts} (one per control point)",
                            w.len()
                        ),
                    ));
                }
                Some(w.iter().map(|n| n.value).collect::<Vec<f64>>())
            }
            None => None,
        };
        SplineVolume::new(knots, dim, coefs.iter().map(|n| n.value).collect(), w).map_err(|e| {
            let at = match (&e, &weights) {
                (SplineError::BadWeight { point, .. }, Some((_, w))) => w.get(*point).copied(),
                _ => None,
            };
            self.spline_err(
                gi,
                at.map_or(self.line(cn), |n| n.line),
                at.map(|n| n.text),
                e,
            )
        })
    }
}

/// Writes volumes as G+Smo XML (`TensorBSpline3`, or `TensorNurbs3` with Euclidean coefficients
/// and a weights list), ids 0, 1, ..., with shortest round-trip float formatting.
pub fn write_gismo<'a>(volumes: impl IntoIterator<Item = &'a SplineVolume>) -> String {
    let mut s = String::from("<xml>\n");
    for (id, v) in volumes.into_iter().enumerate() {
        let nurbs = v.is_rational();
        let ty = if nurbs {
            "TensorNurbs3"
        } else {
            "TensorBSpline3"
        };
        let _ = writeln!(s, "  <Geometry type=\"{ty}\" id=\"{id}\">");
        let ind = if nurbs {
            s.push_str("    <Basis type=\"TensorNurbsBasis3\">\n");
            "      "
        } else {
            "    "
        };
        let _ = writeln!(s, "{ind}<Basis type=\"TensorBSplineBasis3\">");
        for (d, kv) in v.knots().iter().enumerate() {
            let _ = writeln!(
                s,
                "{ind}  <Basis type=\"BSplineBasis\" index=\"{d}\">\n{ind}    <KnotVector degree=\"{}\">{}</KnotVector>\n{ind}  </Basis>",
                kv.degree(),
                join(kv.knots().iter().copied())
            );
        }
        let _ = writeln!(s, "{ind}</Basis>");
        if let Some(w) = v.weights() {
            let _ = writeln!(s, "      <weights>{}</weights>", join(w.iter().copied()));
            s.push_str("    </Basis>\n");
        }
        let _ = write!(s, "    <coefs geoDim=\"{}\">", v.dim());
        for p in 0..v.num_ctrl() {
            s.push('\n');
            s.push_str(&join(v.control_value(p).iter().copied()));
        }
        s.push_str("</coefs>\n  </Geometry>\n");
    }
    s.push_str("</xml>\n");
    s
}

fn join(it: impl Iterator<Item = f64>) -> String {
    let mut s = String::new();
    for (i, x) in it.enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{x}");
    }
    s
}
