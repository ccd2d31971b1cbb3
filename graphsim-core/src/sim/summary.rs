//! What a sweep keeps of each run: how it ended, its switches, its work, the outputs at
//! the end. The CLI's `graphsim sweep` and the Python package's `graphsim.sweep` both
//! report it, so a study gives the same summary from either.

use super::{EventKind, HybridSystem, Trajectory};

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RunSummary {
    pub t_final: f64,
    pub final_mode: String,
    /// Every output at the end of the run, in the system's output order.
    pub outputs: Vec<f64>,
    /// Each switch's element and time, in order.
    pub switches: Vec<(String, f64)>,
    pub steps: u64,
}

impl RunSummary {
    /// The summary of `trajectory`, a run of `system`.
    pub fn of(system: &dyn HybridSystem, trajectory: &Trajectory) -> RunSummary {
        let last = trajectory.last();
        let switches = trajectory
            .events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Switch { element, .. } => Some((element.clone(), e.t)),
                EventKind::Stop => None,
            })
            .collect();
        RunSummary {
            t_final: last.t,
            final_mode: system.modes()[last.mode].name.clone(),
            outputs: last.outputs.to_vec(),
            switches,
            steps: trajectory.accepted_steps,
        }
    }

    /// The switches as the sweep's CSV writes them: `element@time` separated by spaces.
    pub fn switch_times(&self) -> String {
        let times: Vec<String> = self
            .switches
            .iter()
            .map(|(element, t)| format!("{element}@{t:?}"))
            .collect();
        times.join(" ")
    }
}
