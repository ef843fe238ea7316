//! The models themselves (the table in the module's doc).

use super::*;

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
    let geometry = interpolate(
        [
            uniform(3, 2, 0.0, 1.0),
            uniform(3, 1, 0.0, 1.0),
            uniform(4, 8, 0.0, 1.0),
        ],
        twisted_bar_map,
    );
    let field = interpolate(
        [
            uniform(4, 3, 0.0, 1.0),
            uniform(4, 2, 0.0, 1.0),
            uniform(4, 8, 0.0, 1.0),
        ],
        twisted_bar_stress,
    );
    Model {
        blocks: vec![block("twisted_bar".into(), geometry, field)],
        field_name: Some("torsion stress".into()),
        vector_name: None,
        derived: None,
    }
}

/// The exact map of [`twisted_bar`] (and of the twisted beams): `(u, v, t)` in the unit cube to
/// the bar's cross-section `(u, v)` at `z = t - 0.5`, rotated by `TWISTED_BAR_TWIST (t - 0.5)`.
pub(super) fn twisted_bar_map([u, v, t]: [f64; 3]) -> [f64; 3] {
    let [w, h, l] = TWISTED_BAR_SIZE;
    let (s, q, z) = ((u - 0.5) * w, (v - 0.5) * h, (t - 0.5) * l);
    let (sn, cs) = sin_cos(TWISTED_BAR_TWIST * (t - 0.5));
    [s * cs - q * sn, s * sn + q * cs, z]
}

/// The torsion-like stress of [`twisted_bar`] at the parameter `(u, v, t)`.
pub(super) fn twisted_bar_stress([u, v, t]: [f64; 3]) -> [f64; 1] {
    // Normalised cross-section coordinates in [-1, 1] and the position along the bar.
    let (a, b, z) = (2.0 * u - 1.0, 2.0 * v - 1.0, t - 0.5);
    let torsion = 60.0 * (0.6 * a * a + 0.4 * b * b) * (1.0 + 0.35 * sin(2.0 * PI * z + 0.5));
    let bending = 25.0 * (0.5 + 0.5 * cos(PI * z)) * 0.5 * (1.0 + a);
    [torsion + bending]
}

/// Reference grid lines of [`multi_block_part`] (before the bend): x, y, z.
pub(super) const PART_X: [f64; 6] = [0.0, 0.2, 0.7, 1.2, 1.7, 2.2];
pub(super) const PART_Y: [f64; 4] = [0.0, 0.35, 0.65, 1.0];
pub(super) const PART_Z: [f64; 4] = [0.0, 0.2, 0.6, 1.0];
/// Elements per grid interval, the same in every block on that interval (so shared faces conform).
pub(super) const PART_X_ELEMS: [usize; 5] = [1, 2, 2, 2, 2];
pub(super) const PART_Y_ELEMS: [usize; 3] = [2, 2, 2];
pub(super) const PART_Z_ELEMS: [usize; 3] = [1, 2, 2];
/// Bend radius of the part (about the y direction).
pub(super) const PART_BEND_RADIUS: f64 = 4.0;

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
pub(super) fn part_bend([x, y, z]: [f64; 3]) -> [f64; 3] {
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
pub(super) fn part_stress([x, y, z]: [f64; 3]) -> f64 {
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
        vector_name: None,
        derived: None,
    }
}

/// Control points and weights of a full circle of radius 1 as 4 rational quadratic quarter arcs
/// (9 points, the last equal to the first), for the knots `[0,0,0,1,1,2,2,3,3,4,4,4] / 4`.
pub(super) fn unit_circle() -> ([[f64; 2]; 9], [f64; 9]) {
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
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
        vector_name: None,
        derived: None,
    }
}
