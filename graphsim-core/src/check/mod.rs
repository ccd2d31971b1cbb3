//! Validation: [`check`] turns a [`Model`] into a [`Graph`] with its tree and
//! fundamental matrices, or says everything that is wrong with it.
//!
//! The checks run in stages, each its own module: the structure (domains, nodes, edges,
//! transducers), the names in scope, the expressions, the scenarios and the
//! characteristic. A stage reports what it finds and carries on, so that one run lists
//! every problem in a file; the graph is built only from a structure without errors.

mod expressions;
mod scenarios;
mod scope;
mod structure;
mod suggest;

pub(crate) use suggest::{closest, did_you_mean};

use crate::diagnostic::{Diagnostic, Severity, SourceMap, render};
use crate::domain::DomainRegistry;
use crate::graph::Graph;
use crate::model::{EdgeKind, Model};
use scope::Meaning;
use std::collections::HashMap;

/// The outcome of [`check`]: the graph when the model is valid, and every diagnostic.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Report {
    pub graph: Option<Graph>,
    pub diagnostics: Vec<Diagnostic>,
}

impl Report {
    pub fn is_ok(&self) -> bool {
        self.graph.is_some() && !self.diagnostics.iter().any(Diagnostic::is_error)
    }

    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
    }

    /// The diagnostics as text, without file positions (for builder models).
    pub fn diagnostics_text(&self) -> String {
        render(&self.diagnostics, None)
    }

    pub fn render(&self, source: &SourceMap) -> String {
        render(&self.diagnostics, Some(source))
    }
}

/// What the stages share: the model, what they found, and the indexes they build.
struct Checker<'m> {
    model: &'m Model,
    diagnostics: Vec<Diagnostic>,
    domains: DomainRegistry,
    node_index: HashMap<&'m str, usize>,
    edge_index: HashMap<&'m str, usize>,
    /// Every name an expression may use, with what it is.
    scope: HashMap<String, Meaning>,
}

/// Validates a model and, if it holds together, builds its graph, tree and matrices.
/// Every problem found is reported, not just the first.
pub fn check(model: &Model) -> Report {
    let mut c = Checker {
        model,
        diagnostics: Vec::new(),
        domains: DomainRegistry::default(),
        node_index: HashMap::new(),
        edge_index: HashMap::new(),
        scope: HashMap::new(),
    };
    c.domains();
    c.nodes();
    let kinds = c.edges();
    c.transducers(&kinds);
    // The tree needs only nodes and edges; problems in expressions and scenarios do not
    // keep it from being chosen, so loops of drivers are reported alongside them.
    let structure_ok = !c.has_errors();
    c.build_scope(&kinds);
    c.expressions(&kinds);
    c.scenarios(&kinds);
    c.characteristic();
    let graph = if structure_ok {
        let kinds: Vec<EdgeKind> = kinds.into_iter().flatten().collect();
        let (graph, found) = Graph::build(
            model,
            c.domains.clone(),
            kinds,
            &c.node_index,
            &c.edge_index,
        );
        c.diagnostics.extend(found);
        graph
    } else {
        None
    };
    let graph = graph.filter(|_| !c.has_errors());
    Report {
        graph,
        diagnostics: c.diagnostics,
    }
}

impl Checker<'_> {
    fn push(&mut self, d: Diagnostic) {
        self.diagnostics.push(d);
    }

    fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}
