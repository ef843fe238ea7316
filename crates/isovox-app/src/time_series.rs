//! An IFEM result's time levels as a series, as ParaView's time controls: the Model panel's
//! slider picks a level, play steps through them (looping), and each level is read in the
//! background, so the window keeps painting while a large result loads; a level that fails to
//! load leaves the shown one in place, with the error.
//!
//! The geometry is the same at every level, so a level changes the model's field alone: the
//! camera and the render settings stay. The transfer function's range stays too while "fix
//! colour range across levels" is on (the default): the range as it stands when a level
//! loads, which is the first level shown (or the range the user set), so that a colour means
//! the same value at every level; "fit to all levels" (ParaView's "rescale over all
//! timesteps") reads every level in the background and fixes it to the union of their ranges.
//! Off, each level refits it to its own field range.

use crate::app::IsovoxApp;
use crate::background::{Job, Outcome};
use crate::transfer::{HISTOGRAM_BINS, fitted_range, histogram};
use isovox_core::Loaded;
use isovox_core::formats::ifem;
use isovox_core::scene::{ModelSource, Scene};
use std::path::Path;

/// Milliseconds per level while playing, by default.
pub const DEFAULT_INTERVAL_MS: u32 = 500;

/// A level read in the background: its index in [`TimeSeries::levels`] and the outcome.
pub type LevelResult = (usize, Outcome<Loaded>);

/// The union of every level's field range, read in the background (`None`: no field).
pub type RangeResult = Outcome<Option<(f64, f64)>>;

/// The time levels of the open file's field and the playback state.
#[derive(Debug)]
pub struct TimeSeries {
    /// The levels of the field, ascending (fewer than two: no slider).
    pub levels: Vec<usize>,
    /// Index in `levels` of the level shown.
    pub shown: usize,
    /// Index the slider or playback asks for; read in the background while it differs.
    pub wanted: usize,
    pub playing: bool,
    pub interval_ms: u32,
    /// Keep the transfer function's range when a level loads (else refit it to the level).
    pub fix_range: bool,
    /// When playback last stepped (egui time, seconds).
    last_step: f64,
    /// The level being read.
    load: Option<(usize, Job<Loaded>)>,
    /// Every level being read for the union of their ranges.
    range_load: Option<Job<Option<(f64, f64)>>>,
}

impl Default for TimeSeries {
    fn default() -> Self {
        Self {
            levels: Vec::new(),
            shown: 0,
            wanted: 0,
            playing: false,
            interval_ms: DEFAULT_INTERVAL_MS,
            fix_range: true,
            last_step: f64::NEG_INFINITY,
            load: None,
            range_load: None,
        }
    }
}

impl TimeSeries {
    /// The series of `scene`'s model: the levels of an IFEM result's field, at the scene's
    /// level (the first where it names none); empty for any other model or an unreadable file.
    pub fn of(scene: &Scene) -> Self {
        let ModelSource::File {
            path,
            field_name,
            level,
            ..
        } = scene.resolved_model()
        else {
            return Self::default();
        };
        let levels = field_levels(&path, field_name.as_deref()).unwrap_or_default();
        let shown = level
            .and_then(|l| levels.iter().position(|x| *x == l))
            .unwrap_or(0);
        Self {
            levels,
            shown,
            wanted: shown,
            ..Self::default()
        }
    }

    /// Whether there is more than one level (the slider shows).
    pub fn is_series(&self) -> bool {
        self.levels.len() > 1
    }

    /// The level number at `index`.
    pub fn level(&self, index: usize) -> usize {
        self.levels.get(index).copied().unwrap_or(0)
    }

    pub fn is_loading(&self) -> bool {
        self.load.is_some()
    }

    /// Starts or pauses playback at egui time `now`.
    pub fn toggle_play(&mut self, now: f64) {
        self.playing = !self.playing;
        self.last_step = now;
    }

    /// Playback: asks for the next level (after the last, the first) once the interval has
    /// passed since the last step, nothing is loading and `frame_shown` (the shown level's
    /// frame is on screen, so that no level passes unseen).
    pub fn tick(&mut self, now: f64, frame_shown: bool) {
        let due = now - self.last_step >= f64::from(self.interval_ms) / 1000.0;
        if self.playing && self.is_series() && self.load.is_none() && frame_shown && due {
            self.wanted = (self.shown + 1) % self.levels.len();
            self.last_step = now;
        }
    }

