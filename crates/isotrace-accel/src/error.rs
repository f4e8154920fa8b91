//! What the builders refuse ([`BuildError`]), the input checks every builder shares, and what
//! [`Accelerator::validate`](crate::Accelerator::validate) reports ([`ValidationError`]).
//!
//! Every structure is built from one box and one centroid per primitive; a box with a NaN or
//! infinite coordinate or `min > max`, a centroid that is not finite, or slices of different
//! lengths are refused with the offending primitive named, never a panic.

use isotrace_geom::{Aabb, Point3};

/// Why a structure could not be built (or refitted).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// `bounds` and `centroids` have different lengths.
    #[error("{bounds} bounds but {centroids} centroids")]
    LengthMismatch {
        /// The number of bounds.
        bounds: usize,
        /// The number of centroids.
        centroids: usize,
    },
    /// A box has a NaN or infinite coordinate, or `min > max` on some axis.
    #[error("primitive {index} has bounds that are not finite or are inverted: {bounds:?}")]
    InvalidBounds {
        /// The primitive.
        index: usize,
        /// Its bounds.
        bounds: Aabb,
    },
    /// A centroid has a NaN or infinite coordinate.
    #[error("primitive {index} has a centroid that is not finite: {centroid:?}")]
    InvalidCentroid {
        /// The primitive.
        index: usize,
        /// Its centroid.
        centroid: Point3,
    },
    /// More primitives than the structure's nodes can count.
    #[error("{count} primitives is more than the {limit} this structure can hold")]
    TooManyPrimitives {
        /// The number of primitives given.
        count: usize,
        /// The most the structure can hold.
        limit: usize,
    },
    /// The options are unusable (fewer than 2 bins, a zero leaf size, a negative or NaN cost).
    #[error("invalid build options: {0}")]
    InvalidOptions(&'static str),
}

/// The first broken structural invariant that a structure's
/// [`validate`](crate::Accelerator::validate) found: which structure, and what is wrong.
///
/// Displayed as the structure's name and the problem, e.g. `bvh2: node 3 is not reachable from the root`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{structure}: {problem}")]
pub struct ValidationError {
    /// The structure's name, as [`Accelerator::name`](crate::Accelerator::name) gives it (`"bvh"`,
    /// `"bvh2"`, `"kdtree"`, `"bih"`, `"lazy-bih"`, `"bsp"`, `"grid"`).
    pub structure: &'static str,
    /// The invariant broken.
    pub problem: Invariant,
}

