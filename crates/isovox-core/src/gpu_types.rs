//! Plain-old-data layouts shared with WGSL, and the packing of a [`Model`] into them.
//!
//! These live in the CPU crate (no wgpu) so that packing is testable anywhere and the CPU
//! reference can read exactly what the GPU reads. Every struct is declared with [`gpu_struct!`]:
//! `#[repr(C)]`, `Pod`, laid out by WGSL's rules, and listing its members' offsets, which
//! `crates/isovox-gpu/tests/layouts.rs` compares with naga's layout of the struct of the same name
//! in the composed shaders (`shaders/model.wgsl`, `shaders/faces.wgsl`).
//!
//! Coordinates are rebased: the GPU sees `x - origin` with `origin` the model's bounding-box
//! centre, so f32 keeps its precision for models far from the origin (real files sit at
//! (41.7, -91.1, 4.5)) and at any scale.

use crate::bezier::BezierVolume;
use crate::model::Model;
use crate::volume::SplineVolume;
use glam::DVec3;

/// The layout of a struct shared with WGSL: its WGSL name, its size and its members' names and
/// byte offsets in order (explicit padding, members named `_...`, left out).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuLayout {
    pub wgsl_name: &'static str,
    pub size: usize,
    pub members: Vec<(&'static str, usize)>,
}

