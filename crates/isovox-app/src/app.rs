//! The main window: the volume view in the central panel, file/camera/render settings on the
//! left, the transfer-function editor and the status (adapter, progress, frame-time plot) at
//! the bottom, the view modes on top.
//!
//! The app state is the scene being looked at (model, camera, transfer function, render
//! settings); every UI pass turns it into a [`RenderRequest`] and sends it to the worker only if
//! it differs from the last one sent, so changes apply live and an idle window renders
//! nothing. While the camera moves, the request is at a third of the resolution per axis
//! (interactive level of detail, as ParaView does); once it rests, at the full panel size.

use crate::loading::{self, OpenError, Opened};
use crate::reference::{ReferenceJob, ReferenceKey};
use crate::transfer::TfEditor;
use crate::worker::{GridInfo, RenderRequest, RenderWorker, SharedModel, Stage, WorkerEvent};
use egui::{Color32, Rect, Sense, TextureHandle, TextureOptions};
use isovox_core::scene::{Camera, Method, RenderSettings, Scene, VoxelResolution};
use isovox_core::voxel::GridSpec;
use isovox_gpu::raycast::Frame;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Start-up options (the binary's command line).
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// A scene or model file to open instead of the default scene.
    pub input: Option<PathBuf>,
    /// The IFEM field of `input`.
    pub field: Option<String>,
    /// Script: render this many full frames, then take the screenshot and/or quit.
    pub frames: Option<u32>,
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
/// Frame times kept for the plot.
const FRAME_HISTORY: usize = 120;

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

/// dE statistics of the shown frame against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeltaEStats {
    pub max: f64,
    pub mean: f64,
    pub variance: f64,
}

/// Script progress (`--frames`, `--screenshot`, `--quit`).
#[derive(Debug)]
struct Script {
    frames: u32,
    frames_done: u32,
    screenshot: Option<PathBuf>,
    quit: bool,
    screenshot_requested: bool,
    screenshot_done: Arc<Mutex<Option<Result<(), String>>>>,
}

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

/// The view's texture (egui's handle has no `Debug`).
struct ViewTexture(TextureHandle);

impl std::fmt::Debug for ViewTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ViewTexture({:?}, {:?})", self.0.id(), self.0.size())
    }
}

