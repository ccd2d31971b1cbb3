//! What the tree implies before any equation is derived: the states and the modes.
//!
//! In the branch-chord formulation the unknowns are the branch across variables and
//! the chord through variables. A storage element differentiates one of its own
//! variables; through the cutset and circuit equations that derivative lands on
//! primary unknowns, and those are the states. Two-mode elements and switches
//! multiply into modes; a locked clutch pins its across variable to zero and so
//! takes away the state it is tied to.

use crate::domain::VariableKind;
use crate::graph::Graph;
use crate::model::ElementMode;

/// A primary unknown that appears differentiated: a state of the model.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct State {
    pub edge: usize,
    pub variable: VariableKind,
    /// The user's name where the model gives one (`omega_p`), else the edge variable (`omega_5`).
    pub name: String,
}

/// One combination of the two-mode elements' and switches' modes.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct Mode {
    /// (edge id or switch name, mode) for every element with modes, in model order.
    pub elements: Vec<(String, String)>,
}

/// Whether a mode (its `name`, and each element with its mode here) is the one a user
/// names with `wanted`: its full name (`22=locked,flow=forward`), some of its elements'
/// modes (`22=locked`: the modes where 22 is locked), or every element's mode in order
/// (`locked,forward`). The CLI's `--mode` of every command reads it so.
pub fn mode_matches(name: &str, elements: &[(String, String)], wanted: &str) -> bool {
    if name == wanted {
        return true;
    }
    let parts: Vec<&str> = wanted.split(',').map(str::trim).collect();
    let named = |part: &str, (element, mode): &(String, String)| {
        part.split_once('=')
            .is_some_and(|(e, m)| e == element && m == mode)
    };
    let in_order = parts.len() == elements.len()
        && parts
            .iter()
            .zip(elements)
            .all(|(part, pair)| *part == pair.1 || named(part, pair));
    let some_named = parts
        .iter()
        .all(|part| part.contains('=') && elements.iter().any(|pair| named(part, pair)));
    in_order || some_named
}

impl Mode {
    /// Whether `wanted` names this mode ([`mode_matches`]).
    pub fn is_named(&self, wanted: &str) -> bool {
        mode_matches(&self.name(), &self.elements, wanted)
    }

    /// The mode of one two-mode element or switch here.
    pub fn element_mode(&self, element: &str) -> Option<&str> {
        crate::equations::element_mode(&self.elements, element)
    }

    /// `22=locked,flow=forward`; `default` for a model without modes.
    pub fn name(&self) -> String {
        if self.elements.is_empty() {
            return "default".to_owned();
        }
        self.elements
            .iter()
            .map(|(e, m)| format!("{e}={m}"))
            .collect::<Vec<_>>()
            .join(",")
    }
}

impl Graph {
    /// The primary unknowns a variable of edge `e` is made of, each with its sign.
    pub fn in_primary_terms(&self, e: usize, variable: VariableKind) -> Vec<(usize, i8)> {
        let (branch_row, chord_row) = (self.tree().branch_row(e), self.tree().chord_row(e));
        match (variable, branch_row, chord_row) {
            (VariableKind::Across, Some(_), _) | (VariableKind::Through, _, Some(_)) => {
                vec![(e, 1)]
            }
            // across_c + Σ B[c][b] across_b = 0
            (VariableKind::Across, _, Some(r)) => self.matrices().circuit.rows[r]
                .iter()
                .filter(|&&(col, _)| col != e)
                .map(|&(col, s)| (col, -s))
                .collect(),
            // through_b + Σ Q[b][c] through_c = 0
            (VariableKind::Through, Some(r), _) => self.matrices().cutset.rows[r]
                .iter()
                .filter(|&&(col, _)| col != e)
                .map(|&(col, s)| (col, -s))
                .collect(),
            _ => unreachable!("every edge is a branch or a chord"),
        }
    }

    /// Edge variables that some terminal equation differentiates: each storage edge's,
    /// and the rates a transducer's laws read (an inertial coupling's), by edge.
    fn differentiated(&self) -> Vec<(usize, VariableKind)> {
        let mut out: Vec<(usize, VariableKind)> = self
            .kinds()
            .iter()
            .enumerate()
            .filter_map(|(e, kind)| kind.stores().map(|v| (e, v)))
            .collect();
        for t in &self.model().transducers {
            let Some(kind) = t.kind() else { continue };
            for law in kind.laws() {
                for (port, quantity) in [law.left, law.right] {
                    if quantity.rate {
                        let e = self.edge_index(&t.edges[port.index()]).expect("checked");
                        out.push((e, quantity.variable));
                    }
                }
            }
        }
        out
    }

