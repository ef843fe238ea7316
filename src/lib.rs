//! # isovox
//!
//! GPU ray-casting of isogeometric volumes (multi-block trivariate B-splines with a scalar field)
//! on wgpu. This facade re-exports the layers:
//! - [`core`]: the CPU crate (no GPU): splines, inversion, models, file formats, scenes, the CPU
//!   reference implementations;
//! - [`gpu`]: device, model buffers, WGSL spline evaluation, the compute-shader voxelizer and
//!   the ray-caster.
//!
//! Rendering goes through [`Renderer`] (one per device and model) and [`RenderParams`] (one per
//! frame, built from a scene): see `examples/render_png.rs`.
//!
//! The command-line tool is the `isovox` binary of `crates/isovox-cli`.

pub use isovox_core as core;
pub use isovox_gpu as gpu;
pub use isovox_gpu::{GridRequest, RenderParams, Rendered, Renderer, RendererOptions};
