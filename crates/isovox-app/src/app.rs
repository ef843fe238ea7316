//! The main window: the volume view in the central panel, file/camera/render settings on the
//! left, the transfer-function editor and the status (adapter, progress, frame-time plot) at
//! the bottom, the view modes on top.
//!
//! The app state is the scene being looked at (model, camera, transfer function, render
//! settings); every UI pass turns it into a [`RenderRequest`] and sends it to the worker only if
//! it differs from the last one sent, so changes apply live and an idle window renders
//! nothing. While the camera moves, the request is at a third of the resolution per axis
//! (interactive level of detail, as ParaView does); once it rests, at the full panel size.
//!
//! The state is split by concern ([`crate::state`]); the panels are in [`crate::panels`].

use crate::displacement::DisplacementControls;
use crate::error::{SaveError, TransferFunctionError};
use crate::loading::{self, OpenError, Opened};
use crate::reference::{ReferenceJob, ReferenceKey};
use crate::time_series::TimeSeries;
use crate::transfer::TfEditor;
use crate::worker::{RenderRequest, RenderWorker, SharedModel, WorkerEvent};
use isovox_core::scene::{RenderSettings, Scene, VoxelResolution};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use crate::state::Script;
pub use crate::state::{
    DeltaEStats, DeltaEView, Document, ExitReport, Files, Messages, RenderState, ShownFrame,
    ViewMode, ViewState,
};

/// Start-up options (the binary's command line).
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// A scene or model file to open instead of the default scene.
    pub input: Option<PathBuf>,
    /// The IFEM field of `input`.
    pub field: Option<String>,
    /// Script: render this many full frames, then take the screenshot and/or quit.
    pub frames: Option<u32>,
    /// Script: orbit the camera this many steps before the frames ([`ORBIT_STEP`] each), a step
    /// once the last frame is in, and report the interactive frames.
    pub orbit: Option<u32>,
    /// Script: write a screenshot of the window (PNG) after the frames.
    pub screenshot: Option<PathBuf>,
    /// Script: close the window after the frames (and the screenshot).
    pub quit: bool,
    /// Render resolution relative to the view's pixels (default [`DEFAULT_RENDER_SCALE`]).
    pub render_scale: Option<f32>,
}

/// Render pixels per view pixel: half per axis keeps lavapipe near a frame per second in a
/// typical window.
pub const DEFAULT_RENDER_SCALE: f32 = 0.5;
/// Resolution divisor per axis while the camera moves.
pub const INTERACTIVE_DIVISOR: u32 = 3;
/// The script's orbit step (radians of yaw): a degree, as a slow drag.
pub const ORBIT_STEP: f64 = std::f64::consts::PI / 180.0;
/// Frame times kept for the plot.
pub(crate) const FRAME_HISTORY: usize = 120;

/// The application state.
#[derive(Debug)]
pub struct IsovoxApp {
    pub(crate) egui_ctx: egui::Context,
    worker: RenderWorker,
    pub doc: Document,
    pub files: Files,
    pub messages: Messages,
    pub view: ViewState,
    pub render: RenderState,
    pub delta_e: DeltaEView,
    /// The time levels of an IFEM result's field (the Model panel's slider).
    pub series: TimeSeries,
    /// The displacement of the shape (the Model panel's vector field and scale).
    pub displacement: DisplacementControls,
    /// The model being read again for a displacement or a derived field.
    pub(crate) reload: Option<crate::reload::ModelReload>,
    pub(crate) script: Option<Script>,
    pub exit: ExitReport,
}

