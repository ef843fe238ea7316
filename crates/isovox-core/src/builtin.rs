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

/// The built-in model called `name` (one of [`names`]), or `None`.
pub fn by_name(name: &str) -> Option<Model> {
    entry(name).map(|e| (e.build)())
}

/// A one-line description of the built-in model `name`: what it is and why it exists.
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

// ---------------------------------------------------------------------------------------------
// Deterministic elementary functions.
// ---------------------------------------------------------------------------------------------

/// Platform-independent `sin`, `cos`, `exp`: only IEEE-exact operations (`+ - * /`, `round`,
/// `sqrt`), so every platform computes the same bits. Accurate to a few ulp on the ranges used.
pub mod dmath {
    use std::f64::consts::{FRAC_PI_2, LN_2};

    /// pi/2 - FRAC_PI_2, the low part for two-step range reduction.
    const FRAC_PI_2_LO: f64 = 6.123_233_995_736_766e-17;
    /// ln 2 - LN_2.
    const LN_2_LO: f64 = 2.319_046_813_846_299_6e-17;

    /// `(sin x, cos x)`. Reduces to `|r| <= pi/4` and sums Taylor series to r^17 / r^18.
    pub fn sin_cos(x: f64) -> (f64, f64) {
        if !x.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        let k = (x / FRAC_PI_2).round();
        let r = (x - k * FRAC_PI_2) - k * FRAC_PI_2_LO;
        let r2 = r * r;
        // Horner form of the Taylor series: sin r = r (1 - r2/(2*3) (1 - r2/(4*5) (...))).
        let mut s = 1.0;
        let mut c = 1.0;
        for n in (1..=9).rev() {
            let (a, b) = ((2 * n) as f64, (2 * n + 1) as f64);
            s = 1.0 - r2 / (a * b) * s;
            c = 1.0 - r2 / ((a - 1.0) * a) * c;
        }
        let s = r * s;
        match (k as i64).rem_euclid(4) {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        }
    }

    pub fn sin(x: f64) -> f64 {
        sin_cos(x).0
    }

    pub fn cos(x: f64) -> f64 {
        sin_cos(x).1
    }

    /// `e^x`: `x = k ln 2 + r`, `|r| <= ln2 / 2`, Taylor series to r^17, times `2^k` built from bits.
    pub fn exp(x: f64) -> f64 {
        if x.is_nan() {
            return x;
        }
        if x < -708.0 {
            return 0.0;
        }
        if x > 709.0 {
            return f64::INFINITY;
        }
        let k = (x / LN_2).round();
        let r = (x - k * LN_2) - k * LN_2_LO;
        let mut sum = 1.0;
        for n in (1..=17).rev() {
            sum = 1.0 + r / n as f64 * sum;
        }
        let k = k as i64;
        // 2^k for k in -1022..=1023 (k >= -1022 here since x >= -708 > -1022 ln 2).
        let (k1, k2) = if k > 1000 { (1000, k - 1000) } else { (k, 0) };
        sum * f64::from_bits(((k1 + 1023) as u64) << 52)
            * f64::from_bits(((k2 + 1023) as u64) << 52)
    }
}

use dmath::{cos, exp, sin, sin_cos};

// ---------------------------------------------------------------------------------------------
// Interpolation at Greville points.
// ---------------------------------------------------------------------------------------------

/// LU factors (partial pivoting) of the collocation matrix `A[i][j] = N_j(greville_i)` of one
/// knot vector. Non-singular by Schoenberg-Whitney (Greville points satisfy `t_i < g_i < t_{i+p+1}`
/// for multiplicities up to the degree).
struct Collocation {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl Collocation {
    fn new(kv: &KnotVector) -> Self {
        let n = kv.n();
        let p = kv.degree();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            let t = kv.greville(i);
            let span = kv.find_span(t);
            let b = kv.basis_ders(span, t, 0);
            for r in 0..=p {
                a[i * n + span - p + r] = b.vals[0][r];
            }
        }
        let mut piv: Vec<usize> = (0..n).collect();
        for col in 0..n {
            let mut best = col;
            for row in col + 1..n {
                if a[row * n + col].abs() > a[best * n + col].abs() {
                    best = row;
                }
            }
            if best != col {
                for c in 0..n {
                    a.swap(col * n + c, best * n + c);
                }
                piv.swap(col, best);
            }
            let d = a[col * n + col];
            for row in col + 1..n {
                let f = a[row * n + col] / d;
                a[row * n + col] = f;
                for c in col + 1..n {
                    a[row * n + c] -= f * a[col * n + c];
                }
            }
        }
        Self { n, lu: a, piv }
    }