/// A broken structural invariant. Nodes are numbered by their index in the structure's node array
/// (the lazy BIH: in depth-first order of the part built so far; the grid: a cell's linear index);
/// primitives by their index in the bounds the structure was built from.
///
/// The first group is shared by the structures; the rest belong to one structure each (named in
/// their docs).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Invariant {
    /// The structure indexes a different number of primitives from the bounds given.
    #[error("the structure indexes {indexed} primitives but {given} bounds were given")]
    PrimitiveCountMismatch {
        /// Primitives indexed.
        indexed: usize,
        /// Length of the bounds slice.
        given: usize,
    },
    /// No nodes but some primitives, or nodes but no primitives.
    #[error("{nodes} nodes for {primitives} primitives")]
    EmptyMismatch {
        /// Number of nodes.
        nodes: usize,
        /// Number of primitives.
        primitives: usize,
    },
    /// A node's child is out of range or does not come after it (a kd-tree: its above child does not
    /// come after its below child, the next node).
    #[error("node {node} has child {child}, out of range or out of order ({nodes} nodes)")]
    BadChild {
        /// The parent.
        node: usize,
        /// The child's index.
        child: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// A node is the child of two nodes.
    #[error("node {node} is reached twice")]
    NodeShared {
        /// The node.
        node: usize,
    },
    /// A node is not reachable from the root.
    #[error("node {node} is not reachable from the root")]
    NodeUnreachable {
        /// The node.
        node: usize,
    },
    /// A child's box pokes out of its parent's box.
    #[error("node {child}'s box is not inside its parent {parent}'s box")]
    ChildOutsideParent {
        /// The parent.
        parent: usize,
        /// The child.
        child: usize,
    },
    /// A node's range of primitive entries is outside the primitive (or reference) array, or is
    /// empty where the structure allows no empty leaf.
    #[error("node {node} has range {first}..{first}+{count}, empty or beyond the {len} entries")]
    BadLeafRange {
        /// The node.
        node: usize,
        /// Its first entry.
        first: usize,
        /// Its count.
        count: usize,
        /// Length of the array.
        len: usize,
    },
    /// An entry of the primitive index array names a primitive that does not exist.
    #[error("primitive index entry {entry} is {primitive}, beyond {count} primitives")]
    PrimitiveOutOfRange {
        /// Position in the primitive index array.
        entry: usize,
        /// The index stored there.
        primitive: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A node (or cell) references a primitive that does not exist.
    #[error("node {node} references primitive {primitive}, beyond {count} primitives")]
    ReferenceOutOfRange {
        /// The node.
        node: usize,
        /// The reference.
        primitive: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A primitive appears more than once where each must appear once (or twice in one leaf).
    #[error("primitive {primitive} appears more than once")]
    PrimitiveRepeated {
        /// The primitive.
        primitive: u32,
    },
    /// An entry of the primitive index array is covered by no leaf or by two.
    #[error("primitive index entry {entry} is covered by {leaves} leaves, not exactly one")]
    EntryCoverage {
        /// Position in the primitive index array.
        entry: usize,
        /// How many leaves cover it.
        leaves: usize,
    },
    /// A primitive is referenced by no node.
    #[error("primitive {primitive} is referenced by no node")]
    Unreferenced {
        /// The primitive.
        primitive: u32,
    },
    /// A node's box does not hold the box of a primitive it stores.
    #[error("node {node}'s box does not hold primitive {primitive}'s box")]
    PrimitiveOutsideNode {
        /// The node.
        node: usize,
        /// The primitive.
        primitive: u32,
    },
    /// A node references a primitive whose box does not meet the node's region (its box, voxel or
    /// cell).
    #[error("node {node} references primitive {primitive}, whose box does not meet the node's region")]
    ReferenceOutsideNode {
        /// The node.
        node: usize,
        /// The primitive.
        primitive: u32,
    },
    /// Part of a primitive's box lies in a leaf (or cell) that does not reference it: rays would
    /// miss it there.
    #[error("primitive {primitive}'s box reaches into node {node}, which does not reference it")]
    NotCovered {
        /// The primitive.
        primitive: u32,
        /// The leaf or cell missing it.
        node: usize,
    },
    /// A primitive's box pokes out of the structure's outer box (the kd-tree's root voxel, the
    /// grid's box).
    #[error("primitive {primitive}'s box is not inside the structure's outer box")]
    OutsideRoot {
        /// The primitive.
        primitive: u32,
    },
    /// BIH: an interior node's axis is not 0, 1 or 2.
    #[error("node {node} has split axis {axis}")]
    BadAxis {
        /// The node.
        node: usize,
        /// Its axis.
        axis: usize,
    },
    /// BIH: a leaf's primitive's box pokes out of the scene box or a clip plane on the path to the leaf.
    #[error("primitive {primitive} in leaf {node} pokes out of the clip planes on its path or the scene box")]
    PrimitiveOutsideClip {
        /// The leaf.
        node: usize,
        /// The primitive.
        primitive: u32,
    },
    /// Kd-tree: a split plane is not strictly inside its node's voxel (or is NaN).
    #[error("node {node} splits axis {axis} at {split}, not strictly inside its voxel {min}..{max}")]
    SplitOutsideVoxel {
        /// The node.
        node: usize,
        /// Its axis.
        axis: usize,
        /// Its split position.
        split: f32,
        /// The voxel's lower bound on that axis.
        min: f32,
        /// The voxel's upper bound on that axis.
        max: f32,
    },
    /// BSP: a node lists other primitives than the classification from the root puts there.
    #[error(
        "node {node} lists {listed} primitives where the classification puts {expected} (first difference: {primitive})"
    )]
    Misplaced {
        /// The node.
        node: usize,
        /// How many it lists.
        listed: usize,
        /// How many the classification puts there.
        expected: usize,
        /// A primitive in one set and not the other.
        primitive: u32,
    },
    /// Grid: `offsets` has the wrong length, does not start at 0, decreases or does not end at the
    /// number of references.
    #[error("cell offsets are malformed at entry {entry}")]
    BadOffsets {
        /// The first bad entry.
        entry: usize,
    },
    /// Grid: a cell's list is not strictly ascending (a repeat or disorder).
    #[error("cell {cell}'s list is not strictly ascending")]
    UnsortedCell {
        /// The cell (linear index).
        cell: usize,
    },
}

