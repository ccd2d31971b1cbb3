//! Choosing a tree: a normal tree by priority, or the user's pinned tree, checked.
//!
//! The normal tree takes edges in [`TreeClass`] order (across drivers, across-type
//! storage, algebraic elements, through-type storage, constraints), file order within a
//! class, with any preferred edges (an included model's tree) right after the drivers, keeping each edge that closes no loop (Kruskal with a union-find). Through
//! drivers never enter. What cannot be placed the normal way is reported in graph terms:
//! a loop of across drivers, a cutset of through drivers, storage made dependent.

use crate::diagnostic::{Diagnostic, Place};
use crate::model::{EdgeKind, TreeClass};
use petgraph::unionfind::UnionFind;

/// Branches and chords of a spanning tree (a forest when the graph has several
/// connected subgraphs, as the torque converter's mechanical and hydraulic parts are).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct Tree {
    /// Branch edges, in the order they were chosen (or the user listed them).
    pub branches: Vec<usize>,
    /// Chord edges, in model order.
    pub chords: Vec<usize>,
    pub pinned: bool,
    /// For each edge, whether it is a branch and its row among the branches or chords:
    /// lookups stay constant-time on graphs of thousands of edges.
    place: Vec<(bool, usize)>,
}

impl Tree {
    fn from_branches(edge_count: usize, branches: Vec<usize>, pinned: bool) -> Tree {
        let mut place = vec![(false, usize::MAX); edge_count];
        for (row, &b) in branches.iter().enumerate() {
            place[b] = (true, row);
        }
        let chords: Vec<usize> = (0..edge_count).filter(|&e| !place[e].0).collect();
        for (row, &c) in chords.iter().enumerate() {
            place[c] = (false, row);
        }
        Tree {
            branches,
            chords,
            pinned,
            place,
        }
    }

    pub fn contains(&self, edge: usize) -> bool {
        self.place[edge].0
    }

    /// The row of a branch among [`Tree::branches`] (the cutset matrix's row).
    pub fn branch_row(&self, edge: usize) -> Option<usize> {
        let (branch, row) = self.place[edge];
        branch.then_some(row)
    }

    /// The row of a chord among [`Tree::chords`] (the circuit matrix's row).
    pub fn chord_row(&self, edge: usize) -> Option<usize> {
        let (branch, row) = self.place[edge];
        (!branch).then_some(row)
    }
}

/// What tree selection needs to know about an edge.
#[derive(Debug, Clone)]
pub struct TreeEdge<'a> {
    pub id: &'a str,
    pub kind: EdgeKind,
    pub from: usize,
    pub to: usize,
}

