// The model on the GPU: the block table, knots and homogeneous control values.
// Bound at group 0 by every kernel that evaluates splines.
//
// The structs are gpu_types.rs `GpuSpline`, `GpuBlock`, `GpuModelInfo` and `GpuElement`, their
// layouts held by crates/isovox-gpu/tests/layouts.rs.

// One tensor-product spline (a block's geometry or its field).
struct SplineDesc {
    // control points per direction; w = components (3 geometry, 1 field)
    n: vec4<u32>,
    // order per direction; w = 1 if rational
    order: vec4<u32>,
    // offsets of the three knot vectors in `knots`; w = offset of the first control value in `coefs`
    offs: vec4<u32>,
}

struct Block {
    geometry: SplineDesc,
    // field.n.w == 0 when the block has no field
    field: SplineDesc,
    // bounding box of the control points (model-local coordinates), w unused
    bbox_min: vec4<f32>,
    bbox_max: vec4<f32>,
    // per face the face across its interface, `block << 6 | face << 3 | map` (topology.rs
    // `FaceMap::code`), or NO_NEIGHBOUR; [6] the block's conforming component
    topology: array<u32, 8>,
}

const NO_NEIGHBOUR: u32 = 0xffffffffu;

struct ModelInfo {
    // number of blocks; y = number of elements in `elements`
    counts: vec4<u32>,
    // model size (bounding-box diagonal) in x; field range in y, z
    scale: vec4<f32>,
}

// A Bezier element of a block: the bounding box of its active control points (xyz) with its
// block index in min.w (as bits), and its parameter box centre in centre.xyz.
struct Element {
    bbox_min: vec4<f32>,
    bbox_max: vec4<f32>,
    centre: vec4<f32>,
}

@group(0) @binding(0) var<uniform> model_info: ModelInfo;
@group(0) @binding(1) var<storage, read> blocks: array<Block>;
@group(0) @binding(2) var<storage, read> knots: array<f32>;
// Homogeneous control values: (w*x, w*y, w*z, w) for geometry, (w*f, 0, 0, w) for fields, as the
// bits of their f32s in rows of COEF_TEXELS_WIDTH texels (gpu_types.rs `PackedModel::coef_texels`).
// A texture, not storage: on lavapipe a texel fetch gathers the eight lanes of a SIMD group at
// once, a storage read loads them one by one, and an evaluation's time is its reads.
@group(0) @binding(3) var coef_texels: texture_2d<u32>;
const COEF_TEXELS_WIDTH: u32 = 4096u;
@group(0) @binding(4) var<storage, read> elements: array<Element>;

// Control value i (`PackedModel::coefs[i]`).
fn coef(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(coef_texels, vec2<u32>(i % COEF_TEXELS_WIDTH, i / COEF_TEXELS_WIDTH), 0));
}
