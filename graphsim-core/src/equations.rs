//! The equations IR: what the symbolic derivation produces and everything downstream
//! (code generation, the interpreted simulator, `graphsim equations`) consumes.
//!
//! It is plain data, free of symbolica, so both consumers run on any thread. Per mode
//! it holds the states, the mass matrix and right-hand side of `M(q, p) q̇ = f(q, u, t, p)`,
//! the outputs, the switching guards, Jacobians and parameter sensitivities, each as
//! readable text and as an instruction [`Tape`] with common subexpressions shared.
//!
//! Every tape reads one input vector laid out by [`Layout`]:
//! `[t, q (n), q̇ (n), u (inputs), p (parameters)]`.

pub use crate::vocabulary::Direction;
use crate::vocabulary::SingularMatrix;
use serde::{Deserialize, Serialize};

/// The output every derivation adds for the energy stored in the model (unless the model
/// names an output or variable so itself); with [`POWER_IN`] and [`POWER_LOST`] it closes
/// the power balance dE/dt = P_in − P_lost.
pub const STORED_ENERGY: &str = "stored_energy";
/// The output for the power the sources deliver into the model.
pub const POWER_IN: &str = "power_in";
/// The output for the power the model's losses dissipate.
pub const POWER_LOST: &str = "power_lost";

/// A one-argument function a tape can call.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Function {
    Sin,
    Cos,
    Tan,
    /// 1/cos, which derivatives of tan bring.
    Sec,
    Exp,
    Log,
    Sqrt,
    Abs,
    /// −1, 0 or +1.
    Sign,
}

impl Function {
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Function::Sin => x.sin(),
            Function::Cos => x.cos(),
            Function::Tan => x.tan(),
            Function::Sec => 1.0 / x.cos(),
            Function::Exp => x.exp(),
            Function::Log => x.ln(),
            Function::Sqrt => x.sqrt(),
            Function::Abs => x.abs(),
            Function::Sign => sign(x),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Function::Sin => "sin",
            Function::Cos => "cos",
            Function::Tan => "tan",
            Function::Sec => "sec",
            Function::Exp => "exp",
            Function::Log => "log",
            Function::Sqrt => "sqrt",
            Function::Abs => "abs",
            Function::Sign => "sign",
        }
    }
}

/// The sign function of the expressions: 0 at 0 (unlike `f64::signum`).
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Where an instruction reads or writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Slot {
    Input(usize),
    Constant(usize),
    Temp(usize),
    Output(usize),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Op {
    Add(Vec<Slot>),
    Mul(Vec<Slot>),
    /// base^n for a whole n.
    Powi(Slot, i64),
    /// base^exponent.
    Powf(Slot, Slot),
    Call(Function, Slot),
    Copy(Slot),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instruction {
    pub target: Slot,
    pub op: Op,
}

/// A straight-line program: reads inputs and constants, writes temporaries and outputs.
/// Output slots may serve as scratch before their final value is written.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Tape {
    pub inputs: usize,
    pub outputs: usize,
    pub temps: usize,
    pub constants: Vec<f64>,
    pub instructions: Vec<Instruction>,
}

impl Tape {
    /// Runs the tape. `temps` must hold at least `self.temps` values.
    pub fn evaluate(&self, inputs: &[f64], temps: &mut [f64], outputs: &mut [f64]) {
        debug_assert!(
            inputs.len() >= self.inputs
                && outputs.len() >= self.outputs
                && temps.len() >= self.temps
        );
        let read = |slot: Slot, temps: &[f64], outputs: &[f64]| match slot {
            Slot::Input(i) => inputs[i],
            Slot::Constant(i) => self.constants[i],
            Slot::Temp(i) => temps[i],
            Slot::Output(i) => outputs[i],
        };
        for instruction in &self.instructions {
            let value = match &instruction.op {
                Op::Add(args) => args.iter().map(|&s| read(s, temps, outputs)).sum(),
                Op::Mul(args) => args.iter().map(|&s| read(s, temps, outputs)).product(),
                Op::Powi(base, n) => powi(read(*base, temps, outputs), *n),
                Op::Powf(base, exponent) => {
                    read(*base, temps, outputs).powf(read(*exponent, temps, outputs))
                }
                Op::Call(f, arg) => f.apply(read(*arg, temps, outputs)),
                Op::Copy(source) => read(*source, temps, outputs),
            };
            match instruction.target {
                Slot::Temp(i) => temps[i] = value,
                Slot::Output(i) => outputs[i] = value,
                Slot::Input(_) | Slot::Constant(_) => {
                    unreachable!("tapes write temporaries and outputs only")
                }
            }
        }
    }

    /// Runs the tape with freshly allocated scratch space (convenient, not fast).
    pub fn evaluate_alloc(&self, inputs: &[f64]) -> Vec<f64> {
        let mut temps = vec![0.0; self.temps];
        let mut out = vec![0.0; self.outputs];
        self.evaluate(inputs, &mut temps, &mut out);
        out
    }

    /// The number of arithmetic operations, for reports.
    pub fn operation_count(&self) -> usize {
        self.instructions
            .iter()
            .map(|i| match &i.op {
                Op::Add(a) | Op::Mul(a) => a.len().saturating_sub(1),
                _ => 1,
            })
            .sum()
    }
}

/// Integer powers the way generated code computes them, so that the interpreted and
/// the generated paths agree to the last bit.
pub fn powi(x: f64, n: i64) -> f64 {
    if n >= 0 {
        x.powi(n as i32)
    } else {
        1.0 / x.powi((-n) as i32)
    }
}

/// How the input vector of every tape of a mode is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    pub states: usize,
    pub inputs: usize,
    pub parameters: usize,
}

