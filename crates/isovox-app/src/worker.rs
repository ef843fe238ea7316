//! The render worker: one long-lived thread that owns its own GPU device, the model on the GPU,
//! the ray-casting pipelines and the voxel-grid cache, and turns "render this" requests into
//! frames.
//!
//! Why a thread of its own: on lavapipe one 256x192 frame takes 0.3-2 s and a voxelization
//! longer; the UI thread must keep painting (progress bars, camera drags) meanwhile. Why newest
//! wins: while the user drags the camera, requests arrive faster than frames; only the latest
//! one matters, so stale ones are dropped unrendered. The long-lived state (device, pipelines,
//! grid) lives here; the per-frame data (the [`Frame`]) is sent back and owned by the UI, like
//! re_renderer keeps per-frame data apart from its pipelines.

use isovox_core::Model;
use isovox_core::intersect::{IntersectOptions, PatchSet};
use isovox_core::raycast::{MarchSettings, View};
use isovox_core::scene::{Camera, Method, RenderSettings, TransferFunction};
use isovox_core::voxel::GridSpec;
use isovox_gpu::raycast::{Frame, GridMethod, Raycaster, f32_settings};
use isovox_gpu::voxelize::{GridCache, VoxelSource, Voxelizer};
use isovox_gpu::{GpuContext, GpuError, GpuModel};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};

/// A model with the number that tells models apart (a new load gets a new generation), so the
/// worker re-uploads only when the model changed.
#[derive(Debug)]
pub struct SharedModel {
    pub generation: u64,
    pub model: Model,
}

/// Everything one frame depends on.
#[derive(Clone, Debug)]
pub struct RenderRequest {
    /// Increasing per request; the reply carries it.
    pub id: u64,
    pub model: Arc<SharedModel>,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Mip levels the LOD hierarchy may use (`None`: all the grid has).
    pub lod_levels: Option<u32>,
    pub tf: TransferFunction,
    pub background: [f32; 4],
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// A reduced-resolution frame while the camera moves.
    pub interactive: bool,
}

/// The phase a progress report is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Uploading,
    Voxelizing,
    RayCasting,
}

/// A voxel grid the worker built (for the UI's memory and time read-out).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridInfo {
    pub res: [u32; 3],
    pub levels: u32,
    pub bytes: u64,
    pub seconds: f64,
}

/// What the worker reports back.
#[derive(Debug)]
pub enum WorkerEvent {
    /// The adapter, once the device is up.
    Adapter(String),
    Progress {
        id: u64,
        stage: Stage,
        fraction: f32,
    },
    /// A finished frame for request `id`.
    Frame {
        id: u64,
        request: Box<RenderRequest>,
        frame: Arc<Frame>,
        grid: Option<GridInfo>,
    },
    /// Request `id` failed (the message names what went wrong).
    Failed { id: u64, message: String },
}

