//! From a model's scenario to a [`RunSetup`]: inputs as functions of time, the initial
//! mode and state, the stop rule and the solver settings.

use super::{HybridSystem, RunSetup, Settings, StopRule, TableSpan, TimeFunction};
use crate::expr;
use crate::model::{InputFunction, InputTable, Model, Scenario};
use std::sync::Arc;

/// The inputs of a scenario, evaluated at any time, with where each jumps or bends, the
/// slope of each that is affine between its breakpoints, and the span of each table that
/// does not hold its end values.
pub struct InputPlan {
    functions: Vec<TimeFunction>,
    breakpoints: Vec<Vec<f64>>,
    slopes: InputSlopes,
    spans: Vec<Option<TableSpan>>,
}

/// The slopes of inputs that are affine in time between their breakpoints (constants,
/// steps, ramps, tables read linearly or held): each slope that of the piece beginning at
/// t. A run given them evaluates the inputs once per segment instead of at every stage.
pub struct InputSlopes {
    /// None for an input that is not affine between breakpoints (an expression).
    functions: Vec<Option<TimeFunction>>,
}

impl InputSlopes {
    pub fn new(functions: Vec<Option<TimeFunction>>) -> InputSlopes {
        InputSlopes { functions }
    }

    /// `inputs` inputs that hold their values between breakpoints.
    pub fn held(inputs: usize) -> InputSlopes {
        InputSlopes::new((0..inputs).map(|_| Some(flat())).collect())
    }

    /// Whether every input is affine between breakpoints.
    pub fn all_affine(&self) -> bool {
        self.functions.iter().all(Option::is_some)
    }

    /// The slopes at `t` (of an input that is not affine: NaN, which no run reads, since
    /// it is given slopes only when all are).
    pub fn evaluate(&self, t: f64, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(&self.functions) {
            *o = f.as_ref().map_or(f64::NAN, |f| f(t));
        }
    }
}

impl std::fmt::Debug for InputSlopes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InputSlopes({} inputs)", self.functions.len())
    }
}

/// A function that holds `x`.
pub(super) fn constant(x: f64) -> TimeFunction {
    Box::new(move |_| x)
}

/// The slope of a function that holds its value.
pub(super) fn flat() -> TimeFunction {
    constant(0.0)
}

/// A table's value at each time (the table shared, as an override holds it, not copied).
pub(super) fn table_value(table: Arc<InputTable>) -> TimeFunction {
    Box::new(move |t| table.value_at(t))
}

/// A table's slope, of the piece beginning at each time.
pub(super) fn table_slope(table: Arc<InputTable>) -> TimeFunction {
    Box::new(move |t| table.slope_at(t))
}

impl std::fmt::Debug for InputPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InputPlan({} inputs)", self.functions.len())
    }
}

impl InputPlan {
    /// Inputs that are smooth functions of time.
    pub fn new(functions: Vec<TimeFunction>) -> InputPlan {
        let n = functions.len();
        InputPlan {
            functions,
            breakpoints: vec![Vec::new(); n],
            slopes: InputSlopes::new((0..n).map(|_| None).collect()),
            spans: vec![None; n],
        }
    }

    pub fn evaluate(&self, t: f64, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(&self.functions) {
            *o = f(t);
        }
    }

    /// Replaces input `k`'s function, with the times it jumps or bends and its slope where
    /// it is affine between them.
    pub fn replace(
        &mut self,
        k: usize,
        function: TimeFunction,
        breakpoints: Vec<f64>,
        slope: Option<TimeFunction>,
    ) {
        self.functions[k] = function;
        self.breakpoints[k] = breakpoints;
        self.slopes.functions[k] = slope;
        self.spans[k] = None;
    }

    /// Every input's breakpoints strictly inside (t_start, t_end), in order, once each.
    fn breakpoints_within(&self, t_start: f64, t_end: f64) -> Vec<f64> {
        let mut times: Vec<f64> = self
            .breakpoints
            .iter()
            .flatten()
            .copied()
            .filter(|&b| b > t_start && b < t_end)
            .collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }
}

