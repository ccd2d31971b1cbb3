//! Directional and adjoint derivatives, from the symbolic Jacobians.

use super::values::expect_count;
use super::{Failure, Instance, Outcome, Point};
use crate::fmi::layout::Role;
use nalgebra::DMatrix;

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
        sensitivity.fill(0.0);
        self.jacobian_columns(unknowns, knowns, |c, column| {
            for (s, d) in sensitivity.iter_mut().zip(column) {
                *s += d * seed[c];
            }
        })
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
        self.jacobian_columns(unknowns, knowns, |c, column| {
            sensitivity[c] = seed.iter().zip(column).map(|(s, d)| s * d).sum();
        })
    }

    /// Each column of the Jacobian block (one known, every unknown) in turn, from the
    /// current mode's [`Linearization`]: memory for one column, however many knowns an
    /// importer lists. Only the rows of states the mode holds by a constraint (and every
    /// entry of a system without symbolic Jacobians) are central differences.
    fn jacobian_columns(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        mut each: impl FnMut(usize, &[f64]),
    ) -> Outcome {
        let rows = self.roles(unknowns, "an unknown: a derivative or an output", |r| {
            matches!(r, Role::Derivative(_) | Role::Output(_) | Role::State(_))
        })?;
        let free_inputs = self.baked.is_none();
        let columns = self.roles(knowns, "a known: a continuous state or an input", |r| {
            matches!(r, Role::State(_)) || (free_inputs && matches!(r, Role::Input(_)))
        })?;
        // A state that is an output is that output, as an unknown.
        let rows: Vec<Role> = rows
            .into_iter()
            .map(|row| match row {
                Role::State(j) => self.layout.state_outputs[j].map_or(row, Role::Output),
                _ => row,
            })
            .collect();
        let exact = self.linearization()?;
        let mut values = vec![0.0; rows.len()];
        for (c, &column) in columns.iter().enumerate() {
            let mut differences: Option<Differences> = None;
            for (value, &row) in values.iter_mut().zip(&rows) {
                *value = match exact.as_ref().and_then(|e| e.entry(row, column)) {
                    Some(value) => value,
                    None => {
                        if differences.is_none() {
                            differences = Some(self.difference_column(column)?);
                        }
                        differences.as_ref().map_or(0.0, |d| d.row(row, self))
                    }
                };
            }
            each(c, &values);
        }
        Ok(())
    }

    /// The roles of value references that must each be `what`.
    fn roles(
        &self,
        value_references: &[u32],
        what: &str,
        allowed: impl Fn(Role) -> bool,
    ) -> Outcome<Vec<Role>> {
        value_references
            .iter()
            .map(|&vr| {
                let role = self.role(vr)?;
                if allowed(role) {
                    Ok(role)
                } else {
                    Err(Failure::error(format!(
                        "value reference {vr} ({}) is not {what}",
                        self.layout.name(role, &*self.system)
                    )))
                }
            })
            .collect()
    }

    /// The current mode's linear model from the symbolic Jacobians, where the system has
    /// them ([`crate::sim::jacobians`]).
    fn linearization(&mut self) -> Outcome<Option<Linearization>> {
        let mode = self.mode;
        let (t, u) = (self.t, self.inputs_at(self.t));
        let q = self.layout.gather(mode, &self.x);
        // An importer gives an FMU no graphsim limits: the defaults bound it.
        let limits = crate::Limits::default();
        let exact = crate::sim::jacobians(&mut *self.system, mode, t, &q, &u, &limits)
            .map_err(|e| Failure::error(e.to_string()))?;
        Ok(exact.map(|j| Linearization {
            states: self.layout.mode_states[mode].clone(),
            a_q: j.a,
            io: j.io.map(|io| [io.b, io.c, io.d]),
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

/// One mode's linear model over its own states (`states`: where they are among the
/// FMU's): ∂q̇/∂q, and where the system has the input and output Jacobians ∂q̇/∂u, dy/dq
/// and dy/du.
struct Linearization {
    states: Vec<usize>,
    a_q: DMatrix<f64>,
    io: Option<[DMatrix<f64>; 3]>,
}

impl Linearization {
    /// One entry of the FMU's Jacobian, where the linear model gives it. The mode's
    /// rates and outputs do not read a state it holds, so that column is zero; the row of
    /// a held state is not the model's (`None`).
    fn entry(&self, unknown: Role, known: Role) -> Option<f64> {
        let local = |j: usize| self.states.iter().position(|&s| s == j);
        let row = match unknown {
            Role::Derivative(i) => Row::Rate(local(i)?),
            Role::Output(k) => Row::Output(k),
            _ => return None,
        };
        match (row, known) {
            (_, Role::State(j)) if local(j).is_none() => Some(0.0),
            (Row::Rate(r), Role::State(j)) => Some(self.a_q[(r, local(j)?)]),
            (Row::Rate(r), Role::Input(k)) => self.io.as_ref().map(|[a_u, ..]| a_u[(r, k)]),
            (Row::Output(o), Role::State(j)) => {
                let c = local(j)?;
                self.io.as_ref().map(|[_, y_q, _]| y_q[(o, c)])
            }
            (Row::Output(o), Role::Input(k)) => self.io.as_ref().map(|[.., y_u]| y_u[(o, k)]),
            _ => None,
        }
    }
}

#[derive(Clone, Copy)]
enum Row {
    Rate(usize),
    Output(usize),
}

/// One column of differences: of every derivative and of every output.
struct Differences {
    derivatives: Vec<f64>,
    outputs: Vec<f64>,
}

impl Differences {
    fn row(&self, unknown: Role, instance: &Instance) -> f64 {
        match unknown {
            Role::Derivative(i) => self.derivatives[i],
            Role::Output(k) => self.outputs[k],
            Role::State(j) => instance.layout.state_outputs[j].map_or(0.0, |k| self.outputs[k]),
            _ => 0.0,
        }
    }
}
