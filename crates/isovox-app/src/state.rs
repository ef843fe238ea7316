//! The app's state, by concern: the document being looked at, the files around it, the
//! messages, the view, the requests sent to the render worker, the dE comparison and the
//! script. [`crate::app::IsovoxApp`] holds one of each; the panels read and edit the parts they
//! show.

use crate::error::SaveError;
use crate::reference::{ReferenceJob, ReferenceKey};
use crate::transfer::TfEditor;
use crate::worker::{GridInfo, RenderRequest, SharedModel, Stage};
use egui::{Rect, TextureHandle};
use isovox_core::scene::{Camera, RenderSettings, Scene};
use isovox_gpu::raycast::Frame;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// What is looked at: the scene as opened, the model, and the camera, settings and transfer
/// function as edited.
#[derive(Debug)]
pub struct Document {
    /// The scene as opened (the camera's reset position, the file's settings).
    pub scene: Scene,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Mip levels for the LOD hierarchy (`None`: all).
    pub lod_levels: Option<u32>,
    pub model: Arc<SharedModel>,
    pub tf: TfEditor,
    /// What is open ("default scene" or the path).
    pub source: String,
    /// The generation the next model opened gets.
    pub(crate) next_generation: u64,
}

/// The file names the panels edit and the recently opened files.
#[derive(Debug)]
pub struct Files {
    /// The path typed in the model panel.
    pub path_field: String,
    /// An IFEM file waiting for its field to be chosen, with the field names.
    pub field_choice: Option<(PathBuf, Vec<String>)>,
    pub recent: Vec<PathBuf>,
    /// The stem of saved images and scenes.
    pub output_stem: String,
    /// The transfer function's file (load and save).
    pub tf_path: String,
}

impl Default for Files {
    fn default() -> Self {
        Self {
            path_field: String::new(),
            field_choice: None,
            recent: Vec::new(),
            output_stem: "isovox".into(),
            tf_path: "transfer_function.json".into(),
        }
    }
}

/// What the window tells the user: the last error, the open file's warnings, the last notice.
#[derive(Debug, Default)]
pub struct Messages {
    pub error: Option<String>,
    pub warnings: Vec<String>,
    pub notice: Option<String>,
}

/// What the view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewMode {
    Colour,
    /// Grid share per pixel (black: all spline samples, white: all grid samples).
    HybridRatio,
    /// Samples per pixel (white: the frame's maximum).
    SamplesPerPixel,
    /// CIEDE2000 against the CPU reference, thesis table 3.1 colours.
    DeltaE,
}

impl ViewMode {
    pub const ALL: [ViewMode; 4] = [
        ViewMode::Colour,
        ViewMode::HybridRatio,
        ViewMode::SamplesPerPixel,
        ViewMode::DeltaE,
    ];
    pub fn label(self) -> &'static str {
        match self {
            ViewMode::Colour => "Colour",
            ViewMode::HybridRatio => "Hybrid ratio",
            ViewMode::SamplesPerPixel => "Samples/pixel",
            ViewMode::DeltaE => "dE vs reference",
        }
    }
}

/// The last frame the worker delivered, with what it was rendered from.
#[derive(Debug)]
pub struct ShownFrame {
    pub request: RenderRequest,
    pub frame: Arc<Frame>,
    /// Frame time in seconds: GPU timestamps where the adapter has them, else wall clock.
    pub seconds: f64,
}

/// The view's texture (egui's handle has no `Debug`).
pub(crate) struct ViewTexture(pub(crate) TextureHandle);

impl std::fmt::Debug for ViewTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ViewTexture({:?}, {:?})", self.0.id(), self.0.size())
    }
}

/// The central view: its mode, the frame it shows, its texture and where it was painted.
#[derive(Debug)]
pub struct ViewState {
    pub mode: ViewMode,
    /// Render pixels per view pixel.
    pub render_scale: f32,
    pub shown: Option<ShownFrame>,
    /// The last full (not interactive) render size.
    pub last_view_size: [u32; 2],
    pub(crate) texture: Option<ViewTexture>,
    /// The mode and frame the texture shows.
    pub(crate) texture_key: Option<(ViewMode, u64)>,
    /// When the camera last moved (egui time).
    pub(crate) last_interaction: f64,
    /// Where the frame-time read-out was painted (tests mask it: it varies run to run).
    pub timing_rect: Option<Rect>,
    /// Where the volume view was painted.
    pub view_rect: Option<Rect>,
    /// Where the colour legend was painted over the view (none while it is off).
    pub legend: Option<crate::legend::PaintedLegend>,
}

impl ViewState {
    pub(crate) fn new(render_scale: f32) -> Self {
        Self {
            mode: ViewMode::Colour,
            render_scale,
            shown: None,
            last_view_size: [0, 0],
            texture: None,
            texture_key: None,
            last_interaction: f64::NEG_INFINITY,
            timing_rect: None,
            view_rect: None,
            legend: None,
        }
    }
}

