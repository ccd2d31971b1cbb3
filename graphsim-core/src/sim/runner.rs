//! Adaptive explicit Runge-Kutta integration of a hybrid system, with events.
// Stage sums read as the tableau writes them, with indices.
#![allow(clippy::needless_range_loop)]

use super::{HybridSystem, Method, SwitchPoint};
use crate::equations::Direction;
use std::fmt;

/// The explicit pair, or for ROS2 a stand-in with its stage count (two solves and
/// two right-hand sides, not FSAL).
fn tableau(method: Method) -> &'static Tableau {
    match method {
        Method::Rkf45 => &RKF45,
        Method::Dopri5 => &DOPRI5,
        Method::Ros2 => &ROS2_STAGES,
    }
}

/// The step-size controller's exponent, 1/(order of the error estimate + 1).
fn error_exponent(method: Method) -> f64 {
    match method {
        Method::Rkf45 | Method::Dopri5 => 0.2,
        Method::Ros2 => 0.5,
    }
}

struct Tableau {
    c: &'static [f64],
    a: &'static [&'static [f64]],
    /// Weights of the solution kept.
    b: &'static [f64],
    /// Weights of the error estimate (kept minus embedded).
    e: &'static [f64],
    /// The last stage is f at the new point (first same as last).
    fsal: bool,
}

const RKF45: Tableau = Tableau {
    c: &[0.0, 1.0 / 4.0, 3.0 / 8.0, 12.0 / 13.0, 1.0, 1.0 / 2.0],
    a: &[
        &[],
        &[1.0 / 4.0],
        &[3.0 / 32.0, 9.0 / 32.0],
        &[1932.0 / 2197.0, -7200.0 / 2197.0, 7296.0 / 2197.0],
        &[439.0 / 216.0, -8.0, 3680.0 / 513.0, -845.0 / 4104.0],
        &[
            -8.0 / 27.0,
            2.0,
            -3544.0 / 2565.0,
            1859.0 / 4104.0,
            -11.0 / 40.0,
        ],
    ],
    b: &[
        16.0 / 135.0,
        0.0,
        6656.0 / 12825.0,
        28561.0 / 56430.0,
        -9.0 / 50.0,
        2.0 / 55.0,
    ],
    e: &[
        16.0 / 135.0 - 25.0 / 216.0,
        0.0,
        6656.0 / 12825.0 - 1408.0 / 2565.0,
        28561.0 / 56430.0 - 2197.0 / 4104.0,
        -9.0 / 50.0 + 1.0 / 5.0,
        2.0 / 55.0,
    ],
    fsal: false,
};

const DOPRI5: Tableau = Tableau {
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: &[
        35.0 / 384.0 - 5179.0 / 57600.0,
        0.0,
        500.0 / 1113.0 - 7571.0 / 16695.0,
        125.0 / 192.0 - 393.0 / 640.0,
        -2187.0 / 6784.0 + 92097.0 / 339200.0,
        11.0 / 84.0 - 187.0 / 2100.0,
        -1.0 / 40.0,
    ],
    fsal: true,
};

/// ROS2 is not a tableau of this kind; only its stage count is read.
const ROS2_STAGES: Tableau = Tableau {
    c: &[0.0, 1.0],
    a: &[&[], &[]],
    b: &[],
    e: &[],
    fsal: false,
};

