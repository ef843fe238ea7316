//! The deformed shape (ParaView's "Warp By Vector"), exact on the spline: the geometry
//! `phi + s u` of a block displaced by a vector field `u` on the same parameter domain, as a
//! spline volume of its own. The field shown stays as it is: it lives on the parameter domain,
//! which the displacement does not change.
//!
//! Exact, not sampled: B-splines on one basis form a vector space, so where `u` lives on the
//! geometry's basis (same orders and knots; for a rational geometry also the same weights) the
//! sum's control points are the sums of the control points. A rational geometry `A / w` with a
//! displacement `B / w` on its weighted basis gives `(A + s B) / w`: the same weights, control
//! points added in Cartesian space. Otherwise both are brought to a common basis first
//! ([`basis`]: knot insertion to the union of the knots, degree elevation where the orders
//! differ), which is exact too. A rational geometry with a displacement on another basis (or a
//! rational displacement on a polynomial geometry) would need the product `w u`, a spline of
//! higher degree with other weights; that is refused with an error rather than approximated.
//!
//! A displacement can fold the geometry (turn it inside out somewhere): [`displace_block`]
//! refuses one whose det J leaves the undeformed block's orientation on some element, proven
//! from the Bezier coefficients of det J ([`jacobian`]). The orientation is the sign of the
//! undeformed block's signed volume, so a left-handed block (det J < 0 throughout, as some
//! real files have) must stay left-handed; where the undeformed det J vanishes (a collapsed
//! face), the deformed one may vanish there too.

mod basis;
mod jacobian;
#[cfg(test)]
mod tests;

pub use jacobian::Fold;

use crate::error::SplineError;
use crate::model::{Block, Model};
use crate::volume::SplineVolume;

/// Domains that differ by less than this (relative, as [`Block::new`] allows for a field) are
/// one domain written twice.
const DOMAIN_RELATIVE: f64 = 1e-9;
/// Weights equal to this (relative) are the same weights.
const WEIGHT_RELATIVE: f64 = 1e-12;

/// Which fields of a result file make a vector field (a displacement, or a vector shown by its
/// magnitude).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VectorFields {
    /// A vector field with three components (IFEM's `u`), or three scalar field names joined by
    /// commas, resolved against the file's fields (whose names may contain commas: `u_x,y`).
    Named(String),
    /// Three scalar fields: the x, y and z components.
    Components([String; 3]),
}

impl std::fmt::Display for VectorFields {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Named(n) => write!(f, "'{n}'"),
            Self::Components([x, y, z]) => write!(f, "'{x}', '{y}', '{z}'"),
        }
    }
}

/// A displacement: which fields, and the scale `s` of `phi + s u`.
#[derive(Clone, Debug, PartialEq)]
pub struct Displacement {
    pub fields: VectorFields,
    pub scale: f64,
}

/// What is wrong with one block's displacement.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DeformError {
    #[error("the scale {0} is not finite")]
    Scale(f64),
    #[error("{what} has dim {got}, expected {want}")]
    Dim {
        what: &'static str,
        got: usize,
        want: usize,
    },
    #[error("its parameter domain {u} differs from the geometry's {geometry}")]
    Domain { u: String, geometry: String },
    #[error(
        "the geometry is rational (NURBS) and the displacement is not on its weighted basis \
         (the same knots and weights): phi + s u would be a spline of higher degree with other \
         weights, which isovox does not approximate"
    )]
    RationalGeometry,
    #[error(
        "the displacement is rational (NURBS) with weights the geometry does not have: \
         phi + s u would be a spline of higher degree, which isovox does not approximate"
    )]
    RationalDisplacement,
    #[error("cannot bring it to the geometry's basis: {0}")]
    Basis(SplineError),
    #[error("folds the geometry (det J <= 0 at element ({}, {}, {}){})",
        .0.element[0], .0.element[1], .0.element[2], near(.0.param))]
    Folds(Fold),
}

/// `", near parameter (u, v, w)"` where the fold was found at a point.
fn near(param: Option<[f64; 3]>) -> String {
    param.map_or_else(String::new, |p| {
        format!(", near parameter ({:.4}, {:.4}, {:.4})", p[0], p[1], p[2])
    })
}

