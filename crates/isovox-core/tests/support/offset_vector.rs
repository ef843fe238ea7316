//! A model given the vector field u = phi - c (each block's geometry less the point c, on the
//! geometry's own basis and weights: exact), whose magnitude is the distance to c: a closed form
//! for the `magnitude` derived field on any model. Included by path from each crate's tests
//! (`#[path = ...] mod offset_vector;`).
#![allow(dead_code)]

use isovox_core::{Model, SplineVolume};

/// `model` with the vector field `phi - c` on every block, named "phi - c".
pub fn with_offset_vector(model: &Model, c: [f64; 3]) -> Model {
    let mut out = model.clone();
    for b in &mut out.blocks {
        let g = &b.geometry;
        let coefs: Vec<f64> = g
            .coefs()
            .chunks_exact(3)
            .flat_map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            .collect();
        let u = SplineVolume::new(
            g.knots().clone(),
            3,
            coefs,
            g.weights().map(<[f64]>::to_vec),
        )
        .expect("the geometry's basis takes a dim-3 vector");
        *b = b
            .clone()
            .with_vector(Some(u))
            .expect("the geometry's domain");
    }
    out.vector_name = Some("phi - c".to_string());
    out
}
