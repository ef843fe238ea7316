//! A rendered frame as the caller gets it, and its readback from the frame's buffers.

use super::params::{SegmentInfo, TRUNCATED};
use super::resources::FrameBuffers;
use crate::device::{GpuContext, GpuError};

/// A rendered frame, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA over the background, row-major, top row first.
    pub rgba: Vec<[f32; 4]>,
    /// Per pixel: samples, spline samples, grid samples, and bit 0 capped, bits 1.. the coarsest
    /// level a grid sample came from (0 none, l >= 1 grid mip l - 1).
    pub stats: Vec<[u32; 4]>,
    /// Pixels whose hits overflowed the per-pixel list, and the hits lost.
    pub overflow_pixels: u32,
    /// Hits that pass 1 could not pair (f32 near-misses and missed roots at grazing rays),
    /// summed over the image.
    pub unpaired: u32,
    /// The pixels (`x + width * y`, in order) whose pass 1 left a hit unpaired or lost hits or
    /// segments past the per-pixel lists' capacity: their colour may be wrong.
    pub suspect_pixels: Vec<u32>,
    /// Of [`Self::suspect_pixels`], those the render facade rendered again with the CPU f64
    /// twin of the direct method (`isovox_core::raycast::render_cpu_pixels`, no capacity) and
    /// replaced; 0 straight from the ray-caster.
    pub repaired_pixels: u32,
    /// Pixels where a kernel's loop ended for none of its own reasons: the driver's loop limit
    /// cut it (lavapipe, [`GpuContext::loop_iteration_limit`]). 0 unless a chunk estimate is
    /// wrong; never a silent wrong image.
    pub truncated_pixels: u32,
    /// Seconds for both passes (wall clock, per-frame set-up and readback included).
    pub seconds: f64,
    /// Seconds the passes took on the device, summed over the bands (GPU timestamps), where the
    /// adapter has `TIMESTAMP_QUERY`.
    pub gpu_seconds: Option<f64>,
    /// The same seconds by phase (they sum to `gpu_seconds`).
    pub gpu_passes: Option<PassSeconds>,
    /// Blocks whose criterion the frame decided per sample, for the grid, for the spline
    /// ([`super::BlockCriterion`]; all per sample unless the method is a hybrid in a mixed frame).
    pub block_criteria: [u32; 3],
    /// Empty-space skipping: the transparent bricks and the bricks with material, where the
    /// frame skipped (`None`: it did not, [`isovox_core::empty_space`]).
    pub empty_bricks: Option<[u32; 2]>,
    /// Pre-integration: the table's entries per axis and the seconds this frame spent building
    /// it (0 where the last frame's was reused; `None`: the frame supersampled).
    pub pre_integrated: Option<(u32, f64)>,
    /// The march ran as `march_grid_pixels`, every ray in one pass (a voxelized or thin frame
    /// without effects, `shaders/grid_march.wgsl`), not as `march_pixels`.
    pub one_pass: bool,
}

/// Where a frame's device time went, summed over the bands (GPU timestamps at the ends of the
/// phases of each submission): what a method pays for its boundary and what for its samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassSeconds {
    /// Pass 1, `intersect_pixels`: the rays' intersections with the blocks' boundary faces
    /// (0 for the voxelized method, which has no pass 1).
    pub intersections: f64,
    /// `segment_fields`: the shown field at the segments' in and out points (0 unless the march
    /// variant takes only those from the spline, `MarchVariant::boundary_points_only`).
    pub boundary_fields: f64,
    /// `march_pixels` (every chunk, with the buffer clears between chunks) or
    /// `march_grid_pixels`.
    pub march: f64,
}

impl PassSeconds {
    pub fn total(&self) -> f64 {
        self.boundary() + self.march
    }

    /// What the boundary costs: pass 1 and the field at its points.
    pub fn boundary(&self) -> f64 {
        self.intersections + self.boundary_fields
    }
}

/// "intersections 3.91 ms, boundary fields 1.68 ms, march 4.87 ms" (the CLI's and the app's).
impl std::fmt::Display for PassSeconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "intersections {:.2} ms, boundary fields {:.2} ms, march {:.2} ms",
            self.intersections * 1e3,
            self.boundary_fields * 1e3,
            self.march * 1e3
        )
    }
}

impl Frame {
    pub fn non_finite(&self) -> usize {
        self.rgba
            .iter()
            .filter(|p| p.iter().any(|c| !c.is_finite()))
            .count()
    }
    pub fn max_samples(&self) -> u32 {
        self.stats.iter().map(|s| s[0]).max().unwrap_or(0)
    }
    pub fn mean_samples(&self) -> f64 {
        self.stats.iter().map(|s| s[0] as f64).sum::<f64>() / self.stats.len().max(1) as f64
    }
    pub fn capped(&self) -> usize {
        self.stats.iter().filter(|s| s[3] & 1 != 0).count()
    }
    /// The coarsest level any grid sample came from (0: none; l >= 1: grid mip l - 1).
    pub fn max_level(&self) -> u32 {
        self.stats.iter().map(|s| s[3] >> 1).max().unwrap_or(0)
    }
}

/// A frame's per-pixel results, read back: the colours, the ray statistics and the pixel counts
/// derived from them and from pass 1's segment counts.
pub(super) struct Readback {
    pub rgba: Vec<[f32; 4]>,
    pub stats: Vec<[u32; 4]>,
    pub overflow_pixels: u32,
    pub unpaired: u32,
    pub suspect_pixels: Vec<u32>,
    pub truncated_pixels: u32,
}

/// Reads back the `pixels` pixels of a frame's colour, statistics and segment-count buffers.
pub(super) fn read_back(
    ctx: &GpuContext,
    buffers: &FrameBuffers,
    pixels: u64,
) -> Result<Readback, GpuError> {
    let bytes = (pixels * 16) as usize;
    let rgba: Vec<[f32; 4]> =
        bytemuck::cast_slice(&ctx.read_buffer(&buffers.colors, "the image")?[..bytes]).to_vec();
    let stats: Vec<[u32; 4]> =
        bytemuck::cast_slice(&ctx.read_buffer(&buffers.stats, "the ray statistics")?[..bytes])
            .to_vec();
    let info_bytes = pixels as usize * size_of::<SegmentInfo>();
    let info: Vec<SegmentInfo> = bytemuck::cast_slice(
        &ctx.read_buffer(&buffers.seg_info, "the segment counts")?[..info_bytes],
    )
    .to_vec();
    let overflow_pixels = info
        .iter()
        .filter(|i| i.overflow > 0 || i.lost & !TRUNCATED > 0)
        .count() as u32;
    let unpaired = info.iter().map(|i| i.unpaired).sum();
    let suspect_pixels = (0u32..)
        .zip(&info)
        .filter(|(_, i)| i.unpaired > 0 || i.overflow > 0 || i.lost & !TRUNCATED > 0)
        .map(|(p, _)| p)
        .collect();
    let truncated_pixels = info
        .iter()
        .zip(&stats)
        .filter(|(i, s)| (i.lost | s[3]) & TRUNCATED != 0)
        .count() as u32;
    let stats = stats
        .into_iter()
        .map(|s| [s[0], s[1], s[2], s[3] & !TRUNCATED])
        .collect();
    Ok(Readback {
        rgba,
        stats,
        overflow_pixels,
        unpaired,
        suspect_pixels,
        truncated_pixels,
    })
}
