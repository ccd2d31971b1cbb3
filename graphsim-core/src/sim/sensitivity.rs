//! Forward parameter sensitivities of a hybrid system, integrated with its states.
//!
//! For `M(q, p) q̇ = f(q, u, t, p)` the sensitivity `s = ∂q/∂p` obeys
//! `M ṡ = (∂f/∂q − ∂(M v)/∂q) s + ∂f/∂p − ∂(M v)/∂p` with `v = q̇`: every derivative
//! there is derived symbolically and generated with the simulator. [`SensitivitySystem`]
//! wraps a system so that the ordinary runner integrates states and sensitivities
//! together, with the same steps, events and mode switches.
//!
//! At a switch at time τ, where the guard `g(t, q, p)` crosses zero, the state is carried
//! over by name, `q⁺ = h(q⁻)`, and the switch time itself moves with the parameter:
//! `dτ/dp = −(∂g/∂q s⁻ + ∂g/∂p) / (∂g/∂t + ∂g/∂q q̇⁻)`, and
//! `s⁺ = ∂h/∂q s⁻ + (∂h/∂q q̇⁻ − q̇⁺) dτ/dp`. The guard's directional derivatives there are
//! central differences of the system's own guard evaluation (the guard may read q̇, so
//! it is evaluated with q̇ solved from the mode's equations); this happens once per event.

use super::{HybridSystem, ModeInfo, SwitchPoint, SystemError};
use crate::equations::{MassFactor, StateVariable};

/// A hybrid system whose state is `[q, ∂q/∂p₁, ∂q/∂p₂, ...]` for chosen parameters.
pub struct SensitivitySystem {
    inner: Box<dyn HybridSystem>,
    /// Model-order indices of the chosen parameters.
    chosen: Vec<usize>,
    modes: Vec<ModeInfo>,
    output_names: Vec<String>,
    /// Every state of every mode, by name: the sensitivity outputs are over these.
    all_states: Vec<String>,
    /// Per mode, for each of `all_states`, its index among the mode's states (none for a
    /// state the mode holds fixed, whose sensitivity is 0 there).
    slots: Vec<Vec<Option<usize>>>,
    inner_outputs: usize,
    scratch: Vec<f64>,
}

impl std::fmt::Debug for SensitivitySystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SensitivitySystem")
            .field("chosen", &self.chosen)
            .field("all_states", &self.all_states)
            .finish_non_exhaustive()
    }
}

/// The name of ∂state/∂parameter in outputs and CSV headers.
pub fn sensitivity_name(state: &str, parameter: &str) -> String {
    format!("d({state})/d({parameter})")
}

impl SensitivitySystem {
    /// Wraps `inner` for the named parameters; its dense work per evaluation is bounded
    /// by `limits`.
    pub fn new(
        mut inner: Box<dyn HybridSystem>,
        parameters: &[&str],
        limits: &crate::Limits,
    ) -> Result<SensitivitySystem, SensitivityError> {
        let mut chosen = Vec::with_capacity(parameters.len());
        for name in parameters {
            let Some(i) = inner.parameter_names().iter().position(|p| p == name) else {
                return Err(SensitivityError::UnknownParameter {
                    name: (*name).to_owned(),
                    known: inner.parameter_names().to_vec(),
                });
            };
            if chosen.contains(&i) {
                return Err(SensitivityError::Repeated((*name).to_owned()));
            }
            chosen.push(i);
        }
        if inner.implicit().is_none() || inner.sensitivities().is_none() {
            return Err(SensitivityError::Unsupported);
        }
        super::system::check_dense(
            inner.modes(),
            "the states whose mass matrix and Jacobians the sensitivity equations take densely at every evaluation (in the largest mode)",
            limits,
        )?;
        let mut all_states: Vec<String> = Vec::new();
        for mode in inner.modes() {
            for s in &mode.states {
                if !all_states.contains(&s.name) {
                    all_states.push(s.name.clone());
                }
            }
        }
        // ∂state/∂parameter for each chosen parameter, then each state: the layout of the
        // sensitivity blocks in the state and in the outputs.
        let names = |states: &[&str]| -> Vec<String> {
            chosen
                .iter()
                .flat_map(|&p| {
                    let parameter = &inner.parameter_names()[p];
                    states.iter().map(move |s| sensitivity_name(s, parameter))
                })
                .collect()
        };
        let modes = inner
            .modes()
            .iter()
            .map(|m| {
                let mut states = m.states.clone();
                let own: Vec<&str> = m.states.iter().map(|s| s.name.as_str()).collect();
                for (k, name) in names(&own).into_iter().enumerate() {
                    let of = &m.states[k % m.states.len()];
                    states.push(StateVariable::new(&name, &of.edge, of.variable));
                }
                // No patterns: the wrapped system has no M or Jacobians of its own.
                ModeInfo::new(m.name.clone(), m.elements.clone(), states, m.guards.clone())
            })
            .collect();
        let slots = inner
            .modes()
            .iter()
            .map(|m| {
                all_states
                    .iter()
                    .map(|name| m.states.iter().position(|s| &s.name == name))
                    .collect()
            })
            .collect();
        let mut output_names = inner.output_names().to_vec();
        let every: Vec<&str> = all_states.iter().map(String::as_str).collect();
        output_names.extend(names(&every));
        Ok(SensitivitySystem {
            inner_outputs: inner.output_names().len(),
            inner,
            chosen,
            modes,
            output_names,
            all_states,
            slots,
            scratch: Vec::new(),
        })
    }

