//! The grid methods of `march_pixels` and how a frame decides the geometric criterion.

/// The grid methods of `march_pixels` (its `METHOD` override; 0 is the direct method). Keep in sync with the
/// `M_*` constants in raycast.wgsl.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GridMethod {
    Voxelized = 1,
    ThinBoundaryAccurate = 2,
    ThickBoundaryAccurate = 3,
    HybridDirectThin = 4,
    HybridDirectThick = 5,
    HybridDirectVoxelized = 6,
    LodHierarchy = 7,
}

impl GridMethod {
    /// The grid method of a scene method, or `None` for the spline-only ones (direct, reference).
    pub fn of(m: isovox_core::scene::Method) -> Option<Self> {
        use isovox_core::scene::Method as M;
        Some(match m {
            M::Direct | M::Reference => return None,
            M::Voxelized => Self::Voxelized,
            M::ThinBoundaryAccurate => Self::ThinBoundaryAccurate,
            M::ThickBoundaryAccurate => Self::ThickBoundaryAccurate,
            M::HybridDirectThin => Self::HybridDirectThin,
            M::HybridDirectThick => Self::HybridDirectThick,
            M::HybridDirectVoxelized => Self::HybridDirectVoxelized,
            M::LodHierarchy => Self::LodHierarchy,
        })
    }
    /// Whether the method needs the first pass (intersections): all but the voxelized method.
    pub fn needs_intersections(self) -> bool {
        self != Self::Voxelized
    }
    /// Whether the method takes a grid with the boundary layer
    /// ([`isovox_core::voxel::boundary_layer_value`]): thin and hybrid direct/thin, which would
    /// skip a grid sample whose voxels reach outside the model. Their boundary is the spline's, so
    /// every grid sample lies inside the model, and the field's extension just outside is what
    /// its trilinear stencil needs. Not thick, hybrid direct/thick and the hierarchy: they take
    /// the spline there, which is more accurate than a first-order extension (case C on a
    /// 24x24x96 grid: thick max dE 8.0, thin with the layer 11.9, thin without it 37.7). Not the
    /// voxelized method and hybrid direct/voxelized: their boundary is the grid's validity (a
    /// layer would grow the model by a voxel).
    pub fn takes_boundary_layer(self) -> bool {
        matches!(self, Self::ThinBoundaryAccurate | Self::HybridDirectThin)
    }
    /// The grid this method samples: `spec` with the boundary layer where `wanted` (the scene's
    /// `boundary_layer`) and the method takes it.
    pub fn grid_spec(
        self,
        spec: &isovox_core::voxel::GridSpec,
        wanted: bool,
    ) -> isovox_core::voxel::GridSpec {
        spec.with_boundary_layer(wanted && self.takes_boundary_layer())
    }
    /// The method a frame runs where the criterion's bounds over the model (`radius`: the
    /// pixel-frustum radius' `(min, max)`, [`crate::model::GpuFaces::radius_bounds`]) decide it for every
    /// sample against level 0's voxel diagonal `vd0`: a hybrid or the hierarchy whose criterion
    /// never holds is the direct method (`None`), a hybrid direct/thin or direct/thick whose
    /// criterion always holds is the thin or thick boundary-accurate method. Elsewhere the
    /// method itself, testing per sample. The same image either way (a test holds them
    /// together); the specialised kernel has no per-sample test and, as the direct method, no
    /// grid code.
    pub fn specialised(self, radius: (f64, f64), vd0: f64) -> Option<Self> {
        let decided = criterion_decided(radius, vd0);
        let never = decided == BlockCriterion::Spline;
        let always = decided == BlockCriterion::Grid;
        match self {
            Self::HybridDirectThin
            | Self::HybridDirectThick
            | Self::HybridDirectVoxelized
            | Self::LodHierarchy
                if never =>
            {
                None
            }
            Self::HybridDirectThin if always => Some(Self::ThinBoundaryAccurate),
            Self::HybridDirectThick if always => Some(Self::ThickBoundaryAccurate),
            m => Some(m),
        }
    }
    /// The criterion decided per block for a frame ([`BlockCriterion`]) from the block's
    /// pixel-frustum radius bounds ([`crate::model::GpuFaces::block_radius_bounds`]) against
    /// level 0's voxel diagonal `vd0`, for a hybrid that still tests per sample after
    /// [`Self::specialised`] (a mixed frame); every other method `PerSample` (which it ignores).
    pub fn block_criteria(self, bounds: &[(f64, f64)], vd0: f64) -> Vec<BlockCriterion> {
        let hybrid = matches!(
            self,
            Self::HybridDirectThin | Self::HybridDirectThick | Self::HybridDirectVoxelized
        );
        bounds
            .iter()
            .map(|&radius| {
                if hybrid {
                    criterion_decided(radius, vd0)
                } else {
                    BlockCriterion::PerSample
                }
            })
            .collect()
    }
    /// What this method needs for a frame whose samples have pixel-frustum radii within
    /// `radius` ([`crate::model::GpuFaces::radius_bounds`]) with a grid of `spec`: the method the frame runs
    /// ([`Self::specialised`]; `None`: the direct method) and the mip levels it can select (0: no
    /// grid at all; the hierarchy only the levels whose voxel diagonal some radius can exceed).
    pub fn plan(
        self,
        radius: (f64, f64),
        spec: &isovox_core::voxel::GridSpec,
    ) -> (Option<Self>, u32) {
        let method = self.specialised(radius, spec.voxel_diagonal(0));
        let full = spec.full_mip_count();
        let levels = match method {
            None => 0,
            Some(Self::LodHierarchy) => (0..full)
                .filter(|&l| spec.voxel_diagonal(l) < radius.1 * (1.0 + CRITERION_MARGIN))
                .count()
                .max(1) as u32,
            Some(m) => m.levels_needed(full),
        };
        (method, levels)
    }
    /// Mip levels the method can sample (the hierarchy all; the others level 0 only).
    pub fn levels_needed(self, full: u32) -> u32 {
        if self == Self::LodHierarchy { full } else { 1 }
    }
}

/// The geometric criterion for one block's samples in a frame: where the block's radius bounds
/// decide it, a hybrid takes the grid (met at the block's nearest point) or the spline (not met
/// at its farthest) for the whole block without testing a sample; in between it tests each
/// sample. Keep in sync with `CRITERION_*` in raycast.wgsl.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum BlockCriterion {
    PerSample = 0,
    Grid = 1,
    Spline = 2,
}

/// Relative margin of a per-frame or per-block criterion decision ([`criterion_decided`]), far
/// beyond f32's rounding of the per-sample test (~1e-7 relative).
const CRITERION_MARGIN: f64 = 1e-4;

/// What pixel-frustum radius bounds `radius` (min, max) decide against the voxel diagonal
/// `vd0`: the spline (never met), the grid (always met), or nothing (`PerSample`).
fn criterion_decided(radius: (f64, f64), vd0: f64) -> BlockCriterion {
    if radius.1 * (1.0 + CRITERION_MARGIN) < vd0 {
        BlockCriterion::Spline
    } else if radius.0 * (1.0 - CRITERION_MARGIN) > vd0 {
        BlockCriterion::Grid
    } else {
        BlockCriterion::PerSample
    }
}