impl Layout {
    pub const TIME: usize = 0;

    pub fn state(&self, i: usize) -> usize {
        1 + i
    }
    pub fn derivative(&self, i: usize) -> usize {
        1 + self.states + i
    }
    pub fn input(&self, i: usize) -> usize {
        1 + 2 * self.states + i
    }
    pub fn parameter(&self, i: usize) -> usize {
        1 + 2 * self.states + self.inputs + i
    }
    pub fn len(&self) -> usize {
        1 + 2 * self.states + self.inputs + self.parameters
    }
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Assembles an input vector.
    pub fn assemble(
        &self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        p: &[f64],
        out: &mut Vec<f64>,
    ) {
        out.resize(self.len(), 0.0);
        self.fill(t, q, qdot, u, p, out);
    }

    /// Writes an input vector into `out` (of [`Layout::len`] values; q, q̇, u and p of
    /// the layout's sizes, q̇ empty for zeros).
    pub fn fill(&self, t: f64, q: &[f64], qdot: &[f64], u: &[f64], p: &[f64], out: &mut [f64]) {
        let (time, rest) = out.split_at_mut(1);
        time[0] = t;
        let (states, rest) = rest.split_at_mut(self.states);
        states.copy_from_slice(q);
        let (rates, rest) = rest.split_at_mut(self.states);
        if qdot.is_empty() {
            rates.fill(0.0);
        } else {
            rates.copy_from_slice(qdot);
        }
        let (inputs, parameters) = rest.split_at_mut(self.inputs);
        inputs.copy_from_slice(u);
        parameters.copy_from_slice(p);
    }
}

/// The derived equations of a whole model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Equations {
    pub model: String,
    /// Parameter names with their SI values, in model order (the `p` of the layout).
    pub parameters: Vec<ParameterValue>,
    /// Inputs in model order (the `u` of the layout), each with the driver edges that use it.
    pub inputs: Vec<InputUse>,
    pub modes: Vec<ModeEquations>,
    /// Scenario inputs given as expressions of time, each as a tape over `[t, p]`.
    pub scenario_inputs: Vec<ScenarioInput>,
    /// Whether the parameter sensitivities were derived. When not (a derivation for a
    /// run that needs none, which is faster for a large model), every mode's
    /// `sensitivities` and sensitivity tape are empty, and a system on these equations
    /// offers no sensitivity analysis rather than one of zeros.
    #[serde(default = "derived")]
    pub sensitivities_derived: bool,
}

/// Equations saved before [`Equations::sensitivities_derived`] existed had them all.
fn derived() -> bool {
    true
}

/// One scenario input written as an expression (`{ expr = "..." }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioInput {
    pub scenario: String,
    pub input: String,
    pub expression: String,
    /// Reads `[t, p...]`, writes the input's value.
    pub tape: Tape,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputUse {
    pub name: String,
    /// The edges whose value names the input.
    pub edges: Vec<String>,
}

/// A state: the variable of one edge.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StateVariable {
    pub name: String,
    pub edge: String,
    pub variable: crate::domain::VariableKind,
}

