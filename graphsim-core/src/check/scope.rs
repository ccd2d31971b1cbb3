//! Names and scopes: what every name an expression may use refers to.

use super::Checker;
use crate::diagnostic::{Diagnostic, EdgeField, Place};
use crate::domain::VariableKind;
use crate::expr;
use crate::graph::edge_variable_name;
use crate::model::EdgeKind;

/// What a name in an expression refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Meaning {
    Parameter,
    Input,
    Coefficient(usize),
    Variable,
    EdgeVariable,
    Output,
    Time,
}

impl Meaning {
    pub(super) fn describe(self) -> &'static str {
        match self {
            Meaning::Parameter => "a parameter",
            Meaning::Input => "an input",
            Meaning::Coefficient(_) => "a coefficient",
            Meaning::Variable => "a named variable",
            Meaning::EdgeVariable => "an edge variable",
            Meaning::Output => "an output",
            Meaning::Time => "time",
        }
    }

    pub(super) fn is_state_dependent(self) -> bool {
        matches!(
            self,
            Meaning::Variable | Meaning::EdgeVariable | Meaning::Coefficient(_)
        )
    }
}

/// Which names an expression may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Context {
    /// Terminal equations, coefficients, guards, outputs: everything but outputs.
    Equation,
    /// A plain transformer's ratio: parameters only.
    Constant,
    /// A scenario's input function: time and parameters.
    InputFunction,
    /// A stop condition: anything, outputs included.
    StopCondition,
}

impl Context {
    pub(super) fn allows(self, meaning: Meaning) -> bool {
        match self {
            Context::Equation => meaning != Meaning::Output,
            Context::Constant => meaning == Meaning::Parameter,
            Context::InputFunction => matches!(meaning, Meaning::Parameter | Meaning::Time),
            Context::StopCondition => true,
        }
    }
}

/// Names Rust takes for itself even as raw identifiers (`r#self` is not one), or that are
/// no name at all: no parameter may have them.
const NOT_A_FIELD: [&str; 5] = ["self", "Self", "super", "crate", "_"];

/// Whether `name` can name a parameter: an identifier of expressions that generated code
/// can make a field of `Params` (keywords become raw identifiers; `self` and its kin
/// cannot).
pub fn can_name_a_parameter(name: &str) -> bool {
    expr::is_identifier(name) && !NOT_A_FIELD.contains(&name)
}

impl Checker<'_> {
    fn declare(&mut self, name: &str, meaning: Meaning, place: Place) {
        if !expr::is_qualified_name(name) {
            self.push(
                Diagnostic::error(
                    "bad-name",
                    format!("`{name}` cannot be used in expressions: names are letters, digits and `_`, not starting with a digit (a component's parts are reached with `.`)"),
                )
                .at(place),
            );
            return;
        }
        if name == expr::TIME || expr::FUNCTIONS.contains(&name) {
            self.push(
                Diagnostic::error(
                    "reserved-name",
                    format!("`{name}` is reserved (time or a function) and cannot be declared"),
                )
                .at(place),
            );
            return;
        }
        if let Some(previous) = self.scope.insert(name.to_owned(), meaning) {
            self.push(
                Diagnostic::error(
                    "name-clash",
                    format!("`{name}` is declared as {} and as {}", previous.describe(), meaning.describe()),
                )
                .at(place)
                .help("every parameter, input, coefficient, variable and output needs a name of its own"),
            );
        }
    }

    pub(super) fn build_scope(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        self.scope.insert(expr::TIME.to_owned(), Meaning::Time);
        for (i, p) in model.parameters.iter().enumerate() {
            self.declare(&p.name, Meaning::Parameter, Place::Parameter(i));
            if expr::is_identifier(&p.name) && !can_name_a_parameter(&p.name) {
                self.push(
                    Diagnostic::error(
                        "reserved-name",
                        format!("`{}` cannot name a parameter: generated code makes each parameter a field of `Params`, and Rust allows no field of that name", p.name),
                    )
                    .at(Place::Parameter(i))
                    .help("rename it (keywords such as `type` or `fn` are fine: they become raw identifiers)"),
                );
            }
            if !p.value.is_finite() {
                self.push(
                    Diagnostic::error(
                        "bad-parameter",
                        format!(
                            "parameter `{}` has the value {}, which is not a finite number",
                            p.name, p.value
                        ),
                    )
                    .at(Place::Parameter(i)),
                );
            }
        }
        for (i, input) in model.inputs.iter().enumerate() {
            self.declare(&input.name, Meaning::Input, Place::Input(i));
        }
        for (i, c) in model.coefficients.iter().enumerate() {
            self.declare(
                &c.name,
                Meaning::Coefficient(i),
                Place::Coefficient(i, None),
            );
        }
        for (i, v) in model.variables.iter().enumerate() {
            self.declare(&v.name, Meaning::Variable, Place::Variable(i));
            if !self.edge_index.contains_key(v.edge.as_str()) {
                self.push(
                    Diagnostic::error(
                        "unknown-edge",
                        format!(
                            "variable `{}` names edge {}, which does not exist",
                            v.name, v.edge
                        ),
                    )
                    .edges([v.edge.as_str()])
                    .at(Place::Variable(i)),
                );
            }
        }
        for (i, o) in model.outputs.iter().enumerate() {
            self.declare(&o.name, Meaning::Output, Place::Output(i));
        }
        self.edge_variables(kinds);
    }

    /// Every edge variable's name (`tau_5`, `Q_29`), unless a named variable is it.
    fn edge_variables(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        for (e, edge) in model.edges.iter().enumerate() {
            let (instance, own) = expr::split_qualified(&edge.id);
            let named = instance.map_or_else(|| format!("x{own}"), |i| format!("{i}.x{own}"));
            if kinds[e].is_none() || !expr::is_qualified_name(&named) {
                continue;
            }
            let Some(domain) = self
                .node_index
                .get(edge.from.as_str())
                .and_then(|&n| self.domains.get(&model.nodes[n].domain))
                .cloned()
            else {
                continue;
            };
            for kind in [VariableKind::Through, VariableKind::Across] {
                let name = edge_variable_name(&domain, &edge.id, kind);
                let aliases_itself = model
                    .variables
                    .iter()
                    .any(|v| v.name == name && v.edge == edge.id && v.variable == kind);
                if aliases_itself {
                    continue;
                }
                if let Some(previous) = self.scope.insert(name.clone(), Meaning::EdgeVariable)
                    && previous != Meaning::EdgeVariable
                {
                    self.push(
                        Diagnostic::error(
                            "name-clash",
                            format!(
                                "`{name}` is {} and also the {} variable of edge {}",
                                previous.describe(),
                                kind.as_str(),
                                edge.id
                            ),
                        )
                        .edges([edge.id.as_str()])
                        .at(Place::Edge(e, EdgeField::Id)),
                    );
                }
            }
        }
    }
}
