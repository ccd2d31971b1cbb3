//! Event location: which guard (or the stop rule) crosses zero first inside an accepted
//! step, found by the Illinois method on the step's dense output, and the step taken
//! exactly to it.

use super::{Flow, Integrator, failure};
use crate::equations::Direction;
use crate::sim::method::{StepEnds, Stepper};
use crate::sim::{Event, EventKind, HybridSystem, SimError};

/// The signed quantity whose crossing of zero a guard or the stop rule watches.
#[derive(Debug, Clone, Copy)]
pub(super) enum Watch {
    Guard(usize),
    Stop,
}

/// Whether a quantity going from `before` to `after` fires in `direction`.
pub(super) fn fires(direction: Direction, before: f64, after: f64) -> bool {
    match direction {
        Direction::Rising => before <= 0.0 && after > 0.0,
        Direction::Falling => before >= 0.0 && after < 0.0,
    }
}

impl<St: Stepper, S: HybridSystem + ?Sized> Integrator<'_, '_, St, S> {
    fn value_of(&self, out: &[f64], watch: Watch) -> f64 {
        match watch {
            Watch::Guard(g) => out[self.n_out + g],
            Watch::Stop => {
                let rule = self
                    .setup
                    .stop
                    .as_ref()
                    .expect("stop watched only when set");
                out[rule.output] - rule.threshold
            }
        }
    }

    fn direction_of(&self, watch: Watch, mode: usize) -> Direction {
        match watch {
            Watch::Guard(g) => self.modes()[mode].guards[g].direction,
            Watch::Stop => {
                if self.setup.stop.as_ref().expect("set").rising {
                    Direction::Rising
                } else {
                    Direction::Falling
                }
            }
        }
    }

    /// The first watched quantity that crosses in the accepted step (t, t + h), and when.
    pub(super) fn first_crossing(
        &mut self,
        t: f64,
        h: f64,
        mode: usize,
    ) -> Result<Option<(f64, Watch)>, SimError> {
        let mut watches = std::mem::take(&mut self.watches);
        watches.clear();
        watches.extend((0..self.modes()[mode].guards.len()).map(Watch::Guard));
        if self.setup.stop.is_some() {
            watches.push(Watch::Stop);
        }
        let mut first: Option<(f64, Watch)> = None;
        for &w in &watches {
            let (a, b) = (
                self.value_of(&self.before, w),
                self.value_of(&self.after, w),
            );
            if !fires(self.direction_of(w, mode), a, b) {
                continue;
            }
            let t_cross = self.locate(t, h, mode, w, a, b)?;
            if first.is_none_or(|(tf, _)| t_cross < tf) {
                first = Some((t_cross, w));
            }
        }
        self.watches = watches;
        Ok(first)
    }

    /// Illinois on the dense output, with the exact rate at each interpolated state.
    fn locate(
        &mut self,
        t: f64,
        h: f64,
        mode: usize,
        w: Watch,
        a: f64,
        b: f64,
    ) -> Result<f64, SimError> {
        let direction = self.direction_of(w, mode);
        let (mut lo, mut hi, mut g_lo, mut g_hi) = (0.0f64, 1.0f64, a, b);
        let mut side = 0i8;
        for _ in 0..100 {
            if (hi - lo) * h <= 4.0 * f64::EPSILON * (t.abs() + h).max(1.0) {
                break;
            }
            let theta = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
            let theta = if theta.is_finite() && theta > lo && theta < hi {
                theta
            } else {
                0.5 * (lo + hi)
            };
            let g = self.dense_value(t, h, mode, theta, w)?;
            if fires(direction, g_lo, g) {
                hi = theta;
                g_hi = g;
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            } else {
                lo = theta;
                g_lo = g;
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
            }
        }
        Ok(t + hi * h)
    }

    /// A watched quantity at t + θh, on the step's dense output with the exact rate there.
    fn dense_value(
        &mut self,
        t: f64,
        h: f64,
        mode: usize,
        theta: f64,
        w: Watch,
    ) -> Result<f64, SimError> {
        self.dense_state(h, theta);
        let at = t + theta * h;
        self.trajectory.rate_evaluations += 1;
        if let Err(e) = self
            .problem
            .rate(mode, at, &self.scratch, &mut self.scratch_rate)
        {
            return Err(failure(self.modes(), e, at, mode, &self.scratch));
        }
        if let Err(e) =
            self.problem
                .outputs(mode, at, &self.scratch, &self.scratch_rate, &mut self.out)
        {
            return Err(failure(self.modes(), e, at, mode, &self.scratch));
        }
        Ok(self.value_of(&self.out, w))
    }

    /// The state at θ inside the accepted step of size `h`, into `self.scratch`.
    pub(super) fn dense_state(&mut self, h: f64, theta: f64) {
        let ends = StepEnds {
            y0: &self.at.y,
            f0: &self.f0,
            f1: &self.f1,
            h,
        };
        self.stepper.dense_state(&ends, theta, &mut self.scratch);
    }

    /// An event inside the step from t: step exactly to it from the step's start, then
    /// stop or switch there.
    pub(super) fn event(&mut self, t: f64, t_event: f64, watch: Watch) -> Result<Flow, SimError> {
        let mode = self.at.mode;
        let h_event = t_event - t;
        if h_event > 0.0 {
            self.stepper.start_rate_mut().copy_from_slice(&self.f0);
            if self
                .stepper
                .step(&mut self.problem, mode, t, &self.at.y, h_event)
                .is_err()
            {
                return Err(SimError::SingularMass {
                    t,
                    mode: self.mode_name(mode),
                    state: self.at.y.clone(),
                });
            }
            self.trajectory.rate_evaluations += self.stepper.evaluations();
            self.trajectory.factorizations += self.stepper.factorizations();
            self.at.y.copy_from_slice(self.stepper.y_new());
        }
        self.at.t = t_event;
        self.trajectory.accepted_steps += 1;
        let (y_now, mut f0) = (self.at.y.clone(), std::mem::take(&mut self.f0));
        let rated = self.rate_at(mode, t_event, &y_now, &mut f0);
        self.f0 = f0;
        rated?;
        let f0 = self.f0.clone();
        self.watch(mode, t_event, &y_now, &f0)?;
        let at_event = self.out[..self.n_out].to_vec();
        self.trajectory.samples.push(t_event, mode, &at_event);
        match watch {
            Watch::Stop => {
                self.trajectory.events.push(Event {
                    t: t_event,
                    kind: EventKind::Stop,
                    outputs: at_event,
                });
                Ok(Flow::Stopped)
            }
            Watch::Guard(g) => {
                let element = self.modes()[mode].guards[g].element.clone();
                self.switch(g, true, &at_event)?;
                self.before = self.enter_mode(Some(element))?;
                Ok(Flow::Continue)
            }
        }
    }
}
