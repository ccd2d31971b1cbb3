//! A run: the [`Integrator`] steps a hybrid system with one method (a [`Stepper`]),
//! controls the step size, watches the guards and the stop rule on every accepted step
//! ([`events`]), switches modes where they fire ([`switch`], by the rules of
//! [`super::switching`]) and samples the output grid ([`grid`]). The three are parts of
//! the integrator, each in a file of its own; they use it, and nothing outside it uses them.

mod events;
mod grid;
mod switch;

use super::control::{Scale, StepControl, initial_step};
use super::method::{Problem, Stepper, WithStepper};
use super::{HybridSystem, InputSlopes, Method, ModeInfo, SimError, SystemError, Trajectory};
use events::Watch;
use grid::OutputGrid;
use std::fmt;
use std::mem::take;

/// Stop early when an output crosses a threshold.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct StopRule {
    /// Index into the system's outputs.
    pub output: usize,
    pub threshold: f64,
    /// Stop when the output rises to the threshold (`>=`), or falls to it (`<=`).
    pub rising: bool,
    pub description: String,
}

impl StopRule {
    pub fn new(output: usize, threshold: f64, rising: bool, description: &str) -> StopRule {
        StopRule {
            output,
            threshold,
            rising,
            description: description.to_owned(),
        }
    }

    /// Whether the rule holds for the outputs `out`.
    pub fn holds(&self, out: &[f64]) -> bool {
        let v = out[self.output] - self.threshold;
        (self.rising && v >= 0.0) || (!self.rising && v <= 0.0)
    }
}

/// Everything one run needs besides the system.
#[non_exhaustive]
pub struct RunSetup<'a> {
    pub t_start: f64,
    pub t_end: f64,
    pub mode: usize,
    /// The initial state, in the initial mode's state order.
    pub state: Vec<f64>,
    /// The inputs at time t, in the system's input order.
    pub inputs: &'a dyn Fn(f64, &mut [f64]),
    /// Where given, every input is affine in time between breakpoints with these slopes:
    /// the run evaluates `inputs` once per segment and follows the slopes inside it,
    /// instead of evaluating every input's function at every stage.
    pub input_slopes: Option<&'a InputSlopes>,
    pub stop: Option<StopRule>,
    pub settings: Settings,
    /// Times inside the run where an input jumps or changes slope, in increasing order:
    /// every step ends on one rather than across it, and the inputs are evaluated from
    /// the left up to it.
    pub breakpoints: Vec<f64>,
    /// Inputs given by tables that do not hold their end values: the run must lie within.
    pub tables: Vec<TableSpan>,
}

/// The times an input's table covers.
#[derive(Debug, Clone, PartialEq)]
pub struct TableSpan {
    pub input: String,
    pub first: f64,
    pub last: f64,
}

impl<'a> RunSetup<'a> {
    /// A run from `t_start` to `t_end` in `mode` from `state`, with the default settings
    /// and no stop rule.
    pub fn new(
        t_start: f64,
        t_end: f64,
        mode: usize,
        state: Vec<f64>,
        inputs: &'a dyn Fn(f64, &mut [f64]),
    ) -> RunSetup<'a> {
        RunSetup {
            t_start,
            t_end,
            mode,
            state,
            inputs,
            input_slopes: None,
            stop: None,
            settings: Settings::default(),
            breakpoints: Vec::new(),
            tables: Vec::new(),
        }
    }
}

impl fmt::Debug for RunSetup<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RunSetup")
            .field("t_start", &self.t_start)
            .field("t_end", &self.t_end)
            .field("mode", &self.mode)
            .field("state", &self.state)
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

/// How to integrate: the method, its tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Settings {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    pub max_steps: u64,
    /// Also sample the outputs on this fixed grid (dense output between steps).
    pub output_step: Option<f64>,
    /// Store the outputs at every accepted step (the default). Without, the trajectory's
    /// samples are the start, both sides of every event and the end, and a step in a mode
    /// without guards or a stop rule to watch evaluates no outputs at all: for a run
    /// whose output grid is all that is wanted.
    pub step_samples: bool,
    /// The sizes the run may reach: its steps, its grid, the values it stores.
    pub limits: crate::Limits,
}