impl StateVariable {
    pub fn new(name: &str, edge: &str, variable: crate::domain::VariableKind) -> StateVariable {
        StateVariable {
            name: name.to_owned(),
            edge: edge.to_owned(),
            variable,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedExpression {
    pub name: String,
    pub expression: String,
}

/// A switching surface: when `expression` crosses zero in `direction`, `element` goes to `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Guard {
    /// A two-mode edge's id or a switch's name.
    pub element: String,
    pub to: String,
    pub expression: String,
    pub direction: Direction,
    pub description: String,
}

/// ∂f/∂p and ∂M/∂p for one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    pub parameter: String,
    pub rhs: Vec<String>,
    pub mass_matrix: SparseMatrix,
}

/// One entry of a [`SparseMatrix`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Entry {
    pub row: usize,
    pub column: usize,
    pub expression: String,
}

/// A matrix of expressions kept as its entries that are not identically zero, row by
/// row. The matrices of a linear graph's equations are sparse (a body's inertia, a node's
/// capacitance), and a large model's n × n dense form would not fit in memory.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SparseMatrix {
    pub rows: usize,
    pub columns: usize,
    pub entries: Vec<Entry>,
}

impl SparseMatrix {
    /// The expression at `(row, column)`; `None` where the entry is zero.
    pub fn get(&self, row: usize, column: usize) -> Option<&str> {
        let start = self
            .entries
            .partition_point(|e| (e.row, e.column) < (row, column));
        self.entries
            .get(start)
            .filter(|e| e.row == row && e.column == column)
            .map(|e| e.expression.as_str())
    }

    /// Every entry written out, `"0"` where there is none (for small matrices and display).
    pub fn dense(&self) -> Vec<Vec<String>> {
        let mut out = vec![vec!["0".to_owned(); self.columns]; self.rows];
        for e in &self.entries {
            out[e.row][e.column] = e.expression.clone();
        }
        out
    }

    /// Spreads `values` (one per entry, in entry order) over a row-major dense matrix.
    pub fn scatter(&self, values: &[f64], dense: &mut [f64]) {
        dense.fill(0.0);
        for (e, v) in self.entries.iter().zip(values) {
            dense[e.row * self.columns + e.column] = *v;
        }
    }

    /// Whether the matrix equals its transpose, expression by expression.
    pub fn is_symmetric(&self) -> bool {
        self.rows == self.columns
            && self
                .entries
                .iter()
                .all(|e| self.get(e.column, e.row) == Some(e.expression.as_str()))
    }

    /// Whether every entry is on the diagonal.
    pub fn is_diagonal(&self) -> bool {
        self.entries.iter().all(|e| e.row == e.column)
    }
}

/// The tapes of one mode, all over the mode's [`Layout`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ModeTapes {
    /// → the entries of M in [`ModeEquations::mass_matrix`] order, then f (n).
    pub dynamics: Tape,
    /// → the mode's outputs in order, then its guards in order; may read q̇.
    pub outputs: Tape,
    /// → the entries of ∂f/∂q, then those of ∂(M v)/∂q with v = q̇, each in the order of
    /// its [`SparseMatrix`].
    pub jacobian: Tape,
    /// → for each parameter of [`ModeEquations::sensitivities`]: ∂f/∂p (n), then ∂(M v)/∂p with v = q̇ (n).
    pub sensitivity: Tape,
}

/// The mode of `element` in a mode's list of (element, mode) pairs.
pub fn element_mode<'a>(elements: &'a [(String, String)], element: &str) -> Option<&'a str> {
    elements
        .iter()
        .find(|(e, _)| e == element)
        .map(|(_, m)| m.as_str())
}

/// One mode's equations: `M(q, p) q̇ = f(q, u, t, p)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeEquations {
    pub name: String,
    /// Each two-mode element (edge id) and switch (name) with its mode here.
    pub elements: Vec<(String, String)>,
    pub states: Vec<StateVariable>,
    /// States of other modes that this mode holds fixed, with their value here.
    pub fixed: Vec<(StateVariable, String)>,
    pub mass_matrix: SparseMatrix,
    /// M depends on the parameters alone (not on t, q or u): it can be factored once
    /// per parameter set.
    pub constant_mass: bool,
    pub rhs: Vec<String>,
    /// The same two in LaTeX (the same entries).
    pub latex_mass_matrix: SparseMatrix,
    pub latex_rhs: Vec<String>,
    pub outputs: Vec<NamedExpression>,
    pub guards: Vec<Guard>,
    /// ∂f/∂q.
    pub jacobian: SparseMatrix,
    /// ∂(M v)/∂q with v the state derivative (written `dot_<state>`); empty where M is constant.
    pub mass_jacobian: SparseMatrix,
    /// For each parameter the equations depend on.
    pub sensitivities: Vec<Sensitivity>,
    pub layout: Layout,
    pub tapes: ModeTapes,
    /// The derivatives through the inputs and of the outputs, where they were asked for
    /// (an FMU's directional derivatives, linear models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub io_jacobians: Option<IoJacobians>,
}

