//! The field tree: shapes and blobby sums as leaves, combined by constructive solid geometry
//! (Ricci 1973: union = min, intersection = max, difference = max(a, −b)), its smooth versions
//! (the quadratic polynomial smooth minimum), and similarity transforms.
//!
//! Every node has the same convention: φ(p) < 0 inside, > 0 outside, the surface at φ = 0; a blobby
//! leaf enters as φ = τ − F. Every node gives its value, its analytic gradient, a sound
//! [`Interval`] of its values over a box, and a bound on its gradient's length over a box.
//!
//! ```
//! use isotrace_field::{Field, Shape};
//! use isotrace_geom::{Aabb, Point3, Vector3};
//! let part = Field::shape(Shape::Box { half_extents: Vector3::splat(1.0) })
//!     .difference(Field::shape(Shape::Sphere { radius: 1.2 }), 0.0);
//! assert!(part.value(Point3::new(0.95, 0.95, 0.95)) < 0.0); // a corner survives
//! assert!(part.value(Point3::ZERO) > 0.0);                   // the middle is carved away
//! let b = part.value_bounds(&Aabb::around(Point3::splat(5.0), 0.5));
//! assert!(b.lo > 0.0); // that box is surely empty
//! ```
//!
//! Children are shared ([`Arc`]): cloning a node is cheap, and a node used by several others (as
//! scene files allow) is one node in memory. Evaluation still visits it once per use, so every
//! field is held to two limits before it is evaluated ([`Field::validate`]): at most
//! [`MAX_DEPTH`] levels of nesting, which keeps the recursive evaluators within a thread's stack,
//! and at most [`MAX_NODES`] nodes counted once per use, which keeps one evaluation's cost bounded.
//! [`Field::size`] measures both without recursion, and dropping a field of any depth does not
//! recurse either.

use crate::{Blobby, Interval, Shape};
use isotrace_geom::{Aabb, Point3, Rotation, Vector3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Arc, LazyLock};

/// The deepest nesting a field may have: a leaf is one level, each Boolean or transform above it
/// one more. The evaluators recurse once per level; at this depth they use well under 1 MiB of
/// stack, which every thread that evaluates fields has (rayon's workers get 2 MiB).
pub const MAX_DEPTH: usize = 1000;

/// The most nodes a field may have once every shared node is counted at each of its uses (the
/// nodes one evaluation visits). It bounds the cost of each evaluation, and so the time of what
/// evaluates a field many thousand times whatever its size (a scene's bounds, a check): a file of
/// 800 bytes whose nodes each use the one before twice, sixteen deep, has 65,535 uses and took
/// minutes to bound; at this limit it takes seconds. A balanced union of 3,000 placed shapes (9,000
/// nodes) fits; many primitives belong in one blobby leaf, which counts as one node.
pub const MAX_NODES: u64 = 10_000;

/// Refuses a depth past [`MAX_DEPTH`] or a node count (each use counted) past [`MAX_NODES`], with a
/// message that says which limit and why; for builders that track a field's size as they go.
pub fn check_limits(depth: usize, nodes: u64) -> Result<(), String> {
    if depth > MAX_DEPTH {
        return Err(format!(
            "the field nests {depth} levels deep (each Boolean and transform adds one); at most {MAX_DEPTH} are \
             allowed: union many shapes in one Blobby, or in a balanced tree of unions"
        ));
    }
    if nodes > MAX_NODES {
        return Err(format!(
            "the field has {nodes} nodes once each shared node is counted at every use, as evaluation visits \
             them; at most {MAX_NODES} are allowed"
        ));
    }
    Ok(())
}

/// How big a field is ([`Field::size`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldSize {
    /// Levels of nesting: 1 for a leaf.
    pub depth: usize,
    /// Nodes counted once per use, as evaluation visits them (saturating at `u64::MAX`).
    pub nodes: u64,
    /// Distinct nodes in memory (each shared node once).
    pub distinct: usize,
}

/// Points per parallel task in batch evaluation.
const BATCH_CHUNK: usize = 4096;

/// A Boolean operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    /// a ∪ b: min(a, b).
    Union,
    /// a ∩ b: max(a, b).
    Intersection,
    /// a − b: max(a, −b).
    Difference,
}

