//! The model: what a user authors, as plain data.
//!
//! A [`Model`] comes from a model file ([`crate::format`]) or from the [`ModelBuilder`];
//! both give the same value. It holds text for every expression: the core only checks
//! the names an expression uses, the symbolic crate gives it meaning. Nothing here is
//! validated yet; [`crate::check`] does that and reports every problem it finds.

mod builder;
mod instance;
mod join;
mod kinds;

pub use builder::ModelBuilder;
pub use instance::Bound;
pub use join::{JoinError, JoinProblem};
pub use kinds::*;

use crate::domain::{Domain, VariableKind};
use crate::vocabulary::Method;

/// A linear-graph model of a physical system with its parameters and scenarios.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Model {
    pub name: String,
    pub description: String,
    /// Domains the model declares in addition to the built-in ones.
    pub domains: Vec<Domain>,
    pub parameters: Vec<Parameter>,
    pub inputs: Vec<Input>,
    pub nodes: Vec<Node>,
    pub edges: Vec<Edge>,
    pub transducers: Vec<Transducer>,
    pub switches: Vec<Switch>,
    pub coefficients: Vec<Coefficient>,
    pub variables: Vec<NamedVariable>,
    pub outputs: Vec<Output>,
    /// A user-pinned tree: the ids of its branches, in the order the user gave them.
    pub tree: Option<Vec<String>>,
    /// Without a pinned tree: edges the normal tree takes first (after the across
    /// drivers), when they close no loop. An included model's pinned tree comes in as
    /// this, so its part of the graph keeps its tree and its states their names.
    pub tree_preference: Vec<String>,
    pub scenarios: Vec<Scenario>,
    /// How to compute the model's steady characteristic, if it has one.
    pub characteristic: Option<Characteristic>,
    /// The figures a run of the model is drawn in besides each output against time.
    pub figures: Vec<Figure>,
}

/// A figure the model asks for when a run is plotted (`graphsim simulate --plot`): outputs
/// against another output, as the paper's Fig. 4 draws the pump's and turbine's speeds
/// against the speed ratio.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Figure {
    /// Its file's name after the model's: `<model>_<name>.svg`.
    pub name: String,
    pub title: String,
    /// The output (or named variable) along the horizontal axis.
    pub x: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
}

/// One curve of a [`Figure`]: the output (or named variable) it draws, and its legend.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Curve {
    pub output: String,
    pub label: String,
}

impl Figure {
    pub fn new(name: &str, title: &str, x: (&str, &str), y_label: &str) -> Figure {
        Figure {
            name: name.to_owned(),
            title: title.to_owned(),
            x: x.0.to_owned(),
            x_label: x.1.to_owned(),
            y_label: y_label.to_owned(),
            curves: Vec::new(),
        }
    }

    /// With a curve of `output`, labelled `label`.
    pub fn curve(mut self, output: &str, label: &str) -> Figure {
        self.curves.push(Curve {
            output: output.to_owned(),
            label: label.to_owned(),
        });
        self
    }
}

/// A two-shaft machine's steady characteristic (a torque converter's torque ratio,
/// capacity factor and efficiency against speed ratio): which speeds are held, and which
/// inputs are the torques that hold them.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Characteristic {
    pub input: Shaft,
    pub output: Shaft,
    /// The input shaft's speed the map is computed at, in SI units.
    pub input_speed: f64,
    /// Starting values for the other states at the first point (by name; others start at 0).
    pub guess: Vec<(String, f64)>,
}

/// A shaft of a characteristic: its speed (a named variable that is a state) and the
/// input that applies torque to it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Shaft {
    pub speed: String,
    pub torque: String,
}

/// A named constant, always held in SI units (angles in radians).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Parameter {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub description: String,
}

/// A quantity the scenarios supply as a function of time (a driver's value, say).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Input {
    pub name: String,
    pub unit: String,
    pub description: String,
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Node {
    pub name: String,
    pub domain: String,
    /// The reference node of its connected subgraph (ground). At most one per subgraph;
    /// where none is marked, the subgraph's first node in file order is taken.
    pub datum: bool,
    /// A node that a model using this one as a component must connect to one of its own
    /// (`nodes = { ... }` of the `[[component]]`): left out, it is an error.
    pub port: bool,
    pub description: String,
}

