//! GoTools `.g2` files: SplineVolume (class 700) reader and writer.
//!
//! Layout of one object: `700 1 0 naux [aux...]`, `dim rational`, then per parametric direction
//! `n order` and `n + order` knots, then `n1*n2*n3` control points with the first index fastest.
//! Rational coefficients are homogeneous: `w*x w*y w*z w`.
//!
//! The reader works on a whitespace-separated token stream (line breaks carry no meaning) and
//! remembers the 1-based line of every token, so every error names the file, the 0-based object
//! index, the line, the token and the problem. Curves (class 100) and surfaces (class 200) are
//! read past with a warning; LR-splines (class 193, 293, 793) and unknown classes are errors.
//! Sizes are checked before anything of that size is allocated, and no allocation made while
//! reading is larger than the text itself warrants, so a corrupt header cannot allocate
//! terabytes. Nothing here panics on any input.

use crate::error::{LoadError, Location, SplineError};
use crate::knots::{KnotVector, MAX_ORDER};
use crate::volume::{MAX_CONTROL_POINTS, MAX_DIM, SplineVolume, checked_point_count};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// GoTools class number of a SplineCurve.
pub const CLASS_SPLINE_CURVE: i64 = 100;
/// GoTools class number of a SplineSurface.
pub const CLASS_SPLINE_SURFACE: i64 = 200;
/// GoTools class number of a SplineVolume.
pub const CLASS_SPLINE_VOLUME: i64 = 700;
/// Largest number of auxiliary header integers accepted (GoTools writes 0 or 4 colour bytes).
pub const MAX_AUX: usize = 1 << 16;

/// A parsed `.g2` file: its spline volumes, in file order, and warnings about what was skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct G2File {
    pub volumes: Vec<G2Volume>,
    pub warnings: Vec<String>,
}

/// One SplineVolume object of a `.g2` file.
#[derive(Clone, Debug, PartialEq)]
pub struct G2Volume {
    pub volume: SplineVolume,
    /// The auxiliary header integers (e.g. 4 RGBA colour bytes), usually empty.
    pub aux: Vec<i64>,
    /// 1-based line of the object's header.
    pub line: usize,
}

/// Reads a `.g2` file from disk. See [`read_g2`].
pub fn read_g2_file(path: &Path) -> Result<G2File, LoadError> {
    let text = read_text(path)?;
    read_g2(&text, path)
}

/// Reads a file as UTF-8 text; a non-UTF-8 file is a parse error naming the line of the first
/// bad byte.
pub(crate) fn read_text(path: &Path) -> Result<String, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e
            .as_bytes()
            .get(..at)
            .map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
        LoadError::parse(
            path,
            Location {
                object: None,
                line: Some(line),
                token: None,
            },
            format!("the file is not UTF-8 text (bad byte at offset {at})"),
        )
    })
}

/// Parses `.g2` text. `path` is only used in error messages.
///
/// Every object must be a SplineVolume (700), SplineCurve (100) or SplineSurface (200); curves
/// and surfaces are skipped with a warning. A file without any object is an error.
pub fn read_g2(text: &str, path: &Path) -> Result<G2File, LoadError> {
    let mut r = Reader {
        path,
        toks: Tokens::new(text),
        object: 0,
    };
    let mut volumes = Vec::new();
    let mut warnings = Vec::new();
    while let Some(first) = r.toks.peek() {
        let header_line = first.line;
        let object = r.object;
        let class = r.class_number(object)?;
        let major = r.int("the major version")?;
        let minor = r.int("the minor version")?;
        let naux = r.count("the auxiliary data count", MAX_AUX)?;
        let mut aux = Vec::with_capacity(r.reserve(naux.0));
        for i in 0..naux.0 {
            aux.push(r.int(&format!("auxiliary value {i} of {}", naux.0))?);
        }
        if major != 1 {
            warnings.push(format!(
                "{}: object {object}, line {header_line}: header version {major}.{minor} (expected 1.0); read as 1.0",
                path.display()
            ));
        }
        match class {
            CLASS_SPLINE_VOLUME => {
                let volume = r.volume()?;
                volumes.push(G2Volume {
                    volume,
                    aux,
                    line: header_line,
                });
            }
            CLASS_SPLINE_CURVE => {
                r.skip_spline(1)?;
                warnings.push(format!(
                    "{}: object {object}, line {header_line}: skipped a SplineCurve (class 100); only volumes are used",
                    path.display()
                ));
            }
            CLASS_SPLINE_SURFACE => {
                r.skip_spline(2)?;
                warnings.push(format!(
                    "{}: object {object}, line {header_line}: skipped a SplineSurface (class 200); only volumes are used",
                    path.display()
                ));
            }
            // class_number() only returns the three classes above.
            _ => {
                return Err(r.err_at(
                    header_line,
                    Some(class.to_string()),
                    format!("unsupported class {class}"),
                ));
            }
        }
        r.object += 1;
    }
    if r.object == 0 {
        return Err(LoadError::parse(
            path,
            Location {
                object: None,
                line: Some(r.toks.line),
                token: None,
            },
            "the file holds no objects (expected a GoTools class header such as '700 1 0 0')",
        ));
    }
    Ok(G2File { volumes, warnings })
}

