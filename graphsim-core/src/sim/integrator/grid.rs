//! The fixed output grid: point k at t_start + k·step (no accumulated rounding), the
//! last one on t_end within rounding, each sampled on the dense output of the step it
//! falls in.

use super::{Integrator, RunSetup, failure};
use crate::sim::method::{StepEnds, Stepper};
use crate::sim::{HybridSystem, SimError};

/// Where the grid stands: the next point to sample.
pub(super) struct OutputGrid {
    step: Option<f64>,
    index: u64,
    t_start: f64,
    t_end: f64,
    /// Rounding allowed at the ends.
    slack: f64,
    /// Point `index`'s time (infinity past the last point, or without a grid): every
    /// step asks for the points inside it, most steps have none, and the answer is then
    /// one comparison.
    next: f64,
}

impl OutputGrid {
    pub(super) fn new(setup: &RunSetup<'_>) -> OutputGrid {
        let mut grid = OutputGrid {
            step: setup.settings.output_step,
            index: 0,
            t_start: setup.t_start,
            t_end: setup.t_end,
            slack: 1e-9 * (setup.t_end - setup.t_start),
            next: f64::INFINITY,
        };
        grid.next = grid.point(0);
        grid
    }

    /// Point `index`'s time: on the nominal grid, the last one on t_end within rounding.
    fn point(&self, index: u64) -> f64 {
        let Some(step) = self.step else {
            return f64::INFINITY;
        };
        let nominal = self.t_start + index as f64 * step;
        // Comparisons rather than `min`: no time here is NaN, and a point is asked for
        // at every step.
        if nominal > self.t_end + self.slack {
            f64::INFINITY
        } else if nominal > self.t_end {
            self.t_end
        } else {
            nominal
        }
    }

    /// Whether a grid point lies at or before `until` (within rounding).
    pub(super) fn has_point_until(&self, until: f64) -> bool {
        self.next <= until + self.slack
    }

    /// The next grid point at or before `until` (within rounding), taken.
    pub(super) fn next_until(&mut self, until: f64) -> Option<f64> {
        let g = self.next;
        if !self.has_point_until(until) {
            return None;
        }
        self.index += 1;
        self.next = self.point(self.index);
        Some(if g > until { until } else { g })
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
}

impl<St: Stepper, S: HybridSystem + ?Sized> Integrator<'_, '_, St, S> {
    /// Grid points inside the accepted step (t, t + h) up to `until`, from its dense
    /// output with the exact rate at each.
    pub(super) fn sample_grid_in_step(
        &mut self,
        t: f64,
        h: f64,
        mode: usize,
        until: f64,
    ) -> Result<(), SimError> {
        // Most steps hold no grid point: they cost this comparison and no more.
        if !self.grid.has_point_until(until) {
            return Ok(());
        }
        let mut grid_out = std::mem::take(&mut self.grid_out);
        grid_out.resize(self.out.len(), 0.0);
        let outputs_read_rate = self.modes()[mode].outputs_read_rate;
        if !outputs_read_rate {
            self.scratch_rate.fill(0.0);
        }
        let ends = StepEnds {
            y0: &self.at.y,
            f0: &self.f0,
            f1: &self.f1,
            h,
        };
        let problem = &mut self.problem;
        while let Some(g) = self.grid.next_until(until) {
            self.stepper
                .dense_state(&ends, (g - t) / h, &mut self.scratch);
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
                return Err(failure(problem.system.modes(), e, g, mode, &self.scratch));
            }
            self.trajectory.grid.push(g, mode, &grid_out[..self.n_out]);
        }
        self.grid_out = grid_out;
        Ok(())
    }
}
