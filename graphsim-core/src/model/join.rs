//! Joining one model into another: what `[[include]]` does.

use super::{Model, Node};
use std::collections::{HashMap, HashSet};

/// One reason two models cannot be joined.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum JoinProblem {
    #[error("`nodes` joins `{theirs}`, which the included model does not have")]
    UnknownIncludedNode { theirs: String },
    #[error("`nodes` joins `{theirs}` to `{ours}`, which this model does not have")]
    UnknownNode { theirs: String, ours: String },
    #[error("`nodes` joins `{theirs}` ({their_domain} domain) to `{ours}` ({our_domain} domain)")]
    DomainMismatch {
        theirs: String,
        their_domain: String,
        ours: String,
        our_domain: String,
    },
    /// `kind` is "parameter", "edge", "output", ...
    #[error("{kind} `{name}` is declared by both this model and the included one")]
    Clash { kind: &'static str, name: String },
    #[error("domain `{0}` is declared differently by this model and the included one")]
    DomainDiffers(String),
}

/// Every reason two models cannot be joined.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", .problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
pub struct JoinError {
    pub problems: Vec<JoinProblem>,
}

impl Model {
    /// Joins `other` into this model: its parameters, inputs, nodes, edges, transducers,
    /// switches, coefficients, variables, outputs and the figures drawn of them. Each `(theirs, ours)` in `nodes`
    /// makes node `theirs` of `other` the same node as `ours` here (a shared ground, a
    /// shaft the two graphs meet on). `other`'s pinned tree becomes a preference of this
    /// model's tree; its scenarios and characteristic stay behind: they describe it
    /// alone. The error lists every clash of names; nothing is joined then.
    pub fn join(&mut self, other: Model, nodes: &[(String, String)]) -> Result<(), JoinError> {
        let mut problems = self.node_problems(&other, nodes);
        problems.extend(self.clashes(&other, nodes));
        if !problems.is_empty() {
            return Err(JoinError { problems });
        }
        self.absorb(other, nodes);
        Ok(())
    }

    /// `other`'s parts added to this model's, each of `nodes`' (theirs, ours) made our
    /// node, without looking for clashes (the caller knows there are none: the
    /// instances of one component array).
    pub(crate) fn absorb(&mut self, other: Model, nodes: &[(String, String)]) {
        // By name, not by search: an array's instances come with thousands of pairs.
        let joined: HashMap<&str, &str> = (nodes.iter())
            .map(|(theirs, ours)| (theirs.as_str(), ours.as_str()))
            .collect();
        let renamed =
            |node: &str| -> String { joined.get(node).copied().unwrap_or(node).to_owned() };
        for domain in other.domains {
            if !self.domains.contains(&domain) {
                self.domains.push(domain);
            }
        }
        self.tree_preference.extend(
            other
                .tree
                .into_iter()
                .flatten()
                .chain(other.tree_preference),
        );
        self.parameters.extend(other.parameters);
        self.inputs.extend(other.inputs);
        self.nodes.extend(
            other
                .nodes
                .into_iter()
                .filter(|n| !joined.contains_key(n.name.as_str())),
        );
        self.edges.extend(other.edges.into_iter().map(|mut e| {
            e.from = renamed(&e.from);
            e.to = renamed(&e.to);
            e
        }));
        self.transducers.extend(other.transducers);
        self.switches.extend(other.switches);
        self.coefficients.extend(other.coefficients);
        self.variables.extend(other.variables);
        self.outputs.extend(other.outputs);
        self.figures.extend(other.figures);
    }

    /// The problems with the `nodes` that join the two graphs.
    fn node_problems<'a>(
        &'a self,
        other: &'a Model,
        nodes: &[(String, String)],
    ) -> Vec<JoinProblem> {
        let mut problems = Vec::new();
        let by_name = |m: &'a Model| -> HashMap<&'a str, &'a Node> {
            m.nodes.iter().map(|n| (n.name.as_str(), n)).collect()
        };
        let (theirs_by_name, ours_by_name) = (by_name(other), by_name(self));
        for (theirs, ours) in nodes {
            let their_node = theirs_by_name.get(theirs.as_str());
            let our_node = ours_by_name.get(ours.as_str());
            match (their_node, our_node) {
                (None, _) => problems.push(JoinProblem::UnknownIncludedNode {
                    theirs: theirs.clone(),
                }),
                (_, None) => problems.push(JoinProblem::UnknownNode {
                    theirs: theirs.clone(),
                    ours: ours.clone(),
                }),
                (Some(a), Some(b)) if a.domain != b.domain => {
                    problems.push(JoinProblem::DomainMismatch {
                        theirs: theirs.clone(),
                        their_domain: a.domain.clone(),
                        ours: ours.clone(),
                        our_domain: b.domain.clone(),
                    })
                }
                _ => {}
            }
        }
        problems
    }

    /// Names both models declare (a joined node is not a clash), and domains they
    /// declare differently.
    fn clashes(&self, other: &Model, nodes: &[(String, String)]) -> Vec<JoinProblem> {
        let joined: HashSet<&str> = nodes.iter().map(|(t, _)| t.as_str()).collect();
        let mut problems = Vec::new();
        let mut compare =
            |kind: &'static str, ours: Vec<&str>, theirs: Vec<&str>| {
                let ours: HashSet<&str> = ours.into_iter().collect();
                problems.extend(theirs.into_iter().filter(|name| ours.contains(name)).map(
                    |name| JoinProblem::Clash {
                        kind,
                        name: name.to_owned(),
                    },
                ));
            };
        compare(
            "node",
            self.nodes.iter().map(|n| n.name.as_str()).collect(),
            other
                .nodes
                .iter()
                .map(|n| n.name.as_str())
                .filter(|n| !joined.contains(n))
                .collect(),
        );
        for (kind, names) in [
            (
                "parameter",
                Model::parameter_names as fn(&Model) -> Vec<&str>,
            ),
            ("input", |m| {
                m.inputs.iter().map(|x| x.name.as_str()).collect()
            }),
            ("edge", |m| m.edges.iter().map(|x| x.id.as_str()).collect()),
            ("transducer", |m| {
                m.transducers.iter().map(|x| x.id.as_str()).collect()
            }),
            ("switch", |m| {
                m.switches.iter().map(|x| x.name.as_str()).collect()
            }),
            ("coefficient", |m| {
                m.coefficients.iter().map(|x| x.name.as_str()).collect()
            }),
            ("variable", |m| {
                m.variables.iter().map(|x| x.name.as_str()).collect()
            }),
            ("output", |m| {
                m.outputs.iter().map(|x| x.name.as_str()).collect()
            }),
            ("figure", |m| {
                m.figures.iter().map(|x| x.name.as_str()).collect()
            }),
        ] {
            compare(kind, names(self), names(other));
        }
        for domain in &other.domains {
            if let Some(mine) = self.domains.iter().find(|d| d.name == domain.name)
                && mine != domain
            {
                problems.push(JoinProblem::DomainDiffers(domain.name.clone()));
            }
        }
        problems
    }

    fn parameter_names(&self) -> Vec<&str> {
        self.parameters.iter().map(|p| p.name.as_str()).collect()
    }
}