/// The derivatives of f through the inputs and of the outputs y = g(t, q, q̇, u, p): with
/// ∂f/∂q, ∂(M v)/∂q and M they give every block of a linear model, ∂q̇/∂u = M⁻¹ ∂f/∂u and
/// dy/dq = ∂g/∂q + ∂g/∂q̇ ∂q̇/∂q.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IoJacobians {
    /// ∂f/∂u (states × inputs).
    pub rhs_input: SparseMatrix,
    /// ∂g/∂q, ∂g/∂q̇ (outputs × states) and ∂g/∂u (outputs × inputs).
    pub output_state: SparseMatrix,
    pub output_rate: SparseMatrix,
    pub output_input: SparseMatrix,
    /// → the entries of the four, in this order, each in its matrix's order.
    pub tape: Tape,
}

impl IoJacobians {
    /// The four matrices, in the tape's order.
    pub fn matrices(&self) -> [&SparseMatrix; 4] {
        [
            &self.rhs_input,
            &self.output_state,
            &self.output_rate,
            &self.output_input,
        ]
    }
}

impl ModeEquations {
    /// The mode of one element here.
    pub fn element_mode(&self, element: &str) -> Option<&str> {
        element_mode(&self.elements, element)
    }

    /// The index of a state by name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Evaluates M (row-major) and f at a point.
    pub fn mass_and_rhs(&self, t: f64, q: &[f64], u: &[f64], p: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut input = Vec::with_capacity(self.layout.len());
        self.layout.assemble(t, q, &[], u, p, &mut input);
        let out = self.tapes.dynamics.evaluate_alloc(&input);
        let (n, entries) = (self.states.len(), self.mass_matrix.entries.len());
        let mut m = vec![0.0; n * n];
        self.mass_matrix.scatter(&out[..entries], &mut m);
        (m, out[entries..entries + n].to_vec())
    }

    /// Solves M q̇ = f at a point (small dense solve; for checks and tools, not the hot path).
    pub fn state_derivative(
        &self,
        t: f64,
        q: &[f64],
        u: &[f64],
        p: &[f64],
    ) -> Result<Vec<f64>, SingularMatrix> {
        let (m, f) = self.mass_and_rhs(t, q, u, p);
        solve_mass(self.states.len(), &m, &f)
    }
}

/// Solves M x = f for a row-major n×n mass matrix (see [`MassFactor`]).
pub fn solve_mass(n: usize, m: &[f64], f: &[f64]) -> Result<Vec<f64>, SingularMatrix> {
    MassFactor::new(n, m).map(|factor| factor.solve(f))
}

/// A mass matrix factored once, for several right-hand sides. A mass matrix built from
/// kinetic energy is symmetric positive definite, and Cholesky is then the stable choice:
/// partial-pivoting LU on the torque converter's M (fluid inertance 67200 beside
/// inertias of 0.05) pivots on the small coupling terms and loses digits.
/// Other matrices fall back to LU with full pivoting.
#[derive(Debug, Clone)]
pub struct MassFactor {
    n: usize,
    factor: Factor,
}

#[derive(Debug, Clone)]
enum Factor {
    Cholesky(nalgebra::Cholesky<f64, nalgebra::Dyn>),
    Lu(nalgebra::FullPivLU<f64, nalgebra::Dyn, nalgebra::Dyn>),
}

impl MassFactor {
    /// Factors a row-major n×n matrix.
    pub fn new(n: usize, m: &[f64]) -> Result<MassFactor, SingularMatrix> {
        let m = nalgebra::DMatrix::from_row_slice(n, n, m);
        let symmetric = (0..n).all(|i| (0..i).all(|j| m[(i, j)] == m[(j, i)]));
        if symmetric && let Some(cholesky) = m.clone().cholesky() {
            return Ok(MassFactor {
                n,
                factor: Factor::Cholesky(cholesky),
            });
        }
        let lu = m.full_piv_lu();
        if !lu.is_invertible() {
            return Err(SingularMatrix);
        }
        Ok(MassFactor {
            n,
            factor: Factor::Lu(lu),
        })
    }