/// A scenario input's function of time (an expression's is the system's to give) and,
/// where it is affine between its breakpoints, its slope there. The two share a table's
/// one copy.
fn input_functions(
    function: &InputFunction,
    expression: Option<TimeFunction>,
) -> (Option<TimeFunction>, Option<TimeFunction>) {
    let (value, slope): (TimeFunction, TimeFunction) = match function {
        &InputFunction::Constant(x) => (constant(x), flat()),
        &InputFunction::Ramp {
            from,
            to,
            start,
            duration,
        } => {
            let slope = (to - from) / duration;
            (
                Box::new(move |t| {
                    if t <= start {
                        from
                    } else if t >= start + duration {
                        to
                    } else {
                        from + (to - from) * (t - start) / duration
                    }
                }),
                Box::new(move |t| {
                    if t >= start && t < start + duration {
                        slope
                    } else {
                        0.0
                    }
                }),
            )
        }
        &InputFunction::Step { before, after, at } => (
            Box::new(move |t| if t < at { before } else { after }),
            flat(),
        ),
        InputFunction::Table(table) => {
            let table = Arc::new(table.clone());
            (table_value(table.clone()), table_slope(table))
        }
        InputFunction::Expression(_) => return (expression, None),
    };
    (Some(value), Some(slope))
}

/// A scenario ready to run, apart from the settings a caller may override.
#[derive(Debug)]
#[non_exhaustive]
pub struct Plan {
    pub scenario: String,
    pub t_start: f64,
    pub t_end: f64,
    pub mode: usize,
    pub state: Vec<f64>,
    pub inputs: InputPlan,
    pub stop: Option<StopRule>,
    pub settings: Settings,
}

impl Plan {
    /// The plan's run on `system`, its inputs the plan's own (generic over the system's
    /// type, so that a caller holding the concrete system gets its right-hand side inlined).
    pub fn simulate<S: HybridSystem + ?Sized>(
        &self,
        system: &mut S,
    ) -> Result<super::Trajectory, super::SimError> {
        let inputs = |t: f64, u: &mut [f64]| self.inputs.evaluate(t, u);
        super::simulate(system, &self.setup(&inputs))
    }

    /// The run setup, borrowing the input functions (and the plan's slopes of them, when
    /// every input is affine between breakpoints).
    pub fn setup<'a>(&'a self, inputs: &'a dyn Fn(f64, &mut [f64])) -> RunSetup<'a> {
        let slopes = &self.inputs.slopes;
        RunSetup {
            t_start: self.t_start,
            t_end: self.t_end,
            mode: self.mode,
            state: self.state.clone(),
            inputs,
            input_slopes: slopes.all_affine().then_some(slopes),
            stop: self.stop.clone(),
            settings: self.settings,
            breakpoints: self.inputs.breakpoints_within(self.t_start, self.t_end),
            tables: self.inputs.spans.iter().flatten().cloned().collect(),
        }
    }
}

/// Why a scenario cannot be planned for a system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    #[error("model `{model}` has no scenario `{scenario}`; its scenarios are: {}{}", list(.known), crate::suggest::did_you_mean(crate::suggest::closest(.scenario, .known.iter().map(String::as_str))))]
    UnknownScenario {
        model: String,
        scenario: String,
        known: Vec<String>,
    },
    #[error("scenario `{scenario}` gives no function for input `{input}`")]
    MissingInput { scenario: String, input: String },
    #[error("scenario `{scenario}` input `{input}`: its expression has no compiled form")]
    NoCompiledInput { scenario: String, input: String },
    #[error("the system has no modes")]
    NoModes,
    #[error("scenario `{scenario}`: no mode has the initial element modes {wanted:?}")]
    NoInitialMode {
        scenario: String,
        wanted: Vec<(String, String)>,
    },
    #[error("scenario `{scenario}`: the initial value of {state} is {value}")]
    BadInitial {
        scenario: String,
        state: String,
        value: f64,
    },
    #[error("scenario `{scenario}` gives no initial value for state {state} (mode {mode})")]
    MissingInitial {
        scenario: String,
        state: String,
        mode: String,
    },
    #[error(
        "scenario `{scenario}` stop condition `{condition}`: one side must be an output ({}) and the other a number",
        .outputs.join(", ")
    )]
    StopCondition {
        scenario: String,
        condition: String,
        outputs: Vec<String>,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".to_owned()
    } else {
        names.join(", ")
    }
}

