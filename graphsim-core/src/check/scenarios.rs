//! Scenarios and the characteristic: inputs, initial values, modes, time span, stop
//! condition and solver settings, each checked against the model.

use super::scope::{Context, Meaning};
use super::{Checker, closest, did_you_mean};
use crate::diagnostic::{Diagnostic, Place};
use crate::expr;
use crate::model::*;
use std::collections::HashSet;

impl<'m> Checker<'m> {
    /// The characteristic's speeds and guesses are named variables, its torques inputs.
    pub(super) fn characteristic(&mut self) {
        let model = self.model;
        let Some(c) = &model.characteristic else {
            return;
        };
        let at = |field: &str| Place::Characteristic(field.to_owned());
        let variables = || model.variables.iter().map(|v| v.name.as_str());
        let inputs = || model.inputs.iter().map(|u| u.name.as_str());
        let mut names: Vec<(String, &str, bool)> = Vec::new();
        for (side, shaft) in [("input", &c.input), ("output", &c.output)] {
            names.push((format!("{side}.speed"), shaft.speed.as_str(), true));
            names.push((format!("{side}.torque"), shaft.torque.as_str(), false));
        }
        for (name, _) in &c.guess {
            names.push((format!("guess.{name}"), name.as_str(), true));
        }
        for (field, name, is_variable) in names {
            let (known, kind, hint) = if is_variable {
                (
                    variables().any(|v| v == name),
                    "named variable",
                    did_you_mean(closest(name, variables())),
                )
            } else {
                (
                    inputs().any(|u| u == name),
                    "input",
                    did_you_mean(closest(name, inputs())),
                )
            };
            if !known {
                self.push(
                    Diagnostic::error(
                        "unknown-name",
                        format!("characteristic `{field}` names `{name}`, which is not a {kind} of the model{hint}"),
                    )
                    .at(at(&field)),
                );
            }
        }
        if c.input.speed == c.output.speed || c.input.torque == c.output.torque {
            self.push(
                Diagnostic::error(
                    "bad-characteristic",
                    "the characteristic's input and output shafts must have different speeds and torques",
                )
                .at(at("")),
            );
        }
        if !(c.input_speed.is_finite() && c.input_speed > 0.0) {
            self.push(
                Diagnostic::error(
                    "bad-characteristic",
                    format!(
                        "characteristic `input_speed = {}` must be a positive number",
                        c.input_speed
                    ),
                )
                .at(at("input_speed")),
            );
        }
    }

    /// Each figure's name can be a file's, and it draws outputs a run has: the model's
    /// outputs and named variables.
    pub(super) fn figures(&mut self) {
        let model = self.model;
        let drawable = || {
            let outputs = model.outputs.iter().map(|o| o.name.as_str());
            outputs.chain(model.variables.iter().map(|v| v.name.as_str()))
        };
        for (i, f) in model.figures.iter().enumerate() {
            let mut problems = Vec::new();
            if !super::is_safe_model_name(&f.name) {
                problems.push(format!("figure `{}`: its name becomes part of a file's name, so letters, digits, `_` and `-` only (up to 100, not starting with `-`)", f.name));
            }
            if f.curves.is_empty() {
                problems.push(format!("figure `{}` has no curves", f.name));
            }
            let drawn = std::iter::once(&f.x).chain(f.curves.iter().map(|c| &c.output));
            for name in drawn.filter(|name| !drawable().any(|n| n == name.as_str())) {
                problems.push(format!(
                    "figure `{}` draws `{name}`, which is not an output or named variable of the model{}",
                    f.name,
                    did_you_mean(closest(name, drawable()))
                ));
            }
            for message in problems {
                self.push(Diagnostic::error("bad-figure", message).at(Place::Figure(i)));
            }
        }
    }

    pub(super) fn scenarios(&mut self, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        let mut names = HashSet::new();
        for (i, s) in model.scenarios.iter().enumerate() {
            if !names.insert(s.name.as_str()) {
                self.push(
                    Diagnostic::error(
                        "duplicate-scenario",
                        format!("scenario `{}` is declared twice", s.name),
                    )
                    .at(Place::Scenario(i, String::new())),
                );
            }
            self.scenario_inputs(i, s);
            self.scenario_initial(i, s);
            self.scenario_modes(i, s, kinds);
            self.scenario_span(i, s);
            self.scenario_solver(i, s);
        }
    }

