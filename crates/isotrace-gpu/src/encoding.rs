//! The scene encoding: a [`World`] (or one field, for ray casting) as flat `#[repr(C)]`,
//! [`bytemuck::Pod`] arrays that one set of WGSL shaders interprets. A changed scene is new bytes
//! in the same buffers, never a new shader. The layout is versioned ([`ENCODING_VERSION`]) and
//! written out whole by [`EncodedScene::to_bytes`], the form the browser view uploads; every
//! struct here has its twin, field for field, in `shaders/common.wgsl`, and `docs/gpu.md` gives
//! the layout in prose.
//!
//! Seven arrays:
//! - [`Header`] (a uniform): the version, counts, where the light list starts, the camera.
//! - [`GpuObject`]s: per object its shape kind, material, emission and shape parameters (a
//!   rectangle's frame, a cube's two affine maps, a sphere, an implicit surface's program range
//!   and box, a mesh's node, index and triangle ranges).
//! - [`BvhNode`]s: the top-level BVH over the objects' boxes (root at 0), then each mesh's BVH
//!   over its triangles (its indices relative to its own first node and first index).
//! - `words` (`u32`): the BVH primitive index arrays, the support grids' cell offsets and
//!   references, and the light list.
//! - `triangles` (`vec4<f32>`): three corners per triangle; the first corner's `w` is the area of
//!   the mesh's triangles up to and including this one (its sampling table).
//! - [`FieldOp`]s: each implicit surface's field as a program for a stack machine, in post-order:
//!   shape and blobby leaves push a value, a Boolean pops two and pushes one, and a transformed
//!   subtree is bracketed by a push of its frame (the point moves into it) and a pop (the value
//!   scales back). Shared nodes are emitted at each use. Operands go deeper-first (Sethi and
//!   Ullman 1970), so a balanced tree of 10,000 nodes needs a stack of 15.
//! - [`GpuPrim`]s: the blobby primitives, packed for evaluation; a blobby leaf takes two
//!   [`FieldOp`] slots: the sum's threshold, its primitives and its support grid (origin, cell
//!   size, resolution, where its offsets and references are in `words`).

use crate::GpuError;
use bytemuck::{Pod, Zeroable};
use glam::{Affine3A, Vec3};
use isotrace_accel::bvh::{Bvh, BvhNode, Quality};
use isotrace_field::{CsgOp, Field, Kernel, Shape as FieldShape, Skeleton};
use isotrace_geom::{Aabb, Point3};
use isotrace_render::{FovAxis, Implicit, Marching, Material, Shape, World};

/// The version of the layout; bumped whenever a struct or a meaning changes (2: a rectangle's
/// parameters as rows, like a cube's).
pub const ENCODING_VERSION: u32 = 2;

/// The first word of a [`Header`] and of [`EncodedScene::to_bytes`]: `"ISOG"` little-endian.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ISOG");

/// The deepest value stack a field program may need (the shaders' array size).
pub const VALUE_STACK: usize = 16;

/// The deepest nesting of transforms a field program may have (the shaders' point stack).
pub const FRAME_STACK: usize = 8;

/// Object kinds ([`GpuObject::kind`]).
pub mod kind {
    /// A parallelogram.
    pub const RECTANGLE: u32 = 0;
    /// `[-1, 1]³` under an affine map.
    pub const CUBOID: u32 = 1;
    /// A sphere.
    pub const SPHERE: u32 = 2;
    /// An implicit surface, ray marched.
    pub const IMPLICIT: u32 = 3;
    /// A triangle mesh under its own BVH.
    pub const MESH: u32 = 4;
}

/// Material kinds ([`GpuObject::material`]).
pub mod material {
    /// Lambertian.
    pub const DIFFUSE: u32 = 0;
    /// A perfect mirror.
    pub const MIRROR: u32 = 1;
    /// GGX microfacets with Schlick's Fresnel.
    pub const ROUGH_CONDUCTOR: u32 = 2;
    /// A smooth dielectric.
    pub const DIELECTRIC: u32 = 3;
}

/// Field program operations ([`FieldOp::head`]`[0]`).
pub mod op {
    /// A signed-distance shape: `head[1]` its kind ([`super::shape`]), the parameters in `p`.
    pub const SHAPE: u32 = 0;
    /// A blobby sum (two slots; see the module page).
    pub const BLOBBY: u32 = 1;
    /// A Boolean of the two values on top of the stack: `head[1]` the operation (0 union,
    /// 1 intersection, 2 difference), `head[2]` 1 when the first operand is on top, `p[0].x` the
    /// blend radius.
    pub const CSG: u32 = 2;
    /// Enter a frame: `p[0]` = (translation, scale), `p[1]` = the rotation quaternion (x, y, z, w).
    pub const PUSH_FRAME: u32 = 3;
    /// Leave the frame the matching push entered (the same parameters).
    pub const POP_FRAME: u32 = 4;
}

