//! The lazy BIH (the on-demand construction of Wächter and Keller 2006): the build makes
//! only the root; a node is subdivided the first time a query reaches it.
//!
//! Thread safety without a global lock: each node is a [`OnceLock`] of its expansion plus, until
//! expanded, its own primitives (a private list, under a per-node [`Mutex`] only the expanding thread
//! takes). The first thread to reach an unexpanded node runs the split in `OnceLock::get_or_init`,
//! moving the node's list into its children (or keeping it, as a leaf); another thread arriving at
//! that moment waits for that one node only. Once expanded, a node is read with `OnceLock::get`, an
//! acquire load: traversal of the expanded part is lock-free. No `unsafe`.
//!
//! The split is the eager build's own ([`Bih::build`]), applied to the same primitives in the same
//! order, and the queries are the eager BIH's code: the lazy BIH makes the same tree and finds
//! exactly the same hits whichever rays, threads and order expand it ([`LazyBih::to_bih`] gives the
//! tree laid out as `Bih::build` lays it out; the tests compare them).
//!
//! It keeps a copy of the bounds and centroids (72 bytes a primitive) to expand later.
//! [`LazyBih::expand_all`] expands everything (on all cores); [`LazyBih::lazy_stats`] counts the
//! expanded and pending nodes. `refit` starts over from an unexpanded root over the new bounds (O(n)).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bih::{Bih, BihOptions, LazyBih}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! let bounds: Vec<Aabb> = (0..1000).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.25)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let lazy = LazyBih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! assert_eq!(lazy.lazy_stats().expanded, 0);
//! // one ray up the y axis through box 500 expands only the nodes on its way
//! let ray = Ray::new(Vec3::new(500.0, -5.0, 0.0), Vec3::Y);
//! let hit = lazy.closest_hit(&ray, |p, r| bounds[p as usize].ray_interval(r).map(|(near, _)| near as f32));
//! assert_eq!(hit.map(|h| h.primitive), Some(500));
//! let stats = lazy.lazy_stats();
//! assert!(stats.expanded > 0 && stats.pending > 0, "{stats:?}");
//! // fully expanded, it is the eager tree
//! assert_eq!(lazy.to_bih(), Bih::build(&bounds, &centroids, BihOptions::default()).unwrap());
//! assert_eq!(lazy.lazy_stats().pending, 0);
//! ```

use super::Bih;
use super::build::{BihOptions, Decision, Region, decide};
use super::node::BihNode;
use super::tree::{Tree, View};
use crate::bvh::{MAX_PRIMITIVES, round_outward};
use crate::error::{BuildError, check_inputs};
use isotrace_geom::{Aabb, Point3};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};

/// A BIH built on demand (see the module page).
#[derive(Debug)]
pub struct LazyBih {
    bounds: Vec<Aabb>,
    centroids: Vec<Point3>,
    options: BihOptions,
    scene_min: [f32; 3],
    scene_max: [f32; 3],
    pub(super) root: Option<LazyNode>,
    /// Nodes expanded so far (interior or leaf).
    expanded: AtomicUsize,
}

/// A node: its expansion once made, and until then its primitives.
#[derive(Debug)]
pub(super) struct LazyNode {
    pub(super) expansion: OnceLock<Expansion>,
    pub(super) pending: Mutex<Option<Box<Pending>>>,
}

/// What an unexpanded node needs to be split.
#[derive(Debug)]
pub(super) struct Pending {
    pub(super) primitives: Vec<u32>,
    region: Region,
    depth: usize,
}

/// An expanded node.
#[derive(Debug)]
pub(super) enum Expansion {
    /// A leaf and its primitives.
    Leaf(Box<[u32]>),
    /// An interior node: axis, clip planes, the left child's primitive count, the children.
    Interior { clip: [f32; 2], left_count: u32, axis: u8, children: Box<[LazyNode; 2]> },
}

/// How much of a [`LazyBih`] has been built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LazyStats {
    /// Nodes that exist (expanded or not).
    pub nodes: usize,
    /// Nodes expanded into a leaf or an interior node.
    pub expanded: usize,
    /// Nodes not expanded yet (`nodes - expanded`); 0 when fully built.
    pub pending: usize,
}