/// One whitespace-separated token and its 1-based line.
#[derive(Clone, Copy, Debug)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

/// A lazy tokenizer over the text.
#[derive(Debug)]
struct Tokens<'a> {
    rest: &'a str,
    /// Line of the position `rest` starts at.
    line: usize,
    peeked: Option<Token<'a>>,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            rest: text,
            line: 1,
            peeked: None,
        }
    }

    fn scan(&mut self) -> Option<Token<'a>> {
        let mut start = None;
        for (i, c) in self.rest.char_indices() {
            if c.is_whitespace() {
                if c == '\n' {
                    self.line += 1;
                }
            } else {
                start = Some(i);
                break;
            }
        }
        let Some(start) = start else {
            self.rest = "";
            return None;
        };
        let tail = self.rest.get(start..).unwrap_or("");
        let len = tail.find(char::is_whitespace).unwrap_or(tail.len());
        let (tok, rest) = tail.split_at(len);
        self.rest = rest;
        Some(Token {
            text: tok,
            line: self.line,
        })
    }

    fn peek(&mut self) -> Option<Token<'a>> {
        if self.peeked.is_none() {
            self.peeked = self.scan();
        }
        self.peeked
    }

    fn next(&mut self) -> Option<Token<'a>> {
        match self.peeked.take() {
            Some(t) => Some(t),
            None => self.scan(),
        }
    }

    /// Bytes of text left: an upper bound on what can still be read (a number takes at least
    /// two bytes with its separator), used to cap allocations.
    fn remaining(&self) -> usize {
        self.rest.len() + self.peeked.map_or(0, |t| t.text.len())
    }
}

/// Where one parsed number came from.
#[derive(Clone, Copy, Debug)]
struct Src<'a> {
    line: usize,
    text: &'a str,
}

#[derive(Debug)]
struct Reader<'a, 'p> {
    path: &'p Path,
    toks: Tokens<'a>,
    object: usize,
}

