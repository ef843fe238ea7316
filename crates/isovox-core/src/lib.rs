//! # isovox-core
//!
//! The CPU half of isovox, with no GPU dependency (so it builds and tests anywhere, and the GPU
//! crate can be checked against it):
//! - [`knots`], [`volume`]: f64 trivariate (rational) B-splines with derivatives, faces, element
//!   bounds; the definition that the Bezier form is tested against.
//! - [`bezier`]: the Bezier form of the volumes (what the GPU evaluates, `shaders/spline.wgsl`
//!   its twin) and of the faces.
//! - [`inversion`]: damped, clamped, capped and verified Newton point inversion.
//! - [`intersect`]: pass 1 of the ray-caster, the rays' intersections with the boundary faces.
//! - [`raycast`]: the f64 reference renderer and the CPU twins of the ray-caster's stages (each
//!   beside the WGSL module of the same name in `shaders/`).
//! - [`voxel`]: the CPU twin of the voxelizer and the grid's boundary layer.
//! - [`gpu_types`]: the plain-data types shared with WGSL.
//! - [`bvh`]: a bounding-volume hierarchy over boxes (point location, ray queries).
//! - [`deform`]: the deformed shape `phi + s u` of a displacement, exact on the spline, and its
//!   folding check.
//! - [`model`]: multi-block models (geometry + scalar field per block) and point location.
//! - [`formats`]: GoTools `.g2` (read/write), G+Smo XML, IFEM HDF5 results.
//! - [`scene`]: TOML scene files (model, camera, transfer function, method).
//! - [`empty_space`]: bounds of the field per brick, for skipping what the transfer function
//!   makes transparent.
//! - [`preintegration`]: the pre-integrated transfer function (one table lookup per interval).
//! - [`lod`]: the level-of-detail policy of the methods (the criterion decided per frame and
//!   per block, the grid levels a frame needs).
//! - [`topology`]: the conforming interfaces between blocks and the boundary faces.
//! - [`split`]: blocks cut into blocks of fewer elements (Bezier extraction), the same functions.
//! - [`builtin`]: the deterministic built-in models (twisted bar, multi-block part, hard cases).

pub mod bezier;
pub mod builtin;
pub mod bvh;
pub mod deform;
pub mod derived;
pub mod empty_space;
pub mod error;
pub mod formats;
pub mod gpu_types;
pub mod intersect;
pub mod inversion;
pub mod knots;
pub mod lod;
pub mod model;
pub mod preintegration;
pub mod raycast;
pub mod scene;
pub mod split;
pub mod topology;
pub mod volume;
pub mod voxel;

pub use error::{LoadError, Location, SplineError};
pub use formats::{LoadOptions, Loaded, load_model};
pub use knots::KnotVector;
pub use model::{Block, Model};
pub use volume::{Aabb, Face, SplineSurface, SplineVolume};
