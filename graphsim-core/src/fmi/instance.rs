//! One FMU instance: the FMI 3.0 state machine over a hybrid system, in safe Rust. The
//! C functions ([`super::abi`]) check pointers and lengths and come here.

mod derivatives;
mod state;
mod step;
mod values;

pub use state::Snapshot;

use super::layout::{Layout, Role};
use crate::sim::switching::{SwitchCount, inconsistent_guard, state_by_name, switch_target};
use crate::sim::{HybridSystem, InputPlan, Settings, SwitchPoint, plan};

/// An FMI status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Why a call failed: its status and the message the importer's logger gets.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub status: Status,
    pub message: String,
}

impl Failure {
    pub fn error(message: impl Into<String>) -> Failure {
        Failure {
            status: Status::Error,
            message: message.into(),
        }
    }
}

impl<E: std::fmt::Display> From<E> for Failure
where
    E: std::error::Error,
{
    fn from(e: E) -> Failure {
        Failure::error(e.to_string())
    }
}

pub type Outcome<T = ()> = Result<T, Failure>;

/// Which interfaces an FMU binary offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interfaces {
    pub model_exchange: bool,
    pub co_simulation: bool,
}

/// What an FMU crate gives the runtime (`graphsim_codegen`'s exporter writes it).
#[derive(Debug)]
pub struct Definition {
    /// The instantiation token of the model description.
    pub token: &'static str,
    pub interfaces: Interfaces,
    /// A simulator with the model's parameters.
    pub make: fn() -> Box<dyn HybridSystem + Send>,
    /// The model the simulator was generated from (its `ORIGIN` and `MODEL`).
    pub origin: &'static str,
    pub model: &'static str,
    /// The scenario whose initial state, initial modes and solver the FMU starts from.
    pub scenario: Option<&'static str>,
    /// The scenario's inputs are functions of time inside the FMU, not FMI inputs.
    pub bake_inputs: bool,
}

/// The interface an instance was made for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    ModelExchange,
    CoSimulation {
        event_mode_used: bool,
        early_return_allowed: bool,
    },
}

/// Where an instance is in the FMI state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialization,
    Event,
    ContinuousTime,
    Step,
    Terminated,
}

/// The importer's logger.
#[derive(Clone, Copy)]
pub struct Logger {
    pub callback: Option<LogCallback>,
    /// The importer's instance environment pointer (its address; handed back as is).
    pub environment: usize,
    pub on: bool,
}

/// `fmi3LogMessageCallback`.
pub type LogCallback = extern "C" fn(
    environment: *mut std::ffi::c_void,
    status: i32,
    category: *const std::ffi::c_char,
    message: *const std::ffi::c_char,
);

impl Logger {
    /// Errors always reach the importer; everything else only while logging is on.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        let Some(callback) = self.callback else {
            return;
        };
        if !self.on && status < Status::Error {
            return;
        }
        let clean = |s: &str| std::ffi::CString::new(s.replace('\0', " ")).unwrap_or_default();
        let (category, message) = (clean(category), clean(message));
        callback(
            std::ptr::with_exposed_provenance_mut(self.environment),
            status as i32,
            category.as_ptr(),
            message.as_ptr(),
        );
    }
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger").field("on", &self.on).finish()
    }
}

/// What the instance derived at its current point (time, states, inputs, mode).
#[derive(Debug, Clone, Default)]
struct Point {
    /// The derivative of every continuous state.
    derivatives: Vec<f64>,
    /// The system's outputs, then the mode's guards.
    outputs: Vec<f64>,
}

/// The results of `fmi3UpdateDiscreteStates` that can be other than false.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteUpdate {
    pub values_changed: bool,
    pub next_event: Option<f64>,
}

/// The results of `fmi3DoStep`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub early_return: bool,
    pub last_time: f64,
}

