//! The self-checks every mode passes before it is handed on: M has full rank,
//! Tellegen's theorem holds identically, and nothing but time, states, their rates,
//! inputs and parameters is left in the equations.

use super::assemble::Frame;
use super::symbols::{special_functions, var};
use super::{Deriver, ModeDerivation};
use crate::print::Style;
use crate::tape;
use graphsim_core::diagnostic::Diagnostic;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use symbolica::atom::{AtomCore, Symbol};

impl Deriver<'_> {
    /// M, evaluated at the probe point (`numeric`), has full rank.
    pub(super) fn check_rank(
        &self,
        d: &ModeDerivation<'_>,
        numeric: &[(usize, usize, f64)],
    ) -> Result<(), Vec<Diagnostic>> {
        let n = d.states.len();
        let rank = sparse_rank(n, numeric);
        if rank >= n {
            return Ok(());
        }
        let model = self.graph.model();
        let ids: Vec<&str> = d
            .states
            .iter()
            .map(|&s| model.edges[s].id.as_str())
            .collect();
        Err(vec![
            super::symbols::error(
                "singular-mass-matrix",
                format!(
                    "mode {}: the mass matrix has rank {rank} for {n} states; the states are not independent",
                    d.name
                ),
            )
            .edges(ids),
        ])
    }

    /// Tellegen's theorem: the edges' powers, across·through, sum to zero. Judged at the
    /// probe point against the size of the powers, not by expanding the sum: a power
    /// carries the constitutive laws (a user's coefficient of degree 500, say), whose
    /// expansion is exponential where evaluating them is linear.
    pub(super) fn check_tellegen(
        &self,
        d: &ModeDerivation<'_>,
        frame: &Frame,
    ) -> Result<(), Vec<Diagnostic>> {
        let edges = self.graph.model().edges.len();
        let mut powers = Vec::with_capacity(edges);
        for e in 0..edges {
            let power = self.variable_atom(e, graphsim_core::VariableKind::Across, false)
                * self.variable_atom(e, graphsim_core::VariableKind::Through, false);
            powers.push(d.in_states(&power)?);
        }
        let values = tape::build(&powers, &frame.atoms, &frame.probe)
            .map(|tape| tape.evaluate_alloc(&frame.probe))
            .map_err(|m| d.fail("symbolica", m))?;
        let sum: f64 = values.iter().sum();
        let size: f64 = values.iter().map(|p| p.abs()).sum();
        // Powers too large for f64 at the probe say nothing either way.
        if sum.abs() <= 1e-9 * size || size == 0.0 || !size.is_finite() {
            return Ok(());
        }
        Err(d.fail(
            "tellegen",
            format!(
                "Tellegen's theorem fails: at the probe point the edges' powers sum to {sum:e}, of {size:e} in all"
            ),
        ))
    }

    /// Nothing but time, states, their rates, inputs and parameters remains.
    pub(super) fn check_resolved(&self, d: &ModeDerivation<'_>) -> Result<(), Vec<Diagnostic>> {
        let (sign, abs) = special_functions();
        let allowed: HashSet<Symbol> = d
            .states
            .iter()
            .flat_map(|&s| [self.symbols.primary[s], self.symbols.derivative[s]])
            .chain([self.symbols.time, sign, abs])
            .chain(self.symbols.inputs.iter().copied())
            .chain(self.symbols.parameters.iter().copied())
            .collect();
        let everything = d
            .mass
            .iter()
            .map(|(_, _, m)| m)
            .chain(&d.rhs)
            .chain(d.outputs.iter().map(|(_, o)| o))
            .chain(d.guards.iter().map(|(_, g)| g));
        for x in everything {
            if let Some(stray) = x
                .get_all_symbols(true)
                .into_iter()
                .find(|s| !allowed.contains(s) && !s.is_builtin())
            {
                let shown = self.printer.print(&var(stray), Style::Plain);
                return Err(d.fail(
                    "unresolved",
                    format!(
                        "`{shown}` is left in the equations: it is neither a state, an input nor a parameter"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The rank of a sparse n × n matrix by Gaussian elimination with partial pivoting,
/// touching only entries that are not zero (a chain's or a ladder's mass matrix is
/// diagonal or banded, so this is linear where a dense rank would be cubic).
fn sparse_rank(n: usize, entries: &[(usize, usize, f64)]) -> usize {
    let scale = entries
        .iter()
        .fold(0.0f64, |m, e| m.max(e.2.abs()))
        .max(1e-300);
    let tolerance = 1e-12 * scale;
    let mut rows: Vec<BTreeMap<usize, f64>> = vec![BTreeMap::new(); n];
    let mut in_column: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for &(i, j, v) in entries {
        if v != 0.0 {
            *rows[i].entry(j).or_insert(0.0) += v;
            in_column[j].insert(i);
        }
    }
    let mut used = vec![false; n];
    let mut rank = 0;
    for c in 0..n {
        let pivot = in_column[c]
            .iter()
            .copied()
            .filter(|&r| !used[r])
            .map(|r| (r, rows[r].get(&c).copied().unwrap_or(0.0)))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let Some((p, pivot_value)) = pivot else {
            continue;
        };
        if pivot_value.abs() <= tolerance {
            continue;
        }
        used[p] = true;
        rank += 1;
        let pivot_row: Vec<(usize, f64)> = rows[p].iter().map(|(&k, &v)| (k, v)).collect();
        let targets: Vec<usize> = in_column[c].iter().copied().filter(|&r| !used[r]).collect();
        for r in targets {
            let factor = rows[r].get(&c).copied().unwrap_or(0.0) / pivot_value;
            for &(k, v) in &pivot_row {
                let entry = rows[r].entry(k).or_insert(0.0);
                *entry -= factor * v;
                in_column[k].insert(r);
            }
            rows[r].remove(&c);
            in_column[c].remove(&r);
        }
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::sparse_rank;

    /// Against nalgebra's dense rank (SVD), on random sparse matrices with rows made
    /// dependent on purpose, and on a banded one whose elimination fills in.
    #[test]
    fn sparse_rank_agrees_with_a_dense_rank() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut random = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..200 {
            let n = 1 + trial % 9;
            let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                for j in 0..n {
                    if random() < 0.35 {
                        dense[(i, j)] = random() * 4.0 - 2.0;
                    }
                }
            }
            if n > 2 && trial % 3 == 0 {
                // Row 0 becomes a combination of rows 1 and 2.
                let combination = dense.row(1) * 0.5 - dense.row(2) * 1.5;
                dense.set_row(0, &combination);
            }
            let entries: Vec<(usize, usize, f64)> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| dense[(i, j)] != 0.0)
                .map(|(i, j)| (i, j, dense[(i, j)]))
                .collect();
            let expected = dense.rank(1e-12 * dense.amax().max(1e-300));
            assert_eq!(sparse_rank(n, &entries), expected, "{dense}");
        }
        let n = 50;
        let banded: Vec<(usize, usize, f64)> = (0..n)
            .flat_map(|i| {
                [(i, i, 4.0)]
                    .into_iter()
                    .chain((i + 1 < n).then(|| (i, i + 1, 1.0)))
                    .chain((i > 0).then(|| (i, i - 1, 1.0)))
                    .chain((i + 7 < n).then(|| (i + 7, i, 0.5)))
            })
            .collect();
        assert_eq!(sparse_rank(n, &banded), n);
    }
}
