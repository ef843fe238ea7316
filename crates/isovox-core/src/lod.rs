//! The level-of-detail policy of the ray-casting methods (thesis 5.2): which source a frame's
//! samples may take (spline, grid, mip level) and what a frame needs built before it runs.
//!
//! The geometric criterion (eq. 5.6, 5.7) compares a sample's pixel-frustum radius with the
//! grid's voxel diagonal `V_d`. The GPU kernels test it per sample (`lod.wgsl`); this module
//! decides it ahead of the frame where bounds on the radius already decide it, for the whole
//! frame ([`Method::specialised`], [`Method::plan`]) or per block ([`Method::block_criteria`]).
//! Deciding ahead changes no image: a decision is taken only where every sample's test would
//! give the same answer, with a margin ([`CRITERION_MARGIN`]) far beyond f32's rounding of the
//! per-sample test. It lives on the CPU, without a GPU, so that every branch is tested here.

use crate::scene::Method;
use crate::voxel::GridSpec;

/// The geometric criterion for one block's samples in a frame: where the block's radius bounds
/// decide it, a hybrid takes the grid (met at the block's nearest point) or the spline (not met
/// at its farthest) for the whole block without testing a sample; in between it tests each
/// sample. The discriminants are the kernel's `CRITERION_*` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum BlockCriterion {
    PerSample = 0,
    Grid = 1,
    Spline = 2,
}

/// Relative margin of a per-frame or per-block criterion decision ([`criterion_decided`]), far
/// beyond f32's rounding of the per-sample test (~1e-7 relative).
pub const CRITERION_MARGIN: f64 = 1e-4;

/// What pixel-frustum radius bounds `radius` (min, max) decide against the voxel diagonal
/// `vd0`: the spline (never met), the grid (always met), or nothing (`PerSample`).
pub fn criterion_decided(radius: (f64, f64), vd0: f64) -> BlockCriterion {
    if radius.1 * (1.0 + CRITERION_MARGIN) < vd0 {
        BlockCriterion::Spline
    } else if radius.0 * (1.0 - CRITERION_MARGIN) > vd0 {
        BlockCriterion::Grid
    } else {
        BlockCriterion::PerSample
    }
}

impl Method {
    /// Whether the method samples a voxel grid at all: every method but the spline-only ones
    /// (direct, reference).
    pub fn samples_grid(self) -> bool {
        !matches!(self.resolved(), Self::Direct | Self::Reference)
    }

    /// Whether the method needs the first pass (the rays' intersections with the boundary): all
    /// but the voxelized method, whose boundary is the grid's validity.
    pub fn needs_intersections(self) -> bool {
        self.resolved() != Self::Voxelized
    }

    /// Whether the method takes a grid with the boundary layer
    /// ([`crate::voxel::boundary_layer_value`]): thin and hybrid direct/thin, which would skip a
    /// grid sample whose voxels reach outside the model. Their boundary is the spline's, so
    /// every grid sample lies inside the model, and the field's extension just outside is what
    /// its trilinear stencil needs. Not thick, hybrid direct/thick and the hierarchy: they take
    /// the spline there, which is more accurate than a first-order extension. Not the
    /// voxelized method and hybrid direct/voxelized: their boundary is the grid's validity (a
    /// layer would grow the model by a voxel). Not the spline-only methods (no grid).
    pub fn takes_boundary_layer(self) -> bool {
        matches!(
            self.resolved(),
            Self::ThinBoundaryAccurate | Self::HybridDirectThin
        )
    }

    /// The grid this method samples: `spec` with the boundary layer where `wanted` (the scene's
    /// `boundary_layer`) and the method takes it.
    pub fn grid_spec(self, spec: &GridSpec, wanted: bool) -> GridSpec {
        spec.with_boundary_layer(wanted && self.takes_boundary_layer())
    }

    /// The method a frame runs where the criterion's bounds over the model (`radius`: the
    /// pixel-frustum radius' `(min, max)` over every sample the frame can take) decide it for
    /// every sample against level 0's voxel diagonal `vd0`: a hybrid or the hierarchy whose
    /// criterion never holds is the direct method, a hybrid direct/thin or direct/thick whose
    /// criterion always holds is the thin or thick boundary-accurate method. Elsewhere the
    /// method itself, testing per sample. The same image either way; the specialised kernel has
    /// no per-sample test and, as the direct method, no grid code.
    pub fn specialised(self, radius: (f64, f64), vd0: f64) -> Method {
        let decided = criterion_decided(radius, vd0);
        let never = decided == BlockCriterion::Spline;
        let always = decided == BlockCriterion::Grid;
        match self.resolved() {
            Self::HybridDirectThin
            | Self::HybridDirectThick
            | Self::HybridDirectVoxelized
            | Self::LodHierarchy
                if never =>
            {
                Self::Direct
            }
            Self::HybridDirectThin if always => Self::ThinBoundaryAccurate,
            Self::HybridDirectThick if always => Self::ThickBoundaryAccurate,
            m => m,
        }
    }