    /// Solves `A x = b` in place.
    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let mut x: Vec<f64> = self.piv.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            for j in 0..i {
                x[i] -= self.lu[i * n + j] * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in i + 1..n {
                x[i] -= self.lu[i * n + j] * x[j];
            }
            x[i] /= self.lu[i * n + i];
        }
        b.copy_from_slice(&x);
    }
}

/// The polynomial volume on `knots` that interpolates `f` at the tensor grid of Greville points.
fn interpolate<const D: usize>(
    knots: [KnotVector; 3],
    f: impl Fn([f64; 3]) -> [f64; D],
) -> SplineVolume {
    let n = [knots[0].n(), knots[1].n(), knots[2].n()];
    let g: [Vec<f64>; 3] = [0, 1, 2].map(|d| (0..n[d]).map(|i| knots[d].greville(i)).collect());
    let idx = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let mut data = vec![0.0; n[0] * n[1] * n[2] * D];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let v = f([g[0][i], g[1][j], g[2][k]]);
                data[idx(i, j, k) * D..idx(i, j, k) * D + D].copy_from_slice(&v);
            }
        }
    }
    for axis in 0..3 {
        let col = Collocation::new(&knots[axis]);
        let [a, b] = match axis {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let mut line = vec![0.0; n[axis]];
        for ob in 0..n[b] {
            for oa in 0..n[a] {
                for d in 0..D {
                    let at = |t: usize| {
                        let mut ijk = [0; 3];
                        ijk[axis] = t;
                        ijk[a] = oa;
                        ijk[b] = ob;
                        idx(ijk[0], ijk[1], ijk[2]) * D + d
                    };
                    for (t, l) in line.iter_mut().enumerate() {
                        *l = data[at(t)];
                    }
                    col.solve(&mut line);
                    for (t, l) in line.iter().enumerate() {
                        data[at(t)] = *l;
                    }
                }
            }
        }
    }
    SplineVolume::new(knots, D, data, None).expect("interpolated built-in volume is valid")
}

/// Open knot vector with `elements` uniform elements of order `order` on `[lo, hi]`.
fn uniform(order: usize, elements: usize, lo: f64, hi: f64) -> KnotVector {
    KnotVector::open_uniform(elements + order - 1, order, lo, hi)
        .expect("built-in knot vector is valid")
}

/// Open knot vector on `[lo, hi]` with the interior `breaks` of multiplicity `mult`.
fn with_breaks(order: usize, lo: f64, hi: f64, breaks: &[f64], mult: usize) -> KnotVector {
    KnotVector::open_with_breaks(order, lo, hi, breaks, mult)
        .expect("built-in knot vector is valid")
}

fn block(name: String, geometry: SplineVolume, field: SplineVolume) -> Block {
    Block::new(name, geometry, Some(field)).expect("built-in block is valid")
}

/// A scalar field on `knots` interpolating `f(position, uvw)`, positions from `geometry`.
fn field_on(
    geometry: &SplineVolume,
    knots: [KnotVector; 3],
    f: impl Fn([f64; 3], [f64; 3]) -> f64,
) -> SplineVolume {
    interpolate(knots, |uvw| {
        // The definition (B-spline), not the faster Bezier path: the generated assets are
        // written to the last digit.
        let p = geometry.eval_derivs(uvw, 0).value;
        [f([p[0], p[1], p[2]], uvw)]
    })
}

/// `sqrt(x^2 + e^2)`: a smooth `|x|`.
fn smooth_abs(x: f64, e: f64) -> f64 {
    (x * x + e * e).sqrt()
}

/// `6t^5 - 15t^4 + 10t^3` on `t` clamped to [0, 1]: a C2 step.
fn smootherstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

// ---------------------------------------------------------------------------------------------
// The models.
// ---------------------------------------------------------------------------------------------