    /// The states with every two-mode element free: branch across variables in tree
    /// order, then chord through variables in cotree order.
    pub fn states(&self) -> Vec<State> {
        let mut is_state = vec![[false; 2]; self.model().edges.len()];
        for (e, variable) in self.differentiated() {
            for (p, _) in self.in_primary_terms(e, variable) {
                let slot = if self.tree().contains(p) { 0 } else { 1 };
                is_state[p][slot] = true;
            }
        }
        let branch_states = self
            .tree()
            .branches
            .iter()
            .filter(|&&b| is_state[b][0])
            .map(|&b| (b, VariableKind::Across));
        let chord_states = self
            .tree()
            .chords
            .iter()
            .filter(|&&c| is_state[c][1])
            .map(|&c| (c, VariableKind::Through));
        branch_states
            .chain(chord_states)
            .map(|(edge, variable)| State {
                edge,
                variable,
                name: self.variable_name(edge, variable),
            })
            .collect()
    }

    /// Every combination of modes: two-mode edges first (model order), then switches;
    /// within an element its modes in order, the first its default.
    pub fn modes(&self) -> Vec<Mode> {
        let mut elements: Vec<(String, Vec<String>)> = Vec::new();
        for (e, kind) in self.kinds().iter().enumerate() {
            if !kind.modes().is_empty() {
                elements.push((
                    self.edge(e).id.clone(),
                    kind.modes().iter().map(|m| m.name().to_owned()).collect(),
                ));
            }
        }
        for s in &self.model().switches {
            elements.push((s.name.clone(), s.modes.clone()));
        }
        let mut modes = vec![Mode {
            elements: Vec::new(),
        }];
        for (element, options) in &elements {
            modes = modes
                .into_iter()
                .flat_map(|m| {
                    options.iter().map(move |o| {
                        let mut next = m.clone();
                        next.elements.push((element.clone(), o.clone()));
                        next
                    })
                })
                .collect();
        }
        modes
    }

    /// The mode an edge with modes is in, in `mode`.
    pub fn element_mode(&self, mode: &Mode, e: usize) -> Option<ElementMode> {
        let id = &self.edge(e).id;
        mode.elements
            .iter()
            .find(|(element, _)| element == id)
            .and_then(|(_, m)| self.kind(e).mode_named(m))
    }

    /// The states of one mode: those of [`Graph::states`] less, for each element whose
    /// mode holds its across variable at zero (a locked clutch), the state that fixes
    /// (the last state it involves).
    pub fn states_in(&self, mode: &Mode) -> Vec<State> {
        let mut states = self.states();
        for e in 0..self.kinds().len() {
            if !self
                .element_mode(mode, e)
                .is_some_and(ElementMode::holds_across)
            {
                continue;
            }
            let terms = self.in_primary_terms(e, VariableKind::Across);
            if let Some(pos) = states.iter().rposition(|s| {
                s.variable == VariableKind::Across && terms.iter().any(|&(p, _)| p == s.edge)
            }) {
                states.remove(pos);
            }
        }
        states
    }
}

#[cfg(test)]
mod tests {
    use super::mode_matches;

    fn elements() -> Vec<(String, String)> {
        vec![
            ("22".to_owned(), "locked".to_owned()),
            ("flow".to_owned(), "forward".to_owned()),
        ]
    }

    /// A mode is named by its full name, by some of its elements' modes, or by every
    /// element's mode in order; nothing else names it.
    #[test]
    fn a_mode_is_named_three_ways_and_no_other() {
        let name = "22=locked,flow=forward";
        for wanted in [
            name,
            "22=locked",
            "flow=forward",
            "locked,forward",
            "locked, flow=forward",
        ] {
            assert!(mode_matches(name, &elements(), wanted), "{wanted}");
        }
        for wanted in [
            "22=free",
            "forward,locked",
            "locked",
            "22=locked,flow=backward",
            "22",
            "",
        ] {
            assert!(!mode_matches(name, &elements(), wanted), "{wanted}");
        }
        assert!(mode_matches("default", &[], "default"));
    }
}
