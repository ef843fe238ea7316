//! The dE view's reference image: the CPU f64 renderer with the reference settings, exactly as
//! the CLI's `methods` command makes it (`MarchSettings::reference` at half the step, the
//! reference intersection options), computed on demand in the background.
//!
//! Why not `render_cpu` itself: it has no progress report and cannot be stopped, and a reference
//! takes tens of seconds on two cores. This runs the same per-pixel function
//! ([`render_pixel`], with the default patch set, rows dealt round-robin to the threads as
//! `render_cpu` does), counting finished rows and checking a cancel flag between rows.

use isovox_core::Model;
use isovox_core::intersect::{IntersectOptions, PatchSet};
use isovox_core::raycast::{MarchSettings, View, render_pixel};
use isovox_core::scene::{Camera, RenderSettings, TransferFunction};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// What a reference depends on (a frame is comparable only if its request matches).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceKey {
    pub model_generation: u64,
    pub camera: Camera,
    pub settings: RenderSettings,
    pub tf: TransferFunction,
    pub background: [f32; 4],
    pub size: [u32; 2],
}

/// A reference render in flight.
#[derive(Debug)]
pub struct ReferenceJob {
    pub key: ReferenceKey,
    rows_done: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    result: std::sync::mpsc::Receiver<isovox_eval::RgbaImage>,
    pub started: std::time::Instant,
}

impl ReferenceJob {
    /// Starts the reference for `key` on `model` in a background thread; `wake` is called when
    /// rows finish (the UI's `request_repaint`).
    pub fn start(
        model: Arc<crate::worker::SharedModel>,
        key: ReferenceKey,
        wake: impl Fn() + Send + Sync + 'static,
    ) -> Self {
        let rows_done = Arc::new(AtomicUsize::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        let (k, rd, c) = (key.clone(), rows_done.clone(), cancel.clone());
        std::thread::spawn(move || {
            if let Some(img) = render_reference(&model.model, &k, &rd, &c, &wake) {
                let _ = tx.send(img);
                wake();
            }
        });
        Self {
            key,
            rows_done,
            cancel,
            result: rx,
            started: std::time::Instant::now(),
        }
    }

    /// Finished fraction in [0, 1].
    pub fn fraction(&self) -> f32 {
        self.rows_done.load(Ordering::Relaxed) as f32 / self.key.size[1].max(1) as f32
    }

    /// The image, once done.
    pub fn try_take(&self) -> Option<isovox_eval::RgbaImage> {
        self.result.try_recv().ok()
    }

    /// Blocks until done (tests).
    pub fn wait(&self) -> Option<isovox_eval::RgbaImage> {
        self.result.recv().ok()
    }
}

impl Drop for ReferenceJob {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// The reference image for `key`, or `None` if cancelled.
pub fn render_reference(
    model: &Model,
    key: &ReferenceKey,
    rows_done: &AtomicUsize,
    cancel: &AtomicBool,
    wake: &(dyn Fn() + Sync),
) -> Option<isovox_eval::RgbaImage> {
    let size_m = model.size();
    let set = MarchSettings::reference(&key.settings, size_m, 0.5 * key.settings.step);
    let iopts = IntersectOptions::reference(size_m);
    let [w, h] = key.size;
    let view = View::with_size(&key.camera, w, h);
    let patches = PatchSet::new(model, &Default::default());
    let starts = isovox_core::intersect::start_points(model, view.eye);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut rgba = vec![[0.0f32; 4]; (w * h) as usize];
    // Rows dealt round-robin to the threads, as render_cpu does.
    type Row<'a> = (usize, &'a mut [[f32; 4]]);
    let mut buckets: Vec<Vec<Row>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, row) in rgba.chunks_mut(w as usize).enumerate() {
        buckets[i % threads].push((i, row));
    }
    std::thread::scope(|s| {
        for bucket in buckets {
            let (patches, view, set, iopts, starts) = (&patches, &view, &set, &iopts, &starts);
            s.spawn(move || {
                let mut scratch = (Vec::new(), Vec::new());
                for (py, row) in bucket {
                    if cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    for (px, out) in row.iter_mut().enumerate() {
                        *out = render_pixel(
                            model,
                            patches,
                            &key.tf,
                            view,
                            px as u32,
                            py as u32,
                            set,
                            iopts,
                            key.background,
                            starts,
                            None,
                            None,
                            &mut scratch,
                        )
                        .0;
                    }
                    rows_done.fetch_add(1, Ordering::Relaxed);
                    wake();
                }
            });
        }
    });
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    Some(isovox_eval::RgbaImage {
        width: w,
        height: h,
        data: rgba,
    })
}