/// One ROS2 step (Verwer, Spee, Blom and Hundsdorfer 1999) for M q' = f:
/// W = M − γ h J with J = ∂f/∂q − ∂(M q̇)/∂q, W k1 = f(y), W k2 = f(y + h k1) − 2 M k1,
/// y' = y + h (3 k1 + k2)/2, error h (k1 + k2)/2, γ = 1 + 1/√2. `s.k[0]` holds q̇ at y.
#[allow(clippy::too_many_arguments)]
fn ros2_step(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    s: &mut Stepper,
    mode: usize,
    t: f64,
    y: &[f64],
    h: f64,
) -> bool {
    use nalgebra::{DMatrix, DVector};
    let n = y.len();
    let gamma = 1.0 + std::f64::consts::FRAC_1_SQRT_2;
    let (mut m, mut f) = (vec![0.0; n * n], vec![0.0; n]);
    inputs(t, &mut s.u);
    if !system.mass_and_rhs(mode, t, y, &s.u, &mut m, &mut f) {
        return false;
    }
    let mut jac = vec![0.0; 2 * n * n];
    if !system.jacobians(mode, t, y, &s.k[0], &s.u, &mut jac) {
        return false;
    }
    let mass = DMatrix::from_row_slice(n, n, &m);
    let j =
        DMatrix::from_row_slice(n, n, &jac[..n * n]) - DMatrix::from_row_slice(n, n, &jac[n * n..]);
    let Some(lu) = Some((&mass - &j * (gamma * h)).full_piv_lu()).filter(|lu| lu.is_invertible())
    else {
        return false;
    };
    let Some(k1) = lu.solve(&DVector::from_column_slice(&f)) else {
        return false;
    };
    for i in 0..n {
        s.stage[i] = y[i] + h * k1[i];
    }
    inputs(t + h, &mut s.u);
    if !system.mass_and_rhs(mode, t + h, &s.stage, &s.u, &mut m, &mut f) {
        return false;
    }
    let rhs2 = DVector::from_column_slice(&f) - &mass * &k1 * 2.0;
    let Some(k2) = lu.solve(&rhs2) else {
        return false;
    };
    for i in 0..n {
        s.y_new[i] = y[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
        s.error[i] = 0.5 * h * (k1[i] + k2[i]);
    }
    true
}

/// A step of whichever method, from (t, y) with `s.k[0]` = q̇ there.
#[allow(clippy::too_many_arguments)]
fn advance(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    method: Method,
    s: &mut Stepper,
    mode: usize,
    t: f64,
    y: &[f64],
    h: f64,
) -> bool {
    match method {
        Method::Ros2 => ros2_step(system, inputs, s, mode, t, y, h),
        _ => step(system, inputs, tableau(method), s, mode, t, y, h),
    }
}

/// Stop early when an output crosses a threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct StopRule {
    /// Index into the system's outputs.
    pub output: usize,
    pub threshold: f64,
    /// Stop when the output rises to the threshold (`>=`), or falls to it (`<=`).
    pub rising: bool,
    pub description: String,
}

/// Everything one run needs besides the system.
pub struct RunSetup<'a> {
    pub t_start: f64,
    pub t_end: f64,
    pub mode: usize,
    /// The initial state, in the initial mode's state order.
    pub state: Vec<f64>,
    /// The inputs at time t, in the system's input order.
    pub inputs: &'a dyn Fn(f64, &mut [f64]),
    pub stop: Option<StopRule>,
    pub settings: Settings,
}

/// How to integrate: the method, its tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    pub max_steps: u64,
    /// Also sample the outputs on this fixed grid (dense output between steps).
    pub output_step: Option<f64>,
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

/// The outputs at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub mode: usize,
    pub outputs: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum EventKind {
    /// `element` went from mode `from` to mode `to` of the system.
    Switch {
        element: String,
        from: usize,
        to: usize,
    },
    Stop,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    /// The outputs at the event, in the mode before it.
    pub outputs: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// At the start, every accepted step, and both sides of every event.
    pub samples: Vec<Sample>,
    /// On the fixed output grid, when one was asked for.
    pub grid: Vec<Sample>,
    pub events: Vec<Event>,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rate_evaluations: u64,
}

impl Trajectory {
    pub fn last(&self) -> &Sample {
        self.samples
            .last()
            .expect("a trajectory starts with a sample")
    }
}

/// A run that could not go on, with where it stood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("the step size fell below {h:e} at t = {t} in mode {mode}, state {state:?}")]
    StepUnderflow {
        t: f64,
        h: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error("the state became non-finite at t = {t} in mode {mode}, state {state:?}")]
    NonFinite {
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error(
        "more than {steps} steps were needed; stopped at t = {t} in mode {mode}, state {state:?}"
    )]
    TooManySteps {
        steps: u64,
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error("the mass matrix is singular at t = {t} in mode {mode}, state {state:?}")]
    SingularMass {
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error(
        "chattering at t = {t}: {switches} mode switches without time advancing, last into mode {mode}, state {state:?}; \
         both sides of the switching surface push back"
    )]
    Chattering {
        t: f64,
        switches: usize,
        mode: String,
        state: Vec<f64>,
    },
    #[error("{0}")]
    Setup(String),
}

