//! The voxel-grid controls: resolution, the boundary layer, the grid's memory and build time,
//! and the LOD hierarchy's levels.

use crate::app::IsovoxApp;
use crate::state::Document;
use crate::worker::GridInfo;
use isovox_core::scene::{Method, VoxelResolution};
use isovox_core::voxel::GridSpec;

pub fn ui(ui: &mut egui::Ui, doc: &mut Document, built: Option<&GridInfo>) {
    let mut dims = doc.settings.voxel_resolution.dims();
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
            doc.settings.voxel_resolution = if dims[0] == dims[1] && dims[1] == dims[2] {
                VoxelResolution::Uniform(dims[0])
            } else {
                VoxelResolution::PerAxis(dims)
            };
        }
        ui.checkbox(&mut doc.settings.boundary_layer, "boundary layer")
            .on_hover_text(
                "Thin and hybrid direct/thin: voxels just outside the model hold the \
                 field's first-order extension, so samples near the boundary have grid \
                 data instead of being skipped (thesis 5.2.1's artifacts). Off: the \
                 thesis' grid",
            );
    });
    let (bytes, levels) = voxel_memory(doc);
    ui.weak(format!(
        "grid memory {:.1} MiB (8 B/voxel, Rg32Float, {levels} level(s)){}",
        bytes as f64 / (1u64 << 20) as f64,
        if doc.settings.method.uses_voxel_grid() {
            ""
        } else {
            "; not used by this method"
        }
    ));
    if let Some(g) = built {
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
        let full = GridSpec::for_model(&doc.model.model, dims).full_mip_count();
        let mut all = doc.lod_levels.is_none();
        ui.label("LOD levels");
        if ui.checkbox(&mut all, "all").changed() {
            doc.lod_levels = if all { None } else { Some(full) };
        }
        if let Some(l) = &mut doc.lod_levels {
            ui.add(egui::DragValue::new(l).range(1..=full));
        }
    });
}

/// Memory of a grid at the document's voxel resolution: 8 bytes per voxel (Rg32Float: field
/// times validity, validity) over the mip levels the method needs.
fn voxel_memory(doc: &Document) -> (u64, u32) {
    let spec = GridSpec::for_model(&doc.model.model, doc.settings.voxel_resolution.dims());
    let full = spec.full_mip_count();
    let levels = match doc.settings.method {
        Method::LodHierarchy => doc.lod_levels.unwrap_or(full).clamp(1, full),
        _ => 1,
    };
    let mut bytes = 0u64;
    for l in 0..levels {
        let d = spec.res.map(|n| ((n >> l).max(1)) as u64);
        bytes += 8 * d[0] * d[1] * d[2];
    }
    (bytes, levels)
}

impl IsovoxApp {
    /// Memory of a grid at the current voxel resolution and the mip levels the method needs:
    /// (bytes, levels).
    pub fn voxel_memory(&self) -> (u64, u32) {
        voxel_memory(&self.doc)
    }
}
