//! The embedding API: one of a model's scenarios on a system in one call, with
//! optional overrides, and a result whose outputs are found by name.
//!
//! ```no_run
//! # fn demo(system: graphsim_core::sim::InterpretedSystem, model: graphsim_core::Model)
//! # -> Result<(), graphsim_core::sim::RunError> {
//! use graphsim_core::sim::{Overrides, Simulation};
//! let mut simulation = Simulation::new(system, model);
//! let run = simulation.run_with("step", &Overrides::new().parameter("k", 25.0).t_end(2.0))?;
//! let omega = run.output("omega").expect("an output of the model");
//! println!("{} samples, last {}", run.time().len(), omega[omega.len() - 1]);
//! # Ok(()) }
//! ```

use super::{
    EventKind, HybridSystem, Method, PlanError, RunSummary, Settings, SimError, SystemError,
    TimeFunction, Trajectory, plan,
};
use crate::model::Model;

/// A model's scenarios on one system (generated code or the interpreted IR).
#[derive(Debug)]
pub struct Simulation<S> {
    system: S,
    model: Model,
    limits: crate::Limits,
}

impl<S: HybridSystem> Simulation<S> {
    /// `model` is the model the system was made from: its scenarios are what [`run`]
    /// runs.
    ///
    /// [`run`]: Simulation::run
    pub fn new(system: S, model: Model) -> Simulation<S> {
        Simulation {
            system,
            model,
            limits: crate::Limits::default(),
        }
    }

    /// Its runs bounded by `limits` instead of the defaults.
    pub fn within(mut self, limits: crate::Limits) -> Simulation<S> {
        self.limits = limits;
        self
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn system(&self) -> &S {
        &self.system
    }

    pub fn system_mut(&mut self) -> &mut S {
        &mut self.system
    }

    /// The names of the model's scenarios.
    pub fn scenarios(&self) -> Vec<&str> {
        self.model
            .scenarios
            .iter()
            .map(|s| s.name.as_str())
            .collect()
    }

    /// Runs a scenario as the model file states it.
    pub fn run(&mut self, scenario: &str) -> Result<Run, RunError> {
        self.run_with(scenario, &Overrides::default())
    }

    /// Runs a scenario with some of its parameters, inputs, initial values, end time or
    /// solver settings changed. The system's parameters are as before afterwards.
    pub fn run_with(&mut self, scenario: &str, overrides: &Overrides) -> Result<Run, RunError> {
        let trajectory = self.trajectory_with(scenario, overrides, |settings| settings)?;
        Ok(Run::new(scenario, &self.system, trajectory))
    }

    /// What a sweep keeps of a run ([`RunSummary`]): the run of [`Simulation::run_with`],
    /// without a sample per step, which the summary does not read.
    pub fn summary_with(
        &mut self,
        scenario: &str,
        overrides: &Overrides,
    ) -> Result<RunSummary, RunError> {
        let trajectory =
            self.trajectory_with(scenario, overrides, Settings::without_step_samples)?;
        Ok(RunSummary::of(&self.system, &trajectory))
    }

    /// The run of [`Simulation::run_with`] as the integrator recorded it, its settings
    /// passed through `adjust` (a caller that needs no sample per step passes
    /// [`Settings::without_step_samples`]); the system's parameters are restored after
    /// it whether it ran or not.
    pub fn trajectory_with(
        &mut self,
        scenario: &str,
        overrides: &Overrides,
        adjust: impl FnOnce(Settings) -> Settings,
    ) -> Result<Trajectory, RunError> {
        let nominal = self.system.parameters().to_vec();
        let outcome = self.trajectory_overridden(scenario, overrides, adjust);
        self.system.set_parameters(&nominal)?;
        outcome
    }

    /// The scenario's run with `overrides`, its settings then passed through `adjust`.
    fn trajectory_overridden(
        &mut self,
        scenario: &str,
        overrides: &Overrides,
        adjust: impl FnOnce(Settings) -> Settings,
    ) -> Result<Trajectory, RunError> {
        let mut plan = overrides.plan(&self.model, scenario, &mut self.system, &self.limits)?;
        plan.settings = adjust(plan.settings);
        Ok(plan.simulate(&mut self.system)?)
    }
}

/// Reads the model a generated module embeds (its `MODEL`, written by graphsim from a
/// valid model, includes joined in), for the module's [`Simulation`].
pub fn embedded_model(origin: &str, text: &str) -> Result<Model, RunError> {
    let loaded = crate::parse_model(std::path::Path::new(origin), text);
    let failed = loaded.diagnostics.iter().any(crate::Diagnostic::is_error);
    match loaded.model {
        Some(model) if !failed => Ok(model),
        _ => Err(RunError::EmbeddedModel(crate::diagnostic::render(
            &loaded.diagnostics,
            Some(&loaded.source),
        ))),
    }
}

/// What a name in [`Overrides`] should be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    Parameter,
    Input,
    State,
    Output,
}