impl LazyNode {
    fn pending(primitives: Vec<u32>, region: Region, depth: usize) -> Self {
        Self { expansion: OnceLock::new(), pending: Mutex::new(Some(Box::new(Pending { primitives, region, depth }))) }
    }

    /// The node's expansion, or its pending primitives when it is not expanded; waits for an
    /// expansion in progress in another thread. Does not expand.
    pub(super) fn peek(&self) -> Result<&Expansion, Vec<u32>> {
        if let Some(e) = self.expansion.get() {
            return Ok(e);
        }
        let guard = self.pending.lock().unwrap_or_else(PoisonError::into_inner);
        match guard.as_ref() {
            Some(p) => Err(p.primitives.clone()),
            // taken by a thread expanding the node right now: wait for it (`get_or_init` blocks
            // while another initializes; the empty leaf only if an expansion panicked)
            None => {
                drop(guard);
                Ok(self.expansion.get_or_init(|| Expansion::Leaf(Box::new([]))))
            }
        }
    }
}

impl LazyBih {
    /// Makes the root of a lazy BIH over primitives `0..bounds.len()` (O(n): the input checks, the
    /// scene box, copies of the inputs). Bad input or options are a [`BuildError`], as for
    /// [`Bih::build`].
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: BihOptions) -> Result<LazyBih, BuildError> {
        options.check()?;
        check_inputs(bounds, centroids, MAX_PRIMITIVES)?;
        let scene = bounds.iter().fold(Aabb::EMPTY, |acc, b| acc.union(b));
        let (scene_min, scene_max) = if bounds.is_empty() { ([0.0; 3], [0.0; 3]) } else { round_outward(&scene) };
        let root = (!bounds.is_empty())
            .then(|| LazyNode::pending((0..bounds.len() as u32).collect(), Region::root(bounds, centroids), 1));
        Ok(LazyBih {
            bounds: bounds.to_vec(),
            centroids: centroids.to_vec(),
            options,
            scene_min,
            scene_max,
            root,
            expanded: AtomicUsize::new(0),
        })
    }

    /// The options it was built with.
    pub fn options(&self) -> BihOptions {
        self.options
    }

    /// The number of primitives.
    pub fn primitive_count(&self) -> usize {
        self.bounds.len()
    }

    /// The boxes it expands with (a copy of those given to the build or the last refit).
    pub fn bounds(&self) -> &[Aabb] {
        &self.bounds
    }

    /// The expansion of `node`, made now if this is the first visit.
    #[inline(always)]
    pub(super) fn expansion<'a>(&'a self, node: &'a LazyNode) -> &'a Expansion {
        node.expansion.get_or_init(|| self.expand(node))
    }

    /// Splits `node` (called once per node, inside its `OnceLock`).
    #[cold]
    fn expand(&self, node: &LazyNode) -> Expansion {
        let pending = node.pending.lock().unwrap_or_else(PoisonError::into_inner).take();
        // `None` only if an earlier expansion of this node panicked half way: a leaf of nothing
        let Some(pending) = pending else { return Expansion::Leaf(Box::new([])) };
        let Pending { mut primitives, region, depth } = *pending;
        self.expanded.fetch_add(1, Ordering::Relaxed);
        match decide(&mut primitives, &region, depth, &self.bounds, &self.centroids, &self.options) {
            Decision::Leaf => Expansion::Leaf(primitives.into_boxed_slice()),
            Decision::Split { axis, left_count, clip, left, right, cut } => {
                let depth = depth + usize::from(!cut);
                let right_primitives = primitives[left_count..].to_vec();
                primitives.truncate(left_count);
                primitives.shrink_to_fit();
                let children = Box::new([
                    LazyNode::pending(primitives, left, depth),
                    LazyNode::pending(right_primitives, right, depth),
                ]);
                Expansion::Interior { clip, left_count: left_count as u32, axis: axis as u8, children }
            }
        }
    }

    /// Expands every node, on all cores; afterwards every query only reads.
    pub fn expand_all(&self) {
        if let Some(root) = &self.root {
            self.expand_below(root);
        }
    }

    fn expand_below(&self, node: &LazyNode) {
        if let Expansion::Interior { children, left_count, .. } = self.expansion(node) {
            let [left, right] = &**children;
            // small subtrees on this thread: a task per tiny node costs more than it saves
            if *left_count > 4096 {
                rayon::join(|| self.expand_below(left), || self.expand_below(right));
            } else {
                self.expand_below(left);
                self.expand_below(right);
            }
        }
    }

    /// How many nodes exist, are expanded and are pending (walks the tree; expands nothing).
    pub fn lazy_stats(&self) -> LazyStats {
        let mut stats = LazyStats::default();
        let mut stack: Vec<&LazyNode> = self.root.iter().collect();
        while let Some(node) = stack.pop() {
            stats.nodes += 1;
            match node.expansion.get() {
                Some(Expansion::Interior { children, .. }) => {
                    stats.expanded += 1;
                    stack.extend(children.iter());
                }
                Some(Expansion::Leaf(_)) => stats.expanded += 1,
                None => stats.pending += 1,
            }
        }
        stats
    }

    /// Nodes expanded so far, from a counter (cheaper than [`LazyBih::lazy_stats`]).
    pub fn expanded_nodes(&self) -> usize {
        self.expanded.load(Ordering::Relaxed)
    }

    /// Expands everything and lays the tree out as [`Bih::build`] does: the result equals the eager
    /// BIH built from the same input and options.
    pub fn to_bih(&self) -> Bih {
        self.expand_all();
        let Some(root) = &self.root else { return Bih::default() };
        let mut nodes = vec![BihNode::default()];
        let mut indices = vec![0u32; self.bounds.len()];
        // (node, its slot, its first index entry): the eager build's work order
        let mut stack = vec![(root, 0usize, 0usize)];
        while let Some((node, slot, start)) = stack.pop() {
            match self.expansion(node) {
                Expansion::Leaf(primitives) => {
                    indices[start..start + primitives.len()].copy_from_slice(primitives);
                    nodes[slot] = BihNode::leaf(start as u32, primitives.len() as u32);
                }
                Expansion::Interior { axis, clip, left_count, children } => {
                    let child = nodes.len();
                    nodes.extend([BihNode::default(); 2]);
                    nodes[slot] = BihNode::interior(*axis as u32, child as u32, *clip);
                    stack.push((&children[1], child + 1, start + *left_count as usize));
                    stack.push((&children[0], child, start));
                }
            }
        }
        Bih { nodes, primitive_indices: indices, scene_min: self.scene_min, scene_max: self.scene_max }
    }

    /// Starts over from an unexpanded root over new bounds and centroids; on error unchanged.
    pub fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        *self = LazyBih::build(bounds, centroids, self.options)?;
        Ok(())
    }

    pub(super) fn root_node(&self) -> Option<&LazyNode> {
        self.root.as_ref()
    }

    /// Heap bytes held now.
    pub(super) fn bytes(&self) -> usize {
        let mut bytes = self.bounds.capacity() * size_of::<Aabb>() + self.centroids.capacity() * size_of::<Point3>();
        let mut stack: Vec<&LazyNode> = self.root.iter().collect();
        bytes += size_of::<LazyNode>() * usize::from(self.root.is_some());
        while let Some(node) = stack.pop() {
            match node.expansion.get() {
                Some(Expansion::Interior { children, .. }) => {
                    bytes += 2 * size_of::<LazyNode>();
                    stack.extend(children.iter());
                }
                Some(Expansion::Leaf(primitives)) => bytes += primitives.len() * size_of::<u32>(),
                None => {
                    if let Some(p) = node.pending.lock().unwrap_or_else(PoisonError::into_inner).as_ref() {
                        bytes += size_of::<Pending>() + p.primitives.capacity() * size_of::<u32>();
                    }
                }
            }
        }
        bytes
    }
}

impl Tree for LazyBih {
    type Node<'a> = &'a LazyNode;

    #[inline]
    fn root(&self) -> Option<&LazyNode> {
        self.root.as_ref()
    }

    #[inline]
    fn scene(&self) -> ([f32; 3], [f32; 3]) {
        (self.scene_min, self.scene_max)
    }

    #[inline(always)]
    fn view<'a>(&'a self, node: &'a LazyNode) -> View<'a, &'a LazyNode> {
        match self.expansion(node) {
            Expansion::Leaf(primitives) => View::Leaf(primitives),
            Expansion::Interior { axis, clip, children, .. } => {
                View::Interior { axis: usize::from(*axis), clip: *clip, left: &children[0], right: &children[1] }
            }
        }
    }
}
