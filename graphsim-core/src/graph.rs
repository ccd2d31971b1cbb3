//! The checked linear graph: a valid model with its topology, connected subgraphs,
//! tree and fundamental matrices. [`crate::check`] validates a model and builds its
//! [`Graph`]; a graph exists only for a model that holds together, and its parts are
//! read through accessors so that they stay consistent with each other.

use crate::diagnostic::{Diagnostic, Place};
use crate::domain::{Domain, DomainRegistry, VariableKind};
use crate::matrices::{Endpoints, FundamentalMatrices, fundamental_matrices};
use crate::model::*;
use crate::tree::{Tree, TreeEdge, normal_tree, pinned_tree};
use nalgebra::DMatrix;
use petgraph::graph::{DiGraph, NodeIndex};
use std::collections::{HashMap, HashSet};

/// A model that passed validation, with its graph, tree and fundamental matrices.
#[derive(Debug, Clone)]
pub struct Graph {
    model: Model,
    domains: DomainRegistry,
    /// Node weights are indices into `model.nodes`, edge weights into `model.edges`;
    /// petgraph's edge index equals the model's edge index.
    topology: DiGraph<usize, usize>,
    /// The terminal-equation kind of each edge, in model order.
    kinds: Vec<EdgeKind>,
    components: Vec<Component>,
    tree: Tree,
    matrices: FundamentalMatrices,
}

/// A connected subgraph: its nodes (model indices, file order) and its datum.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct Component {
    pub nodes: Vec<usize>,
    pub datum: usize,
    pub domain: String,
}

impl Graph {
    /// Builds the graph of a model whose structure checked (every node and edge known,
    /// every edge of a known kind); returns what the tree selection found alongside.
    pub(crate) fn build(
        model: &Model,
        domains: DomainRegistry,
        kinds: Vec<EdgeKind>,
        node_index: &HashMap<&str, usize>,
        edge_index: &HashMap<&str, usize>,
    ) -> (Option<Graph>, Vec<Diagnostic>) {
        GraphBuilder {
            model,
            domains,
            node_index,
            edge_index,
            diagnostics: Vec::new(),
        }
        .build(kinds)
    }

    /// The model, as checked.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The built-in domains and those the model declares.
    pub fn domains(&self) -> &DomainRegistry {
        &self.domains
    }

    pub fn topology(&self) -> &DiGraph<usize, usize> {
        &self.topology
    }

    /// Each edge's kind, in model order.
    pub fn kinds(&self) -> &[EdgeKind] {
        &self.kinds
    }

    pub fn kind(&self, e: usize) -> EdgeKind {
        self.kinds[e]
    }

    /// The connected subgraphs, each with its datum node.
    pub fn components(&self) -> &[Component] {
        &self.components
    }

    pub fn tree(&self) -> &Tree {
        &self.tree
    }

    pub fn matrices(&self) -> &FundamentalMatrices {
        &self.matrices
    }

    pub fn edge(&self, e: usize) -> &Edge {
        &self.model.edges[e]
    }

    pub fn edge_index(&self, id: &str) -> Option<usize> {
        self.model.edges.iter().position(|e| e.id == id)
    }

    pub fn domain_of_edge(&self, e: usize) -> &Domain {
        let (from, _) = self
            .topology
            .edge_endpoints(petgraph::graph::EdgeIndex::new(e))
            .expect("every model edge is in the topology");
        let node = self.topology[from];
        self.domains
            .get(&self.model.nodes[node].domain)
            .expect("checked")
    }

    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.model.nodes.iter().position(|n| n.name == name)
    }

    /// The name an expression uses for an edge variable, e.g. `tau_5` or `Q_29`.
    pub fn edge_variable_name(&self, e: usize, kind: VariableKind) -> String {
        edge_variable_name(self.domain_of_edge(e), &self.model.edges[e].id, kind)
    }

    /// The user's name for an edge variable where there is one, else the edge variable name.
    pub fn variable_name(&self, e: usize, kind: VariableKind) -> String {
        let id = &self.model.edges[e].id;
        self.model
            .variables
            .iter()
            .find(|v| &v.edge == id && v.variable == kind)
            .map(|v| v.name.clone())
            .unwrap_or_else(|| self.edge_variable_name(e, kind))
    }

    /// The incidence matrix, one row per node in model order: +1 where an edge leaves
    /// the node (`from`), −1 where it enters (`to`).
    pub fn incidence(&self) -> DMatrix<i32> {
        let mut a = DMatrix::zeros(self.model.nodes.len(), self.model.edges.len());
        for edge in self.topology.edge_indices() {
            let (from, to) = self.topology.edge_endpoints(edge).expect("edge exists");
            a[(self.topology[from], edge.index())] = 1;
            a[(self.topology[to], edge.index())] = -1;
        }
        a
    }

    /// The incidence matrix without each subgraph's datum row: of full row rank.
    pub fn reduced_incidence(&self) -> DMatrix<i32> {
        let full = self.incidence();
        let datums: HashSet<usize> = self.components.iter().map(|c| c.datum).collect();
        let rows: Vec<usize> = (0..self.model.nodes.len())
            .filter(|n| !datums.contains(n))
            .collect();
        DMatrix::from_fn(rows.len(), full.ncols(), |r, c| full[(rows[r], c)])
    }
}