/// The application state.
#[derive(Debug)]
pub struct IsovoxApp {
    egui_ctx: egui::Context,
    worker: RenderWorker,
    // The document.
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
    next_generation: u64,
    // Files.
    pub path_field: String,
    pub field_choice: Option<(PathBuf, Vec<String>)>,
    pub recent: Vec<PathBuf>,
    pub error: Option<String>,
    pub warnings: Vec<String>,
    pub output_stem: String,
    pub tf_path: String,
    pub notice: Option<String>,
    // The view.
    pub view_mode: ViewMode,
    pub render_scale: f32,
    view_texture: Option<ViewTexture>,
    view_texture_mode: Option<(ViewMode, u64)>,
    pub shown: Option<ShownFrame>,
    pub last_view_size: [u32; 2],
    last_interaction: f64,
    rerender_nonce: u64,
    // Worker bookkeeping.
    next_request_id: u64,
    last_sent: Option<(RenderRequest, u64)>,
    sent_id: u64,
    done_id: u64,
    pub progress: Option<(Stage, f32)>,
    pub grid_info: Option<GridInfo>,
    pub frame_times: VecDeque<(f64, bool)>,
    pub adapter: Option<String>,
    // The dE view.
    reference_job: Option<ReferenceJob>,
    pub reference: Option<(ReferenceKey, isovox_eval::RgbaImage)>,
    pub delta_e: Option<DeltaEStats>,
    delta_e_image: Option<(u64, egui::ColorImage)>,
    // Script and tests.
    script: Option<Script>,
    pub exit: ExitReport,
    /// Where the frame-time read-out was painted (tests mask it: it varies run to run).
    pub timing_rect: Option<Rect>,
    /// Where the volume view was painted.
    pub view_rect: Option<Rect>,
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
            app.recent = recent;
        }
        app.render_scale = options
            .render_scale
            .unwrap_or(DEFAULT_RENDER_SCALE)
            .clamp(0.05, 2.0);
        if let Some(frames) = options
            .frames
            .or(if options.screenshot.is_some() || options.quit {
                Some(1)
            } else {
                None
            })
        {
            app.script = Some(Script {
                frames: frames.max(1),
                frames_done: 0,
                screenshot: options.screenshot.clone(),
                quit: options.quit,
                screenshot_requested: false,
                screenshot_done: Arc::new(Mutex::new(None)),
            });
        }
        if let Some(input) = &options.input {
            app.open_path(input.clone(), options.field.clone());
            if let Some(e) = &app.error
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
        Self {
            egui_ctx,
            worker,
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
            path_field: String::new(),
            field_choice: None,
            recent: Vec::new(),
            error: None,
            warnings: opened.warnings,
            output_stem: "isovox".into(),
            tf_path: "transfer_function.json".into(),
            notice: None,
            view_mode: ViewMode::Colour,
            render_scale: DEFAULT_RENDER_SCALE,
            view_texture: None,
            view_texture_mode: None,
            shown: None,
            last_view_size: [0, 0],
            last_interaction: f64::NEG_INFINITY,
            rerender_nonce: 0,
            next_request_id: 1,
            last_sent: None,
            sent_id: 0,
            done_id: 0,
            progress: None,
            grid_info: None,
            frame_times: VecDeque::new(),
            adapter: None,
            reference_job: None,
            reference: None,
            delta_e: None,
            delta_e_image: None,
            script: None,
            exit: ExitReport::default(),
            timing_rect: None,
            view_rect: None,
        }
    }

    /// Opens a scene or model file; on failure the error is shown and the current model stays.
    pub fn open_path(&mut self, path: PathBuf, field: Option<String>) {
        match loading::open(&path, field.as_deref()) {
            Ok(opened) => {
                self.field_choice = None;
                self.error = None;
                self.set_opened(opened, path.display().to_string());
                self.recent.retain(|p| p != &path);
                self.recent.insert(0, path);
                self.recent.truncate(8);
            }
            Err(OpenError::ChooseField { path, fields }) => {
                self.error = None;
                let mut names: Vec<String> = fields.into_iter().map(|f| f.name).collect();
                names.dedup();
                self.field_choice = Some((path, names));
            }
            Err(e) => {
                self.error = Some(format!("cannot open: {e}"));
            }
        }
    }

    fn set_opened(&mut self, mut opened: Opened, source: String) {
        self.tf = TfEditor::new(&opened.scene.transfer_function, &opened.model);
        self.camera = opened.scene.camera.clone();
        self.settings = interactive_settings(&opened.scene.render, &mut opened.warnings);
        self.scene = opened.scene;
        self.warnings = opened.warnings;
        self.model = Arc::new(SharedModel {
            generation: self.next_generation,
            model: opened.model,
        });
        self.next_generation += 1;
        self.source = source;
        self.reference = None;
        self.reference_job = None;
        self.delta_e = None;
        self.grid_info = None;
    }

    /// Whether the worker has delivered every request sent and no reference is computing.
    pub fn is_idle(&self) -> bool {
        self.done_id >= self.sent_id && self.reference_job.is_none()
    }

    /// Blocks until the worker has answered every request sent so far (and a reference in
    /// flight is done), applying the results. For tests and scripts: deterministic frames.
    pub fn wait_idle(&mut self) {
        while self.done_id < self.sent_id {
            match self
                .worker
                .events
                .recv_timeout(std::time::Duration::from_secs(300))
            {
                Ok(e) => self.apply(e),
                Err(_) => break,
            }
        }
        if let Some(job) = self.reference_job.take()
            && let Some(img) = job.wait()
        {
            self.reference = Some((job.key.clone(), img));
            self.view_texture_mode = None;
        }
    }

    fn poll_worker(&mut self) {
        while let Ok(e) = self.worker.events.try_recv() {
            self.apply(e);
        }
        if let Some(job) = &self.reference_job
            && let Some(img) = job.try_take()
        {
            self.reference = Some((job.key.clone(), img));
            self.reference_job = None;
            self.view_texture_mode = None;
        }
    }

    fn apply(&mut self, event: WorkerEvent) {
        match event {
            WorkerEvent::Adapter(name) => self.adapter = Some(name),
            WorkerEvent::Progress {
                id,
                stage,
                fraction,
            } => {
                if id + 1 >= self.sent_id {
                    self.progress = Some((stage, fraction));
                }
            }
            WorkerEvent::Frame {
                id,
                request,
                frame,
                grid,
            } => {
                self.done_id = self.done_id.max(id);
                self.progress = None;
                if grid.is_some() {
                    self.grid_info = grid;
                }
                // GPU time by timestamps where the adapter has them, else wall clock.
                let seconds = frame.gpu_seconds.unwrap_or(frame.seconds);
                self.frame_times.push_back((seconds, request.interactive));
                while self.frame_times.len() > FRAME_HISTORY {
                    self.frame_times.pop_front();
                }
                if !request.interactive
                    && let Some(s) = &mut self.script
                {
                    s.frames_done += 1;
                    eprintln!(
                        "isovox-app: frame {} of {}: {}x{}, {} , {:.3} s on {}",
                        s.frames_done,
                        s.frames,
                        frame.width,
                        frame.height,
                        request.settings.method.name(),
                        seconds,
                        self.adapter.as_deref().unwrap_or("?")
                    );
                    if s.frames_done < s.frames {
                        self.rerender_nonce += 1;
                    }
                }
                self.shown = Some(ShownFrame {
                    request: *request,
                    frame,
                    seconds,
                });
                self.view_texture_mode = None;
                self.delta_e_image = None;
            }
            WorkerEvent::Failed { id, message } => {
                self.done_id = self.done_id.max(id);
                self.progress = None;
                self.error = Some(format!("render failed: {message}"));
                if self.script.is_some() {
                    self.exit.fail(format!("render failed: {message}"));
                }
            }
        }
    }

    /// The request for the current state at `size`.
    fn request(&self, size: [u32; 2], interactive: bool) -> Result<RenderRequest, String> {
        let tf = self.tf.resolve()?;
        let mut camera = self.camera.clone();
        camera.resolution = size;
        Ok(RenderRequest {
            id: 0,
            model: self.model.clone(),
            camera,
            settings: self.settings.clone(),
            lod_levels: self.lod_levels,
            tf,
            background: self.scene.background,
            size,
            interactive,
        })
    }

    /// Sends the request for the current state unless it equals the last one sent.
    fn submit_if_changed(&mut self, full_size: [u32; 2], interactive: bool) {
        let size = if interactive {
            full_size.map(|n| (n / INTERACTIVE_DIVISOR).max(8))
        } else {
            full_size
        };
        let mut request = match self.request(size, interactive) {
            Ok(r) => r,
            Err(e) => {
                self.error = Some(format!("transfer function: {e}"));
                return;
            }
        };
        let same = self.last_sent.as_ref().is_some_and(|(last, nonce)| {
            *nonce == self.rerender_nonce && same_content(last, &request)
        });
        if same {
            return;
        }
        request.id = self.next_request_id;
        self.next_request_id += 1;
        self.sent_id = request.id;
        self.last_sent = Some((request.clone(), self.rerender_nonce));
        if !self.worker.submit(request) {
            self.error = Some("the render thread has stopped".into());
        }
    }

    /// Renders the current view again (same request).
    pub fn rerender(&mut self) {
        self.rerender_nonce += 1;
    }

    /// The scene that reproduces the current view with the CLI (`isovox render scene.toml`):
    /// model paths absolute, the camera at the last full render size.
    pub fn current_scene(&self) -> Scene {
        let mut s = loading::portable_scene(&self.scene);
        s.camera = self.camera.clone();
        if self.last_view_size[0] > 0 {
            s.camera.resolution = self.last_view_size;
        }
        s.render = self.settings.clone();
        s.transfer_function = self.tf.spec();
        s
    }

    /// Writes [`IsovoxApp::current_scene`] as TOML.
    pub fn save_scene(&mut self, path: &std::path::Path) -> Result<(), String> {
        let text = self.current_scene().to_toml();
        std::fs::write(path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
    }

    /// Writes the last full frame (the renderer's output, linear RGBA) as PNG (sRGB 8-bit) or,
    /// for `.exr`, as linear float OpenEXR.
    pub fn save_frame(&self, path: &std::path::Path) -> Result<(), String> {
        let shown = self
            .shown
            .as_ref()
            .ok_or_else(|| "no frame rendered yet".to_string())?;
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
        r.map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Starts computing the reference for the current full view (CPU f64, background).
    pub fn start_reference(&mut self) {
        let Some(shown) = &self.shown else { return };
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
        self.reference_job = Some(ReferenceJob::start(self.model.clone(), key, move || {
            ctx.request_repaint()
        }));
    }

    /// The reference fits the shown frame: same model, camera, size, transfer function and
    /// background (the method may differ: that is what dE compares).
    fn reference_matches(&self) -> bool {
        match (&self.reference, &self.shown) {
            (Some((k, _)), Some(s)) => {
                let r = &s.request;
                k.model_generation == r.model.generation
                    && k.camera == r.camera
                    && k.size == r.size
                    && k.tf == r.tf
                    && k.background == r.background
                    && k.settings.step == r.settings.step
                    && k.settings.clip_planes == r.settings.clip_planes
                    && k.settings.shading == r.settings.shading
            }
            _ => false,
        }
    }

    /// Memory of a grid at the current voxel resolution: 8 bytes per voxel (Rg32Float: field
    /// times validity, validity) over the mip levels the method needs.
    pub fn voxel_memory(&self) -> (u64, u32) {
        let spec = GridSpec::for_model(&self.model.model, self.settings.voxel_resolution.dims());
        let full = spec.full_mip_count();
        let levels = match self.settings.method {
            Method::LodHierarchy => self.lod_levels.unwrap_or(full).clamp(1, full),
            _ => 1,
        };
        let mut bytes = 0u64;
        for l in 0..levels {
            let d = spec.res.map(|n| ((n >> l).max(1)) as u64);
            bytes += 8 * d[0] * d[1] * d[2];
        }
        (bytes, levels)
    }

    /// The image the view shows for the current mode.
    fn display_image(&mut self) -> Option<egui::ColorImage> {
        let shown = self.shown.as_ref()?;
        let f = &shown.frame;
        let (w, h) = (f.width as usize, f.height as usize);
        let grey = |t: f64| {
            let v = (t.clamp(0.0, 1.0) * 255.0).round() as u8;
            Color32::from_gray(v)
        };
        let colour = || {
            let img = isovox_eval::RgbaImage {
                width: f.width,
                height: f.height,
                data: f.rgba.clone(),
            }
            .to_srgb8();
            egui::ColorImage::from_rgba_unmultiplied([w, h], img.as_raw())
        };
        Some(match self.view_mode {
            ViewMode::Colour => colour(),
            ViewMode::HybridRatio => egui::ColorImage::new(
                [w, h],
                f.stats
                    .iter()
                    .map(|s| {
                        let n = s[1] + s[2];
                        grey(if n == 0 { 0.0 } else { s[2] as f64 / n as f64 })
                    })
                    .collect(),
            ),
            ViewMode::SamplesPerPixel => {
                let max = f.max_samples().max(1) as f64;
                egui::ColorImage::new(
                    [w, h],
                    f.stats.iter().map(|s| grey(s[0] as f64 / max)).collect(),
                )
            }
            ViewMode::DeltaE => {
                if !self.reference_matches() {
                    self.delta_e = None;
                    return Some(colour());
                }
                let (_, reference) = self.reference.as_ref()?;
                let img = isovox_eval::RgbaImage {
                    width: f.width,
                    height: f.height,
                    data: f.rgba.clone(),
                };
                match isovox_eval::delta_e_image(&img.to_srgb8(), &reference.to_srgb8()) {
                    Ok(de) => {
                        self.delta_e = Some(DeltaEStats {
                            max: de.max,
                            mean: de.mean,
                            variance: de.variance,
                        });
                        let map = de.color_map();
                        egui::ColorImage::from_rgba_unmultiplied(
                            [map.width() as usize, map.height() as usize],
                            map.as_raw(),
                        )
                    }
                    Err(e) => {
                        self.error = Some(format!("dE: {e}"));
                        colour()
                    }
                }
            }
        })
    }

    /// The view's texture, rebuilt when the frame or the mode changed.
    fn view_texture(&mut self) -> Option<TextureHandle> {
        let key = (self.view_mode, self.done_id);
        if self.view_texture_mode != Some(key) {
            let img = self.display_image()?;
            match &mut self.view_texture {
                Some(t) => t.0.set(img, TextureOptions::LINEAR),
                None => {
                    self.view_texture = Some(ViewTexture(self.egui_ctx.load_texture(
                        "isovox-view",
                        img,
                        TextureOptions::LINEAR,
                    )))
                }
            }
            self.view_texture_mode = Some(key);
        }
        self.view_texture.as_ref().map(|t| t.0.clone())
    }

    /// The view's texture as RGBA8 pixels (tests: what the view shows).
    pub fn view_pixels(&mut self) -> Option<egui::ColorImage> {
        self.display_image()
    }

    /// The whole UI for one pass.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.poll_worker();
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
        if self.error.is_some() || !self.warnings.is_empty() {
            egui::Panel::bottom("isovox-messages").show(ui, |ui| self.messages_ui(ui));
        }
        egui::CentralPanel::default().show(ui, |ui| self.view(ui));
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
            self.path_field = p.display().to_string();
            self.open_path(p, None);
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("isovox");
            ui.separator();
            for mode in ViewMode::ALL {
                ui.selectable_value(&mut self.view_mode, mode, mode.label());
            }
            if self.view_mode == ViewMode::DeltaE {
                ui.separator();
                let busy = self.reference_job.is_some();
                if ui
                    .add_enabled(
                        !busy && self.shown.is_some(),
                        egui::Button::new("Compute reference"),
                    )
                    .clicked()
                {
                    self.start_reference();
                }
                if let Some(job) = &self.reference_job {
                    ui.add(
                        egui::ProgressBar::new(job.fraction())
                            .desired_width(100.0)
                            .text(format!("reference {:.0}%", 100.0 * job.fraction())),
                    );
                } else if let Some(d) = self.delta_e.filter(|_| self.reference_matches()) {
                    ui.label(format!(
                        "dE max {:.3}, mean {:.4}, var {:.4}",
                        d.max, d.mean, d.variance
                    ));
                } else if self.reference.is_some() {
                    ui.weak("reference is for another view: compute again");
                }
            }
        });
    }

    fn left_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Model");
        ui.label(format!("open: {}", self.source));
        let m = &self.model.model;
        ui.weak(format!(
            "{} block(s), {} control points, field {}",
            m.blocks.len(),
            m.num_control_points(),
            m.field_name.as_deref().unwrap_or(if m.has_field() {
                "field"
            } else {
                "none (parameter w)"
            })
        ));
        ui.horizontal(|ui| {
            let edit = labelled(
                ui,
                "path",
                egui::TextEdit::singleline(&mut self.path_field)
                    .hint_text(".g2 .xml .hdf5 .toml")
                    .desired_width(130.0),
            );
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Open").clicked() || enter {
                let p = PathBuf::from(self.path_field.trim());
                self.open_path(p, None);
            }
            if ui.button("...").on_hover_text("file dialog").clicked()
                && let Some(p) = rfd::FileDialog::new()
                    .add_filter("isovox", &["g2", "xml", "hdf5", "h5", "toml"])
                    .pick_file()
            {
                self.path_field = p.display().to_string();
                self.open_path(p, None);
            }
        });
        if let Some((path, fields)) = self.field_choice.clone() {
            ui.label(format!("{}: choose a field", path.display()));
            ui.horizontal_wrapped(|ui| {
                for f in fields {
                    if ui.button(&f).clicked() {
                        self.open_path(path.clone(), Some(f));
                    }
                }
            });
        }
        if !self.recent.is_empty() {
            ui.collapsing("Recent files", |ui| {
                for p in self.recent.clone() {
                    if ui.link(p.display().to_string()).clicked() {
                        self.open_path(p, None);
                    }
                }
            });
        }
        if ui.button("Default scene").clicked()
            && let Ok(o) = loading::default_scene()
        {
            self.error = None;
            self.set_opened(o, "default scene".into());
        }
        ui.separator();
        self.camera_ui(ui);
        ui.separator();
        self.render_settings_ui(ui);
        ui.separator();
        self.output_ui(ui);
    }

    fn camera_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Camera");
        ui.weak("drag: orbit, right/middle drag or shift: pan, scroll: zoom; keys: arrows, +/-, R reset, F fit");
        let bbox = self.model.model.bbox();
        let mut changed = false;
        for (label, v) in [
            ("eye", &mut self.camera.eye),
            ("target", &mut self.camera.target),
        ] {
            ui.horizontal(|ui| {
                ui.label(label);
                for c in v.iter_mut() {
                    changed |= ui
                        .add(
                            egui::DragValue::new(c)
                                .speed(0.01 * bbox.diagonal().max(1e-6))
                                .max_decimals(4),
                        )
                        .changed();
                }
            });
        }
        ui.horizontal(|ui| {
            changed |= labelled(
                ui,
                "fov",
                egui::DragValue::new(&mut self.camera.fov_y_deg)
                    .range(1.0..=170.0)
                    .suffix(" deg"),
            )
            .changed();
            if ui.button("Reset").clicked() {
                self.camera = self.scene.camera.clone();
            }
            if ui.button("Fit").clicked() {
                self.camera = crate::camera::fit(&self.camera, &bbox);
            }
        });
        if changed {
            crate::camera::fit_clip_planes(&mut self.camera, &bbox);
        }
    }

    fn render_settings_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Rendering");
        egui::ComboBox::from_label("method")
            .selected_text(self.settings.method.name())
            .show_ui(ui, |ui| {
                for m in Method::ALL {
                    ui.selectable_value(&mut self.settings.method, m, m.name());
                }
            });
        let size = self.model.model.size().max(1e-12);
        ui.horizontal(|ui| {
            labelled(
                ui,
                "step",
                egui::DragValue::new(&mut self.settings.step)
                    .range(1e-5 * size..=size)
                    .speed(1e-4 * size)
                    .max_decimals(5),
            );
        });
        ui.horizontal(|ui| {
            labelled(
                ui,
                "supersampling",
                egui::DragValue::new(&mut self.settings.supersampling)
                    .range(0..=isovox_core::scene::MAX_SUPERSAMPLING),
            );
            ui.checkbox(&mut self.settings.adaptive_supersampling, "adaptive")
                .on_hover_text(
                    "More sub-steps where the scalar crosses the transfer function's narrow \
                     pieces between two samples (never fewer than the number set)",
                );
            // On the same row: the panel must fit the tests' 800x600 window.
            ui.checkbox(&mut self.settings.empty_space_skipping, "skip empty")
                .on_hover_text(
                    "Rays jump over bricks where the transfer function is transparent over \
                     every value the field can take (the same image, fewer samples; linear \
                     scalar only)",
                );
        });
        ui.horizontal(|ui| {
            use isovox_core::scene::ScalarInterpolation;
            let mut hermite = self.settings.interpolation == ScalarInterpolation::CubicHermite;
            if ui
                .checkbox(&mut hermite, "cubic Hermite scalar")
                .on_hover_text(
                    "The scalar between two samples from their values and the field's \
                     derivatives along the ray: the same accuracy at a larger step",
                )
                .changed()
            {
                self.settings.interpolation = if hermite {
                    ScalarInterpolation::CubicHermite
                } else {
                    ScalarInterpolation::Linear
                };
                // A cubic scalar is not a function of the two end values.
                self.settings.pre_integration &= !hermite;
            }
            if ui
                .checkbox(&mut self.settings.pre_integration, "pre-integrated")
                .on_hover_text(
                    "One lookup per interval in a table of the transfer function integrated \
                     over one step between every pair of values, in place of the sub-steps \
                     (rebuilt when the function or the step changes; linear scalar only)",
                )
                .changed()
                && self.settings.pre_integration
            {
                self.settings.interpolation = ScalarInterpolation::Linear;
            }
        });

        ui.horizontal(|ui| {
            labelled(
                ui,
                "early termination alpha",
                egui::DragValue::new(&mut self.settings.early_termination_alpha)
                    .range(0.01..=1.0)
                    .speed(0.005),
            );
        });
        let mut dims = self.settings.voxel_resolution.dims();
        ui.horizontal(|ui| {
            ui.label("voxels");
            let mut changed = false;
            for d in dims.iter_mut() {
                changed |= ui
                    .add(
                        egui::DragValue::new(d)
                            .range(2..=isovox_core::scene::MAX_VOXEL_RESOLUTION)
                            .speed(1.0),
                    )
                    .changed();
            }
            if changed {
                self.settings.voxel_resolution = if dims[0] == dims[1] && dims[1] == dims[2] {
                    VoxelResolution::Uniform(dims[0])
                } else {
                    VoxelResolution::PerAxis(dims)
                };
            }
            ui.checkbox(&mut self.settings.boundary_layer, "boundary layer")
                .on_hover_text(
                    "Thin and hybrid direct/thin: voxels just outside the model hold the \
                     field's first-order extension, so samples near the boundary have grid \
                     data instead of being skipped (thesis 5.2.1's artifacts). Off: the \
                     thesis' grid",
                );
        });
        let (bytes, levels) = self.voxel_memory();
        ui.weak(format!(
            "grid memory {:.1} MiB (8 B/voxel, Rg32Float, {levels} level(s)){}",
            bytes as f64 / (1u64 << 20) as f64,
            if self.settings.method.uses_voxel_grid() {
                ""
            } else {
                "; not used by this method"
            }
        ));
        if let Some(g) = &self.grid_info {
            ui.weak(format!(
                "built: {}x{}x{}, {} level(s), {:.1} MiB, {:.2} s",
                g.res[0],
                g.res[1],
                g.res[2],
                g.levels,
                g.bytes as f64 / (1u64 << 20) as f64,
                g.seconds
            ));
        }
        ui.horizontal(|ui| {
            let full = GridSpec::for_model(&self.model.model, dims).full_mip_count();
            let mut all = self.lod_levels.is_none();
            ui.label("LOD levels");
            if ui.checkbox(&mut all, "all").changed() {
                self.lod_levels = if all { None } else { Some(full) };
            }
            if let Some(l) = &mut self.lod_levels {
                ui.add(egui::DragValue::new(l).range(1..=full));
            }
        });
        self.shading_ui(ui);
        self.clip_planes_ui(ui);
        ui.horizontal(|ui| {
            labelled(
                ui,
                "resolution scale",
                egui::DragValue::new(&mut self.render_scale)
                    .range(0.05..=2.0)
                    .speed(0.01),
            );
            if ui.button("Render again").clicked() {
                self.rerender();
            }
        });
    }

    /// Shading on/off and its four coefficients.
    fn shading_ui(&mut self, ui: &mut egui::Ui) {
        let mut on = self.settings.shading.is_some();
        if ui
            .checkbox(&mut on, "shading (headlight, field gradient)")
            .changed()
        {
            self.settings.shading = on.then(Default::default);
        }
        if let Some(sh) = &mut self.settings.shading {
            ui.horizontal(|ui| {
                for (name, v, max) in [
                    ("ambient", &mut sh.ambient, 10.0),
                    ("diffuse", &mut sh.diffuse, 10.0),
                    ("specular", &mut sh.specular, 10.0),
                    ("shininess", &mut sh.shininess, 1000.0),
                ] {
                    ui.label(name);
                    ui.add(egui::DragValue::new(v).range(0.0..=max).speed(0.01));
                }
            });
            sh.shininess = sh.shininess.max(0.01);
        }
    }

    /// Clipping planes: origin and normal each, removing the side the normal points to; "Add"
    /// puts one through the model's centre facing the camera (the front half cut away).
    fn clip_planes_ui(&mut self, ui: &mut egui::Ui) {
        let size = self.model.model.size().max(1e-12);
        let planes = &mut self.settings.clip_planes;
        ui.label(format!(
            "clipping planes ({} of {})",
            planes.len(),
            isovox_core::scene::MAX_CLIP_PLANES
        ));
        let mut remove = None;
        for (k, p) in planes.iter_mut().enumerate() {
            ui.horizontal(|ui| {
                ui.label("origin");
                for v in p.origin.iter_mut() {
                    ui.add(egui::DragValue::new(v).speed(2e-3 * size).max_decimals(4));
                }
            });
            ui.horizontal(|ui| {
                ui.label("normal");
                let before = p.normal;
                for v in p.normal.iter_mut() {
                    ui.add(egui::DragValue::new(v).speed(0.01).max_decimals(3));
                }
                // A zero normal is no plane: keep the last valid one.
                if p.normal.iter().all(|v| *v == 0.0 || !v.is_finite()) {
                    p.normal = before;
                }
                if ui.button("Remove").clicked() {
                    remove = Some(k);
                }
            });
        }
        if let Some(k) = remove {
            planes.remove(k);
        }
        if planes.len() < isovox_core::scene::MAX_CLIP_PLANES
            && ui.button("Add clipping plane").clicked()
        {
            let c = self.model.model.bbox().center();
            let n = glam::DVec3::from_array(self.camera.eye) - c;
            let n = if n.length() > 0.0 {
                n.normalize()
            } else {
                glam::DVec3::Z
            };
            planes.push(isovox_core::scene::ClipPlane {
                origin: c.to_array(),
                normal: n.to_array(),
            });
        }
    }

    fn output_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Save");
        ui.horizontal(|ui| {
            labelled(
                ui,
                "name",
                egui::TextEdit::singleline(&mut self.output_stem).desired_width(120.0),
            );
        });
        ui.horizontal(|ui| {
            let stem = self.output_stem.trim().to_string();
            for ext in ["png", "exr"] {
                if ui.button(format!("Image .{ext}")).clicked() {
                    let p = PathBuf::from(format!("{stem}.{ext}"));
                    self.notice = Some(match self.save_frame(&p) {
                        Ok(()) => format!("wrote {}", p.display()),
                        Err(e) => {
                            self.error = Some(e.clone());
                            e
                        }
                    });
                }
            }
            if ui.button("Scene .toml").clicked() {
                let p = PathBuf::from(format!("{stem}.toml"));
                self.notice = Some(match self.save_scene(&p) {
                    Ok(()) => format!("wrote {} (isovox render {})", p.display(), p.display()),
                    Err(e) => {
                        self.error = Some(e.clone());
                        e
                    }
                });
            }
        });
        if let Some(n) = &self.notice {
            ui.weak(n);
        }
    }

    fn bottom_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_top(|ui| {
            let tf_width = (ui.available_width() * 0.55).max(200.0);
            ui.vertical(|ui| {
                ui.set_width(tf_width);
                self.tf_ui(ui);
            });
            ui.separator();
            ui.vertical(|ui| {
                egui::ScrollArea::vertical()
                    .id_salt("isovox-status")
                    .show(ui, |ui| self.status_ui(ui));
            });
        });
    }

    fn tf_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("Transfer function");
            egui::ComboBox::from_id_salt("tf-preset")
                .selected_text(self.tf.preset.as_deref().unwrap_or("(edited)"))
                .show_ui(ui, |ui| {
                    for name in isovox_core::scene::preset_names() {
                        if ui
                            .selectable_label(self.tf.preset.as_deref() == Some(*name), *name)
                            .clicked()
                        {
                            self.tf.apply_preset(name);
                        }
                    }
                });
            ui.add(egui::TextEdit::singleline(&mut self.tf_path).desired_width(110.0));
            if ui.button("Load").clicked() {
                let p = PathBuf::from(self.tf_path.trim());
                if let Err(e) = self.tf.load(&p) {
                    self.error = Some(e.to_string());
                }
            }
            if ui.button("Save").clicked() {
                let p = PathBuf::from(self.tf_path.trim());
                match self.tf.save(&p) {
                    Ok(()) => self.notice = Some(format!("wrote {}", p.display())),
                    Err(e) => self.error = Some(e.to_string()),
                }
            }
        });
        self.tf.ui(ui);
    }

    /// Errors and warnings, the full width of the view.
    fn messages_ui(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = self.error.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(Color32::from_rgb(220, 50, 50), e);
                if ui.small_button("dismiss").clicked() {
                    self.error = None;
                }
            });
        }
        for w in &self.warnings {
            ui.colored_label(Color32::from_rgb(200, 150, 0), w);
        }
    }

    fn status_ui(&mut self, ui: &mut egui::Ui) {
        ui.weak(format!(
            "adapter: {}",
            self.adapter.as_deref().unwrap_or("(starting)")
        ));
        match self.progress {
            Some((stage, f)) => {
                let what = match stage {
                    Stage::Uploading => "uploading",
                    Stage::Voxelizing => "voxelizing",
                    Stage::RayCasting => "ray-casting",
                };
                ui.add(
                    egui::ProgressBar::new(f)
                        .desired_width(180.0)
                        .text(format!("{what} {:.0}%", 100.0 * f)),
                );
            }
            None if self.done_id < self.sent_id => {
                ui.add(
                    egui::ProgressBar::new(0.0)
                        .desired_width(180.0)
                        .text("queued"),
                );
            }
            None => {
                ui.weak("idle");
            }
        }
        if let Some(s) = &self.shown {
            let f = &s.frame;
            let spline: u64 = f.stats.iter().map(|s| s[1] as u64).sum();
            let grid: u64 = f.stats.iter().map(|s| s[2] as u64).sum();
            ui.weak(format!(
                "{}x{} {}, samples/ray mean {:.1} max {}, grid {:.1}%",
                f.width,
                f.height,
                s.request.settings.method.name(),
                f.mean_samples(),
                f.max_samples(),
                100.0 * grid as f64 / (spline + grid).max(1) as f64
            ));
            if let Some([transparent, occupied]) = f.empty_bricks {
                ui.weak(format!(
                    "empty-space skipping: {transparent} of {occupied} bricks transparent"
                ));
            }
            if let Some((n, _)) = f.pre_integrated {
                ui.weak(format!("pre-integrated: {n}x{n} table"));
            }
        }
        // Frame time: text and plot (varies run to run; tests mask this rect).
        let top = ui.cursor().min;
        if let Some((last, interactive)) = self.frame_times.back() {
            let clock = match self.shown.as_ref().map(|s| s.frame.gpu_seconds) {
                Some(Some(_)) => "GPU",
                _ => "wall",
            };
            let label = ui.label(format!(
                "frame {:.3} s ({clock}){}",
                last,
                if *interactive { " (interactive)" } else { "" }
            ));
            // Where the shown frame's GPU time went.
            if let Some(p) = self.shown.as_ref().and_then(|s| s.frame.gpu_passes) {
                label.on_hover_text(p.to_string());
            }
        }
        self.frame_time_plot(ui);
        let bottom = ui.min_rect().max;
        self.timing_rect = Some(Rect::from_min_max(top, egui::pos2(bottom.x, bottom.y)));
    }

    /// The frame-time history as a small line plot (egui's painter; blue full frames, grey
    /// interactive ones), scaled to its maximum.
    fn frame_time_plot(&self, ui: &mut egui::Ui) {
        let width = ui.available_width().clamp(80.0, 260.0);
        let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 36.0), Sense::hover());
        let p = ui.painter_at(rect);
        p.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
        let max = self
            .frame_times
            .iter()
            .map(|t| t.0)
            .fold(0.0f64, f64::max)
            .max(1e-3);
        let n = FRAME_HISTORY as f32;
        let pts: Vec<(egui::Pos2, bool)> = self
            .frame_times
            .iter()
            .enumerate()
            .map(|(i, (t, inter))| {
                (
                    egui::pos2(
                        rect.min.x + rect.width() * i as f32 / (n - 1.0),
                        rect.max.y - rect.height() * (*t / max) as f32,
                    ),
                    *inter,
                )
            })
            .collect();
        for w in pts.windows(2) {
            let colour = if w[1].1 {
                Color32::GRAY
            } else {
                Color32::from_rgb(80, 140, 255)
            };
            p.line_segment([w[0].0, w[1].0], egui::Stroke::new(1.5, colour));
        }
        if let [(only, _)] = pts.as_slice() {
            p.circle_filled(*only, 2.0, Color32::from_rgb(80, 140, 255));
        }
        p.text(
            rect.right_top() + egui::vec2(-2.0, 1.0),
            egui::Align2::RIGHT_TOP,
            format!("{max:.2} s"),
            egui::FontId::proportional(10.0),
            ui.visuals().weak_text_color(),
        );
    }

    fn view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.view_rect = Some(rect);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        let bbox = self.model.model.bbox();
        let ppp = ui.ctx().pixels_per_point();
        let mut moved = false;
        let drag = response.drag_delta();
        if response.dragged() {
            let pan = response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
                || ui.input(|i| i.modifiers.shift);
            if drag != egui::Vec2::ZERO {
                if pan {
                    crate::camera::pan(
                        &mut self.camera,
                        drag.x as f64,
                        drag.y as f64,
                        rect.height() as f64,
                    );
                } else {
                    crate::camera::orbit(
                        &mut self.camera,
                        drag.x as f64 * 0.01,
                        -drag.y as f64 * 0.01,
                    );
                }
            }
            moved = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                crate::camera::zoom(&mut self.camera, (-scroll as f64 * 0.002).exp());
                moved = true;
            }
        }
        if response.hovered() && !ui.ctx().egui_wants_keyboard_input() {
            let step = 5f64.to_radians();
            let (shift, keys) = ui.input(|i| {
                (
                    i.modifiers.shift,
                    [
                        i.key_pressed(egui::Key::ArrowLeft),
                        i.key_pressed(egui::Key::ArrowRight),
                        i.key_pressed(egui::Key::ArrowUp),
                        i.key_pressed(egui::Key::ArrowDown),
                        i.key_pressed(egui::Key::Plus) || i.key_pressed(egui::Key::Equals),
                        i.key_pressed(egui::Key::Minus),
                        i.key_pressed(egui::Key::R),
                        i.key_pressed(egui::Key::F),
                    ],
                )
            });
            let dirs = [(-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0)];
            for (k, (dx, dy)) in keys.iter().zip(dirs) {
                if *k {
                    if shift {
                        crate::camera::pan(
                            &mut self.camera,
                            dx * 20.0,
                            -dy * 20.0,
                            rect.height() as f64,
                        );
                    } else {
                        crate::camera::orbit(&mut self.camera, dx * step, dy * step);
                    }
                    moved = true;
                }
            }
            if keys[4] {
                crate::camera::zoom(&mut self.camera, 0.9);
                moved = true;
            }
            if keys[5] {
                crate::camera::zoom(&mut self.camera, 1.0 / 0.9);
                moved = true;
            }
            if keys[6] {
                self.camera = self.scene.camera.clone();
            }
            if keys[7] {
                self.camera = crate::camera::fit(&self.camera, &bbox);
            }
        }
        if moved {
            crate::camera::fit_clip_planes(&mut self.camera, &bbox);
        }
        let now = ui.input(|i| i.time);
        if moved || response.dragged() {
            self.last_interaction = now;
        }
        let interactive = now - self.last_interaction < 0.25;
        if interactive {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(300));
        }
        let full = [
            ((rect.width() * ppp * self.render_scale).round() as u32).max(8),
            ((rect.height() * ppp * self.render_scale).round() as u32).max(8),
        ];
        if !interactive {
            self.last_view_size = full;
        }
        self.submit_if_changed(full, interactive);
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(30));
        if let Some(tex) = self.view_texture() {
            painter.image(
                tex.id(),
                rect,
                Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        } else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "rendering...",
                egui::FontId::proportional(16.0),
                Color32::LIGHT_GRAY,
            );
        }
    }

    fn run_script(&mut self, ctx: &egui::Context) {
        let Some(s) = &mut self.script else { return };
        if s.frames_done < s.frames {
            return;
        }
        // The frames are in; one more pass shows the last one, then the screenshot.
        if let Some(path) = s.screenshot.clone() {
            if !s.screenshot_requested {
                s.screenshot_requested = true;
                let done = s.screenshot_done.clone();
                let c = ctx.clone();
                ctx.request_screenshot(move |image| {
                    let r = write_color_image(&image, &path);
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
                    self.exit.fail(e);
                }
                Some(Ok(())) => {}
            }
        }
        if s.quit {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// A widget after its label, named by it (for accessibility and the UI tests).
fn labelled(ui: &mut egui::Ui, text: &str, widget: impl egui::Widget) -> egui::Response {
    let label = ui.label(text);
    ui.add(widget).labelled_by(label.id)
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
pub fn write_color_image(image: &egui::ColorImage, path: &std::path::Path) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let img = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| "screenshot: wrong pixel count".to_string())?;
    img.save(path)
        .map_err(|e| format!("{}: cannot write screenshot: {e}", path.display()))
}

const RECENT_KEY: &str = "isovox-recent-files";

impl eframe::App for IsovoxApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, RECENT_KEY, &self.recent);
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