impl std::fmt::Display for NameKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NameKind::Parameter => "parameter",
            NameKind::Input => "input",
            NameKind::State => "state of the initial mode",
            NameKind::Output => "output",
        })
    }
}

fn finite(kind: NameKind, name: &str, value: f64) -> Result<(), RunError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(RunError::NotFinite {
            kind,
            name: name.to_owned(),
            value,
        })
    }
}

/// `t_end` where it is a finite time after the start.
fn end_time(t_end: f64, t_start: f64) -> Result<f64, RunError> {
    if t_end.is_finite() && t_end > t_start {
        Ok(t_end)
    } else {
        Err(RunError::EndTime { t_end, t_start })
    }
}

fn find(names: &[String], name: &str, kind: NameKind) -> Result<usize, RunError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| RunError::UnknownName {
            kind,
            name: name.to_owned(),
            known: names.to_vec(),
        })
}

/// Why a run did not happen or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Simulation(#[from] SimError),
    #[error(transparent)]
    System(#[from] SystemError),
    #[error("the model has no {kind} `{name}`; it has {}{}", .known.join(", "), crate::suggest::did_you_mean(crate::suggest::closest(.name, .known.iter().map(String::as_str))))]
    UnknownName {
        kind: NameKind,
        name: String,
        known: Vec<String>,
    },
    #[error("{setting} = {value} must be a positive number")]
    BadSetting { setting: &'static str, value: f64 },
    /// An end time that is not after the scenario's start.
    #[error("t_end = {t_end} must be a finite time after the scenario's start, t = {t_start}")]
    EndTime { t_end: f64, t_start: f64 },
    /// An output step that would make more grid points than the `grid_points` limit.
    #[error(
        "output_step = {step} gives {points:.3e} grid points over the scenario's {span} s, more than the limit of {limit} (a larger step, or raise the limit grid_points)"
    )]
    GridPoints {
        step: f64,
        points: f64,
        span: f64,
        limit: u64,
    },
    /// A parameter or initial value given for one run that is NaN or infinite.
    #[error("{kind} `{name}` = {value} must be a finite number")]
    NotFinite {
        kind: NameKind,
        name: String,
        value: f64,
    },
    /// Inputs, initial values or an end time to write into a model with no scenario named.
    #[error("inputs, initial values and an end time change a scenario: name one")]
    NoScenario,
    /// An input given as a function, which has no form a model file can hold.
    #[error("input `{name}` is given as a function, which cannot be written into the model")]
    NotWritable { name: String },
    /// A generated module's embedded model did not read back (it always should).
    #[error("the embedded model does not read: {0}")]
    EmbeddedModel(String),
}

/// An input's function of time for one run, in place of the scenario's.
#[derive(Clone)]
pub enum InputOverride {
    Constant(f64),
    Function(std::sync::Arc<dyn Fn(f64) -> f64 + Send + Sync>),
    /// Samples, whose times the run steps to exactly.
    Table(std::sync::Arc<crate::InputTable>),
}

impl std::fmt::Debug for InputOverride {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputOverride::Constant(x) => write!(f, "Constant({x})"),
            InputOverride::Function(_) => f.write_str("Function(..)"),
            InputOverride::Table(table) => write!(f, "Table({} samples)", table.times.len()),
        }
    }
}

