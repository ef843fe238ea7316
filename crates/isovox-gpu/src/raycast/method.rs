//! The kernel's method discriminant: which grid method `march_pixels` is compiled for. The
//! policy (which method a frame or a block runs) is [`Method`]'s, in `isovox_core::lod`.

pub use isovox_core::lod::BlockCriterion;
use isovox_core::scene::Method;

/// The grid methods of `march_pixels`: the kernel's discriminant (its `METHOD` override; 0 is
/// the direct method, the values of the `M_*` constants in the shader). The policy is
/// [`Method`]'s ([`isovox_core::lod`]); these delegate to it.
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
    /// The grid method of a scene method, or `None` for the spline-only ones (direct, reference:
    /// [`Method::samples_grid`]).
    pub fn of(m: Method) -> Option<Self> {
        Some(match m {
            Method::Direct | Method::Reference => return None,
            Method::Voxelized => Self::Voxelized,
            Method::ThinBoundaryAccurate => Self::ThinBoundaryAccurate,
            Method::ThickBoundaryAccurate => Self::ThickBoundaryAccurate,
            Method::HybridDirectThin => Self::HybridDirectThin,
            Method::HybridDirectThick => Self::HybridDirectThick,
            Method::HybridDirectVoxelized => Self::HybridDirectVoxelized,
            Method::LodHierarchy => Self::LodHierarchy,
        })
    }
    /// The scene method this kernel runs.
    pub fn method(self) -> Method {
        match self {
            Self::Voxelized => Method::Voxelized,
            Self::ThinBoundaryAccurate => Method::ThinBoundaryAccurate,
            Self::ThickBoundaryAccurate => Method::ThickBoundaryAccurate,
            Self::HybridDirectThin => Method::HybridDirectThin,
            Self::HybridDirectThick => Method::HybridDirectThick,
            Self::HybridDirectVoxelized => Method::HybridDirectVoxelized,
            Self::LodHierarchy => Method::LodHierarchy,
        }
    }
    /// [`Method::needs_intersections`].
    pub fn needs_intersections(self) -> bool {
        self.method().needs_intersections()
    }
    /// [`Method::takes_boundary_layer`].
    pub fn takes_boundary_layer(self) -> bool {
        self.method().takes_boundary_layer()
    }
    /// [`Method::grid_spec`].
    pub fn grid_spec(
        self,
        spec: &isovox_core::voxel::GridSpec,
        wanted: bool,
    ) -> isovox_core::voxel::GridSpec {
        self.method().grid_spec(spec, wanted)
    }
    /// [`Method::specialised`] with `radius` from [`crate::model::GpuFaces::radius_bounds`];
    /// `None`: the direct method.
    pub fn specialised(self, radius: (f64, f64), vd0: f64) -> Option<Self> {
        Self::of(self.method().specialised(radius, vd0))
    }
    /// [`Method::block_criteria`] with `bounds` from
    /// [`crate::model::GpuFaces::block_radius_bounds`].
    pub fn block_criteria(self, bounds: &[(f64, f64)], vd0: f64) -> Vec<BlockCriterion> {
        self.method().block_criteria(bounds, vd0)
    }
    /// [`Method::plan`] with `radius` from [`crate::model::GpuFaces::radius_bounds`]; `None`:
    /// the direct method (0 levels).
    pub fn plan(
        self,
        radius: (f64, f64),
        spec: &isovox_core::voxel::GridSpec,
    ) -> (Option<Self>, u32) {
        let (method, levels) = self.method().plan(radius, spec);
        (Self::of(method), levels)
    }
    /// [`Method::levels_needed`].
    pub fn levels_needed(self, full: u32) -> u32 {
        self.method().levels_needed(full)
    }
}
