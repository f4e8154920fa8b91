//! Resolving node references: unknown names, cycles, the choice of the root, unused nodes, and
//! building the [`Field`] tree from the root down.
//!
//! Rules (see `docs/scene-format.md`):
//! - every name in an `of` list must be a node;
//! - references may not form a cycle (a node may be used by several others: it is shared);
//! - a sharp union or intersection of many operands nests them as a balanced tree; the field may
//!   nest at most [`MAX_DEPTH`] levels and have at most [`MAX_NODES`] nodes counted once per use;
//! - the root is `[scene] root` when given, else the node named `root`, else the one node no other
//!   node uses;
//! - every node must be used by the root, directly or not, unless its name starts with `_`.

use crate::SceneError;
use crate::error::Source;
use crate::motion::Motion;
use crate::nodes::{NodeDef, NodeKind};
use crate::reader::{Named, did_you_mean};
use isotrace_field::{CsgOp, Field, MAX_DEPTH, MAX_NODES};
use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

/// The root as written in `[scene]`: its name and the span of the name.
pub(crate) type RootRef<'a> = Option<Named<'a>>;

/// Builds the root's field at time 0, and how it moves, from the nodes (in text order).
pub(crate) fn resolve(
    src: &Source<'_>,
    nodes: &[NodeDef<'_>],
    root: RootRef<'_>,
) -> Result<(Field, Motion), SceneError> {
    let index: HashMap<&str, usize> = nodes.iter().enumerate().map(|(i, n)| (n.name, i)).collect();
    let names = || nodes.iter().map(|n| n.name);
    // operand lists as indices, checking that every name exists
    let mut edges: Vec<Vec<(usize, Range<usize>)>> = Vec::with_capacity(nodes.len());
    for node in nodes {
        let mut out = Vec::new();
        if let NodeKind::Csg { of, .. } = &node.kind {
            for (name, span) in of {
                let Some(&i) = index.get(name) else {
                    return Err(src.error(
                        span.clone(),
                        format!(
                            "unknown node \"{name}\"{} in node \"{}\"; defined nodes: {}",
                            did_you_mean(name, names().filter(|n| *n != node.name)),
                            node.name,
                            names().collect::<Vec<_>>().join(", ")
                        ),
                    ));
                };
                out.push((i, span.clone()));
            }
        }
        edges.push(out);
    }
    find_cycle(src, nodes, &edges)?;
    let root = pick_root(src, nodes, &edges, &index, root)?;
    // every node must be reachable from the root (or named _...)
    let mut reached = vec![false; nodes.len()];
    let mut stack = vec![root];
    while let Some(i) = stack.pop() {
        if !std::mem::replace(&mut reached[i], true) {
            stack.extend(edges[i].iter().map(|(j, _)| *j));
        }
    }
    if let Some((i, node)) = nodes.iter().enumerate().find(|(i, n)| !reached[*i] && !n.name.starts_with('_')) {
        return Err(src.error(
            node.span.clone(),
            format!(
                "node \"{}\" is not used by the root node \"{}\"; use it in an `of` list, remove it, \
                 or rename it \"_{}\" to keep it unused",
                node.name, nodes[root].name, nodes[i].name
            ),
        ));
    }
    let root = build(src, nodes, &edges, root)?;
    Ok((Arc::unwrap_or_clone(root.field), root.motion))
}

/// Fails at the reference that closes the first cycle found (searching from nodes in text order),
/// by a depth-first search with its own stack, so that a chain of any length is searched.
fn find_cycle(src: &Source<'_>, nodes: &[NodeDef<'_>], edges: &[Vec<(usize, Range<usize>)>]) -> Result<(), SceneError> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        New,
        Open,
        Done,
    }
    let mut state = vec![State::New; nodes.len()];
    for start in 0..nodes.len() {
        if state[start] != State::New {
            continue;
        }
        // the open path: each node with the index of its next operand to look at
        let mut path: Vec<(usize, usize)> = vec![(start, 0)];
        state[start] = State::Open;
        while let Some((i, next)) = path.last_mut() {
            let i = *i;
            let Some((j, span)) = edges[i].get(*next) else {
                state[i] = State::Done;
                path.pop();
                continue;
            };
            *next += 1;
            match state[*j] {
                State::Open => {
                    let first = path.iter().position(|&(k, _)| k == *j).unwrap_or(0);
                    let cycle: Vec<&str> =
                        path[first..].iter().map(|&(k, _)| nodes[k].name).chain([nodes[*j].name]).collect();
                    return Err(src.error(
                        span.clone(),
                        format!("reference cycle: {} (a node cannot contain itself)", cycle.join(" -> ")),
                    ));
                }
                State::New => {
                    state[*j] = State::Open;
                    path.push((*j, 0));
                }
                State::Done => {}
            }
        }
    }
    Ok(())
}