/// Scenario `name` of `model`, or the error that lists its scenarios.
pub fn find_scenario<'m>(model: &'m Model, name: &str) -> Result<&'m Scenario, PlanError> {
    scenario_index(model, name).map(|k| &model.scenarios[k])
}

/// Where scenario `name` is among the model's, or the error listing them.
pub(crate) fn scenario_index(model: &Model, name: &str) -> Result<usize, PlanError> {
    model
        .scenarios
        .iter()
        .position(|s| s.name == name)
        .ok_or_else(|| PlanError::UnknownScenario {
            model: model.name.clone(),
            scenario: name.to_owned(),
            known: model.scenarios.iter().map(|s| s.name.clone()).collect(),
        })
}

/// Builds the plan of scenario `name` of `model` for `system`; inputs written as
/// expressions come from [`HybridSystem::scenario_input`].
pub fn plan(model: &Model, name: &str, system: &dyn HybridSystem) -> Result<Plan, PlanError> {
    let scenario = find_scenario(model, name)?;
    let inputs = input_plan(scenario, system)?;
    let mode = initial_mode(scenario, system)?;
    let state = initial_state(scenario, system, mode)?;
    let stop = match &scenario.stop.when {
        Some(when) => Some(
            stop_rule(when, system).ok_or_else(|| PlanError::StopCondition {
                scenario: name.to_owned(),
                condition: when.clone(),
                outputs: system.output_names().to_vec(),
            })?,
        ),
        None => None,
    };
    Ok(Plan {
        scenario: name.to_owned(),
        t_start: scenario.t_start,
        t_end: scenario.stop.t_end,
        mode,
        state,
        inputs,
        stop,
        settings: Settings::from(&scenario.solver),
    })
}

/// The mode the scenario starts in: each element in the scenario's mode, else in its
/// first.
fn initial_mode(scenario: &Scenario, system: &dyn HybridSystem) -> Result<usize, PlanError> {
    let first = system.modes().first().ok_or(PlanError::NoModes)?;
    let wanted: Vec<(String, String)> = first
        .elements
        .iter()
        .map(|(element, default)| {
            let mode = scenario
                .modes
                .iter()
                .find(|(e, _)| e == element)
                .map_or(default, |(_, m)| m);
            (element.clone(), mode.clone())
        })
        .collect();
    system
        .find_mode(&wanted)
        .ok_or_else(|| PlanError::NoInitialMode {
            scenario: scenario.name.clone(),
            wanted,
        })
}

fn initial_state(
    scenario: &Scenario,
    system: &dyn HybridSystem,
    mode: usize,
) -> Result<Vec<f64>, PlanError> {
    let info = &system.modes()[mode];
    let mut state = Vec::with_capacity(info.states.len());
    for st in &info.states {
        match scenario.initial.iter().find(|(n, _)| n == &st.name) {
            Some((_, v)) if v.is_finite() => state.push(*v),
            Some((_, v)) => {
                return Err(PlanError::BadInitial {
                    scenario: scenario.name.clone(),
                    state: st.name.clone(),
                    value: *v,
                });
            }
            None => {
                return Err(PlanError::MissingInitial {
                    scenario: scenario.name.clone(),
                    state: st.name.clone(),
                    mode: info.name.clone(),
                });
            }
        }
    }
    Ok(state)
}

