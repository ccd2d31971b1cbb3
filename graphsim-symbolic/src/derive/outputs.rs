//! What a mode reports besides its dynamics: the outputs (named variables, every state,
//! the model's outputs, the power balance) and the guards that leave it.

use super::{Deriver, ModeDerivation};
use graphsim_core::diagnostic::Diagnostic;
use graphsim_core::equations::{self, Direction, Guard};
use graphsim_core::{EnergyRole, StoredEnergy, VariableKind};
use std::collections::HashSet;

impl Deriver<'_> {
    /// The outputs in order: named variables, every state of every mode not named
    /// already, the model's outputs, on request every edge variable, then the power
    /// balance's three terms.
    pub(super) fn outputs(&self, d: &mut ModeDerivation<'_>) -> Result<(), Vec<Diagnostic>> {
        let graph = self.graph;
        let model = graph.model();
        let mut output_names: Vec<(String, String)> = model
            .variables
            .iter()
            .map(|v| (v.name.clone(), v.name.clone()))
            .chain(
                model
                    .outputs
                    .iter()
                    .map(|o| (o.name.clone(), o.expression.clone())),
            )
            .collect();
        let mut named: HashSet<String> = output_names.iter().map(|(n, _)| n.clone()).collect();
        // Every state of every mode is an output, so that the runtime can carry the state
        // across a mode switch by name (a state a mode holds fixed comes out at its value).
        let state_outputs: Vec<(String, String)> = graph
            .states()
            .into_iter()
            .filter(|st| named.insert(st.name.clone()))
            .map(|st| {
                let name = graph.edge_variable_name(st.edge, st.variable);
                (st.name, name)
            })
            .collect();
        let at = model.variables.len();
        output_names.splice(at..at, state_outputs);
        if self.options.all_edge_variables {
            for e in 0..model.edges.len() {
                for kind in [VariableKind::Through, VariableKind::Across] {
                    let name = graph.edge_variable_name(e, kind);
                    if named.insert(name.clone()) {
                        output_names.push((name.clone(), name));
                    }
                }
            }
        }
        for (name, source) in &output_names {
            let atom = self
                .read(source, &d.coefficients)
                .map_err(|m| d.fail("expression", format!("output `{name}`: {m}")))?;
            let value = d.in_states(&atom)?;
            d.outputs.push((name.clone(), value));
        }
        self.power_balance(d, &named)
    }

    /// The power balance, for checking a trajectory: the energy stored, the power the
    /// drivers deliver and the power the dissipators take (dE/dt = in − lost). A model
    /// that names one of them itself keeps its own.
    fn power_balance(
        &self,
        d: &mut ModeDerivation<'_>,
        named: &HashSet<String>,
    ) -> Result<(), Vec<Diagnostic>> {
        let graph = self.graph;
        let model = graph.model();
        let (a, t) = (
            |e: usize| self.variable(e, VariableKind::Across),
            |e: usize| self.variable(e, VariableKind::Through),
        );
        let (mut stored, mut delivered, mut lost) = (Vec::new(), Vec::new(), Vec::new());
        for (e, kind) in graph.kinds().iter().enumerate() {
            let edge = &model.edges[e];
            match kind.energy() {
                EnergyRole::Stores => {
                    let value = self.edge_value(d, e).map_err(|problem| vec![*problem])?;
                    match kind.law(edge.gives).stored_energy() {
                        Some(StoredEnergy::Capacitive(x)) => {
                            stored.push(format!("{value}*{}^2/2", self.variable(e, x)))
                        }
                        Some(StoredEnergy::Compliant(x)) => {
                            stored.push(format!("{}^2/(2*{value})", self.variable(e, x)))
                        }
                        None => {}
                    }
                }
                EnergyRole::Delivers => delivered.push(format!("-{}*{}", a(e), t(e))),
                EnergyRole::Dissipates => lost.push(format!("{}*{}", a(e), t(e))),
                EnergyRole::Conserves => {}
            }
        }
        for tr in &model.transducers {
            if tr.kind().is_some_and(|k| k.stores_energy()) {
                let pa = graph.edge_index(&tr.edges[0]).expect("checked");
                let pb = graph.edge_index(&tr.edges[1]).expect("checked");
                let c = self
                    .text(&tr.value, &d.coefficients)
                    .map_err(|m| d.fail("expression", m))?;
                stored.push(format!("({c})*{}*{}", a(pa), t(pb)));
            }
        }
        for (name, terms) in [
            (equations::STORED_ENERGY, stored),
            (equations::POWER_IN, delivered),
            (equations::POWER_LOST, lost),
        ] {
            if named.contains(name) || self.names.contains_key(name) {
                continue;
            }
            let text = if terms.is_empty() {
                "0".to_owned()
            } else {
                terms.join(" + ")
            };
            let atom = self.parse(&text).map_err(|m| d.fail("symbolica", m))?;
            let value = d.in_states(&atom)?;
            d.outputs.push((name.to_owned(), value));
        }
        Ok(())
    }

    /// Guards: where an element with modes (each exit of its mode) or a switch changes mode.
    pub(super) fn guards(&self, d: &mut ModeDerivation<'_>) -> Result<(), Vec<Diagnostic>> {
        let graph = self.graph;
        let model = graph.model();
        for e in 0..model.edges.len() {
            if graph.kind(e).modes().is_empty() {
                continue;
            }
            let id = &model.edges[e].id;
            let value = self.edge_value(d, e).map_err(|problem| vec![*problem])?;
            let Some(current) = graph.element_mode(d.mode, e) else {
                continue;
            };
            for exit in current.exits() {
                let watched = self.variable(e, exit.watch);
                let text = if exit.less_value {
                    format!("{watched} - {value}")
                } else {
                    watched
                };
                let atom = self.parse(&text).map_err(|m| d.fail("symbolica", m))?;
                let guard = Guard {
                    element: id.clone(),
                    to: exit.to.to_owned(),
                    expression: String::new(),
                    direction: exit.direction,
                    description: format!("edge {id} {}", exit.reason),
                };
                let value = d.in_states(&atom)?;
                d.guards.push((guard, value));
            }
        }
        for s in &model.switches {
            let first = d.mode.element_mode(&s.name) == Some(s.modes[0].as_str());
            let atom = self
                .read(&s.condition, &d.coefficients)
                .map_err(|m| d.fail("expression", m))?;
            let (to, direction) = if first {
                (&s.modes[1], Direction::Falling)
            } else {
                (&s.modes[0], Direction::Rising)
            };
            let guard = Guard {
                element: s.name.clone(),
                to: to.clone(),
                expression: String::new(),
                direction,
                description: format!(
                    "switch `{}` goes {to} when `{}` crosses zero",
                    s.name, s.condition
                ),
            };
            let value = d.in_states(&atom)?;
            d.guards.push((guard, value));
        }
        Ok(())
    }
}