/// The root: `[scene] root`, else the node named `root`, else the only node no other node uses.
fn pick_root(
    src: &Source<'_>,
    nodes: &[NodeDef<'_>],
    edges: &[Vec<(usize, Range<usize>)>],
    index: &HashMap<&str, usize>,
    root: RootRef<'_>,
) -> Result<usize, SceneError> {
    if let Some((name, span)) = root {
        return index.get(name).copied().ok_or_else(|| {
            src.error(
                span,
                format!(
                    "root names the unknown node \"{name}\"{}; defined nodes: {}",
                    did_you_mean(name, nodes.iter().map(|n| n.name)),
                    nodes.iter().map(|n| n.name).collect::<Vec<_>>().join(", ")
                ),
            )
        });
    }
    if let Some(&i) = index.get("root") {
        return Ok(i);
    }
    let mut used = vec![false; nodes.len()];
    for (j, _) in edges.iter().flatten() {
        used[*j] = true;
    }
    let candidates: Vec<usize> = (0..nodes.len()).filter(|&i| !used[i] && !nodes[i].name.starts_with('_')).collect();
    match candidates[..] {
        [only] => Ok(only),
        [] => Err(src.error(
            nodes[0].span.clone(),
            "no node can be the root: every node is either used by another or named _...; set root = \"NAME\" in [scene]",
        )),
        [_, second, ..] => {
            let list: Vec<String> = candidates.iter().map(|&i| format!("\"{}\"", nodes[i].name)).collect();
            Err(src.error(
                nodes[second].span.clone(),
                format!(
                    "cannot tell which node is the surface: {} are not used by any other node; \
                     set root = \"NAME\" in [scene], or combine them in a union",
                    list.join(", ")
                ),
            ))
        }
    }
}

/// A built node: its field at time 0 (shared by every node that uses it), how it moves, and the
/// field's depth and node count (each use counted, as evaluation visits them).
#[derive(Clone)]
struct Built {
    field: Arc<Field>,
    motion: Motion,
    depth: usize,
    nodes: u64,
}

impl Built {
    /// The Boolean `op` of two built operands.
    fn csg(op: CsgOp, smoothness: f64, a: Built, b: Built) -> Built {
        Built {
            field: Arc::new(Field::Csg { op, smoothness, a: a.field, b: b.field }),
            motion: Motion::csg(a.motion, b.motion),
            depth: a.depth.max(b.depth) + 1,
            nodes: a.nodes.saturating_add(b.nodes).saturating_add(1),
        }
    }

    /// A balanced tree of `op` over the operands (for the sharp union and intersection, which are
    /// associative: the same field as the left fold, at depth log₂ n instead of n).
    fn balanced(op: CsgOp, operands: &[Built]) -> Built {
        match operands {
            [only] => only.clone(),
            _ => {
                let (left, right) = operands.split_at(operands.len() / 2);
                Built::csg(op, 0.0, Built::balanced(op, left), Built::balanced(op, right))
            }
        }
    }
}

/// Builds the nodes the root uses, children before parents (a post-order walk with its own
/// stack), each once: a node used by several others is shared, not copied. Refuses, at the node
/// where it happens, a field nested deeper than [`MAX_DEPTH`] or larger than [`MAX_NODES`]
/// counted once per use.
///
/// Still transforms are merged into still children ([`Field::transformed`]); a transform that
/// moves, or that places a moving child, stays a node of its own so that [`Motion`] can pose it.
fn build(
    src: &Source<'_>,
    nodes: &[NodeDef<'_>],
    edges: &[Vec<(usize, Range<usize>)>],
    root: usize,
) -> Result<Built, SceneError> {
    let mut built: Vec<Option<Built>> = vec![None; nodes.len()];
    let mut stack = vec![(root, false)];
    while let Some((i, children_built)) = stack.pop() {
        if built[i].is_some() {
            continue;
        }
        if !children_built {
            stack.push((i, true));
            stack.extend(edges[i].iter().filter(|(j, _)| built[*j].is_none()).map(|(j, _)| (*j, false)));
            continue;
        }
        let node = &nodes[i];
        let b = build_node(node, edges[i].iter().map(|(j, _)| built[*j].clone().expect("operands are built first")));
        if b.depth > MAX_DEPTH {
            return Err(src.error(
                node.span.clone(),
                format!(
                    "node \"{}\" nests {} levels deep (each Boolean and transform adds one); at most {MAX_DEPTH} \
                     are allowed: list many operands in one `of` of a sharp union, which nests them as a \
                     balanced tree",
                    node.name, b.depth
                ),
            ));
        }
        if b.nodes > MAX_NODES {
            return Err(src.error(
                node.span.clone(),
                format!(
                    "node \"{}\" has {} nodes once each node it shares is counted at every use, as evaluation \
                     visits them; at most {MAX_NODES} are allowed",
                    node.name, b.nodes
                ),
            ));
        }
        built[i] = Some(b);
    }
    Ok(built[root].take().expect("the root is built"))
}

/// One node from its built operands.
fn build_node(node: &NodeDef<'_>, mut operands: impl Iterator<Item = Built>) -> Built {
    let b = match &node.kind {
        NodeKind::Leaf(f, m) => Built { field: Arc::new(f.clone()), motion: m.clone(), depth: 1, nodes: 1 },
        NodeKind::Csg { op, smooth, .. } => {
            if *smooth == 0.0 && matches!(op, CsgOp::Union | CsgOp::Intersection) {
                Built::balanced(*op, &operands.collect::<Vec<_>>())
            } else {
                let first = operands.next().expect("a Boolean node has at least one operand");
                operands.fold(first, |acc, b| Built::csg(*op, *smooth, acc, b))
            }
        }
    };
    match &node.transform {
        None => b,
        Some(track) if track.is_still() && b.motion.is_still() => {
            let merges = matches!(*b.field, Field::Transformed { .. });
            let field = Arc::unwrap_or_clone(b.field).transformed(track.at(0.0));
            let depth = if merges { b.depth } else { b.depth + 1 };
            let nodes = if merges { b.nodes } else { b.nodes.saturating_add(1) };
            Built { field: Arc::new(field), motion: Motion::Still, depth, nodes }
        }
        Some(track) => Built {
            field: Arc::new(Field::Transformed { transform: track.at(0.0), child: b.field }),
            motion: Motion::Transformed(Arc::new(track.clone()), Arc::new(b.motion)),
            depth: b.depth + 1,
            nodes: b.nodes.saturating_add(1),
        },
    }
}

#[cfg(test)]
mod tests {
    use crate::parse;
    use isotrace_field::{Field, MAX_DEPTH};

    const SPHERES: &str =
        "[nodes.a]\ntype = \"sphere\"\nradius = 1\n[nodes.b]\ntype = \"sphere\"\nradius = 0.5\ntranslate = [1, 0, 0]\n";

    fn err(text: &str) -> (usize, usize, String) {
        let e = parse(text, "g.toml").unwrap_err();
        (e.line, e.column, e.message)
    }

    #[test]
    fn a_single_unused_node_is_the_root() {
        let s = parse(&format!("{SPHERES}[nodes.u]\ntype = \"union\"\nof = [\"a\", \"b\"]\n"), "g.toml").unwrap();
        assert!(matches!(s.field, Field::Csg { .. }));
        let s = parse("[nodes.only]\ntype = \"sphere\"\nradius = 2\n", "g.toml").unwrap();
        assert!(matches!(s.field, Field::Shape(_)));
    }

    #[test]
    fn a_node_named_root_is_the_root() {
        let s = parse(&format!("{SPHERES}[nodes.root]\ntype = \"union\"\nof = [\"a\", \"b\"]\n"), "g.toml").unwrap();
        assert!(matches!(s.field, Field::Csg { .. }));
    }

    #[test]
    fn two_candidates_need_an_explicit_root() {
        let (line, column, message) = err(SPHERES);
        assert_eq!((line, column), (4, 1));
        assert!(message.contains("\"a\", \"b\" are not used"), "{message}");
        let s = parse(
            &format!(
                "[scene]\nroot = \"b\"\n[nodes._a]\ntype = \"sphere\"\nradius = 1\n{}",
                &SPHERES[SPHERES.find("[nodes.b]").unwrap()..]
            ),
            "g.toml",
        );
        assert!(s.is_ok(), "{s:?}");
    }

    #[test]
    fn unknown_references_suggest_a_name() {
        let (line, column, message) = err(&format!("{SPHERES}[nodes.u]\ntype = \"union\"\nof = [\"a\", \"bb\"]\n"));
        assert_eq!((line, column), (10, 12));
        assert!(message.starts_with("unknown node \"bb\" (did you mean \"b\"?) in node \"u\""), "{message}");
    }

    #[test]
    fn cycles_are_reported_with_their_path() {
        let text = "[nodes.u]\ntype = \"union\"\nof = [\"a\", \"v\"]\n\
                    [nodes.v]\ntype = \"union\"\nof = [\"a\", \"u\"]\n\
                    [nodes.a]\ntype = \"sphere\"\nradius = 1\n";
        let (line, column, message) = err(text);
        assert_eq!((line, column), (6, 12));
        assert_eq!(message, "reference cycle: u -> v -> u (a node cannot contain itself)");
        let (_, _, message) = err("[nodes.u]\ntype = \"union\"\nof = [\"u\", \"u\"]\n");
        assert!(message.starts_with("reference cycle: u -> u"), "{message}");
    }

    #[test]
    fn unused_nodes_are_errors_unless_underscored() {
        let text = format!("[scene]\nroot = \"a\"\n{SPHERES}");
        let (line, column, message) = err(&text);
        assert_eq!((line, column), (6, 1));
        assert!(message.starts_with("node \"b\" is not used by the root node \"a\""), "{message}");
        assert!(parse(&text.replace("nodes.b", "nodes._b"), "g.toml").is_ok());
    }

    #[test]
    fn shared_nodes_are_shared() {
        let text = format!("{SPHERES}[nodes.u]\ntype = \"union\"\nof = [\"a\", \"b\", \"b\"]\n");
        let s = parse(&text, "g.toml").unwrap();
        // a sharp union of three nests as a ∪ (b ∪ b), and both uses of b are one node
        let Field::Csg { b: rest, .. } = &s.field else { panic!() };
        let Field::Csg { a: b1, b: b2, .. } = &**rest else { panic!() };
        assert!(std::sync::Arc::ptr_eq(b1, b2));
        assert_eq!(s.field.size().distinct, 5); // root, b ∪ b, a, b (a transform over its sphere)
        // a smooth union folds from the left: ((a ∪ b) ∪ b)
        let s = parse(&text.replace("of = ", "smooth = 0.1\nof = "), "g.toml").unwrap();
        let Field::Csg { a, .. } = &s.field else { panic!() };
        assert!(matches!(**a, Field::Csg { .. }));
    }

    #[test]
    fn a_sharp_union_of_many_nests_as_a_balanced_tree_with_the_same_values() {
        let mut text = String::new();
        let names: Vec<String> = (0..3000).map(|i| format!("s{i}")).collect();
        for (i, name) in names.iter().enumerate() {
            text +=
                &format!("[nodes.{name}]\ntype = \"sphere\"\nradius = 0.5\ntranslate = [{}, 0, 0]\n", i as f64 * 0.7);
        }
        let of: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
        text += &format!("[nodes.all]\ntype = \"union\"\nof = [{}]\n", of.join(", "));
        let s = parse(&text, "g.toml").unwrap();
        assert_eq!(s.field.size().depth, 14); // ⌈log₂ 3000⌉ + 2 (the leaf under its transform)
        // the same values as the left fold, which min's associativity promises exactly
        let left = (1..3000).fold(sphere_at(0.0), |acc, i| acc.union(sphere_at(i as f64 * 0.7), 0.0));
        for k in 0..200 {
            let p = glam::DVec3::new(k as f64 * 10.5 - 3.0, 0.3 * (k % 7) as f64, -0.2);
            assert_eq!(s.field.value(p), left.value(p), "{p}");
            assert_eq!(s.field.gradient(p), left.gradient(p), "{p}");
        }
    }

    fn sphere_at(x: f64) -> Field {
        Field::shape(isotrace_field::Shape::Sphere { radius: 0.5 }).translated(glam::DVec3::new(x, 0.0, 0.0))
    }

    /// `levels` nodes, each a union of the one before and a ball: nested `levels` + 1 deep.
    fn nested_unions(levels: usize) -> String {
        let mut text = String::from("[nodes.ball]\ntype = \"sphere\"\nradius = 1\n");
        for i in 0..levels {
            let next = if i + 1 == levels { "ball".to_string() } else { format!("u{}", i + 1) };
            text += &format!("[nodes.u{i}]\ntype = \"union\"\nsmooth = 0.1\nof = [\"{next}\", \"ball\"]\n");
        }
        text
    }

    #[test]
    fn nesting_past_the_limit_is_refused_at_the_node_that_crosses_it() {
        let s = parse(&nested_unions(MAX_DEPTH - 1), "deep.toml").unwrap();
        assert_eq!(s.field.size().depth, MAX_DEPTH);
        assert!(s.field.validate().is_ok());
        // 50,000 levels: refused (once a stack overflow), at the node one level past the limit
        let e = parse(&nested_unions(50_000), "deep.toml").unwrap_err();
        let crossing = 50_000 - MAX_DEPTH;
        assert!(e.message.starts_with(&format!("node \"u{crossing}\" nests 1001 levels deep")), "{}", e.message);
        assert_eq!((e.line, e.column), (4 + 4 * crossing, 1), "{e}");
    }

    #[test]
    fn doubling_shared_nodes_is_refused_when_it_passes_the_node_limit() {
        // each node uses the one before twice: 2^40 nodes once expanded (once an allocation failure)
        let mut text = String::from("[nodes.x0]\ntype = \"sphere\"\nradius = 1\n");
        for i in 1..=40 {
            text += &format!("[nodes.x{i}]\ntype = \"union\"\nof = [\"x{}\", \"x{}\"]\n", i - 1, i - 1);
        }
        let e = parse(&text, "double.toml").unwrap_err();
        // x13 has 2^14 − 1 nodes, the first past 10,000
        assert!(e.message.starts_with("node \"x13\" has 16383 nodes"), "{}", e.message);
        assert_eq!((e.line, e.column), (4 + 3 * 12, 1), "{e}");
        // thirteen levels fit, as 13 distinct nodes
        let cut = text.find("[nodes.x13]").unwrap();
        let s = parse(&text[..cut], "double.toml").unwrap();
        assert_eq!((s.field.size().distinct, s.field.size().nodes), (13, (1 << 13) - 1));
    }
}
