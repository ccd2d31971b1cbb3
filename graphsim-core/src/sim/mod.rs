//! The simulation runtime: hybrid systems, integrators, events, modes, trajectories.
//!
//! A [`HybridSystem`] is a set of modes, each `M(q) q̇ = f(q, u, t)` with its outputs and
//! guards ([`system`]). The generated simulators and the interpreted path
//! ([`InterpretedSystem`]) both implement it. [`simulate`] runs either: the
//! [`integrator`] takes steps with one [`Method`] (each behind one trait, in [`method`]),
//! locates guard crossings on each step's dense output ([`events`]), switches modes with
//! a consistent state map ([`switching`]), samples a fixed output grid ([`grid`]) and
//! stops on the scenario's condition. [`plan`] turns a model's scenario into a run;
//! [`run`] is the one call an embedding program makes. Nothing here knows about
//! symbolica.

mod control;
mod integrator;
mod interpreted;
mod linear;
mod method;
mod plan;
mod registers;
mod run;
mod sensitivity;
mod solve;
mod sparse;
mod steady;
mod summary;
pub(crate) mod switching;
mod system;
mod trajectory;

pub use crate::vocabulary::SingularMatrix;
pub use integrator::{RunSetup, Settings, StopRule, TableSpan, simulate};
pub use interpreted::{
    EXECUTION_VARIABLE, Execution, InterpretedSystem, UnknownExecution, UnknownParameter,
};
pub use linear::{
    Eigenvalue, IoBlocks, Jacobians, LinearError, LinearModel, jacobians, linearize, named_outputs,
};
pub use method::Method;
pub use plan::{InputPlan, InputSlopes, Plan, PlanError, find_scenario, plan};
#[cfg(feature = "jit")]
pub use registers::compiled::CompileError;
pub use run::{
    InputOverride, NameKind, Overrides, Run, RunError, RunEvent, RunParts, RunStats, Simulation,
    embedded_model,
};
pub use sensitivity::{SensitivityError, SensitivitySystem, sensitivity_name};
pub use solve::{cholesky_factor, cholesky_solve, cholesky_substitute, lu_solve};
pub use sparse::SparseLu;
pub use steady::{
    CharacteristicMap, CharacteristicPoint, SteadyError, SteadyProblem, SteadyState,
    characteristic, solve_steady,
};
pub use summary::RunSummary;
pub use switching::{MAX_SWITCHES_AT_ONE_TIME, state_by_name};
pub use system::{
    GuardInfo, HybridSystem, ImplicitSystem, InputOutputJacobians, ModeInfo,
    ParameterSensitivities, Pattern, SwitchPoint, SystemError, TimeFunction, array, array_mut,
    expect_len, finite_rate, prefix_mut,
};
pub use trajectory::{Event, EventKind, Sample, SampleIter, Samples, SimError, Trajectory};

/// Asserts that a solve gave `want`, entry by entry, to `tolerance` (the linear solvers'
/// tests, against a dense LU).
#[cfg(test)]
pub(crate) fn assert_solution(got: &[f64], want: &[f64], tolerance: f64) {
    assert_eq!(got.len(), want.len());
    for (i, (x, y)) in got.iter().zip(want).enumerate() {
        assert!((x - y).abs() < tolerance, "x[{i}] = {x} vs {y}");
    }
}