impl Default for Settings {
    /// A scenario's defaults (see [`crate::Solver`]).
    fn default() -> Settings {
        Settings::from(&crate::Solver::default())
    }
}

impl From<&crate::Solver> for Settings {
    /// A scenario's solver table as a run's settings: on its grid when it has one
    /// ([`Settings::on_grid`]).
    fn from(solver: &crate::Solver) -> Settings {
        let settings = Settings {
            method: solver.method,
            rtol: solver.rtol,
            atol: solver.atol,
            max_steps: solver.max_steps,
            output_step: None,
            step_samples: true,
            limits: crate::Limits::default(),
        };
        match solver.output_step {
            Some(step) => settings.on_grid(step),
            None => settings,
        }
    }
}

impl Settings {
    pub fn new(method: Method, rtol: f64, atol: f64) -> Settings {
        Settings {
            method,
            rtol,
            atol,
            ..Settings::default()
        }
    }

    pub fn with_max_steps(mut self, steps: u64) -> Settings {
        self.max_steps = steps;
        self
    }

    /// The run bounded by `limits` instead of the defaults.
    pub fn within(mut self, limits: crate::Limits) -> Settings {
        self.limits = limits;
        self
    }

    pub fn with_output_step(mut self, step: f64) -> Settings {
        self.output_step = Some(step);
        self
    }

    /// No sample at every accepted step ([`Settings::step_samples`]).
    pub fn without_step_samples(mut self) -> Settings {
        self.step_samples = false;
        self
    }

    /// Samples the outputs every `step` and keeps no sample per step: a run on a grid
    /// stores the grid, both sides of every event and its two ends, all a caller reading
    /// its rows ([`Trajectory::rows`]) sees. A scenario's grid, a run's `output_step`
    /// override and the command line's `--output-step` are all this.
    pub fn on_grid(self, step: f64) -> Settings {
        self.with_output_step(step).without_step_samples()
    }
}

impl<'a> RunSetup<'a> {
    pub fn with_settings(mut self, settings: Settings) -> RunSetup<'a> {
        self.settings = settings;
        self
    }

    pub fn with_stop(mut self, stop: StopRule) -> RunSetup<'a> {
        self.stop = Some(stop);
        self
    }

    /// The inputs' slopes, for inputs affine between breakpoints ([`RunSetup::input_slopes`]).
    pub fn with_input_slopes(mut self, slopes: &'a InputSlopes) -> RunSetup<'a> {
        self.input_slopes = Some(slopes);
        self
    }
}

/// Integrates a hybrid system from `setup` until `t_end` or the stop rule. The run is
/// compiled for the system's type: a caller that has the concrete system (generated
/// code, [`super::Simulation`]) gets one with its right-hand side inlined into the
/// method's stages; `&mut dyn HybridSystem` gets one run for every system.
pub fn simulate<S: HybridSystem + ?Sized>(
    system: &mut S,
    setup: &RunSetup<'_>,
) -> Result<Trajectory, SimError> {
    /// The run, once its method's stepper is made.
    struct Run<'s, 'a, S: ?Sized> {
        system: &'s mut S,
        setup: &'s RunSetup<'a>,
    }
    impl<S: HybridSystem + ?Sized> WithStepper for Run<'_, '_, S> {
        type Output = Result<Trajectory, SimError>;
        fn with<St: Stepper>(self, stepper: St) -> Self::Output {
            Integrator::new(self.system, self.setup, stepper)?.run()
        }
    }
    let widest = system.modes().iter().map(|m| m.states.len()).max();
    let n = setup.state.len();
    let work = Run { system, setup };
    setup
        .settings
        .method
        .with_stepper(n, widest.unwrap_or(n), work)
}

/// Where a run stands between steps.
struct Position {
    mode: usize,
    t: f64,
    y: Vec<f64>,
    /// Switches since time last advanced (chattering is more than a few).
    switches: super::switching::SwitchCount,
}

/// What a step attempt leads to.
enum Flow {
    Continue,
    Stopped,
}