/// One FMU instance.
pub struct Instance {
    pub name: String,
    pub kind: Kind,
    pub logger: Logger,
    pub phase: Phase,
    /// A call panicked inside graphsim: the instance can only be freed.
    pub broken: bool,
    /// The FMU states the importer holds, by handle.
    pub snapshots: std::collections::BTreeMap<usize, Snapshot>,
    definition: &'static Definition,
    system: Box<dyn HybridSystem + Send>,
    layout: Layout,
    /// The scenario's inputs, when they are baked in.
    baked: Option<InputPlan>,
    /// Where the scenario's inputs change slope or jump (time events).
    breakpoints: Vec<f64>,
    initial_mode: usize,
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    mode: usize,
    settings: Settings,
    switches: SwitchCount,
    point: Option<Point>,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("phase", &self.phase)
            .field("t", &self.t)
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

impl Instance {
    /// A new instance in the Instantiated phase, its values the start values.
    pub fn new(
        definition: &'static Definition,
        name: String,
        kind: Kind,
        logger: Logger,
    ) -> Outcome<Instance> {
        let system = (definition.make)();
        let layout = Layout::of(&*system);
        let n = layout.states.len();
        let mut instance = Instance {
            name,
            kind,
            logger,
            phase: Phase::Instantiated,
            broken: false,
            snapshots: Default::default(),
            definition,
            u: vec![0.0; system.input_names().len()],
            system,
            layout,
            baked: None,
            breakpoints: Vec::new(),
            initial_mode: 0,
            t: 0.0,
            x: vec![0.0; n],
            mode: 0,
            settings: Settings::default(),
            switches: SwitchCount::default(),
            point: None,
        };
        instance.start_from_scenario()?;
        Ok(instance)
    }

