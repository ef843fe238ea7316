// Derived fields and the field a block shows: derived.rs and voxel.rs `shown_field` line for
// line. A derived field (`DERIVED`, an override constant in spline.wgsl; 0 compiles it out) is
// computed from the splines at the point: det J and the scaled Jacobian from phi's first
// derivatives, the gradient magnitude from those and the field's, the magnitude from the vector
// field the block's field slot then holds (model.rs `Block::field_spline`).

//#import spline

// derived.rs `DerivedField::kernel_id` (tests/layouts.rs holds them to it).
const DERIVED_DET_JACOBIAN: u32 = 1u;
const DERIVED_SCALED_JACOBIAN: u32 = 2u;
const DERIVED_GRADIENT_MAGNITUDE: u32 = 3u;
const DERIVED_MAGNITUDE: u32 = 4u;

// derived.rs `DERIVED_STEP`: the central differences' step, of each direction's domain.
const DERIVED_STEP: f32 = 1e-3;

// derived.rs `derived_value`: the derived field of block `b` at `uvw` (clamped to the domain).
fn derived_value(b: Block, uvw_in: vec3<f32>) -> f32 {
    let uvw = clamp_param(b.geometry, uvw_in);
    if DERIVED == DERIVED_MAGNITUDE {
        // Of the vector field alone: the geometry is not evaluated.
        if b.field.n.w == 0u {
            return 0.0;
        }
        return length(spline_eval(b.field, uvw, field_orders()).value);
    }
    let g = spline_eval(b.geometry, uvw, geometry_orders());
    let j = mat3x3<f32>(g.du, g.dv, g.dw);
    let det = determinant(j);
    if DERIVED == DERIVED_DET_JACOBIAN {
        return det;
    }
    if DERIVED == DERIVED_SCALED_JACOBIAN {
        let n = length(g.du) * length(g.dv) * length(g.dw);
        return select(0.0, clamp(det / select(1.0, n, n > 0.0), -1.0, 1.0), n > 0.0);
    }
    if b.field.n.w == 0u || det == 0.0 {
        return 0.0;
    }
    // raycast.rs `world_gradient`: J^-T grad_u rho.
    let f = spline_eval(b.field, uvw, field_orders());
    return length(inverse3(transpose(j), det) * vec3<f32>(f.du.x, f.dv.x, f.dw.x));
}

// derived.rs `derived_gradient`: the derived field and its parameter gradient (yzw) by central
// differences, one-sided where the step leaves the domain. One evaluation site for the seven
// points (the centre, then -h and +h per direction): each site is code every sample runs.
fn derived_gradient(b: Block, uvw: vec3<f32>) -> vec4<f32> {
    let s = b.geometry;
    let lo = vec3<f32>(domain_lo(s, 0u), domain_lo(s, 1u), domain_lo(s, 2u));
    let hi = vec3<f32>(domain_hi(s, 0u), domain_hi(s, 1u), domain_hi(s, 2u));
    let h = DERIVED_STEP * (hi - lo);
    var centre = 0.0;
    var minus = vec3<f32>(0.0);
    var plus = vec3<f32>(0.0);
    var span = vec3<f32>(0.0);
    for (var i = 0u; i < 7u; i++) {
        let k = (i + 1u) / 2u;
        let e = vec3<f32>(select(0.0, 1.0, k == 1u), select(0.0, 1.0, k == 2u), select(0.0, 1.0, k == 3u));
        let up = (i & 1u) == 0u;
        let p = clamp(uvw + select(-1.0, 1.0, up) * h * e, lo, hi);
        let v = derived_value(b, p);
        if i == 0u {
            centre = v;
        } else if up {
            plus += e * v;
            span += e * dot(p - uvw, e);
        } else {
            minus += e * v;
            span -= e * dot(p - uvw, e);
        }
    }
    let g = select(vec3<f32>(0.0), (plus - minus) / select(vec3<f32>(1.0), span, span > vec3<f32>(0.0)), span > vec3<f32>(0.0));
    return vec4<f32>(centre, g);
}

// voxel.rs `shown_field`: the field a block shows at uvw: the derived field, else its field, or
// the parameter w normalised to its domain (the voxelizer and the ray-caster alike).
fn shown_field(b: Block, uvw: vec3<f32>) -> f32 {
    if DERIVED != 0u {
        return derived_value(b, uvw);
    }
    if b.field.n.w > 0u {
        return spline_eval(b.field, uvw, field_orders()).value.x;
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return (uvw.z - lo) / (hi - lo);
}

// voxel.rs `shown_field_gradient`: the shown field and its parameter gradient (yzw).
fn shown_field_grad(b: Block, uvw: vec3<f32>) -> vec4<f32> {
    if DERIVED != 0u {
        return derived_gradient(b, uvw);
    }
    if b.field.n.w > 0u {
        let e = spline_eval(b.field, uvw, field_orders());
        return vec4<f32>(e.value.x, e.du.x, e.dv.x, e.dw.x);
    }
    let lo = domain_lo(b.geometry, 2u);
    let hi = domain_hi(b.geometry, 2u);
    return vec4<f32>((uvw.z - lo) / (hi - lo), 0.0, 0.0, 1.0 / (hi - lo));
}
