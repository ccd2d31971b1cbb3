//! Every terminal equation as a residual in the primaries, from each kind's [`Law`].

use super::symbols::{error, special_functions};
use super::{Deriver, ModeDerivation};
use graphsim_core::diagnostic::abbreviated;
use graphsim_core::diagnostic::{Diagnostic, EdgeField, Place};
use graphsim_core::{Law, PortLaw, Quantity, ValueRule, VariableKind};
use std::collections::HashMap;
use symbolica::atom::Atom;

impl Deriver<'_> {
    /// An edge's `value` in a mode, in parentheses (`0` where an optional one is absent).
    pub(super) fn edge_value(
        &self,
        d: &ModeDerivation<'_>,
        e: usize,
    ) -> Result<String, Box<Diagnostic>> {
        let edge = &self.graph.model().edges[e];
        let source = edge.value.as_deref().unwrap_or("0");
        self.text(source, &d.coefficients)
            .map(|v| format!("({v})"))
            .map_err(|m| {
                Box::new(
                    error(
                        "expression",
                        format!("edge {} value `{}`: {m}", edge.id, abbreviated(source)),
                    )
                    .edges([edge.id.as_str()])
                    .at(Place::Edge(e, EdgeField::Value)),
                )
            })
    }

    /// An edge's variable or its rate, in primaries.
    pub(super) fn quantity(&self, e: usize, q: Quantity) -> String {
        self.variable_text(e, q.variable, q.rate)
    }

    pub(super) fn variable(&self, e: usize, variable: VariableKind) -> String {
        self.variable_text(e, variable, false)
    }

    /// [`Self::quantity`] as an atom, made from the primaries' symbols (no text for
    /// symbolica to read).
    fn quantity_atom(&self, e: usize, q: Quantity) -> Atom {
        self.variable_atom(e, q.variable, q.rate)
    }

    /// The law an edge follows in this mode: its kind's, or for a two-mode element the
    /// law of the mode it is in.
    fn law_in(&self, d: &ModeDerivation<'_>, e: usize) -> Result<Law, Box<Diagnostic>> {
        let edge = &self.graph.model().edges[e];
        match self.graph.kind(e).law(edge.gives) {
            Law::PerMode => self
                .graph
                .element_mode(d.mode, e)
                .map(|m| m.law())
                .ok_or_else(|| {
                    Box::new(error(
                        "internal",
                        format!("mode {} does not say the mode of edge {}", d.name, edge.id),
                    ))
                }),
            law => Ok(law),
        }
    }

    /// The residual of one edge's terminal equation (none for a port: its transducer's
    /// laws give it), its value read once per distinct text (`values`).
    fn edge_residual(
        &self,
        d: &ModeDerivation<'_>,
        e: usize,
        values: &mut HashMap<String, Atom>,
    ) -> Result<Option<Atom>, Box<Diagnostic>> {
        let mut read_value = || -> Result<Atom, Box<Diagnostic>> {
            let text = self.edge_value(d, e)?;
            if let Some(atom) = values.get(&text) {
                return Ok(atom.clone());
            }
            let atom = self
                .parse(&text)
                .map_err(|m| Box::new(error("symbolica", m)))?;
            values.insert(text, atom.clone());
            Ok(atom)
        };
        let value = match self.graph.kind(e).value() {
            ValueRule::Forbidden => Atom::num(0),
            ValueRule::Required(_) | ValueRule::Optional(_) => read_value()?,
        };
        Ok(match self.law_in(d, e)? {
            Law::Scaled { left, right } => {
                Some(self.quantity_atom(e, left) - value * self.quantity_atom(e, right))
            }
            Law::Given(v) => Some(self.variable_atom(e, v, false) - value),
            Law::Zero(v) => Some(self.variable_atom(e, v, false)),
            Law::Transducer | Law::PerMode => None,
        })
    }

    /// The residual of one of a transducer's laws, with the edge it counts for.
    fn port_residual(&self, edges: [usize; 2], law: PortLaw, value: &str) -> (String, usize) {
        let side =
            |(port, q): (graphsim_core::Port, Quantity)| self.quantity(edges[port.index()], q);
        let sign = if law.negated { "+" } else { "-" };
        (
            format!("{} {sign} {value}*{}", side(law.left), side(law.right)),
            edges[law.owner.index()],
        )
    }

    /// Residuals of every terminal equation, each with the edge whose equation it is:
    /// the edges' in model order, then each transducer's two.
    pub(super) fn residuals(
        &self,
        d: &ModeDerivation<'_>,
    ) -> Result<Vec<(Atom, usize)>, Vec<Diagnostic>> {
        let graph = self.graph;
        let model = graph.model();
        let mut residuals: Vec<(Atom, usize)> = Vec::new();
        let mut problems = Vec::new();
        let mut values = HashMap::new();
        for e in 0..model.edges.len() {
            match self.edge_residual(d, e, &mut values) {
                Ok(Some(atom)) => residuals.push((atom, e)),
                Ok(None) => {}
                Err(problem) => problems.push(*problem),
            }
        }
        let mut push =
            |text: String, owner: usize, problems: &mut Vec<Diagnostic>| match self.parse(&text) {
                Ok(atom) => residuals.push((atom, owner)),
                Err(m) => problems.push(error("symbolica", m)),
            };
        for tr in &model.transducers {
            let edges = [0, 1].map(|k| graph.edge_index(&tr.edges[k]).expect("checked"));
            let value = match self.text(&tr.value, &d.coefficients) {
                Ok(n) => format!("({n})"),
                Err(m) => {
                    problems.push(error(
                        "expression",
                        format!(
                            "transducer `{}` value `{}`: {m}",
                            tr.id,
                            abbreviated(&tr.value)
                        ),
                    ));
                    continue;
                }
            };
            for law in tr.kind().expect("checked").laws() {
                let (text, owner) = self.port_residual(edges, law, &value);
                push(text, owner, &mut problems);
            }
        }
        if problems.is_empty() {
            Ok(residuals)
        } else {
            Err(problems)
        }
    }

    /// The sign of each switch's condition in this mode: `sign(c)` is ±1 and `abs(c)`
    /// is ±c.
    pub(super) fn sign_rules(&self, d: &mut ModeDerivation<'_>) -> Result<(), Vec<Diagnostic>> {
        let (sign, abs) = special_functions();
        for s in &self.graph.model().switches {
            let positive = d.mode.element_mode(&s.name) == Some(s.modes[0].as_str());
            let c = self
                .read(&s.condition, &d.coefficients)
                .map_err(|m| d.fail("expression", format!("switch `{}` condition: {m}", s.name)))?;
            let unit = Atom::num(if positive { 1 } else { -1 });
            d.sign_rules
                .push((symbolica::function!(sign, &c), unit.clone()));
            d.sign_rules
                .push((symbolica::function!(abs, &c), &unit * &c));
        }
        Ok(())
    }
}