pub fn edge_variable_name(domain: &Domain, id: &str, kind: VariableKind) -> String {
    let symbol = &domain.variable(kind).symbol;
    // An edge of a component's instance (`front_axle.5`) has its variables inside the
    // instance too: `front_axle.omega_5`.
    match crate::expr::split_qualified(id) {
        (Some(instance), own) => format!("{instance}.{symbol}_{own}"),
        (None, _) => format!("{symbol}_{id}"),
    }
}

/// What building a graph needs of the checks before it.
struct GraphBuilder<'a> {
    model: &'a Model,
    domains: DomainRegistry,
    node_index: &'a HashMap<&'a str, usize>,
    edge_index: &'a HashMap<&'a str, usize>,
    diagnostics: Vec<Diagnostic>,
}

impl GraphBuilder<'_> {
    fn push(&mut self, d: Diagnostic) {
        self.diagnostics.push(d);
    }

    /// The topology, connected subgraphs, tree and matrices of a model whose parts all check.
    fn build(mut self, kinds: Vec<EdgeKind>) -> (Option<Graph>, Vec<Diagnostic>) {
        let model = self.model;
        let mut topology =
            DiGraph::<usize, usize>::with_capacity(model.nodes.len(), model.edges.len());
        let nodes: Vec<NodeIndex> = (0..model.nodes.len())
            .map(|n| topology.add_node(n))
            .collect();
        let mut endpoints = Vec::with_capacity(model.edges.len());
        for (e, edge) in model.edges.iter().enumerate() {
            let (from, to) = (
                self.node_index[edge.from.as_str()],
                self.node_index[edge.to.as_str()],
            );
            topology.add_edge(nodes[from], nodes[to], e);
            endpoints.push(Endpoints { from, to });
        }
        let components = self.components(&topology);
        let tree_edges: Vec<TreeEdge<'_>> = model
            .edges
            .iter()
            .zip(&endpoints)
            .zip(&kinds)
            .map(|((edge, ends), &kind)| TreeEdge {
                id: &edge.id,
                kind,
                from: ends.from,
                to: ends.to,
            })
            .collect();
        let (tree, diagnostics) = match &model.tree {
            Some(listed) => {
                let mut indices = Vec::new();
                for (position, id) in listed.iter().enumerate() {
                    match self.edge_index.get(id.as_str()) {
                        Some(&e) => indices.push((position, e)),
                        None => self.push(
                            Diagnostic::error(
                                "pinned-tree-unknown-edge",
                                format!("the pinned tree lists edge {id}, which does not exist"),
                            )
                            .edges([id.as_str()])
                            .at(Place::TreeBranch(position)),
                        ),
                    }
                }
                pinned_tree(model.nodes.len(), components.len(), &tree_edges, &indices)
            }
            None => {
                let mut preferred = Vec::new();
                for id in &model.tree_preference {
                    match self.edge_index.get(id.as_str()) {
                        Some(&e) => preferred.push(e),
                        None => self.push(
                            Diagnostic::error(
                                "tree-preference-unknown-edge",
                                format!("the tree prefers edge {id}, which does not exist"),
                            )
                            .edges([id.as_str()])
                            .at(Place::Tree),
                        ),
                    }
                }
                let (tree, diagnostics) = normal_tree(model.nodes.len(), &tree_edges, &preferred);
                (Some(tree), diagnostics)
            }
        };
        let tree_ok = !diagnostics.iter().any(Diagnostic::is_error);
        self.diagnostics.extend(diagnostics);
        let Some(tree) = tree.filter(|_| tree_ok) else {
            return (None, self.diagnostics);
        };
        let matrices =
            fundamental_matrices(model.nodes.len(), &endpoints, &tree.branches, &tree.chords);
        let graph = Graph {
            model: model.clone(),
            domains: self.domains,
            topology,
            kinds,
            components,
            tree,
            matrices,
        };
        (Some(graph), self.diagnostics)
    }

    fn components(&mut self, topology: &DiGraph<usize, usize>) -> Vec<Component> {
        let model = self.model;
        let mut forest = petgraph::unionfind::UnionFind::<usize>::new(model.nodes.len());
        for edge in topology.edge_indices() {
            let (a, b) = topology.edge_endpoints(edge).expect("edge exists");
            forest.union(a.index(), b.index());
        }
        let mut by_root: Vec<(usize, Vec<usize>)> = Vec::new();
        for n in 0..model.nodes.len() {
            let root = forest.find(n);
            match by_root.iter_mut().find(|(r, _)| *r == root) {
                Some((_, members)) => members.push(n),
                None => by_root.push((root, vec![n])),
            }
        }
        let mut components = Vec::new();
        for (_, members) in by_root {
            let marked: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&n| model.nodes[n].datum)
                .collect();
            if marked.len() > 1 {
                let names: Vec<&str> = marked
                    .iter()
                    .map(|&n| model.nodes[n].name.as_str())
                    .collect();
                self.push(
                    Diagnostic::error(
                        "several-datums",
                        format!("nodes {} are all marked as datum, but they are in one connected subgraph", names.join(", ")),
                    )
                    .at(Place::Node(marked[1]))
                    .help("keep `datum = true` on one node per connected subgraph"),
                );
            }
            let datum = marked.first().copied().unwrap_or(members[0]);
            components.push(Component {
                domain: model.nodes[datum].domain.clone(),
                nodes: members,
                datum,
            });
        }
        components
    }
}
