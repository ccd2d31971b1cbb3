//! Mode switching: entering a mode (and leaving it at once where it does not hold),
//! carrying the state into the next mode by name, and counting switches that do not
//! let time advance (chattering).

use super::integrator::Integrator;
use super::{Event, EventKind, ModeInfo, Sample, SimError, SwitchPoint};
use crate::equations::Direction;

impl Integrator<'_, '_> {
    /// Enters the current mode at the current point: rate, outputs and guards there, and
    /// at once into the next mode while the current one does not hold. Returns the
    /// outputs and guards where the run goes on. `exempt` is the element whose located
    /// crossing brought the run here (see [`inconsistent_guard`]).
    pub(super) fn enter_mode(&mut self, exempt: Option<String>) -> Result<Vec<f64>, SimError> {
        let mut exempt = exempt;
        loop {
            let n = self.at.y.len();
            self.stepper.resize(n);
            for v in [
                &mut self.f0,
                &mut self.f1,
                &mut self.scratch,
                &mut self.scratch_rate,
            ] {
                v.resize(n, 0.0);
            }
            let (mode, t, y_now) = (self.at.mode, self.at.t, self.at.y.clone());
            self.trajectory.rate_evaluations += 1;
            if let Err(e) = self
                .problem
                .rate(mode, t, &y_now, self.stepper.start_rate_mut())
            {
                return Err(super::integrator::failure(&self.modes, e, t, mode, &y_now));
            }
            let qdot = self.stepper.start_rate().to_vec();
            self.watch(mode, t, &y_now, &qdot)?;
            let Some(g) = inconsistent_guard(
                &self.modes[mode],
                &self.out,
                self.n_out,
                exempt.take().as_deref(),
            ) else {
                break;
            };
            let here = self.out[..self.n_out].to_vec();
            self.switch(g, false, &here)?;
        }
        self.trajectory.samples.push(Sample {
            t: self.at.t,
            mode: self.at.mode,
            outputs: self.out[..self.n_out].to_vec(),
        });
        Ok(self.out.clone())
    }

    /// Switches into the mode that guard `g` of the current mode leads to, mapping the
    /// state by name through the outputs `outputs` at the switch (a state the old mode
    /// held fixed comes out at its fixed value), and records the event.
    pub(super) fn switch(
        &mut self,
        g: usize,
        crossing: bool,
        outputs: &[f64],
    ) -> Result<(), SimError> {
        let from = &self.modes[self.at.mode];
        let guard = &from.guards[g];
        let mut elements = from.elements.clone();
        for (e, m) in &mut elements {
            if *e == guard.element {
                *m = guard.to.clone();
            }
        }
        let Some(to) = self.problem.system.find_mode(&elements) else {
            return Err(SimError::NoTargetMode {
                element: guard.element.clone(),
                to: guard.to.clone(),
                from: from.name.clone(),
            });
        };
        self.trajectory.events.push(Event {
            t: self.at.t,
            kind: EventKind::Switch {
                element: guard.element.clone(),
                from: self.at.mode,
                to,
            },
            outputs: outputs.to_vec(),
        });
        let mut mapped = self.mapped_state(to, outputs)?;
        self.count_switch(to, &mapped)?;
        let point = SwitchPoint {
            from: self.at.mode,
            to,
            guard: g,
            t: self.at.t,
            crossing,
            before: &self.at.y,
            inputs: self.setup.inputs,
        };
        let t = self.at.t;
        if let Err(source) = self.problem.system.after_switch(&point, &mut mapped) {
            return Err(SimError::System {
                t,
                mode: self.mode_name(to),
                source,
            });
        }
        self.at.mode = to;
        self.at.y = mapped;
        Ok(())
    }

    /// The state of mode `to`, each by name from the outputs at the switch.
    fn mapped_state(&self, to: usize, outputs: &[f64]) -> Result<Vec<f64>, SimError> {
        let target = &self.modes[to];
        let mut mapped = Vec::with_capacity(target.states.len());
        for st in &target.states {
            let Some(k) = self.output_names.iter().position(|n| n == &st.name) else {
                return Err(SimError::StateNotAnOutput {
                    state: st.name.clone(),
                    mode: target.name.clone(),
                });
            };
            mapped.push(outputs[k]);
        }
        Ok(mapped)
    }

    /// More than [`MAX_SWITCHES_AT_ONE_TIME`] switches without time advancing is
    /// chattering: both sides of a switching surface push back.
    fn count_switch(&mut self, to: usize, mapped: &[f64]) -> Result<(), SimError> {
        let at = &mut self.at;
        if (at.t - at.last_event_t).abs() <= 1e-9 * at.t.abs().max(1.0) {
            at.switches_here += 1;
        } else {
            at.switches_here = 1;
        }
        at.last_event_t = at.t;
        if at.switches_here > MAX_SWITCHES_AT_ONE_TIME {
            return Err(SimError::Chattering {
                t: at.t,
                switches: at.switches_here,
                mode: self.modes[to].name.clone(),
                state: mapped.to_vec(),
            });
        }
        Ok(())
    }
}

/// How many switches may happen at one instant before the run stops as chattering.
pub const MAX_SWITCHES_AT_ONE_TIME: usize = 8;

/// The first guard of `mode` already past its surface in `values` (a mode entered
/// where it does not hold: a clutch locked against a reaction of the wrong sign).
/// Guards of the element `exempt` are skipped: a switch at a located crossing leaves the
/// state on that element's surface, where rounding may put it a hair past the reverse
/// guard; should the dynamics really push back, the next step crosses again at once and
/// the chattering count stops the run.
pub(crate) fn inconsistent_guard(
    mode: &ModeInfo,
    values: &[f64],
    n_out: usize,
    exempt: Option<&str>,
) -> Option<usize> {
    mode.guards
        .iter()
        .enumerate()
        .filter(|(_, guard)| exempt != Some(guard.element.as_str()))
        .find_map(|(g, guard)| {
            let v = values[n_out + g];
            let past = match guard.direction {
                Direction::Rising => v > 0.0,
                Direction::Falling => v < 0.0,
            };
            past.then_some(g)
        })
}