impl InputOverride {
    fn function(&self) -> TimeFunction {
        match self {
            &InputOverride::Constant(x) => super::plan::constant(x),
            InputOverride::Function(f) => {
                let f = f.clone();
                Box::new(move |t| f(t))
            }
            InputOverride::Table(table) => super::plan::table_value(table.clone()),
        }
    }

    /// The slope where the input is affine between its breakpoints (a function of the
    /// caller's is not known to be).
    fn slope(&self) -> Option<TimeFunction> {
        match self {
            InputOverride::Constant(_) => Some(super::plan::flat()),
            InputOverride::Function(_) => None,
            InputOverride::Table(table) => Some(super::plan::table_slope(table.clone())),
        }
    }

    fn breakpoints(&self) -> Vec<f64> {
        match self {
            InputOverride::Table(table) => table.times.clone(),
            InputOverride::Constant(_) | InputOverride::Function(_) => Vec::new(),
        }
    }
}

/// Changes to a scenario for one run; every name is checked against the system.
#[derive(Debug, Default, Clone)]
#[non_exhaustive]
pub struct Overrides {
    pub parameters: Vec<(String, f64)>,
    pub inputs: Vec<(String, InputOverride)>,
    /// Initial values of states of the scenario's initial mode.
    pub initial: Vec<(String, f64)>,
    pub t_end: Option<f64>,
    pub method: Option<Method>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub output_step: Option<f64>,
    pub max_steps: Option<u64>,
}

impl Overrides {
    pub fn new() -> Overrides {
        Overrides::default()
    }

    /// A parameter's value, in SI units (radians for angles).
    pub fn parameter(mut self, name: &str, value: f64) -> Overrides {
        self.parameters.push((name.to_owned(), value));
        self
    }

    pub fn input(mut self, name: &str, input: InputOverride) -> Overrides {
        self.inputs.push((name.to_owned(), input));
        self
    }

    /// An input as a function of time.
    pub fn input_fn(self, name: &str, f: impl Fn(f64) -> f64 + Send + Sync + 'static) -> Overrides {
        self.input(name, InputOverride::Function(std::sync::Arc::new(f)))
    }

    pub fn initial(mut self, state: &str, value: f64) -> Overrides {
        self.initial.push((state.to_owned(), value));
        self
    }

    pub fn t_end(mut self, t: f64) -> Overrides {
        self.t_end = Some(t);
        self
    }

    pub fn method(mut self, method: Method) -> Overrides {
        self.method = Some(method);
        self
    }

    pub fn tolerances(mut self, rtol: f64, atol: f64) -> Overrides {
        self.rtol = Some(rtol);
        self.atol = Some(atol);
        self
    }

    pub fn output_step(mut self, step: f64) -> Overrides {
        self.output_step = Some(step);
        self
    }

    pub fn max_steps(mut self, steps: u64) -> Overrides {
        self.max_steps = Some(steps);
        self
    }

    /// The plan of `scenario` on `system` with every override applied, each name and
    /// value checked: the parameters set on `system` (for as long as the caller keeps
    /// them; [`Simulation::run_with`] restores them after its run), then the scenario
    /// planned with them, its inputs, initial values, end time and settings replaced,
    /// and the run bounded by `limits`.
    pub fn plan(
        &self,
        model: &Model,
        scenario: &str,
        system: &mut dyn HybridSystem,
        limits: &crate::Limits,
    ) -> Result<super::Plan, RunError> {
        self.set_parameters(system)?;
        let mut plan = plan(model, scenario, system)?;
        plan.settings.limits = *limits;
        for (name, input) in &self.inputs {
            let k = find(system.input_names(), name, NameKind::Input)?;
            plan.inputs
                .replace(k, input.function(), input.breakpoints(), input.slope());
        }
        let states: Vec<String> = system.modes()[plan.mode]
            .states
            .iter()
            .map(|s| s.name.clone())
            .collect();
        for (name, value) in &self.initial {
            let k = find(&states, name, NameKind::State)?;
            finite(NameKind::State, name, *value)?;
            plan.state[k] = *value;
        }
        self.apply_settings(&mut plan)?;
        Ok(plan)
    }

