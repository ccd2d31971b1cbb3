//! ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999), a linearly implicit Rosenbrock-W
//! method of order 2, L-stable, for stiff models, through the system's mass matrix and
//! Jacobians.

use super::{Problem, Stepper};
use crate::sim::{HybridSystem, Pattern, SystemError};
use nalgebra::{DMatrix, DVector};

/// ROS2's step for M q' = f: W = M − γ h J with J = ∂f/∂q − ∂(M q̇)/∂q,
/// W k1 = f(y), W k2 = f(y + h k1) − 2 M k1, y' = y + h (3 k1 + k2)/2, error
/// h (k1 + k2)/2, γ = 1 + 1/√2.
pub(super) struct Ros2 {
    /// q̇ at the step's start (the Jacobian of M q̇ is taken there).
    start: Vec<f64>,
    stage: Vec<f64>,
    y_new: Vec<f64>,
    error: Vec<f64>,
    /// The mode whose patterns are below.
    patterns_of: Option<usize>,
    patterns: [Pattern; 3],
    /// M's and the Jacobians' entry values, and f.
    m: Vec<f64>,
    df: Vec<f64>,
    dmv: Vec<f64>,
    f: Vec<f64>,
    /// M, ∂f/∂q and ∂(M v)/∂q dense: the dense solve stays until a sparse one replaces it.
    mass: DMatrix<f64>,
    jacobian: DMatrix<f64>,
    mass_jacobian: DMatrix<f64>,
}

const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

impl Ros2 {
    pub(super) fn new(n: usize) -> Ros2 {
        let empty = || Pattern::new(0, 0, Vec::new());
        Ros2 {
            start: vec![0.0; n],
            stage: vec![0.0; n],
            y_new: vec![0.0; n],
            error: vec![0.0; n],
            patterns_of: None,
            patterns: [empty(), empty(), empty()],
            m: Vec::new(),
            df: Vec::new(),
            dmv: Vec::new(),
            f: vec![0.0; n],
            mass: DMatrix::zeros(n, n),
            jacobian: DMatrix::zeros(n, n),
            mass_jacobian: DMatrix::zeros(n, n),
        }
    }

    /// The mode's patterns, taken once per mode entered.
    fn patterns_for(&mut self, system: &dyn HybridSystem, mode: usize) {
        if self.patterns_of == Some(mode) {
            return;
        }
        let info = &system.modes()[mode];
        self.patterns = [
            info.mass.clone(),
            info.jacobian.clone(),
            info.mass_jacobian.clone(),
        ];
        self.m.resize(self.patterns[0].len(), 0.0);
        self.df.resize(self.patterns[1].len(), 0.0);
        self.dmv.resize(self.patterns[2].len(), 0.0);
        self.patterns_of = Some(mode);
    }

    /// M and f at (t, y) into `self.m` and `self.f`.
    fn mass_and_rhs(
        &mut self,
        problem: &mut Problem<'_, '_>,
        mode: usize,
        t: f64,
        y: &[f64],
    ) -> Result<(), SystemError> {
        (problem.inputs)(t, &mut problem.u);
        let implicit = problem
            .system
            .implicit()
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))?;
        implicit.mass_and_rhs(mode, t, y, &problem.u, &mut self.m, &mut self.f)
    }
}

/// Spreads a pattern's values over a dense matrix.
fn scatter(pattern: &Pattern, values: &[f64], dense: &mut DMatrix<f64>) {
    dense.fill(0.0);
    for (&(r, c), v) in pattern.entries.iter().zip(values) {
        dense[(r, c)] = *v;
    }
}

impl Stepper for Ros2 {
    fn evaluations(&self) -> u64 {
        // Counted as one, as the two-stage stand-in it replaced counted it.
        1
    }

    fn error_exponent(&self) -> f64 {
        0.5
    }

    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.start,
            &mut self.stage,
            &mut self.y_new,
            &mut self.error,
            &mut self.f,
        ] {
            v.resize(n, 0.0);
        }
        if self.mass.nrows() != n {
            self.mass = DMatrix::zeros(n, n);
            self.jacobian = DMatrix::zeros(n, n);
            self.mass_jacobian = DMatrix::zeros(n, n);
        }
        self.patterns_of = None;
    }

    fn start_rate(&self) -> &[f64] {
        &self.start
    }

    fn start_rate_mut(&mut self) -> &mut [f64] {
        &mut self.start
    }

    fn step(
        &mut self,
        problem: &mut Problem<'_, '_>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError> {
        let n = y.len();
        if n == 0 {
            // A mode without states (every storage element held): nothing moves, and a
            // 0 × 0 factorization is no factorization at all.
            return Ok(());
        }
        self.patterns_for(problem.system, mode);
        self.mass_and_rhs(problem, mode, t, y)?;
        let implicit = problem
            .system
            .implicit()
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))?;
        implicit.jacobians(
            mode,
            t,
            y,
            &self.start,
            &problem.u,
            &mut self.df,
            &mut self.dmv,
        )?;
        scatter(&self.patterns[0], &self.m, &mut self.mass);
        scatter(&self.patterns[1], &self.df, &mut self.jacobian);
        scatter(&self.patterns[2], &self.dmv, &mut self.mass_jacobian);
        let j = &self.jacobian - &self.mass_jacobian;
        let lu = (&self.mass - &j * (GAMMA * h)).full_piv_lu();
        if !lu.is_invertible() {
            return Err(SystemError::SingularMass);
        }
        let k1 = lu
            .solve(&DVector::from_column_slice(&self.f))
            .ok_or(SystemError::SingularMass)?;
        for i in 0..n {
            self.stage[i] = y[i] + h * k1[i];
        }
        let stage = std::mem::take(&mut self.stage);
        let second = self.mass_and_rhs(problem, mode, t + h, &stage);
        self.stage = stage;
        second?;
        let rhs2 = DVector::from_column_slice(&self.f) - &self.mass * &k1 * 2.0;
        let k2 = lu.solve(&rhs2).ok_or(SystemError::SingularMass)?;
        for i in 0..n {
            self.y_new[i] = y[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
            self.error[i] = 0.5 * h * (k1[i] + k2[i]);
        }
        Ok(())
    }

    fn y_new(&self) -> &[f64] {
        &self.y_new
    }

    fn error(&self) -> &[f64] {
        &self.error
    }

    fn end_rate(&self) -> Option<&[f64]> {
        None
    }

    fn supports(&self, system: &mut dyn HybridSystem) -> Result<(), SystemError> {
        system
            .implicit()
            .map(|_| ())
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))
    }
}