/// A similarity transform: p_world = translation + rotation · (scale · p_local).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The translation.
    pub translation: Vector3,
    /// The rotation (unit quaternion).
    pub rotation: Rotation,
    /// The uniform scale (> 0); non-uniform scales would break the distance bounds.
    pub scale: f64,
}

impl Default for Transform {
    fn default() -> Self {
        Self { translation: Vector3::ZERO, rotation: Rotation::IDENTITY, scale: 1.0 }
    }
}

impl Transform {
    /// World to local.
    pub fn to_local(&self, p: Point3) -> Point3 {
        self.rotation.inverse() * (p - self.translation) / self.scale
    }

    /// Local to world.
    pub fn to_world(&self, p: Point3) -> Point3 {
        self.translation + self.rotation * (p * self.scale)
    }
}

/// A node of the field tree. φ < 0 inside.
///
/// `Debug` prints at most [`DEBUG_DEPTH`] levels, and `==` compares with a loop (operands shared
/// between the two sides are equal without a look inside), so neither recurses without a bound.
#[derive(Clone)]
pub enum Field {
    /// A signed-distance shape.
    Shape(Shape),
    /// A blobby sum, entering as τ − F.
    Blobby(Blobby),
    /// A Boolean of two nodes; `smoothness` k > 0 blends over a band of width about k.
    Csg {
        /// The operation.
        op: CsgOp,
        /// The blend radius k (0 for the sharp operation).
        smoothness: f64,
        /// The first operand.
        a: Arc<Field>,
        /// The second operand.
        b: Arc<Field>,
    },
    /// A node placed by a similarity transform.
    Transformed {
        /// Local to world.
        transform: Transform,
        /// The node in its local frame.
        child: Arc<Field>,
    },
}

/// The polynomial smooth minimum (quadratic): min(a, b) − h² k / 4, h = max(k − |a − b|, 0) / k.
/// Non-decreasing in both arguments, equal to min when |a − b| ≥ k. Returns the value and the weight
/// of `a` in the gradient.
#[inline]
fn smooth_min(a: f64, b: f64, k: f64) -> (f64, f64) {
    if k <= 0.0 {
        return if a <= b { (a, 1.0) } else { (b, 0.0) };
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    let value = a.min(b) - h * h * k * 0.25;
    // the smaller operand weighs 1 − h/2, the larger h/2
    let weight_a = if a <= b { 1.0 - 0.5 * h } else { 0.5 * h };
    (value, weight_a)
}

/// The levels of a field that `{:?}` prints; deeper operands print as `…`.
pub const DEBUG_DEPTH: usize = 32;

/// A node printed with the levels left to print.
struct Limited<'a>(&'a Field, usize);

impl std::fmt::Debug for Limited<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Limited(node, left) = *self;
        match node {
            Field::Shape(s) => f.debug_tuple("Shape").field(s).finish(),
            Field::Blobby(b) => f.debug_tuple("Blobby").field(b).finish(),
            _ if left == 0 => f.write_str("…"),
            Field::Csg { op, smoothness, a, b } => f
                .debug_struct("Csg")
                .field("op", op)
                .field("smoothness", smoothness)
                .field("a", &Limited(a, left - 1))
                .field("b", &Limited(b, left - 1))
                .finish(),
            Field::Transformed { transform, child } => f
                .debug_struct("Transformed")
                .field("transform", transform)
                .field("child", &Limited(child, left - 1))
                .finish(),
        }
    }
}

impl std::fmt::Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        Limited(self, DEBUG_DEPTH).fmt(f)
    }
}

impl PartialEq for Field {
    fn eq(&self, other: &Field) -> bool {
        let mut pending = vec![(self, other)];
        while let Some((x, y)) = pending.pop() {
            if std::ptr::eq(x, y) {
                continue;
            }
            match (x, y) {
                (Field::Shape(s), Field::Shape(t)) if s == t => {}
                (Field::Blobby(s), Field::Blobby(t)) if s == t => {}
                (
                    Field::Csg { op, smoothness, a, b },
                    Field::Csg { op: op2, smoothness: smoothness2, a: a2, b: b2 },
                ) if op == op2 && smoothness == smoothness2 => pending.extend([(&**a, &**a2), (&**b, &**b2)]),
                (Field::Transformed { transform, child }, Field::Transformed { transform: t2, child: c2 })
                    if transform == t2 =>
                {
                    pending.push((&**child, &**c2))
                }
                _ => return false,
            }
        }
        true
    }
}