/// One run in progress: the problem, the method, where it stands, what it has found.
struct Integrator<'s, 'a, St, S: ?Sized> {
    problem: Problem<'s, 'a, S>,
    setup: &'s RunSetup<'a>,
    n_out: usize,
    stepper: St,
    at: Position,
    trajectory: Trajectory,
    /// Outputs and guards at the last point evaluated.
    out: Vec<f64>,
    /// Outputs and guards at the current step's start and end.
    before: Vec<f64>,
    after: Vec<f64>,
    /// q̇ at the step's start and end, and scratch for points inside it.
    f0: Vec<f64>,
    f1: Vec<f64>,
    scratch: Vec<f64>,
    scratch_rate: Vec<f64>,
    grid: OutputGrid,
    /// The outputs and guards at a grid point.
    grid_out: Vec<f64>,
    watches: Vec<Watch>,
    control: StepControl,
    /// The most samples the run may store (the `stored_values` limit over the outputs).
    max_samples: usize,
}

impl<'s, 'a, St: Stepper, S: HybridSystem + ?Sized> Integrator<'s, 'a, St, S> {
    fn new(
        system: &'s mut S,
        setup: &'s RunSetup<'a>,
        stepper: St,
    ) -> Result<Integrator<'s, 'a, St, S>, SimError> {
        let modes = system.modes();
        let Some(first) = modes.get(setup.mode) else {
            return Err(SimError::NoSuchMode(setup.mode));
        };
        if setup.state.len() != first.states.len() {
            return Err(SimError::InitialState {
                mode: first.name.clone(),
                expected: first.states.len(),
                got: setup.state.len(),
            });
        }
        if setup.t_end.is_nan() || setup.t_start.is_nan() || setup.t_end <= setup.t_start {
            return Err(SimError::TimeSpan {
                t_start: setup.t_start,
                t_end: setup.t_end,
            });
        }
        if let Some(table) = setup
            .tables
            .iter()
            .find(|s| setup.t_start < s.first || setup.t_end > s.last)
        {
            return Err(SimError::BeyondTable {
                input: table.input.clone(),
                first: table.first,
                last: table.last,
                t_start: setup.t_start,
                t_end: setup.t_end,
            });
        }
        let (rtol, atol) = (setup.settings.rtol, setup.settings.atol);
        if rtol.is_nan() || atol.is_nan() || rtol <= 0.0 || atol <= 0.0 {
            return Err(SimError::Tolerance { rtol, atol });
        }
        let grid = OutputGrid::new(setup);
        check_sizes(setup, &grid, system.output_names().len())?;
        let n = setup.state.len();
        let guards = modes.iter().map(|m| m.guards.len()).max().unwrap_or(0);
        stepper
            .supports(system)
            .map_err(|source| SimError::Unsupported {
                method: setup.settings.method,
                source,
            })?;
        let control = StepControl::new(stepper.error_exponent(), stepper.control_memory());
        let n_out = system.output_names().len();
        Ok(Integrator {
            problem: Problem::new(system, setup.inputs, setup.input_slopes),
            setup,
            n_out,
            stepper,
            at: Position {
                mode: setup.mode,
                t: setup.t_start,
                y: setup.state.clone(),
                switches: Default::default(),
            },
            trajectory: Trajectory::with_room(grid.points(), n_out, setup.settings.step_samples),
            out: vec![0.0; n_out + guards],
            before: Vec::new(),
            after: Vec::new(),
            f0: vec![0.0; n],
            f1: vec![0.0; n],
            scratch: vec![0.0; n],
            scratch_rate: vec![0.0; n],
            grid,
            grid_out: vec![0.0; n_out + guards],
            watches: Vec::new(),
            control,
            max_samples: usize::try_from(
                setup.settings.limits.stored_values / (n_out.max(1) as u64),
            )
            .unwrap_or(usize::MAX),
        })
    }