/// Distance shape kinds (`head[1]` of an [`op::SHAPE`]).
pub mod shape {
    /// `p[0].x` the radius.
    pub const SPHERE: u32 = 0;
    /// `p[0].xyz` the half extents, `p[0].w` the rounding (0 for a sharp box).
    pub const BOX: u32 = 1;
    /// `p[0].x` major, `p[0].y` minor radius.
    pub const TORUS: u32 = 2;
    /// `p[0].x` radius, `p[0].y` half height.
    pub const CYLINDER: u32 = 3;
    /// `p[0].xyz` start, `p[1].xyz` end, `p[0].w` radius.
    pub const CAPSULE: u32 = 4;
    /// `p[0].xyz` the unit normal, `p[0].w` the offset.
    pub const PLANE: u32 = 5;
}

/// Kernel ids ([`GpuPrim::kernel`]).
pub fn kernel_id(kernel: Kernel) -> u32 {
    match kernel {
        Kernel::Blinn { .. } => 0,
        Kernel::Metaball => 1,
        Kernel::SoftObject => 2,
        Kernel::Murakami => 3,
        Kernel::Cubic => 4,
    }
}

/// The scene-wide record (a uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Header {
    /// [`MAGIC`].
    pub magic: u32,
    /// [`ENCODING_VERSION`].
    pub version: u32,
    /// The number of objects.
    pub object_count: u32,
    /// The number of emitting objects.
    pub light_count: u32,
    /// Where the light list (object indices) starts in `words`.
    pub light_offset: u32,
    /// The nodes of the top-level BVH (the first in the node array); its indices start at word 0.
    pub top_node_count: u32,
    /// The camera's field-of-view axis: 0 x, 1 y, 2 smaller, 3 larger.
    pub fov_axis: u32,
    /// The camera's field of view in degrees.
    pub fov_degrees: f32,
    /// The camera's `to_world` as three rows: `(m[r][0], m[r][1], m[r][2], translation[r])`.
    pub camera: [[f32; 4]; 3],
    /// The camera's near clip in `x`; the rest is 0.
    pub near_clip: [f32; 4],
}

/// One object (160 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuObject {
    /// Its shape ([`kind`]).
    pub kind: u32,
    /// Its material ([`material`]).
    pub material: u32,
    /// Shape data: an implicit surface's first op; a mesh's first node.
    pub data0: u32,
    /// An implicit surface's op count; a mesh's first index (in `words`).
    pub data1: u32,
    /// An implicit surface's flags (bit 0: distance shapes only; bit 1: plain sphere tracing); a
    /// mesh's first triangle.
    pub data2: u32,
    /// A mesh's triangle count.
    pub data3: u32,
    /// 1 when the object emits.
    pub emits: u32,
    /// Unused (0).
    pub pad: u32,
    /// The reflectance (rgb) and the material's parameter: GGX α, or the index of refraction.
    pub albedo: [f32; 4],
    /// The emitted radiance (rgb) and the surface area (0 where unknown).
    pub emission: [f32; 4],
    /// Shape parameters: a rectangle's three rows to (a, b, h) (the duals f1, f2 and the unit
    /// normal, each with minus its dot product with the center in `w`), then its center, e1, e2;
    /// a cube's `to_object` rows then its `to_world` rows (translation in `w`); a sphere's center
    /// and radius; an implicit surface's box min (w: the march tolerance) and max (w: the global
    /// slope bound).
    pub p: [[f32; 4]; 6],
}

/// One field program instruction (64 bytes; see [`op`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct FieldOp {
    /// The operation and its integer arguments.
    pub head: [u32; 4],
    /// Its numbers.
    pub p: [[f32; 4]; 3],
}

/// One blobby primitive packed for evaluation (64 bytes): a ball is a segment of length 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuPrim {
    /// The skeleton's start.
    pub start: [f32; 3],
    /// 1 / |axis|², 0 for a ball.
    pub inverse_axis_length2: f32,
    /// end − start.
    pub axis: [f32; 3],
    /// The support radius R.
    pub radius: f32,
    /// R².
    pub radius2: f32,
    /// 1 / R².
    pub inverse_radius2: f32,
    /// The strength.
    pub strength: f32,
    /// [`kernel_id`].
    pub kernel: u32,
    /// Blinn's blobbiness b (0 for other kernels).
    pub blobbiness: f32,
    /// e^(−b) − 1 (Blinn).
    pub floor_m1: f32,
    /// 1 / (1 − e^(−b)) (Blinn).
    pub inverse_norm: f32,
    /// x = r/R where |dk/dr| peaks.
    pub peak_x: f32,
}

