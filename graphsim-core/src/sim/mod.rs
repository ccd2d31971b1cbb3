//! The simulation runtime: hybrid systems, integrators, events, modes, trajectories.
//!
//! A [`HybridSystem`] is a set of modes, each `M(q) q̇ = f(q, u, t)` with its outputs and
//! guards. The generated simulators and the interpreted path ([`InterpretedSystem`])
//! both implement it; [`simulate`] runs either with an adaptive Runge-Kutta pair, locates
//! guard crossings on the step's dense output, switches modes with a consistent state
//! map, and stops on the scenario's condition. Nothing here knows about symbolica.

mod interpreted;
mod method;
mod plan;
mod runner;
mod sensitivity;
mod solve;
mod sparse;
mod steady;

pub use interpreted::InterpretedSystem;
pub use method::Method;
pub use plan::{InputPlan, Plan, TimeFunction, plan};
pub use runner::{
    Event, EventKind, RunSetup, Sample, Settings, SimError, StopRule, Trajectory, simulate,
};
pub use sensitivity::{SensitivitySystem, sensitivity_name};
pub use solve::{cholesky_factor, cholesky_solve, cholesky_substitute, lu_solve};
pub use sparse::SparseLu;
pub use steady::{
    CharacteristicMap, CharacteristicPoint, SteadyProblem, SteadyState, characteristic,
    solve_steady,
};

use crate::equations::{Direction, StateVariable};

/// What the runtime needs to know about one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeInfo {
    pub name: String,
    /// Each two-mode element or switch with its mode here.
    pub elements: Vec<(String, String)>,
    pub states: Vec<StateVariable>,
    /// The guards in the order the outputs evaluation returns them.
    pub guards: Vec<GuardInfo>,
}

impl ModeInfo {
    /// The mode of one two-mode element or switch here.
    pub fn element_mode(&self, element: &str) -> Option<&str> {
        crate::equations::element_mode(&self.elements, element)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct GuardInfo {
    pub element: String,
    pub to: String,
    pub direction: Direction,
}

/// Where a mode switch happened, for [`HybridSystem::after_switch`].
pub struct SwitchPoint<'a> {
    pub from: usize,
    pub to: usize,
    /// The guard of mode `from` that fired.
    pub guard: usize,
    pub t: f64,
    /// True when the guard crossed zero; false when mode `from` was left at once on
    /// entry because it does not hold there (the switch time then does not move with
    /// the parameters).
    pub crossing: bool,
    /// The state just before the switch, in mode `from`'s order.
    pub before: &'a [f64],
    /// The inputs as functions of time.
    pub inputs: &'a dyn Fn(f64, &mut [f64]),
}

impl std::fmt::Debug for SwitchPoint<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SwitchPoint")
            .field("from", &self.from)
            .field("to", &self.to)
            .field("guard", &self.guard)
            .field("t", &self.t)
            .field("crossing", &self.crossing)
            .field("before", &self.before)
            .finish_non_exhaustive()
    }
}

/// A model the runtime can integrate: generated code or the interpreted IR.
pub trait HybridSystem {
    fn modes(&self) -> &[ModeInfo];
    /// Parameter names in model order: the order of [`HybridSystem::parameters`].
    fn parameter_names(&self) -> &[String];
    /// The parameter values in use, in SI units.
    fn parameters(&self) -> &[f64];
    /// Replaces every parameter value (in model order, SI units).
    fn set_parameters(&mut self, values: &[f64]);
    /// For every parameter in model order, ∂f/∂p − ∂(M v)/∂p with v = `qdot` (n values
    /// each), into `out`: the forcing of the forward sensitivity equations. False if the
    /// system cannot.
    fn parameter_derivatives(
        &mut self,
        _mode: usize,
        _t: f64,
        _q: &[f64],
        _qdot: &[f64],
        _u: &[f64],
        _out: &mut [f64],
    ) -> bool {
        false
    }
    /// Adjusts the state just mapped by name into the new mode of a switch. Plain
    /// systems keep it; the sensitivity system applies the jump conditions.
    fn after_switch(&mut self, _at: &SwitchPoint<'_>, _state: &mut [f64]) -> Result<(), String> {
        Ok(())
    }
    /// Outputs in the order [`HybridSystem::outputs`] writes them, the same in every mode.
    fn output_names(&self) -> &[String];
    fn input_names(&self) -> &[String];
    /// Solves `M q̇ = f` in `mode`; false if M is singular there.
    fn rate(&mut self, mode: usize, t: f64, q: &[f64], u: &[f64], qdot: &mut [f64]) -> bool;
    /// Writes the outputs, then the mode's guards, into `out`.
    fn outputs(&mut self, mode: usize, t: f64, q: &[f64], qdot: &[f64], u: &[f64], out: &mut [f64]);
    /// Writes M (row by row) and f of `mode` into `m` and `f`; false if the system cannot.
    /// The implicit method needs it.
    fn mass_and_rhs(
        &mut self,
        _mode: usize,
        _t: f64,
        _q: &[f64],
        _u: &[f64],
        _m: &mut [f64],
        _f: &mut [f64],
    ) -> bool {
        false
    }
    /// Writes ∂f/∂q, then ∂(M v)/∂q with v = `qdot`, each row by row, into `out`;
    /// false if the system cannot. The implicit method needs it.
    fn jacobians(
        &mut self,
        _mode: usize,
        _t: f64,
        _q: &[f64],
        _qdot: &[f64],
        _u: &[f64],
        _out: &mut [f64],
    ) -> bool {
        false
    }
    /// The mode with every listed element in the listed mode, if there is one.
    fn find_mode(&self, elements: &[(String, String)]) -> Option<usize> {
        self.modes().iter().position(|m| {
            elements
                .iter()
                .all(|(e, want)| m.elements.iter().any(|(me, mm)| me == e && mm == want))
        })
    }
}
