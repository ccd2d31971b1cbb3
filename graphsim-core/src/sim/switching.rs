//! Mode switching: entering a mode (and leaving it at once where it does not hold),
//! carrying the state into the next mode by name, and counting switches that do not
//! let time advance (chattering).

use super::integrator::Integrator;
use super::method::Stepper;
use super::{Event, EventKind, HybridSystem, ModeInfo, SimError, SwitchPoint};
use crate::equations::Direction;

impl<St: Stepper, S: HybridSystem + ?Sized> Integrator<'_, '_, St, S> {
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
                return Err(super::integrator::failure(self.modes(), e, t, mode, &y_now));
            }
            let qdot = self.stepper.start_rate().to_vec();
            self.watch(mode, t, &y_now, &qdot)?;
            let Some(g) = inconsistent_guard(
                &self.modes()[mode],
                &self.out,
                self.n_out,
                exempt.take().as_deref(),
            ) else {
                break;
            };
            let here = self.out[..self.n_out].to_vec();
            self.switch(g, false, &here)?;
        }
        self.trajectory
            .samples
            .push(self.at.t, self.at.mode, &self.out[..self.n_out]);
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
        let to = switch_target(&*self.problem.system, self.modes(), self.at.mode, g)?;
        self.trajectory.events.push(Event {
            t: self.at.t,
            kind: EventKind::Switch {
                element: self.modes()[self.at.mode].guards[g].element.clone(),
                from: self.at.mode,
                to,
            },
            outputs: outputs.to_vec(),
        });
        let mut mapped = state_by_name(
            &self.modes()[to],
            self.problem.system.output_names(),
            outputs,
        )?;
        self.at
            .switches
            .count(self.at.t)
            .map_err(|switches| SimError::Chattering {
                t: self.at.t,
                switches,
                mode: self.mode_name(to),
                state: mapped.clone(),
            })?;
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
}

/// The mode that guard `g` of mode `from` leads to: every element as in `from` but the
/// guard's, which takes the guard's target mode.
pub(crate) fn switch_target<S: HybridSystem + ?Sized>(
    system: &S,
    modes: &[ModeInfo],
    from: usize,
    g: usize,
) -> Result<usize, SimError> {
    let from = &modes[from];
    let guard = &from.guards[g];
    let mut elements = from.elements.clone();
    for (e, m) in &mut elements {
        if *e == guard.element {
            *m = guard.to.clone();
        }
    }
    system
        .find_mode(&elements)
        .ok_or_else(|| SimError::NoTargetMode {
            element: guard.element.clone(),
            to: guard.to.clone(),
            from: from.name.clone(),
        })
}

/// The state of mode `target`, each by name from the outputs at a switch (a state the
/// old mode held fixed comes out at its fixed value).
pub fn state_by_name(
    target: &ModeInfo,
    output_names: &[String],
    outputs: &[f64],
) -> Result<Vec<f64>, SimError> {
    target
        .states
        .iter()
        .map(|st| {
            output_names
                .iter()
                .position(|n| n == &st.name)
                .map(|k| outputs[k])
                .ok_or_else(|| SimError::StateNotAnOutput {
                    state: st.name.clone(),
                    mode: target.name.clone(),
                })
        })
        .collect()
}

/// Switches that do not let time advance: more than [`MAX_SWITCHES_AT_ONE_TIME`] at one
/// instant is chattering (both sides of a switching surface push back).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SwitchCount {
    here: usize,
    last_t: f64,
}

impl Default for SwitchCount {
    fn default() -> SwitchCount {
        SwitchCount {
            here: 0,
            last_t: f64::NEG_INFINITY,
        }
    }
}

impl SwitchCount {
    /// Counts a switch at `t`; the number of switches at this instant when that is
    /// chattering.
    pub(crate) fn count(&mut self, t: f64) -> Result<(), usize> {
        if (t - self.last_t).abs() <= 1e-9 * t.abs().max(1.0) {
            self.here += 1;
        } else {
            self.here = 1;
        }
        self.last_t = t;
        if self.here > MAX_SWITCHES_AT_ONE_TIME {
            Err(self.here)
        } else {
            Ok(())
        }
    }

    /// Time advanced by a step: the switches before it are not at this instant.
    pub(crate) fn advanced(&mut self) {
        self.here = 0;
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
