//! The frame timer: GPU timestamps at the start of each submission and at the end of each of its
//! phases, summed into [`PassSeconds`].

use super::frame::PassSeconds;
use crate::device::{GpuContext, GpuError};

/// Timestamps a frame may write (a query set holds at most 4096): one at the start of each
/// submission and one at the end of each of its phases ([`PassSeconds`]), so 2 to 4 a submission.
const MAX_FRAME_TIMESTAMPS: u32 = 4096;

/// A phase of a submission, timed from the end of the one before (or the submission's start).
#[derive(Clone, Copy, Debug)]
pub(super) enum Phase {
    Intersections,
    BoundaryFields,
    March,
}

impl PassSeconds {
    fn add(&mut self, phase: Phase, seconds: f64) {
        match phase {
            Phase::Intersections => self.intersections += seconds,
            Phase::BoundaryFields => self.boundary_fields += seconds,
            Phase::March => self.march += seconds,
        }
    }
}

/// The timestamps of one frame, where the adapter has `TIMESTAMP_QUERY`; a frame that needs more
/// than the query set holds reports no GPU time.
pub(super) struct FrameTimer {
    queries: Option<(wgpu::QuerySet, wgpu::Buffer)>,
    /// Which phase each timestamp ends (`None`: a submission's start).
    phases: Vec<Option<Phase>>,
    /// A submission found the query set full.
    untimed: bool,
}

impl FrameTimer {
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let dev = &ctx.device;
        let queries = ctx
            .features
            .timestamps
            .then(|| {
                ctx.scoped("creating the frame timer", || {
                    let set = dev.create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some("frame timestamps"),
                        ty: wgpu::QueryType::Timestamp,
                        count: MAX_FRAME_TIMESTAMPS,
                    });
                    let resolve = dev.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("frame timestamps"),
                        size: 8 * MAX_FRAME_TIMESTAMPS as u64,
                        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                        mapped_at_creation: false,
                    });
                    (set, resolve)
                })
            })
            .transpose()?;
        Ok(Self {
            queries,
            phases: Vec::new(),
            untimed: false,
        })
    }

    /// The timestamps of a submission whose phases end in order `ends`: its start and the end of
    /// each phase, or none where the frame is untimed.
    pub fn submission(&mut self, ends: &[Phase]) -> SubmissionStamps<'_> {
        let stamps = 1 + ends.len();
        let base = (self.queries.is_some()
            && !self.untimed
            && self.phases.len() + stamps <= MAX_FRAME_TIMESTAMPS as usize)
            .then_some(self.phases.len() as u32);
        self.untimed |= self.queries.is_some() && base.is_none();
        if base.is_some() {
            self.phases.push(None);
            self.phases.extend(ends.iter().map(|&p| Some(p)));
        }
        SubmissionStamps {
            set: self.queries.as_ref().map(|(set, _)| set),
            next: base,
        }
    }

    /// The frame's seconds by phase (`None`: untimed).
    pub fn resolve(&self, ctx: &GpuContext) -> Result<Option<PassSeconds>, GpuError> {
        let Some((set, resolve)) = self.queries.as_ref().filter(|_| !self.untimed) else {
            return Ok(None);
        };
        let stamps = self.phases.len() as u32;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.resolve_query_set(set, 0..stamps, resolve, 0);
        ctx.queue.submit([enc.finish()]);
        let ticks: Vec<u64> = bytemuck::cast_slice(
            &ctx.read_buffer(resolve, "the frame timestamps")?[..8 * stamps as usize],
        )
        .to_vec();
        let period = ctx.queue.get_timestamp_period() as f64 * 1e-9;
        let mut passes = PassSeconds::default();
        let mut last = 0;
        for (&t, phase) in ticks.iter().zip(&self.phases) {
            if let Some(p) = phase {
                passes.add(*p, t.saturating_sub(last) as f64 * period);
            }
            last = t;
        }
        Ok(Some(passes))
    }
}

/// One submission's timestamps: its first pass writes the start, the last pass of each phase
/// that phase's end (the next index).
pub(super) struct SubmissionStamps<'a> {
    set: Option<&'a wgpu::QuerySet>,
    next: Option<u32>,
}

impl<'a> SubmissionStamps<'a> {
    /// The descriptor of a compute pass, the submission's `first` and/or the `last` of its phase.
    pub fn pass(&mut self, first: bool, last: bool) -> wgpu::ComputePassDescriptor<'a> {
        let begin = self.next.filter(|_| first);
        let end = self.next.filter(|_| last).map(|i| i + 1);
        if let Some(e) = end {
            self.next = Some(e);
        }
        wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: self
                .set
                .filter(|_| begin.is_some() || end.is_some())
                .map(|set| wgpu::ComputePassTimestampWrites {
                    query_set: set,
                    beginning_of_pass_write_index: begin,
                    end_of_pass_write_index: end,
                }),
        }
    }
}
