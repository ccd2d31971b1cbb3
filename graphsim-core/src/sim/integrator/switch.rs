//! The integrator's mode switches: entering a mode (and leaving it at once where it does
//! not hold) and carrying the state into the next mode by name, through the rules of
//! [`crate::sim::switching`].

use super::Integrator;
use crate::sim::method::Stepper;
use crate::sim::switching::{inconsistent_guard, state_by_name, switch_target};
use crate::sim::{Event, EventKind, HybridSystem, SimError, SwitchPoint};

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
                return Err(super::failure(self.modes(), e, t, mode, &y_now));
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
