//! Transfer functions: the scene's form (a preset or explicit points, normalized or in field
//! units), the presets, and the resolved piecewise-linear function in field units with its
//! lookup table for the GPU.

use serde::{Deserialize, Serialize};

/// How transfer-function point values are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TfDomain {
    /// Values in [0, 1], mapped onto `range` (default: the model's field range).
    #[default]
    Normalized,
    /// Values in field units.
    Field,
}

/// The transfer function of a scene: a named preset or explicit points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTransferFunction", into = "RawTransferFunction")]
pub enum TransferFunctionSpec {
    /// `preset = "rainbow"` (see [`preset_names`]); presets are normalized, mapped onto `range`
    /// or the field range.
    Preset {
        name: String,
        range: Option<[f64; 2]>,
    },
    /// `points = [[value, r, g, b, a], ...]`, sorted by value, colours and alpha in [0, 1] (alpha
    /// is the opacity of one standard length).
    Points {
        points: Vec<[f64; 5]>,
        domain: TfDomain,
        range: Option<[f64; 2]>,
    },
}

impl Default for TransferFunctionSpec {
    fn default() -> Self {
        Self::Preset {
            name: "rainbow".into(),
            range: None,
        }
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransferFunction {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    domain: Option<TfDomain>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    range: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    points: Option<Vec<[f64; 5]>>,
}

/// Why a `[transfer_function]` table is not a [`TransferFunctionSpec`] (serde reports it at the
/// `transfer_function` key).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
enum TransferFunctionSpecError {
    #[error("give either `preset` or `points`, not both")]
    PresetAndPoints,
    #[error("needs `preset = \"name\"` or `points = [[value, r, g, b, a], ...]`")]
    Neither,
    #[error("`domain` applies to `points` only (presets are normalized)")]
    DomainOnPreset,
}

impl TryFrom<RawTransferFunction> for TransferFunctionSpec {
    type Error = TransferFunctionSpecError;
    fn try_from(r: RawTransferFunction) -> Result<Self, TransferFunctionSpecError> {
        match (r.preset, r.points) {
            (Some(_), Some(_)) => Err(TransferFunctionSpecError::PresetAndPoints),
            (None, None) => Err(TransferFunctionSpecError::Neither),
            (Some(name), None) => match r.domain {
                Some(_) => Err(TransferFunctionSpecError::DomainOnPreset),
                None => Ok(Self::Preset {
                    name,
                    range: r.range,
                }),
            },
            (None, Some(points)) => Ok(Self::Points {
                points,
                domain: r.domain.unwrap_or_default(),
                range: r.range,
            }),
        }
    }
}

impl From<TransferFunctionSpec> for RawTransferFunction {
    fn from(t: TransferFunctionSpec) -> Self {
        match t {
            TransferFunctionSpec::Preset { name, range } => Self {
                preset: Some(name),
                range,
                ..Self::default()
            },
            TransferFunctionSpec::Points {
                points,
                domain,
                range,
            } => Self {
                preset: None,
                domain: Some(domain),
                range,
                points: Some(points),
            },
        }
    }
}

/// The transfer-function presets, `[value, r, g, b, a]` with normalized values.
const PRESETS: [(&str, &[[f64; 5]]); 5] = [
    // Blue to red through cyan, green, yellow; opacity rising with the value.
    (
        "rainbow",
        &[
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.25, 0.0, 1.0, 1.0, 0.05],
            [0.5, 0.0, 1.0, 0.0, 0.1],
            [0.75, 1.0, 1.0, 0.0, 0.2],
            [1.0, 1.0, 0.0, 0.0, 0.4],
        ],
    ),
    // Black and transparent to white and half opaque.
    (
        "grey",
        &[[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 0.5]],
    ),
    // Moreland's diverging cool-warm map; the middle is nearly transparent.
    (
        "cool_warm",
        &[
            [0.0, 0.230, 0.299, 0.754, 0.3],
            [0.5, 0.865, 0.865, 0.865, 0.02],
            [1.0, 0.706, 0.016, 0.150, 0.3],
        ],
    ),
    // Thesis 5.3 / 4.1 (cases A and B, after Fuchs & Hjelmervik): highly transparent almost
    // everywhere, linear in some intervals, with sharp transitions into two narrow opaque bands
    // (a yellow plateau at 0.35-0.38 and a red peak at 0.72), hard for discretised models.
    (
        "case_a_sparse",
        &[
            [0.0, 0.0, 0.0, 0.6, 0.0],
            [0.2, 0.0, 0.3, 1.0, 0.02],
            [0.3, 0.0, 0.8, 0.8, 0.04],
            [0.34, 0.0, 0.8, 0.8, 0.04],
            [0.35, 1.0, 1.0, 0.0, 0.6],
            [0.38, 1.0, 1.0, 0.0, 0.6],
            [0.39, 0.0, 0.8, 0.2, 0.03],
            [0.6, 0.2, 0.9, 0.2, 0.03],
            [0.7, 0.9, 0.5, 0.0, 0.06],
            [0.72, 1.0, 0.0, 0.0, 0.9],
            [0.74, 0.9, 0.5, 0.0, 0.06],
            [1.0, 1.0, 1.0, 1.0, 0.1],
        ],
    ),
    // Thesis 5.6 / fig. 5.1 (case C): largely opaque and black, with three narrow colour peaks
    // (0.02 wide) that large sampling distances skip; rays mostly end by early termination.
    (
        "case_c_black_peaks",
        &[
            [0.0, 0.0, 0.0, 0.0, 0.8],
            [0.24, 0.0, 0.0, 0.0, 0.8],
            [0.25, 1.0, 0.2, 0.1, 1.0],
            [0.26, 0.0, 0.0, 0.0, 0.8],
            [0.49, 0.0, 0.0, 0.0, 0.8],
            [0.5, 0.2, 1.0, 0.2, 1.0],
            [0.51, 0.0, 0.0, 0.0, 0.8],
            [0.74, 0.0, 0.0, 0.0, 0.8],
            [0.75, 0.2, 0.4, 1.0, 1.0],
            [0.76, 0.0, 0.0, 0.0, 0.8],
            [1.0, 0.0, 0.0, 0.0, 0.8],
        ],
    ),
];

pub(super) const PRESET_NAMES: [&str; 5] = [
    "rainbow",
    "grey",
    "cool_warm",
    "case_a_sparse",
    "case_c_black_peaks",
];

/// Names of the transfer-function presets.
pub fn preset_names() -> &'static [&'static str] {
    &PRESET_NAMES
}

