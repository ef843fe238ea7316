//! Derived fields: what a model shows instead of its field, computed from the splines wherever
//! the field would be evaluated (a sample, a voxel, a hit), never from a resampled grid. Twin of
//! `shaders/derived.wgsl`.
//!
//! - `det_jacobian`: det J of the geometry map phi, exact at the point (J from phi's first
//!   derivatives). Where a parametrisation folds it changes sign; a left-handed block is
//!   negative throughout.
//! - `scaled_jacobian`: det J / (|phi_u| |phi_v| |phi_w|) in [-1, 1], the mesh-quality measure
//!   IGA users check before an analysis: 1 for orthogonal parameter lines, 0 where the map
//!   degenerates (a collapsed face, an axis), negative where it folds. A model without a field
//!   shows it by default.
//! - `gradient_magnitude`: |J^-T grad_u rho|, the field's world gradient's length.
//!
//! Their gradients (shading, Hermite slopes, isosurface normals) are central differences in the
//! parameters with the step [`DERIVED_STEP`] of each direction's domain, the same on the CPU and
//! the GPU: the second derivatives of phi they would need exactly are not evaluated anywhere.
//! Their range is sampled ([`derived_range`]): a derived field has no control values to bound it.

use crate::error::SplineError;
use crate::model::{Block, Model};
use crate::raycast::world_gradient;
use glam::{DMat3, DVec3};

/// A field derived from a model's splines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DerivedField {
    DetJacobian,
    ScaledJacobian,
    GradientMagnitude,
}

impl DerivedField {
    pub const ALL: [DerivedField; 3] = [
        DerivedField::DetJacobian,
        DerivedField::ScaledJacobian,
        DerivedField::GradientMagnitude,
    ];

    /// The name in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DerivedField::DetJacobian => "det_jacobian",
            DerivedField::ScaledJacobian => "scaled_jacobian",
            DerivedField::GradientMagnitude => "gradient_magnitude",
        }
    }

    /// The field of that [`DerivedField::name`], if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }

    /// What a legend or a summary calls it, given the model's field name.
    pub fn label(self, field: Option<&str>) -> String {
        match self {
            DerivedField::DetJacobian => "det J".to_string(),
            DerivedField::ScaledJacobian => "scaled Jacobian".to_string(),
            DerivedField::GradientMagnitude => format!("|grad {}|", field.unwrap_or("field")),
        }
    }

    /// Whether it needs the block's field (else the geometry alone defines it).
    pub fn needs_field(self) -> bool {
        self == DerivedField::GradientMagnitude
    }

    /// The kernels' `DERIVED` override constant (`shaders/derived.wgsl`; 0: the field itself).
    pub fn kernel_id(self) -> u32 {
        match self {
            DerivedField::DetJacobian => 1,
            DerivedField::ScaledJacobian => 2,
            DerivedField::GradientMagnitude => 3,
        }
    }
}

/// A model's derived field and its sampled range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    pub field: DerivedField,
    pub range: (f64, f64),
}

/// The step of the derived fields' central differences, relative to each direction's domain.
pub const DERIVED_STEP: f64 = 1e-3;

/// Samples per element and direction of [`derived_range`].
const RANGE_SAMPLES: usize = 5;

/// `model` showing `asked`, or (none asked for) the scaled Jacobian where it has no field: the
/// quality of the parametrisation says more than its parameter w would.
pub fn shown(model: Model, asked: Option<DerivedField>) -> Result<Model, SplineError> {
    let d = asked.or_else(|| (!model.has_field()).then_some(DerivedField::ScaledJacobian));
    match d {
        Some(_) => model.with_derived(d),
        None => Ok(model),
    }
}

/// What a reader tells of a model without a field that shows a derived one by default (its
/// name and range), or `None`.
pub fn no_field_note(model: &Model) -> Option<String> {
    let d = model.derived.filter(|_| !model.has_field())?;
    Some(format!(
        "the model has no field: showing its {} (range [{:.4}, {:.4}])",
        d.field.label(None),
        d.range.0,
        d.range.1
    ))
}

