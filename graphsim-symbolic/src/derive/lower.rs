//! Lowering a derived mode into the symbolica-free equations IR: every expression
//! printed in the model's own syntax (and LaTeX), every group of them a checked tape.

use super::assemble::{Frame, entry_values};
use super::derivatives::Derivatives;
use super::symbols::{error, substitute_map, var};
use super::{Deriver, ModeDerivation, primary_kind};
use crate::print::Style;
use crate::tape;
use graphsim_core::diagnostic::Diagnostic;
use graphsim_core::equations::{
    Entry, IoJacobians, ModeEquations, ModeTapes, NamedExpression, ScenarioInput, Sensitivity,
    SparseMatrix, StateVariable, Tape,
};
use std::collections::HashMap;
use symbolica::atom::{Atom, AtomCore};

impl Deriver<'_> {
    pub(super) fn lower(
        &self,
        d: ModeDerivation<'_>,
        frame: &Frame,
        derivatives: Derivatives,
    ) -> Result<ModeEquations, Vec<Diagnostic>> {
        let build = |exprs: Vec<Atom>| -> Result<Tape, Vec<Diagnostic>> {
            tape::build(&exprs, &frame.atoms, &frame.probe).map_err(|m| d.fail("symbolica", m))
        };
        let dynamics = build(entry_values(&d.mass).chain(d.rhs.iter().cloned()).collect())?;
        let output_tape = build(
            d.outputs
                .iter()
                .map(|(_, o)| o.clone())
                .chain(d.guards.iter().map(|(_, g)| g.clone()))
                .collect(),
        )?;
        let jacobian_tape = build(
            entry_values(&derivatives.jacobian)
                .chain(entry_values(&derivatives.mass_jacobian))
                .collect(),
        )?;
        let (sensitivities, sensitivity_exprs) = self.sensitivities(&d, &derivatives);
        let sensitivity_tape = build(sensitivity_exprs)?;
        let io_jacobians = match &derivatives.io {
            Some(blocks) => Some(self.io_jacobians(&d, blocks, &build)?),
            None => None,
        };
        let print = |x: &Atom| self.printer.print(x, Style::Plain);
        let parameter_position = self.parameter_positions();
        Ok(ModeEquations {
            name: d.name.clone(),
            elements: d.mode.elements.clone(),
            states: d.states.iter().map(|&s| self.state_variable(s)).collect(),
            fixed: d
                .fixed
                .iter()
                .map(|(s, v)| {
                    (
                        self.state_variable(*s),
                        print(&substitute_map(v, &d.resolved)),
                    )
                })
                .collect(),
            mass_matrix: self.sparse(&d, &d.mass, Style::Plain),
            constant_mass: d.mass.iter().all(|(_, _, m)| {
                m.get_all_symbols(false)
                    .iter()
                    .all(|s| parameter_position.contains_key(s))
            }),
            rhs: d.rhs.iter().map(print).collect(),
            latex_mass_matrix: self.sparse(&d, &d.mass, Style::Latex),
            latex_rhs: d
                .rhs
                .iter()
                .map(|f| self.printer.print(f, Style::Latex))
                .collect(),
            outputs: d
                .outputs
                .iter()
                .map(|(name, o)| NamedExpression {
                    name: name.clone(),
                    expression: print(o),
                })
                .collect(),
            guards: d
                .guards
                .iter()
                .map(|(g, atom)| {
                    let mut g = g.clone();
                    g.expression = print(atom);
                    g
                })
                .collect(),
            jacobian: self.sparse(&d, &derivatives.jacobian, Style::Plain),
            mass_jacobian: self.sparse(&d, &derivatives.mass_jacobian, Style::Plain),
            sensitivities,
            layout: frame.layout,
            tapes: ModeTapes {
                dynamics,
                outputs: output_tape,
                jacobian: jacobian_tape,
                sensitivity: sensitivity_tape,
            },
            io_jacobians,
        })
    }

    /// The input and output Jacobians as matrices and one tape over their entries.
    fn io_jacobians(
        &self,
        d: &ModeDerivation<'_>,
        blocks: &[Vec<(usize, usize, Atom)>; 4],
        build: &dyn Fn(Vec<Atom>) -> Result<Tape, Vec<Diagnostic>>,
    ) -> Result<IoJacobians, Vec<Diagnostic>> {
        let (n, m, p) = (
            d.states.len(),
            self.graph.model().inputs.len(),
            d.outputs.len(),
        );
        let [rhs_input, output_state, output_rate, output_input] = blocks;
        let tape = build(blocks.iter().flat_map(|b| entry_values(b)).collect())?;
        let shaped = |rows, columns, entries| self.shaped(rows, columns, entries, Style::Plain);
        Ok(IoJacobians {
            rhs_input: shaped(n, m, rhs_input),
            output_state: shaped(p, n, output_state),
            output_rate: shaped(p, n, output_rate),
            output_input: shaped(p, m, output_input),
            tape,
        })
    }

    /// Per parameter the equations read, its printed derivatives, and what its part of
    /// the sensitivity tape computes: ∂f/∂p (n), then ∂(M v)/∂p (n).
    fn sensitivities(
        &self,
        d: &ModeDerivation<'_>,
        derivatives: &Derivatives,
    ) -> (Vec<Sensitivity>, Vec<Atom>) {
        let n = d.states.len();
        let model = self.graph.model();
        let mut sensitivities = Vec::new();
        let mut exprs = Vec::new();
        for (&k, p) in &derivatives.by_parameter {
            let spread = |by_row: &[(usize, Atom)]| {
                let mut column = vec![Atom::num(0); n];
                for (i, x) in by_row {
                    column[*i] = x.clone();
                }
                column
            };
            let df = spread(&p.rhs);
            exprs.extend(df.iter().cloned());
            exprs.extend(spread(&p.mass_times_rate));
            sensitivities.push(Sensitivity {
                parameter: model.parameters[k].name.clone(),
                rhs: df
                    .iter()
                    .map(|x| self.printer.print(x, Style::Plain))
                    .collect(),
                mass_matrix: self.sparse(d, &p.mass, Style::Plain),
            });
        }
        (sensitivities, exprs)
    }

    fn sparse(
        &self,
        d: &ModeDerivation<'_>,
        entries: &[(usize, usize, Atom)],
        style: Style,
    ) -> SparseMatrix {
        let n = d.states.len();
        self.shaped(n, n, entries, style)
    }

    fn shaped(
        &self,
        rows: usize,
        columns: usize,
        entries: &[(usize, usize, Atom)],
        style: Style,
    ) -> SparseMatrix {
        SparseMatrix {
            rows,
            columns,
            entries: entries
                .iter()
                .map(|(row, column, x)| Entry {
                    row: *row,
                    column: *column,
                    expression: self.printer.print(x, style),
                })
                .collect(),
        }
    }

    fn state_variable(&self, s: usize) -> StateVariable {
        let kind = primary_kind(self.graph, s);
        StateVariable {
            name: self.graph.variable_name(s, kind),
            edge: self.graph.model().edges[s].id.clone(),
            variable: kind,
        }
    }

    pub(super) fn scenario_inputs(&self) -> Result<Vec<ScenarioInput>, Vec<Diagnostic>> {
        let model = &self.graph.model();
        let params: Vec<Atom> = std::iter::once(var(self.symbols.time))
            .chain(self.symbols.parameters.iter().map(|&p| var(p)))
            .collect();
        let probe: Vec<f64> = std::iter::once(0.125)
            .chain(model.parameters.iter().map(|p| p.value))
            .collect();
        let mut out = Vec::new();
        for scenario in &model.scenarios {
            for (input, function) in &scenario.inputs {
                let graphsim_core::InputFunction::Expression(text) = function else {
                    continue;
                };
                let atom = self
                    .text(text, &HashMap::new())
                    .and_then(|t| self.parse(&t))
                    .map_err(|m| {
                        vec![error(
                            "expression",
                            format!("scenario `{}` input `{input}`: {m}", scenario.name),
                        )]
                    })?;
                let tape = tape::build(&[atom], &params, &probe)
                    .map_err(|m| vec![error("symbolica", m)])?;
                out.push(ScenarioInput {
                    scenario: scenario.name.clone(),
                    input: input.clone(),
                    expression: text.clone(),
                    tape,
                });
            }
        }
        Ok(out)
    }
}