/// Width (x), height (y) and length (z) of [`twisted_bar`].
pub const TWISTED_BAR_SIZE: [f64; 3] = [0.25, 0.12, 1.0];
/// Total twist of [`twisted_bar`] from `z = -0.5` to `z = 0.5`: 180 degrees.
pub const TWISTED_BAR_TWIST: f64 = PI;

/// **Twisted bar** (one block): the model of the thesis' cases A-C, after Fuchs & Hjelmervik.
///
/// A rectangular bar of cross-section 0.25 (x) x 0.12 (y), centred on the z axis from z = -0.5 to
/// z = 0.5, whose cross-section rotates linearly by 180 degrees along its length. Geometry: order
/// (3, 3, 4) = quadratic across, cubic along the bar, with 2 x 1 x 8 elements and 4 x 3 x 11 = 132
/// control points, interpolating the exact twist at the Greville points (the twist is reproduced
/// to within 2e-4). u runs across the width, v across the height, w along z;
/// det J > 0.
///
/// Field ("torsion stress", about 6-104): grows quadratically with the distance from the axis
/// (more along the long side), is modulated along the bar, plus a bending-like part linear across
/// the width. Order (4, 4, 4) with 3 x 2 x 8 elements, 6 x 5 x 11 = 330 control values.
pub fn twisted_bar() -> Model {
    let [w, h, l] = TWISTED_BAR_SIZE;
    let exact = |[u, v, t]: [f64; 3]| {
        let (s, q, z) = ((u - 0.5) * w, (v - 0.5) * h, (t - 0.5) * l);
        let (sn, cs) = sin_cos(TWISTED_BAR_TWIST * (t - 0.5));
        [s * cs - q * sn, s * sn + q * cs, z]
    };
    let geometry = interpolate(
        [
            uniform(3, 2, 0.0, 1.0),
            uniform(3, 1, 0.0, 1.0),
            uniform(4, 8, 0.0, 1.0),
        ],
        exact,
    );
    let field = interpolate(
        [
            uniform(4, 3, 0.0, 1.0),
            uniform(4, 2, 0.0, 1.0),
            uniform(4, 8, 0.0, 1.0),
        ],
        |[u, v, t]| {
            // Normalised cross-section coordinates in [-1, 1] and the position along the bar.
            let (a, b, z) = (2.0 * u - 1.0, 2.0 * v - 1.0, t - 0.5);
            let torsion =
                60.0 * (0.6 * a * a + 0.4 * b * b) * (1.0 + 0.35 * sin(2.0 * PI * z + 0.5));
            let bending = 25.0 * (0.5 + 0.5 * cos(PI * z)) * 0.5 * (1.0 + a);
            [torsion + bending]
        },
    );
    Model {
        blocks: vec![block("twisted_bar".into(), geometry, field)],
        field_name: Some("torsion stress".into()),
    }
}

/// Reference grid lines of [`multi_block_part`] (before the bend): x, y, z.
const PART_X: [f64; 6] = [0.0, 0.2, 0.7, 1.2, 1.7, 2.2];
const PART_Y: [f64; 4] = [0.0, 0.35, 0.65, 1.0];
const PART_Z: [f64; 4] = [0.0, 0.2, 0.6, 1.0];
/// Elements per grid interval, the same in every block on that interval (so shared faces conform).
const PART_X_ELEMS: [usize; 5] = [1, 2, 2, 2, 2];
const PART_Y_ELEMS: [usize; 3] = [2, 2, 2];
const PART_Z_ELEMS: [usize; 3] = [1, 2, 2];
/// Bend radius of the part (about the y direction).
const PART_BEND_RADIUS: f64 = 4.0;

/// The reference cells of [`multi_block_part`]: `(ix, iy, iz)` grid intervals and a block name.
/// 15 plate cells, 6 flange cells, 1 gusset cell.
pub fn multi_block_part_cells() -> Vec<([usize; 3], String)> {
    let mut cells = Vec::new();
    for iy in 0..3 {
        for ix in 0..5 {
            cells.push(([ix, iy, 0], format!("plate_x{ix}_y{iy}")));
        }
    }
    for iy in 0..3 {
        for iz in 1..3 {
            cells.push(([0, iy, iz], format!("flange_y{iy}_z{iz}")));
        }
    }
    cells.push(([1, 1, 1], "gusset".to_string()));
    cells
}