/// Works for one mode at a time: stage buffers sized once.
struct Stepper {
    k: Vec<Vec<f64>>,
    stage: Vec<f64>,
    y_new: Vec<f64>,
    error: Vec<f64>,
    u: Vec<f64>,
}

impl Stepper {
    fn new(stages: usize, n: usize, inputs: usize) -> Stepper {
        Stepper {
            k: vec![vec![0.0; n]; stages],
            stage: vec![0.0; n],
            y_new: vec![0.0; n],
            error: vec![0.0; n],
            u: vec![0.0; inputs],
        }
    }

    fn resize(&mut self, n: usize) {
        for k in &mut self.k {
            k.resize(n, 0.0);
        }
        self.stage.resize(n, 0.0);
        self.y_new.resize(n, 0.0);
        self.error.resize(n, 0.0);
    }
}

/// Evaluates q̇ with the inputs at t; false on a singular mass matrix.
fn rate(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    u: &mut [f64],
    mode: usize,
    t: f64,
    y: &[f64],
    out: &mut [f64],
) -> bool {
    inputs(t, u);
    system.rate(mode, t, y, u, out)
}

/// One Runge-Kutta step from (t, y) with k[0] = f(t, y) given. Leaves the new state in
/// `s.y_new`, the error estimate in `s.error`, and for FSAL pairs f(t+h, y_new) in the
/// last stage. Returns false if some rate could not be computed.
#[allow(clippy::too_many_arguments)]
fn step(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    tableau: &Tableau,
    s: &mut Stepper,
    mode: usize,
    t: f64,
    y: &[f64],
    h: f64,
) -> bool {
    let n = y.len();
    for i in 1..tableau.c.len() {
        for j in 0..n {
            let mut acc = 0.0;
            for (l, a) in tableau.a[i].iter().enumerate() {
                acc += a * s.k[l][j];
            }
            s.stage[j] = y[j] + h * acc;
        }
        let (before, after) = s.k.split_at_mut(i);
        let _ = before;
        if !rate(
            system,
            inputs,
            &mut s.u,
            mode,
            t + tableau.c[i] * h,
            &s.stage,
            &mut after[0],
        ) {
            return false;
        }
    }
    for j in 0..n {
        let (mut acc, mut err) = (0.0, 0.0);
        for (l, k) in s.k.iter().enumerate() {
            acc += tableau.b[l] * k[j];
            err += tableau.e[l] * k[j];
        }
        s.y_new[j] = y[j] + h * acc;
        s.error[j] = h * err;
    }
    true
}

fn error_norm(y: &[f64], y_new: &[f64], error: &[f64], rtol: f64, atol: f64) -> f64 {
    if y.is_empty() {
        return 0.0;
    }
    let sum: f64 = y
        .iter()
        .zip(y_new)
        .zip(error)
        .map(|((a, b), e)| {
            let scale = atol + rtol * a.abs().max(b.abs());
            (e / scale).powi(2)
        })
        .sum();
    (sum / y.len() as f64).sqrt()
}

/// Cubic Hermite interpolation between (y0, f0) at 0 and (y1, f1) at h, at θ·h.
fn hermite(y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64], h: f64, theta: f64, out: &mut [f64]) {
    let (t2, t3) = (theta * theta, theta * theta * theta);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + theta;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    for j in 0..out.len() {
        out[j] = h00 * y0[j] + h10 * h * f0[j] + h01 * y1[j] + h11 * h * f1[j];
    }
}

/// The signed quantity whose crossing of zero a guard or the stop rule watches.
#[derive(Debug, Clone, Copy)]
enum Watch {
    Guard(usize),
    Stop,
}

fn fires(direction: Direction, before: f64, after: f64) -> bool {
    match direction {
        Direction::Rising => before <= 0.0 && after > 0.0,
        Direction::Falling => before >= 0.0 && after < 0.0,
    }
}

/// Where a run stands between steps.
struct Position {
    mode: usize,
    t: f64,
    y: Vec<f64>,
    switches_here: usize,
    last_event_t: f64,
}