/// A struct shared with WGSL: `#[repr(C)]`, `Pod`, its layout as a [`GpuLayout`] from
/// `layout()`. `pub struct Name as "WgslName" { ... }`; members named `_...` are padding.
#[macro_export]
macro_rules! gpu_struct {
    (
        $(#[$m:meta])*
        $vis:vis struct $name:ident as $wgsl:literal {
            $($(#[$fm:meta])* $fvis:vis $field:ident : $ty:ty),* $(,)?
        }
    ) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, ::bytemuck::Pod, ::bytemuck::Zeroable)]
        $vis struct $name {
            $($(#[$fm])* $fvis $field: $ty),*
        }

        impl $name {
            /// This struct's layout, for the test that compares it with the WGSL struct.
            #[doc(hidden)]
            #[allow(dead_code)]
            pub fn layout() -> $crate::gpu_types::GpuLayout {
                $crate::gpu_types::GpuLayout {
                    wgsl_name: $wgsl,
                    size: ::std::mem::size_of::<$name>(),
                    members: [$((stringify!($field), ::std::mem::offset_of!($name, $field))),*]
                        .into_iter()
                        .filter(|(n, _)| !n.starts_with('_'))
                        .collect(),
                }
            }
        }
    };
}

/// The layouts of this module's structs shared with WGSL.
pub fn shared_layouts() -> Vec<GpuLayout> {
    vec![
        GpuSpline::layout(),
        GpuBlock::layout(),
        GpuModelInfo::layout(),
        GpuElement::layout(),
        GpuPatch::layout(),
    ]
}

crate::gpu_struct! {
    /// One tensor-product spline in Bezier form ([`crate::bezier::BezierVolume`], elevated to its
    /// role's orders: [`PackedModel::geometry_order`], [`PackedModel::field_order`]). WGSL
    /// `SplineDesc`.
    pub struct GpuSpline as "SplineDesc" {
        /// Bezier elements per direction; `[3]` = components (0 = absent).
        pub n: [u32; 4],
        /// The spline's own order per direction (before elevation); `[3]` = 1 if rational.
        pub order: [u32; 4],
        /// Offsets of the breakpoints per direction in the knot buffer (`n[d] + 1` each); `[3]` =
        /// the element `(0, 0, 0)`'s first control value.
        pub offs: [u32; 4],
    }
}

crate::gpu_struct! {
    /// One block. WGSL `Block`.
    pub struct GpuBlock as "Block" {
        pub geometry: GpuSpline,
        /// [`crate::model::Block::field_spline`]: the scalar field, or the vector field whose
        /// magnitude the model shows (`n[3]` its dim; 0 for none).
        pub field: GpuSpline,
        pub bbox_min: [f32; 4],
        pub bbox_max: [f32; 4],
        /// `[0..6]` per face ([`crate::Face`] order) the face across its interface
        /// ([`GpuBlock::across_code`]) or [`NO_NEIGHBOUR`]; `[6]` the block's conforming component
        /// ([`crate::topology::Topology::component`]); `[7]` unused.
        pub topology: [u32; 8],
    }
}

/// [`GpuBlock::topology`] of a face that is no interface.
pub const NO_NEIGHBOUR: u32 = u32::MAX;

impl GpuBlock {
    /// The code of the face across an interface: `block << 6 | face << 3 | map` (the
    /// [`crate::topology::FaceMap::code`] from this side's unit face parameter to the other's).
    pub fn across_code(other: crate::topology::FaceRef, map: crate::topology::FaceMap) -> u32 {
        other.block << 6 | (other.face as u32) << 3 | map.code()
    }

    /// [`GpuBlock::topology`] of `block` under `topology`.
    pub fn topology_of(topology: &crate::topology::Topology, block: u32) -> [u32; 8] {
        let mut t = [NO_NEIGHBOUR; 8];
        for f in crate::Face::ALL {
            if let Some((other, map)) = topology.neighbour(block, f) {
                t[f as usize] = Self::across_code(other, map);
            }
        }
        t[6] = topology.component[block as usize];
        t[7] = 0;
        t
    }
}

crate::gpu_struct! {
    /// Model-wide values. WGSL `ModelInfo` (a uniform: 16-byte multiples).
    pub struct GpuModelInfo as "ModelInfo" {
        /// `[0]` blocks, `[1]` elements.
        pub counts: [u32; 4],
        /// `[0]` model size (diagonal), `[1..3]` field range.
        pub scale: [f32; 4],
    }
}

crate::gpu_struct! {
    /// A Bezier element's bound. WGSL `Element`.
    pub struct GpuElement as "Element" {
        /// xyz = min corner; w = block index as `f32::from_bits`.
        pub bbox_min: [f32; 4],
        pub bbox_max: [f32; 4],
        /// xyz = centre of the element's parameter box.
        pub centre: [f32; 4],
    }
}

/// A model packed for upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackedModel {
    pub info: GpuModelInfo,
    pub blocks: Vec<GpuBlock>,
    /// The breakpoints of every spline, per direction.
    pub knots: Vec<f32>,
    /// Homogeneous Bezier control values of every element: `(w x, w y, w z, w)` or
    /// `(w f, 0, 0, w)`, in [`crate::bezier::BezierVolume::hom`]'s order.
    pub coefs: Vec<[f32; 4]>,
    /// The orders per direction every geometry map is elevated to: the largest of the blocks'
    /// (the WGSL overrides `GEOMETRY_ORDER_U/V/W`).
    pub geometry_order: [u32; 3],
    /// The same for the fields (`FIELD_ORDER_U/V/W`; 1 where no block has a field).
    pub field_order: [u32; 3],
    pub elements: Vec<GpuElement>,
    /// World position of the GPU's coordinate origin.
    pub origin: DVec3,
    /// The derived field the model shows (the WGSL override `DERIVED`:
    /// [`crate::derived::DerivedField::kernel_id`], 0 for the field itself).
    pub derived: u32,
}

impl PackedModel {
    /// The model with every block its own component and no interfaces (what needs no pass 1).
    pub fn new(model: &Model) -> Self {
        Self::with_topology(model, &crate::topology::Topology::per_block(model))
    }

    /// The model with its interfaces and components in [`GpuBlock::topology`].
    pub fn with_topology(model: &Model, topology: &crate::topology::Topology) -> Self {
        let bbox = model.bbox();
        let origin = if bbox.is_empty() {
            DVec3::ZERO
        } else {
            bbox.center()
        };
        let (geometry_order, field_order) = Self::role_orders(model);
        let shown = model.derived.map(|d| d.field);
        let mut p = PackedModel {
            origin,
            geometry_order,
            field_order,
            derived: model.derived.map_or(0, |d| d.field.kernel_id()),
            ..Default::default()
        };
        for b in &model.blocks {
            let geometry = p.push_spline(&b.geometry, origin, p.geometry_order);
            let field = b
                .field_spline(shown)
                .map(|f| p.push_spline(f, DVec3::ZERO, p.field_order))
                .unwrap_or_default();
            let bb = b.geometry.bbox();
            let (lo, hi) = (bb.min - origin, bb.max - origin);
            p.blocks.push(GpuBlock {
                geometry,
                field,
                bbox_min: [lo.x as f32, lo.y as f32, lo.z as f32, 0.0],
                bbox_max: [hi.x as f32, hi.y as f32, hi.z as f32, 0.0],
                topology: GpuBlock::topology_of(topology, p.blocks.len() as u32),
            });
        }
        for (bi, b) in model.blocks.iter().enumerate() {
            for e in b.geometry.elements() {
                let (lo, hi) = (e.bbox.min - origin, e.bbox.max - origin);
                let c = e.param.map(|(a, b)| 0.5 * (a + b));
                p.elements.push(GpuElement {
                    bbox_min: [
                        lo.x as f32,
                        lo.y as f32,
                        lo.z as f32,
                        f32::from_bits(bi as u32),
                    ],
                    bbox_max: [hi.x as f32, hi.y as f32, hi.z as f32, 0.0],
                    centre: [c[0] as f32, c[1] as f32, c[2] as f32, 0.0],
                });
            }
        }
        let range = model.field_range().unwrap_or((0.0, 1.0));
        p.info = GpuModelInfo {
            counts: [model.blocks.len() as u32, p.elements.len() as u32, 0, 0],
            scale: [model.size() as f32, range.0 as f32, range.1 as f32, 0.0],
        };
        p
    }

    /// The orders per direction the geometry maps and the fields are elevated to: the largest
    /// of the blocks' (at least 1).
    pub fn role_orders(model: &Model) -> ([u32; 3], [u32; 3]) {
        let role = |of: &dyn Fn(&crate::model::Block) -> Option<&SplineVolume>| {
            let mut o = [1u32; 3];
            for v in model.blocks.iter().filter_map(of) {
                for (od, vd) in o.iter_mut().zip(v.orders()) {
                    *od = (*od).max(vd as u32);
                }
            }
            o
        };
        let shown = model.derived.map(|d| d.field);
        (
            role(&|b| Some(&b.geometry)),
            role(&|b| b.field_spline(shown)),
        )
    }

    /// The number of Bezier control values [`PackedModel::new`] would pack for `model` (every
    /// element of every spline at its role's orders), computed without packing: the check of
    /// the device's buffer limit comes before the allocation.
    pub fn bezier_values(model: &Model) -> u64 {
        let (g, f) = Self::role_orders(model);
        let shown = model.derived.map(|d| d.field);
        let per = |o: [u32; 3]| o.iter().map(|&x| x as u64).product::<u64>();
        let elements = |v: &SplineVolume| v.element_count() as u64;
        model
            .blocks
            .iter()
            .map(|b| {
                elements(&b.geometry) * per(g)
                    + b.field_spline(shown).map_or(0, |v| elements(v) * per(f))
            })
            .sum()
    }

    /// The control values as the rows of an `Rgba32Uint` texture [`COEF_TEXELS_WIDTH`] wide (the
    /// bits of every f32 as they are), the last row padded with zeros: WGSL `coef`
    /// (`shaders/model.wgsl`). A texture, not a storage buffer: on lavapipe a texel fetch
    /// gathers the eight lanes of a SIMD group at once, where a storage read loads them one by
    /// one, and an evaluation's time is its reads.
    pub fn coef_texels(&self) -> Vec<[u32; 4]> {
        let mut t: Vec<[u32; 4]> = self.coefs.iter().map(|c| c.map(f32::to_bits)).collect();
        let rows = Self::coef_rows(t.len() as u64) as usize;
        t.resize(rows * COEF_TEXELS_WIDTH, [0; 4]);
        t
    }

    /// Rows of [`PackedModel::coef_texels`] for `values` control values (at least 1).
    pub fn coef_rows(values: u64) -> u64 {
        values.div_ceil(COEF_TEXELS_WIDTH as u64).max(1)
    }

    /// Appends `v` in Bezier form, elevated to `order`, rebased by `origin` (geometry maps).
    fn push_spline(&mut self, v: &SplineVolume, origin: DVec3, order: [u32; 3]) -> GpuSpline {
        // The volume's own cached form where it has one (the CPU evaluates the same), extracted
        // here only past the CPU's cache limit.
        let order = order.map(|o| o as usize);
        let bez = match v.bezier() {
            Some(b) => b.elevated(order),
            None => BezierVolume::new(v).elevated(order),
        };
        let mut offs = [0u32; 4];
        for (d, br) in bez.breaks.iter().enumerate() {
            offs[d] = self.knots.len() as u32;
            self.knots.extend(br.iter().map(|&k| k as f32));
        }
        offs[3] = self.coefs.len() as u32;
        let o = [origin.x, origin.y, origin.z];
        let rebase = bez.dim == 3;
        for h in &bez.hom {
            let mut g = [0.0f32; 4];
            for d in 0..bez.dim {
                g[d] = (h[d] - if rebase { o[d] * h[3] } else { 0.0 }) as f32;
            }
            g[3] = h[3] as f32;
            self.coefs.push(g);
        }
        let n = bez.elements();
        let ord = v.orders();
        GpuSpline {
            n: [n[0] as u32, n[1] as u32, n[2] as u32, bez.dim as u32],
            order: [
                ord[0] as u32,
                ord[1] as u32,
                ord[2] as u32,
                v.is_rational() as u32,
            ],
            offs,
        }
    }

    /// Bytes the model takes on the GPU.
    pub fn bytes(&self) -> usize {
        size_of::<GpuModelInfo>()
            + self.blocks.len() * size_of::<GpuBlock>()
            + self.knots.len() * 4
            + self.coefs.len() * 16
            + self.elements.len() * size_of::<GpuElement>()
    }
}

crate::gpu_struct! {
    /// A face sub-patch. WGSL `Patch` (`shaders/faces.wgsl`).
    pub struct GpuPatch as "Patch" {
        /// xyz = box lo; w = the face's parameter extent along s (the dedup scale).
        pub bbox_min: [f32; 4],
        /// xyz = box hi; w = the face's parameter extent along t.
        pub bbox_max: [f32; 4],
        /// `[s lo, t lo, s hi, t hi]`.
        pub st: [f32; 4],
        /// `[face id, block, face 0..5, bit 0: s box closed at the face's upper end, bit 1: t]`.
        pub info: [u32; 4],
        /// xyz = unit normal at the centre; w = sin(cone + margin) of `near_tangent`, or 2 when the
        /// cone is so wide that every ray counts as nearly tangent.
        pub normal: [f32; 4],
        /// The oriented box ([`crate::intersect::OrientedBox`]; its axis 2 is `normal.xyz`, axis 1
        /// their cross product): xyz = centre (model-local), w = lo along axis 0.
        pub obb_centre: [f32; 4],
        /// xyz = axis 0, w = hi along axis 0.
        pub obb_axis: [f32; 4],
        /// lo and hi along axis 1, lo and hi along axis 2.
        pub obb_extent: [f32; 4],
        /// The element's `[s lo, t lo, s hi, t hi]` (the patch's control points are the element's).
        pub element: [f32; 4],
    }
}

/// The boundary sub-patches, packed for upload (model-local coordinates): per patch its bounds
/// and the rational Bezier control points of its element, elevated to one order (`order`, the WGSL override
/// `PATCH_ORDER`) so that the GPU's Newton evaluates every patch with the same straight-line code.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackedFaces {
    pub patches: Vec<GpuPatch>,
    /// `order^2` homogeneous control points `(w x, w y, w z, w)` per patch, in patch order, `s`
    /// fastest.
    pub coefs: Vec<[f32; 4]>,
    /// Control points per direction of every packed patch (the largest face order, at least 2).
    pub order: u32,
}