/// The requests sent to the render worker and what came back.
#[derive(Debug)]
pub struct RenderState {
    pub(crate) next_request_id: u64,
    /// The last request sent, with the re-render nonce it was sent at.
    pub(crate) last_sent: Option<(RenderRequest, u64)>,
    pub(crate) sent_id: u64,
    pub(crate) done_id: u64,
    /// Bumped to render the same request again.
    pub(crate) rerender_nonce: u64,
    pub progress: Option<(Stage, f32)>,
    /// The grid the shown frame sampled (`None`: the spline alone).
    pub grid_info: Option<GridInfo>,
    /// Recent frame times in seconds, and whether each frame was interactive.
    pub frame_times: VecDeque<(f64, bool)>,
    pub adapter: Option<String>,
}

impl Default for RenderState {
    fn default() -> Self {
        Self {
            next_request_id: 1,
            last_sent: None,
            sent_id: 0,
            done_id: 0,
            rerender_nonce: 0,
            progress: None,
            grid_info: None,
            frame_times: VecDeque::new(),
            adapter: None,
        }
    }
}

impl RenderState {
    /// Whether the worker has answered every request sent.
    pub fn is_idle(&self) -> bool {
        self.done_id >= self.sent_id
    }
}

/// dE statistics of the shown frame against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeltaEStats {
    pub max: f64,
    pub mean: f64,
    pub variance: f64,
}

/// The dE view: the CPU reference (computing or done) and the shown frame's dE against it.
#[derive(Debug, Default)]
pub struct DeltaEView {
    pub(crate) job: Option<ReferenceJob>,
    pub reference: Option<(ReferenceKey, isovox_eval::RgbaImage)>,
    pub stats: Option<DeltaEStats>,
}

impl DeltaEView {
    /// Forgets the reference (a new model was opened).
    pub(crate) fn clear(&mut self) {
        *self = Self::default();
    }
}

/// Script progress (`--frames`, `--screenshot`, `--quit`).
#[derive(Debug)]
pub(crate) struct Script {
    pub(crate) frames: u32,
    pub(crate) frames_done: u32,
    pub(crate) screenshot: Option<PathBuf>,
    pub(crate) quit: bool,
    pub(crate) screenshot_requested: bool,
    /// Set by the screenshot callback once the file is written (or not).
    pub(crate) screenshot_done: Arc<Mutex<Option<ScreenshotOutcome>>>,
    pub(crate) orbit: Orbit,
}

/// The script's orbit (`--orbit`): steps left, and per interactive frame its render seconds
/// (wall clock, set-up and readback included) and the seconds since the frame before it (the
/// rate the window shows).
#[derive(Debug, Default)]
pub(crate) struct Orbit {
    pub(crate) steps: u32,
    pub(crate) steps_left: u32,
    pub(crate) render_seconds: Vec<f64>,
    pub(crate) intervals: Vec<f64>,
    last_arrival: Option<std::time::Instant>,
}

impl Orbit {
    pub(crate) fn new(steps: u32) -> Self {
        Self {
            steps,
            steps_left: steps,
            ..Default::default()
        }
    }

    /// Every step's frame is in (the script's frames at rest come after).
    pub(crate) fn done(&self) -> bool {
        self.render_seconds.len() as u32 >= self.steps
    }

    /// Whether to take the next step now, counting it: once the worker is `idle` (every frame
    /// asked for is in, so no step's frame is skipped for a newer one).
    pub(crate) fn step(&mut self, idle: bool) -> bool {
        if self.steps_left == 0 || !idle {
            return false;
        }
        self.steps_left -= 1;
        true
    }

    /// An interactive frame arrived at `now`; after the last step, prints the report.
    pub(crate) fn frame_in(&mut self, frame: &Frame, now: std::time::Instant) {
        if self.steps == 0 {
            return;
        }
        self.render_seconds.push(frame.seconds);
        if let Some(t) = self.last_arrival {
            self.intervals.push((now - t).as_secs_f64());
        }
        self.last_arrival = Some(now);
        if self.steps_left == 0 {
            eprintln!("{}", self.report(frame));
        }
    }

    /// The interactive frames' line: their size, count, median render time and rate.
    fn report(&self, frame: &Frame) -> String {
        let median = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let interval = median(&self.intervals);
        format!(
            "isovox-app: orbit: {} interactive frames at {}x{}, median render {:.4} s, median \
             interval {:.4} s ({:.1} frames per second)",
            self.render_seconds.len(),
            frame.width,
            frame.height,
            median(&self.render_seconds),
            interval,
            if interval > 0.0 { 1.0 / interval } else { 0.0 }
        )
    }
}

/// Whether the screenshot was written (shared with the callback, hence the `Arc`).
pub(crate) type ScreenshotOutcome = Result<(), Arc<SaveError>>;

/// The outcome the binary turns into its exit status (script mode).
#[derive(Clone, Debug, Default)]
pub struct ExitReport(pub Arc<Mutex<Option<String>>>);

impl ExitReport {
    /// Records a failure (the first one wins).
    pub fn fail(&self, message: impl Into<String>) {
        if let Ok(mut g) = self.0.lock()
            && g.is_none()
        {
            *g = Some(message.into());
        }
    }
    /// The failure, if any.
    pub fn failure(&self) -> Option<String> {
        self.0.lock().ok().and_then(|g| g.clone())
    }
}
