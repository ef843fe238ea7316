//! Multi-block isogeometric models: per block a geometry map phi (dim 3), a scalar field rho
//! (dim 1) and a vector field u (dim 3) on the same parameter domain, each possibly on a
//! different basis (IFEM stores results on refined or different-order bases). A vector field is
//! shown by a scalar derived from it ([`crate::derived`]: its magnitude), as ParaView colours by
//! a vector's magnitude.
//!
//! Real files have left-handed blocks and degenerate corners, so nothing here relies on the sign
//! of det J or on face orientation.

use crate::bvh::Bvh;
use crate::derived::{Derived, DerivedField, derived_range};
use crate::error::SplineError;
use crate::inversion::{InversionOptions, InversionStatus, SeedGrid, invert_seeded};
use crate::volume::{Aabb, SplineVolume};
use glam::DVec3;

/// Samples per element and direction used to estimate a field's value range.
const RANGE_SAMPLES_PER_ELEMENT: usize = 4;

/// One block (patch) of a model.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub name: String,
    pub geometry: SplineVolume,
    pub field: Option<SplineVolume>,
    /// Sampled (min, max) of the field over the block (exact at the samples; the control-value
    /// hull is looser), or `None` without a field.
    pub field_range: Option<(f64, f64)>,
    /// A vector field (dim 3) on the same parameter domain ([`Block::with_vector`]).
    pub vector: Option<SplineVolume>,
}

impl Block {
    /// Checks that the geometry has dim 3, the field dim 1, and that both share the parameter
    /// domain (to 1e-9 relative), then computes the field range.
    pub fn new(
        name: impl Into<String>,
        geometry: SplineVolume,
        field: Option<SplineVolume>,
    ) -> Result<Self, SplineError> {
        if geometry.dim() != 3 {
            return Err(SplineError::Other(format!(
                "geometry has dim {}, expected 3",
                geometry.dim()
            )));
        }
        if let Some(f) = &field {
            if f.dim() != 1 {
                return Err(SplineError::Other(format!(
                    "field has dim {}, expected 1",
                    f.dim()
                )));
            }
            same_domain(&geometry, f, "field")?;
        }
        let field_range = field.as_ref().map(sampled_range);
        Ok(Self {
            name: name.into(),
            geometry,
            field,
            field_range,
            vector: None,
        })
    }

    /// The block with the vector field `vector` (`None`: without one), which must have dim 3 and
    /// the geometry's parameter domain (to 1e-9 relative).
    pub fn with_vector(mut self, vector: Option<SplineVolume>) -> Result<Self, SplineError> {
        if let Some(v) = &vector {
            if v.dim() != 3 {
                return Err(SplineError::Other(format!(
                    "vector field has dim {}, expected 3",
                    v.dim()
                )));
            }
            same_domain(&self.geometry, v, "vector field")?;
        }
        self.vector = vector;
        Ok(self)
    }

    /// The spline the GPU packs in the block's field slot when the model shows `derived`: the
    /// vector field for its magnitude, else the scalar field.
    pub fn field_spline(&self, derived: Option<DerivedField>) -> Option<&SplineVolume> {
        match derived {
            Some(d) if d.needs_vector() => self.vector.as_ref(),
            _ => self.field.as_ref(),
        }
    }

    pub fn bbox(&self) -> Aabb {
        self.geometry.bbox()
    }
}

/// Whether `f` (a field of `role`) has `geometry`'s parameter domain, to 1e-9 relative.
fn same_domain(geometry: &SplineVolume, f: &SplineVolume, role: &str) -> Result<(), SplineError> {
    let (gd, fd) = (geometry.domain(), f.domain());
    let same = (0..3).all(|d| {
        let scale = (gd[d].1 - gd[d].0).abs().max(1.0);
        (gd[d].0 - fd[d].0).abs() <= 1e-9 * scale && (gd[d].1 - fd[d].1).abs() <= 1e-9 * scale
    });
    if same {
        return Ok(());
    }
    Err(SplineError::DomainMismatch {
        field: format!("{role} {fd:?}"),
        geometry: format!("{gd:?}"),
    })
}

