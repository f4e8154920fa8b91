//! The wide BVH's invariants, checked ([`WideBvh`]'s `validate`).

use super::{EMPTY_LANE, LEAF_BIT, WIDTH, WideBvh};
use crate::error::Invariant;
use isotrace_geom::Aabb;

impl WideBvh {
    /// The invariants: every node reached once from the root, children after their parents, lane
    /// boxes inside their parent lane's box, leaf ranges in the index array, every primitive in
    /// exactly one leaf and inside its leaf's box; for a [`WideBvh::is_split`] tree, every primitive in
    /// at least one leaf, never twice in one, and each leaf's box meeting the box of each of its
    /// primitives (its part's box is not known after the build).
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        let n = WideBvh::primitive_count(self);
        let entries = self.primitive_indices.len();
        if bounds.len() != n {
            return Err(Invariant::PrimitiveCountMismatch { indexed: n, given: bounds.len() });
        }
        if self.nodes.is_empty() {
            return if n == 0 { Ok(()) } else { Err(Invariant::EmptyMismatch { nodes: 0, primitives: n }) };
        }
        let mut reached = vec![false; self.nodes.len()];
        let mut seen = vec![false; n];
        reached[0] = true;
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(Invariant::NodeUnreachable { node: i });
            }
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE {
                    continue;
                }
                let lane_box = node.lane_box(lane);
                if child & LEAF_BIT != 0 {
                    let first = (child & !LEAF_BIT) as usize;
                    let count = node.count[lane] as usize;
                    if count == 0 || first + count > entries {
                        return Err(Invariant::BadLeafRange { node: i, first, count, len: entries });
                    }
                    let entries = &self.primitive_indices[first..first + count];
                    for (k, &p) in entries.iter().enumerate() {
                        let p = p as usize;
                        if p >= n {
                            return Err(Invariant::ReferenceOutOfRange { node: i, primitive: p as u32, count: n });
                        }
                        if !self.split && std::mem::replace(&mut seen[p], true) {
                            return Err(Invariant::PrimitiveRepeated { primitive: p as u32 });
                        }
                        seen[p] = true;
                        let b = &bounds[p];
                        if self.split {
                            if entries[..k].contains(&(p as u32)) {
                                return Err(Invariant::PrimitiveRepeated { primitive: p as u32 });
                            }
                            if !lane_box.overlaps(b) {
                                return Err(Invariant::ReferenceOutsideNode { node: i, primitive: p as u32 });
                            }
                        } else if !(lane_box.min.cmple(b.min).all() && lane_box.max.cmpge(b.max).all()) {
                            return Err(Invariant::PrimitiveOutsideNode { node: i, primitive: p as u32 });
                        }
                    }
                } else {
                    let c = child as usize;
                    if c <= i || c >= self.nodes.len() {
                        return Err(Invariant::BadChild { node: i, child: c, nodes: self.nodes.len() });
                    }
                    if std::mem::replace(&mut reached[c], true) {
                        return Err(Invariant::NodeShared { node: c });
                    }
                    for l in (0..WIDTH).filter(|&l| self.nodes[c].child[l] != EMPTY_LANE) {
                        let inner = self.nodes[c].lane_box(l);
                        if !(lane_box.min.cmple(inner.min).all() && lane_box.max.cmpge(inner.max).all()) {
                            return Err(Invariant::ChildOutsideParent { parent: i, child: c });
                        }
                    }
                }
            }
        }
        // every entry is in range and, unless split, seen once: a primitive not seen is in no leaf
        if let Some(p) = seen.iter().position(|&s| !s) {
            return Err(Invariant::Unreferenced { primitive: p as u32 });
        }
        Ok(())
    }
}