/// An edge of the linear graph: one element with one through and one across variable.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Edge {
    /// The id the user chose; unique in the model. The torque converter keeps the paper's numbers.
    pub id: String,
    pub name: String,
    /// The type as the user wrote it (`inertia`, `fluid_inertia`, `through_driver`, ...).
    pub type_name: String,
    pub from: String,
    pub to: String,
    /// The element's coefficient or value, as an expression; its meaning depends on the type.
    pub value: Option<String>,
    /// For a loss: which variable the expression gives.
    pub gives: Option<VariableKind>,
}

impl Edge {
    /// An edge of the given type; `value` and `name` are set with the methods below.
    pub fn new(id: &str, type_name: &str, from: &str, to: &str) -> Edge {
        Edge {
            id: id.to_owned(),
            name: String::new(),
            type_name: type_name.to_owned(),
            from: from.to_owned(),
            to: to.to_owned(),
            value: None,
            gives: None,
        }
    }

    pub fn value(mut self, expression: &str) -> Edge {
        self.value = Some(expression.to_owned());
        self
    }

    pub fn named(mut self, name: &str) -> Edge {
        self.name = name.to_owned();
        self
    }

    pub fn gives(mut self, variable: VariableKind) -> Edge {
        self.gives = Some(variable);
        self
    }

    /// The kind behind the edge's type, if the type is known.
    pub fn kind(&self) -> Option<EdgeKind> {
        edge_type_named(&self.type_name).map(|t| t.kind)
    }
}

/// A multi-port element tying two port edges with its terminal equations.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Transducer {
    pub id: String,
    pub name: String,
    /// The kind as the user wrote it.
    pub type_name: String,
    /// Ports a and b, by edge id.
    pub edges: Vec<String>,
    /// Ratio, modulus or coupling coefficient.
    pub value: String,
    /// The domains the ports must be in, if the user states them.
    pub domains: Option<Vec<String>>,
}

impl Transducer {
    pub fn kind(&self) -> Option<TransducerKind> {
        TransducerKind::named(&self.type_name)
    }
}

/// A two-way switch driven by the sign of an expression: the first mode while it is
/// at or above zero, the second below (the torque converter's flow direction).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Switch {
    pub name: String,
    pub condition: String,
    pub modes: Vec<String>,
    pub description: String,
}

/// A named expression, possibly different in each mode of a switch.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Coefficient {
    pub name: String,
    pub description: String,
    pub value: CoefficientValue,
}

#[derive(Debug, Clone, PartialEq)]
pub enum CoefficientValue {
    Fixed(String),
    /// One expression per mode of `switch`, in the switch's mode order.
    PerMode {
        switch: String,
        values: Vec<(String, String)>,
    },
}

impl Model {
    /// The bytes of every expression the model writes: edge and transducer values,
    /// switch conditions, coefficients and outputs.
    pub fn expression_bytes(&self) -> u64 {
        let edges = self.edges.iter().filter_map(|e| e.value.as_deref());
        let transducers = self.transducers.iter().map(|t| t.value.as_str());
        let switches = self.switches.iter().map(|s| s.condition.as_str());
        let coefficients = self
            .coefficients
            .iter()
            .flat_map(|c| c.value.expressions().into_iter().map(|(_, text)| text));
        let outputs = self.outputs.iter().map(|o| o.expression.as_str());
        edges
            .chain(transducers)
            .chain(switches)
            .chain(coefficients)
            .chain(outputs)
            .map(|text| text.len() as u64)
            .sum()
    }
}

impl CoefficientValue {
    /// Every expression with the mode it belongs to (`None` for a fixed one).
    pub fn expressions(&self) -> Vec<(Option<&str>, &str)> {
        match self {
            CoefficientValue::Fixed(text) => vec![(None, text.as_str())],
            CoefficientValue::PerMode { values, .. } => values
                .iter()
                .map(|(m, e)| (Some(m.as_str()), e.as_str()))
                .collect(),
        }
    }
}

/// A name for one edge variable, e.g. `omega_p` for the across variable of edge 5.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct NamedVariable {
    pub name: String,
    pub edge: String,
    pub variable: VariableKind,
    pub description: String,
}

/// A named output: an expression over the model's variables.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Output {
    pub name: String,
    pub expression: String,
    pub unit: String,
    pub description: String,
}