/// Errors starting the app.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("cannot start the render thread: {0}")]
    Thread(#[from] std::io::Error),
    #[error(transparent)]
    Open(#[from] OpenError),
}

impl IsovoxApp {
    /// The app on the default scene (or `options.input`), rendering with its own worker.
    pub fn new(
        egui_ctx: &egui::Context,
        options: &AppOptions,
        storage: Option<&dyn eframe::Storage>,
    ) -> Result<Self, AppError> {
        let ctx = egui_ctx.clone();
        let worker = RenderWorker::spawn(move || ctx.request_repaint())?;
        let opened = loading::default_scene()?;
        let mut app = Self::with_opened(egui_ctx.clone(), worker, opened, "default scene".into());
        if let Some(s) = storage
            && let Some(recent) = eframe::get_value::<Vec<PathBuf>>(s, RECENT_KEY)
        {
            app.files.recent = recent;
        }
        app.view.render_scale = options
            .render_scale
            .unwrap_or(DEFAULT_RENDER_SCALE)
            .clamp(0.05, 2.0);
        if let Some(frames) = options.frames.or(
            if options.screenshot.is_some() || options.quit || options.orbit.is_some() {
                Some(1)
            } else {
                None
            },
        ) {
            app.script = Some(Script {
                frames: frames.max(1),
                frames_done: 0,
                screenshot: options.screenshot.clone(),
                quit: options.quit,
                screenshot_requested: false,
                screenshot_done: Arc::new(Mutex::new(None)),
                orbit: crate::state::Orbit::new(options.orbit.unwrap_or(0)),
            });
        }
        if let Some(input) = &options.input {
            app.open_path(input.clone(), options.field.clone());
            if let Some(e) = &app.messages.error
                && app.script.is_some()
            {
                app.exit.fail(e.clone());
            }
        }
        Ok(app)
    }

    fn with_opened(
        egui_ctx: egui::Context,
        worker: RenderWorker,
        mut opened: Opened,
        source: String,
    ) -> Self {
        let tf = TfEditor::new(&opened.scene.transfer_function, &opened.model);
        let series = TimeSeries::of(&opened.scene);
        let displacement = DisplacementControls::of(&opened.scene, &opened.model);
        Self {
            egui_ctx,
            worker,
            doc: Document {
                camera: opened.scene.camera.clone(),
                settings: interactive_settings(&opened.scene.render, &mut opened.warnings),
                lod_levels: None,
                scene: opened.scene,
                model: Arc::new(SharedModel {
                    generation: 1,
                    model: opened.model,
                }),
                tf,
                source,
                next_generation: 2,
            },
            files: Files::default(),
            messages: Messages {
                warnings: opened.warnings,
                ..Default::default()
            },
            view: ViewState::new(DEFAULT_RENDER_SCALE),
            render: RenderState::default(),
            delta_e: DeltaEView::default(),
            series,
            displacement,
            reload: None,
            script: None,
            exit: ExitReport::default(),
        }
    }

    /// Opens a scene or model file; on failure the error is shown and the current model stays.
    pub fn open_path(&mut self, path: PathBuf, field: Option<String>) {
        match loading::open(&path, field.as_deref()) {
            Ok(opened) => {
                self.files.field_choice = None;
                self.messages.error = None;
                self.set_opened(opened, path.display().to_string());
                self.files.recent.retain(|p| p != &path);
                self.files.recent.insert(0, path);
                self.files.recent.truncate(8);
            }
            Err(OpenError::ChooseField { path, fields }) => {
                self.messages.error = None;
                let mut names: Vec<String> = fields.into_iter().map(|f| f.name).collect();
                names.dedup();
                self.files.field_choice = Some((path, names));
            }
            Err(e) => {
                self.messages.error = Some(format!("cannot open: {e}"));
            }
        }
    }

    /// Shows `opened` in place of the current document.
    pub(crate) fn set_opened(&mut self, mut opened: Opened, source: String) {
        let doc = &mut self.doc;
        doc.tf = TfEditor::new(&opened.scene.transfer_function, &opened.model);
        doc.camera = opened.scene.camera.clone();
        doc.settings = interactive_settings(&opened.scene.render, &mut opened.warnings);
        self.series = TimeSeries::of(&opened.scene);
        self.displacement = DisplacementControls::of(&opened.scene, &opened.model);
        // A reload of the previous model must not replace the one opened.
        self.reload = None;
        doc.scene = opened.scene;
        doc.source = source;
        self.replace_model(opened.model, opened.warnings);
    }

    /// Shows `model` (the readers' `warnings` with it) as a new generation in place of the
    /// shown one: what was computed for that one (the dE view, the grid's summary) goes.
    pub(crate) fn replace_model(&mut self, model: isovox_core::Model, warnings: Vec<String>) {
        let doc = &mut self.doc;
        doc.model = Arc::new(SharedModel {
            generation: doc.next_generation,
            model,
        });
        doc.next_generation += 1;
        self.messages.warnings = warnings;
        self.delta_e.clear();
        self.render.grid_info = None;
    }

    /// Whether the worker has delivered every request sent, no reference is computing and no
    /// time level is loading.
    pub fn is_idle(&self) -> bool {
        self.render.is_idle()
            && self.delta_e.job.is_none()
            && !self.series.is_loading()
            && !self.series.is_fitting_range()
            && !self.is_reloading()
    }

    /// Blocks until the worker has answered every request sent so far (and a reference in
    /// flight is done), applying the results. For tests and scripts: deterministic frames.
    pub fn wait_idle(&mut self) {
        if let Some(level) = self.series.wait() {
            self.apply_level(level);
        }
        if let Some(range) = self.series.poll_range(true) {
            self.apply_levels_range(range);
        }
        self.poll_reload(true);
        while !self.render.is_idle() {
            match self
                .worker
                .events
                .recv_timeout(std::time::Duration::from_secs(300))
            {
                Ok(e) => self.apply(e),
                Err(_) => break,
            }
        }
        if let Some(job) = self.delta_e.job.take()
            && let Some(img) = job.wait()
        {
            self.delta_e.reference = Some((job.key.clone(), img));
            self.view.texture_key = None;
        }
    }

    fn poll_worker(&mut self) {
        while let Ok(e) = self.worker.events.try_recv() {
            self.apply(e);
        }
        if let Some(job) = &self.delta_e.job
            && let Some(img) = job.try_take()
        {
            self.delta_e.reference = Some((job.key.clone(), img));
            self.delta_e.job = None;
            self.view.texture_key = None;
        }
    }

    fn apply(&mut self, event: WorkerEvent) {
        let r = &mut self.render;
        match event {
            WorkerEvent::Adapter(name) => r.adapter = Some(name),
            WorkerEvent::Progress {
                id,
                stage,
                fraction,
            } => {
                if id + 1 >= r.sent_id {
                    r.progress = Some((stage, fraction));
                }
            }
            WorkerEvent::Frame {
                id,
                request,
                frame,
                grid,
            } => {
                r.done_id = r.done_id.max(id);
                r.progress = None;
                // The shown frame's grid (none: it sampled the spline alone).
                r.grid_info = grid;
                // GPU time by timestamps where the adapter has them, else wall clock.
                let seconds = frame.gpu_seconds.unwrap_or(frame.seconds);
                r.frame_times.push_back((seconds, request.interactive));
                while r.frame_times.len() > FRAME_HISTORY {
                    r.frame_times.pop_front();
                }
                if request.interactive
                    && let Some(s) = &mut self.script
                {
                    s.orbit.frame_in(&frame, std::time::Instant::now());
                }
                if !request.interactive
                    && let Some(s) = &mut self.script
                    && s.orbit.done()
                {
                    s.frames_done += 1;
                    eprintln!(
                        "isovox-app: frame {} of {}: {}x{}, {}, {:.3} s on {}",
                        s.frames_done,
                        s.frames,
                        frame.width,
                        frame.height,
                        request.settings.method.name(),
                        seconds,
                        r.adapter.as_deref().unwrap_or("?")
                    );
                    if s.frames_done < s.frames {
                        r.rerender_nonce += 1;
                    }
                }
                self.view.shown = Some(ShownFrame {
                    request: *request,
                    frame,
                    seconds,
                });
                self.view.texture_key = None;
            }
            WorkerEvent::Failed { id, message } => {
                r.done_id = r.done_id.max(id);
                r.progress = None;
                self.messages.error = Some(format!("render failed: {message}"));
                if self.script.is_some() {
                    self.exit.fail(format!("render failed: {message}"));
                }
            }
        }
    }

    /// The request for the current state at `size`.
    fn request(
        &self,
        size: [u32; 2],
        interactive: bool,
    ) -> Result<RenderRequest, TransferFunctionError> {
        let doc = &self.doc;
        let tf = doc
            .tf
            .resolve()
            .map_err(|e| TransferFunctionError(e.to_string()))?;
        let mut camera = doc.camera.clone();
        camera.resolution = size;
        Ok(RenderRequest {
            id: 0,
            model: doc.model.clone(),
            camera,
            // The legend is painted over the frame, not rendered: turning it on or off sends
            // nothing to the worker.
            settings: RenderSettings {
                legend: false,
                ..doc.settings.clone()
            },
            lod_levels: doc.lod_levels,
            tf,
            background: doc.scene.background,
            size,
            interactive,
        })
    }

    /// Sends the request for the current state unless it equals the last one sent.
    pub(crate) fn submit_if_changed(&mut self, full_size: [u32; 2], interactive: bool) {
        let size = if interactive {
            full_size.map(|n| (n / INTERACTIVE_DIVISOR).max(8))
        } else {
            full_size
        };
        let mut request = match self.request(size, interactive) {
            Ok(r) => r,
            Err(e) => {
                self.messages.error = Some(format!("transfer function: {e}"));
                return;
            }
        };
        let r = &mut self.render;
        let same = r.last_sent.as_ref().is_some_and(|(last, nonce)| {
            *nonce == r.rerender_nonce && same_content(last, &request)
        });
        if same {
            return;
        }
        request.id = r.next_request_id;
        r.next_request_id += 1;
        r.sent_id = request.id;
        r.last_sent = Some((request.clone(), r.rerender_nonce));
        if !self.worker.submit(request) {
            self.messages.error = Some("the render thread has stopped".into());
        }
    }

    /// Renders the current view again (same request).
    pub fn rerender(&mut self) {
        self.render.rerender_nonce += 1;
    }

    /// The scene that reproduces the current view with the CLI (`isovox render scene.toml`):
    /// model paths absolute, the camera at the last full render size.
    pub fn current_scene(&self) -> Scene {
        let mut s = loading::portable_scene(&self.doc.scene);
        s.camera = self.doc.camera.clone();
        if self.view.last_view_size[0] > 0 {
            s.camera.resolution = self.view.last_view_size;
        }
        s.render = self.doc.settings.clone();
        s.transfer_function = self.doc.tf.spec();
        s
    }

    /// Writes [`IsovoxApp::current_scene`] as TOML.
    pub fn save_scene(&mut self, path: &std::path::Path) -> Result<(), SaveError> {
        let text = self.current_scene().to_toml();
        std::fs::write(path, text).map_err(|source| SaveError::Write {
            path: path.into(),
            source,
        })
    }

    /// Writes the last full frame (the renderer's output, linear RGBA) as PNG (sRGB 8-bit) or,
    /// for `.exr`, as linear float OpenEXR.
    pub fn save_frame(&self, path: &std::path::Path) -> Result<(), SaveError> {
        let shown = self.view.shown.as_ref().ok_or(SaveError::NoFrame)?;
        let img = isovox_eval::RgbaImage {
            width: shown.frame.width,
            height: shown.frame.height,
            data: shown.frame.rgba.clone(),
        };
        let r = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
        {
            img.write_exr(path)
        } else {
            img.write_png(path)
        };
        r.map_err(|source| SaveError::Image {
            path: path.into(),
            source,
        })
    }

    /// Starts computing the reference for the current full view (CPU f64, background).
    pub fn start_reference(&mut self) {
        let Some(shown) = &self.view.shown else {
            return;
        };
        let r = &shown.request;
        let key = ReferenceKey {
            model_generation: r.model.generation,
            camera: r.camera.clone(),
            settings: r.settings.clone(),
            tf: r.tf.clone(),
            background: r.background,
            size: r.size,
        };
        let ctx = self.egui_ctx.clone();
        self.delta_e.job = Some(ReferenceJob::start(
            self.doc.model.clone(),
            key,
            move || ctx.request_repaint(),
        ));
    }

    /// The reference fits the shown frame: same model, camera, size, transfer function and
    /// background (the method may differ: that is what dE compares).
    pub(crate) fn reference_matches(&self) -> bool {
        match (&self.delta_e.reference, &self.view.shown) {
            (Some((k, _)), Some(s)) => {
                let r = &s.request;
                k.model_generation == r.model.generation
                    && k.camera == r.camera
                    && k.size == r.size
                    && k.tf == r.tf
                    && k.background == r.background
                    && k.settings.step == r.settings.step
                    && k.settings.clip_planes == r.settings.clip_planes
                    && k.settings.isosurfaces == r.settings.isosurfaces
                    && k.settings.slices == r.settings.slices
                    && k.settings.shading == r.settings.shading
            }
            _ => false,
        }
    }

    /// The whole UI for one pass.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.poll_worker();
        self.update_series(ui.input(|i| i.time));
        self.poll_reload(false);
        self.handle_dropped_files(ui.ctx());
        egui::Panel::top("isovox-top").show(ui, |ui| self.top_bar(ui));
        egui::Panel::left("isovox-left")
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.left_panel(ui));
            });
        egui::Panel::bottom("isovox-bottom")
            .exact_size(176.0)
            .show(ui, |ui| self.bottom_panel(ui));
        if self.messages.error.is_some() || !self.messages.warnings.is_empty() {
            egui::Panel::bottom("isovox-messages")
                .show(ui, |ui| crate::panels::messages::ui(ui, &mut self.messages));
        }
        egui::CentralPanel::default().show(ui, |ui| self.view_ui(ui));
        self.run_script(ui.ctx());
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if let Some(p) = dropped.into_iter().next() {
            self.files.path_field = p.display().to_string();
            self.open_path(p, None);
        }
    }

    fn run_script(&mut self, ctx: &egui::Context) {
        let Some(s) = &mut self.script else { return };
        if s.frames_done < s.frames || !s.orbit.done() {
            return;
        }
        // The frames are in; one more pass shows the last one, then the screenshot.
        if let Some(path) = s.screenshot.clone() {
            if !s.screenshot_requested {
                s.screenshot_requested = true;
                let done = s.screenshot_done.clone();
                let c = ctx.clone();
                ctx.request_screenshot(move |image| {
                    let r = write_color_image(&image, &path).map_err(Arc::new);
                    if let Ok(mut g) = done.lock() {
                        *g = Some(r);
                    }
                    c.request_repaint();
                });
                ctx.request_repaint();
                return;
            }
            let done = s.screenshot_done.lock().ok().and_then(|g| g.clone());
            match done {
                None => return,
                Some(Err(e)) => {
                    self.exit.fail(e.to_string());
                }
                Some(Ok(())) => {}
            }
        }
        if s.quit {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// Whether two requests render the same frame (ids aside).
fn same_content(a: &RenderRequest, b: &RenderRequest) -> bool {
    a.model.generation == b.model.generation
        && a.camera == b.camera
        && a.settings == b.settings
        && a.lod_levels == b.lod_levels
        && a.tf == b.tf
        && a.background == b.background
        && a.size == b.size
        && a.interactive == b.interactive
}

/// Writes an egui screenshot as PNG.
pub fn write_color_image(
    image: &egui::ColorImage,
    path: &std::path::Path,
) -> Result<(), SaveError> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let img =
        image::RgbaImage::from_raw(w as u32, h as u32, bytes).ok_or(SaveError::ScreenshotSize)?;
    img.save(path).map_err(|source| SaveError::Screenshot {
        path: path.into(),
        source,
    })
}

const RECENT_KEY: &str = "isovox-recent-files";

impl eframe::App for IsovoxApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, RECENT_KEY, &self.files.recent);
    }

    fn persist_egui_memory(&self) -> bool {
        false
    }
}

/// The most voxels the app builds for a scene without being asked (128^3, 16 MiB): the thesis'
/// 512^3 grid (1 GiB) takes minutes to voxelize on a CPU adapter. Larger scene grids are lowered
/// to 128 per axis with a warning; the voxel-resolution control raises them again.
pub const INTERACTIVE_MAX_VOXELS: u64 = 1 << 21;

/// A scene's render settings as the app starts with them (see [`INTERACTIVE_MAX_VOXELS`]).
pub fn interactive_settings(r: &RenderSettings, warnings: &mut Vec<String>) -> RenderSettings {
    let mut out = r.clone();
    let d = r.voxel_resolution.dims();
    let voxels = d.iter().map(|&n| n as u64).product::<u64>();
    if voxels > INTERACTIVE_MAX_VOXELS {
        out.voxel_resolution = VoxelResolution::Uniform(128);
        warnings.push(format!(
            "the scene's {}x{}x{} voxel grid ({} MiB) is lowered to 128x128x128 for interactive use; raise it under Voxel resolution",
            d[0],
            d[1],
            d[2],
            (voxels * 8) >> 20
        ));
    }
    out
}
