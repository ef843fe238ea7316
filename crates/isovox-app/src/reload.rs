//! Model reloads in the background: a displacement or a derived field applied reloads the
//! model through the scene's loading path (its `model.displacement`, `model.derived`), which
//! takes seconds on a large model (a displacement's exact refinement and fold check, a derived
//! field's sampled range). It runs on a thread of its own, as the time levels do, so the window
//! keeps painting; the shown model stays until the new one is read, and a load that fails keeps
//! it, with the error. A newer reload replaces one in flight (whose result is dropped).

use crate::app::IsovoxApp;
use crate::background::{Job, Outcome};
use crate::transfer::{HISTOGRAM_BINS, fitted_range, histogram};
use isovox_core::Loaded;
use isovox_core::deform::Displacement;
use isovox_core::derived::DerivedField;
use isovox_core::scene::ModelSource;

/// What a reload applies once read.
#[derive(Clone, Debug, PartialEq)]
pub enum Reload {
    /// The displacement the controls asked for (`None`: the undeformed shape).
    Displacement(Option<Displacement>),
    /// The derived field chosen (`None`: the model's own field).
    Derived(Option<DerivedField>),
}

/// A reload in flight: what it applies, the scene's new model source, and the load's outcome.
#[derive(Debug)]
pub struct ModelReload {
    what: Reload,
    source: ModelSource,
    job: Job<Loaded>,
}

impl IsovoxApp {
    /// The scene's model source once no time level is being read (one model read at a time:
    /// a level read is waited for here, and a level waits for a reload in `update_series`), for
    /// a reload to change.
    pub(crate) fn source_to_reload(&mut self) -> ModelSource {
        if let Some(level) = self.series.wait() {
            self.apply_level(level);
        }
        self.doc.scene.model.clone()
    }

    /// Reloads the model from `source` (the scene's, changed) in the background, then applies
    /// `what` ([`Self::poll_reload`]).
    pub(crate) fn start_reload(&mut self, what: Reload, source: ModelSource) {
        let resolved = source.resolved(&self.doc.scene.base_dir);
        let ctx = self.egui_ctx.clone();
        let job = Job::spawn(
            move || resolved.load().map_err(|e| e.to_string()),
            move || ctx.request_repaint(),
        );
        self.reload = Some(ModelReload { what, source, job });
    }

    /// Whether a reload is in flight.
    pub fn is_reloading(&self) -> bool {
        self.reload.is_some()
    }

    /// Applies the reload once read (blocking until then where `wait`: tests and scripts).
    pub(crate) fn poll_reload(&mut self, wait: bool) {
        let Some(result) = self.reload.as_ref().and_then(|r| r.job.poll(wait)) else {
            return;
        };
        if let Some(job) = self.reload.take() {
            self.finish_reload(job.what, job.source, result);
        }
    }

    /// Shows the model read for `what` (the scene taking `source`), or reports why it was not
    /// and keeps the shown one (with the displacement controls back to what it shows).
    fn finish_reload(&mut self, what: Reload, source: ModelSource, result: Outcome<Loaded>) {
        let loaded = match result {
            Ok(l) => l,
            Err(e) => {
                self.messages.error = Some(match what {
                    Reload::Displacement(_) => {
                        let c = &mut self.displacement;
                        c.chosen = c.applied.as_ref().map(|d| d.fields.clone());
                        if let Some(d) = &c.applied {
                            c.scale = d.scale;
                        }
                        format!("cannot apply the displacement: {e}")
                    }
                    Reload::Derived(_) => format!("cannot show that field: {e}"),
                });
                return;
            }
        };
        let doc = &mut self.doc;
        doc.scene.model = source;
        match what {
            Reload::Displacement(wanted) => self.displacement.applied = wanted,
            Reload::Derived(_) => {
                // A derived field's units differ from the field's: the range is refitted.
                doc.tf.range = fitted_range(&loaded.model);
                doc.tf.histogram = histogram(&loaded.model, doc.tf.range, HISTOGRAM_BINS);
            }
        }
        self.messages.error = None;
        self.replace_model(loaded.model, loaded.warnings);
    }
}