    /// The parameter overrides set on `system`, each name and value checked.
    pub fn set_parameters(&self, system: &mut dyn HybridSystem) -> Result<(), RunError> {
        if self.parameters.is_empty() {
            return Ok(());
        }
        let mut values = system.parameters().to_vec();
        for (name, value) in &self.parameters {
            let k = find(system.parameter_names(), name, NameKind::Parameter)?;
            finite(NameKind::Parameter, name, *value)?;
            values[k] = *value;
        }
        Ok(system.set_parameters(&values)?)
    }

    /// The model with these overrides written into it as its own values: the parameters',
    /// and `scenario`'s inputs, initial values and end time (what an exported FMU takes as
    /// its start values and default experiment). Each name is checked as a run checks it;
    /// an input given as a function of the caller's cannot be written down.
    pub fn written_into(&self, model: &Model, scenario: Option<&str>) -> Result<Model, RunError> {
        let mut model = model.clone();
        let names: Vec<String> = model.parameters.iter().map(|p| p.name.clone()).collect();
        for (name, value) in &self.parameters {
            let k = find(&names, name, NameKind::Parameter)?;
            finite(NameKind::Parameter, name, *value)?;
            model.parameters[k].value = *value;
        }
        let changes_scenario =
            !self.inputs.is_empty() || !self.initial.is_empty() || self.t_end.is_some();
        if !changes_scenario {
            return Ok(model);
        }
        let scenario = scenario.ok_or(RunError::NoScenario)?;
        let k = super::plan::scenario_index(&model, scenario)?;
        let inputs: Vec<String> = model.inputs.iter().map(|u| u.name.clone()).collect();
        let planned = &mut model.scenarios[k];
        for (name, input) in &self.inputs {
            find(&inputs, name, NameKind::Input)?;
            let function = match input {
                InputOverride::Constant(x) => crate::model::InputFunction::Constant(*x),
                InputOverride::Table(table) => {
                    crate::model::InputFunction::Table((**table).clone())
                }
                InputOverride::Function(_) => {
                    return Err(RunError::NotWritable { name: name.clone() });
                }
            };
            match planned.inputs.iter_mut().find(|(n, _)| n == name) {
                Some((_, slot)) => *slot = function,
                None => planned.inputs.push((name.clone(), function)),
            }
        }
        let started: Vec<String> = planned.initial.iter().map(|(n, _)| n.clone()).collect();
        for (name, value) in &self.initial {
            let k = find(&started, name, NameKind::State)?;
            finite(NameKind::State, name, *value)?;
            planned.initial[k].1 = *value;
        }
        if let Some(t) = self.t_end {
            planned.stop.t_end = end_time(t, planned.t_start)?;
        }
        Ok(model)
    }

    /// The solver settings and the end time into a plan, each checked (the parameters,
    /// inputs and initial values are [`Simulation::run_with`]'s to apply).
    pub fn apply_settings(&self, plan: &mut super::Plan) -> Result<(), RunError> {
        let positive = |setting: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(RunError::BadSetting { setting, value })
            }
        };
        if let Some(t) = self.t_end {
            plan.t_end = end_time(t, plan.t_start)?;
        }
        if let Some(m) = self.method {
            plan.settings.method = m;
        }
        if let Some(r) = self.rtol {
            plan.settings.rtol = positive("rtol", r)?;
        }
        if let Some(a) = self.atol {
            plan.settings.atol = positive("atol", a)?;
        }
        if let Some(step) = self.output_step {
            let step = positive("output_step", step)?;
            let span = plan.t_end - plan.t_start;
            let points = span / step + 1.0;
            let limit = plan.settings.limits.grid_points;
            if points > limit as f64 {
                return Err(RunError::GridPoints {
                    step,
                    points,
                    span,
                    limit,
                });
            }
            plan.settings = plan.settings.on_grid(step);
        }
        if let Some(steps) = self.max_steps {
            plan.settings.max_steps = steps;
        }
        Ok(())
    }
}