fn input_plan(scenario: &Scenario, system: &dyn HybridSystem) -> Result<InputPlan, PlanError> {
    let (mut functions, mut breakpoints, mut slopes, mut spans) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for input in system.input_names() {
        let Some((_, function)) = scenario.inputs.iter().find(|(n, _)| n == input) else {
            return Err(PlanError::MissingInput {
                scenario: scenario.name.clone(),
                input: input.clone(),
            });
        };
        let expression = system.scenario_input(&scenario.name, input);
        let (value, slope) = input_functions(function, expression);
        let value = value.ok_or_else(|| PlanError::NoCompiledInput {
            scenario: scenario.name.clone(),
            input: input.clone(),
        })?;
        functions.push(value);
        breakpoints.push(function.breakpoints());
        slopes.push(slope);
        spans.push(match function {
            InputFunction::Table(table) if !table.hold => {
                let (first, last) = table.span();
                Some(TableSpan {
                    input: input.clone(),
                    first,
                    last,
                })
            }
            _ => None,
        });
    }
    Ok(InputPlan {
        functions,
        breakpoints,
        slopes: InputSlopes::new(slopes),
        spans,
    })
}

/// `output >= number` (or `<=`, or with the sides swapped) as a stop rule.
pub(crate) fn stop_rule(when: &str, system: &dyn HybridSystem) -> Option<StopRule> {
    // A stop rule is an output's name and a number: the default bounds on an expression
    // are far above any text of that form.
    let (cmp, _) = expr::comparison(when, &crate::Limits::default()).ok()?;
    let (lhs, rhs) = (cmp.lhs.trim(), cmp.rhs.trim());
    let output = |name: &str| system.output_names().iter().position(|n| n == name);
    let rising = matches!(
        cmp.op,
        expr::ComparisonOp::GreaterEqual | expr::ComparisonOp::Greater
    );
    let (index, threshold, rising) = match (
        output(lhs),
        rhs.parse::<f64>(),
        output(rhs),
        lhs.parse::<f64>(),
    ) {
        (Some(i), Ok(x), _, _) => (i, x, rising),
        (_, _, Some(i), Ok(x)) => (i, x, !rising),
        _ => return None,
    };
    Some(StopRule::new(index, threshold, rising, when))
}

#[cfg(test)]
mod tests {
    use super::input_functions;
    use crate::model::{InputFunction, InputTable, Interpolation};

    /// Each affine kind of input, followed from the start of each piece between its
    /// breakpoints along its slope there, gives its own values throughout the piece.
    #[test]
    fn affine_inputs_are_their_value_at_a_piece_start_plus_the_slope_times_the_time_since() {
        let table = |interpolation| {
            InputFunction::Table(InputTable::new(
                vec![0.5, 1.0, 2.5, 3.0],
                vec![4.0, -2.0, 7.0, 7.5],
                interpolation,
                true,
            ))
        };
        let kinds = [
            InputFunction::Constant(3.0),
            InputFunction::Step {
                before: 1.0,
                after: -4.0,
                at: 1.2,
            },
            InputFunction::Ramp {
                from: 200.0,
                to: 510.0,
                start: 0.7,
                duration: 1.9,
            },
            table(Interpolation::Linear),
            table(Interpolation::Previous),
        ];
        for function in &kinds {
            let (Some(value), Some(slope)) = input_functions(function, None) else {
                panic!("{function:?} is affine and not an expression");
            };
            let mut starts = function.breakpoints();
            starts.insert(0, -1.0);
            let ends = starts[1..].iter().copied().chain([4.0]);
            for (start, end) in starts.clone().into_iter().zip(ends) {
                let (at_start, rate) = (value(start), slope(start));
                for k in 0..10 {
                    let t = start + (end - start) * k as f64 / 10.0;
                    let followed = at_start + (t - start) * rate;
                    assert!(
                        (followed - value(t)).abs() <= 1e-12 * value(t).abs().max(1.0),
                        "{function:?} at {t}: {followed} along the slope, {} its value",
                        value(t)
                    );
                }
            }
        }
        let expression = InputFunction::Expression("sin(t)".to_owned());
        let given = super::constant(1.0);
        let (value, slope) = input_functions(&expression, Some(given));
        assert!(value.is_some(), "the system's function");
        assert!(slope.is_none(), "an expression is not affine");
    }
}