/// What [`Drop`] leaves in place of a node's operands while it takes them apart.
static DETACHED: LazyLock<Arc<Field>> = LazyLock::new(|| Arc::new(Field::Shape(Shape::Sphere { radius: 1.0 })));

impl Field {
    /// Moves this node's operands onto `out`, leaving the shared placeholder in their place.
    fn detach_children(&mut self, out: &mut Vec<Arc<Field>>) {
        let mut take = |child: &mut Arc<Field>| {
            if !Arc::ptr_eq(child, &DETACHED) {
                out.push(std::mem::replace(child, Arc::clone(&DETACHED)));
            }
        };
        match self {
            Field::Shape(_) | Field::Blobby(_) => {}
            Field::Csg { a, b, .. } => {
                take(a);
                take(b);
            }
            Field::Transformed { child, .. } => take(child),
        }
    }
}

impl Drop for Field {
    /// Takes the tree apart with a loop: the operands this node alone owns are detached and
    /// dropped one by one, so that even a field nested far past [`MAX_DEPTH`] drops without
    /// recursion (shared operands are only released).
    fn drop(&mut self) {
        if matches!(self, Field::Shape(_) | Field::Blobby(_)) {
            return;
        }
        let mut pending = Vec::new();
        self.detach_children(&mut pending);
        while let Some(child) = pending.pop() {
            if let Ok(mut node) = Arc::try_unwrap(child) {
                node.detach_children(&mut pending);
            }
        }
    }
}

impl From<Shape> for Field {
    fn from(s: Shape) -> Self {
        Field::Shape(s)
    }
}

impl From<Blobby> for Field {
    fn from(b: Blobby) -> Self {
        Field::Blobby(b)
    }
}

impl Field {
    /// A shape leaf.
    pub fn shape(shape: Shape) -> Self {
        Field::Shape(shape)
    }

    fn csg(self, op: CsgOp, other: Field, smoothness: f64) -> Self {
        Field::Csg { op, smoothness, a: Arc::new(self), b: Arc::new(other) }
    }

    /// `self ∪ other`, blended over `smoothness` (0: sharp; negative or NaN is refused by [`Field::validate`]).
    pub fn union(self, other: Field, smoothness: f64) -> Self {
        self.csg(CsgOp::Union, other, smoothness)
    }

    /// `self ∩ other`, blended over `smoothness` (0: sharp).
    pub fn intersection(self, other: Field, smoothness: f64) -> Self {
        self.csg(CsgOp::Intersection, other, smoothness)
    }

    /// `self − other`, blended over `smoothness` (0: sharp).
    pub fn difference(self, other: Field, smoothness: f64) -> Self {
        self.csg(CsgOp::Difference, other, smoothness)
    }

    /// This node placed by `transform` (nested transforms are merged).
    pub fn transformed(self, transform: Transform) -> Self {
        match &self {
            Field::Transformed { transform: inner, child } => {
                let merged = Transform {
                    translation: transform.to_world(inner.translation),
                    rotation: transform.rotation * inner.rotation,
                    scale: transform.scale * inner.scale,
                };
                Field::Transformed { transform: merged, child: Arc::clone(child) }
            }
            _ => Field::Transformed { transform, child: Arc::new(self) },
        }
    }

    /// The node's operands: none for a leaf, two for a Boolean, one for a transform.
    pub fn children(&self) -> impl Iterator<Item = &Field> {
        let (first, second) = match self {
            Field::Shape(_) | Field::Blobby(_) => (None, None),
            Field::Csg { a, b, .. } => (Some(&**a), Some(&**b)),
            Field::Transformed { child, .. } => (Some(&**child), None),
        };
        first.into_iter().chain(second)
    }