/// Switches `at` into the mode that guard `g` of its current mode leads to, mapping the
/// state by name through the outputs `outputs` at the switch (a state the old mode held
/// fixed comes out at its fixed value), and records the event.
#[allow(clippy::too_many_arguments)]
fn switch(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    output_names: &[String],
    trajectory: &mut Trajectory,
    at: &mut Position,
    g: usize,
    crossing: bool,
    outputs: &[f64],
) -> Result<(), SimError> {
    let modes = system.modes();
    let guard = &modes[at.mode].guards[g];
    let mut elements = modes[at.mode].elements.clone();
    for (e, m) in &mut elements {
        if *e == guard.element {
            *m = guard.to.clone();
        }
    }
    let Some(to) = system.find_mode(&elements) else {
        return Err(SimError::Setup(format!(
            "no mode has {} in mode {} with the other elements as in mode {}",
            guard.element, guard.to, modes[at.mode].name
        )));
    };
    trajectory.events.push(Event {
        t: at.t,
        kind: EventKind::Switch {
            element: guard.element.clone(),
            from: at.mode,
            to,
        },
        outputs: outputs.to_vec(),
    });
    let mut mapped = Vec::with_capacity(modes[to].states.len());
    for st in &modes[to].states {
        let Some(k) = output_names.iter().position(|n| n == &st.name) else {
            return Err(SimError::Setup(format!(
                "state {} of mode {} is not among the outputs",
                st.name, modes[to].name
            )));
        };
        mapped.push(outputs[k]);
    }
    if (at.t - at.last_event_t).abs() <= 1e-9 * at.t.abs().max(1.0) {
        at.switches_here += 1;
    } else {
        at.switches_here = 1;
    }
    at.last_event_t = at.t;
    if at.switches_here > 8 {
        return Err(SimError::Chattering {
            t: at.t,
            switches: at.switches_here,
            mode: modes[to].name.clone(),
            state: mapped,
        });
    }
    let point = SwitchPoint {
        from: at.mode,
        to,
        guard: g,
        t: at.t,
        crossing,
        before: &at.y,
        inputs,
    };
    system
        .after_switch(&point, &mut mapped)
        .map_err(SimError::Setup)?;
    at.mode = to;
    at.y = mapped;
    Ok(())
}