/// Chooses the normal tree, taking the `preferred` edges first after the across
/// drivers. Returns the tree and what it found on the way.
pub fn normal_tree(
    node_count: usize,
    edges: &[TreeEdge<'_>],
    preferred: &[usize],
) -> (Tree, Vec<Diagnostic>) {
    let mut diagnostics = Vec::new();
    let mut order: Vec<usize> = (0..edges.len()).collect();
    order.sort_by_key(|&e| {
        let class = edges[e].kind.tree_class();
        (
            class != TreeClass::AcrossDriver,
            !preferred.contains(&e),
            class,
        )
    });
    let mut forest = UnionFind::<usize>::new(node_count);
    let mut branches = Vec::new();
    for &e in &order {
        let edge = &edges[e];
        let class = edge.kind.tree_class();
        if class == TreeClass::ThroughDriver {
            continue;
        }
        if forest.union(edge.from, edge.to) {
            branches.push(e);
            continue;
        }
        match class {
            TreeClass::AcrossDriver => {
                let ids = closed_loop(node_count, edges, &branches, e);
                diagnostics.push(
                    Diagnostic::error(
                        "across-driver-loop",
                        format!(
                            "across drivers {} form a loop: their values are not independent, and the \
                             circuit law fixes one of them by the others",
                            ids.join(", ")
                        ),
                    )
                    .edges(ids.iter().copied())
                    .at(Place::Edge(e, crate::diagnostic::EdgeField::Whole))
                    .help("remove one of the drivers, or put an element between them"),
                );
            }
            TreeClass::AcrossStorage => {
                let path = tree_path(node_count, edges, &branches, edge.from, edge.to);
                // Two storage elements side by side on the same nodes (an engine's and a
                // pump's inertia on one shaft, as composing models gives) are one body
                // whose storage adds up: nothing to warn about. A one-branch path between
                // the edge's own nodes is exactly such a neighbour.
                if let [other] = path[..]
                    && edges[other].kind.tree_class() == TreeClass::AcrossStorage
                {
                    continue;
                }
                let ids = loop_ids(edges, &path, e);
                diagnostics.push(
                    Diagnostic::warning(
                        "dependent-storage",
                        format!(
                            "across-type storage edge {} closes a loop with {} (across drivers and \
                             across-type storage only): its across variable is not a state of its own",
                            edge.id,
                            ids[..ids.len() - 1].join(", ")
                        ),
                    )
                    .edges(ids.iter().copied())
                    .at(Place::Edge(e, crate::diagnostic::EdgeField::Whole))
                    .help("if the two are one body, merge them into one element"),
                );
            }
            _ => {}
        }
    }
    // Through drivers are never branches: where only they join two parts, the parts'
    // through balance is over-determined.
    for &e in &order {
        let edge = &edges[e];
        if edge.kind.tree_class() != TreeClass::ThroughDriver || forest.equiv(edge.from, edge.to) {
            continue;
        }
        let cut: Vec<usize> = (0..edges.len())
            .filter(|&o| {
                edges[o].kind.tree_class() == TreeClass::ThroughDriver
                    && forest.equiv(edges[o].from, edge.from)
                        != forest.equiv(edges[o].to, edge.from)
            })
            .collect();
        let ids: Vec<&str> = cut.iter().map(|&o| edges[o].id).collect();
        diagnostics.push(
            Diagnostic::error(
                "through-driver-cutset",
                format!(
                    "through drivers {} form a cutset: they alone join two parts of the graph, so the \
                     through balance between the parts fixes their sum",
                    ids.join(", ")
                ),
            )
            .edges(ids.iter().copied())
            .at(Place::Edge(e, crate::diagnostic::EdgeField::Whole))
            .help("connect the parts with an element (an inertia, a joint, a resistor) as well"),
        );
        for &o in &cut {
            forest.union(edges[o].from, edges[o].to);
        }
    }
    (
        Tree::from_branches(edges.len(), branches, false),
        diagnostics,
    )
}

/// Checks a user-pinned tree given as edge indices (unknown ids are reported by the caller).
pub fn pinned_tree(
    node_count: usize,
    component_count: usize,
    edges: &[TreeEdge<'_>],
    listed: &[(usize, usize)],
) -> (Option<Tree>, Vec<Diagnostic>) {
    let mut diagnostics = Vec::new();
    let mut forest = UnionFind::<usize>::new(node_count);
    let mut branches = Vec::new();
    let mut seen = vec![false; edges.len()];
    for &(position, e) in listed {
        let edge = &edges[e];
        if seen[e] {
            diagnostics.push(
                Diagnostic::error(
                    "pinned-tree-duplicate",
                    format!("the pinned tree lists edge {} twice", edge.id),
                )
                .edges([edge.id])
                .at(Place::TreeBranch(position)),
            );
            continue;
        }
        seen[e] = true;
        if edge.kind.tree_class() == TreeClass::ThroughDriver {
            diagnostics.push(
                Diagnostic::error(
                    "pinned-tree-through-driver",
                    format!(
                        "the pinned tree puts through driver {} in the tree",
                        edge.id
                    ),
                )
                .edges([edge.id])
                .at(Place::TreeBranch(position))
                .help("a through driver's through variable is given, so it must be a chord"),
            );
        }
        if !forest.union(edge.from, edge.to) {
            let ids = closed_loop(node_count, edges, &branches, e);
            diagnostics.push(
                Diagnostic::error(
                    "pinned-tree-loop",
                    format!(
                        "the pinned tree is not a tree: branches {} form a loop",
                        ids.join(", ")
                    ),
                )
                .edges(ids.iter().copied())
                .at(Place::TreeBranch(position)),
            );
            continue;
        }
        branches.push(e);
    }
    let needed = node_count - component_count;
    if branches.len() < needed {
        // Name the edges that could join what the pinned tree leaves apart.
        let joining: Vec<&str> = edges
            .iter()
            .filter(|e| !forest.equiv(e.from, e.to))
            .map(|e| e.id)
            .collect();
        diagnostics.push(
            Diagnostic::error(
                "pinned-tree-not-spanning",
                format!(
                    "the pinned tree does not span the graph: it has {} branches where {} are needed \
                     (nodes minus connected subgraphs); edges that could join its parts: {}",
                    branches.len(),
                    needed,
                    joining.join(", ")
                ),
            )
            .edges(joining.iter().copied())
            .at(Place::Tree),
        );
    }
    for (e, edge) in edges.iter().enumerate() {
        if edge.kind.tree_class() == TreeClass::AcrossDriver && !seen[e] {
            diagnostics.push(
                Diagnostic::warning(
                    "pinned-tree-not-normal",
                    format!(
                        "the pinned tree leaves across driver {} in the cotree",
                        edge.id
                    ),
                )
                .edges([edge.id])
                .at(Place::Tree)
                .help("a normal tree has every across driver as a branch"),
            );
        }
    }
    let ok = !diagnostics.iter().any(Diagnostic::is_error);
    let tree = ok.then(|| Tree::from_branches(edges.len(), branches, true));
    (tree, diagnostics)
}

/// The ids of the loop that edge `e` would close with the branches chosen so far:
/// the branches on the path between its ends, then `e` itself.
fn closed_loop<'a>(
    node_count: usize,
    edges: &[TreeEdge<'a>],
    branches: &[usize],
    e: usize,
) -> Vec<&'a str> {
    let path = tree_path(node_count, edges, branches, edges[e].from, edges[e].to);
    loop_ids(edges, &path, e)
}

/// The ids of a loop: the tree path's branches, then the edge that closes it.
fn loop_ids<'a>(edges: &[TreeEdge<'a>], path: &[usize], e: usize) -> Vec<&'a str> {
    path.iter()
        .map(|&b| edges[b].id)
        .chain([edges[e].id])
        .collect()
}

/// The branches on the path between two nodes of a (partial) forest, in path order.
fn tree_path(
    node_count: usize,
    edges: &[TreeEdge<'_>],
    branches: &[usize],
    a: usize,
    b: usize,
) -> Vec<usize> {
    let mut adjacency: Vec<Vec<(usize, usize)>> = vec![Vec::new(); node_count];
    for &e in branches {
        adjacency[edges[e].from].push((edges[e].to, e));
        adjacency[edges[e].to].push((edges[e].from, e));
    }
    let mut via: Vec<Option<(usize, usize)>> = vec![None; node_count];
    let mut seen = vec![false; node_count];
    let mut queue = std::collections::VecDeque::from([a]);
    seen[a] = true;
    while let Some(n) = queue.pop_front() {
        if n == b {
            break;
        }
        for &(m, e) in &adjacency[n] {
            if !seen[m] {
                seen[m] = true;
                via[m] = Some((n, e));
                queue.push_back(m);
            }
        }
    }
    let mut path = Vec::new();
    let mut n = b;
    while let Some((prev, e)) = via[n] {
        path.push(e);
        n = prev;
    }
    path.reverse();
    path
}