    /// The field's depth and node counts, found without recursion in time proportional to its
    /// distinct nodes (a node shared by several others is visited once).
    pub fn size(&self) -> FieldSize {
        // post-order over distinct nodes, keyed by address (the tree is acyclic: an `Arc` cannot
        // come to hold its own ancestor)
        let mut done: HashMap<*const Field, (usize, u64)> = HashMap::new();
        let mut stack: Vec<(&Field, bool)> = vec![(self, false)];
        while let Some((node, children_done)) = stack.pop() {
            let key = node as *const Field;
            if done.contains_key(&key) {
                continue;
            }
            if children_done {
                let (mut depth, mut nodes) = (0, 1u64);
                for c in node.children() {
                    let (d, n) = done[&(c as *const Field)];
                    depth = depth.max(d);
                    nodes = nodes.saturating_add(n);
                }
                done.insert(key, (depth + 1, nodes));
            } else {
                stack.push((node, true));
                stack.extend(node.children().filter(|c| !done.contains_key(&(*c as *const Field))).map(|c| (c, false)));
            }
        }
        let (depth, nodes) = done[&(self as *const Field)];
        FieldSize { depth, nodes, distinct: done.len() }
    }

    /// Refuses a field deeper than [`MAX_DEPTH`] or larger than [`MAX_NODES`] (counted once per
    /// use), the limits that keep its evaluation within the stack and within a bounded time.
    pub fn check_size(&self) -> Result<FieldSize, String> {
        let size = self.size();
        check_limits(size.depth, size.nodes)?;
        Ok(size)
    }

    /// This node moved by `offset`.
    pub fn translated(self, offset: Vector3) -> Self {
        self.transformed(Transform { translation: offset, ..Transform::default() })
    }

    /// This node rotated about the origin.
    pub fn rotated(self, rotation: Rotation) -> Self {
        self.transformed(Transform { rotation, ..Transform::default() })
    }

    /// This node scaled about the origin by `factor` > 0.
    pub fn scaled(self, factor: f64) -> Self {
        self.transformed(Transform { scale: factor, ..Transform::default() })
    }

    /// φ at `p` (negative inside).
    pub fn value(&self, p: Point3) -> f64 {
        match self {
            Field::Shape(s) => s.value(p),
            Field::Blobby(b) => b.threshold() - b.sum(p),
            Field::Csg { op, smoothness, a, b } => {
                let (va, vb) = (a.value(p), b.value(p));
                match op {
                    CsgOp::Union => smooth_min(va, vb, *smoothness).0,
                    CsgOp::Intersection => -smooth_min(-va, -vb, *smoothness).0,
                    CsgOp::Difference => -smooth_min(-va, vb, *smoothness).0,
                }
            }
            Field::Transformed { transform, child } => transform.scale * child.value(transform.to_local(p)),
        }
    }

