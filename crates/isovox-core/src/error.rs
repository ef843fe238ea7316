//! Error types of the CPU crate.
//!
//! `SplineError` says what is wrong with a spline's data, independent of where it came from.
//! `LoadError` adds the where: file, object index, line/token, and wraps the `SplineError`.
//! Nothing in this crate panics on bad input; every constructor validates.

use std::path::PathBuf;

/// What is wrong with the data of a knot vector, volume or field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    #[error("order {order} is not supported (1..={max})")]
    Order { order: usize, max: usize },
    #[error("{got} knots are too few for order {order} (need at least {})", 2 * order)]
    KnotCount { got: usize, order: usize },
    #[error("knot {index} is {value}, not finite")]
    NonFiniteKnot { index: usize, value: f64 },
    #[error("knots are not non-decreasing: knot {index} is {value} after {prev}")]
    DecreasingKnot { index: usize, prev: f64, value: f64 },
    #[error("the parameter domain [{lo}, {hi}] is empty")]
    EmptyDomain { lo: f64, hi: f64 },
    #[error("knot {value} at index {index} has multiplicity above the order {order}")]
    Multiplicity {
        index: usize,
        value: f64,
        order: usize,
    },
    #[error("dimension {0} is not supported (1..=4)")]
    Dimension(usize),
    #[error("expected {expected} coefficients, got {got}")]
    CoefficientCount { expected: usize, got: usize },
    #[error("coefficient {index} (control point {point}) is {value}, not finite")]
    NonFiniteCoefficient {
        index: usize,
        point: usize,
        value: f64,
    },
    #[error("weight of control point {point} is {value}; weights must be finite and > 0")]
    BadWeight { point: usize, value: f64 },
    #[error("{what} of {got} is past the limit of {max}")]
    TooLarge {
        what: &'static str,
        got: usize,
        max: usize,
    },
    /// Domains as text (`[(0.0, 1.0), ...]`): keeps the error small to pass around.
    #[error("the field's parameter domain {field} differs from the geometry's {geometry}")]
    DomainMismatch { field: String, geometry: String },
    #[error("{0}")]
    Other(String),
}

/// Where in a file a problem was found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Location {
    /// 0-based object (volume/patch) index in the file, if the problem is inside one.
    pub object: Option<usize>,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// The offending token or element, if there is one.
    pub token: Option<String>,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if let Some(o) = self.object {
            parts.push(format!("object {o}"));
        }
        if let Some(l) = self.line {
            parts.push(format!("line {l}"));
        }
        if let Some(t) = &self.token {
            parts.push(format!("token '{t}'"));
        }
        write!(f, "{}", parts.join(", "))
    }
}

/// An error reading a model, field or scene, naming the file, the place and the problem.
/// Boxed payloads keep `Result<_, LoadError>` small.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    // The messages include their cause, so the cause is not also exposed as `source()` (anyhow
    // would print it twice).
    #[error("{path}: cannot read: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {}{message}", prefix(location))]
    Parse {
        path: PathBuf,
        location: Box<Location>,
        message: String,
    },
    #[error("{path}: {}{error}", prefix(location))]
    Spline {
        path: PathBuf,
        location: Box<Location>,
        error: SplineError,
    },
}

/// `"object 0, line 3: "`, or nothing for an empty location.
fn prefix(l: &Location) -> String {
    let s = l.to_string();
    if s.is_empty() { s } else { s + ": " }
}

impl LoadError {
    pub fn parse(path: impl Into<PathBuf>, location: Location, message: impl Into<String>) -> Self {
        Self::Parse {
            path: path.into(),
            location: Box::new(location),
            message: message.into(),
        }
    }
    pub fn spline(path: impl Into<PathBuf>, location: Location, source: SplineError) -> Self {
        Self::Spline {
            path: path.into(),
            location: Box::new(location),
            error: source,
        }
    }
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. } | Self::Parse { path, .. } | Self::Spline { path, .. } => path,
        }
    }
}
