// isotrace GPU renderer: the scene encoding's records and bindings (encoding version 2).
// Every struct here is its Rust twin in crates/isotrace-gpu/src/encoding.rs, field for field.

// "No hit": a distance larger than any scene (shaders do not rely on infinities).
const BIG: f32 = 3.0e38;
const PI: f32 = 3.14159265358979;
const INV_PI: f32 = 0.318309886183791;

const KIND_RECTANGLE: u32 = 0u;
const KIND_CUBOID: u32 = 1u;
const KIND_SPHERE: u32 = 2u;
const KIND_IMPLICIT: u32 = 3u;
const KIND_MESH: u32 = 4u;

const MAT_DIFFUSE: u32 = 0u;
const MAT_MIRROR: u32 = 1u;
const MAT_ROUGH: u32 = 2u;
const MAT_DIELECTRIC: u32 = 3u;

const OP_SHAPE: u32 = 0u;
const OP_BLOBBY: u32 = 1u;
const OP_CSG: u32 = 2u;
const OP_PUSH: u32 = 3u;
const OP_POP: u32 = 4u;

// The render pipeline's specialization on what the scene holds (crates/isotrace-gpu/src/variant.rs).
// This source, with every line below as it stands, renders any scene; a variant is this source
// with some of these lines rewritten by the host (`false` for a kind, a material or an emitter
// the scene does not hold; `true` for LINEAR_SCAN; an integrator's number), so that code the
// scene never runs is not compiled into its pipeline. On a software GPU that matters: lavapipe
// executes both sides of every branch whose condition it cannot prove the same for all lanes,
// and every iteration of a loop holds all of its body, so code costs its time whether a ray
// takes it or not. (A pipeline-overridable constant did not remove the code on lavapipe.) The
// ray casting entry point calls the march directly and ignores them.
const HAS_RECTANGLE: bool = true;
const HAS_CUBOID: bool = true;
const HAS_SPHERE: bool = true;
const HAS_IMPLICIT: bool = true;
const HAS_MESH: bool = true;
const HAS_DIFFUSE: bool = true;
const HAS_MIRROR: bool = true;
const HAS_ROUGH: bool = true;
const HAS_DIELECTRIC: bool = true;
// the kinds of the emitters (lights are sampled by these)
const EMITS_RECTANGLE: bool = true;
const EMITS_CUBOID: bool = true;
const EMITS_SPHERE: bool = true;
const EMITS_MESH: bool = true;
// the fields: the distance shapes (shape::SPHERE ..= PLANE) and kernels (kernel_id's order)
const SHAPE_SPHERE: bool = true;
const SHAPE_BOX: bool = true;
const SHAPE_TORUS: bool = true;
const SHAPE_CYLINDER: bool = true;
const SHAPE_CAPSULE: bool = true;
const SHAPE_PLANE: bool = true;
const KERNEL_BLINN: bool = true;
const KERNEL_METABALL: bool = true;
const KERNEL_SOFT: bool = true;
const KERNEL_MURAKAMI: bool = true;
const KERNEL_CUBIC: bool = true;
// a field that is not a lone blobby sum or shape (the stack machine), with blobby sums among its
// leaves, with frames
const FIELD_PROGRAMS: bool = true;
const PROGRAM_BLOBBY: bool = true;
const PROGRAM_FRAMES: bool = true;
// every object tested in turn instead of the top-level BVH (scenes of at most SCAN_OBJECTS
// objects, which the scan reads from the uniform copy `scan_objects`)
const LINEAR_SCAN: bool = false;
const SCAN_OBJECTS: u32 = 16u;
// the integrator (Params.integrator's numbers), ANY_INTEGRATOR for the one in the parameters
const ANY_INTEGRATOR: u32 = 255u;
const INTEGRATOR: u32 = 255u;

const VALUE_STACK: u32 = 16u;
const FRAME_STACK: u32 = 8u;