    /// φ and ∇φ at `p` (∇φ points outward).
    pub fn value_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        match self {
            Field::Shape(s) => s.value_and_gradient(p),
            Field::Blobby(b) => {
                let (f, g) = b.sum_and_gradient(p);
                (b.threshold() - f, -g)
            }
            Field::Csg { op, smoothness, a, b } => {
                let (va, ga) = a.value_and_gradient(p);
                let (vb, gb) = b.value_and_gradient(p);
                match op {
                    CsgOp::Union => {
                        let (v, w) = smooth_min(va, vb, *smoothness);
                        (v, ga * w + gb * (1.0 - w))
                    }
                    CsgOp::Intersection => {
                        let (v, w) = smooth_min(-va, -vb, *smoothness);
                        (-v, ga * w + gb * (1.0 - w))
                    }
                    CsgOp::Difference => {
                        let (v, w) = smooth_min(-va, vb, *smoothness);
                        (-v, ga * w - gb * (1.0 - w))
                    }
                }
            }
            Field::Transformed { transform, child } => {
                let (v, g) = child.value_and_gradient(transform.to_local(p));
                (transform.scale * v, transform.rotation * g)
            }
        }
    }

    /// ∇φ at `p`.
    pub fn gradient(&self, p: Point3) -> Vector3 {
        self.value_and_gradient(p).1
    }

    /// An interval holding φ at every point of the box `b` (sound by construction).
    pub fn value_bounds(&self, b: &Aabb) -> Interval {
        match self {
            // Exact distances are 1-Lipschitz: within half a diagonal of the center's value.
            Field::Shape(s) => Interval::around(s.value(b.center()), 0.5 * b.diagonal()),
            Field::Blobby(blobby) => blobby.sum_bounds(b).subtracted_from(blobby.threshold()),
            Field::Csg { op, smoothness, a, b: other } => {
                let (ia, ib) = (a.value_bounds(b), other.value_bounds(b));
                let k = *smoothness;
                // the smooth minimum is non-decreasing in both arguments
                let smin = |x: f64, y: f64| smooth_min(x, y, k).0;
                match op {
                    CsgOp::Union => Interval::monotone2(ia, ib, smin),
                    CsgOp::Intersection => -Interval::monotone2(-ia, -ib, smin),
                    CsgOp::Difference => -Interval::monotone2(-ia, ib, smin),
                }
            }
            Field::Transformed { transform, child } => {
                let local = b.transformed(|p| transform.to_local(p));
                child.value_bounds(&local).scaled(transform.scale)
            }
        }
    }

    /// A bound on |∇φ| over the box `b` (a local Lipschitz constant).
    pub fn slope_bound(&self, b: &Aabb) -> f64 {
        match self {
            Field::Shape(_) => 1.0,
            Field::Blobby(blobby) => blobby.slope_bound(b),
            // ∇ of a (smooth) min or max is a convex combination of the operands' gradients
            Field::Csg { a, b: other, .. } => a.slope_bound(b).max(other.slope_bound(b)),
            Field::Transformed { transform, child } => child.slope_bound(&b.transformed(|p| transform.to_local(p))),
        }
    }

    /// A bound on |d/ds φ(o + s·d)| for `s` in `[s0, s1]` along the unit direction `d` (a
    /// directional Lipschitz constant over that segment, at most [`Field::slope_bound`] over its
    /// box): 1 for distance shapes, the primitives' directional bounds for blobby sums, the larger
    /// operand's for Booleans (a smooth minimum's gradient is a convex combination of its
    /// operands'), and the child's along the segment in its frame for a similarity transform
    /// (φ scales with the transform as lengths do, so the slope is the same).
    pub fn directional_slope_bound(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> f64 {
        match self {
            Field::Shape(_) => 1.0,
            Field::Blobby(blobby) => blobby.directional_slope_bound(o, d, s0, s1),
            Field::Csg { a, b, .. } => {
                a.directional_slope_bound(o, d, s0, s1).max(b.directional_slope_bound(o, d, s0, s1))
            }
            Field::Transformed { transform, child } => {
                let local_o = transform.to_local(o);
                let local_d = transform.rotation.inverse() * d;
                child.directional_slope_bound(local_o, local_d, s0 / transform.scale, s1 / transform.scale)
            }
        }
    }

    /// The first `s` in `[s0, s1]` (`d` a unit direction) from which φ along `o + s·d` may vary:
    /// φ is constant along `[s0, s)`, and along the whole segment when this is `None`. A blobby
    /// sum is constant outside its primitives' supports; a distance shape nowhere (`s0`); a
    /// Boolean before both operands' entries; a transform maps the segment into its frame.
    pub fn support_entry(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> Option<f64> {
        match self {
            Field::Shape(_) => (s0 <= s1).then_some(s0),
            Field::Blobby(blobby) => blobby.support_entry(o, d, s0, s1),
            Field::Csg { a, b, .. } => match (a.support_entry(o, d, s0, s1), b.support_entry(o, d, s0, s1)) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, y) => x.or(y),
            },
            Field::Transformed { transform, child } => {
                let local_o = transform.to_local(o);
                let local_d = transform.rotation.inverse() * d;
                child
                    .support_entry(local_o, local_d, s0 / transform.scale, s1 / transform.scale)
                    .map(|s| (s * transform.scale).clamp(s0, s1))
            }
        }
    }

    /// A box outside which φ > 0, from the tree's structure (possibly infinite, for a plane).
    /// Smooth unions are grown by their blend radius. See [`Field::surface_bounds`] for a tight one.
    pub fn bounding_box(&self) -> Aabb {
        match self {
            Field::Shape(s) => s.bounds(),
            Field::Blobby(b) => b.support_bounds(),
            Field::Csg { op, smoothness, a, b } => {
                let (ba, bb) = (a.bounding_box(), b.bounding_box());
                match op {
                    CsgOp::Union => ba.union(&bb).expanded(*smoothness),
                    CsgOp::Intersection => ba.intersection(&bb),
                    CsgOp::Difference => ba,
                }
            }
            Field::Transformed { transform, child } => child.bounding_box().transformed(|p| transform.to_world(p)),
        }
    }

    /// A tight box around the solid: [`Field::bounding_box`] refined by discarding, `depth` levels
    /// deep, the octree cells whose [`Field::value_bounds`] are positive. `None` when the solid is
    /// unbounded (the tree holds a plane that nothing bounds) or provably empty.
    pub fn surface_bounds(&self, depth: u32) -> Option<Aabb> {
        let start = self.bounding_box();
        if start.is_empty() || !start.is_finite() {
            return None;
        }
        fn refine(f: &Field, cell: Aabb, depth: u32, out: &mut Aabb) {
            if f.value_bounds(&cell).is_positive() {
                return;
            }
            if depth == 0 || out.min.cmple(cell.min).all() && out.max.cmpge(cell.max).all() {
                *out = out.union(&cell);
                return;
            }
            for octant in cell.octants() {
                refine(f, octant, depth - 1, out);
            }
        }
        let mut out = Aabb::EMPTY;
        refine(self, start, depth, &mut out);
        (!out.is_empty()).then_some(out)
    }

    /// φ at every point, on all cores; `out` must be as long as `points`.
    pub fn values(&self, points: &[Point3], out: &mut [f64]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        out.par_chunks_mut(BATCH_CHUNK).zip(points.par_chunks(BATCH_CHUNK)).for_each(|(o, p)| {
            for (o, &p) in o.iter_mut().zip(p) {
                *o = self.value(p);
            }
        });
    }

    /// ∇φ at every point, on all cores; `out` must be as long as `points`.
    pub fn gradients(&self, points: &[Point3], out: &mut [Vector3]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        out.par_chunks_mut(BATCH_CHUNK).zip(points.par_chunks(BATCH_CHUNK)).for_each(|(o, p)| {
            for (o, &p) in o.iter_mut().zip(p) {
                *o = self.gradient(p);
            }
        });
    }

    /// Checks the field's size ([`Field::check_size`]), then every leaf and operator (the error
    /// names the path to the bad node).
    pub fn validate(&self) -> Result<(), String> {
        self.check_size()?;
        self.validate_nodes()
    }

    /// [`Field::validate`] below the size check (recursion bounded by [`MAX_DEPTH`]).
    fn validate_nodes(&self) -> Result<(), String> {
        match self {
            Field::Shape(s) => s.validate(),
            Field::Blobby(b) => b.validate(),
            Field::Csg { smoothness, a, b, .. } => {
                if !smoothness.is_finite() || *smoothness < 0.0 {
                    return Err(format!("smoothness must be a finite number ≥ 0, got {smoothness}"));
                }
                a.validate_nodes().map_err(|e| format!("first operand: {e}"))?;
                b.validate_nodes().map_err(|e| format!("second operand: {e}"))
            }
            Field::Transformed { transform, child } => {
                if !(transform.scale.is_finite() && transform.scale > 0.0) {
                    return Err(format!("scale must be a positive finite number, got {}", transform.scale));
                }
                if !transform.translation.is_finite() || !transform.rotation.is_finite() {
                    return Err("transform must be finite numbers".into());
                }
                child.validate_nodes()
            }
        }
    }

    /// Forces every blobby leaf to build its spatial index now (it is otherwise built on first use).
    pub fn prepare(&self) {
        match self {
            Field::Shape(_) => {}
            Field::Blobby(b) => {
                b.sum(Point3::ZERO);
            }
            Field::Csg { a, b, .. } => {
                a.prepare();
                b.prepare();
            }
            Field::Transformed { child, .. } => child.prepare(),
        }
    }
}