    fn run(mut self) -> Result<Trajectory, SimError> {
        let t = self.at.t;
        self.problem.start_segment(t, self.next_breakpoint(t));
        self.before = self.enter_mode(None)?;
        self.after = self.before.clone();
        if self
            .setup
            .stop
            .as_ref()
            .is_some_and(|r| r.holds(&self.before))
        {
            let outputs = self.before[..self.n_out].to_vec();
            self.push_stop(outputs);
            return Ok(self.finish());
        }
        let start_outputs = self.before[..self.n_out].to_vec();
        while let Some(g) = self.grid.next_until(self.at.t) {
            self.trajectory.grid.push(g, self.at.mode, &start_outputs);
        }
        let mut h = self.first_step();
        while self.at.t < self.setup.t_end {
            let attempts = self.trajectory.accepted_steps + self.trajectory.rejected_steps;
            if attempts >= self.setup.settings.max_steps {
                return Err(SimError::TooManySteps {
                    steps: self.setup.settings.max_steps,
                    t: self.at.t,
                    mode: self.mode_name(self.at.mode),
                    state: self.at.y.clone(),
                });
            }
            if let Flow::Stopped = self.attempt(&mut h)? {
                break;
            }
        }
        if !self.setup.settings.step_samples {
            self.push_end_sample()?;
        }
        Ok(self.finish())
    }

    /// The trajectory as the run leaves it, holding no more room than its samples need
    /// (a run its stop rule ended early leaves much of its grid's room unused).
    fn finish(mut self) -> Trajectory {
        self.trajectory.samples.shrink_to_fit();
        self.trajectory.grid.shrink_to_fit();
        self.trajectory
    }

    /// The sample where the run ended, unless an event already stored it.
    fn push_end_sample(&mut self) -> Result<(), SimError> {
        let (mode, t) = (self.at.mode, self.at.t);
        if self.trajectory.last().t == t {
            return Ok(());
        }
        let (mut y, mut rate) = (take(&mut self.scratch), take(&mut self.scratch_rate));
        y.copy_from_slice(&self.at.y);
        rate.copy_from_slice(self.stepper.start_rate());
        let watched = self.watch(mode, t, &y, &rate);
        (self.scratch, self.scratch_rate) = (y, rate);
        watched?;
        self.trajectory
            .samples
            .push(t, mode, &self.out[..self.n_out]);
        Ok(())
    }

    /// One step attempt of size `h` (adapted in place): rejected, or accepted up to the
    /// first event inside it.
    fn attempt(&mut self, h: &mut f64) -> Result<Flow, SimError> {
        let (t, mode) = (self.at.t, self.at.mode);
        let h_min = 16.0 * f64::EPSILON * t.abs().max(1.0);
        *h = h.min(self.setup.t_end.min(self.problem.segment_end) - t);
        let stepped = self
            .stepper
            .step(&mut self.problem, mode, t, &self.at.y, *h);
        if let Err(source @ SystemError::Unsupported(_)) = stepped {
            return Err(SimError::Unsupported {
                method: self.setup.settings.method,
                source,
            });
        }
        self.trajectory.rate_evaluations += self.stepper.evaluations();
        self.trajectory.factorizations += self.stepper.factorizations();
        let finite = stepped.is_ok()
            && self.stepper.y_new().iter().all(|v| v.is_finite())
            && self.stepper.error().iter().all(|v| v.is_finite());
        if !finite {
            *h = self.control.failed(*h);
            self.trajectory.rejected_steps += 1;
            if *h < h_min {
                return Err(SimError::NonFinite {
                    t,
                    mode: self.mode_name(mode),
                    state: self.stepper.y_new().to_vec(),
                });
            }
            return Ok(Flow::Continue);
        }
        let settings = &self.setup.settings;
        let err = error_norm(
            &self.at.y,
            self.stepper.y_new(),
            self.stepper.error(),
            settings.rtol,
            settings.atol,
        );
        if err > 1.0 {
            self.trajectory.rejected_steps += 1;
            *h = self.control.next(*h, err);
            if *h < h_min {
                return Err(SimError::StepUnderflow {
                    t,
                    h: *h,
                    mode: self.mode_name(mode),
                    state: self.at.y.clone(),
                });
            }
            return Ok(Flow::Continue);
        }
        self.accepted(*h, err).map(|(flow, next)| {
            *h = next;
            flow
        })
    }