struct Header {
    magic: u32,
    version: u32,
    object_count: u32,
    light_count: u32,
    light_offset: u32,
    top_node_count: u32,
    fov_axis: u32,
    fov_degrees: f32,
    camera: array<vec4<f32>, 3>,
    near_clip: vec4<f32>,
}

struct Object {
    kind: u32,
    material: u32,
    data0: u32,
    data1: u32,
    data2: u32,
    data3: u32,
    emits: u32,
    pad: u32,
    albedo: vec4<f32>,
    emission: vec4<f32>,
    p: array<vec4<f32>, 6>,
}

struct BvhNode {
    min: vec3<f32>,
    index: u32,
    max: vec3<f32>,
    count_or_axis: u32,
}

struct FieldOp {
    head: vec4<u32>,
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
}

struct Prim {
    start: vec3<f32>,
    inverse_axis_length2: f32,
    axis: vec3<f32>,
    radius: f32,
    radius2: f32,
    inverse_radius2: f32,
    strength: f32,
    kernel: u32,
    blobbiness: f32,
    floor_m1: f32,
    inverse_norm: f32,
    peak_x: f32,
}

// What one dispatch does (a uniform, not part of the scene).
struct Params {
    width: u32,
    height: u32,
    // the first row of this dispatch, and how many
    row_start: u32,
    rows: u32,
    // samples sample_start .. sample_start + sample_count of every pixel
    sample_start: u32,
    sample_count: u32,
    seed: u32,
    // 0 path, 1 light-only, 2 bsdf-only, 3 preview, 4 normals
    integrator: u32,
    // the most path segments, 0 for no limit
    max_depth: u32,
    // the pixel strata: columns, rows, cells, permutation mask and half its bits
    strata_columns: u32,
    strata_rows: u32,
    strata_cells: u32,
    strata_mask: u32,
    strata_half: u32,
    // rays to cast (the raycast entry point)
    ray_count: u32,
    pad0: u32,
    tan_x: f32,
    tan_y: f32,
    pad1: f32,
    pad2: f32,
}

@group(0) @binding(0) var<uniform> header: Header;
@group(0) @binding(1) var<storage, read> objects: array<Object>;
@group(0) @binding(2) var<storage, read> nodes: array<BvhNode>;
@group(0) @binding(3) var<storage, read> words: array<u32>;
@group(0) @binding(4) var<storage, read> triangles: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> ops: array<FieldOp>;
@group(0) @binding(6) var<storage, read> prims: array<Prim>;
@group(0) @binding(7) var<uniform> params: Params;
// The first SCAN_OBJECTS objects again (zeros past the scene's), for the linear scan of the
// render entry point: all lanes read the same object at once, which a GPU serves from its
// constant cache and a software GPU loads without its storage buffers' per-lane bounds checks.
@group(0) @binding(12) var<uniform> scan_objects: array<Object, SCAN_OBJECTS>;

// A hit: t (BIG for none), the unit outward normal, the object.
struct Hit {
    t: f32,
    normal: vec3<f32>,
    object: u32,
}

fn no_hit() -> Hit {
    return Hit(BIG, vec3<f32>(0.0), 0u);
}

// The slab test of a ray against a box: (enter, leave), enter > leave for a miss.
fn slab(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, inv: vec3<f32>) -> vec2<f32> {
    let a = (lo - o) * inv;
    let b = (hi - o) * inv;
    let near = min(a, b);
    let far = max(a, b);
    return vec2<f32>(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

// 1 / d with zero components replaced by a tiny number of the same sign.
fn safe_inverse(d: vec3<f32>) -> vec3<f32> {
    let tiny = vec3<f32>(1e-30);
    let s = select(vec3<f32>(-1.0), vec3<f32>(1.0), d >= vec3<f32>(0.0));
    return 1.0 / select(d, s * tiny, abs(d) < tiny);
}

// The rotation of v by the unit quaternion q (x, y, z, w).
fn rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let u = q.xyz;
    return v + 2.0 * cross(u, cross(u, v) + q.w * v);
}

fn conjugate(q: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(-q.xyz, q.w);
}