/// The points `[value, r, g, b, a]` (normalized values) of preset `name`.
pub fn preset(name: &str) -> Option<&'static [[f64; 5]]> {
    PRESETS.iter().find(|p| p.0 == name).map(|p| p.1)
}

/// A transfer function's points `[value, r, g, b, a]`, their domain and the explicit range.
pub type TfParts<'a> = (&'a [[f64; 5]], TfDomain, Option<[f64; 2]>);

impl TransferFunctionSpec {
    /// The points, their domain and the explicit range (presets: normalized).
    pub fn parts(&self) -> Option<TfParts<'_>> {
        match self {
            Self::Preset { name, range } => preset(name).map(|p| (p, TfDomain::Normalized, *range)),
            Self::Points {
                points,
                domain,
                range,
            } => Some((points.as_slice(), *domain, *range)),
        }
    }

    /// The transfer function in field units. Normalized values map onto `range` if given, else
    /// onto `field_range`, else onto [0, 1].
    ///
    /// An empty (or, relative to its magnitude, vanishing) range `[lo, lo]`, a constant field, is
    /// widened upwards to `[lo, lo + w]` with `w = 1e-5 max(|lo|, |hi|)` (1e-5 for a field that is
    /// 0 everywhere), as ParaView does: the field then shows the transfer function's colour at
    /// its low end, and the domain stays finite and non-empty in f32 on the GPU. A non-finite
    /// range is an error.
    pub fn resolve(
        &self,
        field_range: Option<(f64, f64)>,
    ) -> Result<TransferFunction, TransferFunctionError> {
        let Some((points, domain, range)) = self.parts() else {
            let name = match self {
                Self::Preset { name, .. } => name.clone(),
                Self::Points { .. } => String::new(),
            };
            return Err(TransferFunctionError::UnknownPreset { name });
        };
        let map: Box<dyn Fn(f64) -> f64> = match domain {
            TfDomain::Field => Box::new(|v| v),
            TfDomain::Normalized => {
                let (lo, hi) = range
                    .map(|r| (r[0], r[1]))
                    .or(field_range)
                    .unwrap_or((0.0, 1.0));
                let (lo, hi) = widen_range(lo, hi)?;
                // Not `lo + v (hi - lo)`: `hi - lo` overflows for a range like [-1e308, 1e308].
                Box::new(move |v| {
                    if v >= 1.0 {
                        hi
                    } else {
                        lo * (1.0 - v) + hi * v
                    }
                })
            }
        };
        TransferFunction::new(
            points
                .iter()
                .map(|p| TfPoint {
                    value: map(p[0]),
                    rgba: [p[1] as f32, p[2] as f32, p[3] as f32, p[4] as f32],
                })
                .collect(),
        )
    }
}