impl<'a> Reader<'a, '_> {
    fn loc(&self, line: usize, token: Option<String>) -> Location {
        Location {
            object: Some(self.object),
            line: Some(line),
            token,
        }
    }

    fn err_at(&self, line: usize, token: Option<String>, message: impl Into<String>) -> LoadError {
        LoadError::parse(self.path, self.loc(line, token), message)
    }

    fn err_tok(&self, t: Src<'_>, message: impl Into<String>) -> LoadError {
        self.err_at(t.line, Some(t.text.to_string()), message)
    }

    fn spline_err(&self, t: Option<Src<'_>>, source: SplineError) -> LoadError {
        LoadError::Spline {
            path: self.path.to_path_buf(),
            location: Box::new(Location {
                object: Some(self.object),
                line: Some(t.map_or(self.toks.line, |t| t.line)),
                token: t.map(|t| t.text.to_string()),
            }),
            error: source,
        }
    }

    /// Capacity to reserve for `n` numbers: never more than the remaining text can hold.
    fn reserve(&self, n: usize) -> usize {
        n.min(self.toks.remaining() / 2 + 1)
    }

    fn next(&mut self, what: &str) -> Result<Src<'a>, LoadError> {
        match self.toks.next() {
            Some(t) => Ok(Src {
                line: t.line,
                text: t.text,
            }),
            None => Err(self.err_at(
                self.toks.line,
                None,
                format!(
                    "unexpected end of file while reading {what} of object {}",
                    self.object
                ),
            )),
        }
    }

    fn int(&mut self, what: &str) -> Result<i64, LoadError> {
        let t = self.next(what)?;
        t.text.parse::<i64>().map_err(|_| {
            self.err_tok(
                t,
                format!("expected an integer for {what}, found '{}'", t.text),
            )
        })
    }

    /// A non-negative count, at most `max` (checked before anything is allocated).
    fn count(&mut self, what: &str, max: usize) -> Result<(usize, Src<'a>), LoadError> {
        let t = self.next(what)?;
        let v = t.text.parse::<u64>().map_err(|_| {
            self.err_tok(
                t,
                format!(
                    "expected a non-negative integer for {what}, found '{}'",
                    t.text
                ),
            )
        })?;
        match usize::try_from(v) {
            Ok(v) if v <= max => Ok((v, t)),
            _ => Err(self.err_tok(t, format!("{what} is {v}, too large (limit {max})"))),
        }
    }

    fn float(&mut self, what: &dyn Fn() -> String) -> Result<(f64, Src<'a>), LoadError> {
        let t = match self.toks.next() {
            Some(t) => Src {
                line: t.line,
                text: t.text,
            },
            None => {
                return Err(self.err_at(
                    self.toks.line,
                    None,
                    format!(
                        "unexpected end of file while reading {} of object {}",
                        what(),
                        self.object
                    ),
                ));
            }
        };
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((v, t)),
            Ok(_) => Err(self.err_tok(
                t,
                format!("{} is '{}', not a finite number (NaN/Inf)", what(), t.text),
            )),
            Err(_) => Err(self.err_tok(
                t,
                format!("expected a number for {}, found '{}'", what(), t.text),
            )),
        }
    }

    /// The class number at the start of an object: a known class or a clear error.
    fn class_number(&mut self, object: usize) -> Result<i64, LoadError> {
        let t = self.next("the class number")?;
        let after = if object == 0 {
            String::new()
        } else {
            format!(" (after the end of object {})", object - 1)
        };
        let class = t.text.parse::<i64>().map_err(|_| {
            self.err_tok(
                t,
                format!("expected a GoTools class number at the start of object {object}, found '{}'{after}: trailing garbage?", t.text),
            )
        })?;
        match class {
            CLASS_SPLINE_CURVE | CLASS_SPLINE_SURFACE | CLASS_SPLINE_VOLUME => Ok(class),
            193 | 293 | 793 => {
                let kind = match class {
                    193 => "LRSplineCurve",
                    293 => "LRSplineSurface",
                    _ => "LRSplineVolume",
                };
                Err(self.err_tok(
                    t,
                    format!(
                        "class {class} ({kind}) is not supported: LR-splines are not tensor-product splines; \
                         convert to a SplineVolume (class 700)"
                    ),
                ))
            }
            _ => Err(self.err_tok(
                t,
                format!("unknown class number {class}{after}: only SplineVolume (700) is read, SplineCurve (100) and SplineSurface (200) are skipped"),
            )),
        }
    }

    /// `dim rational`.
    fn dim_rational(&mut self) -> Result<(usize, bool), LoadError> {
        let t = self.next("the dimension")?;
        let dim = t
            .text
            .parse::<u64>()
            .ok()
            .and_then(|d| usize::try_from(d).ok());
        let dim = match dim {
            Some(d) if (1..=MAX_DIM).contains(&d) => d,
            _ => {
                return Err(self.err_tok(
                    t,
                    format!("dimension '{}' is not supported (1..={MAX_DIM})", t.text),
                ));
            }
        };
        let t = self.next("the rational flag")?;
        let rational = match t.text {
            "0" => false,
            "1" => true,
            _ => {
                return Err(self.err_tok(
                    t,
                    format!("rational flag must be 0 or 1, found '{}'", t.text),
                ));
            }
        };
        Ok((dim, rational))
    }

    /// `n order` of direction `d` with the sanity checks, before any knot is read.
    fn n_order(&mut self, d: usize) -> Result<(usize, usize, Src<'a>), LoadError> {
        let (n, nt) = self.count(
            &format!("the control point count of direction {d}"),
            MAX_CONTROL_POINTS,
        )?;
        let t = self.next(&format!("the order of direction {d}"))?;
        let order = t.text.parse::<u64>().map_err(|_| {
            self.err_tok(
                t,
                format!(
                    "expected a non-negative integer for the order of direction {d}, found '{}'",
                    t.text
                ),
            )
        })?;
        let order = match usize::try_from(order) {
            Ok(o) if (1..=MAX_ORDER).contains(&o) => o,
            _ => {
                return Err(self.err_tok(
                    t,
                    format!("order {order} of direction {d} is not supported (1..={MAX_ORDER}, order = degree + 1)"),
                ));
            }
        };
        if n < order {
            return Err(self.err_tok(
                nt,
                format!("direction {d} has {n} control points, fewer than its order {order} (need n >= order)"),
            ));
        }
        Ok((n, order, nt))
    }

    /// `n order` and the knots of direction `d`, validated.
    fn knot_vector(&mut self, d: usize) -> Result<(KnotVector, Src<'a>), LoadError> {
        let (n, order, nt) = self.n_order(d)?;
        let nk = n + order;
        let mut knots = Vec::with_capacity(self.reserve(nk));
        let mut srcs = Vec::with_capacity(self.reserve(nk));
        for i in 0..nk {
            let (k, src) = self.float(&|| format!("knot {i} of {nk} in direction {d}"))?;
            knots.push(k);
            srcs.push(src);
        }
        let kv = KnotVector::new(knots, order).map_err(|e| {
            let at = match &e {
                SplineError::NonFiniteKnot { index, .. }
                | SplineError::DecreasingKnot { index, .. }
                | SplineError::Multiplicity { index, .. } => srcs.get(*index).copied(),
                SplineError::EmptyDomain { .. } => srcs.get(order - 1).copied(),
                _ => Some(nt),
            };
            self.spline_err(at, e)
        })?;
        Ok((kv, nt))
    }

    /// The body of a SplineVolume (after the header).
    fn volume(&mut self) -> Result<SplineVolume, LoadError> {
        let (dim, rational) = self.dim_rational()?;
        let (k0, _) = self.knot_vector(0)?;
        let (k1, _) = self.knot_vector(1)?;
        let (k2, n2t) = self.knot_vector(2)?;
        let npts = checked_point_count(&[k0.n(), k1.n(), k2.n()])
            .map_err(|e| self.spline_err(Some(n2t), e))?;
        let stride = dim + rational as usize;
        let total = npts * stride; // <= 2^24 * 5: no overflow
        let mut coefs = Vec::with_capacity(self.reserve(total));
        let mut weight_src = Vec::with_capacity(if rational { self.reserve(npts) } else { 0 });
        for p in 0..npts {
            for c in 0..stride {
                let (v, src) = self.float(&|| {
                    if rational && c == dim {
                        format!("the weight of control point {p} of {npts}")
                    } else {
                        format!("coordinate {c} of control point {p} of {npts}")
                    }
                })?;
                coefs.push(v);
                if rational && c == dim {
                    weight_src.push(src);
                }
            }
        }
        let knots = [k0, k1, k2];
        let built = if rational {
            SplineVolume::from_homogeneous(knots, dim, &coefs)
        } else {
            SplineVolume::new(knots, dim, coefs, None)
        };
        built.map_err(|e| {
            let at = match &e {
                SplineError::BadWeight { point, .. } => weight_src.get(*point).copied(),
                _ => None,
            };
            self.spline_err(at, e)
        })
    }

    /// Reads past a curve (`pardim` 1) or surface (`pardim` 2), checking that it is complete and
    /// made of numbers, without storing it.
    fn skip_spline(&mut self, pardim: usize) -> Result<(), LoadError> {
        let (dim, rational) = self.dim_rational()?;
        let mut ns = Vec::with_capacity(pardim);
        let mut last = None;
        for d in 0..pardim {
            let (n, order, nt) = self.n_order(d)?;
            for i in 0..n + order {
                self.float(&|| format!("knot {i} of {} in direction {d}", n + order))?;
            }
            ns.push(n);
            last = Some(nt);
        }
        let npts = checked_point_count(&ns).map_err(|e| self.spline_err(last, e))?;
        let stride = dim + rational as usize;
        for p in 0..npts {
            for c in 0..stride {
                self.float(&|| format!("coordinate {c} of control point {p} of {npts}"))?;
            }
        }
        Ok(())
    }
}

