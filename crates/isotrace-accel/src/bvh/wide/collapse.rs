//! The collapse of a binary BVH into 8-wide nodes (the greedy rule of Wald, Benthin and Boulos
//! 2008), and the re-layout of leaves in blocks.

use super::{EMPTY_LANE, LEAF_BIT, PAD, WIDTH, WideBvh, WideNode};
use crate::bvh::{BuildOptions, Bvh};
use crate::error::BuildError;
use isotrace_geom::{Aabb, Point3};

/// Half the surface area of a binary node's box.
fn half_area(min: [f32; 3], max: [f32; 3]) -> f32 {
    let d = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

impl WideBvh {
    /// Builds the spatial-split binary BVH ([`Bvh::build_spatial`], which says what `clip` must do)
    /// with `options`, then collapses it; [`WideBvh::is_split`] is set when some primitive was split.
    pub fn build_spatial<C>(bounds: &[Aabb], options: BuildOptions, clip: &C) -> Result<Self, BuildError>
    where
        C: Fn(u32, usize, f64, &Aabb) -> (Aabb, Aabb) + Sync,
    {
        let binary = Bvh::build_spatial(bounds, options, clip)?;
        let split = binary.primitive_indices.len() > bounds.len();
        Ok(Self { split, ..Self::from_binary(&binary) })
    }

    /// Builds the binary SAH BVH with `options`, then collapses it.
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BuildOptions) -> Result<Self, BuildError> {
        Ok(Self::from_binary(&Bvh::build(bounds, centroids, options)?))
    }

    /// Collapses a binary BVH (see the module page).
    pub fn from_binary(bvh: &Bvh) -> Self {
        let mut wide =
            WideBvh { nodes: Vec::new(), primitive_indices: bvh.primitive_indices.clone(), ..WideBvh::default() };
        if bvh.nodes.is_empty() {
            return wide;
        }
        (wide.bounds_min, wide.bounds_max) = (bvh.nodes[0].min, bvh.nodes[0].max);
        // (binary node, wide node it becomes); a lone-leaf root becomes a node with one leaf lane
        let root = &bvh.nodes[0];
        let mut pending: Vec<(u32, usize)> = Vec::new();
        wide.nodes.push(WideNode::EMPTY);
        if root.is_leaf() {
            wide.nodes[0].set_lane(0, root.min, root.max, LEAF_BIT | root.first_primitive(), root.primitive_count());
            return wide;
        }
        pending.push((0, 0));
        while let Some((binary, slot)) = pending.pop() {
            let node = &bvh.nodes[binary as usize];
            let mut children: Vec<u32> = vec![node.left_child(), node.left_child() + 1];
            while children.len() < WIDTH {
                let widest = children
                    .iter()
                    .enumerate()
                    .filter(|&(_, &c)| !bvh.nodes[c as usize].is_leaf())
                    .max_by(|a, b| {
                        let (na, nb) = (&bvh.nodes[*a.1 as usize], &bvh.nodes[*b.1 as usize]);
                        half_area(na.min, na.max).total_cmp(&half_area(nb.min, nb.max))
                    })
                    .map(|(k, _)| k);
                let Some(k) = widest else { break };
                let left = bvh.nodes[children[k] as usize].left_child();
                children[k] = left;
                children.push(left + 1);
            }
            // lane order: leaves first, then by decreasing box area (the order any-hit traversal
            // visits entered lanes in)
            children.sort_by(|&a, &b| {
                let (na, nb) = (&bvh.nodes[a as usize], &bvh.nodes[b as usize]);
                nb.is_leaf().cmp(&na.is_leaf()).then(half_area(nb.min, nb.max).total_cmp(&half_area(na.min, na.max)))
            });
            let mut out = WideNode::EMPTY;
            for (lane, &c) in children.iter().enumerate() {
                let child = &bvh.nodes[c as usize];
                if child.is_leaf() {
                    out.set_lane(
                        lane,
                        child.min,
                        child.max,
                        LEAF_BIT | child.first_primitive(),
                        child.primitive_count(),
                    );
                } else {
                    let index = wide.nodes.len();
                    wide.nodes.push(WideNode::EMPTY);
                    out.set_lane(lane, child.min, child.max, index as u32, 0);
                    pending.push((c, index));
                }
            }
            wide.nodes[slot] = out;
        }
        wide
    }

    /// Lays the primitive index array out again so that every leaf starts at a multiple of
    /// `multiple` (filling the gaps with `PAD` (padding)): leaf-level data in blocks of that many (such as
    /// four triangles on SIMD lanes) can then be indexed by `first / multiple`. Queries are unchanged.
    pub fn pad_leaves(&mut self, multiple: usize) {
        let multiple = multiple.max(1);
        let mut padded = Vec::with_capacity(self.primitive_indices.len() * 2);
        for node in &mut self.nodes {
            for lane in 0..WIDTH {
                let child = node.child[lane];
                if child == EMPTY_LANE || child & LEAF_BIT == 0 {
                    continue;
                }
                let first = (child & !LEAF_BIT) as usize;
                let count = node.count[lane] as usize;
                let start = padded.len();
                padded.extend_from_slice(&self.primitive_indices[first..first + count]);
                padded.resize(start + count.div_ceil(multiple) * multiple, PAD);
                node.child[lane] = LEAF_BIT | start as u32;
            }
        }
        self.primitive_indices = padded;
    }
}
