//! The method a `march_pixels` pipeline is compiled for: its `METHOD` override. Which method a
//! frame or a block runs is [`Method`]'s policy (`isovox_core::lod`); the kernel only needs the
//! method's number.

pub use isovox_core::lod::BlockCriterion;
use isovox_core::scene::Method;

/// The value of `march_pixels`' `METHOD` override for `method` (the `M_*` constants of
/// `shaders/lod.wgsl`): 0 for the spline-only methods (direct and reference, which differ only
/// in their settings), 1 to 7 for the grid methods.
pub const fn kernel_id(method: Method) -> u32 {
    match method.resolved() {
        Method::Direct | Method::Reference => 0,
        Method::Voxelized => 1,
        Method::ThinBoundaryAccurate => 2,
        Method::ThickBoundaryAccurate => 3,
        Method::HybridDirectThin => 4,
        Method::HybridDirectThick => 5,
        Method::HybridDirectVoxelized => 6,
        Method::LodHierarchy => 7,
        Method::Auto => kernel_id(Method::AUTO),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_grid_methods_have_a_kernel_of_their_own() {
        let mut seen = Vec::new();
        for m in Method::ALL.into_iter().filter(|&m| m != Method::Auto) {
            let id = kernel_id(m);
            assert_eq!(id != 0, m.samples_grid(), "{m}");
            if id != 0 {
                assert!(!seen.contains(&id), "{m}: {id} twice");
                seen.push(id);
            }
        }
        assert_eq!(seen.len(), 7);
    }
}
