//! Expressions: their syntax, and whether every name they use is known and allowed
//! where it is used.

use super::scope::{Context, Meaning};
use super::{Checker, closest, did_you_mean};
use crate::diagnostic::{Diagnostic, EdgeField, Place, TransducerField, abbreviated};
use crate::expr::{self, NameUse};
use crate::model::*;
use std::collections::HashSet;

impl Checker<'_> {
    /// Checks one expression's syntax and names; returns the names when it parses.
    pub(super) fn expression(
        &mut self,
        text: &str,
        place: Place,
        context: Context,
        what: &str,
        edges: &[&str],
    ) -> Option<Vec<NameUse>> {
        match expr::names(text, &self.limits) {
            Ok(used) => {
                self.names_in_scope(text, &used, place, context, what, edges);
                Some(used)
            }
            Err(e) => {
                self.push(
                    Diagnostic::error(
                        "expression-syntax",
                        format!("{what}: `{}`: {}", abbreviated(text), e.message),
                    )
                    .edges(edges.iter().copied())
                    .at(place)
                    .at_offset(e.offset),
                );
                None
            }
        }
    }

    pub(super) fn names_in_scope(
        &mut self,
        text: &str,
        used: &[NameUse],
        place: Place,
        context: Context,
        what: &str,
        edges: &[&str],
    ) {
        for n in used {
            // `x / A` with a parameter A of value 0 divides by zero whatever the state.
            let divides = text[..n.offset].trim_end().ends_with('/');
            if divides && self.zero_parameters.contains(n.name.as_str()) {
                self.push(
                    Diagnostic::error(
                        "division-by-zero",
                        format!(
                            "{what}: `{}` divides by parameter `{}`, which is 0",
                            abbreviated(text),
                            n.name
                        ),
                    )
                    .edges(edges.iter().copied())
                    .at(place.clone())
                    .at_offset(n.offset)
                    .help(format!(
                        "give `{}` a non-zero value under [parameters]",
                        n.name
                    )),
                );
            }
            match self.scope.get(&n.name).copied() {
                None => {
                    let hint =
                        did_you_mean(closest(&n.name, self.scope.keys().map(String::as_str)));
                    self.push(
                        Diagnostic::error(
                            "unknown-name",
                            format!("{what}: `{}` uses `{}`, which is not a parameter, input, coefficient or variable{hint}", abbreviated(text), n.name),
                        )
                        .edges(edges.iter().copied())
                        .at(place.clone())
                        .at_offset(n.offset)
                        .help("declare it under [parameters], or name an edge variable such as omega_5 or Q_29"),
                    );
                }
                Some(meaning) if !context.allows(meaning) => {
                    let allowed = match context {
                        Context::Constant => {
                            "only parameters (use a modulated_transformer for a ratio that varies)"
                        }
                        Context::InputFunction => "only time `t` and parameters",
                        _ => {
                            "no outputs (outputs are computed from the equations, not part of them)"
                        }
                    };
                    self.push(
                        Diagnostic::error(
                            "name-not-allowed",
                            format!(
                                "{what}: `{}` uses `{}`, {}; here it may use {allowed}",
                                abbreviated(text),
                                n.name,
                                meaning.describe()
                            ),
                        )
                        .edges(edges.iter().copied())
                        .at(place.clone())
                        .at_offset(n.offset),
                    );
                }
                Some(_) => {}
            }
        }
    }

    pub(super) fn expressions(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        for (e, edge) in model.edges.iter().enumerate() {
            if let (Some(value), Some(_)) = (&edge.value, kinds[e]) {
                let what = format!("edge {} value", edge.id);
                self.expression(
                    value,
                    Place::Edge(e, EdgeField::Value),
                    Context::Equation,
                    &what,
                    &[edge.id.as_str()],
                );
            }
        }
        for (i, t) in model.transducers.iter().enumerate() {
            let context = if t.kind().is_some_and(|k| !k.value_may_vary()) {
                Context::Constant
            } else {
                Context::Equation
            };
            let what = format!("transducer `{}` value", t.id);
            let edges: Vec<&str> = t.edges.iter().map(String::as_str).collect();
            self.expression(
                &t.value,
                Place::Transducer(i, TransducerField::Value),
                context,
                &what,
                &edges,
            );
        }
        self.switches();
        self.coefficients();
        for (i, o) in model.outputs.iter().enumerate() {
            let what = format!("output `{}`", o.name);
            self.expression(
                &o.expression,
                Place::Output(i),
                Context::Equation,
                &what,
                &[],
            );
        }
    }

    fn switches(&mut self) {
        let model = self.model;
        let mut switch_names = HashSet::new();
        for (i, s) in model.switches.iter().enumerate() {
            if !switch_names.insert(s.name.as_str()) || self.scope.contains_key(&s.name) {
                self.push(
                    Diagnostic::error(
                        "duplicate-switch",
                        format!(
                            "switch `{}` is declared twice or clashes with another name",
                            s.name
                        ),
                    )
                    .at(Place::Switch(i)),
                );
            }
            if s.modes.len() != 2 || s.modes[0] == s.modes[1] {
                self.push(
                    Diagnostic::error(
                        "switch-modes",
                        format!("switch `{}` needs two different modes (the first while the condition is >= 0)", s.name),
                    )
                    .at(Place::Switch(i)),
                );
            }
            let what = format!("switch `{}` condition", s.name);
            if let Some(used) = self.expression(
                &s.condition,
                Place::Switch(i),
                Context::Equation,
                &what,
                &[],
            ) && !used.iter().any(|n| {
                self.scope
                    .get(&n.name)
                    .is_some_and(|m| m.is_state_dependent())
            }) {
                self.push(
                    Diagnostic::warning(
                        "constant-switch",
                        format!(
                            "switch `{}` condition `{}` does not depend on the state",
                            s.name, s.condition
                        ),
                    )
                    .at(Place::Switch(i)),
                );
            }
        }
    }

    /// Each coefficient's expressions (one per mode of its switch), and circles among
    /// coefficients defined in terms of each other.
    fn coefficients(&mut self) {
        let model = self.model;
        let mut coefficient_uses: Vec<Vec<usize>> = vec![Vec::new(); model.coefficients.len()];
        for (i, c) in model.coefficients.iter().enumerate() {
            if let CoefficientValue::PerMode { switch, values } = &c.value {
                match model.switches.iter().find(|s| &s.name == switch) {
                    None => self.push(
                        Diagnostic::error("unknown-switch", format!("coefficient `{}` depends on switch `{switch}`, which is not declared", c.name))
                            .at(Place::Coefficient(i, None)),
                    ),
                    Some(s) => {
                        let given: Vec<&str> = values.iter().map(|(m, _)| m.as_str()).collect();
                        let expected: Vec<&str> = s.modes.iter().map(String::as_str).collect();
                        let mut sorted_given = given.clone();
                        sorted_given.sort_unstable();
                        let mut sorted_expected = expected.clone();
                        sorted_expected.sort_unstable();
                        if sorted_given != sorted_expected {
                            self.push(
                                Diagnostic::error(
                                    "coefficient-modes",
                                    format!(
                                        "coefficient `{}` gives modes {} but switch `{switch}` has modes {}",
                                        c.name,
                                        given.join(", "),
                                        expected.join(", ")
                                    ),
                                )
                                .at(Place::Coefficient(i, None)),
                            );
                        }
                    }
                }
            }
            for (mode, text) in c.value.expressions() {
                let what = match mode {
                    Some(m) => format!("coefficient `{}` ({m})", c.name),
                    None => format!("coefficient `{}`", c.name),
                };
                let place = Place::Coefficient(i, mode.map(str::to_owned));
                if let Some(used) = self.expression(text, place, Context::Equation, &what, &[]) {
                    for n in used {
                        if let Some(Meaning::Coefficient(j)) = self.scope.get(&n.name) {
                            coefficient_uses[i].push(*j);
                        }
                    }
                }
            }
        }
        self.coefficient_cycles(&coefficient_uses);
    }

    /// Reports every circle among coefficients that name each other (`uses[i]` lists
    /// the coefficients coefficient i names). Depth-first with an explicit stack: a
    /// chain of thousands of coefficients must not exhaust the thread's stack.
    fn coefficient_cycles(&mut self, uses: &[Vec<usize>]) {
        const UNSEEN: u8 = 0;
        const ON_PATH: u8 = 1;
        const DONE: u8 = 2;
        let mut colour = vec![UNSEEN; uses.len()];
        let mut cycles: Vec<Vec<usize>> = Vec::new();
        for root in 0..uses.len() {
            if colour[root] != UNSEEN {
                continue;
            }
            // The path from the root, each with the next of its uses to follow.
            let mut path: Vec<(usize, usize)> = vec![(root, 0)];
            colour[root] = ON_PATH;
            while let Some(&mut (v, ref mut next)) = path.last_mut() {
                let Some(&w) = uses[v].get(*next) else {
                    colour[v] = DONE;
                    path.pop();
                    continue;
                };
                *next += 1;
                match colour[w] {
                    ON_PATH => {
                        let at = path.iter().position(|&(s, _)| s == w).expect("on the path");
                        cycles.push(path[at..].iter().map(|&(s, _)| s).collect());
                    }
                    UNSEEN => {
                        colour[w] = ON_PATH;
                        path.push((w, 0));
                    }
                    _ => {}
                }
            }
        }
        for cycle in cycles {
            let names: Vec<&str> = cycle
                .iter()
                .map(|&i| self.model.coefficients[i].name.as_str())
                .collect();
            self.push(
                Diagnostic::error(
                    "coefficient-cycle",
                    format!(
                        "coefficients {} are defined in terms of each other",
                        names.join(" -> ")
                    ),
                )
                .at(Place::Coefficient(cycle[0], None)),
            );
        }
    }
}
