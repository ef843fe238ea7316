// Batch evaluation and inversion kernels: the GPU side of the GPU-vs-CPU tests, and a probe for
// tools (point queries). One invocation per query.

//#import spline

struct EvalQuery {
    // xyz = parameter, w = block index (as f32, exact for < 2^24 blocks)
    uvw_block: vec4<f32>,
}

struct EvalResult {
    point: vec4<f32>,
    du: vec4<f32>,
    dv: vec4<f32>,
    // xyz = d/dw, w = field value (0 without a field)
    dw_field: vec4<f32>,
}

struct InvertQuery {
    // xyz = model-local point, w = block index
    x_block: vec4<f32>,
    // xyz = seed parameter
    seed: vec4<f32>,
}

struct InvertResult {
    // xyz = parameter, w = distance
    uvw_distance: vec4<f32>,
    // x = iterations, y = status
    info: vec4<u32>,
}

struct EvalParams {
    count: u32,
    max_iters: u32,
    max_halvings: u32,
    tol: f32,
}

@group(1) @binding(0) var<uniform> params: EvalParams;
@group(1) @binding(1) var<storage, read> eval_queries: array<EvalQuery>;
@group(1) @binding(2) var<storage, read_write> eval_results: array<EvalResult>;
@group(1) @binding(3) var<storage, read> invert_queries: array<InvertQuery>;
@group(1) @binding(4) var<storage, read_write> invert_results: array<InvertResult>;

@compute @workgroup_size(64)
fn eval_points(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= params.count {
        return;
    }
    let q = eval_queries[i];
    let b = blocks[u32(q.uvw_block.w)];
    let e = spline_eval(b.geometry, q.uvw_block.xyz, geometry_orders());
    var f = 0.0;
    if b.field.n.w > 0u {
        f = spline_eval(b.field, q.uvw_block.xyz, field_orders()).value.x;
    }
    eval_results[i] = EvalResult(vec4<f32>(e.value, 0.0), vec4<f32>(e.du, 0.0), vec4<f32>(e.dv, 0.0), vec4<f32>(e.dw, f));
}

@compute @workgroup_size(64)
fn invert_points(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= params.count {
        return;
    }
    let q = invert_queries[i];
    let b = blocks[u32(q.x_block.w)];
    let inv = invert_newton(b.geometry, q.x_block.xyz, q.seed.xyz, params.max_iters, params.tol, params.max_halvings);
    invert_results[i] = InvertResult(vec4<f32>(inv.uvw, inv.distance), vec4<u32>(inv.iterations, inv.status, 0u, 0u));
}