/// The number of face pairs that [`multi_block_part`]'s blocks share (interior interfaces).
pub const MULTI_BLOCK_PART_SHARED_FACES: usize = 34;

/// Global bend and taper of the part: reference `(X, Y, Z)` to physical position.
fn part_bend([x, y, z]: [f64; 3]) -> [f64; 3] {
    let r = PART_BEND_RADIUS;
    let (sn, cs) = sin_cos(x / r);
    [
        (r + z) * sn - 1.0,
        (y - 0.5) * (1.0 + 0.07 * x),
        (r + z) * cs - r,
    ]
}

/// The von Mises-like stress of the part, a smooth function of the reference position: bending in
/// the plate (largest at the flange, zero moment at the free end) and in the flange, blended
/// across the inner corner, plus a stress concentration at the inner corner line.
fn part_stress([x, y, z]: [f64; 3]) -> f64 {
    let plate = 70.0 * (1.0 - x / 2.4) * smooth_abs((z - 0.1) / 0.1, 0.15);
    let flange = 55.0 * (1.0 - (z - 0.1) / 1.1) * smooth_abs((x - 0.1) / 0.1, 0.15);
    let b = smootherstep(0.5 + ((z - 0.2) - (x - 0.2)) / 0.3);
    let corner = 90.0 * exp(-((x - 0.2) * (x - 0.2) + (z - 0.2) * (z - 0.2)) / 0.015);
    let width = 1.0 + 0.12 * (1.0 - 4.0 * (y - 0.5) * (y - 0.5));
    8.0 + width * ((1.0 - b) * plate + b * flange) + corner
}

/// **Multi-block part** (22 blocks): the stand-in for the thesis' case D model (the 15-block
/// TERRIFIC demonstrator with von Mises stress, which is not public).
///
/// A bent L-bracket: a base plate 2.2 long, 1 wide and 0.2 thick (5 x 3 blocks), an upright flange
/// 0.2 thick and 0.8 high at one end (1 x 3 x 2 blocks), and a tapered gusset in the inner corner
/// (1 block), laid out on the reference grid x = [0, 0.2, 0.7, 1.2, 1.7, 2.2],
/// y = [0, 0.35, 0.65, 1], z = [0, 0.2, 0.6, 1] (see [`multi_block_part_cells`]). The whole part is
/// then bent about the y direction with radius 4 (the plate droops by about 0.6) and widened by up
/// to 15 % towards the free end, so every block is curved; the gusset cell is also tapered into a
/// quadrilateral profile. All blocks are right-handed, order (3, 3, 3), with one element per 0.2
/// and two per 0.3-0.5 of reference length (the same on every grid interval, so the 36 shared faces
/// are conforming: identical knots and control points). Geometry: 1036 control points in all.
///
/// Field ("von Mises stress", about 10-200): see `part_stress`; cubic (order 4) on the geometry's
/// breakpoints, 2165 control values in all; continuous across shared faces to rounding.
pub fn multi_block_part() -> Model {
    let kv = |order: usize, lines: &[f64], elems: &[usize], i: usize| {
        uniform(order, elems[i], lines[i], lines[i + 1])
    };
    let mut blocks = Vec::new();
    for ([ix, iy, iz], name) in multi_block_part_cells() {
        let knots = |order: usize| {
            [
                kv(order, &PART_X, &PART_X_ELEMS, ix),
                kv(order, &PART_Y, &PART_Y_ELEMS, iy),
                kv(order, &PART_Z, &PART_Z_ELEMS, iz),
            ]
        };
        // Parameters are the reference coordinates; the gusset is tapered inside its cell, keeping
        // its two shared faces (x = 0.2 and z = 0.2) in place.
        let gusset = name == "gusset";
        let reference = move |[x, y, z]: [f64; 3]| {
            if gusset {
                let (a, c) = ((x - 0.2) / 0.5, (z - 0.2) / 0.4);
                [
                    0.2 + 0.5 * a * (1.0 - 0.4 * c),
                    y,
                    0.2 + 0.4 * c * (1.0 - 0.5 * a),
                ]
            } else {
                [x, y, z]
            }
        };
        let geometry = interpolate(knots(3), |p| part_bend(reference(p)));
        let field = interpolate(knots(4), |p| [part_stress(reference(p))]);
        blocks.push(block(name, geometry, field));
    }
    Model {
        blocks,
        field_name: Some("von Mises stress".into()),
    }
}

