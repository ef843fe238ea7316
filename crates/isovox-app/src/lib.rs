//! # isovox-app: the desktop app
//!
//! The native window engineers use day to day: the same GPU ray-caster as the CLI and the
//! tests (`isovox-gpu`), inside an eframe/egui window, so that what is explored interactively
//! is exactly what `isovox render scene.toml` reproduces (the app saves that scene).
//!
//! - [`worker`]: the render thread (its own device, pipelines, grid cache; newest request wins),
//!   so a frame that takes a second on lavapipe never freezes the UI;
//! - [`app`]: the window: its state ([`state`], by concern), the requests it sends, saving;
//! - [`panels`]: the panels, one module each (model, camera, sampling, grid, effects, save,
//!   transfer function, status, view);
//! - [`camera`]: orbit, pan, zoom and fit on the scene's camera;
//! - [`transfer`]: the transfer-function editor, histogram and colour bar;
//! - [`loading`]: opening scenes and model files as the CLI does;
//! - [`displacement`]: the deformed shape `phi + s u` of a vector field, exact on the spline;
//! - [`time_series`]: an IFEM result's time levels, read in the background, with playback;
//! - [`reference`]: the CPU f64 reference image for the dE view, in the background.
//!
//! [`run`] opens the window; without a display it fails with [`RunError::NoDisplay`], whose
//! message points to the CLI.

pub mod app;
pub mod background;
pub mod camera;
pub mod displacement;
mod display;
pub mod error;
pub mod legend;
pub mod loading;
pub mod panels;
pub mod reference;
pub mod reload;
pub mod state;
pub mod time_series;
pub mod transfer;
pub mod worker;

pub use app::{AppOptions, IsovoxApp};

/// Why the window did not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(
        "no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so the desktop app cannot open a window; \
         render with the CLI instead: cargo run --release -p isovox-cli -- render -o twisted_bar.png"
    )]
    NoDisplay,
    #[error("the window failed: {0}")]
    Window(String),
    #[error("{0}")]
    Script(String),
}

/// The command line of the app binaries (`isovox-app`, `isovox-desktop`).
#[derive(clap::Parser, Debug)]
#[command(
    name = "isovox-app",
    version,
    about = "isovox desktop app: interactive GPU ray-casting of isogeometric volumes"
)]
pub struct Cli {
    /// A scene (`.toml`), model file (`.g2`, G+Smo `.xml`, IFEM `.hdf5` with --field) or
    /// `builtin:NAME` to open instead of the embedded default scene (the twisted bar).
    pub input: Option<std::path::PathBuf>,
    /// The field of an IFEM `.hdf5` result.
    #[arg(long)]
    pub field: Option<String>,
    /// Script: render this many full frames (then --screenshot / --quit).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Script: orbit the camera this many steps first (one degree each, as a drag does), each
    /// step once the last frame is in, and print the interactive frames' times and rate.
    #[arg(long)]
    pub orbit: Option<u32>,
    /// Script: after the frames, write a screenshot of the whole window (PNG).
    #[arg(long)]
    pub screenshot: Option<std::path::PathBuf>,
    /// Script: close the window after the frames and the screenshot.
    #[arg(long)]
    pub quit: bool,
    /// Window size `WxH` in points (default 1100x750).
    #[arg(long, value_parser = parse_size)]
    pub window: Option<[f32; 2]>,
    /// Render pixels per view pixel (default 0.5).
    #[arg(long)]
    pub render_scale: Option<f32>,
}

fn parse_size(s: &str) -> Result<[f32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not WxH (e.g. 800x600)"))?;
    let p = |t: &str| -> Result<f32, String> {
        t.trim()
            .parse::<f32>()
            .ok()
            .filter(|v| (100.0..=8192.0).contains(v))
            .ok_or_else(|| format!("'{t}' is not a size in 100..=8192"))
    };
    Ok([p(w)?, p(h)?])
}

/// Whether a window can open: on Linux and the BSDs, DISPLAY or WAYLAND_DISPLAY must be set.
pub fn display_available() -> bool {
    if cfg!(any(target_os = "windows", target_os = "macos")) {
        return true;
    }
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the window and runs until it closes.
pub fn run(cli: Cli) -> Result<(), RunError> {
    if !display_available() {
        return Err(RunError::NoDisplay);
    }
    let options = AppOptions {
        input: cli.input,
        field: cli.field,
        frames: cli.frames,
        orbit: cli.orbit,
        screenshot: cli.screenshot,
        quit: cli.quit,
        render_scale: cli.render_scale,
    };
    let [w, h] = cli.window.unwrap_or([1100.0, 750.0]);
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("isovox")
            .with_inner_size([w, h])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        persist_window: false,
        ..Default::default()
    };
    let report = app::ExitReport::default();
    let r = report.clone();
    eframe::run_native(
        "isovox",
        native,
        Box::new(move |cc| {
            let mut app = IsovoxApp::new(&cc.egui_ctx, &options, cc.storage)
                .map_err(|e| Box::new(e) as Box<dyn std::error::Error + Send + Sync>)?;
            app.exit = r;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| RunError::Window(e.to_string()))?;
    match report.failure() {
        Some(f) => Err(RunError::Script(f)),
        None => Ok(()),
    }
}

/// The binaries' `main`: parse the command line, run, report errors on one line.
pub fn main_with_args() -> std::process::ExitCode {
    use clap::Parser as _;
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("isovox-app: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
