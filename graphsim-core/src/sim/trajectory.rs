//! What a run gives back: samples, events, counts; and what stops it.

use super::SystemError;

/// The outputs at one instant.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Sample {
    pub t: f64,
    pub mode: usize,
    pub outputs: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
#[non_exhaustive]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    /// The outputs at the event, in the mode before it.
    pub outputs: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Trajectory {
    /// At the start, every accepted step, and both sides of every event.
    pub samples: Vec<Sample>,
    /// On the fixed output grid, when one was asked for.
    pub grid: Vec<Sample>,
    pub events: Vec<Event>,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rate_evaluations: u64,
    /// Jacobian evaluations, each with a factorization of W (implicit methods only).
    pub factorizations: u64,
}

impl Trajectory {
    pub fn last(&self) -> &Sample {
        self.samples
            .last()
            .expect("a trajectory starts with a sample")
    }

    /// The samples a report or a file shows: the grid when there is one, else every
    /// sample.
    pub fn rows(&self) -> &[Sample] {
        if self.grid.is_empty() {
            &self.samples
        } else {
            &self.grid
        }
    }
}

/// A run that could not start or could not go on, with where it stood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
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
    #[error("mode {0} does not exist")]
    NoSuchMode(usize),
    #[error("the initial state has {got} values for the {expected} states of mode {mode}")]
    InitialState {
        mode: String,
        expected: usize,
        got: usize,
    },
    #[error("the run ends at t = {t_end} before it starts at t = {t_start}")]
    TimeSpan { t_start: f64, t_end: f64 },
    #[error(
        "input `{input}`'s table covers t = {first} to {last}, but the run goes from t = {t_start} to {t_end}; \
         hold its end values (`extrapolation = \"hold\"`) or run within it"
    )]
    BeyondTable {
        input: String,
        first: f64,
        last: f64,
        t_start: f64,
        t_end: f64,
    },
    #[error("the output step {0} must be a positive number")]
    BadOutputStep(f64),
    #[error("tolerances must be positive")]
    Tolerance { rtol: f64, atol: f64 },
    #[error("no mode has {element} in mode {to} with the other elements as in mode {from}")]
    NoTargetMode {
        element: String,
        to: String,
        from: String,
    },
    #[error("state {state} of mode {mode} is not among the outputs")]
    StateNotAnOutput { state: String, mode: String },
    /// A size the run would reach is over its limit (the output grid's points, the values
    /// stored, the steps asked for).
    #[error("{0}")]
    OverLimit(#[from] crate::OverLimit),
    /// The method needs what the system does not give (ROS2 without Jacobians).
    #[error("{method} cannot run this system: {source}")]
    Unsupported {
        method: super::Method,
        #[source]
        source: SystemError,
    },
    /// The system failed where the integrator cannot retry with a smaller step.
    #[error("at t = {t} in mode {mode}: {source}")]
    System {
        t: f64,
        mode: String,
        #[source]
        source: SystemError,
    },
}
