//! The render worker: one long-lived thread that owns its own GPU device, the model on the GPU,
//! the ray-casting pipelines and the voxel-grid cache, and turns "render this" requests into
//! frames.
//!
//! Why a thread of its own: on lavapipe one 256x192 frame takes 0.3-2 s and a voxelization
//! longer; the UI thread must keep painting (progress bars, camera drags) meanwhile. Why newest
//! wins: while the user drags the camera, requests arrive faster than frames; only the latest
//! one matters, so stale ones are dropped unrendered. The long-lived state (device, pipelines,
//! grid: the render facade, [`Renderer`]) lives here; the per-frame data (the [`Frame`]) is sent
//! back and owned by the UI, like re_renderer keeps per-frame data apart from its pipelines.

use isovox_core::Model;
use isovox_core::intersect::IntersectOptions;
use isovox_core::raycast::View;
use isovox_core::scene::{Camera, RenderSettings, TransferFunction};
use isovox_core::voxel::GridSpec;
use isovox_gpu::raycast::Frame;
use isovox_gpu::{GpuContext, GpuError, GridRequest, RenderParams, Renderer};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};

/// The voxel grid a frame sampled (for the UI's memory and time read-out).
pub use isovox_gpu::GridInfo;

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

/// The render facade for the model it was made for.
struct Uploaded {
    generation: u64,
    renderer: Renderer,
}

fn worker_main(requests: &Receiver<RenderRequest>, events: &Sender<WorkerEvent>, wake: &dyn Fn()) {
    let send = |e: WorkerEvent| {
        let _ = events.send(e);
        wake();
    };
    let mut ctx: Option<GpuContext> = None;
    let mut uploaded: Option<Uploaded> = None;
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
        match render_request(ctx, &mut uploaded, &request, &send) {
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

/// The frame parameters of a request. The hierarchy gets the levels the request asks for, all
/// the grid has where it asks for none (the LOD panel's "all").
pub fn render_params(request: &RenderRequest) -> RenderParams {
    let model = &request.model.model;
    let settings = &request.settings.resolved();
    let size_m = model.size();
    let [w, h] = request.size;
    let resolution = settings.voxel_resolution.dims();
    let full = GridSpec::for_model(model, resolution).full_mip_count();
    RenderParams {
        view: View::with_size(&request.camera, w, h),
        method: settings.method,
        march: RenderParams::march_settings(settings, size_m),
        intersect: IntersectOptions::reference(size_m),
        transfer_function: request.tf.clone(),
        background: request.background,
        grid: GridRequest {
            resolution,
            boundary_layer: settings.boundary_layer,
            lod_levels: Some(request.lod_levels.unwrap_or(full)),
        },
    }
}

/// Renders `request` through the facade, making a new one when the model changed (its grids go
/// with it).
fn render_request(
    ctx: &GpuContext,
    uploaded: &mut Option<Uploaded>,
    request: &RenderRequest,
    send: &dyn Fn(WorkerEvent),
) -> Result<(Frame, Option<GridInfo>), GpuError> {
    let id = request.id;
    let generation = request.model.generation;
    let progress = |stage: Stage, fraction: f32| {
        send(WorkerEvent::Progress {
            id,
            stage,
            fraction,
        })
    };
    let up = match uploaded.take() {
        Some(u) if u.generation == generation => uploaded.insert(u),
        _ => {
            progress(Stage::Uploading, 0.0);
            let model = Arc::new(request.model.model.clone());
            uploaded.insert(Uploaded {
                generation,
                renderer: Renderer::new(ctx, model)?,
            })
        }
    };
    let rendered = up
        .renderer
        .render_with_progress(&render_params(request), &mut |stage, f| {
            let stage = match stage {
                isovox_gpu::Stage::Voxelizing => Stage::Voxelizing,
                isovox_gpu::Stage::RayCasting => Stage::RayCasting,
            };
            progress(stage, f)
        })?;
    Ok((rendered.frame, rendered.grid))
}