impl Invariant {
    /// This problem, found in the structure named `structure`.
    pub(crate) fn of(self, structure: &'static str) -> ValidationError {
        ValidationError { structure, problem: self }
    }
}

/// The checks the BVH and the BIH (one entry per primitive in their primitive index array) share:
/// `given` bounds for the `indices.len()` primitives indexed, `nodes` exactly when there are
/// primitives, and `indices` a permutation of `0..indices.len()`.
pub(crate) fn check_index_permutation(indices: &[u32], nodes: usize, given: usize) -> Result<(), Invariant> {
    let count = indices.len();
    if count != given {
        return Err(Invariant::PrimitiveCountMismatch { indexed: count, given });
    }
    if (nodes == 0) != (count == 0) {
        return Err(Invariant::EmptyMismatch { nodes, primitives: count });
    }
    let mut seen = vec![false; count];
    for (entry, &primitive) in indices.iter().enumerate() {
        let slot =
            seen.get_mut(primitive as usize).ok_or(Invariant::PrimitiveOutOfRange { entry, primitive, count })?;
        if *slot {
            return Err(Invariant::PrimitiveRepeated { primitive });
        }
        *slot = true;
    }
    Ok(())
}

/// Checks one primitive's box: finite and not inverted.
pub(crate) fn check_bounds(index: usize, b: &Aabb) -> Result<(), BuildError> {
    if b.is_finite() && !b.is_empty() { Ok(()) } else { Err(BuildError::InvalidBounds { index, bounds: *b }) }
}

/// The checks every builder makes: equal lengths, at most `limit` primitives, finite
/// non-inverted boxes and finite centroids.
pub(crate) fn check_inputs(bounds: &[Aabb], centroids: &[Point3], limit: usize) -> Result<(), BuildError> {
    if bounds.len() != centroids.len() {
        return Err(BuildError::LengthMismatch { bounds: bounds.len(), centroids: centroids.len() });
    }
    if bounds.len() > limit {
        return Err(BuildError::TooManyPrimitives { count: bounds.len(), limit });
    }
    for (index, b) in bounds.iter().enumerate() {
        check_bounds(index, b)?;
    }
    for (index, c) in centroids.iter().enumerate() {
        if !c.is_finite() {
            return Err(BuildError::InvalidCentroid { index, centroid: *c });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::{Accelerator, AnyStructure, Invariant, StructureKind};
    use isotrace_geom::{Aabb, Point3};

    #[test]
    fn every_structure_names_itself_in_its_validation_errors() {
        let bounds: Vec<Aabb> = (0..30).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.4)).collect();
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        for name in StructureKind::NAMES {
            let s = AnyStructure::build(name.parse().unwrap(), &bounds, &centroids).unwrap();
            s.validate(&bounds).unwrap();
            let error = s.validate(&bounds[1..]).unwrap_err();
            assert_eq!(error.structure, name);
            assert_eq!(error.problem, Invariant::PrimitiveCountMismatch { indexed: 30, given: 29 });
            assert_eq!(
                error.to_string(),
                format!("{name}: the structure indexes 30 primitives but 29 bounds were given")
            );
        }
    }
}
