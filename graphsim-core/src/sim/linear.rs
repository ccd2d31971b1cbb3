//! Exact linear models of one mode at an operating point, from the symbolic Jacobians:
//! `M δq̇ = (∂f/∂q − ∂(M q̇)/∂q) δq + ∂f/∂u δu` and `δy = ∂g/∂q δq + ∂g/∂q̇ δq̇ + ∂g/∂u δu`,
//! and their explicit form `δq̇ = A δq + B δu`, `δy = C δq + D δu`. The FMU's directional
//! derivatives and `graphsim linearize` both read them from here.

use super::{HybridSystem, Pattern, SystemError};
use nalgebra::{Complex, DMatrix};

/// Why a linear model could not be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinearError {
    #[error("the mass matrix of mode {mode} is singular at t = {t}")]
    SingularMass { mode: String, t: f64 },
    #[error(
        "mode {mode} has no symbolic input and output Jacobians (derive with Options::with_io_jacobians)"
    )]
    NoIoJacobians { mode: String },
    #[error("the system has no symbolic Jacobians of M and f")]
    NoJacobians,
    #[error("mode {mode}: an input or output Jacobian is {found:?} where {expected:?} is needed")]
    Shape {
        mode: String,
        found: [usize; 2],
        expected: [usize; 2],
    },
    #[error(
        "iω − A is singular at ω = {omega} rad/s in mode {mode}: A has an eigenvalue on the imaginary axis there"
    )]
    OnTheImaginaryAxis { mode: String, omega: f64 },
    #[error(transparent)]
    System(#[from] SystemError),
    #[error(transparent)]
    OverLimit(#[from] crate::OverLimit),
}

/// The blocks through the inputs and of the outputs: ∂f/∂u, and B, C, D of the explicit
/// form.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct IoBlocks {
    /// ∂f/∂u.
    pub b_implicit: DMatrix<f64>,
    /// M⁻¹ ∂f/∂u.
    pub b: DMatrix<f64>,
    /// ∂g/∂q + ∂g/∂q̇ A.
    pub c: DMatrix<f64>,
    /// ∂g/∂u + ∂g/∂q̇ B.
    pub d: DMatrix<f64>,
}

/// One mode's Jacobians at a point, over the mode's own states.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Jacobians {
    /// M (the `E` of `E ẋ = A x + B u`).
    pub mass: DMatrix<f64>,
    /// ∂f/∂q − ∂(M q̇)/∂q.
    pub a_implicit: DMatrix<f64>,
    /// M⁻¹ (∂f/∂q − ∂(M q̇)/∂q).
    pub a: DMatrix<f64>,
    /// q̇ at the point.
    pub rates: Vec<f64>,
    /// Present when the system has the input and output Jacobians.
    pub io: Option<IoBlocks>,
}

fn dense(pattern: &Pattern, values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(pattern.rows, pattern.columns, &pattern.dense(values))
}

/// The Jacobians of `mode` at `(t, q, u)`, their size bounded by `limits`; `None` for a
/// system without symbolic ones.
pub fn jacobians(
    system: &mut dyn HybridSystem,
    mode: usize,
    t: f64,
    q: &[f64],
    u: &[f64],
    limits: &crate::Limits,
) -> Result<Option<Jacobians>, LinearError> {
    let info = system.modes()[mode].clone();
    let (n, m, p) = (info.states.len(), u.len(), system.output_names().len());
    limits.check(
        "dense_states",
        "the states whose Jacobians a linear model (or an FMU's derivatives) forms densely, in its mode",
        n as u64,
    )?;
    let Some(implicit) = system.implicit() else {
        return Ok(None);
    };
    let (mut mass, mut f) = (vec![0.0; info.mass.len()], vec![0.0; n]);
    implicit.mass_and_rhs(mode, t, q, u, &mut mass, &mut f)?;
    let mass = dense(&info.mass, &mass);
    let lu = mass.clone().lu();
    let singular = || LinearError::SingularMass {
        mode: info.name.clone(),
        t,
    };
    let rates = lu
        .solve(&DMatrix::from_column_slice(n, 1, &f))
        .ok_or_else(singular)?;
    let rates: Vec<f64> = rates.iter().copied().collect();
    let (mut df, mut dmv) = (
        vec![0.0; info.jacobian.len()],
        vec![0.0; info.mass_jacobian.len()],
    );
    implicit.jacobians(mode, t, q, &rates, u, &mut df, &mut dmv)?;
    let a_implicit = dense(&info.jacobian, &df) - dense(&info.mass_jacobian, &dmv);
    let a = lu.solve(&a_implicit).ok_or_else(singular)?;
    let mut out = Jacobians {
        mass,
        a_implicit,
        a,
        rates,
        io: None,
    };
    if let Some(io) = system.io_jacobians() {
        let mut values = vec![0.0; info.io.iter().map(Pattern::len).sum()];
        io.io_jacobians(mode, t, q, &out.rates, u, &mut values)?;
        let mut blocks = Vec::with_capacity(4);
        let mut at = 0;
        for pattern in &info.io {
            let found = [pattern.rows, pattern.columns];
            let expected = [[n, m], [p, n], [p, n], [p, m]][blocks.len()];
            if found != expected {
                return Err(LinearError::Shape {
                    mode: info.name.clone(),
                    found,
                    expected,
                });
            }
            blocks.push(dense(pattern, &values[at..at + pattern.len()]));
            at += pattern.len();
        }
        let b = lu.solve(&blocks[0]).ok_or_else(singular)?;
        let c = &blocks[1] + &blocks[2] * &out.a;
        let d = &blocks[3] + &blocks[2] * &b;
        out.io = Some(IoBlocks {
            b_implicit: blocks.swap_remove(0),
            b,
            c,
            d,
        });
    }
    Ok(Some(out))
}

