//! The fixed output grid: point k at t_start + k·step (no accumulated rounding), the
//! last one on t_end within rounding, each sampled on the dense output of the step it
//! falls in.

use super::SimError;
use super::integrator::{Integrator, RunSetup, failure};

/// Where the grid stands: the next point to sample.
pub(super) struct OutputGrid {
    step: Option<f64>,
    index: u64,
    t_start: f64,
    t_end: f64,
    /// Rounding allowed at the ends.
    slack: f64,
}

impl OutputGrid {
    pub(super) fn new(setup: &RunSetup<'_>) -> OutputGrid {
        OutputGrid {
            step: setup.settings.output_step,
            index: 0,
            t_start: setup.t_start,
            t_end: setup.t_end,
            slack: 1e-9 * (setup.t_end - setup.t_start),
        }
    }

    /// The next grid point at or before `until` (within rounding), taken.
    pub(super) fn next_until(&mut self, until: f64) -> Option<f64> {
        let step = self.step?;
        let nominal = self.t_start + self.index as f64 * step;
        let g = nominal.min(self.t_end.max(self.t_start));
        if nominal > self.t_end + self.slack || g > until + self.slack {
            return None;
        }
        self.index += 1;
        Some(g.min(until))
    }

    /// The points the whole grid has (none without one).
    pub(super) fn points(&self) -> u64 {
        self.step.map_or(0, |step| {
            let points = ((self.t_end - self.t_start) / step).floor() + 1.0;
            if points.is_finite() && points < u64::MAX as f64 {
                points as u64
            } else {
                u64::MAX
            }
        })
    }

    pub(super) fn is_on(&self) -> bool {
        self.step.is_some()
    }
}

impl Integrator<'_, '_> {
    /// Grid points inside the accepted step (t, t + h) up to `until`, from its dense
    /// output with the exact rate at each.
    pub(super) fn sample_grid_in_step(
        &mut self,
        t: f64,
        h: f64,
        mode: usize,
        until: f64,
    ) -> Result<(), SimError> {
        if !self.grid.is_on() {
            return Ok(());
        }
        let mut grid_out = std::mem::take(&mut self.grid_out);
        grid_out.resize(self.out.len(), 0.0);
        let outputs_read_rate = self.modes()[mode].outputs_read_rate;
        if !outputs_read_rate {
            self.scratch_rate.fill(0.0);
        }
        while let Some(g) = self.grid.next_until(until) {
            self.dense_state(h, (g - t) / h);
            let problem = &mut self.problem;
            let rated = if outputs_read_rate {
                self.trajectory.rate_evaluations += 1;
                problem.rate(mode, g, &self.scratch, &mut self.scratch_rate)
            } else {
                Ok(())
            };
            if let Err(e) = rated.and_then(|()| {
                problem.outputs(mode, g, &self.scratch, &self.scratch_rate, &mut grid_out)
            }) {
                self.grid_out = grid_out;
                return Err(failure(self.modes(), e, g, mode, &self.scratch));
            }
            self.trajectory.grid.push(g, mode, &grid_out[..self.n_out]);
        }
        self.grid_out = grid_out;
        Ok(())
    }
}
