//! Parametrised built-in names: the twisted beam of any element count and any built-in split
//! into smaller blocks (the syntax is in the module's table). Many-block models for tests and
//! benches, built on demand, never written to `assets/models`.

use super::*;
use crate::SplineError;
use crate::split;

/// The most elements a twisted beam may have.
pub const MAX_BEAM_ELEMENTS: usize = 100_000;
/// The most blocks a split built-in may have.
pub const MAX_SPLIT_BLOCKS: usize = 100_000;

/// The prefix of the twisted beams' names (`twisted_beam_NXxNYxNZ`).
const BEAM_PREFIX: &str = "twisted_beam_";
/// The suffix that splits every block into blocks of at most `K x K x K` elements.
const SPLIT_SUFFIX: &str = "_split";
/// The suffix that splits every block into one block per element (`_split1`).
const BLOCKS_SUFFIX: &str = "_blocks";

/// Why a name is not a built-in model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BuiltinError {
    #[error(
        "unknown built-in model '{name}' (known: {}; and twisted_beam_NXxNYxNZ, NAME_blocks, NAME_splitK)",
        NAMES.join(", ")
    )]
    Unknown { name: String },
    #[error("built-in model '{name}': {problem}")]
    Malformed { name: String, problem: String },
    #[error("built-in model '{name}': {what} {got} is past the limit of {max}")]
    TooLarge {
        name: String,
        what: &'static str,
        got: usize,
        max: usize,
    },
    #[error("built-in model '{name}': {error}")]
    Spline { name: String, error: SplineError },
}

/// A parsed built-in name.
enum Spec {
    Fixed(&'static Entry),
    /// Elements per axis of a one-block twisted beam.
    Beam([usize; 3]),
    /// A built-in with every block split into blocks of at most `k^3` elements.
    Split(Box<Spec>, usize),
}

/// The built-in model `name`: one of [`names`] or a parametrised name. Deterministic: the same
/// name gives the same model, bit for bit.
pub fn resolve(name: &str) -> Result<Model, BuiltinError> {
    build(&parse(name, name)?, name)
}

/// Whether `name` is a built-in model, without building it: the syntax and the size limits.
pub fn check(name: &str) -> Result<(), BuiltinError> {
    parse(name, name).map(|_| ())
}

fn malformed(name: &str, problem: impl Into<String>) -> BuiltinError {
    BuiltinError::Malformed {
        name: name.into(),
        problem: problem.into(),
    }
}

/// Parses `part` (a suffix-stripped piece of `name`, which errors name).
fn parse(part: &str, name: &str) -> Result<Spec, BuiltinError> {
    if let Some(base) = part.strip_suffix(BLOCKS_SUFFIX) {
        return Ok(Spec::Split(Box::new(parse(base, name)?), 1));
    }
    if let Some(pos) = part.rfind(SPLIT_SUFFIX) {
        let k = &part[pos + SPLIT_SUFFIX.len()..];
        if !k.contains('_') {
            let k = match k.parse::<usize>() {
                Ok(k) if k >= 1 => k,
                _ => {
                    return Err(malformed(
                        name,
                        format!("'{SPLIT_SUFFIX}{k}': K of _splitK must be a whole number >= 1"),
                    ));
                }
            };
            return Ok(Spec::Split(Box::new(parse(&part[..pos], name)?), k));
        }
    }
    if let Some(dims) = part.strip_prefix(BEAM_PREFIX) {
        return parse_beam(dims, name).map(Spec::Beam);
    }
    if part == "twisted_beam" {
        return Err(malformed(name, "give the elements: twisted_beam_NXxNYxNZ"));
    }
    entry(part)
        .map(Spec::Fixed)
        .ok_or(BuiltinError::Unknown { name: name.into() })
}

/// `NXxNYxNZ`: three element counts, each at least 1, at most [`MAX_BEAM_ELEMENTS`] in all.
fn parse_beam(dims: &str, name: &str) -> Result<[usize; 3], BuiltinError> {
    let parts: Vec<&str> = dims.split('x').collect();
    if parts.len() != 3 {
        return Err(malformed(
            name,
            format!("'{dims}' is not NXxNYxNZ (three element counts, e.g. 8x8x32)"),
        ));
    }
    let mut n = [0; 3];
    for (d, p) in parts.iter().enumerate() {
        n[d] = match p.parse::<usize>() {
            Ok(v) if v >= 1 => v,
            _ => {
                return Err(malformed(
                    name,
                    format!("element count '{p}' in '{dims}' must be a whole number >= 1"),
                ));
            }
        };
    }
    let total = n
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .unwrap_or(usize::MAX);
    if total > MAX_BEAM_ELEMENTS {
        return Err(BuiltinError::TooLarge {
            name: name.into(),
            what: "element count",
            got: total,
            max: MAX_BEAM_ELEMENTS,
        });
    }
    Ok(n)
}

fn build(spec: &Spec, name: &str) -> Result<Model, BuiltinError> {
    match spec {
        Spec::Fixed(e) => Ok((e.build)()),
        Spec::Beam(n) => Ok(twisted_beam(*n)),
        Spec::Split(base, k) => {
            let model = build(base, name)?;
            let blocks = split::split_block_count(&model, *k);
            if blocks > MAX_SPLIT_BLOCKS {
                return Err(BuiltinError::TooLarge {
                    name: name.into(),
                    what: "block count",
                    got: blocks,
                    max: MAX_SPLIT_BLOCKS,
                });
            }
            split::split_model(&model, *k).map_err(|error| BuiltinError::Spline {
                name: name.into(),
                error,
            })
        }
    }
}

/// **Twisted beam** (one block): [`twisted_bar`]'s geometry and field as trilinear (degree 1)
/// elements, `n[0] x n[1] x n[2]` of them (u across the width, v across the height, w along the
/// bar), both interpolating the exact twist and stress at the element corners. Its split
/// (`twisted_beam_NXxNYxNZ_blocks`) is the same function as one-element blocks: the pair whose
/// images must agree whatever the block count. `n` must be at least 1 per axis.
pub fn twisted_beam(n: [usize; 3]) -> Model {
    let knots = n.map(|e| uniform(2, e.max(1), 0.0, 1.0));
    let nodes =
        |d: usize| -> Vec<f64> { (0..knots[d].n()).map(|i| knots[d].greville(i)).collect() };
    let (gu, gv, gw) = (nodes(0), nodes(1), nodes(2));
    let count = gu.len() * gv.len() * gw.len();
    let mut coefs = Vec::with_capacity(3 * count);
    let mut values = Vec::with_capacity(count);
    // Degree 1: the Greville points are the nodes and the interpolant takes the values there.
    for &w in &gw {
        for &v in &gv {
            for &u in &gu {
                coefs.extend(twisted_bar_map([u, v, w]));
                values.extend(twisted_bar_stress([u, v, w]));
            }
        }
    }
    let geometry = SplineVolume::new(knots.clone(), 3, coefs, None).expect("beam is valid");
    let field = SplineVolume::new(knots, 1, values, None).expect("beam field is valid");
    Model {
        blocks: vec![block("twisted_beam".into(), geometry, field)],
        field_name: Some("torsion stress".into()),
        vector_name: None,
        derived: None,
    }
}
