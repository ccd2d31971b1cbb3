//! The interpreted path: any model's equations IR, run through its tapes.

use super::{
    GuardInfo, HybridSystem, ImplicitSystem, InputOutputJacobians, ModeInfo,
    ParameterSensitivities, Pattern, SparseLu, SystemError, TimeFunction, expect_len,
};
use crate::equations::{Equations, InconsistentEquations, ModeEquations, Tape, solve_mass};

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

/// What the runtime needs of one mode of the IR.
fn mode_info(m: &ModeEquations) -> ModeInfo {
    let guards = m
        .guards
        .iter()
        .map(|g| GuardInfo::new(g.element.clone(), g.to.clone(), g.direction))
        .collect();
    let pattern = |matrix: &crate::equations::SparseMatrix| -> Vec<(usize, usize)> {
        matrix.entries.iter().map(|e| (e.row, e.column)).collect()
    };
    let info = ModeInfo::new(m.name.clone(), m.elements.clone(), m.states.clone(), guards)
        .with_patterns(
            pattern(&m.mass_matrix),
            pattern(&m.jacobian),
            pattern(&m.mass_jacobian),
        );
    match &m.io_jacobians {
        Some(io) => info.with_io_patterns(
            io.matrices()
                .map(|x| Pattern::new(x.rows, x.columns, pattern(x))),
        ),
        None => info,
    }
}

impl InterpretedSystem {
    /// With the model's parameter values.
    pub fn new(equations: Equations) -> Result<InterpretedSystem, InconsistentEquations> {
        equations.check_consistency()?;
        let parameters = equations.parameter_values();
        let modes: Vec<ModeInfo> = equations.modes.iter().map(mode_info).collect();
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
            .map(|m| equations.sensitivity_parameters(m))
            .collect();
        let factors = modes
            .iter()
            .map(|m| SparseLu::new(m.states.len(), &m.mass.entries))
            .collect();
        Ok(InterpretedSystem {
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
        })
    }

    pub fn equations(&self) -> &Equations {
        &self.equations
    }

    /// Sets a parameter by name.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let i = self
            .parameter_names
            .iter()
            .position(|p| p == name)
            .ok_or_else(|| UnknownParameter(name.to_owned()))?;
        self.parameters[i] = value;
        Ok(())
    }

    /// Runs one of a mode's tapes into `self.out`. The tape is borrowed from the
    /// equations while the scratch buffers, other fields, are written.
    fn run(
        &mut self,
        which: fn(&ModeEquations) -> Option<&Tape>,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
    ) -> Result<(), SystemError> {
        let equations = self
            .equations
            .modes
            .get(mode)
            .ok_or(SystemError::NoSuchMode(mode))?;
        expect_len("the state", q.len(), equations.layout.states)?;
        expect_len("the inputs", u.len(), equations.layout.inputs)?;
        if !qdot.is_empty() {
            expect_len("the state's rate", qdot.len(), equations.layout.states)?;
        }
        let tape = which(equations).ok_or(SystemError::Unsupported(
            "input and output Jacobians (derive with them: Options::with_io_jacobians)",
        ))?;
        equations
            .layout
            .assemble(t, q, qdot, u, &self.parameters, &mut self.input);
        self.temps.resize(tape.temps, 0.0);
        self.out.resize(tape.outputs, 0.0);
        tape.evaluate(&self.input, &mut self.temps, &mut self.out);
        Ok(())
    }
}