/// A displacement that does not apply to a model: which block, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DisplaceError {
    #[error(
        "the displacement {displacement} has {given} volume(s) but the model has {blocks} block(s)"
    )]
    Count {
        displacement: String,
        given: usize,
        blocks: usize,
    },
    #[error("block {block} '{name}': the displacement {displacement}{}",
        match error { DeformError::Folds(_) => format!(" at scale {scale} {error}"), _ => format!(": {error}") })]
    Block {
        block: usize,
        name: String,
        displacement: String,
        scale: f64,
        error: DeformError,
    },
}

/// `v` without weights where all are equal (a polynomial written as a NURBS): the same function.
fn polynomial_form(v: &SplineVolume) -> SplineVolume {
    match v.weights() {
        Some(w) if w.iter().all(|&x| x == w[0]) => {
            SplineVolume::new(v.knots().clone(), v.dim(), v.coefs().to_vec(), None)
                .unwrap_or_else(|_| v.clone())
        }
        _ => v.clone(),
    }
}

/// Whether `a` and `b` are on the same basis: knots, and weights to [`WEIGHT_RELATIVE`].
fn same_basis(a: &SplineVolume, b: &SplineVolume) -> bool {
    a.knots() == b.knots()
        && match (a.weights(), b.weights()) {
            (None, None) => true,
            (Some(x), Some(y)) => x
                .iter()
                .zip(y)
                .all(|(p, q)| (p - q).abs() <= WEIGHT_RELATIVE * p.abs().max(q.abs())),
            _ => false,
        }
}

/// Fails unless `v` has `want` components.
fn check_dim(what: &'static str, v: &SplineVolume, want: usize) -> Result<(), DeformError> {
    if v.dim() == want {
        Ok(())
    } else {
        Err(DeformError::Dim {
            what,
            got: v.dim(),
            want,
        })
    }
}

/// `v` checked to share `reference`'s parameter domain and written on its domain and knots
/// ([`basis::aligned`]), in [`polynomial_form`].
fn aligned_to(reference: &SplineVolume, v: &SplineVolume) -> Result<SplineVolume, DeformError> {
    let (gd, ud) = (reference.domain(), v.domain());
    let same = (0..3).all(|d| {
        let scale = (gd[d].1 - gd[d].0).abs().max(1.0);
        (gd[d].0 - ud[d].0).abs() <= DOMAIN_RELATIVE * scale
            && (gd[d].1 - ud[d].1).abs() <= DOMAIN_RELATIVE * scale
    });
    if !same {
        return Err(DeformError::Domain {
            u: format!("{ud:?}"),
            geometry: format!("{gd:?}"),
        });
    }
    let v = basis::aligned(v, reference).map_err(DeformError::Basis)?;
    Ok(polynomial_form(&v))
}

/// `a` and `b` on one basis: as they are where they share it, else refined to the common one
/// (polynomial volumes only).
fn on_common_basis(
    a: SplineVolume,
    b: SplineVolume,
) -> Result<(SplineVolume, SplineVolume), DeformError> {
    if same_basis(&a, &b) {
        return Ok((a, b));
    }
    if a.is_rational() {
        return Err(DeformError::RationalGeometry);
    }
    if b.is_rational() {
        return Err(DeformError::RationalDisplacement);
    }
    let target = basis::common_knots(&[&a, &b]).map_err(DeformError::Basis)?;
    let a = basis::refine_to(&a, &target).map_err(DeformError::Basis)?;
    let b = basis::refine_to(&b, &target).map_err(DeformError::Basis)?;
    Ok((a, b))
}

/// The geometry `phi + scale * u` as a spline volume, exactly (see the module docs): `u` is a
/// dim-3 volume on the geometry's parameter domain, on any basis where the geometry is
/// polynomial, on its weighted basis where it is rational. Scale 0 gives the geometry itself.
/// Nothing here checks folding ([`check_folding`], [`displace_block`]).
pub fn deformed_geometry(
    geometry: &SplineVolume,
    u: &SplineVolume,
    scale: f64,
) -> Result<SplineVolume, DeformError> {
    if !scale.is_finite() {
        return Err(DeformError::Scale(scale));
    }
    check_dim("the geometry", geometry, 3)?;
    check_dim("the displacement", u, 3)?;
    let u = aligned_to(geometry, u)?;
    let (g, u) = on_common_basis(polynomial_form(geometry), u)?;
    if scale == 0.0 {
        return Ok(geometry.clone());
    }
    let coefs = g
        .coefs()
        .iter()
        .zip(u.coefs())
        .map(|(p, d)| p + scale * d)
        .collect();
    SplineVolume::new(
        g.knots().clone(),
        3,
        coefs,
        g.weights().map(<[f64]>::to_vec),
    )
    .map_err(DeformError::Basis)
}