    /// The scenario's initial mode, state, solver and (when baked) inputs.
    fn start_from_scenario(&mut self) -> Outcome {
        let Some(scenario) = self.definition.scenario else {
            return Ok(());
        };
        let model = crate::sim::embedded_model(self.definition.origin, self.definition.model)?;
        let plan = plan(&model, scenario, &*self.system)?;
        self.initial_mode = plan.mode;
        self.mode = plan.mode;
        self.t = plan.t_start;
        self.layout.scatter(plan.mode, &plan.state, &mut self.x);
        self.settings = plan.settings;
        if self.definition.bake_inputs {
            self.breakpoints = breakpoints(&model, scenario);
            self.baked = Some(plan.inputs);
        }
        Ok(())
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    fn is_model_exchange(&self) -> bool {
        self.kind == Kind::ModelExchange
    }

    fn expect_phase(&self, function: &str, allowed: &[Phase]) -> Outcome {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "{function} is not allowed in {:?} mode (allowed in: {allowed:?})",
                self.phase
            )))
        }
    }

    /// Whether a co-simulation instance may return early from a step, or the error for
    /// a co-simulation function called on a model-exchange instance.
    fn expect_co_simulation(&self, function: &str) -> Outcome<bool> {
        match self.kind {
            Kind::CoSimulation {
                early_return_allowed,
                ..
            } => Ok(early_return_allowed),
            Kind::ModelExchange => Err(Failure::error(format!(
                "{function} is a co-simulation function; this instance is for model exchange"
            ))),
        }
    }

    fn expect_model_exchange(&self, function: &str) -> Outcome {
        if self.is_model_exchange() {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "{function} is a model-exchange function; this instance is for co-simulation"
            )))
        }
    }

    fn role(&self, value_reference: u32) -> Outcome<Role> {
        self.layout.role(value_reference).ok_or_else(|| {
            Failure::error(format!(
                "no variable has value reference {value_reference} (the FMU's run from 0 to {})",
                self.layout.roles.len() - 1
            ))
        })
    }

    fn inputs_at(&self, t: f64) -> Vec<f64> {
        let mut u = vec![0.0; self.u.len()];
        inputs_over_time(&self.u, self.baked.as_ref())(t, &mut u);
        u
    }

    // --- evaluation ---------------------------------------------------------------

    /// The derivatives and outputs at the current point, computed once per point.
    fn evaluated(&mut self) -> Outcome<&Point> {
        if self.point.is_none() {
            let u = self.inputs_at(self.t);
            // Taken out for the call (evaluate borrows the instance), put back whatever it gives.
            let x = std::mem::take(&mut self.x);
            let point = self.evaluate(self.mode, self.t, &x, &u);
            self.x = x;
            self.point = Some(point?);
        }
        Ok(self.point.as_ref().expect("evaluated above"))
    }

    /// The rate and outputs of `mode` at a point, with the derivatives of the states
    /// the mode does not have.
    fn evaluate(&mut self, mode: usize, t: f64, x: &[f64], u: &[f64]) -> Outcome<Point> {
        let (qdot, outputs) = self.mode_point(mode, t, x, u)?;
        let mut derivatives = vec![0.0; x.len()];
        self.layout.scatter(mode, &qdot, &mut derivatives);
        for h in 0..self.layout.held[mode].len() {
            let j = self.layout.held[mode][h];
            derivatives[j] = self.held_rate(mode, t, x, u, &derivatives, j)?;
        }
        Ok(Point {
            derivatives,
            outputs,
        })
    }

    /// q̇ and the outputs (then the guards) of `mode` at a point of the continuous states.
    fn mode_point(
        &mut self,
        mode: usize,
        t: f64,
        x: &[f64],
        u: &[f64],
    ) -> Outcome<(Vec<f64>, Vec<f64>)> {
        let q = self.layout.gather(mode, x);
        let mut qdot = vec![0.0; q.len()];
        self.system.rate(mode, t, &q, u, &mut qdot)?;
        let guards = self.system.modes()[mode].guards.len();
        let mut outputs = vec![0.0; self.system.output_names().len() + guards];
        self.system.outputs(mode, t, &q, &qdot, u, &mut outputs)?;
        Ok((qdot, outputs))
    }

    /// The rate of a state the mode holds by a constraint (a locked clutch's speed): the
    /// central difference of its output along the mode's flow. Exactly zero where the
    /// constraint holds it constant, as a one-way clutch to the ground does.
    fn held_rate(
        &mut self,
        mode: usize,
        t: f64,
        x: &[f64],
        u: &[f64],
        derivatives: &[f64],
        j: usize,
    ) -> Outcome<f64> {
        let Some(k) = self.layout.state_outputs[j] else {
            return Ok(0.0);
        };
        let delta = f64::EPSILON.cbrt() * t.abs().max(1.0);
        let mut side = |sign: f64| -> Outcome<f64> {
            let moved: Vec<f64> = x
                .iter()
                .zip(derivatives)
                .map(|(v, d)| v + sign * delta * d)
                .collect();
            let time = t + sign * delta;
            let mut inputs = vec![0.0; u.len()];
            inputs_over_time(u, self.baked.as_ref())(time, &mut inputs);
            Ok(self.mode_point(mode, time, &moved, &inputs)?.1[k])
        };
        let (ahead, behind) = (side(1.0)?, side(-1.0)?);
        Ok((ahead - behind) / (2.0 * delta))
    }

    // --- the state machine ----------------------------------------------------------

    pub fn enter_initialization(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        _stop: Option<f64>,
    ) -> Outcome {
        self.expect_phase("fmi3EnterInitializationMode", &[Phase::Instantiated])?;
        if !start.is_finite() {
            return Err(Failure::error(format!("the start time cannot be {start}")));
        }
        if let Some(tol) = tolerance.filter(|_| !self.is_model_exchange()) {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(Failure::error(format!("the tolerance cannot be {tol}")));
            }
            self.settings.rtol = tol;
        }
        self.t = start;
        self.point = None;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// Ends initialization in the scenario's (or the default) mode, left at once while it
    /// does not hold, as graphsim's runner enters a run's first mode.
    pub fn exit_initialization(&mut self) -> Outcome {
        self.expect_phase("fmi3ExitInitializationMode", &[Phase::Initialization])?;
        self.mode = self.initial_mode;
        self.point = None;
        self.settle(false)?;
        self.hold_to_outputs()?;
        self.phase = match self.kind {
            Kind::ModelExchange
            | Kind::CoSimulation {
                event_mode_used: true,
                ..
            } => Phase::Event,
            Kind::CoSimulation { .. } => Phase::Step,
        };
        Ok(())
    }

    pub fn enter_event_mode(&mut self) -> Outcome {
        let from = match self.kind {
            Kind::ModelExchange => Phase::ContinuousTime,
            Kind::CoSimulation { .. } => Phase::Step,
        };
        self.expect_phase("fmi3EnterEventMode", &[from, Phase::Event])?;
        self.phase = Phase::Event;
        Ok(())
    }

    pub fn enter_continuous_time(&mut self) -> Outcome {
        self.expect_model_exchange("fmi3EnterContinuousTimeMode")?;
        self.expect_phase("fmi3EnterContinuousTimeMode", &[Phase::Event])?;
        self.phase = Phase::ContinuousTime;
        Ok(())
    }

    pub fn enter_step_mode(&mut self) -> Outcome {
        self.expect_co_simulation("fmi3EnterStepMode")?;
        self.expect_phase("fmi3EnterStepMode", &[Phase::Event])?;
        self.phase = Phase::Step;
        Ok(())
    }

    pub fn terminate(&mut self) -> Outcome {
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// Back to the Instantiated phase with the start values.
    pub fn reset(&mut self) -> Outcome {
        *self = Instance::new(self.definition, self.name.clone(), self.kind, self.logger)?;
        Ok(())
    }

    /// Switches modes where a guard is past its surface, as the runner does at an event;
    /// whether the states changed, and the next time event of baked inputs.
    pub fn update_discrete_states(&mut self) -> Outcome<DiscreteUpdate> {
        self.expect_phase("fmi3UpdateDiscreteStates", &[Phase::Event])?;
        let values_changed = self.settle(true)?;
        let next_event = self.breakpoints.iter().copied().find(|&b| b > self.t);
        Ok(DiscreteUpdate {
            values_changed,
            next_event,
        })
    }

    /// Leaves the current mode while a guard is past its surface. After a located
    /// crossing, the element just switched is exempt once (see `inconsistent_guard`).
    fn settle(&mut self, crossing: bool) -> Outcome<bool> {
        let n_out = self.system.output_names().len();
        let mut exempt: Option<String> = None;
        let mut first = true;
        let mut changed = false;
        loop {
            let mode = self.mode;
            let outputs = self.evaluated()?.outputs.clone();
            let info = &self.system.modes()[mode];
            let Some(g) = inconsistent_guard(info, &outputs, n_out, exempt.take().as_deref())
            else {
                return Ok(changed);
            };
            if crossing && first {
                exempt = Some(info.guards[g].element.clone());
            }
            first = false;
            self.switch(g, crossing, &outputs)?;
            changed = true;
        }
    }

    fn switch(&mut self, g: usize, crossing: bool, outputs: &[f64]) -> Outcome {
        let modes = self.system.modes().to_vec();
        let from = self.mode;
        let to = switch_target(&*self.system, &modes, from, g)?;
        let n_out = self.system.output_names().len();
        let mut mapped = state_by_name(&modes[to], self.system.output_names(), &outputs[..n_out])?;
        if let Err(switches) = self.switches.count(self.t) {
            return Err(Failure::from(crate::sim::SimError::Chattering {
                t: self.t,
                switches,
                mode: modes[to].name.clone(),
                state: mapped,
            }));
        }
        let before = self.layout.gather(from, &self.x);
        {
            let inputs = inputs_over_time(&self.u, self.baked.as_ref());
            let point = SwitchPoint {
                from,
                to,
                guard: g,
                t: self.t,
                crossing,
                before: &before,
                inputs: &inputs,
            };
            self.system.after_switch(&point, &mut mapped)?;
        }
        self.layout.scatter(to, &mapped, &mut self.x);
        self.mode = to;
        self.point = None;
        self.hold_to_outputs()?;
        let guard = &modes[from].guards[g];
        self.logger.log(
            Status::Ok,
            "logEvents",
            &format!(
                "t = {}: {} switched to {} (mode {} -> {})",
                self.t, guard.element, guard.to, modes[from].name, modes[to].name
            ),
        );
        Ok(())
    }

    /// Sets the states the mode does not have to the values its outputs give them (a
    /// locked clutch's speed), so that the importer's state vector is the physical one.
    fn hold_to_outputs(&mut self) -> Outcome {
        let outputs = self.evaluated()?.outputs.clone();
        for &j in &self.layout.held[self.mode] {
            if let Some(k) = self.layout.state_outputs[j] {
                self.x[j] = outputs[k];
            }
        }
        self.point = None;
        Ok(())
    }

    // --- model exchange -------------------------------------------------------------

    pub fn set_time(&mut self, t: f64) -> Outcome {
        self.expect_model_exchange("fmi3SetTime")?;
        self.expect_phase("fmi3SetTime", &[Phase::ContinuousTime, Phase::Event])?;
        if !t.is_finite() {
            return Err(Failure::error(format!("the time cannot be {t}")));
        }
        if t != self.t {
            self.switches.advanced();
            self.point = None;
        }
        self.t = t;
        Ok(())
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Outcome {
        self.expect_model_exchange("fmi3SetContinuousStates")?;
        self.expect_phase(
            "fmi3SetContinuousStates",
            &[Phase::ContinuousTime, Phase::Event],
        )?;
        self.expect_states(x.len())?;
        if let Some(bad) = x.iter().position(|v| !v.is_finite()) {
            return Err(Failure::error(format!(
                "state {} cannot be {}",
                self.layout.states[bad], x[bad]
            )));
        }
        self.x.copy_from_slice(x);
        self.point = None;
        Ok(())
    }

    pub fn continuous_states(&self, out: &mut [f64]) -> Outcome {
        self.expect_states(out.len())?;
        out.copy_from_slice(&self.x);
        Ok(())
    }

    pub fn derivatives(&mut self, out: &mut [f64]) -> Outcome {
        self.expect_model_exchange("fmi3GetContinuousStateDerivatives")?;
        self.expect_states(out.len())?;
        out.copy_from_slice(&self.evaluated()?.derivatives);
        Ok(())
    }

    pub fn event_indicators(&mut self, out: &mut [f64]) -> Outcome {
        self.expect_model_exchange("fmi3GetEventIndicators")?;
        if out.len() != self.layout.event_indicators {
            return Err(Failure::error(format!(
                "the FMU has {} event indicators, not {}",
                self.layout.event_indicators,
                out.len()
            )));
        }
        for (k, v) in out.iter_mut().enumerate() {
            *v = self.indicator(k)?;
        }
        Ok(())
    }

    pub fn expect_states(&self, got: usize) -> Outcome {
        if got == self.layout.states.len() {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "the FMU has {} continuous states, not {got}",
                self.layout.states.len()
            )))
        }
    }

    pub fn state_count(&self) -> usize {
        self.layout.states.len()
    }

    pub fn indicator_count(&self) -> usize {
        self.layout.event_indicators
    }
}

/// The inputs as a function of time: the importer's, held, or where they are baked in,
/// the scenario's.
fn inputs_over_time<'a>(
    held: &'a [f64],
    baked: Option<&'a InputPlan>,
) -> impl Fn(f64, &mut [f64]) + 'a {
    move |t, u| {
        u.copy_from_slice(held);
        if let Some(plan) = baked {
            plan.evaluate(t, u);
        }
    }
}

/// The times a scenario's inputs jump or change slope.
fn breakpoints(model: &crate::Model, scenario: &str) -> Vec<f64> {
    let mut times: Vec<f64> = model
        .scenarios
        .iter()
        .filter(|s| s.name == scenario)
        .flat_map(|s| &s.inputs)
        .flat_map(|(_, function)| function.breakpoints())
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    times
}