    /// Solves for right-hand sides stored one after another in `f` (n values each),
    /// returning the solutions in the same layout.
    pub fn solve(&self, f: &[f64]) -> Vec<f64> {
        let columns = f.len().checked_div(self.n).unwrap_or(0);
        let f = nalgebra::DMatrix::from_column_slice(self.n, columns, f);
        let x = match &self.factor {
            Factor::Cholesky(c) => c.solve(&f),
            Factor::Lu(lu) => lu.solve(&f).expect("factored as invertible"),
        };
        x.as_slice().to_vec()
    }
}

impl Equations {
    pub fn mode(&self, name: &str) -> Option<&ModeEquations> {
        self.modes.iter().find(|m| m.name == name)
    }

    /// The mode with every element in the given modes, e.g. `[("22", "free"), ("flow", "forward")]`.
    pub fn mode_with(&self, elements: &[(&str, &str)]) -> Option<&ModeEquations> {
        self.modes.iter().find(|m| {
            elements
                .iter()
                .all(|(e, want)| m.element_mode(e) == Some(*want))
        })
    }

    pub fn parameter_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.value).collect()
    }

    /// The model-order index of each parameter of `mode`'s sensitivities (the columns
    /// of its sensitivity tape), for equations that passed [`Equations::check_consistency`].
    pub fn sensitivity_parameters(&self, mode: &ModeEquations) -> Vec<usize> {
        mode.sensitivities
            .iter()
            .map(|s| {
                self.parameters
                    .iter()
                    .position(|p| p.name == s.parameter)
                    .unwrap_or_default()
            })
            .collect()
    }
}

/// Equations whose parts do not fit together: IR read from elsewhere than the
/// derivation (JSON written by hand, or by another version), which a simulator built on
/// it would index out of bounds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("inconsistent equations: {0}")]
pub struct InconsistentEquations(pub String);

impl Equations {
    /// Checks that every size, index and name the simulators rely on agrees: tapes read
    /// and write only slots that exist and compute as many values as their consumers
    /// take, matrices are n × n, every mode has the same outputs, and sensitivities are
    /// for parameters that exist.
    pub fn check_consistency(&self) -> Result<(), InconsistentEquations> {
        let outputs: Vec<&str> = self.modes.first().map_or_else(Vec::new, |m| {
            m.outputs.iter().map(|o| o.name.as_str()).collect()
        });
        for (k, mode) in self.modes.iter().enumerate() {
            let fail =
                |what: String| InconsistentEquations(format!("mode {k} ({}): {what}", mode.name));
            self.check_mode(mode, &outputs).map_err(fail)?;
        }
        let over_time_and_parameters = 1 + self.parameters.len();
        for s in &self.scenario_inputs {
            s.tape.check(over_time_and_parameters, 1).map_err(|what| {
                InconsistentEquations(format!("scenario {} input {}: {what}", s.scenario, s.input))
            })?;
        }
        Ok(())
    }