/// Checks that `deformed` (from [`deformed_geometry`] of `geometry`) keeps the orientation of
/// `geometry` on every element: [`DeformError::Folds`] naming the first element where its det J
/// is shown to change sign or vanish (or cannot be shown to keep it).
pub fn check_folding(geometry: &SplineVolume, deformed: &SplineVolume) -> Result<(), DeformError> {
    let g = polynomial_form(geometry);
    let g = if same_basis(&g, deformed) {
        g
    } else {
        basis::refine_to(&g, deformed.knots()).map_err(DeformError::Basis)?
    };
    jacobian::check_orientation(&g, deformed).map_err(DeformError::Folds)
}

/// `block` displaced by `u` at `scale`: [`deformed_geometry`], refused where it folds
/// ([`check_folding`]); the fields as they are.
pub fn displace_block(block: &Block, u: &SplineVolume, scale: f64) -> Result<Block, DeformError> {
    let geometry = deformed_geometry(&block.geometry, u, scale)?;
    if scale != 0.0 {
        check_folding(&block.geometry, &geometry)?;
    }
    Block::new(block.name.clone(), geometry, block.field.clone())
        .and_then(|b| b.with_vector(block.vector.clone()))
        .map_err(DeformError::Basis)
}

/// `model` with block `i` displaced by `u[i]` at `scale` ([`displace_block`]); `name` names the
/// displacement in errors (e.g. `'u'`).
pub fn displace_model(
    model: &Model,
    u: &[SplineVolume],
    name: &str,
    scale: f64,
) -> Result<Model, DisplaceError> {
    if u.len() != model.blocks.len() {
        return Err(DisplaceError::Count {
            displacement: name.into(),
            given: u.len(),
            blocks: model.blocks.len(),
        });
    }
    let blocks = model
        .blocks
        .iter()
        .zip(u)
        .enumerate()
        .map(|(i, (b, u))| {
            displace_block(b, u, scale).map_err(|error| DisplaceError::Block {
                block: i,
                name: b.name.clone(),
                displacement: name.into(),
                scale,
                error,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let out = Model {
        blocks,
        field_name: model.field_name.clone(),
        vector_name: model.vector_name.clone(),
        ..Model::default()
    };
    // A field derived from the splines (a gradient's magnitude, say) depends on the shape: its
    // range is sampled again on the displaced model.
    Ok(match model.derived {
        Some(d) => out.clone().with_derived(Some(d.field)).unwrap_or(out),
        None => out,
    })
}

/// The vector volume of three scalar components (dim 1 each, one parameter domain), on their
/// common basis where they are on different ones (polynomial components only).
pub fn vector_from_components(c: [&SplineVolume; 3]) -> Result<SplineVolume, DeformError> {
    for v in c {
        check_dim("a displacement component", v, 1)?;
    }
    let [x, y, z] = c;
    let all = [polynomial_form(x), aligned_to(x, y)?, aligned_to(x, z)?];
    let shared = same_basis(&all[0], &all[1]) && same_basis(&all[0], &all[2]);
    let parts: Vec<SplineVolume> = if shared {
        all.to_vec()
    } else {
        if all.iter().any(SplineVolume::is_rational) {
            return Err(DeformError::RationalDisplacement);
        }
        let target =
            basis::common_knots(&[&all[0], &all[1], &all[2]]).map_err(DeformError::Basis)?;
        all.iter()
            .map(|v| basis::refine_to(v, &target).map_err(DeformError::Basis))
            .collect::<Result<_, _>>()?
    };
    let n = parts[0].num_ctrl();
    let coefs = (0..n)
        .flat_map(|i| parts.iter().map(move |p| p.coefs()[i]))
        .collect();
    SplineVolume::new(
        parts[0].knots().clone(),
        3,
        coefs,
        parts[0].weights().map(<[f64]>::to_vec),
    )
    .map_err(DeformError::Basis)
}

/// The largest length of a control vector of the displacements: a bound on `|u|` over the
/// model (the convex hull property), the scale of a slider for `s`.
pub fn max_magnitude(u: &[SplineVolume]) -> f64 {
    u.iter()
        .flat_map(|v| (0..v.num_ctrl()).map(move |i| v.control_point(i).length()))
        .fold(0.0, f64::max)
}
