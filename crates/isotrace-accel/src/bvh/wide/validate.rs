//! The wide BVH's invariants, checked ([`WideBvh`]'s `validate`).

use super::{EMPTY_LANE, LEAF_BIT, WIDTH, WideBvh};
use isotrace_geom::Aabb;

impl WideBvh {
    /// The invariants: every node reached once from the root, children after their parents, lane
    /// boxes inside their parent lane's box, leaf ranges in the index array, every primitive in
    /// exactly one leaf and inside its leaf's box; for a [`WideBvh::split`] tree, every primitive in
    /// at least one leaf, never twice in one, and each leaf's box meeting the box of each of its
    /// primitives (its part's box is not known after the build).
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), WideValidationError> {
        let n = WideBvh::primitive_count(self);
        let entries = self.primitive_indices.len();
        if bounds.len() != n {
            return Err(WideValidationError(format!("{n} primitives indexed but {} bounds given", bounds.len())));
        }
        if self.nodes.is_empty() {
            return if n == 0 { Ok(()) } else { Err(WideValidationError(format!("no nodes for {n} primitives"))) };
        }
        let mut reached = vec![false; self.nodes.len()];
        let mut seen = vec![false; n];
        let mut covered = 0usize;
        reached[0] = true;
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(WideValidationError(format!("node {i} is not reached from the root")));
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
                        return Err(WideValidationError(format!(
                            "node {i} lane {lane}: leaf range {first}+{count} of {entries}"
                        )));
                    }
                    let entries = &self.primitive_indices[first..first + count];
                    for (k, &p) in entries.iter().enumerate() {
                        let p = p as usize;
                        if p >= n || (!self.split && std::mem::replace(&mut seen[p], true)) {
                            return Err(WideValidationError(format!("primitive {p} is out of range or in two leaves")));
                        }
                        seen[p] = true;
                        let b = &bounds[p];
                        if self.split {
                            if entries[..k].contains(&(p as u32)) {
                                return Err(WideValidationError(format!(
                                    "node {i} lane {lane}: primitive {p} twice in one leaf"
                                )));
                            }
                            if !lane_box.overlaps(b) {
                                return Err(WideValidationError(format!(
                                    "node {i} lane {lane}: box {lane_box:?} does not meet primitive {p}'s {b:?}"
                                )));
                            }
                        } else if !(lane_box.min.cmple(b.min).all() && lane_box.max.cmpge(b.max).all()) {
                            return Err(WideValidationError(format!(
                                "node {i} lane {lane}: box {lane_box:?} does not hold primitive {p}'s {b:?}"
                            )));
                        }
                    }
                    covered += count;
                } else {
                    let c = child as usize;
                    if c <= i || c >= self.nodes.len() || std::mem::replace(&mut reached[c], true) {
                        return Err(WideValidationError(format!(
                            "node {i} lane {lane}: child {c} is out of order, out of range or shared"
                        )));
                    }
                    for l in (0..WIDTH).filter(|&l| self.nodes[c].child[l] != EMPTY_LANE) {
                        let inner = self.nodes[c].lane_box(l);
                        if !(lane_box.min.cmple(inner.min).all() && lane_box.max.cmpge(inner.max).all()) {
                            return Err(WideValidationError(format!(
                                "node {i} lane {lane}: box does not hold child {c} lane {l}"
                            )));
                        }
                    }
                }
            }
        }
        if self.split {
            if let Some(p) = seen.iter().position(|&s| !s) {
                return Err(WideValidationError(format!("primitive {p} is in no leaf")));
            }
        } else if covered != n {
            return Err(WideValidationError(format!("leaves hold {covered} entries, {n} expected")));
        }
        Ok(())
    }
}

/// The first broken invariant [`WideBvh`]'s `validate` found, described.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("wide BVH: {0}")]
pub struct WideValidationError(pub String);
