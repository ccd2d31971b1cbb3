//! Co-simulation: a communication step with graphsim's integrator.

use super::{Failure, Instance, Outcome, Phase, StepOutcome};
use crate::sim::{EventKind, RunSetup, simulate};

impl Instance {
    /// One communication step with graphsim's integrator, events and switches inside it.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome<StepOutcome> {
        let early_return_allowed = self.expect_co_simulation("fmi3DoStep")?;
        self.expect_phase("fmi3DoStep", &[Phase::Step])?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Failure::error(format!(
                "the communication step size must be positive, not {h}"
            )));
        }
        if !t.is_finite() || (t - self.t).abs() > 1e-9 * self.t.abs().max(1.0) {
            return Err(Failure::error(format!(
                "the communication point {t} is not the FMU's time {}",
                self.t
            )));
        }
        let q = self.layout.gather(self.mode, &self.x);
        let inputs = super::inputs_over_time(&self.u, self.baked.as_ref());
        // A communication step reads its end and a switch's new side, which a run keeps
        // without a sample per step (and without reserving room for them each step).
        let settings = self.settings.without_step_samples();
        let setup =
            RunSetup::new(self.t, self.t + h, self.mode, q, &inputs).with_settings(settings);
        let trajectory = simulate(&mut *self.system, &setup)?;
        let first_switch = trajectory
            .events
            .iter()
            .find(|e| matches!(e.kind, EventKind::Switch { .. }) && e.t < self.t + h)
            .map(|e| e.t)
            .filter(|_| early_return_allowed);
        let end = match first_switch {
            Some(te) => trajectory
                .samples
                .iter()
                .rfind(|s| s.t == te)
                .unwrap_or(trajectory.last()),
            None => trajectory.last(),
        };
        let (mode, end_t, outputs) = (end.mode, end.t, end.outputs);
        for (j, k) in self.layout.state_outputs.iter().enumerate() {
            if let Some(k) = k {
                self.x[j] = outputs[*k];
            }
        }
        self.mode = mode;
        self.t = if first_switch.is_some() { end_t } else { t + h };
        self.switches.advanced();
        self.point = None;
        Ok(StepOutcome {
            early_return: first_switch.is_some(),
            last_time: self.t,
        })
    }
}