/// How a scenario drives the model, where it starts, and when it stops.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub inputs: Vec<(String, InputFunction)>,
    /// Initial values by variable name (named variables or edge variables).
    pub initial: Vec<(String, f64)>,
    /// Initial mode of each two-mode element (by edge id) or switch (by name).
    pub modes: Vec<(String, String)>,
    pub t_start: f64,
    pub stop: Stop,
    pub solver: Solver,
}

/// An input as a function of time.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum InputFunction {
    Constant(f64),
    /// `from` until `start`, linear to `to` over `duration`, then held.
    Ramp {
        from: f64,
        to: f64,
        start: f64,
        duration: f64,
    },
    /// `before` until `at`, then `after`.
    Step {
        before: f64,
        after: f64,
        at: f64,
    },
    /// Any expression of `t` and the parameters.
    Expression(String),
    /// Samples over time, from the model file or a CSV file beside it.
    Table(InputTable),
}

impl InputFunction {
    /// The times where the function jumps or changes slope, which a run steps to exactly.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            InputFunction::Ramp {
                start, duration, ..
            } => vec![*start, start + duration],
            InputFunction::Step { at, .. } => vec![*at],
            InputFunction::Table(table) => table.times.clone(),
            InputFunction::Constant(_) | InputFunction::Expression(_) => Vec::new(),
        }
    }
}

/// An input given by samples: `values[k]` at `times[k]`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct InputTable {
    pub times: Vec<f64>,
    pub values: Vec<f64>,
    pub interpolation: Interpolation,
    /// Whether the first and last values hold before and after the table's times; if not,
    /// a run that reaches outside them is refused.
    pub hold: bool,
}

/// How a table gives values between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Interpolation {
    /// A straight line between neighbouring samples.
    #[default]
    Linear,
    /// Each sample's value until the next sample's time: steps, jumping at each sample.
    Previous,
}

impl Interpolation {
    pub const ALL: [Interpolation; 2] = [Interpolation::Linear, Interpolation::Previous];

    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Linear => "linear",
            Interpolation::Previous => "previous",
        }
    }

    pub fn named(name: &str) -> Option<Interpolation> {
        Interpolation::ALL.into_iter().find(|i| i.name() == name)
    }
}

impl InputTable {
    pub fn new(
        times: Vec<f64>,
        values: Vec<f64>,
        interpolation: Interpolation,
        hold: bool,
    ) -> InputTable {
        InputTable {
            times,
            values,
            interpolation,
            hold,
        }
    }

    /// What makes the table unusable, if anything: no samples, columns of two lengths,
    /// more samples than the `grid_points` limit, a value that is not finite, or times that
    /// do not increase strictly.
    pub fn problem(&self, limits: &crate::Limits) -> Option<String> {
        let (t, v) = (&self.times, &self.values);
        if t.is_empty() || t.len() != v.len() {
            return Some(format!(
                "a table needs times and values of one length, at least 1; these have {} and {}",
                t.len(),
                v.len()
            ));
        }
        if let Err(over) = limits.check("grid_points", "the table's samples", t.len() as u64) {
            return Some(over.to_string());
        }
        if let Some(k) = (0..t.len()).find(|&k| !t[k].is_finite() || !v[k].is_finite()) {
            return Some(format!(
                "sample {} is ({}, {}): times and values must be finite numbers",
                k + 1,
                t[k],
                v[k]
            ));
        }
        (1..t.len()).find(|&k| t[k] <= t[k - 1]).map(|k| {
            format!(
                "times must increase strictly: sample {} is at t = {}, after t = {}",
                k + 1,
                t[k],
                t[k - 1]
            )
        })
    }

    /// The first and last sample times.
    pub fn span(&self) -> (f64, f64) {
        let first = self.times.first().copied().unwrap_or(f64::NAN);
        (first, self.times.last().copied().unwrap_or(first))
    }