impl PackedFaces {
    /// Packs `set`, rebasing coordinates by the model's `origin`.
    pub fn new(set: &crate::intersect::PatchSet, origin: DVec3) -> Self {
        let mut p = PackedFaces::default();
        let mut index = vec![[u32::MAX; 6]; set.faces.len()];
        let mut faces = 0u32;
        for (b, fs) in set.faces.iter().enumerate() {
            for (f, surface) in fs.iter().enumerate() {
                if surface.is_some() {
                    index[b][f] = faces;
                    faces += 1;
                }
            }
        }
        let order = set
            .patches
            .iter()
            .flat_map(|q| q.bez.order)
            .max()
            .unwrap_or(2)
            .max(2);
        p.order = order as u32;
        // The oriented-box test works on differences of model-sized vectors (the ray's anchor
        // point and the box centre): its f32 rounding is relative to the model, not to the
        // sub-patch, so the boxes grow by that.
        let mut all = crate::volume::Aabb::EMPTY;
        for patch in &set.patches {
            all.include(patch.bbox.min - origin);
            all.include(patch.bbox.max - origin);
        }
        let model_scale = all.min.abs().max(all.max.abs()).max_element() + all.diagonal();
        for patch in &set.patches {
            let f = patch.face as usize;
            let si = index[patch.block as usize][f];
            if set
                .faces
                .get(patch.block as usize)
                .is_none_or(|fs| fs[f].is_none())
            {
                continue;
            }
            let upper = patch.at_end[0] as u32 | ((patch.at_end[1] as u32) << 1);
            let lim = patch.cone + crate::intersect::CONE_MARGIN;
            let sin_lim = if lim >= std::f64::consts::FRAC_PI_2 {
                2.0
            } else {
                lim.sin() as f32
            };
            // Grow by a few f32 ulps of the coordinates so rounding to f32 cannot shrink the bound.
            let (lo, hi) = (patch.bbox.min - origin, patch.bbox.max - origin);
            let m = 4e-7 * (lo.abs().max(hi.abs()).max_element() + patch.bbox.diagonal());
            let (lo, hi) = (lo - DVec3::splat(m), hi + DVec3::splat(m));
            // The oriented box, grown the same way (unbounded: +-f32::MAX extents).
            let ob = &patch.obb;
            let oc = ob.centre - origin;
            let om = 1e-6 * model_scale;
            let ext = |k: usize| {
                let f = |v: f64| v.clamp(-f32::MAX as f64, f32::MAX as f64) as f32;
                (f(ob.lo[k] - om), f(ob.hi[k] + om))
            };
            let (e0, e1, e2) = (ext(0), ext(1), ext(2));
            let extent = set
                .surface(patch)
                .map_or([1.0; 2], |sf| sf.domain().map(|(lo, hi)| (hi - lo) as f32));
            let bez = patch.bez.elevated(order);
            for j in 0..order {
                for i in 0..order {
                    let h = bez.hom[i + crate::knots::MAX_ORDER * j];
                    p.coefs.push([
                        (h[0] - origin.x * h[3]) as f32,
                        (h[1] - origin.y * h[3]) as f32,
                        (h[2] - origin.z * h[3]) as f32,
                        h[3] as f32,
                    ]);
                }
            }
            // The GPU takes axis 2 from `normal` and axis 1 as their cross product.
            let axis0 = ob.axes[0];
            p.patches.push(GpuPatch {
                obb_centre: [oc.x as f32, oc.y as f32, oc.z as f32, e0.0],
                obb_axis: [axis0.x as f32, axis0.y as f32, axis0.z as f32, e0.1],
                obb_extent: [e1.0, e1.1, e2.0, e2.1],
                bbox_min: [lo.x as f32, lo.y as f32, lo.z as f32, extent[0]],
                bbox_max: [hi.x as f32, hi.y as f32, hi.z as f32, extent[1]],
                st: [
                    patch.st_lo[0] as f32,
                    patch.st_lo[1] as f32,
                    patch.st_hi[0] as f32,
                    patch.st_hi[1] as f32,
                ],
                info: [si, patch.block, f as u32, upper],
                element: [
                    patch.element_lo[0] as f32,
                    patch.element_lo[1] as f32,
                    patch.element_hi[0] as f32,
                    patch.element_hi[1] as f32,
                ],
                normal: [
                    patch.normal.x as f32,
                    patch.normal.y as f32,
                    patch.normal.z as f32,
                    sin_lim,
                ],
            });
        }
        p
    }

