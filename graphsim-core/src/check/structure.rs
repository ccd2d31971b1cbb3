//! The structure: domains, nodes, edges and transducers, each entry on its own terms.

use super::{Checker, closest, did_you_mean};
use crate::diagnostic::{Diagnostic, EdgeField, Place, TransducerField};
use crate::expr;
use crate::model::*;
use std::collections::{HashMap, HashSet};

impl<'m> Checker<'m> {
    pub(super) fn domains(&mut self) {
        for (i, d) in self.model.domains.iter().enumerate() {
            if !expr::is_identifier(&d.through.symbol) || !expr::is_identifier(&d.across.symbol) {
                self.push(
                    Diagnostic::error(
                        "bad-domain",
                        format!(
                            "domain `{}`: variable symbols must be names such as `q` or `T`",
                            d.name
                        ),
                    )
                    .at(Place::Domain(i)),
                );
            }
            if d.through.symbol == d.across.symbol {
                self.push(
                    Diagnostic::error(
                        "bad-domain",
                        format!(
                            "domain `{}`: its through and across variables need different symbols",
                            d.name
                        ),
                    )
                    .at(Place::Domain(i)),
                );
            }
            if self.domains.add(d.clone()).is_err() {
                self.push(
                    Diagnostic::error(
                        "duplicate-domain",
                        format!("domain `{}` is declared twice or is built in", d.name),
                    )
                    .at(Place::Domain(i)),
                );
            }
        }
    }

    pub(super) fn nodes(&mut self) {
        for (i, n) in self.model.nodes.iter().enumerate() {
            if self.node_index.insert(&n.name, i).is_some() {
                self.push(
                    Diagnostic::error(
                        "duplicate-node",
                        format!("node `{}` is declared twice", n.name),
                    )
                    .at(Place::Node(i)),
                );
            }
            if self.domains.get(&n.domain).is_none() {
                let names: Vec<&str> = self.domains.iter().map(|d| d.name.as_str()).collect();
                let hint = did_you_mean(closest(&n.domain, names.iter().copied()));
                self.push(
                    Diagnostic::error(
                        "unknown-domain",
                        format!(
                            "node `{}` is in domain `{}`, which is not known{hint}",
                            n.name, n.domain
                        ),
                    )
                    .at(Place::Node(i))
                    .help(format!(
                        "known domains: {}; a model can declare more with [[domain]]",
                        names.join(", ")
                    )),
                );
            }
        }
    }

    /// Per-edge checks; returns each edge's kind where its type is known.
    pub(super) fn edges(&mut self) -> Vec<Option<EdgeKind>> {
        let model = self.model;
        let mut kinds = Vec::with_capacity(model.edges.len());
        let mut degree = vec![0usize; model.nodes.len()];
        for (i, e) in model.edges.iter().enumerate() {
            self.edge_id(i, e);
            let edge_type = self.edge_type(i, e);
            kinds.push(edge_type.map(|t| t.kind));
            let domain = self.edge_ends(i, e, &mut degree);
            if let (Some(t), Some(d)) = (edge_type, domain)
                && let Some(required) = t.domain
                && required != d
            {
                self.push(
                    Diagnostic::error(
                        "edge-type-domain",
                        format!("edge {} is a `{}`, which belongs in the {required} domain, but joins {d} nodes", e.id, t.name),
                    )
                    .edges([e.id.as_str()])
                    .at(Place::Edge(i, EdgeField::Type))
                    .help("use the generic type (across_storage, through_storage, damper, resistor, ...) for other domains"),
                );
            }
            if let Some(t) = edge_type {
                self.edge_fields(i, e, t.kind);
            }
        }
        self.node_degrees(&degree);
        kinds
    }

