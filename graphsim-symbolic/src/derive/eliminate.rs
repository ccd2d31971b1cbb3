//! Elimination: algebraic unknowns solved from the residuals, constraints that remove
//! states, until one residual per state is left.

use super::swell::{bounded, settled, substituted};
use super::symbols::{error, mentions_any, positions_in, var};
use super::{Deriver, ModeDerivation};
use crate::print::Style;
use graphsim_core::OverLimit;
use graphsim_core::diagnostic::Diagnostic;
use std::collections::{BTreeSet, HashMap, HashSet};
use symbolica::atom::{Atom, AtomCore, Symbol};

/// What elimination leaves: one residual per state (each with the edge whose equation
/// it is), and every solved unknown in the order it was solved.
pub(super) struct Reduced {
    pub(super) rows: Vec<(Atom, usize)>,
    pub(super) solutions: Vec<(Symbol, Atom)>,
}

impl Deriver<'_> {
    /// Eliminates the algebraic unknowns and the states that constraints fix; sets the
    /// mode's states and fixed states.
    pub(super) fn reduce(
        &self,
        d: &mut ModeDerivation<'_>,
        residuals: Vec<(Atom, usize)>,
    ) -> Result<Reduced, Vec<Diagnostic>> {
        let model = self.graph.model();
        // States: the differentiated primaries; the others are algebraic unknowns.
        d.states = self.graph.states().into_iter().map(|s| s.edge).collect();
        let is_state: HashSet<usize> = d.states.iter().copied().collect();
        let mut algebraic: BTreeSet<usize> = (0..model.edges.len())
            .filter(|e| !is_state.contains(e))
            .collect();
        let mut solutions: Vec<(Symbol, Atom)> = Vec::new();
        let mut open = Residuals::new(residuals, self.options.limits);
        loop {
            self.eliminate(d, &mut open, &mut algebraic, &mut solutions)?;
            // A residual in the states alone constrains them: solve it for a state.
            let unknown: HashSet<Symbol> = algebraic
                .iter()
                .map(|&e| self.symbols.primary[e])
                .chain(d.states.iter().map(|&e| self.symbols.derivative[e]))
                .collect();
            let constraint = open.live().find(|&k| !mentions_any(open.atom(k), &unknown));
            let Some(k) = constraint else { break };
            let (r, owner) = open.remove(k);
            self.constrain(d, &mut open, &mut solutions, r, owner)?;
        }
        self.one_row_per_state(d, &open, &algebraic)?;
        Ok(Reduced {
            rows: open.into_list(),
            solutions,
        })
    }

    /// Solves a residual in the states alone for the last state it can be solved for,
    /// which leaves the mode's states: its value and its rate go into every residual.
    fn constrain(
        &self,
        d: &mut ModeDerivation<'_>,
        open: &mut Residuals,
        solutions: &mut Vec<(Symbol, Atom)>,
        r: Atom,
        owner: usize,
    ) -> Result<(), Vec<Diagnostic>> {
        let model = self.graph.model();
        let chosen = d.states.iter().rev().copied().find(|&s| {
            let x = self.symbols.primary[s];
            let coef = r.derivative(x);
            !coef.is_zero() && !coef.contains_symbol(x)
        });
        let Some(s) = chosen else {
            if r.expand().is_zero() {
                return Ok(());
            }
            return Err(d.fail(
                "unsolvable-constraint",
                format!(
                    "the equation of edge {} constrains the states in a way graphsim cannot solve: {}",
                    model.edges[owner].id,
                    self.printer.print(&r, Style::Plain)
                ),
            ));
        };
        let x = self.symbols.primary[s];
        let solution = self.solve_for(d, &r, owner, s)?;
        let inputs: HashSet<Symbol> = self.symbols.inputs.iter().copied().collect();
        if mentions_any(&solution, &inputs) {
            // The state would follow an input whose rate nobody gives.
            let storage = self.storage_of(s);
            let ids = [
                model.edges[owner].id.as_str(),
                model.edges[storage].id.as_str(),
            ];
            return Err(vec![
                error(
                    "singular-mode",
                    format!(
                        "mode {}: edge {} fixes the state of storage edge {} to an input, whose \
                         time derivative the equations would need; the mode is structurally singular",
                        d.name, ids[0], ids[1]
                    ),
                )
                .edges(ids)
                .help("put a resistance (or a damper) between the driver and the storage element"),
            ]);
        }
        // Its derivative along the motion: Σ ∂/∂q_j · q̇_j + ∂/∂t.
        let mut rate = solution.derivative(self.symbols.time);
        for &j in &d.states {
            if j != s {
                rate +=
                    solution.derivative(self.symbols.primary[j]) * var(self.symbols.derivative[j]);
            }
        }
        open.substitute(x, &solution)
            .map_err(|(_, over)| self.swollen(d, owner, s, over))?;
        open.substitute(self.symbols.derivative[s], &rate)
            .map_err(|(_, over)| self.swollen(d, owner, s, over))?;
        solutions.push((self.symbols.derivative[s], rate));
        solutions.push((x, solution.clone()));
        d.fixed.push((s, solution));
        d.states.retain(|&e| e != s);
        Ok(())
    }

    /// What is left must be one equation per state, with no algebraic unknown in it.
    fn one_row_per_state(
        &self,
        d: &ModeDerivation<'_>,
        open: &Residuals,
        algebraic: &BTreeSet<usize>,
    ) -> Result<(), Vec<Diagnostic>> {
        let model = self.graph.model();
        let left: HashSet<Symbol> = open
            .live()
            .flat_map(|k| open.atom(k).get_all_symbols(false))
            .collect();
        let leftover: Vec<usize> = algebraic
            .iter()
            .copied()
            .filter(|&e| left.contains(&self.symbols.primary[e]))
            .collect();
        let rows = open.live().count();
        if leftover.is_empty() && rows == d.states.len() {
            return Ok(());
        }
        let ids: Vec<&str> = leftover
            .iter()
            .map(|&e| model.edges[e].id.as_str())
            .collect();
        let storage: Vec<&str> = d
            .states
            .iter()
            .map(|&e| model.edges[e].id.as_str())
            .collect();
        Err(vec![
            error(
                "singular-mode",
                format!(
                    "mode {}: the equations do not reduce to one per state ({} equations for {} states{}); \
                     the mode is structurally singular",
                    d.name,
                    rows,
                    d.states.len(),
                    if ids.is_empty() { String::new() } else { format!(", with unknowns of edges {} left over", ids.join(", ")) }
                ),
            )
            .edges(ids.iter().chain(&storage).copied())
            .help("two storage elements that the mode makes one body (or one loop) must be merged into one"),
        ])
    }

    /// The storage edge whose derivative makes primary `p` a state (the first such edge).
    fn storage_of(&self, p: usize) -> usize {
        let graph = self.graph;
        (0..graph.model().edges.len())
            .find(|&e| {
                graph.kind(e).stores().is_some_and(|variable| {
                    graph
                        .in_primary_terms(e, variable)
                        .iter()
                        .any(|&(q, _)| q == p)
                })
            })
            .unwrap_or(p)
    }

    /// Solves residuals for algebraic unknowns until none can be solved: first each
    /// edge's own unknown with a coefficient free of unknowns, then any unknown with such
    /// a coefficient, then the same with any coefficient. A solved unknown is substituted
    /// only into the residuals that mention it, and only those are looked at again.
    fn eliminate(
        &self,
        d: &ModeDerivation<'_>,
        open: &mut Residuals,
        algebraic: &mut BTreeSet<usize>,
        solutions: &mut Vec<(Symbol, Atom)>,
    ) -> Result<(), Vec<Diagnostic>> {
        let mut unknowns: HashSet<Symbol> = algebraic
            .iter()
            .map(|&e| self.symbols.primary[e])
            .chain(self.symbols.derivative.iter().copied())
            .collect();
        // The best way each residual can be solved: (rank of the rule above, edge).
        let choose =
            |r: &Atom, owner: usize, algebraic: &BTreeSet<usize>, unknowns: &HashSet<Symbol>| {
                let mut best: Option<(u8, usize)> = None;
                for e in positions_in(r, &self.primary_edge) {
                    if !algebraic.contains(&e) {
                        continue;
                    }
                    let y = self.symbols.primary[e];
                    let coef = r.derivative(y);
                    if coef.is_zero() || coef.contains_symbol(y) {
                        continue;
                    }
                    let rule = match (e == owner, !mentions_any(&coef, unknowns)) {
                        (true, true) => 0,
                        (false, true) => 1,
                        (true, false) => 2,
                        (false, false) => 3,
                    };
                    if best.is_none_or(|(b, _)| rule < b) {
                        best = Some((rule, e));
                    }
                }
                best
            };
        let mut queue: BTreeSet<(u8, usize, usize)> = BTreeSet::new();
        let mut queued: HashMap<usize, (u8, usize)> = HashMap::new();
        for k in open.live().collect::<Vec<_>>() {
            let (r, owner) = open.get(k);
            if let Some((rule, e)) = choose(r, owner, algebraic, &unknowns) {
                queue.insert((rule, k, e));
                queued.insert(k, (rule, e));
            }
        }
        while let Some((_, k, e)) = queue.pop_first() {
            queued.remove(&k);
            let (r, owner) = open.remove(k);
            let y = self.symbols.primary[e];
            let solution = self.solve_for(d, &r, owner, e)?;
            algebraic.remove(&e);
            unknowns.remove(&y);
            let changed = open
                .substitute(y, &solution)
                .map_err(|(into, over)| self.swollen(d, into, e, over))?;
            for changed in changed {
                if let Some((rule, e)) = queued.remove(&changed) {
                    queue.remove(&(rule, changed, e));
                }
                let (r, owner) = open.get(changed);
                if let Some((rule, e)) = choose(r, owner, algebraic, &unknowns) {
                    queue.insert((rule, changed, e));
                    queued.insert(changed, (rule, e));
                }
            }
            solutions.push((y, solution));
        }
        Ok(())
    }

    /// Residual `r` (edge `owner`'s equation, linear in edge `unknown`'s primary) solved
    /// for that primary, settled and bounded.
    fn solve_for(
        &self,
        d: &ModeDerivation<'_>,
        r: &Atom,
        owner: usize,
        unknown: usize,
    ) -> Result<Atom, Vec<Diagnostic>> {
        let y = self.symbols.primary[unknown];
        let coef = r.derivative(y);
        let rest = r.replace(var(y)).with(Atom::num(0));
        let solution = settled(-(rest / coef));
        let edges = &self.graph.model().edges;
        bounded(&solution, &self.options.limits, || {
            format!(
                "the size in bytes of edge {}'s equation solved for edge {}'s variable",
                edges[owner].id, edges[unknown].id
            )
        })
        .map_err(|over| self.swollen(d, owner, unknown, over))?;
        Ok(solution)
    }

    /// An equation of the mode outgrew the bound while edge `owner`'s equation took
    /// the solution for edge `unknown`'s variable.
    fn swollen(
        &self,
        d: &ModeDerivation<'_>,
        owner: usize,
        unknown: usize,
        over: OverLimit,
    ) -> Vec<Diagnostic> {
        let edges = &self.graph.model().edges;
        let ids = [edges[owner].id.as_str(), edges[unknown].id.as_str()];
        vec![
            error("too-large", format!("mode {}: {over}", d.name))
                .edges(ids)
                .help(
                    "elements whose values name each other's variables (a loss that names a \
                     damper's force) make an algebraic loop that grows with every substitution: \
                     write each law in its own edge's variables where you can",
                ),
        ]
    }
}