    pub fn inner(&self) -> &dyn HybridSystem {
        self.inner.as_ref()
    }

    /// Every state of every mode, by name, in the order of the sensitivity outputs.
    pub fn all_states(&self) -> &[String] {
        &self.all_states
    }

    /// The chosen parameters' names.
    pub fn chosen_parameters(&self) -> Vec<String> {
        self.chosen
            .iter()
            .map(|&p| self.inner.parameter_names()[p].clone())
            .collect()
    }

    /// The initial state for `mode` from the plain initial state: the initial values do
    /// not depend on the parameters, so every sensitivity starts at zero.
    pub fn initial_state(&self, q0: &[f64]) -> Vec<f64> {
        let mut y = q0.to_vec();
        y.resize(q0.len() * (1 + self.chosen.len()), 0.0);
        y
    }

    fn states_of(&self, mode: usize) -> usize {
        self.inner.modes()[mode].states.len()
    }

    /// q̇ of the plain system at a point.
    fn plain_rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        let mut qdot = vec![0.0; q.len()];
        self.inner.rate(mode, t, q, u, &mut qdot)?;
        Ok(qdot)
    }

    /// The value of guard `g` of `mode` at (t, q), with q̇ from the mode's equations.
    fn guard_value(
        &mut self,
        at: &SwitchPoint<'_>,
        t: f64,
        q: &[f64],
        u: &mut [f64],
    ) -> Result<f64, SystemError> {
        (at.inputs)(t, u);
        let qdot = self.plain_rate(at.from, t, q, u)?;
        let guards = self.inner.modes()[at.from].guards.len();
        self.scratch.resize(self.inner_outputs + guards, 0.0);
        let mut out = std::mem::take(&mut self.scratch);
        let evaluated = self.inner.outputs(at.from, t, q, &qdot, u, &mut out);
        let value = out[self.inner_outputs + at.guard];
        self.scratch = out;
        evaluated.map(|()| value)
    }
}

