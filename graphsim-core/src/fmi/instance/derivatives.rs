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
    /// them: ∂q̇/∂q = M⁻¹(∂f/∂q − ∂(M q̇)/∂q), and with the input and output Jacobians
    /// ∂q̇/∂u = M⁻¹ ∂f/∂u, dy/dq = ∂g/∂q + ∂g/∂q̇ ∂q̇/∂q, dy/du = ∂g/∂u + ∂g/∂q̇ ∂q̇/∂u.
    fn linearization(&mut self) -> Outcome<Option<Linearization>> {
        let mode = self.mode;
        let info = self.system.modes()[mode].clone();
        let (n, m, p) = (
            info.states.len(),
            self.u.len(),
            self.system.output_names().len(),
        );
        crate::Limits::current().check(
            "dense_states",
            "the states whose Jacobian an FMU forms densely (in the current mode)",
            n as u64,
        )?;
        let (t, u) = (self.t, self.inputs_at(self.t));
        let states = self.layout.mode_states[mode].clone();
        let q = self.layout.gather(mode, &self.x);
        let derivatives = self.evaluated()?.derivatives.clone();
        let qdot = self.layout.gather(mode, &derivatives);
        let Some(implicit) = self.system.implicit() else {
            return Ok(None);
        };
        let (mut mass, mut f) = (vec![0.0; info.mass.len()], vec![0.0; n]);
        implicit.mass_and_rhs(mode, t, &q, &u, &mut mass, &mut f)?;
        let (mut df, mut dmv) = (
            vec![0.0; info.jacobian.len()],
            vec![0.0; info.mass_jacobian.len()],
        );
        implicit.jacobians(mode, t, &q, &qdot, &u, &mut df, &mut dmv)?;
        let dense = |pattern: &crate::sim::Pattern, values: &[f64]| {
            DMatrix::from_row_slice(pattern.rows, pattern.columns, &pattern.dense(values))
        };
        let lu = dense(&info.mass, &mass).lu();
        let singular = || {
            Failure::error(format!(
                "the mass matrix of mode {} is singular at t = {t}",
                info.name
            ))
        };
        let a = dense(&info.jacobian, &df) - dense(&info.mass_jacobian, &dmv);
        let a_q = lu.solve(&a).ok_or_else(singular)?;
        let mut exact = Linearization {
            states,
            a_q,
            io: None,
        };
        if let Some(io) = self.system.io_jacobians() {
            let mut values = vec![0.0; info.io.iter().map(|x| x.len()).sum()];
            io.io_jacobians(mode, t, &q, &qdot, &u, &mut values)?;
            let mut blocks = Vec::with_capacity(4);
            let mut at = 0;
            for pattern in &info.io {
                let shape = [pattern.rows, pattern.columns];
                let expected = [[n, m], [p, n], [p, n], [p, m]][blocks.len()];
                if shape != expected {
                    return Err(Failure::error(format!(
                        "mode {}: an input or output Jacobian is {shape:?} where {expected:?} is needed",
                        info.name
                    )));
                }
                blocks.push(dense(pattern, &values[at..at + pattern.len()]));
                at += pattern.len();
            }
            let a_u = lu.solve(&blocks[0]).ok_or_else(singular)?;
            let y_q = &blocks[1] + &blocks[2] * &exact.a_q;
            let y_u = &blocks[3] + &blocks[2] * &a_u;
            exact.io = Some([a_u, y_q, y_u]);
        }
        Ok(Some(exact))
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