/// Writes volumes as a `.g2` text, deterministically (shortest round-trip float formatting), one
/// object per volume. Rational volumes are written homogeneous, as GoTools stores them.
pub fn write_volumes<'a>(volumes: impl IntoIterator<Item = &'a SplineVolume>) -> String {
    let mut s = String::new();
    for v in volumes {
        write_one(&mut s, v, &[]);
    }
    s
}

/// Writes `.g2` volumes with their auxiliary header data (the inverse of [`read_g2`]).
pub fn write_g2(volumes: &[G2Volume]) -> String {
    let mut s = String::new();
    for v in volumes {
        write_one(&mut s, &v.volume, &v.aux);
    }
    s
}

fn write_one(s: &mut String, v: &SplineVolume, aux: &[i64]) {
    let _ = write!(s, "700 1 0 {}", aux.len());
    for a in aux {
        let _ = write!(s, " {a}");
    }
    s.push('\n');
    let _ = writeln!(s, "{} {}", v.dim(), v.is_rational() as u8);
    for kv in v.knots() {
        let _ = writeln!(s, "{} {}", kv.n(), kv.order());
        let _ = writeln!(s, "{}", join(kv.knots().iter().copied()));
    }
    for p in 0..v.num_ctrl() {
        let w = v.weight(p);
        let c = v.control_value(p);
        if v.is_rational() {
            let _ = writeln!(s, "{}", join(c.iter().map(|x| x * w).chain([w])));
        } else {
            let _ = writeln!(s, "{}", join(c.iter().copied()));
        }
    }
    s.push('\n');
}

