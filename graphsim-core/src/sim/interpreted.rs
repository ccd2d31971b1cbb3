//! The interpreted path: any model's equations IR, run through its tapes.

use super::{GuardInfo, HybridSystem, ModeInfo, SparseLu};
use crate::equations::{Equations, ModeTapes, Tape, solve_mass};

/// Runs the equations IR directly, without generated code: for models just written.
#[derive(Debug, Clone)]
pub struct InterpretedSystem {
    equations: Equations,
    parameters: Vec<f64>,
    modes: Vec<ModeInfo>,
    output_names: Vec<String>,
    input_names: Vec<String>,
    parameter_names: Vec<String>,
    /// Per mode, the model-order index of each parameter its sensitivity tape covers.
    sensitivity_parameters: Vec<Vec<usize>>,
    /// Per mode, M's factorization over its pattern.
    factors: Vec<SparseLu>,
    input: Vec<f64>,
    temps: Vec<f64>,
    out: Vec<f64>,
}

impl InterpretedSystem {
    /// With the model's parameter values.
    pub fn new(equations: Equations) -> InterpretedSystem {
        let parameters = equations.parameter_values();
        let modes = equations
            .modes
            .iter()
            .map(|m| ModeInfo {
                name: m.name.clone(),
                elements: m.elements.clone(),
                states: m.states.clone(),
                guards: m
                    .guards
                    .iter()
                    .map(|g| GuardInfo {
                        element: g.element.clone(),
                        to: g.to.clone(),
                        direction: g.direction,
                    })
                    .collect(),
            })
            .collect();
        let output_names = equations
            .modes
            .first()
            .map(|m| m.outputs.iter().map(|o| o.name.clone()).collect())
            .unwrap_or_default();
        let input_names = equations.inputs.iter().map(|u| u.name.clone()).collect();
        let parameter_names: Vec<String> = equations
            .parameters
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let sensitivity_parameters = equations
            .modes
            .iter()
            .map(|m| {
                m.sensitivities
                    .iter()
                    .map(|s| {
                        parameter_names
                            .iter()
                            .position(|p| *p == s.parameter)
                            .expect("sensitivities are for the model's parameters")
                    })
                    .collect()
            })
            .collect();
        let factors = equations
            .modes
            .iter()
            .map(|m| {
                let pattern: Vec<(usize, usize)> = m
                    .mass_matrix
                    .entries
                    .iter()
                    .map(|e| (e.row, e.column))
                    .collect();
                SparseLu::new(m.states.len(), &pattern)
            })
            .collect();
        InterpretedSystem {
            factors,
            equations,
            parameters,
            modes,
            output_names,
            input_names,
            parameter_names,
            sensitivity_parameters,
            input: Vec::new(),
            temps: Vec::new(),
            out: Vec::new(),
        }
    }

    pub fn equations(&self) -> &Equations {
        &self.equations
    }

    /// Sets a parameter by name; false if the model has no such parameter.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> bool {
        match self
            .equations
            .parameters
            .iter()
            .position(|p| p.name == name)
        {
            Some(i) => {
                self.parameters[i] = value;
                true
            }
            None => false,
        }
    }

    /// A scenario input written as an expression, as a function of time (its IR tape).
    pub fn scenario_input(&self, scenario: &str, input: &str) -> Option<super::TimeFunction> {
        let entry = self
            .equations
            .scenario_inputs
            .iter()
            .find(|s| s.scenario == scenario && s.input == input)?;
        let tape = entry.tape.clone();
        let parameters = self.parameters.clone();
        let scratch = std::cell::RefCell::new((
            vec![0.0; 1 + parameters.len()],
            vec![0.0; tape.temps],
            vec![0.0; tape.outputs],
        ));
        Some(Box::new(move |t| {
            let mut guard = scratch.borrow_mut();
            let (input, temps, out) = &mut *guard;
            input[0] = t;
            input[1..].copy_from_slice(&parameters);
            tape.evaluate(input, temps, out);
            out[0]
        }))
    }

    /// Runs one of a mode's tapes into `self.out`. The tape is borrowed from the
    /// equations while the scratch buffers, other fields, are written.
    fn run(
        &mut self,
        which: fn(&ModeTapes) -> &Tape,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
    ) {
        let equations = &self.equations.modes[mode];
        let tape = which(&equations.tapes);
        equations
            .layout
            .assemble(t, q, qdot, u, &self.parameters, &mut self.input);
        self.temps.resize(tape.temps, 0.0);
        self.out.resize(tape.outputs, 0.0);
        tape.evaluate(&self.input, &mut self.temps, &mut self.out);
    }
}

impl HybridSystem for InterpretedSystem {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }

    fn output_names(&self) -> &[String] {
        &self.output_names
    }

    fn input_names(&self) -> &[String] {
        &self.input_names
    }

    fn parameter_names(&self) -> &[String] {
        &self.parameter_names
    }

    fn parameters(&self) -> &[f64] {
        &self.parameters
    }

    fn set_parameters(&mut self, values: &[f64]) {
        self.parameters.copy_from_slice(values);
    }

    fn parameter_derivatives(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> bool {
        self.run(|tapes| &tapes.sensitivity, mode, t, q, qdot, u);
        let n = q.len();
        out.fill(0.0);
        for (slot, &p) in self.sensitivity_parameters[mode].iter().enumerate() {
            let (df, dmv) = (&self.out[2 * n * slot..], &self.out[2 * n * slot + n..]);
            for j in 0..n {
                out[p * n + j] = df[j] - dmv[j];
            }
        }
        true
    }

    fn rate(&mut self, mode: usize, t: f64, q: &[f64], u: &[f64], qdot: &mut [f64]) -> bool {
        self.run(|tapes| &tapes.dynamics, mode, t, q, &[], u);
        let n = q.len();
        let entries = self.equations.modes[mode].mass_matrix.entries.len();
        let (m, f) = self.out.split_at(entries);
        qdot.copy_from_slice(&f[..n]);
        if self.factors[mode].solve(m, qdot) {
            return true;
        }
        // Without pivoting the sparse solve can miss a matrix that only needs rows
        // swapped; a dense solve with pivoting settles it.
        let mut dense = vec![0.0; n * n];
        self.equations.modes[mode]
            .mass_matrix
            .scatter(m, &mut dense);
        match solve_mass(n, &dense, &f[..n]) {
            Some(x) => {
                qdot.copy_from_slice(&x);
                true
            }
            None => false,
        }
    }

    fn mass_and_rhs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
    ) -> bool {
        self.run(|tapes| &tapes.dynamics, mode, t, q, &[], u);
        let n = q.len();
        let mass = &self.equations.modes[mode].mass_matrix;
        let entries = mass.entries.len();
        mass.scatter(&self.out[..entries], m);
        f.copy_from_slice(&self.out[entries..entries + n]);
        true
    }

    fn jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> bool {
        self.run(|tapes| &tapes.jacobian, mode, t, q, qdot, u);
        let n = q.len();
        if out.len() != 2 * n * n {
            return false;
        }
        let equations = &self.equations.modes[mode];
        let (df, dmv) = out.split_at_mut(n * n);
        let split = equations.jacobian.entries.len();
        equations.jacobian.scatter(&self.out[..split], df);
        equations.mass_jacobian.scatter(&self.out[split..], dmv);
        true
    }

    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) {
        self.run(|tapes| &tapes.outputs, mode, t, q, qdot, u);
        out[..self.out.len()].copy_from_slice(&self.out);
    }
}