    fn edge_id(&mut self, i: usize, e: &'m Edge) {
        if e.id.trim().is_empty() {
            self.push(
                Diagnostic::error(
                    "missing-id",
                    format!("edge number {} has an empty id", i + 1),
                )
                .at(Place::Edge(i, EdgeField::Id)),
            );
        } else if let Some(&first) = self.edge_index.get(e.id.as_str()) {
            self.push(
                Diagnostic::error(
                    "duplicate-edge-id",
                    format!(
                        "edge id `{}` is used twice (edges number {} and {})",
                        e.id,
                        first + 1,
                        i + 1
                    ),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Id))
                .help("every edge needs an id of its own"),
            );
        } else {
            self.edge_index.insert(&e.id, i);
        }
    }

    fn edge_type(&mut self, i: usize, e: &Edge) -> Option<&'static EdgeType> {
        let edge_type = edge_type_named(&e.type_name);
        if edge_type.is_none() {
            let hint = did_you_mean(closest(&e.type_name, EDGE_TYPES.iter().map(|t| t.name)));
            self.push(
                Diagnostic::error(
                    "unknown-edge-type",
                    format!("edge {}: `{}` is not an edge type{hint}", e.id, e.type_name),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Type))
                .help(format!(
                    "edge types: {}",
                    EDGE_TYPES
                        .iter()
                        .map(|t| t.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            );
        }
        edge_type
    }

    /// Checks both ends of an edge, counting them into `degree`; returns the edge's
    /// domain (its first end's).
    fn edge_ends(&mut self, i: usize, e: &Edge, degree: &mut [usize]) -> Option<&'m str> {
        let model = self.model;
        let mut domain: Option<&'m str> = None;
        for (end, field) in [(&e.from, EdgeField::From), (&e.to, EdgeField::To)] {
            let Some(&n) = self.node_index.get(end.as_str()) else {
                let hint = did_you_mean(closest(end, model.nodes.iter().map(|n| n.name.as_str())));
                self.push(
                    Diagnostic::error(
                        "unknown-node",
                        format!(
                            "edge {} ends at node `{end}`, which is not declared{hint}",
                            e.id
                        ),
                    )
                    .edges([e.id.as_str()])
                    .at(Place::Edge(i, field))
                    .help("declare the node under [nodes], or correct the edge's `from`/`to`"),
                );
                continue;
            };
            degree[n] += 1;
            let d = model.nodes[n].domain.as_str();
            match domain {
                None => domain = Some(d),
                Some(other) if other != d => self.push(
                    Diagnostic::error(
                        "mixed-domains",
                        format!(
                            "edge {} joins node `{}` ({other}) to node `{}` ({d}): an edge belongs to one domain",
                            e.id, e.from, e.to
                        ),
                    )
                    .edges([e.id.as_str()])
                    .at(Place::Edge(i, EdgeField::Whole))
                    .help("couple two domains with a transducer: two port edges, one in each domain"),
                ),
                Some(_) => {}
            }
        }
        if e.from == e.to {
            self.push(
                Diagnostic::error(
                    "self-loop",
                    format!("edge {} starts and ends at node `{}`", e.id, e.from),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Whole)),
            );
        }
        domain
    }

    /// A node no edge touches, or one edge alone, is a mistake.
    fn node_degrees(&mut self, degree: &[usize]) {
        let model = self.model;
        for (n, node) in model.nodes.iter().enumerate() {
            match degree[n] {
                0 => self.push(
                    Diagnostic::error(
                        "dangling-node",
                        format!("node `{}` is declared but no edge touches it", node.name),
                    )
                    .at(Place::Node(n))
                    .help("remove it, or connect it"),
                ),
                1 => {
                    // Only a node touched once needs its edges named (a scan of all edges,
                    // so not for every node of a large graph).
                    let edges_here: Vec<&str> = model
                        .edges
                        .iter()
                        .filter(|e| e.from == node.name || e.to == node.name)
                        .map(|e| e.id.as_str())
                        .collect();
                    if let [only] = edges_here[..] {
                        if node.port {
                            // A component file checked on its own: a port's other side is
                            // whatever the file is used in, here nothing.
                            self.push(
                                Diagnostic::warning(
                                    "open-port",
                                    format!(
                                        "port `{}` is open, touched by edge {only} alone: on its own the file carries no \
                                         through variable at it (bind it where the file is used as a component)",
                                        node.name
                                    ),
                                )
                                .edges([only])
                                .at(Place::Node(n)),
                            );
                        } else {
                            self.push(
                                Diagnostic::error(
                                    "dangling-node",
                                    format!(
                                        "node `{}` is touched by edge {only} alone: the through balance would force that edge's \
                                         through variable to zero",
                                        node.name
                                    ),
                                )
                                .edges([only])
                                .at(Place::Node(n))
                                .help("connect the node to the rest of its subgraph, or check the edge's `from`/`to`"),
                            );
                        }
                    }
                }
                _ => {}
            }
        }
    }

    fn edge_fields(&mut self, i: usize, e: &Edge, kind: EdgeKind) {
        match (kind.value(), &e.value) {
            (ValueRule::Required(meaning), None) => self.push(
                Diagnostic::error(
                    "missing-value",
                    format!("edge {} (`{}`) needs `value`: {meaning}", e.id, e.type_name),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Whole)),
            ),
            (ValueRule::Forbidden, Some(_)) => self.push(
                Diagnostic::error(
                    "unexpected-value",
                    format!(
                        "edge {} (`{}`) takes no `value`{}",
                        e.id,
                        e.type_name,
                        if kind.law(None) == Law::Transducer {
                            ": a port's equations come from its transducer"
                        } else {
                            ""
                        }
                    ),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Value)),
            ),
            _ => {}
        }
        if e.gives.is_some() && !kind.has_choice_of_variable() {
            self.push(
                Diagnostic::error(
                    "unexpected-gives",
                    format!("edge {}: only a `loss` takes `gives`", e.id),
                )
                .edges([e.id.as_str()])
                .at(Place::Edge(i, EdgeField::Whole)),
            );
        }
    }

    pub(super) fn transducers(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        let mut owner: HashMap<&'m str, &'m str> = HashMap::new();
        let mut ids = HashSet::new();
        for (i, t) in model.transducers.iter().enumerate() {
            if !ids.insert(t.id.as_str()) {
                self.push(
                    Diagnostic::error(
                        "duplicate-transducer-id",
                        format!("transducer id `{}` is used twice", t.id),
                    )
                    .at(Place::Transducer(i, TransducerField::Whole)),
                );
            }
            self.transducer_shape(i, t);
            for (port, id) in t.edges.iter().enumerate() {
                self.transducer_port(i, t, port, id, kinds, &mut owner);
            }
        }
        for (e, edge) in model.edges.iter().enumerate() {
            if kinds[e].is_some_and(EdgeKind::is_port) && !owner.contains_key(edge.id.as_str()) {
                self.push(
                    Diagnostic::error(
                        "orphan-port",
                        format!("edge {} is a port, but no transducer names it", edge.id),
                    )
                    .edges([edge.id.as_str()])
                    .at(Place::Edge(e, EdgeField::Type))
                    .help("add a [[transducer]] with this edge in its `edges`"),
                );
            }
        }
    }

    /// A transducer's type, its two edges and its domains list.
    fn transducer_shape(&mut self, i: usize, t: &Transducer) {
        if t.kind().is_none() {
            let names = TransducerKind::ALL.map(TransducerKind::as_str);
            let hint = did_you_mean(closest(&t.type_name, names));
            self.push(
                Diagnostic::error(
                    "unknown-transducer-type",
                    format!(
                        "transducer `{}`: `{}` is not a transducer type{hint}",
                        t.id, t.type_name
                    ),
                )
                .at(Place::Transducer(i, TransducerField::Type))
                .help(format!("transducer types: {}", names.join(", "))),
            );
        }
        if t.edges.len() != 2 {
            self.push(
                Diagnostic::error(
                    "transducer-edges",
                    format!(
                        "transducer `{}` names {} edges; it needs exactly two (port a, port b)",
                        t.id,
                        t.edges.len()
                    ),
                )
                .edges(t.edges.iter().map(String::as_str))
                .at(Place::Transducer(i, TransducerField::Edges)),
            );
        }
        if t.edges.len() == 2 && t.edges[0] == t.edges[1] {
            self.push(
                Diagnostic::error(
                    "transducer-edges",
                    format!("transducer `{}` names edge {} twice", t.id, t.edges[0]),
                )
                .edges([t.edges[0].as_str()])
                .at(Place::Transducer(i, TransducerField::Edges)),
            );
        }
        if let Some(domains) = &t.domains
            && domains.len() != t.edges.len()
        {
            self.push(
                Diagnostic::error(
                    "transducer-domains",
                    format!(
                        "transducer `{}` lists {} domains for {} edges",
                        t.id,
                        domains.len(),
                        t.edges.len()
                    ),
                )
                .at(Place::Transducer(i, TransducerField::Domains)),
            );
        }
    }

    /// One port of a transducer: an existing `port` edge of no other transducer, in the
    /// domain the transducer lists for it.
    fn transducer_port(
        &mut self,
        i: usize,
        t: &'m Transducer,
        port: usize,
        id: &'m str,
        kinds: &[Option<EdgeKind>],
        owner: &mut HashMap<&'m str, &'m str>,
    ) {
        let model = self.model;
        let Some(&e) = self.edge_index.get(id) else {
            self.push(
                Diagnostic::error(
                    "transducer-missing-edge",
                    format!(
                        "transducer `{}` names edge {id}, which does not exist",
                        t.id
                    ),
                )
                .edges([id])
                .at(Place::Transducer(i, TransducerField::Edges))
                .help("add the edge with `type = \"port\"`, or correct the id"),
            );
            return;
        };
        if !kinds[e].is_some_and(EdgeKind::is_port) {
            self.push(
                Diagnostic::error(
                    "transducer-edge-not-port",
                    format!(
                        "transducer `{}` names edge {id}, which is a `{}`, not a `port`",
                        t.id, model.edges[e].type_name
                    ),
                )
                .edges([id])
                .at(Place::Transducer(i, TransducerField::Edges)),
            );
        }
        if let Some(previous) = owner.insert(id, &t.id) {
            self.push(
                Diagnostic::error(
                    "port-shared",
                    format!(
                        "edge {id} is a port of both transducer `{previous}` and transducer `{}`",
                        t.id
                    ),
                )
                .edges([id])
                .at(Place::Transducer(i, TransducerField::Edges)),
            );
        }
        let actual = self
            .node_index
            .get(model.edges[e].from.as_str())
            .map(|&n| model.nodes[n].domain.as_str());
        if let (Some(domains), Some(actual)) = (&t.domains, actual)
            && let Some(expected) = domains.get(port)
            && expected != actual
        {
            self.push(
                Diagnostic::error(
                    "transducer-wrong-domain",
                    format!(
                        "transducer `{}` expects port {} (edge {id}) in the {expected} domain, but the edge is {actual}",
                        t.id,
                        ["a", "b"].get(port).unwrap_or(&"?")
                    ),
                )
                .edges([id])
                .at(Place::Transducer(i, TransducerField::Domains)),
            );
        }
    }
}