    fn scenario_inputs(&mut self, i: usize, s: &'m Scenario) {
        let model = self.model;
        let at = |field: &str| Place::Scenario(i, field.to_owned());
        for (input, function) in &s.inputs {
            if !model.inputs.iter().any(|x| &x.name == input) {
                let hint =
                    did_you_mean(closest(input, model.inputs.iter().map(|x| x.name.as_str())));
                self.push(
                    Diagnostic::error("unknown-input", format!("scenario `{}` sets input `{input}`, which the model does not declare{hint}", s.name))
                        .at(at(&format!("inputs.{input}"))),
                );
            }
            match function {
                InputFunction::Expression(text) => {
                    let what = format!("scenario `{}` input `{input}`", s.name);
                    self.expression(
                        text,
                        at(&format!("inputs.{input}.expr")),
                        Context::InputFunction,
                        &what,
                        &[],
                    );
                }
                InputFunction::Ramp {
                    from,
                    to,
                    start,
                    duration,
                } => {
                    if ![*from, *to, *start, *duration]
                        .iter()
                        .all(|x| x.is_finite())
                        || *duration <= 0.0
                    {
                        self.push(
                            Diagnostic::error(
                                "bad-input-function",
                                format!("scenario `{}` input `{input}`: a ramp needs finite values and a positive duration", s.name),
                            )
                            .at(at(&format!("inputs.{input}"))),
                        );
                    }
                }
                InputFunction::Step {
                    before,
                    after,
                    at: when,
                } => {
                    if ![*before, *after, *when].iter().all(|x| x.is_finite()) {
                        self.push(
                            Diagnostic::error(
                                "bad-input-function",
                                format!(
                                    "scenario `{}` input `{input}`: a step needs finite values",
                                    s.name
                                ),
                            )
                            .at(at(&format!("inputs.{input}"))),
                        );
                    }
                }
                InputFunction::Table(table) => self.scenario_table(i, s, input, table),
                InputFunction::Constant(x) => {
                    if !x.is_finite() {
                        self.push(
                            Diagnostic::error(
                                "bad-input-function",
                                format!(
                                    "scenario `{}` input `{input}` is not a finite number",
                                    s.name
                                ),
                            )
                            .at(at(&format!("inputs.{input}"))),
                        );
                    }
                }
            }
        }
        for input in &model.inputs {
            if !s.inputs.iter().any(|(name, _)| name == &input.name) {
                self.push(
                    Diagnostic::error(
                        "missing-input",
                        format!(
                            "scenario `{}` gives no function for input `{}`",
                            s.name, input.name
                        ),
                    )
                    .at(at(""))
                    .help(format!(
                        "add `{} = ...` to the scenario's inputs (a number, ramp, step or expr)",
                        input.name
                    )),
                );
            }
        }
    }

    /// A table's samples are usable and, unless it holds its end values, cover the run.
    fn scenario_table(&mut self, i: usize, s: &Scenario, input: &str, table: &InputTable) {
        let at = Place::Scenario(i, format!("inputs.{input}"));
        if let Some(problem) = table.problem(&self.limits) {
            self.push(
                Diagnostic::error(
                    "bad-table",
                    format!("scenario `{}` input `{input}`: {problem}", s.name),
                )
                .at(at),
            );
            return;
        }
        let (first, last) = table.span();
        if !table.hold && (s.t_start < first || s.stop.t_end > last) {
            self.push(
                Diagnostic::error(
                    "table-too-short",
                    format!(
                        "scenario `{}` input `{input}`: the table covers t = {first} to {last}, but the scenario runs from t = {} to {}",
                        s.name, s.t_start, s.stop.t_end
                    ),
                )
                .at(at)
                .help("add `extrapolation = \"hold\"` to hold the first and last values outside the table, or end the scenario within it"),
            );
        }
    }