/// `[lo, hi]` as the transfer function's domain: an error where not finite or reversed, and
/// widened upwards where empty or too narrow for f32 (see [`TransferFunctionSpec::resolve`]).
pub fn widen_range(lo: f64, hi: f64) -> Result<(f64, f64), RangeError> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(RangeError::NotFinite { lo, hi });
    }
    if hi < lo {
        return Err(RangeError::Reversed { lo, hi });
    }
    let scale = lo.abs().max(hi.abs());
    let min_width = if scale > 0.0 { 1e-5 * scale } else { 1e-5 };
    // Half the width is accepted, so that a widened range passes unchanged (the app saves it
    // as the scene's explicit range).
    if hi - lo >= 0.5 * min_width {
        return Ok((lo, hi));
    }
    let hi = lo + min_width;
    if hi.is_finite() {
        Ok((lo, hi))
    } else {
        // At the top of the f64 range: widen downwards instead.
        Ok((lo - min_width, lo))
    }
}

/// Why a value range is not a transfer function's domain ([`widen_range`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RangeError {
    #[error("the value range [{lo}, {hi}] is not finite")]
    NotFinite { lo: f64, hi: f64 },
    #[error("the value range [{lo}, {hi}] is reversed (lo > hi)")]
    Reversed { lo: f64, hi: f64 },
}

/// Why there is no transfer function: an unknown preset, a range that is no domain, or points
/// that break [`TransferFunction::new`]'s rules.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TransferFunctionError {
    #[error("unknown transfer-function preset")]
    UnknownPreset { name: String },
    #[error(transparent)]
    Range(#[from] RangeError),
    #[error("needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    #[error("point {index}: value {value} is not finite")]
    NonFiniteValue { index: usize, value: f64 },
    #[error("point {index}: channel {channel} is outside [0, 1]")]
    ChannelOutOfRange { index: usize, channel: f32 },
    #[error("point {index}: value {value} is below the previous {previous}")]
    Unsorted {
        index: usize,
        value: f64,
        previous: f64,
    },
    #[error("the values span nothing ({lo} .. {hi})")]
    EmptySpan { lo: f64, hi: f64 },
}

/// One transfer-function control point in field units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TfPoint {
    pub value: f64,
    /// Colour (linear RGB, the space of the background) and the opacity of one standard length.
    pub rgba: [f32; 4],
}

/// Sub-steps of adaptive supersampling across the transfer function's narrowest linear piece.
pub const FEATURE_SUB_STEPS: f64 = 16.0;

/// A piecewise-linear RGBA transfer function over field values, constant beyond its end points.
/// Equal consecutive values make a step (right-continuous).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    points: Vec<TfPoint>,
}

/// Entries of the transfer-function table the GPU interpolates ([`TransferFunction::bake`]).
pub const TF_TABLE_ENTRIES: usize = 4096;

