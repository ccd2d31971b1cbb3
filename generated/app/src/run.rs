//! A scenario's run, its sensitivities, and what is read off a run (the power balance).

use crate::code::SystemSource;
use graphsim_core::equations::{POWER_IN, POWER_LOST, STORED_ENERGY};
use graphsim_core::sim::{
    HybridSystem, Overrides, Plan, RunError, Sample, SensitivityError, SensitivitySystem, SimError,
    Trajectory,
};
use graphsim_core::{Limits, Model};

/// A scenario ready to run: a fresh system with the overrides' parameters, and the
/// scenario's plan with the rest of them.
pub struct Prepared {
    pub system: Box<dyn HybridSystem + Send>,
    pub plan: Plan,
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared")
            .field("plan", &self.plan)
            .finish_non_exhaustive()
    }
}

/// The plan of `scenario` on a fresh system of `source`, `overrides` applied (each name
/// and value checked), the run bounded by `limits`.
pub fn prepare(
    model: &Model,
    source: &SystemSource,
    scenario: &str,
    overrides: &Overrides,
    limits: &Limits,
) -> Result<Prepared, RunError> {
    let mut system = source.make();
    let plan = overrides.plan(model, scenario, system.as_mut(), limits)?;
    Ok(Prepared { system, plan })
}

impl Prepared {
    /// The run of the plan, `repeat` times (at least once, for timing); the last run's
    /// trajectory.
    pub fn run(&mut self, repeat: u64) -> Result<Trajectory, SimError> {
        // As `dyn HybridSystem`, the type every other run is compiled for.
        let stepped: &mut dyn HybridSystem = self.system.as_mut();
        let mut result = self.plan.simulate(stepped);
        for _ in 1..repeat {
            result = self.plan.simulate(stepped);
        }
        result
    }
}

/// Why a sensitivity run did not happen or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityFailure {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
}

/// A sensitivity run: the system with ∂state/∂parameter for `parameters` integrated
/// along, and its trajectory.
pub fn sensitivity(
    model: &Model,
    source: &SystemSource,
    scenario: &str,
    parameters: &[String],
    overrides: &Overrides,
    limits: &Limits,
) -> Result<(SensitivitySystem, Trajectory), SensitivityFailure> {
    let Prepared { system, mut plan } = prepare(model, source, scenario, overrides, limits)?;
    let names: Vec<&str> = parameters.iter().map(String::as_str).collect();
    let mut system = SensitivitySystem::new(system, &names, limits)?;
    plan.state = system.initial_state(&plan.state);
    let trajectory = plan.simulate(&mut system).map_err(RunError::from)?;
    Ok((system, trajectory))
}

/// max_t |E(t) − E(0) − ∫₀ᵗ (P_in − P_lost)| / ∫(|P_in| + |P_lost|), by the trapezoid rule
/// over the samples (the grid when there is one); `None` for a model without the
/// power-balance outputs.
pub fn power_balance(system: &dyn HybridSystem, trajectory: &Trajectory) -> Option<f64> {
    let names = system.output_names();
    let index = |n: &str| names.iter().position(|x| x == n);
    let (e, pin, plost) = (index(STORED_ENERGY)?, index(POWER_IN)?, index(POWER_LOST)?);
    let rows = trajectory.rows();
    let net = |r: Sample<'_>| r.outputs[pin] - r.outputs[plost];
    let gross = |r: Sample<'_>| r.outputs[pin].abs() + r.outputs[plost].abs();
    let start = rows.first()?.outputs[e];
    let (mut integral, mut flowed, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in rows.iter().zip(rows.iter().skip(1)) {
        let dt = b.t - a.t;
        integral += 0.5 * (net(a) + net(b)) * dt;
        flowed += 0.5 * (gross(a) + gross(b)) * dt;
        let residual = b.outputs[e] - start - integral;
        worst = worst.max(residual.abs());
    }
    Some(if flowed > 0.0 { worst / flowed } else { worst })
}
