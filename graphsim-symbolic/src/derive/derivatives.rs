//! The derivatives a mode's users need: ∂f/∂q and ∂(M v)/∂q for implicit methods and
//! sensitivities, and per parameter ∂f/∂p, ∂(M v)/∂p and ∂M/∂p. Each is taken entry by
//! entry where the variable occurs, never as a dense n × n sweep.

use super::symbols::{positions_in, var};
use super::{Deriver, ModeDerivation};
use std::collections::{BTreeMap, HashMap};
use symbolica::atom::{Atom, AtomCore, Symbol};

/// ∂f/∂p, ∂(M v)/∂p and ∂M/∂p of one parameter, where they are not zero.
#[derive(Default)]
pub(super) struct ParameterDerivatives {
    pub(super) rhs: Vec<(usize, Atom)>,
    pub(super) mass_times_rate: Vec<(usize, Atom)>,
    pub(super) mass: Vec<(usize, usize, Atom)>,
}

pub(super) struct Derivatives {
    /// ∂f/∂q, as (row, column, value).
    pub(super) jacobian: Vec<(usize, usize, Atom)>,
    /// ∂(M v)/∂q with v = q̇.
    pub(super) mass_jacobian: Vec<(usize, usize, Atom)>,
    /// For each parameter (by model index) the equations read.
    pub(super) by_parameter: BTreeMap<usize, ParameterDerivatives>,
    /// ∂f/∂u, ∂g/∂q, ∂g/∂q̇ and ∂g/∂u of the outputs g, when asked for.
    pub(super) io: Option<[Vec<(usize, usize, Atom)>; 4]>,
}

impl Deriver<'_> {
    pub(super) fn derivatives(&self, d: &ModeDerivation<'_>) -> Derivatives {
        let n = d.states.len();
        let state_position = self.state_positions(d);
        let state_symbols: Vec<Symbol> =
            d.states.iter().map(|&s| self.symbols.primary[s]).collect();
        let jacobian = sparse_derivatives(&d.rhs, &state_symbols, &state_position);
        let mut mass_times_rate: Vec<Atom> = vec![Atom::num(0); n];
        for (i, j, m) in &d.mass {
            mass_times_rate[*i] += m * var(self.symbols.derivative[d.states[*j]]);
        }
        let mass_jacobian = sparse_derivatives(&mass_times_rate, &state_symbols, &state_position);
        let by_parameter = if self.options.without_sensitivities {
            BTreeMap::new()
        } else {
            self.parameter_derivatives(d, &mass_times_rate)
        };
        Derivatives {
            jacobian,
            mass_jacobian,
            by_parameter,
            io: self.options.io_jacobians.then(|| self.io_derivatives(d)),
        }
    }

    /// For each parameter the equations read, ∂f/∂p, ∂(M v)/∂p and ∂M/∂p.
    fn parameter_derivatives(
        &self,
        d: &ModeDerivation<'_>,
        mass_times_rate: &[Atom],
    ) -> BTreeMap<usize, ParameterDerivatives> {
        let parameter_position = self.parameter_positions();
        let mut by_parameter: BTreeMap<usize, ParameterDerivatives> = BTreeMap::new();
        let mut by_row =
            |rows: &[Atom], column: fn(&mut ParameterDerivatives) -> &mut Vec<(usize, Atom)>| {
                for (i, x) in rows.iter().enumerate() {
                    for k in positions_in(x, &parameter_position) {
                        let derivative = x.derivative(self.symbols.parameters[k]);
                        column(by_parameter.entry(k).or_default()).push((i, derivative));
                    }
                }
            };
        by_row(&d.rhs, |p| &mut p.rhs);
        by_row(mass_times_rate, |p| &mut p.mass_times_rate);
        for (i, j, m) in &d.mass {
            for k in positions_in(m, &parameter_position) {
                let derivative = m.derivative(self.symbols.parameters[k]);
                if !derivative.is_zero() {
                    by_parameter
                        .entry(k)
                        .or_default()
                        .mass
                        .push((*i, *j, derivative));
                }
            }
        }
        by_parameter
    }

    /// ∂f/∂u, then the outputs' derivatives by q, q̇ and u.
    fn io_derivatives(&self, d: &ModeDerivation<'_>) -> [Vec<(usize, usize, Atom)>; 4] {
        let positions = |symbols: &[Symbol]| -> HashMap<Symbol, usize> {
            symbols.iter().enumerate().map(|(i, &s)| (s, i)).collect()
        };
        let states: Vec<Symbol> = d.states.iter().map(|&s| self.symbols.primary[s]).collect();
        let rates: Vec<Symbol> = d
            .states
            .iter()
            .map(|&s| self.symbols.derivative[s])
            .collect();
        let inputs = &self.symbols.inputs;
        let outputs: Vec<Atom> = d.outputs.iter().map(|(_, g)| g.clone()).collect();
        [
            sparse_derivatives(&d.rhs, inputs, &positions(inputs)),
            sparse_derivatives(&outputs, &states, &positions(&states)),
            sparse_derivatives(&outputs, &rates, &positions(&rates)),
            sparse_derivatives(&outputs, inputs, &positions(inputs)),
        ]
    }

    /// Each parameter's symbol → its model index.
    pub(super) fn parameter_positions(&self) -> HashMap<Symbol, usize> {
        self.symbols
            .parameters
            .iter()
            .enumerate()
            .map(|(i, &p)| (p, i))
            .collect()
    }
}

/// Each row's derivatives by the `variables` it mentions (`table` gives their positions).
fn sparse_derivatives(
    rows: &[Atom],
    variables: &[Symbol],
    table: &HashMap<Symbol, usize>,
) -> Vec<(usize, usize, Atom)> {
    let mut out = Vec::new();
    for (i, f) in rows.iter().enumerate() {
        for j in positions_in(f, table) {
            let d = f.derivative(variables[j]);
            if !d.is_zero() {
                out.push((i, j, d));
            }
        }
    }
    out
}