/// A mode switch or the stop, with mode names.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RunEvent {
    pub t: f64,
    /// The element that switched (a two-mode edge's id or a switch's name); `None` for
    /// the stop.
    pub element: Option<String>,
    pub from: String,
    pub to: String,
}

/// How much work a run took.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct RunStats {
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rate_evaluations: u64,
    /// Jacobian evaluations, each with a factorization (implicit methods only).
    pub factorizations: u64,
}

/// A finished run: time and every output by name, the mode at each sample, the events.
/// The samples are the output grid's when the run had one, else every accepted step's
/// and both sides of every event.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    scenario: String,
    output_names: Vec<String>,
    mode_names: Vec<String>,
    time: Vec<f64>,
    /// One column per output.
    columns: Vec<Vec<f64>>,
    modes: Vec<usize>,
    events: Vec<RunEvent>,
    stats: RunStats,
    trajectory: Trajectory,
}

impl Run {
    /// The run of `scenario` on `system` that gave `trajectory`.
    pub fn new(scenario: &str, system: &dyn HybridSystem, trajectory: Trajectory) -> Run {
        let output_names = system.output_names().to_vec();
        let mode_names: Vec<String> = system.modes().iter().map(|m| m.name.clone()).collect();
        let rows = trajectory.rows();
        let columns = (0..output_names.len())
            .map(|k| rows.iter().map(|r| r.outputs[k]).collect())
            .collect();
        let events = trajectory
            .events
            .iter()
            .map(|e| {
                let last = rows.last().map_or(0, |r| r.mode);
                let (element, from, to) = match &e.kind {
                    EventKind::Switch { element, from, to } => (Some(element.clone()), *from, *to),
                    EventKind::Stop => (None, last, last),
                };
                RunEvent {
                    t: e.t,
                    element,
                    from: mode_names[from].clone(),
                    to: mode_names[to].clone(),
                }
            })
            .collect();
        Run {
            scenario: scenario.to_owned(),
            time: rows.times().to_vec(),
            modes: rows.iter().map(|r| r.mode).collect(),
            columns,
            events,
            stats: RunStats {
                accepted_steps: trajectory.accepted_steps,
                rejected_steps: trajectory.rejected_steps,
                rate_evaluations: trajectory.rate_evaluations,
                factorizations: trajectory.factorizations,
            },
            output_names,
            mode_names,
            trajectory,
        }
    }

    pub fn scenario(&self) -> &str {
        &self.scenario
    }

    /// The sample times.
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// An output at every sample, by name.
    pub fn output(&self, name: &str) -> Option<&[f64]> {
        let k = self.output_names.iter().position(|n| n == name)?;
        Some(&self.columns[k])
    }

    /// An output at the end of the run.
    pub fn final_value(&self, name: &str) -> Option<f64> {
        self.output(name).and_then(|c| c.last().copied())
    }

    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }

    /// The mode's name at each sample.
    pub fn modes(&self) -> impl Iterator<Item = &str> + '_ {
        self.modes.iter().map(|&m| self.mode_names[m].as_str())
    }

    pub fn events(&self) -> &[RunEvent] {
        &self.events
    }

    pub fn stats(&self) -> RunStats {
        self.stats
    }

    /// Everything the integrator recorded: the grid, the events and the ends for a run
    /// on a grid ([`super::Settings::on_grid`]), else every accepted step too.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The run taken apart, its columns moved out (for a caller that hands them on, as
    /// the Python package does into numpy, without copying them).
    pub fn into_parts(self) -> RunParts {
        RunParts {
            output_names: self.output_names,
            mode_names: self.mode_names,
            time: self.time,
            columns: self.columns,
            modes: self.modes,
            events: self.events,
            stats: self.stats,
        }
    }
}

/// A [`Run`]'s samples by column: `columns[k]` is output `output_names[k]` at each time
/// of `time`, and `modes[i]` indexes `mode_names`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RunParts {
    pub output_names: Vec<String>,
    pub mode_names: Vec<String>,
    pub time: Vec<f64>,
    pub columns: Vec<Vec<f64>>,
    pub modes: Vec<usize>,
    pub events: Vec<RunEvent>,
    pub stats: RunStats,
}
