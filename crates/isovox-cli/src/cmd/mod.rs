//! One module per subcommand: its clap `Args` and its `run`.

pub mod animate;
pub mod diff;
pub mod generate;
pub mod info;
pub mod methods;
pub mod render;
pub mod sweep;
pub mod voxelize;