    /// Starts reading the wanted level of `scene`'s model in the background where it is not
    /// the shown one and nothing is loading; `wake` is called when it is read.
    pub fn start_load(&mut self, scene: &Scene, wake: impl FnOnce() + Send + 'static) {
        if self.load.is_some() || self.wanted == self.shown || self.wanted >= self.levels.len() {
            return;
        }
        let mut source = scene.resolved_model();
        if let ModelSource::File { level, .. } = &mut source {
            *level = Some(self.level(self.wanted));
        }
        let job = Job::spawn(move || source.load().map_err(|e| e.to_string()), wake);
        self.load = Some((self.wanted, job));
    }

    /// Starts reading every level of `scene`'s model in the background for the union of their
    /// field ranges, unless it is being read; `wake` is called when it is done.
    pub fn start_range_fit(&mut self, scene: &Scene, wake: impl FnOnce() + Send + 'static) {
        if self.range_load.is_some() || !self.is_series() {
            return;
        }
        let source = scene.resolved_model();
        let levels = self.levels.clone();
        let work =
            move || (source.levels_range(&levels, None, &mut |_, _| {})).map_err(|e| e.to_string());
        self.range_load = Some(Job::spawn(work, wake));
    }

    pub fn is_fitting_range(&self) -> bool {
        self.range_load.is_some()
    }

    /// The union of the levels' ranges, once read ([`Self::start_range_fit`]); blocking where
    /// `wait` (tests and scripts).
    pub fn poll_range(&mut self, wait: bool) -> Option<RangeResult> {
        let result = self.range_load.as_ref()?.poll(wait)?;
        self.range_load = None;
        Some(result)
    }

    /// The level read, once read: `None` while reading, and for a level no longer wanted (the
    /// slider moved on; the wanted one is read next).
    pub fn poll(&mut self) -> Option<LevelResult> {
        self.finish(false)
    }

    /// [`Self::poll`], blocking until the level is read (tests and scripts).
    pub fn wait(&mut self) -> Option<LevelResult> {
        self.finish(true)
    }

    fn finish(&mut self, wait: bool) -> Option<LevelResult> {
        let (index, job) = self.load.as_ref()?;
        let (index, result) = (*index, job.poll(wait)?);
        self.load = None;
        (index == self.wanted).then_some((index, result))
    }
}

/// The levels of field `name` (or of the file's only field) where `path` is an IFEM result.
fn field_levels(path: &Path, name: Option<&str>) -> Option<Vec<usize>> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    if ext != "hdf5" && ext != "h5" {
        return None;
    }
    let name = match name {
        Some(n) => n.to_string(),
        None => {
            let fields = ifem::list_fields(path).ok()?;
            let first = fields.first()?;
            if fields.iter().any(|f| f.name != first.name) {
                return None;
            }
            first.name.clone()
        }
    };
    ifem::field_levels(path, &name).ok()
}

impl IsovoxApp {
    /// One UI pass of the series: applies a level read, steps playback, starts the next read.
    pub(crate) fn update_series(&mut self, now: f64) {
        if let Some(result) = self.series.poll() {
            self.apply_level(result);
        }
        if let Some(result) = self.series.poll_range(false) {
            self.apply_levels_range(result);
        }
        let frame_shown = self.render.is_idle()
            && self
                .view
                .shown
                .as_ref()
                .is_some_and(|s| s.request.model.generation == self.doc.model.generation);
        self.series.tick(now, frame_shown);
        // One model read at a time: a level waits for a reload (the next pass starts it).
        if !self.is_reloading() {
            let ctx = self.egui_ctx.clone();
            self.series
                .start_load(&self.doc.scene, move || ctx.request_repaint());
        }
        if self.series.playing {
            let ms = u64::from(self.series.interval_ms);
            self.egui_ctx
                .request_repaint_after(std::time::Duration::from_millis(ms));
        }
    }