/// A mode's linear model at an operating point, with names.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct LinearModel {
    pub mode: String,
    pub t: f64,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    /// The operating point: the states, the inputs, and the outputs there.
    pub state: Vec<f64>,
    pub input_values: Vec<f64>,
    pub output_values: Vec<f64>,
    pub jacobians: Jacobians,
    pub io: IoBlocks,
}

/// An eigenvalue of A, with the natural frequency |λ| and the damping ratio −Re λ/|λ|
/// (meaningful for a complex pair; 1 or −1 for a real one, and NaN for λ = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvalue {
    pub value: Complex<f64>,
    pub natural_frequency: f64,
    pub damping_ratio: f64,
}

/// The named outputs at a point (`HybridSystem::outputs` writes the mode's guards after
/// them).
pub fn named_outputs(
    system: &mut dyn HybridSystem,
    mode: usize,
    t: f64,
    q: &[f64],
    qdot: &[f64],
    u: &[f64],
) -> Result<Vec<f64>, SystemError> {
    let named = system.output_names().len();
    let mut outputs = vec![0.0; named + system.modes()[mode].guards.len()];
    system.outputs(mode, t, q, qdot, u, &mut outputs)?;
    outputs.truncate(named);
    Ok(outputs)
}

/// The linear model of `mode` at `(t, q, u)`, its size bounded by `limits`; the system
/// must have the input and output Jacobians.
pub fn linearize(
    system: &mut dyn HybridSystem,
    mode: usize,
    t: f64,
    q: &[f64],
    u: &[f64],
    limits: &crate::Limits,
) -> Result<LinearModel, LinearError> {
    let info = system.modes()[mode].clone();
    let mut jacobians =
        jacobians(system, mode, t, q, u, limits)?.ok_or(LinearError::NoJacobians)?;
    let io = jacobians
        .io
        .take()
        .ok_or_else(|| LinearError::NoIoJacobians {
            mode: info.name.clone(),
        })?;
    let outputs = named_outputs(system, mode, t, q, &jacobians.rates, u)?;
    Ok(LinearModel {
        mode: info.name.clone(),
        t,
        states: info.states.iter().map(|s| s.name.clone()).collect(),
        inputs: system.input_names().to_vec(),
        outputs: system.output_names().to_vec(),
        state: q.to_vec(),
        input_values: u.to_vec(),
        output_values: outputs,
        jacobians,
        io,
    })
}

impl LinearModel {
    pub fn a(&self) -> &DMatrix<f64> {
        &self.jacobians.a
    }

    /// A's eigenvalues, slowest decay first (by real part, descending), each complex
    /// pair with the positive imaginary part first.
    pub fn eigenvalues(&self) -> Vec<Eigenvalue> {
        let mut values: Vec<Complex<f64>> = self
            .jacobians
            .a
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect();
        values.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
        values
            .into_iter()
            .map(|value| {
                let natural_frequency = value.norm();
                Eigenvalue {
                    value,
                    natural_frequency,
                    damping_ratio: -value.re / natural_frequency,
                }
            })
            .collect()
    }

    /// The frequency response from input `input` to output `output` at each angular
    /// frequency in `omegas` (rad/s): C (iωI − A)⁻¹ B + D, one complex linear solve per
    /// frequency.
    pub fn frequency_response(
        &self,
        input: usize,
        output: usize,
        omegas: &[f64],
    ) -> Result<Vec<Complex<f64>>, LinearError> {
        let n = self.states.len();
        let a = self.jacobians.a.map(|x| Complex::new(x, 0.0));
        let b = self.io.b.column(input).map(|x| Complex::new(x, 0.0));
        let c = self.io.c.row(output).map(|x| Complex::new(x, 0.0));
        let d = Complex::new(self.io.d[(output, input)], 0.0);
        omegas
            .iter()
            .map(|&omega| {
                let shifted = DMatrix::from_diagonal_element(n, n, Complex::new(0.0, omega)) - &a;
                let x = shifted
                    .lu()
                    .solve(&b)
                    .ok_or_else(|| LinearError::OnTheImaginaryAxis {
                        mode: self.mode.clone(),
                        omega,
                    })?;
                Ok((&c * x)[(0, 0)] + d)
            })
            .collect()
    }
}