/// (min, max) of a scalar volume over a parameter grid with a few samples per element.
fn sampled_range(f: &SplineVolume) -> (f64, f64) {
    let axes = [0, 1, 2].map(|d| {
        let mut v = Vec::new();
        for (_, a, b) in f.knots()[d].elements() {
            for s in 0..RANGE_SAMPLES_PER_ELEMENT {
                v.push(a + (b - a) * s as f64 / RANGE_SAMPLES_PER_ELEMENT as f64);
            }
        }
        v.push(f.domain()[d].1);
        v
    });
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &w in &axes[2] {
        for &v in &axes[1] {
            for &u in &axes[0] {
                let x = f.eval_scalar([u, v, w]);
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (lo, hi)
}

/// A multi-block model.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Model {
    pub blocks: Vec<Block>,
    /// Name of the field (e.g. "von Mises stress"), if the model has one.
    pub field_name: Option<String>,
    /// Name of the vector field (e.g. "u"), if the blocks have one ([`Block::vector`]).
    pub vector_name: Option<String>,
    /// The field derived from the splines that the model shows instead of its own
    /// ([`Model::with_derived`]), with its sampled range.
    pub derived: Option<Derived>,
}

impl Model {
    pub fn bbox(&self) -> Aabb {
        self.blocks
            .iter()
            .fold(Aabb::EMPTY, |b, blk| b.union(&blk.bbox()))
    }
    /// Bounding-box diagonal: the model's size, the scale of every tolerance.
    pub fn size(&self) -> f64 {
        self.bbox().diagonal()
    }
    /// The shown field's range: the derived field's, else the union of the block field ranges,
    /// or `None` if no block has a field.
    pub fn field_range(&self) -> Option<(f64, f64)> {
        if let Some(d) = &self.derived {
            return Some(d.range);
        }
        self.blocks
            .iter()
            .filter_map(|b| b.field_range)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
    pub fn has_field(&self) -> bool {
        self.blocks.iter().any(|b| b.field.is_some())
    }
    pub fn has_vector(&self) -> bool {
        self.blocks.iter().any(|b| b.vector.is_some())
    }

    /// The model showing the derived field `d` (`None`: its own field again), with the range
    /// sampled. A derived field of the field (of the vector field) needs one on every block.
    pub fn with_derived(mut self, d: Option<DerivedField>) -> Result<Model, SplineError> {
        if let Some(f) = d.filter(|f| f.needs_field())
            && let Some(b) = self.blocks.iter().find(|b| b.field.is_none())
        {
            return Err(SplineError::Other(format!(
                "the derived field {} needs a scalar field, and block '{}' has none{}",
                f.name(),
                b.name,
                match &self.vector_name {
                    Some(v) => format!(" (its field '{v}' is a vector: show its magnitude)"),
                    None => String::new(),
                }
            )));
        }
        if let Some(f) = d.filter(|f| f.needs_vector())
            && let Some(b) = self.blocks.iter().find(|b| b.vector.is_none())
        {
            return Err(SplineError::Other(format!(
                "the derived field {} needs a vector field (a field with 3 components, e.g. IFEM's 'u', or three scalar fields X,Y,Z), and block '{}' has none{}",
                f.name(),
                b.name,
                match &self.field_name {
                    Some(n) => format!(" (its field '{n}' is a scalar)"),
                    None => String::new(),
                }
            )));
        }
        self.derived = None;
        self.derived = d.map(|field| Derived {
            field,
            range: derived_range(&self, field),
        });
        Ok(self)
    }

    /// The shown field's range, or [0, 1] for the parameter w a model without a field (and no
    /// derived one) shows.
    pub fn shown_range(&self) -> (f64, f64) {
        self.field_range().unwrap_or((0.0, 1.0))
    }

    /// Whether the model shows a field of its own or a derived one (else its parameter w).
    pub fn shows_field(&self) -> bool {
        self.has_field() || self.derived.is_some()
    }

    /// What the model shows: the derived field's label, else the field's name.
    pub fn shown_name(&self) -> Option<String> {
        match &self.derived {
            Some(d) => Some(d.field.label(self)),
            None => self.field_name.clone(),
        }
    }
    pub fn num_control_points(&self) -> usize {
        self.blocks.iter().map(|b| b.geometry.num_ctrl()).sum()
    }

    /// The model under `x -> scale x + offset` (a change of units, a part placed far from the
    /// origin): the geometry's control points are mapped, weights and fields kept. B-splines and
    /// NURBS are affine invariant, so this is exact; the scale-relative tolerances everywhere
    /// make the image of the transformed model under the transformed camera the same.
    pub fn transformed(&self, scale: f64, offset: DVec3) -> Result<Model, SplineError> {
        if !(scale.is_finite() && scale > 0.0 && offset.is_finite()) {
            return Err(SplineError::Other(format!(
                "transform scale {scale} must be finite and > 0, offset {offset} finite"
            )));
        }
        let blocks = self
            .blocks
            .iter()
            .map(|b| {
                let g = &b.geometry;
                let coefs: Vec<f64> = g
                    .coefs()
                    .chunks_exact(3)
                    .flat_map(|p| (DVec3::new(p[0], p[1], p[2]) * scale + offset).to_array())
                    .collect();
                let geometry = SplineVolume::new(
                    g.knots().clone(),
                    3,
                    coefs,
                    g.weights().map(<[f64]>::to_vec),
                )?;
                Block::new(b.name.clone(), geometry, b.field.clone())?.with_vector(b.vector.clone())
            })
            .collect::<Result<Vec<_>, _>>()?;
        Model {
            blocks,
            field_name: self.field_name.clone(),
            vector_name: self.vector_name.clone(),
            derived: None,
        }
        .with_derived(self.derived.map(|d| d.field))
    }
}

/// Finds the block and parameter of points: per block a seed grid and its bounding box grown by
/// 1e-9 of the model size, the boxes in a [`Bvh`] so that a point's candidates cost what the
/// blocks around it cost, not the block count. Candidates are inverted in block order, so the
/// answers are those of a scan over every block.
#[derive(Debug)]
pub struct Locator<'a> {
    model: &'a Model,
    seeds: Vec<SeedGrid>,
    boxes: Vec<Aabb>,
    /// The hierarchy over `boxes` (`None` past its u32 item limit: then every box is tested).
    index: Option<Bvh>,
    pub opts: InversionOptions,
    /// How many seeds to try per block before a point counts as outside it.
    pub max_seeds: usize,
}

/// A located point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    pub block: usize,
    pub uvw: [f64; 3],
    pub distance: f64,
    pub iterations: u32,
}

impl<'a> Locator<'a> {
    pub fn new(model: &'a Model) -> Self {
        let size = model.size();
        let boxes: Vec<Aabb> = model
            .blocks
            .iter()
            .map(|b| b.bbox().expanded(1e-9 * size))
            .collect();
        Self {
            model,
            seeds: model
                .blocks
                .iter()
                .map(|b| SeedGrid::new(&b.geometry))
                .collect(),
            index: Bvh::new(&boxes).ok(),
            boxes,
            opts: InversionOptions::tight(size),
            max_seeds: 8,
        }
    }

    /// The hierarchy over the blocks' grown boxes (its size for reports).
    pub fn index(&self) -> Option<&Bvh> {
        self.index.as_ref()
    }

    /// The blocks whose grown box contains `x`, in block order.
    fn candidates(&self, x: DVec3) -> Vec<usize> {
        let mut c = Vec::new();
        match &self.index {
            Some(bvh) => {
                bvh.point(x, |b| c.push(b as usize));
                c.sort_unstable();
            }
            None => c.extend((0..self.boxes.len()).filter(|&b| self.boxes[b].contains(x))),
        }
        c
    }

    /// Newton in block `b` (from `guess`, then the nearest seeds): `Some` if x lies inside it.
    fn try_block(&self, b: usize, x: DVec3, guess: Option<[f64; 3]>) -> Option<Located> {
        let inv = invert_seeded(
            &self.model.blocks[b].geometry,
            &self.seeds[b],
            x,
            guess,
            &self.opts,
            self.max_seeds,
        );
        (inv.status == InversionStatus::Inside).then_some(Located {
            block: b,
            uvw: inv.uvw,
            distance: inv.distance,
            iterations: inv.iterations,
        })
    }

    /// Every block that contains `x` (a point on a shared face or edge lies in several), with
    /// its parameter, in block order: where a camera inside the model starts its rays' segments.
    pub fn containing(&self, x: DVec3) -> Vec<Located> {
        self.candidates(x)
            .into_iter()
            .filter_map(|b| self.try_block(b, x, None))
            .collect()
    }

    /// The block and parameter of `x` (the first block in block order that contains it), or
    /// `None` if x lies in no block. `hint` (block, uvw) is tried first (coherent marching along
    /// a ray or grid line).
    pub fn locate(&self, x: DVec3, hint: Option<(usize, [f64; 3])>) -> Option<Located> {
        let cands = self.candidates(x);
        let hinted = hint.filter(|h| cands.binary_search(&h.0).is_ok());
        if let Some((b, uvw)) = hinted
            && let Some(l) = self.try_block(b, x, Some(uvw))
        {
            return Some(l);
        }
        cands
            .into_iter()
            .filter(|&b| Some(b) != hinted.map(|h| h.0))
            .find_map(|b| self.try_block(b, x, None))
    }
}
