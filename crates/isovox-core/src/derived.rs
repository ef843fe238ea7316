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
//! - `magnitude`: |u| of the vector field u (a displacement's length), what a vector field shows
//!   by default. Not a spline (a square root), so evaluated at the point like the others.
//!
//! Their gradients (shading, Hermite slopes, isosurface normals) are central differences in the
//! parameters with the step [`DERIVED_STEP`] of each direction's domain, the same on the CPU and
//! the GPU: the second derivatives of phi they would need exactly are not evaluated anywhere.
//! Their range is sampled ([`derived_range`]): a derived field has no control values to bound it.

use crate::error::SplineError;
use crate::model::{Block, Model};
use crate::raycast::world_gradient;
use glam::DVec3;

/// A field derived from a model's splines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DerivedField {
    DetJacobian,
    ScaledJacobian,
    GradientMagnitude,
    Magnitude,
}

impl DerivedField {
    pub const ALL: [DerivedField; 4] = [
        DerivedField::DetJacobian,
        DerivedField::ScaledJacobian,
        DerivedField::GradientMagnitude,
        DerivedField::Magnitude,
    ];

    /// The name in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DerivedField::DetJacobian => "det_jacobian",
            DerivedField::ScaledJacobian => "scaled_jacobian",
            DerivedField::GradientMagnitude => "gradient_magnitude",
            DerivedField::Magnitude => "magnitude",
        }
    }

    /// The field of that [`DerivedField::name`], if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }

    /// What a legend or a summary calls it on `model` (whose field names it takes).
    pub fn label(self, model: &Model) -> String {
        let name = |n: &Option<String>| n.clone().unwrap_or_else(|| "field".to_string());
        match self {
            DerivedField::DetJacobian => "det J".to_string(),
            DerivedField::ScaledJacobian => "scaled Jacobian".to_string(),
            DerivedField::GradientMagnitude => format!("|grad {}|", name(&model.field_name)),
            DerivedField::Magnitude => format!("|{}|", name(&model.vector_name)),
        }
    }

    /// Whether it needs the block's scalar field.
    pub fn needs_field(self) -> bool {
        self == DerivedField::GradientMagnitude
    }

    /// Whether it needs the block's vector field.
    pub fn needs_vector(self) -> bool {
        self == DerivedField::Magnitude
    }

    /// The derived fields `model` has what they need for: those of the geometry, of the scalar
    /// field where every block has one, of the vector field where every block has one.
    pub fn available(model: &Model) -> Vec<DerivedField> {
        let every = |has: fn(&Block) -> bool| model.blocks.iter().all(has);
        Self::ALL
            .into_iter()
            .filter(|d| !d.needs_field() || every(|b| b.field.is_some()))
            .filter(|d| !d.needs_vector() || every(|b| b.vector.is_some()))
            .collect()
    }

    /// The kernels' `DERIVED` override constant (`shaders/derived.wgsl`; 0: the field itself).
    pub fn kernel_id(self) -> u32 {
        match self {
            DerivedField::DetJacobian => 1,
            DerivedField::ScaledJacobian => 2,
            DerivedField::GradientMagnitude => 3,
            DerivedField::Magnitude => 4,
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

/// `model` showing `asked`, or (none asked for) where it has no scalar field: its vector
/// field's magnitude, else the scaled Jacobian (the quality of the parametrisation says more
/// than its parameter w would).
pub fn shown(model: Model, asked: Option<DerivedField>) -> Result<Model, SplineError> {
    let d = asked.or_else(|| default_for(&model));
    match d {
        Some(_) => model.with_derived(d),
        None => Ok(model),
    }
}

/// What a model without a scalar field shows unless asked: its vector field's magnitude, else
/// its scaled Jacobian; `None` for a model with a scalar field.
pub fn default_for(model: &Model) -> Option<DerivedField> {
    if model.has_field() {
        None
    } else if model.has_vector() {
        Some(DerivedField::Magnitude)
    } else {
        Some(DerivedField::ScaledJacobian)
    }
}

/// What a reader tells of a model without a scalar field that shows a derived one by default
/// (its name and range), or `None`.
pub fn no_field_note(model: &Model) -> Option<String> {
    let d = model.derived.filter(|_| !model.has_field())?;
    let what = match (&model.vector_name, d.field.needs_vector()) {
        (Some(v), true) => format!("the field '{v}' is a vector"),
        _ => "the model has no field".to_string(),
    };
    Some(format!(
        "{what}: showing its {} (range [{:.4}, {:.4}])",
        d.field.label(model),
        d.range.0,
        d.range.1
    ))
}

/// `d` of `block` at `uvw` (clamped to the domain). Twin of `derived_value` in derived.wgsl.
pub fn derived_value(block: &Block, d: DerivedField, uvw: [f64; 3]) -> f64 {
    let uvw = clamp_to_domain(block, uvw);
    if d == DerivedField::Magnitude {
        // Of the vector field alone: the geometry is not evaluated.
        return block.vector.as_ref().map_or(0.0, |v| v.point(uvw).length());
    }
    let (_, j) = block.geometry.point_jacobian(uvw);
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
        DerivedField::GradientMagnitude | DerivedField::Magnitude => match &block.field {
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