/// The first guard of `mode` already past its surface in `values` (a mode entered
/// where it does not hold: a clutch locked against a reaction of the wrong sign).
/// Guards of the element `exempt` are skipped: a switch at a located crossing leaves the
/// state on that element's surface, where rounding may put it a hair past the reverse
/// guard; should the dynamics really push back, the next step crosses again at once and
/// the chattering count stops the run.
pub(crate) fn inconsistent_guard(
    system: &dyn HybridSystem,
    mode: usize,
    values: &[f64],
    n_out: usize,
    exempt: Option<&str>,
) -> Option<usize> {
    system.modes()[mode]
        .guards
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

/// Integrates a hybrid system from `setup` until `t_end` or the stop rule.
pub fn simulate(
    system: &mut dyn HybridSystem,
    setup: &RunSetup<'_>,
) -> Result<Trajectory, SimError> {
    let tableau = tableau(setup.settings.method);
    let modes = system.modes().to_vec();
    let output_names = system.output_names().to_vec();
    let n_inputs = system.input_names().len();
    if setup.mode >= modes.len() {
        return Err(SimError::Setup(format!(
            "mode {} does not exist",
            setup.mode
        )));
    }
    if setup.state.len() != modes[setup.mode].states.len() {
        return Err(SimError::Setup(format!(
            "the initial state has {} values for the {} states of mode {}",
            setup.state.len(),
            modes[setup.mode].states.len(),
            modes[setup.mode].name
        )));
    }
    if setup.t_end.is_nan() || setup.t_start.is_nan() || setup.t_end <= setup.t_start {
        return Err(SimError::Setup(format!(
            "the run ends at t = {} before it starts at t = {}",
            setup.t_end, setup.t_start
        )));
    }
    if setup.settings.rtol.is_nan()
        || setup.settings.atol.is_nan()
        || setup.settings.rtol <= 0.0
        || setup.settings.atol <= 0.0
    {
        return Err(SimError::Setup("tolerances must be positive".to_owned()));
    }
    let n_out = output_names.len();
    let mut at = Position {
        mode: setup.mode,
        t: setup.t_start,
        y: setup.state.clone(),
        switches_here: 0,
        last_event_t: f64::NEG_INFINITY,
    };
    let mut s = Stepper::new(tableau.c.len().max(2), at.y.len(), n_inputs);
    let mut trajectory = Trajectory::default();
    let mut out = vec![0.0; n_out + modes.iter().map(|m| m.guards.len()).max().unwrap_or(0)];
    let (mut f0, mut f1) = (vec![0.0; at.y.len()], vec![0.0; at.y.len()]);
    let (mut scratch, mut scratch_rate) = (vec![0.0; at.y.len()], vec![0.0; at.y.len()]);
    let mut u = vec![0.0; n_inputs];
    let describe = |mode: usize| modes[mode].name.clone();

    macro_rules! rate_at {
        ($mode:expr, $t:expr, $y:expr, $out:expr) => {{
            trajectory.rate_evaluations += 1;
            if !rate(system, setup.inputs, &mut u, $mode, $t, $y, $out) {
                return Err(SimError::SingularMass {
                    t: $t,
                    mode: describe($mode),
                    state: $y.to_vec(),
                });
            }
        }};
    }
    // The outputs and guard values at a point (q̇ given).
    let watch_values = |system: &mut dyn HybridSystem,
                        u: &mut [f64],
                        out: &mut [f64],
                        mode: usize,
                        t: f64,
                        y: &[f64],
                        qdot: &[f64]| {
        (setup.inputs)(t, u);
        system.outputs(mode, t, y, qdot, u, out);
    };
    let value_of = |out: &[f64], watch: Watch| -> f64 {
        match watch {
            Watch::Guard(g) => out[n_out + g],
            Watch::Stop => {
                let rule = setup.stop.as_ref().expect("stop watched only when set");
                out[rule.output] - rule.threshold
            }
        }
    };
    let direction_of = |watch: Watch, mode: usize| -> Direction {
        match watch {
            Watch::Guard(g) => modes[mode].guards[g].direction,
            Watch::Stop => {
                if setup.stop.as_ref().expect("set").rising {
                    Direction::Rising
                } else {
                    Direction::Falling
                }
            }
        }
    };
    let stop_holds = |out: &[f64]| {
        setup.stop.as_ref().is_some_and(|rule| {
            let v = out[rule.output] - rule.threshold;
            (rule.rising && v >= 0.0) || (!rule.rising && v <= 0.0)
        })
    };

    // Enters the current mode at the current point: rate, outputs and guards there, and
    // at once into the next mode while the current one does not hold.
    macro_rules! enter_mode {
        ($crossed:expr) => {{
            let mut exempt: Option<String> = $crossed;
            loop {
                s.resize(at.y.len());
                for v in [&mut f0, &mut f1, &mut scratch, &mut scratch_rate] {
                    v.resize(at.y.len(), 0.0);
                }
                let y_now = at.y.clone();
                rate_at!(at.mode, at.t, &y_now, &mut s.k[0]);
                watch_values(system, &mut u, &mut out, at.mode, at.t, &at.y, &s.k[0]);
                match inconsistent_guard(system, at.mode, &out, n_out, exempt.take().as_deref()) {
                    Some(g) => {
                        let here = out[..n_out].to_vec();
                        switch(
                            system,
                            setup.inputs,
                            &output_names,
                            &mut trajectory,
                            &mut at,
                            g,
                            false,
                            &here,
                        )?;
                    }
                    None => break,
                }
            }
            trajectory.samples.push(Sample {
                t: at.t,
                mode: at.mode,
                outputs: out[..n_out].to_vec(),
            });
            out.clone()
        }};
    }

    let mut before = enter_mode!(None);
    let mut after = before.clone();
    if stop_holds(&before) {
        trajectory.events.push(Event {
            t: at.t,
            kind: EventKind::Stop,
            outputs: before[..n_out].to_vec(),
        });
        return Ok(trajectory);
    }
    // Grid point k is t_start + k·step (no accumulated rounding); the last one may fall
    // on t_end within rounding.
    let mut grid_index = 0u64;
    let slack = 1e-9 * (setup.t_end - setup.t_start);
    let mut grid_until = |trajectory: &mut Trajectory,
                          until: f64,
                          sample: &mut dyn FnMut(f64) -> Result<Vec<f64>, SimError>|
     -> Result<(), SimError> {
        let Some(step) = setup.settings.output_step else {
            return Ok(());
        };
        loop {
            let g = (setup.t_start + grid_index as f64 * step).min(setup.t_end.max(setup.t_start));
            let nominal = setup.t_start + grid_index as f64 * step;
            if nominal > setup.t_end + slack || g > until + slack {
                break;
            }
            let g = g.min(until);
            let outputs = sample(g)?;
            let mode = trajectory.samples.last().map_or(0, |s| s.mode);
            trajectory.grid.push(Sample {
                t: g,
                mode,
                outputs,
            });
            grid_index += 1;
        }
        Ok(())
    };
    let start_outputs = before[..n_out].to_vec();
    grid_until(&mut trajectory, at.t, &mut |_| Ok(start_outputs.clone()))?;

    let span = setup.t_end - setup.t_start;
    let mut h = (span * 1e-4).min(1e-2 * (1.0 + at.t.abs()));
    let mut watches: Vec<Watch> = Vec::new();
    loop {
        let (t, mode) = (at.t, at.mode);
        if t >= setup.t_end {
            break;
        }
        if trajectory.accepted_steps + trajectory.rejected_steps >= setup.settings.max_steps {
            return Err(SimError::TooManySteps {
                steps: setup.settings.max_steps,
                t,
                mode: describe(mode),
                state: at.y.clone(),
            });
        }
        let h_min = 16.0 * f64::EPSILON * t.abs().max(1.0);
        h = h.min(setup.t_end - t);
        let ok = advance(
            system,
            setup.inputs,
            setup.settings.method,
            &mut s,
            mode,
            t,
            &at.y,
            h,
        );
        trajectory.rate_evaluations += tableau.c.len() as u64 - 1;
        let finite =
            ok && s.y_new.iter().all(|v| v.is_finite()) && s.error.iter().all(|v| v.is_finite());
        if !finite {
            h *= 0.25;
            trajectory.rejected_steps += 1;
            if h < h_min {
                return Err(SimError::NonFinite {
                    t,
                    mode: describe(mode),
                    state: s.y_new.clone(),
                });
            }
            continue;
        }
        let err = error_norm(
            &at.y,
            &s.y_new,
            &s.error,
            setup.settings.rtol,
            setup.settings.atol,
        );
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-error_exponent(setup.settings.method))).clamp(0.2, 5.0)
        };
        if err > 1.0 {
            trajectory.rejected_steps += 1;
            h *= factor.min(1.0);
            if h < h_min {
                return Err(SimError::StepUnderflow {
                    t,
                    h,
                    mode: describe(mode),
                    state: at.y.clone(),
                });
            }
            continue;
        }
        // Accepted: the rate at the new point (the last stage of an FSAL pair).
        if tableau.fsal {
            f1.copy_from_slice(&s.k[tableau.c.len() - 1]);
        } else {
            rate_at!(mode, t + h, &s.y_new, &mut f1);
        }
        f0.copy_from_slice(&s.k[0]);
        watch_values(system, &mut u, &mut out, mode, t + h, &s.y_new, &f1);
        after.copy_from_slice(&out);

        // Which watched quantities cross in this step, and where first.
        watches.clear();
        watches.extend((0..modes[mode].guards.len()).map(Watch::Guard));
        if setup.stop.is_some() {
            watches.push(Watch::Stop);
        }
        let mut first: Option<(f64, Watch)> = None;
        for &w in &watches {
            let (a, b) = (value_of(&before, w), value_of(&after, w));
            if !fires(direction_of(w, mode), a, b) {
                continue;
            }
            // Illinois on the dense output, with the exact rate at each interpolated state.
            let (mut lo, mut hi, mut g_lo, mut g_hi) = (0.0f64, 1.0f64, a, b);
            let mut side = 0i8;
            for _ in 0..100 {
                if (hi - lo) * h <= 4.0 * f64::EPSILON * (t.abs() + h).max(1.0) {
                    break;
                }
                let theta = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
                let theta = if theta.is_finite() && theta > lo && theta < hi {
                    theta
                } else {
                    0.5 * (lo + hi)
                };
                hermite(&at.y, &f0, &s.y_new, &f1, h, theta, &mut scratch);
                rate_at!(mode, t + theta * h, &scratch, &mut scratch_rate);
                watch_values(
                    system,
                    &mut u,
                    &mut out,
                    mode,
                    t + theta * h,
                    &scratch,
                    &scratch_rate,
                );
                let g = value_of(&out, w);
                if fires(direction_of(w, mode), g_lo, g) {
                    hi = theta;
                    g_hi = g;
                    if side == 1 {
                        g_lo *= 0.5;
                    }
                    side = 1;
                } else {
                    lo = theta;
                    g_lo = g;
                    if side == -1 {
                        g_hi *= 0.5;
                    }
                    side = -1;
                }
            }
            let t_cross = t + hi * h;
            if first.is_none_or(|(tf, _)| t_cross < tf) {
                first = Some((t_cross, w));
            }
        }

        let step_end = first.map_or(t + h, |(te, _)| te);
        // Grid points inside the step come from its dense output.
        if setup.settings.output_step.is_some() {
            let (y0, y1) = (at.y.clone(), s.y_new.clone());
            let mut sample = |g: f64| -> Result<Vec<f64>, SimError> {
                hermite(&y0, &f0, &y1, &f1, h, (g - t) / h, &mut scratch);
                trajectory_rate(
                    system,
                    setup.inputs,
                    &mut u,
                    mode,
                    g,
                    &scratch,
                    &mut scratch_rate,
                )
                .ok_or_else(|| SimError::SingularMass {
                    t: g,
                    mode: describe(mode),
                    state: scratch.clone(),
                })?;
                let mut grid_out = vec![0.0; out.len()];
                watch_values(
                    system,
                    &mut u,
                    &mut grid_out,
                    mode,
                    g,
                    &scratch,
                    &scratch_rate,
                );
                Ok(grid_out[..n_out].to_vec())
            };
            grid_until(&mut trajectory, step_end, &mut sample)?;
        }

        let Some((t_event, watch)) = first else {
            at.t = t + h;
            at.y.copy_from_slice(&s.y_new);
            s.k[0].copy_from_slice(&f1);
            std::mem::swap(&mut before, &mut after);
            trajectory.accepted_steps += 1;
            trajectory.samples.push(Sample {
                t: at.t,
                mode,
                outputs: before[..n_out].to_vec(),
            });
            h *= factor;
            at.switches_here = 0;
            continue;
        };

        // An event: step exactly to it from the start of the step.
        let h_event = t_event - t;
        if h_event > 0.0 {
            s.k[0].copy_from_slice(&f0);
            if !advance(
                system,
                setup.inputs,
                setup.settings.method,
                &mut s,
                mode,
                t,
                &at.y,
                h_event,
            ) {
                return Err(SimError::SingularMass {
                    t,
                    mode: describe(mode),
                    state: at.y.clone(),
                });
            }
            trajectory.rate_evaluations += tableau.c.len() as u64 - 1;
            at.y.copy_from_slice(&s.y_new);
        }
        at.t = t_event;
        trajectory.accepted_steps += 1;
        let y_now = at.y.clone();
        rate_at!(mode, at.t, &y_now, &mut f0);
        watch_values(system, &mut u, &mut out, mode, at.t, &at.y, &f0);
        trajectory.samples.push(Sample {
            t: at.t,
            mode,
            outputs: out[..n_out].to_vec(),
        });
        let at_event = out[..n_out].to_vec();
        match watch {
            Watch::Stop => {
                trajectory.events.push(Event {
                    t: at.t,
                    kind: EventKind::Stop,
                    outputs: at_event,
                });
                return Ok(trajectory);
            }
            Watch::Guard(g) => {
                let element = modes[mode].guards[g].element.clone();
                switch(
                    system,
                    setup.inputs,
                    &output_names,
                    &mut trajectory,
                    &mut at,
                    g,
                    true,
                    &at_event,
                )?;
                before = enter_mode!(Some(element));
            }
        }
    }
    Ok(trajectory)
}

fn trajectory_rate(
    system: &mut dyn HybridSystem,
    inputs: &dyn Fn(f64, &mut [f64]),
    u: &mut [f64],
    mode: usize,
    t: f64,
    y: &[f64],
    out: &mut [f64],
) -> Option<()> {
    rate(system, inputs, u, mode, t, y, out).then_some(())
}
