//! Resolving node references: unknown names, cycles, the choice of the root, unused nodes, and
//! building the [`Field`] tree from the root down.
//!
//! Rules (see `docs/scene-format.md`):
//! - every name in an `of` list must be a node;
//! - references may not form a cycle (a node may be used by several others: it is copied);
//! - the root is `[scene] root` when given, else the node named `root`, else the one node no other
//!   node uses;
//! - every node must be used by the root, directly or not, unless its name starts with `_`.

use crate::SceneError;
use crate::error::Source;
use crate::motion::Motion;
use crate::nodes::{NodeDef, NodeKind};
use crate::reader::{Named, did_you_mean};
use isotrace_field::{CsgOp, Field};
use std::collections::HashMap;
use std::ops::Range;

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
    let mut built: Vec<Option<(Field, Motion)>> = vec![None; nodes.len()];
    Ok(build(nodes, &edges, root, &mut built))
}

/// Fails at the reference that closes the first cycle found (searching from nodes in text order).
fn find_cycle(src: &Source<'_>, nodes: &[NodeDef<'_>], edges: &[Vec<(usize, Range<usize>)>]) -> Result<(), SceneError> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        New,
        Open,
        Done,
    }
    fn visit(
        i: usize,
        edges: &[Vec<(usize, Range<usize>)>],
        state: &mut [State],
        path: &mut Vec<usize>,
    ) -> Option<(usize, Range<usize>)> {
        state[i] = State::Open;
        path.push(i);
        for (j, span) in &edges[i] {
            match state[*j] {
                State::Open => {
                    path.push(*j);
                    return Some((*j, span.clone()));
                }
                State::New => {
                    if let Some(found) = visit(*j, edges, state, path) {
                        return Some(found);
                    }
                }
                State::Done => {}
            }
        }
        path.pop();
        state[i] = State::Done;
        None
    }
    let mut state = vec![State::New; nodes.len()];
    for start in 0..nodes.len() {
        if state[start] != State::New {
            continue;
        }
        let mut path = Vec::new();
        if let Some((j, span)) = visit(start, edges, &mut state, &mut path) {
            let first = path.iter().position(|&k| k == j).unwrap_or(0);
            let cycle: Vec<&str> = path[first..].iter().map(|&k| nodes[k].name).collect();
            return Err(
                src.error(span, format!("reference cycle: {} (a node cannot contain itself)", cycle.join(" -> ")))
            );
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

/// The field of node `i` at time 0 and its motion (children built once and copied where shared).
///
/// Still transforms are merged into still children ([`Field::transformed`]); a transform that
/// moves, or that places a moving child, stays a node of its own so that [`Motion`] can pose it.
fn build(
    nodes: &[NodeDef<'_>],
    edges: &[Vec<(usize, Range<usize>)>],
    i: usize,
    built: &mut Vec<Option<(Field, Motion)>>,
) -> (Field, Motion) {
    if let Some(f) = &built[i] {
        return f.clone();
    }
    let node = &nodes[i];
    let (field, motion) = match &node.kind {
        NodeKind::Leaf(f, m) => (f.clone(), m.clone()),
        NodeKind::Csg { op, smooth, .. } => {
            let mut operands = edges[i].iter().map(|(j, _)| build(nodes, edges, *j, built));
            let first = operands.next().expect("a Boolean node has at least two operands");
            operands.fold(first, |(acc, acc_motion), (b, b_motion)| {
                let field = match op {
                    CsgOp::Union => acc.union(b, *smooth),
                    CsgOp::Intersection => acc.intersection(b, *smooth),
                    CsgOp::Difference => acc.difference(b, *smooth),
                };
                (field, Motion::csg(acc_motion, b_motion))
            })
        }
    };
    let placed = match &node.transform {
        None => (field, motion),
        Some(track) if track.is_still() && motion.is_still() => (field.transformed(track.at(0.0)), Motion::Still),
        Some(track) => (
            Field::Transformed { transform: track.at(0.0), child: Box::new(field) },
            Motion::Transformed(Box::new(track.clone()), Box::new(motion)),
        ),
    };
    built[i] = Some(placed.clone());
    placed
}

#[cfg(test)]
mod tests {
    use crate::parse;
    use isotrace_field::Field;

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
    fn shared_nodes_are_copied() {
        let text = format!("{SPHERES}[nodes.u]\ntype = \"union\"\nof = [\"a\", \"b\", \"b\"]\n");
        let s = parse(&text, "g.toml").unwrap();
        let Field::Csg { a, .. } = &s.field else { panic!() };
        assert!(matches!(**a, Field::Csg { .. })); // ((a ∪ b) ∪ b): folded from the left
    }
}
