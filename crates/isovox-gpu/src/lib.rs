//! # isovox-gpu
//!
//! The GPU half of isovox, on wgpu: one device layer ([`device`]) for the app, the CLI, the tests
//! and the benches; the model in storage buffers and a texture of its control values
//! ([`model`]); WGSL spline evaluation and Newton inversion that mirror `isovox-core` function
//! for function ([`probe`] runs them on batches); the compute-shader voxelizer with its mip
//! chain ([`voxelize`]); the ray-caster ([`raycast`]) and, over it, the render facade
//! ([`renderer`]: [`Renderer`], [`RenderParams`]), through which the CLI, the app, the sweep,
//! the benches and the tests render.
//!
//! WGSL lives in `shaders/` at the workspace root and is composed by [`shader`].

pub mod device;
pub mod grid_cache;
pub mod model;
pub mod probe;
pub mod raycast;
pub mod renderer;
pub mod shader;
pub mod voxelize;

pub use device::{GpuContext, GpuError, OptionalFeatures};
pub use model::GpuModel;
pub use raycast::Frame;
pub use renderer::{
    CriterionBounds, GridInfo, GridRequest, ParamsError, RenderParams, Rendered, Renderer,
    RendererOptions, Stage,
};