impl TransferFunction {
    /// At least 2 points, finite, sorted by value (non-decreasing) with last > first, and every
    /// channel in [0, 1].
    pub fn new(points: Vec<TfPoint>) -> Result<Self, TransferFunctionError> {
        if points.len() < 2 {
            return Err(TransferFunctionError::TooFewPoints(points.len()));
        }
        for (index, p) in points.iter().enumerate() {
            if !p.value.is_finite() {
                return Err(TransferFunctionError::NonFiniteValue {
                    index,
                    value: p.value,
                });
            }
            if let Some(&channel) = p.rgba.iter().find(|c| !(0.0..=1.0).contains(*c)) {
                return Err(TransferFunctionError::ChannelOutOfRange { index, channel });
            }
            if index > 0 && p.value < points[index - 1].value {
                return Err(TransferFunctionError::Unsorted {
                    index,
                    value: p.value,
                    previous: points[index - 1].value,
                });
            }
        }
        let (lo, hi) = (points[0].value, points[points.len() - 1].value);
        if hi <= lo {
            return Err(TransferFunctionError::EmptySpan { lo, hi });
        }
        Ok(Self { points })
    }

    /// [`Self::new`] from `(value, rgba)` pairs.
    pub fn from_pairs(points: &[(f64, [f32; 4])]) -> Result<Self, TransferFunctionError> {
        Self::new(
            points
                .iter()
                .map(|&(value, rgba)| TfPoint { value, rgba })
                .collect(),
        )
    }

    pub fn points(&self) -> &[TfPoint] {
        &self.points
    }

    /// Whether every point is transparent (then the function is transparent everywhere: it
    /// interpolates its points linearly): a volume with it composites nothing, so a frame
    /// whose isosurfaces or slices are all it shows skips the volume's compositing.
    pub fn is_transparent(&self) -> bool {
        self.points().iter().all(|p| p.rgba[3] <= 0.0)
    }

    /// The smallest gap between two points with different values over [`FEATURE_SUB_STEPS`]:
    /// a scalar that moves by at most this between two sub-steps resolves every linear piece
    /// of the function (adaptive supersampling's sub-step; the right-endpoint sum of the
    /// compositing is then as accurate across the narrowest piece as the thesis' 20 steps
    /// across one sampling interval). Steps (equal values) have no width to resolve.
    pub fn feature_size(&self) -> f64 {
        let gap = self
            .points
            .windows(2)
            .map(|w| w[1].value - w[0].value)
            .filter(|g| *g > 0.0)
            .fold(f64::INFINITY, f64::min);
        let (lo, hi) = self.domain();
        gap.min(hi - lo) / FEATURE_SUB_STEPS
    }

    /// The value interval the points span (first, last).
    pub fn domain(&self) -> (f64, f64) {
        (
            self.points[0].value,
            self.points[self.points.len() - 1].value,
        )
    }

    /// RGBA at `value`: linear between neighbouring points, clamped beyond the ends (NaN gives the
    /// first point's colour).
    pub fn eval(&self, value: f64) -> [f32; 4] {
        let p = &self.points;
        let i = p.partition_point(|q| q.value <= value);
        if i == 0 {
            return p[0].rgba;
        }
        if i == p.len() {
            return p[p.len() - 1].rgba;
        }
        let (a, b) = (&p[i - 1], &p[i]);
        let t = (value - a.value) / (b.value - a.value);
        let mut out = [0.0f32; 4];
        for c in 0..4 {
            out[c] = (a.rgba[c] as f64 + t * (b.rgba[c] as f64 - a.rgba[c] as f64)) as f32;
        }
        out
    }

    /// `n` (>= 2) entries sampled at `lo + (hi - lo) i / (n - 1)` over [`Self::domain`]: a lookup
    /// table for the GPU (index with `(value - lo) / (hi - lo) * (n - 1)`). Narrow peaks need an
    /// `n` well above `(hi - lo) / peak width`.
    pub fn bake(&self, n: usize) -> Vec<[f32; 4]> {
        let n = n.max(2);
        let (lo, hi) = self.domain();
        (0..n)
            .map(|i| self.eval(lo + (hi - lo) * i as f64 / (n - 1) as f64))
            .collect()
    }
}
