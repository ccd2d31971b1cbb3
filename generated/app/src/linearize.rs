//! Where a linear model is taken: a point of a scenario's run, a steady state of the
//! model's characteristic, or states and inputs given; in the mode that holds there or
//! the one a user names.

use crate::study::{self, StudyError};
use graphsim_core::Model;
use graphsim_core::sim::{
    HybridSystem, ModeInfo, Overrides, RunError, SimError, named_outputs, state_by_name,
};

/// A mode, a time, its states and inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub mode: usize,
    pub t: f64,
    pub state: Vec<f64>,
    pub inputs: Vec<f64>,
}

/// Why there is no operating point where one was asked for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PointError {
    #[error(transparent)]
    Overrides(#[from] RunError),
    #[error("the time {time} must be after the scenario's start, t = {t_start}")]
    BeforeStart { time: f64, t_start: f64 },
    /// The run to the point failed: a numerical failure.
    #[error("the run of scenario `{scenario}` to t = {time} failed: {error}")]
    Run {
        scenario: String,
        time: f64,
        error: SimError,
    },
    #[error(
        "scenario `{scenario}` stops at t = {stopped} (its stop condition), before the time {time}"
    )]
    StopsEarly {
        scenario: String,
        stopped: f64,
        time: f64,
    },
    /// The state of the point's mode could not be read off its outputs.
    #[error("{0}")]
    State(String),
    #[error(transparent)]
    Study(#[from] StudyError),
    #[error(
        "the speed ratio {ratio} and the speed {speed}: a finite speed ratio and a positive speed are needed"
    )]
    SteadyPoint { ratio: f64, speed: f64 },
    /// No steady state at the ratio: a numerical failure.
    #[error("no steady state holds at speed ratio {0}; try a `guess` in [characteristic]")]
    NoSteadyState(f64),
    #[error("the model has no mode `{name}`; its modes are {}", .modes.join("; "))]
    UnknownMode { name: String, modes: Vec<String> },
    #[error("no mode has exactly the states given")]
    NoModeFits,
    #[error("several modes have the states given: choose one")]
    SeveralModesFit,
    #[error("mode {mode} needs a value for its state {state}")]
    MissingState { mode: String, state: String },
}

impl PointError {
    /// Whether the numbers failed (a run, a steady solve), not what was asked.
    pub fn is_numerical(&self) -> bool {
        matches!(self, PointError::Run { .. } | PointError::NoSteadyState(_))
    }
}

/// The mode `name` names ([`graphsim_core::states::mode_matches`]), the first of several.
pub fn mode_named(modes: &[ModeInfo], name: &str) -> Result<usize, PointError> {
    modes
        .iter()
        .position(|m| graphsim_core::states::mode_matches(&m.name, &m.elements, name))
        .ok_or_else(|| PointError::UnknownMode {
            name: name.to_owned(),
            modes: modes.iter().map(|m| m.name.clone()).collect(),
        })
}

/// The state and inputs of a scenario's run at `time` (the run stopped there), its
/// inputs and initial values changed by `overrides`, the run bounded by `limits`.
pub fn point_of_run(
    model: &Model,
    system: &mut dyn HybridSystem,
    scenario: &str,
    time: f64,
    overrides: &Overrides,
    limits: &graphsim_core::Limits,
) -> Result<Point, PointError> {
    let mut plan = overrides.plan(model, scenario, system, limits)?;
    if !(time.is_finite() && time > plan.t_start) {
        return Err(PointError::BeforeStart {
            time,
            t_start: plan.t_start,
        });
    }
    plan.t_end = time;
    let trajectory = plan.simulate(system).map_err(|error| PointError::Run {
        scenario: scenario.to_owned(),
        time,
        error,
    })?;
    let last = trajectory.last();
    if last.t < time {
        return Err(PointError::StopsEarly {
            scenario: scenario.to_owned(),
            stopped: last.t,
            time,
        });
    }
    let state = state_by_name(
        &system.modes()[last.mode],
        system.output_names(),
        last.outputs,
    )
    .map_err(|e| PointError::State(e.to_string()))?;
    let mut u = vec![0.0; system.input_names().len()];
    plan.inputs.evaluate(last.t, &mut u);
    Ok(Point {
        mode: last.mode,
        t: last.t,
        state,
        inputs: u,
    })
}

