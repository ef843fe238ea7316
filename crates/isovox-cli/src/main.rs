//! `isovox`: the command-line front end (the main job where there is no display).
//!
//! Subcommands grow with the renderer; every one reports bad input as an error that names the
//! file, the place and the problem, and exits non-zero. Each subcommand is a module of
//! [`cmd`] with its own clap `Args`; the groups of flags several share (the model's field, the
//! image and grid size, the rendering effects) are in [`args`].

use clap::{Parser, Subcommand};

mod args;
mod cmd;
mod input;
mod output;

#[derive(Parser, Debug)]
#[command(
    name = "isovox",
    version,
    about = "GPU ray-casting of isogeometric volumes (multi-block trivariate B-splines)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print blocks, degrees, control-point counts, parameter domains, bounding box and field range.
    Info(cmd::info::InfoArgs),
    /// Voxelize rho(phi^-1(x)) on the GPU and write the grid as VTK ImageData (`.vti`).
    Voxelize(cmd::voxelize::VoxelizeArgs),
    /// Render a scene with every method (one voxel grid for all), write each image with its
    /// hybrid-ratio and dE images, and print a table: time, samples, grid share, dE against the
    /// CPU reference.
    Methods(cmd::methods::MethodsArgs),
    /// CIEDE2000 colour difference of two images of the same size (all pixels): max, mean, variance.
    Diff(cmd::diff::DiffArgs),
    /// What accuracy costs in time: per case a reference, then every method at halving sampling
    /// distances with max/mean #S, dE and frame time; tables (Markdown, CSV), images and plots.
    /// The effect flags apply to the rows; the reference keeps its linear scalar and 40
    /// supersampling steps at its fine step, and takes every sample. Isosurfaces and slices
    /// are drawn by every method's rows and the reference alike; the grid methods draw them on
    /// the grid's trilinear field where they sample the grid.
    Sweep(cmd::sweep::SweepArgs),
    /// Ray-cast a scene (or a model file, with a fitted camera and a default transfer function)
    /// on the GPU and write the image.
    Render(cmd::render::RenderArgs),
    /// The frames of a video: one PNG per time level of an IFEM result (`--levels`) or per
    /// step of an orbit of the camera (`--orbit N`), in one colour range, with `frames.txt`
    /// and the `ffmpeg` line that joins them.
    Animate(cmd::animate::AnimateArgs),
    /// Write a built-in model (also a parametrised one, e.g. `twisted_beam_8x8x32_blocks`) as
    /// GoTools `.g2` files: the geometry and, beside it, the field.
    Generate(cmd::generate::GenerateArgs),
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().command {
        Command::Info(a) => cmd::info::run(&a),
        Command::Voxelize(a) => cmd::voxelize::run(&a),
        Command::Methods(a) => cmd::methods::run(&a),
        Command::Diff(a) => cmd::diff::run(&a),
        Command::Sweep(a) => cmd::sweep::run(&a),
        Command::Render(a) => cmd::render::run(&a),
        Command::Animate(a) => cmd::animate::run(&a),
        Command::Generate(a) => cmd::generate::run(&a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