/// The UI's end of the worker: send requests, receive events.
#[derive(Debug)]
pub struct RenderWorker {
    requests: Sender<RenderRequest>,
    pub events: Receiver<WorkerEvent>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RenderWorker {
    /// Starts the thread; `wake` is called after every event (the UI's `request_repaint`).
    pub fn spawn(wake: impl Fn() + Send + 'static) -> std::io::Result<Self> {
        let (req_tx, req_rx) = std::sync::mpsc::channel::<RenderRequest>();
        let (ev_tx, ev_rx) = std::sync::mpsc::channel::<WorkerEvent>();
        let thread = std::thread::Builder::new()
            .name("isovox-render".into())
            .spawn(move || worker_main(&req_rx, &ev_tx, &wake))?;
        Ok(Self {
            requests: req_tx,
            events: ev_rx,
            thread: Some(thread),
        })
    }

    /// Queues a request (the worker drops it if a newer one arrives before it starts).
    /// Returns false if the worker has stopped.
    pub fn submit(&self, request: RenderRequest) -> bool {
        self.requests.send(request).is_ok()
    }
}

impl Drop for RenderWorker {
    fn drop(&mut self) {
        // Closing the request channel ends the loop; the replacement channel is never used.
        let (dummy, _) = std::sync::mpsc::channel();
        drop(std::mem::replace(&mut self.requests, dummy));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The model on the GPU with its pipelines.
struct Uploaded {
    generation: u64,
    gpu_model: GpuModel,
    raycaster: Raycaster,
    voxelizer: Voxelizer,
}

fn worker_main(requests: &Receiver<RenderRequest>, events: &Sender<WorkerEvent>, wake: &dyn Fn()) {
    let send = |e: WorkerEvent| {
        let _ = events.send(e);
        wake();
    };
    let mut ctx: Option<GpuContext> = None;
    let mut uploaded: Option<Uploaded> = None;
    let mut cache = GridCache::default();
    let mut cached_levels: Option<u32> = None;
    while let Ok(mut request) = requests.recv() {
        // Newest wins: skip everything queued behind it.
        while let Ok(newer) = requests.try_recv() {
            request = newer;
        }
        let id = request.id;
        if ctx.is_none() {
            match GpuContext::headless() {
                Ok(c) => {
                    send(WorkerEvent::Adapter(c.describe()));
                    ctx = Some(c);
                }
                Err(e) => {
                    send(WorkerEvent::Failed {
                        id,
                        message: format!("no GPU device for rendering: {e}"),
                    });
                    continue;
                }
            }
        }
        let Some(ctx) = ctx.as_ref() else { continue };
        let result = render_request(
            ctx,
            &mut uploaded,
            &mut cache,
            &mut cached_levels,
            &request,
            &send,
        );
        match result {
            Ok((frame, grid)) => send(WorkerEvent::Frame {
                id,
                request: Box::new(request),
                frame: Arc::new(frame),
                grid,
            }),
            Err(e) => send(WorkerEvent::Failed {
                id,
                message: e.to_string(),
            }),
        }
    }
}

/// The march settings of a method, as the CLI's `render` chooses them.
pub fn march_settings(settings: &RenderSettings, model_size: f64) -> MarchSettings {
    match settings.method {
        Method::Reference => MarchSettings::reference(settings, model_size, 0.5 * settings.step),
        _ => MarchSettings {
            step: settings.step,
            ..MarchSettings::direct(settings, model_size)
        },
    }
}

fn render_request(
    ctx: &GpuContext,
    uploaded: &mut Option<Uploaded>,
    cache: &mut GridCache,
    cached_levels: &mut Option<u32>,
    request: &RenderRequest,
    send: &dyn Fn(WorkerEvent),
) -> Result<(Frame, Option<GridInfo>), GpuError> {
    let id = request.id;
    let model = &request.model.model;
    if uploaded
        .as_ref()
        .is_none_or(|u| u.generation != request.model.generation)
    {
        *uploaded = None;
        cache.clear();
        // On a CPU adapter (lavapipe) the f64 CPU twin of the voxelizer is the faster one.
        cache.source = VoxelSource::auto(ctx, Arc::new(model.clone()));
        send(WorkerEvent::Progress {
            id,
            stage: Stage::Uploading,
            fraction: 0.0,
        });
        let patches = PatchSet::new(model, &Default::default());
        let gpu_model = GpuModel::upload_with_faces(ctx, model, &patches)?;
        let raycaster = Raycaster::new(ctx, &gpu_model)?;
        let voxelizer = Voxelizer::new(ctx, &gpu_model)?;
        *uploaded = Some(Uploaded {
            generation: request.model.generation,
            gpu_model,
            raycaster,
            voxelizer,
        });
    }
    let Some(up) = uploaded.as_ref() else {
        return Err(GpuError::Internal {
            what: "the render worker".into(),
            message: "model not uploaded".into(),
        });
    };
    let size_m = model.size();
    let set = march_settings(&request.settings, size_m);
    let iopts = IntersectOptions::reference(size_m);
    let (set_gpu, iopts_gpu) = f32_settings(&set, &iopts, size_m);
    let [w, h] = request.size;
    let view = View::with_size(&request.camera, w, h);
    let progress = |stage: Stage| {
        move |fraction: f32| {
            send(WorkerEvent::Progress {
                id,
                stage,
                fraction,
            })
        }
    };
    let spec = GridSpec::for_model(model, request.settings.voxel_resolution.dims());
    // No grid where the criterion can never hold for this camera: such a hybrid (or hierarchy)
    // is the direct method, image for image (`GridMethod::plan`), so it needs no voxelization.
    let grid_method = GridMethod::of(request.settings.method).filter(|m| {
        up.gpu_model
            .faces
            .as_ref()
            .is_none_or(|f| m.plan(f.radius_bounds(&view), &spec).0.is_some())
    });
    match grid_method {
        None => {
            let frame = up.raycaster.render_with_progress(
                ctx,
                &up.gpu_model,
                &view,
                &set_gpu,
                &iopts_gpu,
                &request.tf,
                request.background,
                &mut progress(Stage::RayCasting),
            )?;
            Ok((frame, None))
        }
        Some(method) => {
            let full = spec.full_mip_count();
            let levels = match method {
                GridMethod::LodHierarchy => request.lod_levels.unwrap_or(full).clamp(1, full),
                _ => 1,
            };
            // The hierarchy samples every level the grid has: a different level count is a
            // different grid. The other methods take any grid (they read level 0).
            if method == GridMethod::LodHierarchy && *cached_levels != Some(levels) {
                cache.clear();
            }
            let grid = cache.get(
                ctx,
                &up.gpu_model,
                &up.voxelizer,
                &method.grid_spec(&spec, request.settings.boundary_layer),
                levels,
                &mut progress(Stage::Voxelizing),
            )?;
            *cached_levels = Some(grid.levels);
            let info = GridInfo {
                res: spec.res,
                levels: grid.levels,
                bytes: grid.bytes,
                seconds: grid.seconds,
            };
            let frame = up.raycaster.render_grid(
                ctx,
                &up.gpu_model,
                grid,
                method,
                &view,
                &set_gpu,
                &iopts_gpu,
                &request.tf,
                request.background,
                &mut progress(Stage::RayCasting),
            )?;
            Ok((frame, Some(info)))
        }
    }
}