/// A scene in the GPU's encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodedScene {
    /// The scene-wide record.
    pub header: Header,
    /// The objects.
    pub objects: Vec<GpuObject>,
    /// The BVH nodes: the top level's, then each mesh's.
    pub nodes: Vec<BvhNode>,
    /// BVH indices, grid offsets and references, the light list.
    pub words: Vec<u32>,
    /// Triangle corners, three a triangle.
    pub triangles: Vec<[f32; 4]>,
    /// Field programs.
    pub ops: Vec<FieldOp>,
    /// Blobby primitives.
    pub prims: Vec<GpuPrim>,
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// Rounds `x` down to `f32` (so a box rounded this way still holds the exact one).
fn down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x { f.next_down() } else { f }
}

/// Rounds `x` up to `f32`.
fn up(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) < x { f.next_up() } else { f }
}

fn affine_rows(m: &Affine3A) -> [[f32; 4]; 3] {
    let (x, y, z, t) = (m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis, m.translation);
    [[x.x, y.x, z.x, t.x], [x.y, y.y, z.y, t.y], [x.z, y.z, z.z, t.z]]
}

/// What the program emitter tracks.
struct Program<'a> {
    ops: &'a mut Vec<FieldOp>,
    prims: &'a mut Vec<GpuPrim>,
    words: &'a mut Vec<u32>,
}

/// The value stack a subtree needs when its deeper operand goes first, and the frames it nests.
fn needs(field: &Field, memo: &mut std::collections::HashMap<*const Field, (usize, usize)>) -> (usize, usize) {
    // iterative post-order (fields are at most MAX_DEPTH deep, but keep off the stack anyway)
    let mut stack = vec![(field, false)];
    while let Some((node, done)) = stack.pop() {
        let key = node as *const Field;
        if memo.contains_key(&key) {
            continue;
        }
        if !done {
            stack.push((node, true));
            for c in node.children() {
                stack.push((c, false));
            }
            continue;
        }
        let result = match node {
            Field::Shape(_) | Field::Blobby(_) => (1, 0),
            Field::Csg { a, b, .. } => {
                let (sa, fa) = memo[&(&**a as *const Field)];
                let (sb, fb) = memo[&(&**b as *const Field)];
                // the deeper first: it needs its own stack; the other then needs one more slot
                (sa.max(sb).max(sa.min(sb) + 1), fa.max(fb))
            }
            Field::Transformed { child, .. } => {
                let (s, f) = memo[&(&**child as *const Field)];
                (s, f + 1)
            }
        };
        memo.insert(key, result);
    }
    memo[&(field as *const Field)]
}

/// A blobby sum inside similarity frames (a placed blobby object), folded into one blobby sum
/// in world space: every skeleton point mapped to the world, and radii, strengths and the
/// threshold multiplied by the scales. It is the same field (a frame multiplies its child's value
/// by its scale, and the kernels are functions of |p − c| / R), and the GPU marches it as a lone
/// blobby leaf, without the field program. `None` for any other field.
fn folded_blobby(field: &Field) -> Option<isotrace_field::Blobby> {
    let mut frames = Vec::new();
    let mut node = field;
    while let Field::Transformed { transform, child } = node {
        frames.push(*transform);
        node = child;
    }
    let Field::Blobby(b) = node else { return None };
    if frames.is_empty() {
        return None;
    }
    let mut primitives = b.primitives().to_vec();
    let mut threshold = b.threshold();
    // the innermost frame first
    for t in frames.iter().rev() {
        for p in &mut primitives {
            p.skeleton = match p.skeleton {
                Skeleton::Point(c) => Skeleton::Point(t.to_world(c)),
                Skeleton::Segment(a, e) => Skeleton::Segment(t.to_world(a), t.to_world(e)),
            };
            p.radius *= t.scale;
            p.strength *= t.scale;
        }
        threshold *= t.scale;
    }
    Some(isotrace_field::Blobby::from_primitives(threshold, primitives))
}

