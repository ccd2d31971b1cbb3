//! Directional and adjoint derivatives.

use super::values::expect_count;
use super::{Failure, Instance, Outcome, Point};
use crate::fmi::layout::{Layout, Role};

impl Instance {
    /// ∂(unknowns)/∂(knowns) · seed.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Outcome {
        expect_count(knowns.len(), seed.len())?;
        expect_count(unknowns.len(), sensitivity.len())?;
        let jacobian = self.jacobian(unknowns, knowns)?;
        for (i, s) in sensitivity.iter_mut().enumerate() {
            *s = (0..knowns.len())
                .map(|j| jacobian[i * knowns.len() + j] * seed[j])
                .sum();
        }
        Ok(())
    }

    /// seedᵀ · ∂(unknowns)/∂(knowns).
    pub fn adjoint_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Outcome {
        expect_count(unknowns.len(), seed.len())?;
        expect_count(knowns.len(), sensitivity.len())?;
        let jacobian = self.jacobian(unknowns, knowns)?;
        for (j, s) in sensitivity.iter_mut().enumerate() {
            *s = (0..unknowns.len())
                .map(|i| seed[i] * jacobian[i * knowns.len() + j])
                .sum();
        }
        Ok(())
    }

    /// The Jacobian block, row-major. ∂ẋ/∂x of the mode's own states is exact, from the
    /// symbolic Jacobians: M⁻¹(∂f/∂q − ∂(M q̇)/∂q). The rest (through the inputs and the
    /// outputs, and the rows of states the mode holds) are central differences of the
    /// generated functions.
    fn jacobian(&mut self, unknowns: &[u32], knowns: &[u32]) -> Outcome<Vec<f64>> {
        let rows: Vec<Role> = unknowns
            .iter()
            .map(|&vr| self.role(vr))
            .collect::<Outcome<_>>()?;
        let columns: Vec<Role> = knowns
            .iter()
            .map(|&vr| self.role(vr))
            .collect::<Outcome<_>>()?;
        for (&vr, role) in unknowns.iter().zip(&rows) {
            if !matches!(role, Role::Derivative(_) | Role::Output(_) | Role::State(_)) {
                return Err(Failure::error(format!(
                    "value reference {vr} ({}) is not an unknown: a derivative or an output",
                    self.layout.name(*role, &*self.system)
                )));
            }
        }
        for (&vr, role) in knowns.iter().zip(&columns) {
            let free_input = matches!(role, Role::Input(_)) && self.baked.is_none();
            if !(matches!(role, Role::State(_)) || free_input) {
                return Err(Failure::error(format!(
                    "value reference {vr} ({}) is not a known: a continuous state or an input",
                    self.layout.name(*role, &*self.system)
                )));
            }
        }
        let exact = self.state_jacobian()?;
        let mut block = vec![0.0; rows.len() * columns.len()];
        for (c, column) in columns.iter().enumerate() {
            let differences = self.difference_column(*column)?;
            for (r, row) in rows.iter().enumerate() {
                block[r * columns.len() + c] = match (row, column, &exact) {
                    (Role::Derivative(i), Role::State(j), Some(exact)) => exact
                        .entry(*i, *j)
                        .unwrap_or_else(|| differences.row(*row, &self.layout)),
                    _ => differences.row(*row, &self.layout),
                };
            }
        }
        Ok(block)
    }

    /// ∂q̇/∂q of the current mode from the symbolic Jacobians, where the system has them.
    fn state_jacobian(&mut self) -> Outcome<Option<ModeJacobian>> {
        let mode = self.mode;
        let info = self.system.modes()[mode].clone();
        let n = info.states.len();
        crate::Limits::current().check(
            "dense_states",
            "the states whose Jacobian an FMU forms densely (in the current mode)",
            n as u64,
        )?;
        let u = self.inputs_at(self.t);
        let q: Vec<f64> = self.layout.mode_states[mode]
            .iter()
            .map(|&j| self.x[j])
            .collect();
        let derivatives = self.evaluated()?.derivatives.clone();
        let qdot: Vec<f64> = self.layout.mode_states[mode]
            .iter()
            .map(|&j| derivatives[j])
            .collect();
        let t = self.t;
        let Some(implicit) = self.system.implicit() else {
            return Ok(None);
        };
        let (mut m, mut f) = (vec![0.0; info.mass.len()], vec![0.0; n]);
        implicit.mass_and_rhs(mode, t, &q, &u, &mut m, &mut f)?;
        let (mut df, mut dmv) = (
            vec![0.0; info.jacobian.len()],
            vec![0.0; info.mass_jacobian.len()],
        );
        implicit.jacobians(mode, t, &q, &qdot, &u, &mut df, &mut dmv)?;
        let mass = nalgebra::DMatrix::from_row_slice(n, n, &info.mass.dense(&m));
        let a = nalgebra::DMatrix::from_row_slice(n, n, &info.jacobian.dense(&df))
            - nalgebra::DMatrix::from_row_slice(n, n, &info.mass_jacobian.dense(&dmv));
        let Some(j) = mass.lu().solve(&a) else {
            return Err(Failure::error(format!(
                "the mass matrix of mode {} is singular at t = {t}",
                info.name
            )));
        };
        Ok(Some(ModeJacobian {
            states: self.layout.mode_states[mode].clone(),
            values: j,
        }))
    }

    /// Central differences of every derivative and output along one known.
    fn difference_column(&mut self, known: Role) -> Outcome<Differences> {
        let (x, u) = (self.x.clone(), self.inputs_at(self.t));
        let value = match known {
            Role::State(j) => x[j],
            Role::Input(k) => u[k],
            _ => 0.0,
        };
        let h = f64::EPSILON.cbrt() * value.abs().max(1.0);
        let mut at = |sign: f64| -> Outcome<Point> {
            let (mut x, mut u) = (x.clone(), u.clone());
            match known {
                Role::State(j) => x[j] += sign * h,
                Role::Input(k) => u[k] += sign * h,
                _ => {}
            }
            self.evaluate(self.mode, self.t, &x, &u)
        };
        let (ahead, behind) = (at(1.0)?, at(-1.0)?);
        let slope = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        Ok(Differences {
            derivatives: slope(&ahead.derivatives, &behind.derivatives),
            outputs: slope(&ahead.outputs, &behind.outputs),
        })
    }
}

/// ∂q̇/∂q of one mode, over its own states.
struct ModeJacobian {
    states: Vec<usize>,
    values: nalgebra::DMatrix<f64>,
}

impl ModeJacobian {
    /// ∂ẋᵢ/∂xⱼ for two continuous states the mode has.
    fn entry(&self, i: usize, j: usize) -> Option<f64> {
        let r = self.states.iter().position(|&s| s == i)?;
        let c = self.states.iter().position(|&s| s == j)?;
        Some(self.values[(r, c)])
    }
}

/// One column of differences: of every derivative and of every output.
struct Differences {
    derivatives: Vec<f64>,
    outputs: Vec<f64>,
}

impl Differences {
    fn row(&self, unknown: Role, layout: &Layout) -> f64 {
        match unknown {
            Role::Derivative(i) => self.derivatives[i],
            Role::Output(k) => self.outputs[k],
            Role::State(j) => layout.state_outputs[j].map_or(0.0, |k| self.outputs[k]),
            _ => 0.0,
        }
    }
}