/// The residuals still open in one mode, with the residuals each symbol occurs in, so
/// that substituting a solved unknown touches only where it appears.
struct Residuals {
    slots: Vec<Option<(Atom, usize)>>,
    /// May list a residual more than once or after the symbol left it: checked on use.
    occurs: HashMap<Symbol, Vec<usize>>,
    limits: graphsim_core::Limits,
}

impl Residuals {
    fn new(list: Vec<(Atom, usize)>, limits: graphsim_core::Limits) -> Residuals {
        let mut residuals = Residuals {
            slots: list.into_iter().map(Some).collect(),
            occurs: HashMap::new(),
            limits,
        };
        for k in 0..residuals.slots.len() {
            residuals.index(k);
        }
        residuals
    }

    fn index(&mut self, k: usize) {
        if let Some((atom, _)) = &self.slots[k] {
            for s in atom.get_all_symbols(false) {
                self.occurs.entry(s).or_default().push(k);
            }
        }
    }

    fn live(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.slots.len()).filter(|&k| self.slots[k].is_some())
    }

    fn get(&self, k: usize) -> (&Atom, usize) {
        let (atom, owner) = self.slots[k].as_ref().expect("a live residual");
        (atom, *owner)
    }

    fn atom(&self, k: usize) -> &Atom {
        self.get(k).0
    }

    fn remove(&mut self, k: usize) -> (Atom, usize) {
        self.slots[k].take().expect("a live residual")
    }

    /// Replaces `y` by `value` wherever it occurs; returns the residuals that changed,
    /// or the owner of the first that outgrew the `equation_bytes` limit.
    fn substitute(&mut self, y: Symbol, value: &Atom) -> Result<Vec<usize>, (usize, OverLimit)> {
        let mut candidates = self.occurs.remove(&y).unwrap_or_default();
        candidates.sort_unstable();
        candidates.dedup();
        let values = HashMap::from([(y, value.clone())]);
        let mut changed = Vec::new();
        for k in candidates {
            if let Some((atom, owner)) = &mut self.slots[k]
                && atom.contains_symbol(y)
            {
                let what = || "the size in bytes of an equation".to_owned();
                *atom = substituted(atom, &values, &self.limits, what)
                    .map_err(|over| (*owner, over))?;
                bounded(atom, &self.limits, what).map_err(|over| (*owner, over))?;
                changed.push(k);
            }
        }
        for &k in &changed {
            self.index(k);
        }
        Ok(changed)
    }

    fn into_list(self) -> Vec<(Atom, usize)> {
        self.slots.into_iter().flatten().collect()
    }
}