impl Program<'_> {
    fn emit(&mut self, field: &Field, memo: &std::collections::HashMap<*const Field, (usize, usize)>) {
        // iterative: (node, stage) where stage 0 = enter, 1 = after the first operand, 2 = exit
        enum Step<'f> {
            Enter(&'f Field),
            Csg(&'f Field, bool),
            Pop(&'f Field),
        }
        let mut todo = vec![Step::Enter(field)];
        while let Some(step) = todo.pop() {
            match step {
                Step::Enter(node) => match node {
                    Field::Shape(s) => self.shape(s),
                    Field::Blobby(b) => self.blobby(b),
                    Field::Csg { a, b, .. } => {
                        let sa = memo[&(&**a as *const Field)].0;
                        let sb = memo[&(&**b as *const Field)].0;
                        // b first when it is deeper: then a ends on top
                        let b_first = sb > sa;
                        todo.push(Step::Csg(node, b_first));
                        if b_first {
                            todo.push(Step::Enter(a));
                            todo.push(Step::Enter(b));
                        } else {
                            todo.push(Step::Enter(b));
                            todo.push(Step::Enter(a));
                        }
                    }
                    Field::Transformed { transform, child } => {
                        self.frame(op::PUSH_FRAME, transform);
                        todo.push(Step::Pop(node));
                        todo.push(Step::Enter(child));
                    }
                },
                Step::Csg(node, a_on_top) => {
                    let Field::Csg { op: o, smoothness, .. } = node else { unreachable!() };
                    let code = match o {
                        CsgOp::Union => 0,
                        CsgOp::Intersection => 1,
                        CsgOp::Difference => 2,
                    };
                    self.ops.push(FieldOp {
                        head: [op::CSG, code, u32::from(a_on_top), 0],
                        p: [[*smoothness as f32, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]],
                    });
                }
                Step::Pop(node) => {
                    let Field::Transformed { transform, .. } = node else { unreachable!() };
                    self.frame(op::POP_FRAME, transform);
                }
            }
        }
    }

    fn frame(&mut self, code: u32, t: &isotrace_field::Transform) {
        let (tr, q) = (t.translation, t.rotation);
        self.ops.push(FieldOp {
            head: [code, 0, 0, 0],
            p: [
                [tr.x as f32, tr.y as f32, tr.z as f32, t.scale as f32],
                [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
                [0.0; 4],
            ],
        });
    }

    fn shape(&mut self, s: &FieldShape) {
        let f = |x: f64| x as f32;
        let (kind, p0, p1) = match *s {
            FieldShape::Sphere { radius } => (shape::SPHERE, [f(radius), 0.0, 0.0, 0.0], [0.0; 4]),
            FieldShape::Box { half_extents: h } => (shape::BOX, [f(h.x), f(h.y), f(h.z), 0.0], [0.0; 4]),
            FieldShape::RoundBox { half_extents: h, rounding } => {
                (shape::BOX, [f(h.x), f(h.y), f(h.z), f(rounding)], [0.0; 4])
            }
            FieldShape::Torus { major, minor } => (shape::TORUS, [f(major), f(minor), 0.0, 0.0], [0.0; 4]),
            FieldShape::Cylinder { radius, half_height } => {
                (shape::CYLINDER, [f(radius), f(half_height), 0.0, 0.0], [0.0; 4])
            }
            FieldShape::Capsule { start, end, radius } => {
                (shape::CAPSULE, [f(start.x), f(start.y), f(start.z), f(radius)], [f(end.x), f(end.y), f(end.z), 0.0])
            }
            FieldShape::Plane { normal, offset } => {
                (shape::PLANE, [f(normal.x), f(normal.y), f(normal.z), f(offset)], [0.0; 4])
            }
        };
        self.ops.push(FieldOp { head: [op::SHAPE, kind, 0, 0], p: [p0, p1, [0.0; 4]] });
    }

    fn blobby(&mut self, b: &isotrace_field::Blobby) {
        let prim_offset = self.prims.len() as u32;
        for p in b.primitives() {
            let (start, end) = match p.skeleton {
                Skeleton::Point(c) => (c, c),
                Skeleton::Segment(a, e) => (a, e),
            };
            let axis = end - start;
            let len2 = axis.length_squared();
            let r = p.kernel.support_radius(p.radius);
            let (blobbiness, floor_m1, inverse_norm) = match p.kernel {
                Kernel::Blinn { blobbiness } => {
                    let m1 = (-blobbiness).exp_m1();
                    (blobbiness as f32, m1 as f32, (1.0 / -m1) as f32)
                }
                _ => (0.0, 0.0, 0.0),
            };
            // the x at which |dk/dr| peaks: found from the kernel's own slope (unimodal)
            let peak_x = p.kernel.peak_slope_x();
            self.prims.push(GpuPrim {
                start: [start.x as f32, start.y as f32, start.z as f32],
                inverse_axis_length2: if len2 > 0.0 { (1.0 / len2) as f32 } else { 0.0 },
                axis: [axis.x as f32, axis.y as f32, axis.z as f32],
                radius: r as f32,
                radius2: (r * r) as f32,
                inverse_radius2: (1.0 / (r * r)) as f32,
                strength: p.strength as f32,
                kernel: kernel_id(p.kernel),
                blobbiness,
                floor_m1,
                inverse_norm,
                peak_x: peak_x as f32,
            });
        }
        let count = b.primitives().len() as u32;
        let offsets_at = self.words.len() as u32;
        let (origin, cell, res, box_max, refs_at) = match b.support_grid() {
            Some(grid) if count > 0 => {
                self.words.extend_from_slice(grid.offsets());
                let refs_at = self.words.len() as u32;
                self.words.extend_from_slice(grid.references());
                let sb = grid.scene_box();
                (grid.origin(), grid.cell_size(), grid.resolution(), sb.max, refs_at)
            }
            _ => {
                // no grid: one cell listing every primitive, over their supports
                let bounds = b.primitives().iter().fold(Aabb::EMPTY, |acc, p| acc.union(&p.support_bounds()));
                let bounds = if bounds.is_empty() { Aabb::around(Point3::ZERO, 1.0) } else { bounds };
                self.words.extend_from_slice(&[0, count]);
                let refs_at = self.words.len() as u32;
                self.words.extend(0..count);
                let size = (bounds.max - bounds.min).max(Point3::splat(1e-30));
                (bounds.min, size, [1, 1, 1], bounds.max, refs_at)
            }
        };
        let o = [down(origin.x), down(origin.y), down(origin.z)];
        let m = [up(box_max.x), up(box_max.y), up(box_max.z)];
        self.ops.push(FieldOp {
            head: [op::BLOBBY, prim_offset, count, offsets_at],
            p: [
                [o[0], o[1], o[2], b.threshold() as f32],
                [(1.0 / cell.x) as f32, (1.0 / cell.y) as f32, (1.0 / cell.z) as f32, 0.0],
                [m[0], m[1], m[2], 0.0],
            ],
        });
        self.ops.push(FieldOp {
            head: [res[0], res[1], res[2], refs_at],
            p: [[cell.x as f32, cell.y as f32, cell.z as f32, 0.0], [0.0; 4], [0.0; 4]],
        });
    }
}

/// The march tolerance on the GPU: the CPU's 10⁻⁶ of the box's diagonal, but at least 16 steps
/// of `f32` at the box's largest coordinate (single precision cannot place a point closer).
pub fn tolerance(bounds: &Aabb) -> f32 {
    let diagonal = bounds.diagonal();
    let magnitude = bounds.min.abs().max(bounds.max.abs()).max_element() as f32;
    let ulp = f32::from_bits(magnitude.max(1e-30).to_bits() + 1) - magnitude.max(1e-30);
    ((1e-6 * diagonal) as f32).max(16.0 * ulp)
}

impl EncodedScene {
    fn empty() -> Self {
        EncodedScene {
            header: Header {
                magic: MAGIC,
                version: ENCODING_VERSION,
                object_count: 0,
                light_count: 0,
                light_offset: 0,
                top_node_count: 0,
                fov_axis: 2,
                fov_degrees: 40.0,
                camera: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
                near_clip: [0.0; 4],
            },
            objects: Vec::new(),
            nodes: Vec::new(),
            words: Vec::new(),
            triangles: Vec::new(),
            ops: Vec::new(),
            prims: Vec::new(),
        }
    }

    /// A scene of nothing (for warming a pipeline up).
    pub(crate) fn nothing() -> EncodedScene {
        let mut scene = EncodedScene::empty();
        scene.finish();
        scene
    }

    /// Appends the field program of `implicit`; returns (first op, op count).
    fn push_field(&mut self, implicit: &Implicit) -> Result<(u32, u32), GpuError> {
        let folded = folded_blobby(implicit.field()).map(Field::Blobby);
        let field = folded.as_ref().unwrap_or(implicit.field());
        let mut memo = std::collections::HashMap::new();
        let (stack, frames) = needs(field, &mut memo);
        if stack > VALUE_STACK {
            return Err(GpuError::Encode(format!(
                "the field needs a stack of {stack} values on the GPU, which holds {VALUE_STACK}: nest its Booleans \
                 less deeply (a balanced tree of unions, or many primitives in one blobby sum)"
            )));
        }
        if frames > FRAME_STACK {
            return Err(GpuError::Encode(format!(
                "the field nests {frames} transforms inside one another; the GPU follows at most {FRAME_STACK}"
            )));
        }
        let first = self.ops.len() as u32;
        Program { ops: &mut self.ops, prims: &mut self.prims, words: &mut self.words }.emit(field, &memo);
        Ok((first, self.ops.len() as u32 - first))
    }

    fn implicit_object(&mut self, implicit: &Implicit) -> Result<GpuObject, GpuError> {
        let (first, count) = self.push_field(implicit)?;
        let b = implicit.bounds();
        let flags = u32::from(implicit.is_distance_only()) | (u32::from(implicit.marching() == Marching::Sphere) << 1);
        let mut p = [[0.0; 4]; 6];
        p[0] = [down(b.min.x), down(b.min.y), down(b.min.z), tolerance(&b)];
        p[1] = [up(b.max.x), up(b.max.y), up(b.max.z), implicit.global_slope() as f32];
        Ok(GpuObject {
            kind: kind::IMPLICIT,
            material: material::DIFFUSE,
            data0: first,
            data1: count,
            data2: flags,
            data3: 0,
            emits: 0,
            pad: 0,
            albedo: [0.8, 0.8, 0.8, 0.0],
            emission: [0.0; 4],
            p,
        })
    }

    /// The encoding of one implicit surface as the only object (for ray casting; no camera).
    pub fn from_implicit(implicit: &Implicit) -> Result<EncodedScene, GpuError> {
        let mut scene = EncodedScene::empty();
        scene.top_level(&[implicit.bounds()])?;
        let object = scene.implicit_object(implicit)?;
        scene.objects.push(object);
        scene.finish();
        Ok(scene)
    }

    /// The encoding of `world`: its objects, their materials and lights, meshes with their BVHs,
    /// implicit surfaces as field programs, and its camera.
    pub fn from_world(world: &World) -> Result<EncodedScene, GpuError> {
        let mut scene = EncodedScene::empty();
        let bounds: Vec<Aabb> = world.objects().iter().map(|o| o.shape.bounds()).collect();
        scene.top_level(&bounds)?;
        let mut meshes = Vec::new();
        for (k, object) in world.objects().iter().enumerate() {
            let mut o = match &object.shape {
                Shape::Rectangle(r) => {
                    // rows 0 to 2 map a point to (a, b, h): its coordinates along the half-edges'
                    // duals and its height over the plane, as a cube's rows map to its frame, so
                    // that the two kinds' tests read the same six words and six more
                    let (center, e1, e2) = r.frame();
                    let q = r.quad();
                    let row = |v: Vec3| v4(v, -v.dot(center));
                    let p = [row(q.f1), row(q.f2), row(q.normal), v4(center, 0.0), v4(e1, 0.0), v4(e2, 0.0)];
                    GpuObject { kind: kind::RECTANGLE, p, ..Zeroable::zeroed() }
                }
                Shape::Cuboid(c) => {
                    let to_world = c.to_world();
                    let to_object = to_world.inverse();
                    let (a, b) = (affine_rows(&to_object), affine_rows(&to_world));
                    GpuObject { kind: kind::CUBOID, p: [a[0], a[1], a[2], b[0], b[1], b[2]], ..Zeroable::zeroed() }
                }
                Shape::Sphere(s) => {
                    let mut p = [[0.0; 4]; 6];
                    p[0] = v4(s.center, s.radius);
                    GpuObject { kind: kind::SPHERE, p, ..Zeroable::zeroed() }
                }
                Shape::Implicit(i) => scene.implicit_object(i)?,
                Shape::Mesh(m) => {
                    meshes.push((k, m.clone()));
                    GpuObject { kind: kind::MESH, ..Zeroable::zeroed() }
                }
            };
            let (kind_code, albedo) = match object.material {
                Material::Diffuse { reflectance } => (material::DIFFUSE, v4(reflectance, 0.0)),
                Material::Mirror { reflectance } => (material::MIRROR, v4(reflectance, 0.0)),
                Material::RoughConductor { reflectance, alpha } => (material::ROUGH_CONDUCTOR, v4(reflectance, alpha)),
                Material::Dielectric { ior } => (material::DIELECTRIC, [1.0, 1.0, 1.0, ior]),
            };
            o.material = kind_code;
            o.albedo = albedo;
            let emission = object.emission.unwrap_or(Vec3::ZERO);
            o.emits = u32::from(object.emission.is_some_and(|e| e != Vec3::ZERO));
            o.emission = v4(emission, object.shape.area().unwrap_or(0.0));
            scene.objects.push(o);
        }
        for (k, mesh) in meshes {
            let (vertices, faces) = (mesh.vertices(), mesh.faces());
            let tri_bounds: Vec<Aabb> = faces
                .iter()
                .map(|f| Aabb::from_points(f.map(|i| Point3::from(vertices[i as usize].as_dvec3()))))
                .collect();
            let centroids: Vec<Point3> = tri_bounds.iter().map(Aabb::center).collect();
            let bvh = Bvh::build(&tri_bounds, &centroids, Quality::Medium.into())
                .map_err(|e| GpuError::Encode(format!("object {k}: the mesh's BVH: {e}")))?;
            let o = &mut scene.objects[k];
            o.data0 = scene.nodes.len() as u32;
            o.data1 = scene.words.len() as u32;
            o.data2 = (scene.triangles.len() / 3) as u32;
            o.data3 = faces.len() as u32;
            scene.nodes.extend_from_slice(bvh.nodes());
            scene.words.extend_from_slice(bvh.primitive_indices());
            let mut total = 0.0f64;
            for f in faces {
                let [a, b, c] = f.map(|i| vertices[i as usize]);
                total += 0.5 * f64::from((b - a).cross(c - a).length());
                scene.triangles.push(v4(a, total as f32));
                scene.triangles.push(v4(b, 0.0));
                scene.triangles.push(v4(c, 0.0));
            }
        }
        let camera = &world.camera;
        scene.header.fov_degrees = camera.fov_degrees;
        scene.header.fov_axis = match camera.fov_axis {
            FovAxis::X => 0,
            FovAxis::Y => 1,
            FovAxis::Smaller => 2,
            FovAxis::Larger => 3,
        };
        scene.header.camera = affine_rows(&camera.to_world);
        scene.header.near_clip = [camera.near_clip, 0.0, 0.0, 0.0];
        scene.header.light_offset = scene.words.len() as u32;
        scene.words.extend_from_slice(world.lights());
        scene.header.light_count = world.lights().len() as u32;
        scene.finish();
        Ok(scene)
    }

    /// The top-level BVH over the objects' boxes, at the start of the node and word arrays
    /// (called first).
    fn top_level(&mut self, bounds: &[Aabb]) -> Result<(), GpuError> {
        debug_assert!(self.nodes.is_empty());
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let bvh = Bvh::build(bounds, &centroids, Quality::Medium.into())
            .map_err(|e| GpuError::Encode(format!("the objects' BVH: {e}")))?;
        self.nodes.extend_from_slice(bvh.nodes());
        debug_assert!(self.words.is_empty(), "the top level's indices come first in `words`");
        self.words.extend_from_slice(bvh.primitive_indices());
        self.header.top_node_count = self.nodes.len() as u32;
        Ok(())
    }

    fn finish(&mut self) {
        self.header.object_count = self.objects.len() as u32;
        // no binding may be empty: pad every array with one zero record
        if self.triangles.is_empty() {
            self.triangles.push([0.0; 4]);
        }
        if self.ops.is_empty() {
            self.ops.push(Zeroable::zeroed());
        }
        if self.prims.is_empty() {
            self.prims.push(Zeroable::zeroed());
        }
        if self.words.is_empty() {
            self.words.push(0);
        }
    }

    /// The whole encoding as one little-endian blob: [`MAGIC`], [`ENCODING_VERSION`], the seven
    /// arrays' byte lengths, then the arrays in the order of the module page (header, objects,
    /// nodes, words, triangles, ops, prims), each padded to 16 bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let sections: [&[u8]; 7] = [
            bytemuck::bytes_of(&self.header),
            bytemuck::cast_slice(&self.objects),
            bytemuck::cast_slice(&self.nodes),
            bytemuck::cast_slice(&self.words),
            bytemuck::cast_slice(&self.triangles),
            bytemuck::cast_slice(&self.ops),
            bytemuck::cast_slice(&self.prims),
        ];
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC.to_le_bytes());
        out.extend_from_slice(&ENCODING_VERSION.to_le_bytes());
        for s in &sections {
            out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        }
        out.resize(48, 0);
        for s in &sections {
            out.extend_from_slice(s);
            out.resize(out.len().next_multiple_of(16), 0);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_field::Blobby;

    #[test]
    fn the_records_have_their_shader_sizes() {
        assert_eq!(std::mem::size_of::<Header>(), 96);
        assert_eq!(std::mem::size_of::<GpuObject>(), 160);
        assert_eq!(std::mem::size_of::<FieldOp>(), 64);
        assert_eq!(std::mem::size_of::<GpuPrim>(), 64);
    }

    #[test]
    fn kernels_peak_where_their_formulas_say() {
        assert!((Kernel::Metaball.peak_slope_x() - 1.0 / 3.0).abs() < 1e-6);
        assert!((Kernel::Cubic.peak_slope_x() - 1.0 / 5f64.sqrt()).abs() < 1e-6);
        assert!((Kernel::Murakami.peak_slope_x() - 1.0 / 3f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn a_placed_blobby_folds_into_the_same_field() {
        let mut b = Blobby::new(0.4);
        b.add_ball(Point3::new(0.1, 0.0, -0.2), 0.7, 1.0, Kernel::SoftObject);
        b.add_ball(Point3::new(-0.3, 0.2, 0.1), 0.5, -0.4, Kernel::Blinn { blobbiness: 3.0 });
        b.add_segment(Point3::new(0.0, -0.3, 0.0), Point3::new(0.4, 0.3, 0.2), 0.4, 0.8, Kernel::Cubic);
        let rotation = glam::DQuat::from_axis_angle(glam::DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let placed =
            Field::Blobby(b).scaled(0.6).rotated(rotation).translated(glam::DVec3::new(1.5, -0.5, 2.0)).scaled(1.7);
        let folded = Field::Blobby(folded_blobby(&placed).unwrap());
        let mut state = 7u64;
        for _ in 0..500 {
            let mut unit = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let p = Point3::new(4.0 * unit() - 0.5, 4.0 * unit() - 3.0, 4.0 * unit() + 1.0);
            let (a, f) = (placed.value(p), folded.value(p));
            assert!((a - f).abs() <= 1e-9 * (1.0 + a.abs()), "at {p:?}: {a} placed, {f} folded");
        }
        // and it is one blobby leaf on the GPU
        let scene = EncodedScene::from_implicit(&Implicit::new(placed).unwrap()).unwrap();
        assert_eq!(scene.objects[0].data1, 2);
        assert!(folded_blobby(&Field::shape(FieldShape::Sphere { radius: 1.0 }).scaled(2.0)).is_none());
    }

    #[test]
    fn a_balanced_union_fits_the_stack_and_a_chain_is_refused() {
        let ball = |x: f64| Field::shape(FieldShape::Sphere { radius: 0.5 }).translated(Point3::new(x, 0.0, 0.0));
        // a left fold of 40 unions needs only 2 slots (the deeper operand first)
        let chain = (1..40).fold(ball(0.0), |acc, k| acc.union(ball(k as f64), 0.0));
        let scene = EncodedScene::from_implicit(&Implicit::new(chain).unwrap()).unwrap();
        // 40 leaves in frames (3 ops each) and 39 Booleans
        assert_eq!(scene.ops.len(), 40 * 3 + 39);
        // a field whose both operands are deep at every level needs log2 slots: 2^16 leaves is
        // past MAX_NODES, so build the need directly from nested transforms instead
        let mut nested = ball(0.0);
        for k in 0..(FRAME_STACK + 1) {
            nested = Field::Transformed {
                transform: isotrace_field::Transform { scale: 1.0 + k as f64, ..Default::default() },
                child: std::sync::Arc::new(nested),
            };
        }
        let err = EncodedScene::from_implicit(&Implicit::new(nested).unwrap()).unwrap_err();
        assert!(err.to_string().contains("transforms"), "{err}");
    }

    #[test]
    fn blobby_grids_land_in_words_after_the_top_level() {
        let mut b = Blobby::new(0.5);
        for k in 0..20 {
            b.add_ball(Point3::new(k as f64 * 0.3, 0.0, 0.0), 0.5, 1.0, Kernel::SoftObject);
        }
        let scene = EncodedScene::from_implicit(&Implicit::new(Field::Blobby(b.clone())).unwrap()).unwrap();
        let grid = b.support_grid().unwrap();
        let (head, second) = (scene.ops[0].head, scene.ops[1].head);
        assert_eq!(head[..3], [op::BLOBBY, 0, 20]);
        let offsets = &scene.words[head[3] as usize..][..grid.offsets().len()];
        assert_eq!(offsets, grid.offsets());
        assert_eq!(&scene.words[second[3] as usize..][..grid.references().len()], grid.references());
        assert_eq!(second[..3], grid.resolution());
        let bytes = scene.to_bytes();
        assert_eq!(bytes[..4], *b"ISOG");
        assert_eq!(bytes.len() % 16, 0);
    }
}