/// The steady state of the model's characteristic at one speed ratio and the input
/// shaft's `speed` (the table's own where `None`).
pub fn steady_point(
    model: &Model,
    system: &mut dyn HybridSystem,
    ratio: f64,
    speed: Option<f64>,
) -> Result<Point, PointError> {
    let spec = study::characteristic_spec(model)?;
    let speed = speed.unwrap_or(spec.input_speed);
    if !(speed.is_finite() && speed > 0.0 && ratio.is_finite()) {
        return Err(PointError::SteadyPoint { ratio, speed });
    }
    let map = graphsim_core::sim::characteristic(system, &spec, speed, &[ratio])
        .map_err(StudyError::from)?;
    let found = map.points.first().ok_or(PointError::NoSteadyState(ratio))?;
    Ok(Point {
        mode: found.steady.mode,
        t: 0.0,
        state: found.steady.state.clone(),
        inputs: found.steady.inputs.clone(),
    })
}

/// States and inputs given by name: every state of the mode `mode` names, or of the only
/// mode whose states are exactly those given; inputs not given are 0.
pub fn given_point(
    system: &dyn HybridSystem,
    states: &[(String, f64)],
    inputs: &[(String, f64)],
    mode: Option<&str>,
) -> Result<Point, PointError> {
    let modes = system.modes();
    let mode = match mode {
        Some(name) => mode_named(modes, name)?,
        None => the_mode_with(modes, states)?,
    };
    let state = modes[mode]
        .states
        .iter()
        .map(|s| {
            states
                .iter()
                .find(|(n, _)| *n == s.name)
                .map(|(_, v)| *v)
                .ok_or_else(|| PointError::MissingState {
                    mode: modes[mode].name.clone(),
                    state: s.name.clone(),
                })
        })
        .collect::<Result<Vec<f64>, PointError>>()?;
    let names = system.input_names();
    let mut values = vec![0.0; names.len()];
    for (name, value) in inputs {
        let k = names.iter().position(|n| n == name).ok_or_else(|| {
            PointError::Overrides(RunError::UnknownName {
                kind: graphsim_core::sim::NameKind::Input,
                name: name.clone(),
                known: names.to_vec(),
            })
        })?;
        values[k] = *value;
    }
    Ok(Point {
        mode,
        t: 0.0,
        state,
        inputs: values,
    })
}

/// The one mode whose states are exactly those given.
fn the_mode_with(modes: &[ModeInfo], states: &[(String, f64)]) -> Result<usize, PointError> {
    let fits: Vec<usize> = (0..modes.len())
        .filter(|&m| {
            modes[m].states.len() == states.len()
                && modes[m]
                    .states
                    .iter()
                    .all(|s| states.iter().any(|(n, _)| *n == s.name))
        })
        .collect();
    match fits.as_slice() {
        [only] => Ok(*only),
        [] => Err(PointError::NoModeFits),
        _ => Err(PointError::SeveralModesFit),
    }
}

/// The point carried into the mode `name` names, each state by name from the point's
/// outputs (as a switch carries it: a clutch's held speed is the output that says it is 0).
pub fn in_mode(
    system: &mut dyn HybridSystem,
    point: Point,
    name: &str,
) -> Result<Point, PointError> {
    let target = mode_named(system.modes(), name)?;
    let mut rates = vec![0.0; point.state.len()];
    let outputs = system
        .rate(point.mode, point.t, &point.state, &point.inputs, &mut rates)
        .and_then(|()| {
            named_outputs(
                system,
                point.mode,
                point.t,
                &point.state,
                &rates,
                &point.inputs,
            )
        })
        .map_err(|e| PointError::State(e.to_string()))?;
    let state = state_by_name(&system.modes()[target], system.output_names(), &outputs)
        .map_err(|e| PointError::State(e.to_string()))?;
    Ok(Point {
        mode: target,
        state,
        ..point
    })
}