    /// The texel where the control points start in [`PackedFaces::texels`]: after the patches'
    /// [`PATCH_TEXELS`] each (WGSL override `PATCH_COEFS_AT`).
    pub fn coefs_at(&self) -> u32 {
        (self.patches.len() * PATCH_TEXELS) as u32
    }

    /// The patches, then the control points, as the rows of an `Rgba32Uint` texture
    /// [`FACE_TEXELS_WIDTH`] wide (the bits of every f32 as they are), the last row padded with
    /// zeros: WGSL `face_texel` (`shaders/faces.wgsl`). On lavapipe a texel fetch gathers the
    /// eight lanes of a SIMD group at once, where a storage read loads them one by one.
    pub fn texels(&self) -> Vec<[u32; 4]> {
        let mut t: Vec<[u32; 4]> = bytemuck::cast_slice(&self.patches).to_vec();
        t.extend(self.coefs.iter().map(|c| c.map(f32::to_bits)));
        let rows = t.len().div_ceil(FACE_TEXELS_WIDTH).max(1);
        t.resize(rows * FACE_TEXELS_WIDTH, [0; 4]);
        t
    }
}

/// Texels per packed patch in [`PackedFaces::texels`] (WGSL `patch_at`).
pub const PATCH_TEXELS: usize = size_of::<GpuPatch>() / 16;
/// Width of the face texture (WGSL `FACE_TEXELS_WIDTH`).
pub const FACE_TEXELS_WIDTH: usize = 4096;
/// Width of the control-value texture (WGSL `COEF_TEXELS_WIDTH`).
pub const COEF_TEXELS_WIDTH: usize = 4096;
