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
pub use scope::can_name_a_parameter;
mod report_json;
mod structure;
mod units;

pub use units::{UNIT_CODES, strict_units};

pub use crate::suggest::{closest, did_you_mean, nearest_hint};
pub use report_json::{diagnostic_json, report_json};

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
    /// The parameters whose value is 0 (a division by one is refused).
    zero_parameters: std::collections::HashSet<&'m str>,
    limits: crate::Limits,
}

/// How strictly [`check_with`] judges a model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct CheckOptions {
    /// Every unit finding (an unknown unit, a dimension that does not match its
    /// equation) is an error, not a warning: the model then has no graph.
    pub strict_units: bool,
    /// The sizes the model may reach: its modes, its expressions, its tables.
    pub limits: crate::Limits,
}

impl CheckOptions {
    pub fn strict_units(mut self, strict: bool) -> CheckOptions {
        self.strict_units = strict;
        self
    }

    pub fn within(mut self, limits: crate::Limits) -> CheckOptions {
        self.limits = limits;
        self
    }
}

/// Validates a model and, if it holds together, builds its graph, tree and matrices.
/// Every problem found is reported, not just the first.
pub fn check(model: &Model) -> Report {
    check_with(model, &CheckOptions::default())
}

/// [`check`], as strictly as `options` say.
pub fn check_with(model: &Model, options: &CheckOptions) -> Report {
    let mut c = Checker {
        model,
        diagnostics: Vec::new(),
        domains: DomainRegistry::default(),
        node_index: HashMap::new(),
        edge_index: HashMap::new(),
        scope: HashMap::new(),
        zero_parameters: model
            .parameters
            .iter()
            .filter(|p| p.value == 0.0)
            .map(|p| p.name.as_str())
            .collect(),
        limits: options.limits,
    };
    c.model_name();
    c.domains();
    c.nodes();
    let kinds = c.edges();
    c.transducers(&kinds);
    c.mode_count(&kinds);
    // The tree needs only nodes and edges; problems in expressions and scenarios do not
    // keep it from being chosen, so loops of drivers are reported alongside them.
    let structure_ok = !c.has_errors();
    c.build_scope(&kinds);
    c.expressions(&kinds);
    c.scenarios(&kinds);
    c.characteristic();
    c.figures();
    c.units(&kinds);
    if options.strict_units {
        strict_units(&mut c.diagnostics);
    }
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

/// Whether `name` can name a model: it becomes the file a build script writes and the
/// module a crate includes, so letters, digits, `_` and `-` only, not starting with `-`.
pub fn is_safe_model_name(name: &str) -> bool {
    const LONGEST: usize = 100;
    !name.is_empty()
        && name.len() <= LONGEST
        && !name.starts_with('-')
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl Checker<'_> {
    fn push(&mut self, d: Diagnostic) {
        self.diagnostics.push(d);
    }

    fn model_name(&mut self) {
        let name = &self.model.name;
        if !is_safe_model_name(name) {
            self.push(
                Diagnostic::error(
                    "bad-model-name",
                    format!("the model's name `{name}` can only have letters, digits, `_` and `-` (up to 100, not starting with `-`)"),
                )
                .at(crate::diagnostic::Place::File)
                .help("the name becomes the file a build script writes and the figures' names; write it as an identifier, e.g. `my_motor`"),
            );
        }
    }

    /// Two-mode elements and switches multiply into modes, each derived on its own: their
    /// number is bounded before any is made.
    fn mode_count(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        let per_edge = kinds.iter().flatten().map(|k| k.modes().len().max(1));
        let per_switch = model.switches.iter().map(|s| s.modes.len().max(1));
        let count = per_edge
            .chain(per_switch)
            .fold(1u64, |n, m| n.saturating_mul(m as u64));
        if let Err(over) = self.limits.check("modes", "the number of modes", count) {
            let elements = kinds
                .iter()
                .flatten()
                .filter(|k| !k.modes().is_empty())
                .count()
                + model.switches.len();
            self.push(
                Diagnostic::error(
                    "too-many-modes",
                    format!("the model's {elements} two-mode elements and switches multiply into modes: {over}"),
                )
                .at(crate::diagnostic::Place::File)
                .help("each mode's equations are derived on their own; group switches that always change together into one"),
            );
            return;
        }
        let derived = count.saturating_mul(model.expression_bytes());
        let limits = self.limits;
        let what = format!(
            "the text derived over the model's {count} modes (its expressions' bytes times the modes)"
        );
        if let Err(over) = limits.check("derived_bytes", what, derived) {
            self.push(
                Diagnostic::error("too-large", over.to_string())
                    .at(crate::diagnostic::Place::File)
                    .help("every mode reads every expression: fewer modes or shorter expressions (a long one can often be a coefficient per mode)"),
            );
        }
    }

    fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}