/// A parameter name the model does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the model has no parameter `{0}`")]
pub struct UnknownParameter(pub String);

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

    fn set_parameters(&mut self, values: &[f64]) -> Result<(), SystemError> {
        expect_len("the parameters", values.len(), self.parameters.len())?;
        self.parameters.copy_from_slice(values);
        Ok(())
    }

    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(|m| Some(&m.tapes.dynamics), mode, t, q, &[], u)?;
        let n = q.len();
        expect_len("the state's rate", qdot.len(), n)?;
        let entries = self.modes[mode].mass.len();
        let (m, f) = self.out.split_at(entries);
        qdot.copy_from_slice(&f[..n]);
        if self.factors[mode].solve(m, qdot).is_ok() {
            return Ok(());
        }
        // Without pivoting the sparse solve can miss a matrix that only needs rows
        // swapped; a dense solve with pivoting settles it, where its cube is affordable.
        crate::Limits::current().check(
            "dense_states",
            "the states of a mass matrix the sparse solve cannot factor without row exchanges, solved densely at every evaluation",
            n as u64,
        )?;
        let dense = self.modes[mode].mass.dense(m);
        let x = solve_mass(n, &dense, &f[..n])?;
        qdot.copy_from_slice(&x);
        Ok(())
    }

    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(|m| Some(&m.tapes.outputs), mode, t, q, qdot, u)?;
        let written = self.out.len();
        if out.len() < written {
            return Err(SystemError::Length {
                what: "the outputs",
                expected: written,
                got: out.len(),
            });
        }
        out[..written].copy_from_slice(&self.out);
        Ok(())
    }

    /// The IR's tape for the expression, over the parameters in use now.
    fn scenario_input(&self, scenario: &str, input: &str) -> Option<TimeFunction> {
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

    fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
        Some(self)
    }

    fn sensitivities(&mut self) -> Option<&mut dyn ParameterSensitivities> {
        Some(self)
    }

    fn io_jacobians(&mut self) -> Option<&mut dyn InputOutputJacobians> {
        let derived = self
            .equations
            .modes
            .iter()
            .all(|m| m.io_jacobians.is_some());
        if derived { Some(self) } else { None }
    }
}

impl InputOutputJacobians for InterpretedSystem {
    fn io_jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(
            |m| m.io_jacobians.as_ref().map(|io| &io.tape),
            mode,
            t,
            q,
            qdot,
            u,
        )?;
        let entries: usize = self.modes[mode].io.iter().map(Pattern::len).sum();
        expect_len(
            "the input and output Jacobians' entries",
            out.len(),
            entries,
        )?;
        out.copy_from_slice(&self.out[..entries]);
        Ok(())
    }
}

impl ImplicitSystem for InterpretedSystem {
    fn mass_and_rhs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(|m| Some(&m.tapes.dynamics), mode, t, q, &[], u)?;
        let entries = self.modes[mode].mass.len();
        expect_len("M's entries", m.len(), entries)?;
        expect_len("f", f.len(), q.len())?;
        m.copy_from_slice(&self.out[..entries]);
        f.copy_from_slice(&self.out[entries..entries + q.len()]);
        Ok(())
    }

    fn jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        df: &mut [f64],
        dmv: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(|m| Some(&m.tapes.jacobian), mode, t, q, qdot, u)?;
        let info = &self.modes[mode];
        expect_len("df/dq's entries", df.len(), info.jacobian.len())?;
        expect_len("d(Mv)/dq's entries", dmv.len(), info.mass_jacobian.len())?;
        let split = df.len();
        df.copy_from_slice(&self.out[..split]);
        dmv.copy_from_slice(&self.out[split..split + dmv.len()]);
        Ok(())
    }
}

impl ParameterSensitivities for InterpretedSystem {
    fn parameter_derivatives(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        self.run(|m| Some(&m.tapes.sensitivity), mode, t, q, qdot, u)?;
        let n = q.len();
        expect_len("the forcing", out.len(), n * self.parameters.len())?;
        out.fill(0.0);
        for (slot, &p) in self.sensitivity_parameters[mode].iter().enumerate() {
            let (df, dmv) = (&self.out[2 * n * slot..], &self.out[2 * n * slot + n..]);
            for j in 0..n {
                out[p * n + j] = df[j] - dmv[j];
            }
        }
        Ok(())
    }
}