    /// The first step's size, from the problem's scales at the start (one rate
    /// evaluation of an Euler probe).
    fn first_step(&mut self) -> f64 {
        let settings = &self.setup.settings;
        let largest = self.setup.t_end - self.setup.t_start;
        let (t, mode) = (self.at.t, self.at.mode);
        // The step's own buffers are free before the first step.
        let (mut f0, mut probe_state) = (take(&mut self.f0), take(&mut self.scratch));
        f0.copy_from_slice(self.stepper.start_rate());
        let scale = Scale::new(&self.at.y, &f0, settings.rtol, settings.atol);
        let probe = scale.euler_probe(largest).min(self.problem.segment_end - t);
        for ((state, y), f) in probe_state.iter_mut().zip(&self.at.y).zip(&f0) {
            *state = y + probe * f;
        }
        let mut f1 = take(&mut self.scratch_rate);
        let rated = self.rate_at(mode, t + probe, &probe_state, &mut f1);
        let h = rated.map(|()| {
            initial_step(
                &scale,
                probe,
                &f0,
                &f1,
                1.0 / self.stepper.error_exponent(),
                largest,
            )
        });
        (self.f0, self.scratch, self.scratch_rate) = (f0, probe_state, f1);
        // A probe that leaves the finite numbers says nothing; the step control finds a size.
        h.ok()
            .filter(|h| h.is_finite() && *h > 0.0)
            .unwrap_or(probe)
    }

    /// An accepted step of size `h` and error `err` from the current position: its end
    /// evaluated, the first event inside it found, the grid inside it sampled, then the
    /// position moved to its end or to the event. Returns what follows and the next step
    /// size (the step-size law's unless an event cut the step short).
    fn accepted(&mut self, h: f64, err: f64) -> Result<(Flow, f64), SimError> {
        let (t, mode) = (self.at.t, self.at.mode);
        // The rate at the new point (the last stage of an FSAL pair).
        match self.stepper.end_rate() {
            Some(end) => self.f1.copy_from_slice(end),
            None => {
                self.trajectory.rate_evaluations += 1;
                let y_new = self.stepper.y_new();
                if let Err(e) = self.problem.rate(mode, t + h, y_new, &mut self.f1) {
                    return Err(failure(self.modes(), e, t + h, mode, y_new));
                }
            }
        }
        // The law after the rate at the new point, not before: neither reads the other,
        // so the processor works out the next size while it waits on the rate.
        let next = self.stepper.next_size(h, self.control.next(h, err));
        self.f0.copy_from_slice(self.stepper.start_rate());
        // A mode without guards is never left, so with nothing watched and no sample
        // stored here, no one reads the outputs at the step's end.
        let sampled = self.setup.settings.step_samples;
        let watched = !self.modes()[mode].guards.is_empty() || self.setup.stop.is_some();
        if sampled || watched {
            let y_new = self.stepper.y_new();
            if let Err(e) = self
                .problem
                .outputs(mode, t + h, y_new, &self.f1, &mut self.out)
            {
                return Err(failure(self.modes(), e, t + h, mode, y_new));
            }
            self.after.copy_from_slice(&self.out);
        }
        let first = if watched {
            self.first_crossing(t, h, mode)?
        } else {
            None
        };
        let step_end = first.map_or(t + h, |(te, _)| te);
        self.sample_grid_in_step(t, h, mode, step_end)?;
        let Some((t_event, watch)) = first else {
            if sampled && self.trajectory.samples.len() >= self.max_samples {
                return Err(self.too_many_samples());
            }
            let at_breakpoint = t + h >= self.problem.segment_end;
            self.at.t = if at_breakpoint {
                self.problem.segment_end
            } else {
                t + h
            };
            self.at.y.copy_from_slice(self.stepper.y_new());
            self.stepper.start_rate_mut().copy_from_slice(&self.f1);
            std::mem::swap(&mut self.before, &mut self.after);
            self.trajectory.accepted_steps += 1;
            if sampled {
                self.trajectory
                    .samples
                    .push(self.at.t, mode, &self.before[..self.n_out]);
            }
            self.at.switches.advanced();
            if at_breakpoint {
                self.past_breakpoint()?;
            }
            return Ok((Flow::Continue, next));
        };
        let flow = self.event(t, t_event, watch)?;
        Ok((flow, h))
    }