    fn check_mode(&self, mode: &ModeEquations, outputs: &[&str]) -> Result<(), String> {
        let n = mode.states.len();
        let layout = Layout {
            states: n,
            inputs: self.inputs.len(),
            parameters: self.parameters.len(),
        };
        if mode.layout != layout {
            return Err(format!(
                "its layout is {:?} where its sizes give {layout:?}",
                mode.layout
            ));
        }
        if mode.rhs.len() != n {
            return Err(format!(
                "{} right-hand sides for {n} states",
                mode.rhs.len()
            ));
        }
        for (name, matrix) in [
            ("the mass matrix", &mode.mass_matrix),
            ("the Jacobian", &mode.jacobian),
            ("the mass Jacobian", &mode.mass_jacobian),
        ] {
            matrix.check_square(n).map_err(|e| format!("{name}: {e}"))?;
        }
        let names: Vec<&str> = mode.outputs.iter().map(|o| o.name.as_str()).collect();
        if names != outputs {
            return Err("its outputs are not those of the first mode".to_owned());
        }
        if !self.sensitivities_derived
            && (!mode.sensitivities.is_empty() || mode.tapes.sensitivity.outputs > 0)
        {
            return Err("sensitivities, in equations that say they were not derived".to_owned());
        }
        if let Some(s) = mode
            .sensitivities
            .iter()
            .find(|s| !self.parameters.iter().any(|p| p.name == s.parameter))
        {
            return Err(format!(
                "a sensitivity to `{}`, which is not a parameter",
                s.parameter
            ));
        }
        let tapes = &mode.tapes;
        let inputs = layout.len();
        for (name, tape, values) in [
            (
                "dynamics",
                &tapes.dynamics,
                mode.mass_matrix.entries.len() + n,
            ),
            (
                "outputs",
                &tapes.outputs,
                mode.outputs.len() + mode.guards.len(),
            ),
            (
                "jacobian",
                &tapes.jacobian,
                mode.jacobian.entries.len() + mode.mass_jacobian.entries.len(),
            ),
            (
                "sensitivity",
                &tapes.sensitivity,
                2 * n * mode.sensitivities.len(),
            ),
        ] {
            tape.check(inputs, values)
                .map_err(|e| format!("the {name} tape: {e}"))?;
        }
        if let Some(io) = &mode.io_jacobians {
            let (m, p) = (self.inputs.len(), mode.outputs.len());
            for (name, matrix, shape) in [
                ("df/du", &io.rhs_input, (n, m)),
                ("dg/dq", &io.output_state, (p, n)),
                ("dg/dq'", &io.output_rate, (p, n)),
                ("dg/du", &io.output_input, (p, m)),
            ] {
                matrix
                    .check_shape(shape)
                    .map_err(|e| format!("{name}: {e}"))?;
            }
            let values = io.matrices().iter().map(|x| x.entries.len()).sum();
            io.tape
                .check(inputs, values)
                .map_err(|e| format!("the input and output Jacobian tape: {e}"))?;
        }
        Ok(())
    }
}

impl SparseMatrix {
    fn check_square(&self, n: usize) -> Result<(), String> {
        self.check_shape((n, n))
    }

    fn check_shape(&self, (rows, columns): (usize, usize)) -> Result<(), String> {
        if (self.rows, self.columns) != (rows, columns) {
            return Err(format!(
                "{} × {} where the mode needs {rows} × {columns}",
                self.rows, self.columns
            ));
        }
        match self
            .entries
            .iter()
            .find(|e| e.row >= rows || e.column >= columns)
        {
            Some(e) => Err(format!("an entry at ({}, {}) outside it", e.row, e.column)),
            None => Ok(()),
        }
    }
}

impl Tape {
    /// Whether the tape reads `inputs` values and writes `outputs`, touching no slot
    /// beyond its own counts.
    fn check(&self, inputs: usize, outputs: usize) -> Result<(), String> {
        if (self.inputs, self.outputs) != (inputs, outputs) {
            return Err(format!(
                "it reads {} inputs and writes {} values where {inputs} and {outputs} are needed",
                self.inputs, self.outputs
            ));
        }
        // Each temporary is written by an instruction: more than there are instructions
        // is no tape the derivation makes, and would be a huge allocation.
        if self.temps > self.instructions.len() {
            return Err(format!(
                "{} temporaries for {} instructions",
                self.temps,
                self.instructions.len()
            ));
        }
        let exists = |slot: &Slot| match *slot {
            Slot::Input(i) => i < self.inputs,
            Slot::Constant(i) => i < self.constants.len(),
            Slot::Temp(i) => i < self.temps,
            Slot::Output(i) => i < self.outputs,
        };
        for (k, instruction) in self.instructions.iter().enumerate() {
            let reads: Vec<&Slot> = match &instruction.op {
                Op::Add(args) | Op::Mul(args) => args.iter().collect(),
                Op::Powi(base, _) => vec![base],
                Op::Powf(base, exponent) => vec![base, exponent],
                Op::Call(_, arg) | Op::Copy(arg) => vec![arg],
            };
            if let Op::Powi(_, n) = instruction.op
                && n.unsigned_abs() > i32::MAX as u64
            {
                return Err(format!("instruction {k} raises to the power {n}"));
            }
            let writable = matches!(instruction.target, Slot::Temp(_) | Slot::Output(_));
            if !writable || !exists(&instruction.target) || !reads.into_iter().all(exists) {
                return Err(format!(
                    "instruction {k} touches a slot that does not exist or cannot be written"
                ));
            }
        }
        Ok(())
    }
}