    /// Shows a level read (the same geometry, its field), or reports why it was not and keeps
    /// the shown one.
    pub(crate) fn apply_level(&mut self, (index, result): LevelResult) {
        let series = &mut self.series;
        let loaded = match result {
            Ok(l) => l,
            Err(e) => {
                self.messages.error = Some(format!(
                    "cannot load level {}: {e}; still showing level {}",
                    series.level(index),
                    series.level(series.shown)
                ));
                series.wanted = series.shown;
                series.playing = false;
                return;
            }
        };
        series.shown = index;
        let doc = &mut self.doc;
        if let ModelSource::File { level, .. } = &mut doc.scene.model {
            *level = Some(series.level(index));
        }
        if !series.fix_range {
            doc.tf.range = fitted_range(&loaded.model);
        }
        doc.tf.histogram = histogram(&loaded.model, doc.tf.range, HISTOGRAM_BINS);
        self.replace_model(loaded.model, loaded.warnings);
    }

    /// Fixes the transfer function's range to the union of the levels' ranges read, or reports
    /// why it was not read.
    pub fn apply_levels_range(&mut self, result: RangeResult) {
        match result {
            Ok(Some(range)) => {
                let doc = &mut self.doc;
                doc.tf.range = range;
                doc.tf.histogram = histogram(&doc.model.model, range, HISTOGRAM_BINS);
                self.series.fix_range = true;
            }
            Ok(None) => {}
            Err(e) => {
                self.messages.error = Some(format!("cannot read the levels' ranges: {e}"));
            }
        }
    }

    /// Fits the transfer function's range to the shown model's field (the checkbox turned off).
    pub(crate) fn refit_range(&mut self) {
        let doc = &mut self.doc;
        doc.tf.range = fitted_range(&doc.model.model);
        doc.tf.histogram = histogram(&doc.model.model, doc.tf.range, HISTOGRAM_BINS);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(levels: &[usize]) -> TimeSeries {
        TimeSeries {
            levels: levels.to_vec(),
            ..TimeSeries::default()
        }
    }

    #[test]
    fn playback_steps_once_per_interval_after_the_frame_shows_and_loops() {
        let mut s = series(&[0, 5, 10]);
        s.tick(10.0, true);
        assert_eq!(s.wanted, 0, "not playing");
        s.toggle_play(10.0);
        s.tick(10.2, true);
        assert_eq!(s.wanted, 0, "before the interval");
        s.tick(10.6, false);
        assert_eq!(s.wanted, 0, "the frame is not shown yet");
        s.tick(10.6, true);
        assert_eq!((s.wanted, s.level(s.wanted)), (1, 5));
        // Level 1 shows: the next step waits for the interval again.
        s.shown = 1;
        s.tick(10.7, true);
        assert_eq!(s.wanted, 1);
        s.tick(11.2, true);
        assert_eq!(s.wanted, 2);
        s.shown = 2;
        s.tick(11.8, true);
        assert_eq!(s.wanted, 0, "loops");
        s.toggle_play(12.0);
        s.shown = 0;
        s.tick(20.0, true);
        assert_eq!(s.wanted, 0, "paused");
    }

    #[test]
    fn a_single_level_is_no_series() {
        let mut s = series(&[3]);
        assert!(!s.is_series());
        s.toggle_play(0.0);
        s.tick(10.0, true);
        assert_eq!(s.wanted, 0);
        assert!(!series(&[]).is_series() && series(&[0, 1]).is_series());
        let builtin = TimeSeries::of(&Scene::default_scene());
        assert!(builtin.levels.is_empty());
    }

    #[test]
    fn a_stale_read_is_dropped() {
        let mut s = series(&[0, 1, 2]);
        let (tx, rx) = std::sync::mpsc::channel();
        s.load = Some((1, Job::new(rx)));
        s.wanted = 2;
        tx.send(Err("x".into())).ok();
        assert!(s.poll().is_none());
        assert!(!s.is_loading());
        let (tx, rx) = std::sync::mpsc::channel();
        s.load = Some((2, Job::new(rx)));
        assert!(s.poll().is_none(), "still reading");
        tx.send(Err("y".into())).ok();
        assert!(matches!(s.poll(), Some((2, Err(e))) if e == "y"));
    }
}