    /// The first breakpoint after `t`, or infinity.
    fn next_breakpoint(&self, t: f64) -> f64 {
        let breakpoints = &self.setup.breakpoints;
        breakpoints
            .get(breakpoints.partition_point(|&b| b <= t))
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// Having stepped onto a breakpoint: the next segment begins, and the next step starts
    /// from the rate with the inputs' values after it.
    fn past_breakpoint(&mut self) -> Result<(), SimError> {
        let (mode, t) = (self.at.mode, self.at.t);
        self.problem.start_segment(t, self.next_breakpoint(t));
        let (y, mut f0) = (self.at.y.clone(), take(&mut self.f0));
        let rated = self.rate_at(mode, t, &y, &mut f0);
        self.stepper.start_rate_mut().copy_from_slice(&f0);
        self.f0 = f0;
        rated
    }

    /// q̇ at a point, counted; a singular mass matrix there ends the run.
    fn rate_at(&mut self, mode: usize, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), SimError> {
        self.trajectory.rate_evaluations += 1;
        self.problem
            .rate(mode, t, y, out)
            .map_err(|e| failure(self.modes(), e, t, mode, y))
    }

    /// The outputs and guards at a point (q̇ given), into `self.out`.
    fn watch(&mut self, mode: usize, t: f64, y: &[f64], qdot: &[f64]) -> Result<(), SimError> {
        let mut out = take(&mut self.out);
        let result = self.problem.outputs(mode, t, y, qdot, &mut out);
        self.out = out;
        result.map_err(|e| failure(self.modes(), e, t, mode, y))
    }

    fn too_many_samples(&self) -> SimError {
        let stored = (self.trajectory.samples.len() as u64 + 1) * self.n_out.max(1) as u64;
        let limits = &self.setup.settings.limits;
        let over = limits
            .check(
                "stored_values",
                format!(
                    "the values the run has stored by t = {} (samples times outputs)",
                    self.at.t
                ),
                stored.max(limits.stored_values + 1),
            )
            .expect_err("over the limit");
        SimError::OverLimit(over)
    }

    /// The system's modes, read through it (a run does not copy their names).
    fn modes(&self) -> &[ModeInfo] {
        self.problem.system.modes()
    }

    fn mode_name(&self, mode: usize) -> String {
        self.modes()[mode].name.clone()
    }

    fn push_stop(&mut self, outputs: Vec<f64>) {
        self.trajectory.events.push(super::Event {
            t: self.at.t,
            kind: super::EventKind::Stop,
            outputs,
        });
    }
}

/// The sizes a run is asked for, against the limits, before it starts: the steps, the
/// output grid's points and the values they store.
fn check_sizes(setup: &RunSetup<'_>, grid: &OutputGrid, outputs: usize) -> Result<(), SimError> {
    let limits = &setup.settings.limits;
    limits.check(
        "steps",
        "the steps a run may take (max_steps)",
        setup.settings.max_steps,
    )?;
    if let Some(step) = setup.settings.output_step {
        if !(step.is_finite() && step > 0.0) {
            return Err(SimError::BadOutputStep(step));
        }
        let points = grid.points();
        limits.check("grid_points", "the output grid's number of points", points)?;
        limits.check(
            "stored_values",
            "the values the output grid stores (points times outputs)",
            points.saturating_mul(outputs as u64),
        )?;
    }
    Ok(())
}

/// A system failure as the run's error, with where it stood.
fn failure(modes: &[ModeInfo], e: SystemError, t: f64, mode: usize, y: &[f64]) -> SimError {
    let mode = modes[mode].name.clone();
    match e {
        SystemError::SingularMass => SimError::SingularMass {
            t,
            mode,
            state: y.to_vec(),
        },
        source => SimError::System { t, mode, source },
    }
}

/// The step's error in units of the tolerances at the larger of its two ends (both
/// finite: the step was checked first).
fn error_norm(y: &[f64], y_new: &[f64], error: &[f64], rtol: f64, atol: f64) -> f64 {
    let scales = y
        .iter()
        .zip(y_new)
        .map(|(a, b)| atol + rtol * super::control::larger(a.abs(), b.abs()));
    super::control::rms(error.iter().copied().zip(scales))
}
