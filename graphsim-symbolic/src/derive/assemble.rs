//! From one residual per state to `M q̇ = f`: each state its row, M entry by entry where
//! a row mentions a state's rate, rows signed so that M's diagonal is positive.

use super::eliminate::Reduced;
use super::swell::{bounded, settled, substituted};
use super::symbols::{positions_in, var};
use super::{Deriver, ModeDerivation};
use crate::print::Style;
use crate::tape;
use graphsim_core::Model;
use graphsim_core::diagnostic::Diagnostic;
use graphsim_core::equations::Layout;
use std::collections::{BTreeSet, HashMap, HashSet};
use symbolica::atom::{Atom, AtomCore, Symbol};

/// The input vector every tape of a mode reads, `[t, q, q̇, u, p]`, as symbols, with
/// the point where tapes are checked.
pub(super) struct Frame {
    pub(super) layout: Layout,
    pub(super) atoms: Vec<Atom>,
    pub(super) probe: Vec<f64>,
}

impl Deriver<'_> {
    /// Resolves the solutions into each other, assigns a row to each state, splits the
    /// rows into M and f and orients them; checks that M has full rank.
    pub(super) fn assemble(
        &self,
        d: &mut ModeDerivation<'_>,
        reduced: Reduced,
    ) -> Result<Frame, Vec<Diagnostic>> {
        // Every solution in the states alone, later ones first (each names only unknowns
        // solved after it), so that substituting is one pass per expression.
        let mut resolved: HashMap<Symbol, Atom> = HashMap::with_capacity(reduced.solutions.len());
        let what = || "the size in bytes of a solved unknown written in the states".to_owned();
        for (y, value) in reduced.solutions.iter().rev() {
            let limits = &self.options.limits;
            let value = substituted(value, &resolved, limits, what)
                .map_err(|over| d.fail("too-large", over.to_string()))?;
            let value = settled(value);
            bounded(&value, limits, what).map_err(|over| d.fail("too-large", over.to_string()))?;
            resolved.insert(*y, value);
        }
        d.resolved = resolved;
        let rows = self.assign_rows(d, reduced.rows);
        self.split_mass(d, &rows)?;
        let frame = self.frame(d);
        self.orient(d, &frame)?;
        Ok(frame)
    }

    /// Each state gets the equation of its own edge where there is one; the other rows
    /// go to a state whose rate they mention, else to the first state left.
    fn assign_rows(&self, d: &ModeDerivation<'_>, open: Vec<(Atom, usize)>) -> Vec<Atom> {
        let n = d.states.len();
        let derivative_position = self.derivative_positions(d);
        let own_row: HashMap<usize, usize> =
            d.states.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        let mut rows: Vec<Option<Atom>> = vec![None; n];
        let mut rest_rows = Vec::new();
        for (r, owner) in open {
            match own_row.get(&owner) {
                Some(&i) if rows[i].is_none() => rows[i] = Some(r),
                _ => rest_rows.push(r),
            }
        }
        let mut free: BTreeSet<usize> = (0..n).filter(|&i| rows[i].is_none()).collect();
        for r in rest_rows {
            let mentioned = positions_in(&r, &derivative_position);
            let i = mentioned
                .into_iter()
                .find(|i| {
                    free.contains(i)
                        && !r
                            .derivative(self.symbols.derivative[d.states[*i]])
                            .is_zero()
                })
                .or_else(|| free.first().copied())
                .expect("as many rows as states");
            free.remove(&i);
            rows[i] = Some(r);
        }
        rows.into_iter().map(|r| r.expect("filled")).collect()
    }

    /// Each state's rate symbol → its position among the states.
    pub(super) fn derivative_positions(&self, d: &ModeDerivation<'_>) -> HashMap<Symbol, usize> {
        d.states
            .iter()
            .enumerate()
            .map(|(i, &s)| (self.symbols.derivative[s], i))
            .collect()
    }

    /// Each state's symbol → its position among the states.
    pub(super) fn state_positions(&self, d: &ModeDerivation<'_>) -> HashMap<Symbol, usize> {
        d.states
            .iter()
            .enumerate()
            .map(|(i, &s)| (self.symbols.primary[s], i))
            .collect()
    }

    /// M entry by entry, only the rates a row mentions; f is what a row is at rest.
    fn split_mass(&self, d: &mut ModeDerivation<'_>, rows: &[Atom]) -> Result<(), Vec<Diagnostic>> {
        let derivative_position = self.derivative_positions(d);
        for (i, r) in rows.iter().enumerate() {
            let mut at_rest = r.clone();
            for j in positions_in(r, &derivative_position) {
                let rate = self.symbols.derivative[d.states[j]];
                let m = r.derivative(rate);
                if !positions_in(&m, &derivative_position).is_empty() {
                    return Err(d.fail(
                        "nonlinear-derivatives",
                        format!(
                            "an equation is not linear in the state derivatives: {}",
                            self.printer.print(r, Style::Plain)
                        ),
                    ));
                }
                at_rest = at_rest.replace(var(rate)).with(Atom::num(0));
                if !m.is_zero() {
                    d.mass.push((i, j, m));
                }
            }
            d.rhs.push(-at_rest);
        }
        Ok(())
    }

    fn frame(&self, d: &ModeDerivation<'_>) -> Frame {
        let model = self.graph.model();
        let layout = Layout {
            states: d.states.len(),
            inputs: model.inputs.len(),
            parameters: model.parameters.len(),
        };
        let atoms: Vec<Atom> = std::iter::once(var(self.symbols.time))
            .chain(d.states.iter().map(|&s| var(self.symbols.primary[s])))
            .chain(d.states.iter().map(|&s| var(self.symbols.derivative[s])))
            .chain(self.symbols.inputs.iter().map(|&u| var(u)))
            .chain(self.symbols.parameters.iter().map(|&p| var(p)))
            .collect();
        Frame {
            probe: probe_point(layout, model),
            layout,
            atoms,
        }
    }

    /// M at the probe point, once: it decides each row's sign (diagonal positive) and,
    /// since negating rows keeps the rank, the full-rank self-check.
    fn orient(&self, d: &mut ModeDerivation<'_>, frame: &Frame) -> Result<(), Vec<Diagnostic>> {
        let entries: Vec<Atom> = entry_values(&d.mass).collect();
        let m_values = tape::build(&entries, &frame.atoms, &frame.probe)
            .map(|tape| tape.evaluate_alloc(&frame.probe))
            .map_err(|m| d.fail("symbolica", m))?;
        let negative: HashSet<usize> = d
            .mass
            .iter()
            .zip(&m_values)
            .filter(|((i, j, _), v)| i == j && **v < 0.0)
            .map(|((i, _, _), _)| *i)
            .collect();
        for (i, _, m) in &mut d.mass {
            if negative.contains(i) {
                *m = -m.clone();
            }
        }
        for &i in &negative {
            d.rhs[i] = -d.rhs[i].clone();
        }
        let numeric: Vec<(usize, usize, f64)> = d
            .mass
            .iter()
            .zip(&m_values)
            .map(|((i, j, _), v)| (*i, *j, *v))
            .collect();
        self.check_rank(d, &numeric)
    }
}

pub(super) fn entry_values(entries: &[(usize, usize, Atom)]) -> impl Iterator<Item = Atom> + '_ {
    entries.iter().map(|(_, _, x)| x.clone())
}

/// A point where every tape is checked and every sign decided: parameters at their
/// values, other inputs at distinct, non-zero values.
fn probe_point(layout: Layout, model: &Model) -> Vec<f64> {
    let mut point = Vec::with_capacity(layout.len());
    point.push(0.125);
    point.extend((0..layout.states).map(|i| 0.6 + 0.17 * i as f64));
    point.extend((0..layout.states).map(|i| 0.3 + 0.11 * i as f64));
    point.extend((0..layout.inputs).map(|i| 0.7 + 0.13 * i as f64));
    point.extend(model.parameters.iter().map(|p| p.value));
    point
}