/// Control points and weights of a full circle of radius 1 as 4 rational quadratic quarter arcs
/// (9 points, the last equal to the first), for the knots `[0,0,0,1,1,2,2,3,3,4,4,4] / 4`.
fn unit_circle() -> ([[f64; 2]; 9], [f64; 9]) {
    let p = [
        [1.0, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
        [-1.0, 1.0],
        [-1.0, 0.0],
        [-1.0, -1.0],
        [0.0, -1.0],
        [1.0, -1.0],
        [1.0, 0.0],
    ];
    let w = [
        1.0,
        FRAC_1_SQRT_2,
        1.0,
        FRAC_1_SQRT_2,
        1.0,
        FRAC_1_SQRT_2,
        1.0,
        FRAC_1_SQRT_2,
        1.0,
    ];
    (p, w)
}

/// Radius and height of [`collapsed_cylinder`].
pub const COLLAPSED_CYLINDER_SIZE: [f64; 2] = [0.5, 1.0];

/// **Collapsed cylinder** (one block): a solid cylinder of radius 0.5 and height 1 (z from 0 to 1)
/// whose face w = 0 is the axis, so det J = 0 on that whole face (and > 0 inside).
///
/// u is the angle (an exact NURBS circle: 4 rational quadratic quarter arcs with weights
/// sqrt(2)/2 and C0 knots; closed, with coinciding control points at the seam u = 0 = 1), v the
/// height (linear, 2 elements), w the radius (quadratic, 2 elements, exact linear growth). Order
/// (3, 2, 3), 9 x 3 x 4 = 108 control points, rational.
///
/// Field ("temperature", about 4-76): hot core cooling towards the mantle, warmer at the top, with
/// a gradient across x and a ripple along z; polynomial, order (4, 3, 3) with 8 x 2 x 2 elements,
/// 11 x 4 x 4 = 176 control values. Single-valued on the axis (all samples there coincide).
pub fn collapsed_cylinder() -> Model {
    let [radius, height] = COLLAPSED_CYLINDER_SIZE;
    let (circle, cw) = unit_circle();
    let ku = KnotVector::new(
        vec![
            0.0, 0.0, 0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0, 1.0,
        ],
        3,
    )
    .expect("circle knots are valid");
    let kv = uniform(2, 2, 0.0, 1.0);
    let kw = uniform(3, 2, 0.0, 1.0);
    let (nv, nw) = (kv.n(), kw.n());
    let mut coefs = Vec::new();
    let mut weights = Vec::new();
    for k in 0..nw {
        let r = radius * kw.greville(k);
        for j in 0..nv {
            let z = height * kv.greville(j);
            for (p, w) in circle.iter().zip(cw) {
                coefs.extend([r * p[0], r * p[1], z]);
                weights.push(w);
            }
        }
    }
    let geometry =
        SplineVolume::new([ku, kv, kw], 3, coefs, Some(weights)).expect("cylinder is valid");
    let field = field_on(
        &geometry,
        [
            uniform(4, 8, 0.0, 1.0),
            uniform(3, 2, 0.0, 1.0),
            uniform(3, 2, 0.0, 1.0),
        ],
        |[x, y, z], _| {
            let r2 = (x * x + y * y) / (radius * radius);
            20.0 + 55.0 * (1.0 - r2) * (0.6 + 0.4 * z / height)
                + 10.0 * x / radius
                + 4.0 * y / radius
                + 5.0 * sin(2.0 * PI * z / height)
        },
    );
    Model {
        blocks: vec![block("collapsed_cylinder".into(), geometry, field)],
        field_name: Some("temperature".into()),
    }
}

/// Half-width of [`thin_shell`]'s square plan and its thickness.
pub const THIN_SHELL_HALF_WIDTH: f64 = 0.35;
pub const THIN_SHELL_THICKNESS: f64 = 1e-4;

/// **Thin shell** (one block): a saddle z = 0.3 (x^2 - y^2) over [-0.35, 0.35]^2, thickened by
/// 1e-4 along its unit normal (the bounding-box diagonal is about 0.99, so the thickness is about
/// 1e-4 of the size).
///
/// u -> x, v -> y, w across the thickness (mid-surface at w = 0.5); det J > 0 but about 1e-4 of its
/// in-plane scale. Order (4, 4, 2), 4 x 4 x 1 elements, 7 x 7 x 2 = 98 control points (the
/// mid-surface is reproduced exactly, the normal offset to about 1e-9).
///
/// Field ("bending stress", about -17..70): a membrane part varying over the
/// surface plus a bending part linear across the thickness, order (4, 4, 2), 98 control values.
pub fn thin_shell() -> Model {
    let a = THIN_SHELL_HALF_WIDTH;
    let t = THIN_SHELL_THICKNESS;
    let exact = |[u, v, w]: [f64; 3]| {
        let (x, y) = ((2.0 * u - 1.0) * a, (2.0 * v - 1.0) * a);
        let (fx, fy) = (0.6 * x, -0.6 * y);
        let nn = (1.0 + fx * fx + fy * fy).sqrt();
        let off = (w - 0.5) * t / nn;
        [x - fx * off, y - fy * off, 0.3 * (x * x - y * y) + off]
    };
    let knots = || {
        [
            uniform(4, 4, 0.0, 1.0),
            uniform(4, 4, 0.0, 1.0),
            uniform(2, 1, 0.0, 1.0),
        ]
    };
    let geometry = interpolate(knots(), exact);
    let field = interpolate(knots(), |[u, v, w]| {
        let (x, y) = (2.0 * u - 1.0, 2.0 * v - 1.0);
        let membrane = 20.0 + 15.0 * x * y + 10.0 * cos(PI * x) * cos(0.5 * PI * y);
        let bending = 40.0 * (2.0 * w - 1.0) * (1.0 - 0.5 * (x * x + y * y));
        [membrane + bending]
    });
    Model {
        blocks: vec![block("thin_shell".into(), geometry, field)],
        field_name: Some("bending stress".into()),
    }
}

/// **C0 block** (one block): a unit-square plan block, 0.35-0.6 high, with C0 interior knots at
/// u = 0.5 (order 3, multiplicity 2) and v = 0.5 (order 4, multiplicity 3), and a kink in the
/// geometry at both: the top is a roof with a ridge along u = 0.5, and the plan is a chevron
/// (x is shifted by `0.1 (0.5 - |v - 0.5|)`), so J jumps across the element faces u = 0.5 and
/// v = 0.5.
///
/// The exact map is piecewise polynomial within the spline space, so the interpolant is exact.
/// Order (3, 4, 2), 2 x 2 x 1 elements, 5 x 7 x 2 = 70 control points, det J > 0.
///
/// Field ("potential", about 8-36): smooth in position, on the same C0 knots, order (3, 4, 3) with
/// 5 x 7 x 3 = 105 control values.
pub fn c0_block() -> Model {
    let ku = || with_breaks(3, 0.0, 1.0, &[0.5], 2);
    let kv = || with_breaks(4, 0.0, 1.0, &[0.5], 3);
    let exact = |[u, v, w]: [f64; 3]| {
        let ridge = 0.5 - (u - 0.5).abs();
        let fold = 0.5 - (v - 0.5).abs();
        let height = 0.35 + 0.4 * ridge + 0.25 * fold * fold;
        [u - 0.5 + 0.1 * fold, v - 0.5, w * height]
    };
    let geometry = interpolate([ku(), kv(), uniform(2, 1, 0.0, 1.0)], exact);
    let field = field_on(
        &geometry,
        [ku(), kv(), uniform(3, 1, 0.0, 1.0)],
        |[x, y, z], _| 10.0 + 20.0 * (x + 0.5) + 30.0 * z * z + 15.0 * y * z - 5.0 * x * y,
    );
    Model {
        blocks: vec![block("c0_block".into(), geometry, field)],
        field_name: Some("potential".into()),
    }
}

/// Inner radius, outer radius and height of [`rational_annulus`].
pub const RATIONAL_ANNULUS_SIZE: [f64; 3] = [0.6, 1.0, 0.2];

/// **Rational annulus** (one block): an exact NURBS half annulus, inner radius 0.6, outer 1,
/// height 0.2, the lower half (y <= 0) of the ring, laid out like IFEM-Elasticity's
/// `annulus3D.g2` (scaled): u runs the angle from pi to 2 pi over the parameter domain [0, pi]
/// with a C0 double knot at pi/2 (two rational quarter arcs, weights 1, sqrt(2)/2, 1), v the radius
/// (linear), w the height from z = 0.2 down to 0 (so det J > 0).
///
/// Order (3, 2, 2), 5 x 2 x 2 = 20 control points, rational; every point lies at exactly the
/// radius `0.6 + 0.4 v` (to rounding).
///
/// Field ("hoop stress", about 17-58): Lame's hoop stress of a pressurised thick ring,
/// `1 + ro^2 / r^2`-shaped, modulated around the ring; polynomial, order (4, 4, 3) with
/// 4 x 2 x 1 elements on the same domain, 7 x 5 x 3 = 105 control values.
pub fn rational_annulus() -> Model {
    let [ri, ro, h] = RATIONAL_ANNULUS_SIZE;
    let ku = || with_breaks(3, 0.0, PI, &[0.5 * PI], 2);
    let arc = [
        [-1.0, 0.0],
        [-1.0, -1.0],
        [0.0, -1.0],
        [1.0, -1.0],
        [1.0, 0.0],
    ];
    let aw = [1.0, FRAC_1_SQRT_2, 1.0, FRAC_1_SQRT_2, 1.0];
    let mut coefs = Vec::new();
    let mut weights = Vec::new();
    for z in [h, 0.0] {
        for r in [ri, ro] {
            for (p, w) in arc.iter().zip(aw) {
                coefs.extend([r * p[0], r * p[1], z]);
                weights.push(w);
            }
        }
    }
    let geometry = SplineVolume::new(
        [ku(), uniform(2, 1, 0.0, 1.0), uniform(2, 1, 0.0, 1.0)],
        3,
        coefs,
        Some(weights),
    )
    .expect("annulus is valid");
    let field = field_on(
        &geometry,
        [
            uniform(4, 4, 0.0, PI),
            uniform(4, 2, 0.0, 1.0),
            uniform(3, 1, 0.0, 1.0),
        ],
        |[x, y, z], _| {
            let r2 = x * x + y * y;
            let lame = 20.0 * ri * ri / (ro * ro - ri * ri) * (1.0 + ro * ro / r2);
            lame * (1.0 + 0.25 * x / r2.sqrt()) + 5.0 * z / h - 3.0 * y
        },
    );
    Model {
        blocks: vec![block("rational_annulus".into(), geometry, field)],
        field_name: Some("hoop stress".into()),
    }
}

/// **Left-handed block** (one block): a block 0.5 wide and 0.3 thick, bent through 1.2 radians
/// about the y direction (mean radius 0.8, like a section of a thick ring) and twisted slightly,
/// parametrised with u mirrored (u runs against the bend), so det J < 0 everywhere.
///
/// Order (4, 3, 3), 4 x 2 x 1 elements, 7 x 4 x 3 = 84 control points.
///
/// Field ("scalar", about 10-63): smooth in position, order (4, 4, 4) with 4 x 2 x 2 elements,
/// 7 x 5 x 5 = 175 control values.
pub fn left_handed_block() -> Model {
    let exact = |[u, v, w]: [f64; 3]| {
        let a = 1.0 - u; // the mirror
        let phi = 1.2 * (a - 0.5);
        let r = 0.8 + 0.3 * (w - 0.5);
        let (sn, cs) = sin_cos(phi);
        let y = (v - 0.5) * 0.5;
        // A slight twist: y tilts into the radial direction along the bend.
        let tilt = 0.15 * phi * y;
        [(r + tilt) * sn, y, (r + tilt) * cs - 0.8]
    };
    let geometry = interpolate(
        [
            uniform(4, 4, 0.0, 1.0),
            uniform(3, 2, 0.0, 1.0),
            uniform(3, 1, 0.0, 1.0),
        ],
        exact,
    );
    let field = field_on(
        &geometry,
        [
            uniform(4, 4, 0.0, 1.0),
            uniform(4, 2, 0.0, 1.0),
            uniform(4, 2, 0.0, 1.0),
        ],
        |[x, y, z], _| 30.0 + 40.0 * x * (1.0 - z) + 20.0 * sin(3.0 * y + 1.0) * cos(2.0 * x),
    );
    Model {
        blocks: vec![block("left_handed_block".into(), geometry, field)],
        field_name: Some("scalar".into()),
    }
}

// ---------------------------------------------------------------------------------------------
// Assets.
// ---------------------------------------------------------------------------------------------

/// Writes every built-in model into `dir` (created if missing): `<name>.g2` (the geometry, one
/// GoTools volume per block, in block order), `<name>.field.g2` (the fields, dim 1, the same
/// order) and `README.md` describing them. Returns the written paths. The output is a pure function
/// of this module (byte-identical on every platform); `assets/models` in the repository is
/// generated by `cargo run -p isovox-core --example generate_assets -- assets/models`.
pub fn write_assets(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let mut readme = String::from(README_HEAD);
    for e in &ENTRIES {
        let model = (e.build)();
        let geo = dir.join(format!("{}.g2", e.name));
        std::fs::write(
            &geo,
            g2::write_volumes(model.blocks.iter().map(|b| &b.geometry)),
        )?;
        written.push(geo);
        let fld = dir.join(format!("{}.field.g2", e.name));
        std::fs::write(
            &fld,
            g2::write_volumes(model.blocks.iter().filter_map(|b| b.field.as_ref())),
        )?;
        written.push(fld);
        readme.push_str(&describe(e, &model));
    }
    let path = dir.join("README.md");
    std::fs::write(&path, readme)?;
    written.push(path);
    Ok(written)
}

const README_HEAD: &str = "# Built-in models\n\
\n\
Generated by `cargo run -p isovox-core --example generate_assets -- assets/models` from\n\
`crates/isovox-core/src/builtin.rs`; do not edit. The test `assets_match_the_generator` in\n\
`crates/isovox-core/tests/builtin.rs` fails when these files and the generator drift apart\n\
(`ISOVOX_BLESS=1 cargo test -p isovox-core --test builtin` rewrites them).\n\
\n\
For every model `NAME` there are two GoTools files:\n\
\n\
- `NAME.g2`: the geometry phi, one `700` (SplineVolume) object per block, dim 3.\n\
- `NAME.field.g2`: the scalar field rho, one dim-1 volume per block in the same order, on the\n\
  same parameter domain (often on a different, higher-order basis).\n\
\n\
\"order\" is the GoTools order (degree + 1), per parametric direction (u, v, w). Field ranges\n\
are sampled (a few samples per element), bounding boxes are those of the control points.\n\
\n";

fn describe(e: &Entry, m: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## `{}`\n", e.name);
    let _ = writeln!(s, "{}\n", e.summary);
    let geo: usize = m.num_control_points();
    let fld: usize = m
        .blocks
        .iter()
        .filter_map(|b| b.field.as_ref())
        .map(SplineVolume::num_ctrl)
        .sum();
    let rational = m.blocks.iter().any(|b| b.geometry.is_rational());
    let bb = m.bbox();
    let _ = writeln!(s, "- blocks: {}", m.blocks.len());
    let _ = writeln!(
        s,
        "- geometry: {} control points, {}",
        geo,
        if rational {
            "rational (NURBS)"
        } else {
            "polynomial"
        }
    );
    let _ = writeln!(
        s,
        "- field: \"{}\", {} control values",
        m.field_name.as_deref().unwrap_or("-"),
        fld
    );
    if let Some((lo, hi)) = m.field_range() {
        let _ = writeln!(s, "- field range: {lo:.3} .. {hi:.3}");
    }
    let _ = writeln!(
        s,
        "- bounding box: ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4}), diagonal {:.4}",
        bb.min.x,
        bb.min.y,
        bb.min.z,
        bb.max.x,
        bb.max.y,
        bb.max.z,
        bb.diagonal()
    );
    let _ = writeln!(
        s,
        "\n| block | geometry order | geometry elements | geometry n | field order | field elements | field n |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    let triple = |a: [usize; 3]| format!("{} x {} x {}", a[0], a[1], a[2]);
    let elems = |v: &SplineVolume| triple([0, 1, 2].map(|d| v.knots()[d].elements().len()));
    for b in &m.blocks {
        let (fo, fe, fnn) = match &b.field {
            Some(f) => (triple(f.orders()), elems(f), triple(f.n_ctrl())),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            b.name,
            triple(b.geometry.orders()),
            elems(&b.geometry),
            triple(b.geometry.n_ctrl()),
            fo,
            fe,
            fnn
        );
    }
    s.push('\n');
    s
}