/// `d` of `block` at `uvw` (clamped to the domain). Twin of `derived_value` in derived.wgsl.
pub fn derived_value(block: &Block, d: DerivedField, uvw: [f64; 3]) -> f64 {
    let uvw = clamp_to_domain(block, uvw);
    let (_, j) = block.geometry.point_jacobian(uvw);
    jacobian_value(block, d, j, uvw)
}

/// `d` from the Jacobian `j` of `block` at `uvw`.
fn jacobian_value(block: &Block, d: DerivedField, j: DMat3, uvw: [f64; 3]) -> f64 {
    let det = j.determinant();
    match d {
        DerivedField::DetJacobian => det,
        DerivedField::ScaledJacobian => {
            // In [-1, 1] by Hadamard's inequality; the clamp takes rounding's excess.
            let n = j.x_axis.length() * j.y_axis.length() * j.z_axis.length();
            if n > 0.0 {
                (det / n).clamp(-1.0, 1.0)
            } else {
                0.0
            }
        }
        DerivedField::GradientMagnitude => match &block.field {
            Some(f) => {
                let e = f.eval_d1(uvw);
                let g = DVec3::new(e.d1[0][0], e.d1[1][0], e.d1[2][0]);
                world_gradient(j, g).length()
            }
            None => 0.0,
        },
    }
}

/// `d` of `block` at `uvw` and its gradient in the parameters, by central differences of
/// [`DERIVED_STEP`] of each direction's domain (one-sided where the step leaves it). Twin of
/// `derived_gradient` in derived.wgsl.
pub fn derived_gradient(block: &Block, d: DerivedField, uvw: [f64; 3]) -> (f64, DVec3) {
    let dom = block.geometry.domain();
    let mut g = [0.0; 3];
    for (k, gk) in g.iter_mut().enumerate() {
        let (lo, hi) = dom[k];
        let h = DERIVED_STEP * (hi - lo);
        let (mut a, mut b) = (uvw, uvw);
        a[k] = (uvw[k] - h).clamp(lo, hi);
        b[k] = (uvw[k] + h).clamp(lo, hi);
        let span = b[k] - a[k];
        if span > 0.0 {
            *gk = (derived_value(block, d, b) - derived_value(block, d, a)) / span;
        }
    }
    (derived_value(block, d, uvw), DVec3::from_array(g))
}

/// `uvw` clamped to `block`'s parameter domain.
fn clamp_to_domain(block: &Block, uvw: [f64; 3]) -> [f64; 3] {
    let dom = block.geometry.domain();
    [0, 1, 2].map(|k| uvw[k].clamp(dom[k].0, dom[k].1))
}

/// The (min, max) of `d` over `model`, sampled at [`RANGE_SAMPLES`] points per element and
/// direction of each block's geometry (its breakpoints among them): exact at the samples.
pub fn derived_range(model: &Model, d: DerivedField) -> (f64, f64) {
    let mut range = (f64::INFINITY, f64::NEG_INFINITY);
    for b in &model.blocks {
        let axes = [0, 1, 2].map(|k| {
            let mut v: Vec<f64> = Vec::new();
            for (_, a, c) in b.geometry.knots()[k].elements() {
                for i in 0..RANGE_SAMPLES {
                    v.push(a + (c - a) * i as f64 / (RANGE_SAMPLES - 1) as f64);
                }
            }
            v
        });
        for &w in &axes[2] {
            for &v in &axes[1] {
                for &u in &axes[0] {
                    let x = derived_value(b, d, [u, v, w]);
                    if x.is_finite() {
                        range = (range.0.min(x), range.1.max(x));
                    }
                }
            }
        }
    }
    if range.0 > range.1 { (0.0, 0.0) } else { range }
}