    /// The value at `t`; outside the samples, the first or last value.
    pub fn value_at(&self, t: f64) -> f64 {
        match self.piece_at(t) {
            Piece::Held(value) => value,
            Piece::Line(last, after) => {
                let (times, values) = (&self.times, &self.values);
                let (t0, t1) = (times[last], times[after]);
                // The order of a ramp's own formula, from + (to − from)(t − start)/duration,
                // so a table of a ramp's corners gives the ramp's values to the last bit.
                values[last] + (values[after] - values[last]) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// The slope of the piece beginning at `t`: 0 where the table holds a value.
    pub fn slope_at(&self, t: f64) -> f64 {
        match self.piece_at(t) {
            Piece::Held(_) => 0.0,
            Piece::Line(last, after) => {
                let (times, values) = (&self.times, &self.values);
                (values[after] - values[last]) / (times[after] - times[last])
            }
        }
    }

    /// The piece of the table that `t` lies on (from the right at a sample's time).
    fn piece_at(&self, t: f64) -> Piece {
        let (times, values) = (&self.times, &self.values);
        let after = times.partition_point(|&x| x <= t);
        if after == 0 {
            return Piece::Held(values.first().copied().unwrap_or(f64::NAN));
        }
        let last = after - 1;
        if after == times.len() || self.interpolation == Interpolation::Previous {
            return Piece::Held(values[last]);
        }
        Piece::Line(last, after)
    }
}

/// Where a time lies on a table: on a value it holds (before its first sample, after its
/// last, or anywhere when read as steps), or on the line between two samples.
enum Piece {
    Held(f64),
    Line(usize, usize),
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Stop {
    pub t_end: f64,
    /// Stop earlier when this comparison becomes true, e.g. `omega_s >= 80`.
    pub when: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Solver {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    pub max_steps: u64,
    /// Spacing of the fixed output grid, if any.
    pub output_step: Option<f64>,
}

impl Default for Solver {
    fn default() -> Self {
        Solver {
            method: Method::Rkf45,
            rtol: 1e-6,
            atol: 1e-9,
            max_steps: 1_000_000,
            output_step: None,
        }
    }
}

impl Scenario {
    /// A scenario from t = 0 to `t_end` with the default solver, no inputs, no initial
    /// values and every element in its first mode; the methods below fill it in.
    pub fn new(name: &str, t_end: f64) -> Scenario {
        Scenario {
            name: name.to_owned(),
            description: String::new(),
            inputs: Vec::new(),
            initial: Vec::new(),
            modes: Vec::new(),
            t_start: 0.0,
            stop: Stop::at(t_end),
            solver: Solver::default(),
        }
    }

    pub fn description(mut self, text: &str) -> Scenario {
        self.description = text.to_owned();
        self
    }

    pub fn input(mut self, name: &str, function: InputFunction) -> Scenario {
        self.inputs.push((name.to_owned(), function));
        self
    }

    pub fn initial(mut self, variable: &str, value: f64) -> Scenario {
        self.initial.push((variable.to_owned(), value));
        self
    }

    /// The initial mode of a two-mode edge (by id) or a switch (by name).
    pub fn mode(mut self, element: &str, mode: &str) -> Scenario {
        self.modes.push((element.to_owned(), mode.to_owned()));
        self
    }

    /// Stop earlier when `condition` (e.g. `omega_s >= 80`) becomes true.
    pub fn stop_when(mut self, condition: &str) -> Scenario {
        self.stop.when = Some(condition.to_owned());
        self
    }

    pub fn solver(mut self, solver: Solver) -> Scenario {
        self.solver = solver;
        self
    }
}

impl Stop {
    /// At `t_end`, with no stop condition.
    pub fn at(t_end: f64) -> Stop {
        Stop { t_end, when: None }
    }
}

impl Solver {
    pub fn new(method: Method, rtol: f64, atol: f64) -> Solver {
        Solver {
            method,
            rtol,
            atol,
            ..Solver::default()
        }
    }
}

impl Shaft {
    /// A shaft whose speed is the named variable `speed`, held by the input `torque`.
    pub fn new(speed: &str, torque: &str) -> Shaft {
        Shaft {
            speed: speed.to_owned(),
            torque: torque.to_owned(),
        }
    }
}

impl Characteristic {
    pub fn new(input: Shaft, output: Shaft, input_speed: f64) -> Characteristic {
        Characteristic {
            input,
            output,
            input_speed,
            guess: Vec::new(),
        }
    }

    /// Where Newton starts for a state at the first point.
    pub fn guess(mut self, state: &str, value: f64) -> Characteristic {
        self.guess.push((state.to_owned(), value));
        self
    }
}