/// Writes volumes to a `.g2` file.
pub fn write_g2_file(path: &Path, volumes: &[G2Volume]) -> Result<(), LoadError> {
    std::fs::write(path, write_g2(volumes)).map_err(|source| LoadError::Io {
        path: PathBuf::from(path),
        error: source,
    })
}

fn join(it: impl Iterator<Item = f64>) -> String {
    let mut s = String::new();
    for (i, x) in it.enumerate() {
        if i > 0 {
            s.push(' ');
        }
        // `{}` on f64 is the shortest string that parses back to the same value. Normalise -0.
        let x = if x == 0.0 { 0.0 } else { x };
        let _ = write!(s, "{x}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.g2")
    }

    const CUBE: &str = "700 1 0 0\n3 0\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n\
        0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";

    #[test]
    fn reads_a_cube_and_round_trips() {
        let f = read_g2(CUBE, p()).expect("cube");
        assert_eq!(f.volumes.len(), 1);
        assert_eq!(f.volumes[0].volume.n_ctrl(), [2, 2, 2]);
        let again = read_g2(&write_g2(&f.volumes), p()).expect("again");
        assert_eq!(again.volumes, f.volumes);
    }

    #[test]
    fn skips_curves_and_surfaces() {
        let text = format!(
            "100 1 0 0\n2 0\n2 2\n0 0 1 1\n0 0\n1 1\n\
             200 1 0 0\n3 1\n2 2\n0 0 1 1\n2 2\n0 0 1 1\n0 0 0 1\n1 0 0 1\n0 1 0 1\n1 1 0 1\n{CUBE}"
        );
        let f = read_g2(&text, p()).expect("mixed");
        assert_eq!(f.volumes.len(), 1);
        assert_eq!(f.warnings.len(), 2);
        assert!(f.warnings[0].contains("SplineCurve"), "{:?}", f.warnings);
    }

    #[test]
    fn huge_header_fails_fast() {
        let e = read_g2("700 1 0 0\n3 0\n1000000000000 2\n", p()).expect_err("huge");
        assert!(e.to_string().contains("too large"), "{e}");
        let e = read_g2("700 1 0 0\n3 0\n4096 2\n", p()).expect_err("truncated");
        assert!(e.to_string().contains("unexpected end of file"), "{e}");
    }
}