impl HybridSystem for SensitivitySystem {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }

    fn parameter_names(&self) -> &[String] {
        self.inner.parameter_names()
    }

    fn parameters(&self) -> &[f64] {
        self.inner.parameters()
    }

    fn set_parameters(&mut self, values: &[f64]) -> Result<(), SystemError> {
        self.inner.set_parameters(values)
    }

    fn output_names(&self) -> &[String] {
        &self.output_names
    }

    fn input_names(&self) -> &[String] {
        self.inner.input_names()
    }

    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        y: &[f64],
        u: &[f64],
        ydot: &mut [f64],
    ) -> Result<(), SystemError> {
        let n = self.states_of(mode);
        let np = self.inner.parameter_names().len();
        let q = &y[..n];
        let info = &self.inner.modes()[mode];
        let (mass_pattern, jacobian_pattern, mass_jacobian_pattern) = (
            info.mass.clone(),
            info.jacobian.clone(),
            info.mass_jacobian.clone(),
        );
        let implicit = self
            .inner
            .implicit()
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))?;
        let (mut m, mut f) = (vec![0.0; mass_pattern.len()], vec![0.0; n]);
        implicit.mass_and_rhs(mode, t, q, u, &mut m, &mut f)?;
        // M is factored once: q̇ first (the Jacobians and forcing are taken at it), then
        // every sensitivity block against the same factor.
        let mass = MassFactor::new(n, &mass_pattern.dense(&m))?;
        let qdot = mass.solve(&f);
        let mut df = vec![0.0; jacobian_pattern.len()];
        let mut dmv = vec![0.0; mass_jacobian_pattern.len()];
        implicit.jacobians(mode, t, q, &qdot, u, &mut df, &mut dmv)?;
        let mut forcing = vec![0.0; n * np];
        self.inner
            .sensitivities()
            .ok_or(SystemError::Unsupported("the sensitivity forcing"))?
            .parameter_derivatives(mode, t, q, &qdot, u, &mut forcing)?;
        let mut jacobians = jacobian_pattern.dense(&df);
        jacobians.extend(mass_jacobian_pattern.dense(&dmv));
        let (df_dq, dmv_dq) = jacobians.split_at(n * n);
        let mut rhs = vec![0.0; n * self.chosen.len()];
        for (k, &p) in self.chosen.iter().enumerate() {
            let s = &y[n * (1 + k)..n * (2 + k)];
            for i in 0..n {
                let mut acc = forcing[p * n + i];
                for j in 0..n {
                    acc += (df_dq[i * n + j] - dmv_dq[i * n + j]) * s[j];
                }
                rhs[k * n + i] = acc;
            }
        }
        ydot[..n].copy_from_slice(&qdot);
        ydot[n..n * (1 + self.chosen.len())].copy_from_slice(&mass.solve(&rhs));
        Ok(())
    }

    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        y: &[f64],
        ydot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        let n = self.states_of(mode);
        let guards = self.inner.modes()[mode].guards.len();
        let inner_outputs = self.inner_outputs;
        self.scratch.resize(inner_outputs + guards, 0.0);
        let mut plain = std::mem::take(&mut self.scratch);
        let evaluated = self
            .inner
            .outputs(mode, t, &y[..n], &ydot[..n], u, &mut plain);
        if let Err(e) = evaluated {
            self.scratch = plain;
            return Err(e);
        }
        out[..inner_outputs].copy_from_slice(&plain[..inner_outputs]);
        let total = self.all_states.len();
        for k in 0..self.chosen.len() {
            for (j, slot) in self.slots[mode].iter().enumerate() {
                out[inner_outputs + k * total + j] = slot.map_or(0.0, |i| y[n * (1 + k) + i]);
            }
        }
        let sensitivity_end = inner_outputs + total * self.chosen.len();
        out[sensitivity_end..sensitivity_end + guards].copy_from_slice(&plain[inner_outputs..]);
        self.scratch = plain;
        Ok(())
    }

    fn after_switch(&mut self, at: &SwitchPoint<'_>, state: &mut [f64]) -> Result<(), SystemError> {
        if !at.crossing {
            return Ok(());
        }
        let (n_before, n_after) = (self.states_of(at.from), self.states_of(at.to));
        let mut u = vec![0.0; self.inner.input_names().len()];
        (at.inputs)(at.t, &mut u);
        let q_before = &at.before[..n_before];
        let rate_before = self.plain_rate(at.from, at.t, q_before, &u)?;
        let rate_after = self.plain_rate(at.to, at.t, &state[..n_after], &u)?;
        // q̇⁻ in the new mode's state order; a state the old mode held fixed had rate 0.
        let before_states = &self.inner.modes()[at.from].states;
        let rate_before_mapped: Vec<f64> = self.inner.modes()[at.to]
            .states
            .iter()
            .map(|s| {
                before_states
                    .iter()
                    .position(|b| b.name == s.name)
                    .map_or(0.0, |i| rate_before[i])
            })
            .collect();

        // The guard's total rate along the motion, ∂g/∂t + ∂g/∂q q̇⁻.
        let along = |x: &[f64], d: &[f64], e: f64| -> Vec<f64> {
            x.iter().zip(d).map(|(a, b)| a + e * b).collect()
        };
        let dt = 1e-7 * at.t.abs().max(1.0);
        let ahead = self.guard_value(at, at.t + dt, &along(q_before, &rate_before, dt), &mut u)?;
        let behind =
            self.guard_value(at, at.t - dt, &along(q_before, &rate_before, -dt), &mut u)?;
        let guard_rate = (ahead - behind) / (2.0 * dt);
        if guard_rate == 0.0 || !guard_rate.is_finite() {
            return Err(SystemError::TangentGuard { t: at.t });
        }
        let nominal = self.inner.parameters().to_vec();
        for k in 0..self.chosen.len() {
            let p = self.chosen[k];
            let s_before = &at.before[n_before * (1 + k)..n_before * (2 + k)];
            let h = 1e-6
                * if nominal[p] == 0.0 {
                    1.0
                } else {
                    nominal[p].abs()
                };
            let mut shifted = nominal.clone();
            shifted[p] = nominal[p] + h;
            self.inner.set_parameters(&shifted)?;
            let up = self.guard_value(at, at.t, &along(q_before, s_before, h), &mut u);
            shifted[p] = nominal[p] - h;
            self.inner.set_parameters(&shifted)?;
            let down = self.guard_value(at, at.t, &along(q_before, s_before, -h), &mut u);
            self.inner.set_parameters(&nominal)?;
            let guard_sensitivity = (up? - down?) / (2.0 * h);
            let time_shift = -guard_sensitivity / guard_rate;

            for i in 0..n_after {
                state[n_after * (1 + k) + i] +=
                    (rate_before_mapped[i] - rate_after[i]) * time_shift;
            }
        }
        Ok(())
    }
}

/// Why a sensitivity system cannot be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SensitivityError {
    #[error("the model has no parameter `{name}`; it has {}", .known.join(", "))]
    UnknownParameter { name: String, known: Vec<String> },
    #[error("parameter `{0}` is listed twice")]
    Repeated(String),
    #[error(
        "the system does not provide the mass matrix, Jacobians and parameter derivatives the sensitivity equations need"
    )]
    Unsupported,
    #[error("{0}")]
    OverLimit(#[from] crate::OverLimit),
}
