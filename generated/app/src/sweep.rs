//! A sweep: one scenario run once per row of parameter values, in parallel on a pool of
//! its own (the generated simulators need no symbolica, and a pool of our own is not the
//! global one symbolica narrows), each row's summary the same whichever front end asks.

use crate::code::SystemSource;
use graphsim_core::sim::{HybridSystem, Overrides, RunSummary, Settings, Simulation, Trajectory};
use graphsim_core::{Limits, Model};
use rayon::prelude::*;
use std::time::Instant;

/// One row's parameters: names and values.
pub type Row = Vec<(String, f64)>;

/// What a sweep is asked for.
#[derive(Debug, Clone)]
pub struct SweepPlan<'a> {
    pub scenario: &'a str,
    /// What every run changes of the scenario (settings, inputs, fixed parameters); a
    /// row's parameters come after it.
    pub base: &'a Overrides,
    pub rows: &'a [Row],
    pub threads: usize,
    /// Keep every run's samples per step, for a caller that writes its trajectory.
    pub keep_steps: bool,
    /// What bounds each run.
    pub limits: &'a Limits,
}

/// One run's result.
#[derive(Debug)]
pub struct SweepRun {
    /// Its summary, or why it failed.
    pub summary: Result<RunSummary, String>,
    /// The pool thread that ran it.
    pub worker: Option<usize>,
    pub seconds: f64,
}

/// Why a sweep could not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SweepError {
    #[error("cannot start {threads} threads: {message}")]
    Pool { threads: usize, message: String },
}

/// The threads a sweep runs on: `asked`, else every core; at least one, within the
/// `threads` limit (the error says which, in `flag`'s words).
pub fn threads(asked: Option<usize>, flag: &str, limits: &Limits) -> Result<usize, String> {
    let threads =
        asked.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        return Err(format!("{flag} must be at least 1"));
    }
    limits
        .check("threads", flag, threads as u64)
        .map_err(|e| e.to_string())?;
    Ok(threads)
}

/// Every combination of the axes' values, the last axis varying fastest.
pub fn combinations(axes: &[(String, Vec<f64>)]) -> Vec<Row> {
    let mut all = vec![Vec::new()];
    for (name, values) in axes {
        all = all
            .into_iter()
            .flat_map(|prefix: Row| {
                values.iter().map(move |v| {
                    let mut next = prefix.clone();
                    next.push((name.clone(), *v));
                    next
                })
            })
            .collect();
    }
    all
}

/// Runs every row; `finished` is called as each run ends (on its pool thread) with the
/// row's index, the system and its trajectory.
pub fn sweep(
    model: &Model,
    source: &SystemSource,
    plan: &SweepPlan<'_>,
    finished: &(dyn Fn(usize, &dyn HybridSystem, &Trajectory) + Sync),
) -> Result<Vec<SweepRun>, SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(plan.threads)
        .thread_name(|i| format!("graphsim-sweep-{i}"))
        .build()
        .map_err(|e| SweepError::Pool {
            threads: plan.threads,
            message: e.to_string(),
        })?;
    let adjust = |settings: Settings| {
        if plan.keep_steps {
            settings
        } else {
            // The summary reads the run's end and its switches alone.
            settings.without_step_samples()
        }
    };
    Ok(pool.install(|| {
        plan.rows
            .par_iter()
            .enumerate()
            .map_init(
                || Simulation::new(source.make(), model.clone()).within(*plan.limits),
                |simulation, (k, row)| {
                    let started = Instant::now();
                    let mut overrides = plan.base.clone();
                    overrides.parameters.extend(row.iter().cloned());
                    let outcome = simulation.trajectory_with(plan.scenario, &overrides, adjust);
                    let summary = outcome.map(|trajectory| {
                        finished(k, simulation.system().as_ref(), &trajectory);
                        RunSummary::of(simulation.system().as_ref(), &trajectory)
                    });
                    SweepRun {
                        summary: summary.map_err(|e| e.to_string()),
                        worker: rayon::current_thread_index(),
                        seconds: started.elapsed().as_secs_f64(),
                    }
                },
            )
            .collect()
    }))
}