    fn scenario_initial(&mut self, i: usize, s: &Scenario) {
        let at = |field: &str| Place::Scenario(i, field.to_owned());
        for (name, value) in &s.initial {
            let place = at(&format!("initial.{name}"));
            match self.scope.get(name) {
                Some(Meaning::Variable | Meaning::EdgeVariable) => {}
                _ => self.push(
                    Diagnostic::error("unknown-initial", format!("scenario `{}` gives an initial value to `{name}`, which is not a variable", s.name))
                        .at(place.clone())
                        .help("initial values name variables (see [variables]) or edge variables such as omega_5"),
                ),
            }
            if !value.is_finite() {
                self.push(
                    Diagnostic::error(
                        "bad-initial",
                        format!(
                            "scenario `{}`: the initial value of `{name}` is not a finite number",
                            s.name
                        ),
                    )
                    .at(place),
                );
            }
        }
    }

    fn scenario_modes(&mut self, i: usize, s: &Scenario, kinds: &[Option<EdgeKind>]) {
        let model = self.model;
        let at = |field: &str| Place::Scenario(i, field.to_owned());
        for (element, mode) in &s.modes {
            let place = at(&format!("modes.{element}"));
            let modes: Option<Vec<&str>> = if let Some(&e) = self.edge_index.get(element.as_str()) {
                kinds[e]
                    .map(EdgeKind::modes)
                    .filter(|m| !m.is_empty())
                    .map(|m| m.iter().map(|m| m.name()).collect())
            } else {
                model
                    .switches
                    .iter()
                    .find(|sw| &sw.name == element)
                    .map(|sw| sw.modes.iter().map(String::as_str).collect())
            };
            match modes {
                None => self.push(
                    Diagnostic::error(
                        "unknown-mode-element",
                        format!("scenario `{}` sets the mode of `{element}`, which is neither a two-mode edge nor a switch", s.name),
                    )
                    .at(place),
                ),
                Some(modes) if !modes.contains(&mode.as_str()) => self.push(
                    Diagnostic::error(
                        "unknown-mode",
                        format!("scenario `{}`: `{element}` has modes {}, not `{mode}`", s.name, modes.join(", ")),
                    )
                    .at(place),
                ),
                Some(_) => {}
            }
        }
    }

    fn scenario_span(&mut self, i: usize, s: &Scenario) {
        let at = |field: &str| Place::Scenario(i, field.to_owned());
        if !(s.t_start.is_finite() && s.stop.t_end.is_finite() && s.stop.t_end > s.t_start) {
            self.push(
                Diagnostic::error(
                    "bad-time-span",
                    format!(
                        "scenario `{}` ends at t = {} which is not after its start t = {}",
                        s.name, s.stop.t_end, s.t_start
                    ),
                )
                .at(at("stop")),
            );
        }
        if let Some(when) = &s.stop.when {
            match expr::comparison(when, &self.limits) {
                Ok((_, used)) => {
                    let what = format!("scenario `{}` stop condition", s.name);
                    self.names_in_scope(
                        when,
                        &used,
                        at("stop.when"),
                        Context::StopCondition,
                        &what,
                        &[],
                    );
                }
                Err(e) => self.push(
                    Diagnostic::error(
                        "expression-syntax",
                        format!(
                            "scenario `{}` stop condition `{when}`: {}",
                            s.name, e.message
                        ),
                    )
                    .at(at("stop.when"))
                    .at_offset(e.offset),
                ),
            }
        }
    }

    fn scenario_solver(&mut self, i: usize, s: &Scenario) {
        let at = |field: &str| Place::Scenario(i, field.to_owned());
        let solver = &s.solver;
        for (name, value) in [("rtol", solver.rtol), ("atol", solver.atol)] {
            if !(value.is_finite() && value > 0.0) {
                self.push(
                    Diagnostic::error(
                        "bad-tolerance",
                        format!(
                            "scenario `{}`: solver {name} = {value} must be a positive number",
                            s.name
                        ),
                    )
                    .at(at("")),
                );
            }
        }
        if let Some(step) = solver.output_step
            && !(step.is_finite() && step > 0.0)
        {
            self.push(
                Diagnostic::error(
                    "bad-output-step",
                    format!(
                        "scenario `{}`: output_step = {step} must be a positive number",
                        s.name
                    ),
                )
                .at(at("")),
            );
        }
    }
}
