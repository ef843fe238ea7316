//! The ray-casting methods and their names in scene files.

use serde::{Deserialize, Serialize};

/// The ray-casting methods (thesis chapters 3 and 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Sample the spline model at every step (Newton inversion per sample).
    #[default]
    Direct,
    /// Sample only the voxel grid, boundaries included.
    Voxelized,
    /// Spline boundaries, voxel grid inside (thesis: the thin boundary accurate method).
    ThinBoundaryAccurate,
    /// Like thin, but spline samples also where the grid has no data near the boundary (5.2.1).
    ThickBoundaryAccurate,
    /// Direct where the geometric criterion (eq. 5.6, 5.7) fails, thin where it holds.
    HybridDirectThin,
    /// Direct where the criterion fails, thick where it holds.
    HybridDirectThick,
    /// Direct where the criterion fails, voxelized where it holds (2D prototype only in the thesis).
    HybridDirectVoxelized,
    /// A hierarchy of voxel grids picked per sample by the same criterion.
    LodHierarchy,
    /// The reference: direct with a tight Newton tolerance (thesis: step 0.0005, 40 supersampling
    /// steps; the scene's own step and supersampling are used as given).
    Reference,
    /// The cheapest method that meets the accuracy gates (mean dE < 1, max dE < 5 against the
    /// reference) in the scenes measured ([`Method::AUTO`], the thin boundary-accurate method),
    /// pre-integrated where the scene's interpolation allows it
    /// ([`super::RenderSettings::resolved`]).
    Auto,
}

impl Method {
    /// What [`Method::Auto`] runs: the thin boundary-accurate method. In each thesis case the
    /// sweep found it the fastest method within the strict gates (`docs/performance.md`): its
    /// boundary is the spline's, so the silhouette is exact at any voxel size, and only the
    /// interior field comes from the grid. The hybrids are slower there: they take the direct
    /// method wherever a voxel is larger than a pixel, which thin's images do not need.
    pub const AUTO: Method = Method::ThinBoundaryAccurate;

    pub const ALL: [Method; 10] = [
        Method::Auto,
        Method::Direct,
        Method::Voxelized,
        Method::ThinBoundaryAccurate,
        Method::ThickBoundaryAccurate,
        Method::HybridDirectThin,
        Method::HybridDirectThick,
        Method::HybridDirectVoxelized,
        Method::LodHierarchy,
        Method::Reference,
    ];

    /// The name used in scene files (snake_case).
    pub fn name(self) -> &'static str {
        match self {
            Method::Direct => "direct",
            Method::Voxelized => "voxelized",
            Method::ThinBoundaryAccurate => "thin_boundary_accurate",
            Method::ThickBoundaryAccurate => "thick_boundary_accurate",
            Method::HybridDirectThin => "hybrid_direct_thin",
            Method::HybridDirectThick => "hybrid_direct_thick",
            Method::HybridDirectVoxelized => "hybrid_direct_voxelized",
            Method::LodHierarchy => "lod_hierarchy",
            Method::Reference => "reference",
            Method::Auto => "auto",
        }
    }

    /// The method a frame runs: [`Method::AUTO`] for [`Method::Auto`], every other method
    /// itself.
    pub const fn resolved(self) -> Method {
        match self {
            Method::Auto => Method::AUTO,
            m => m,
        }
    }

    /// The method called `name` (as in scene files).
    pub fn from_name(name: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method needs a voxel grid.
    pub fn uses_voxel_grid(self) -> bool {
        !matches!(self.resolved(), Method::Direct | Method::Reference)
    }

    /// Whether the method switches per sample by the geometric criterion.
    pub fn is_hybrid(self) -> bool {
        matches!(
            self.resolved(),
            Method::HybridDirectThin
                | Method::HybridDirectThick
                | Method::HybridDirectVoxelized
                | Method::LodHierarchy
        )
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
