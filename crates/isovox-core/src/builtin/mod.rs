//! The built-in models: deterministic multi-block isogeometric volumes with a scalar field on
//! every block, so that every renderer, test and benchmark has data without any file.
//!
//! | name | blocks | what | why |
//! |---|---|---|---|
//! | [`twisted_bar`] | 1 | rectangular bar, 0.25 x 0.12 x 1, twisted by 180 degrees | the thesis' cases A-C (Fuchs & Hjelmervik's bar) |
//! | [`multi_block_part`] | 22 | bent L-bracket with a gusset, about 2.2 x 1.15 x 1.6 | case D (the 15-block TERRIFIC part): many conforming blocks |
//! | [`collapsed_cylinder`] | 1 | solid NURBS cylinder, radius 0.5, w = 0 on the axis | det J = 0 on a whole face |
//! | [`thin_shell`] | 1 | saddle-shaped shell, 0.7 x 0.7, thickness 1e-4 | nearly flat elements, Newton conditioning |
//! | [`c0_block`] | 1 | block with a roof-shaped top and a chevron plan | C0 interior knots, a kink in phi |
//! | [`rational_annulus`] | 1 | exact NURBS half annulus (IFEM `annulus3D`, scaled) | weights, a C0 knot, a domain that is not [0, 1] |
//! | [`left_handed_block`] | 1 | bent block with mirrored u | det J < 0 everywhere |
//!
//! Parametrised names (built on demand by [`resolve`]; not in [`names`] nor in the assets;
//! `isovox generate NAME OUT.g2` writes any of them as GoTools files):
//!
//! | name | blocks | what | why |
//! |---|---|---|---|
//! | `twisted_beam_NXxNYxNZ`, e.g. `twisted_beam_8x8x32` | 1 | [`twisted_beam`]: the twisted bar as `NX x NY x NZ` trilinear elements (at most [`MAX_BEAM_ELEMENTS`]) | one block with many elements: the twin of its split |
//! | `NAME_splitK`, e.g. `multi_block_part_split2` | more | any built-in (fixed or parametrised) with every block cut into blocks of at most `K x K x K` elements ([`crate::split`], exact) | many blocks describing the same functions as `NAME` (at most [`MAX_SPLIT_BLOCKS`]) |
//! | `NAME_blocks`, e.g. `twisted_beam_8x8x32_blocks` | one per element | `NAME_split1`: one block per Bezier element | the many-block models of issue 27 |
//!
//! Suffixes apply to what stands before them, so `twisted_beam_4x4x8_split2_blocks` is valid
//! (and the same model as `twisted_beam_4x4x8_blocks`). A malformed or unknown name, or one
//! past the limits, is a [`BuiltinError`] naming the problem.
//!
//! How they are built: every polynomial block is the tensor-product *interpolant* of an exact map
//! at the Greville points of its knot vectors (1D collocation solves per direction, so a face of a
//! block depends only on the exact map on that face; two blocks built from the same map on a
//! shared face, with the same knots along it, therefore share the face's control points). Fields
//! are smooth functions of position, interpolated the same way on their own (often higher-order)
//! basis. The rational blocks (cylinder, annulus) place their control points directly.
//!
//! Determinism: the models must be bit-identical on every platform, because the files in
//! `assets/models` are generated from them and compared byte for byte. The platform `sin`, `cos`
//! and `exp` are not correctly rounded and differ between C libraries, so this module uses its own
//! ([`dmath`]: range reduction plus Taylor polynomials, only `+ - * /`, `round` and `sqrt`, which
//! IEEE 754 fixes exactly). No random numbers anywhere.

use crate::formats::g2;
use crate::knots::KnotVector;
use crate::model::{Block, Model};
use crate::volume::SplineVolume;
use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub mod analytic;
mod assets;
pub mod dmath;
mod greville;
mod models;
mod params;

pub use assets::*;
use dmath::{cos, exp, sin, sin_cos};
use greville::*;
pub use models::*;
pub use params::{BuiltinError, MAX_BEAM_ELEMENTS, MAX_SPLIT_BLOCKS, check, resolve, twisted_beam};

/// The names of all built-in models, in a fixed order (the order of [`by_name`] and the assets).
pub fn names() -> &'static [&'static str] {
    &NAMES
}

const NAMES: [&str; 7] = [
    "twisted_bar",
    "multi_block_part",
    "collapsed_cylinder",
    "thin_shell",
    "c0_block",
    "rational_annulus",
    "left_handed_block",
];

/// The built-in model called `name` (one of [`names`] or a parametrised name), or `None`;
/// [`resolve`] says why not.
pub fn by_name(name: &str) -> Option<Model> {
    resolve(name).ok()
}

/// A one-line description of the built-in model `name` (one of [`names`]): what it is and why
/// it exists.
pub fn summary(name: &str) -> Option<&'static str> {
    entry(name).map(|e| e.summary)
}

struct Entry {
    name: &'static str,
    summary: &'static str,
    build: fn() -> Model,
}

const ENTRIES: [Entry; 7] = [
    Entry {
        name: "twisted_bar",
        summary: "A 0.25 x 0.12 x 1 rectangular bar twisted by 180 degrees about its z axis, with a \
                  torsion-like stress field: the single-block model of the thesis' cases A-C \
                  (the bar of Fuchs & Hjelmervik).",
        build: twisted_bar,
    },
    Entry {
        name: "multi_block_part",
        summary: "A bent L-bracket (base plate, upright flange, tapered gusset) of 22 conforming \
                  hexahedral blocks with a von Mises-like stress field: the stand-in for the \
                  15-block TERRIFIC part of the thesis' case D.",
        build: multi_block_part,
    },
    Entry {
        name: "collapsed_cylinder",
        summary: "A solid NURBS cylinder whose face w = 0 collapses onto the axis, so det J = 0 \
                  on a whole face: Newton and the Jacobian-based code must survive singular J.",
        build: collapsed_cylinder,
    },
    Entry {
        name: "thin_shell",
        summary: "A saddle-shaped shell 0.7 x 0.7 wide and 1e-4 thick (1e-4 of its size): nearly \
                  degenerate elements, ill-conditioned inversion, rays that cross it in one step.",
        build: thin_shell,
    },
    Entry {
        name: "c0_block",
        summary: "A block with C0 interior knots (multiplicity = degree) in u and v and a real kink \
                  in the geometry there (roof-shaped top, chevron plan): derivatives jump across \
                  element faces.",
        build: c0_block,
    },
    Entry {
        name: "rational_annulus",
        summary: "An exact NURBS half annulus (two quarter circles, weights sqrt(2)/2, C0 knot), \
                  like IFEM's annulus3D scaled to radius 1, on the parameter domain [0, pi] in u: \
                  rational evaluation and a domain that is not [0, 1].",
        build: rational_annulus,
    },
    Entry {
        name: "left_handed_block",
        summary: "A bent block with a mirrored u direction, so det J < 0 everywhere: nothing may \
                  rely on the sign of det J or on face orientation.",
        build: left_handed_block,
    },
];

fn entry(name: &str) -> Option<&'static Entry> {
    ENTRIES.iter().find(|e| e.name == name)
}
