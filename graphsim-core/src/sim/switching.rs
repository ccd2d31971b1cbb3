//! What a mode switch is, for every runner of a hybrid system (the integrator, the
//! steady solver, an FMU's instance): the mode a guard leads to, the state carried into
//! it by name, the switches counted that do not let time advance (chattering), and a
//! guard that does not hold where its mode is entered.

use super::{HybridSystem, ModeInfo, SimError};
use crate::equations::Direction;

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