    /// The criterion decided per block for a frame from each block's pixel-frustum radius
    /// bounds `bounds` against level 0's voxel diagonal `vd0`, for a hybrid that still tests per
    /// sample after [`Self::specialised`] (a mixed frame); every other method `PerSample`
    /// (which it ignores).
    pub fn block_criteria(self, bounds: &[(f64, f64)], vd0: f64) -> Vec<BlockCriterion> {
        let hybrid = matches!(
            self.resolved(),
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
    /// `radius` with a grid of `spec`: the method the frame runs ([`Self::specialised`]) and the
    /// mip levels it can select (0: no grid at all, as for a spline-only method; the hierarchy
    /// only the levels whose voxel diagonal some radius can exceed, at least one).
    pub fn plan(self, radius: (f64, f64), spec: &GridSpec) -> (Method, u32) {
        let method = self.specialised(radius, spec.voxel_diagonal(0));
        let full = spec.full_mip_count();
        let levels = match method {
            Self::LodHierarchy => (0..full)
                .filter(|&l| spec.voxel_diagonal(l) < radius.1 * (1.0 + CRITERION_MARGIN))
                .count()
                .max(1) as u32,
            m => m.levels_needed(full),
        };
        (method, levels)
    }

    /// Mip levels the method can sample of a grid with `full` levels: the hierarchy all, the
    /// other grid methods level 0 only, the spline-only methods none.
    pub fn levels_needed(self, full: u32) -> u32 {
        match self.resolved() {
            Self::LodHierarchy => full,
            m if m.samples_grid() => 1,
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Aabb;
    use glam::DVec3;

    const GRID_METHODS: [Method; 7] = [
        Method::Voxelized,
        Method::ThinBoundaryAccurate,
        Method::ThickBoundaryAccurate,
        Method::HybridDirectThin,
        Method::HybridDirectThick,
        Method::HybridDirectVoxelized,
        Method::LodHierarchy,
    ];

    /// A 16x16x64 grid over a 1x1x4 box: cubic voxels with V_d = sqrt(3)/16 at level 0, seven
    /// levels whose V_d grows with the level.
    fn spec() -> GridSpec {
        GridSpec {
            bbox: Aabb {
                min: DVec3::ZERO,
                max: DVec3::new(1.0, 1.0, 4.0),
            },
            res: [16, 16, 64],
            boundary_layer: false,
        }
    }

    #[test]
    fn the_criterion_is_decided_only_outside_its_margin() {
        let vd = 0.1;
        let m = CRITERION_MARGIN;
        // Never met: the largest radius below V_d by more than the margin.
        assert_eq!(criterion_decided((0.01, 0.099), vd), BlockCriterion::Spline);
        // Always met: the smallest radius above V_d by more than the margin.
        assert_eq!(criterion_decided((0.101, 0.2), vd), BlockCriterion::Grid);
        // Straddling V_d.
        assert_eq!(
            criterion_decided((0.05, 0.2), vd),
            BlockCriterion::PerSample
        );
        // Within the margin on either side: left to the per-sample test.
        let just_below = vd * (1.0 - 0.5 * m);
        let just_above = vd * (1.0 + 0.5 * m);
        assert_eq!(
            criterion_decided((0.01, just_below), vd),
            BlockCriterion::PerSample
        );
        assert_eq!(
            criterion_decided((just_above, 0.2), vd),
            BlockCriterion::PerSample
        );
        // Exactly at the margin's edge the strict comparisons decide nothing.
        assert_eq!(criterion_decided((vd, vd), vd), BlockCriterion::PerSample);
    }

    #[test]
    fn which_methods_sample_a_grid_intersect_and_take_the_boundary_layer() {
        for m in Method::ALL {
            // `auto` as the method it runs.
            let r = m.resolved();
            let grid = !matches!(r, Method::Direct | Method::Reference);
            assert_eq!(m.samples_grid(), grid, "{m}");
            assert_eq!(m.needs_intersections(), r != Method::Voxelized, "{m}");
            let layer = matches!(r, Method::ThinBoundaryAccurate | Method::HybridDirectThin);
            assert_eq!(m.takes_boundary_layer(), layer, "{m}");
            assert_eq!(m.grid_spec(&spec(), true).boundary_layer, layer, "{m}");
            assert!(!m.grid_spec(&spec(), false).boundary_layer, "{m}");
            assert!(
                !m.grid_spec(&spec().with_boundary_layer(true), false)
                    .boundary_layer
            );
            assert_eq!(m.grid_spec(&spec(), true).res, spec().res);
        }
    }

    #[test]
    fn specialised_where_the_criterion_never_holds_always_holds_or_straddles() {
        let vd = 0.1;
        let never = (0.01, 0.05);
        let always = (0.2, 0.5);
        let mixed = (0.05, 0.2);
        for m in Method::ALL {
            let r = m.resolved();
            let expect_never = match r {
                Method::HybridDirectThin
                | Method::HybridDirectThick
                | Method::HybridDirectVoxelized
                | Method::LodHierarchy => Method::Direct,
                m => m,
            };
            assert_eq!(m.specialised(never, vd), expect_never, "{m} never");
            let expect_always = match r {
                Method::HybridDirectThin => Method::ThinBoundaryAccurate,
                Method::HybridDirectThick => Method::ThickBoundaryAccurate,
                m => m,
            };
            assert_eq!(m.specialised(always, vd), expect_always, "{m} always");
            assert_eq!(m.specialised(mixed, vd), r, "{m} mixed");
        }
    }

    #[test]
    fn block_criteria_only_for_the_hybrids() {
        let vd = 0.1;
        let bounds = [(0.01, 0.05), (0.2, 0.5), (0.05, 0.2), (0.0, 0.0)];
        for m in Method::ALL {
            let got = m.block_criteria(&bounds, vd);
            let hybrid = matches!(
                m,
                Method::HybridDirectThin
                    | Method::HybridDirectThick
                    | Method::HybridDirectVoxelized
            );
            let expect = if hybrid {
                vec![
                    BlockCriterion::Spline,
                    BlockCriterion::Grid,
                    BlockCriterion::PerSample,
                    BlockCriterion::Spline,
                ]
            } else {
                vec![BlockCriterion::PerSample; bounds.len()]
            };
            assert_eq!(got, expect, "{m}");
        }
        assert!(Method::HybridDirectThin.block_criteria(&[], vd).is_empty());
    }

    #[test]
    fn levels_needed_by_method() {
        for m in Method::ALL {
            let expect = match m {
                Method::LodHierarchy => 7,
                Method::Direct | Method::Reference => 0,
                _ => 1,
            };
            assert_eq!(m.levels_needed(7), expect, "{m}");
        }
    }

    #[test]
    fn the_plan_builds_no_grid_where_the_criterion_never_holds() {
        let s = spec();
        assert_eq!(s.full_mip_count(), 7);
        let vd0 = s.voxel_diagonal(0);
        let never = (0.1 * vd0, 0.5 * vd0);
        for m in [
            Method::HybridDirectThin,
            Method::HybridDirectThick,
            Method::HybridDirectVoxelized,
            Method::LodHierarchy,
            Method::Direct,
            Method::Reference,
        ] {
            let expect = if m == Method::Reference {
                Method::Reference
            } else {
                Method::Direct
            };
            assert_eq!(m.plan(never, &s), (expect, 0), "{m}");
        }
        // The methods without a criterion need level 0 whatever the camera.
        for m in [
            Method::Voxelized,
            Method::ThinBoundaryAccurate,
            Method::ThickBoundaryAccurate,
        ] {
            assert_eq!(m.plan(never, &s), (m, 1), "{m}");
        }
    }

    #[test]
    fn the_plan_of_a_hybrid_that_always_or_sometimes_meets_the_criterion() {
        let s = spec();
        let vd0 = s.voxel_diagonal(0);
        let always = (2.0 * vd0, 3.0 * vd0);
        assert_eq!(
            Method::HybridDirectThin.plan(always, &s),
            (Method::ThinBoundaryAccurate, 1)
        );
        assert_eq!(
            Method::HybridDirectThick.plan(always, &s),
            (Method::ThickBoundaryAccurate, 1)
        );
        assert_eq!(
            Method::HybridDirectVoxelized.plan(always, &s),
            (Method::HybridDirectVoxelized, 1)
        );
        let mixed = (0.5 * vd0, 1.5 * vd0);
        for m in GRID_METHODS {
            if m != Method::LodHierarchy {
                assert_eq!(m.plan(mixed, &s), (m, 1), "{m}");
            }
        }
    }

    #[test]
    fn the_hierarchy_plans_only_the_levels_some_radius_can_select() {
        let s = spec();
        let vd = |l| s.voxel_diagonal(l);
        // A largest radius between V_d(l) and V_d(l + 1) can select levels 0 to l (l + 1 levels).
        for l in 0..6 {
            let r_max = 0.5 * (vd(l) + vd(l + 1));
            let radius = (0.5 * vd(0), r_max);
            assert_eq!(
                Method::LodHierarchy.plan(radius, &s),
                (Method::LodHierarchy, l + 1),
                "largest radius between V_d({l}) and V_d({})",
                l + 1
            );
        }
        // Past the coarsest level's diagonal: every level.
        let radius = (0.5 * vd(0), 2.0 * vd(6));
        assert_eq!(
            Method::LodHierarchy.plan(radius, &s),
            (Method::LodHierarchy, 7)
        );
        // The largest radius within the margin above V_d(1) counts level 1 in.
        let radius = (0.5 * vd(0), vd(1) * (1.0 - 0.5 * CRITERION_MARGIN));
        assert_eq!(Method::LodHierarchy.plan(radius, &s).1, 2);
        // Every radius at least V_d(0): the hierarchy does not specialise, and takes the
        // levels below the largest radius.
        let radius = (2.0 * vd(0), 0.5 * (vd(2) + vd(3)));
        assert_eq!(
            Method::LodHierarchy.plan(radius, &s),
            (Method::LodHierarchy, 3)
        );
    }
}
