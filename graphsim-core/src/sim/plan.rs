//! From a model's scenario to a [`RunSetup`]: inputs as functions of time, the initial
//! mode and state, the stop rule and the solver settings.

use super::{HybridSystem, RunSetup, Settings, StopRule};
use crate::expr;
use crate::model::{InputFunction, Model, Scenario};

/// A scenario input as a function of time.
pub type TimeFunction = Box<dyn Fn(f64) -> f64>;

/// The inputs of a scenario, evaluated at any time.
pub struct InputPlan {
    functions: Vec<TimeFunction>,
}

impl std::fmt::Debug for InputPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InputPlan({} inputs)", self.functions.len())
    }
}

impl InputPlan {
    pub fn evaluate(&self, t: f64, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(&self.functions) {
            *o = f(t);
        }
    }
}

fn time_function(
    function: &InputFunction,
    expression: impl FnOnce(&str) -> Option<TimeFunction>,
) -> Option<TimeFunction> {
    Some(match *function {
        InputFunction::Constant(x) => Box::new(move |_| x),
        InputFunction::Ramp {
            from,
            to,
            start,
            duration,
        } => Box::new(move |t| {
            if t <= start {
                from
            } else if t >= start + duration {
                to
            } else {
                from + (to - from) * (t - start) / duration
            }
        }),
        InputFunction::Step { before, after, at } => {
            Box::new(move |t| if t < at { before } else { after })
        }
        InputFunction::Expression(ref text) => return expression(text),
    })
}

/// A scenario ready to run, apart from the settings a caller may override.
#[derive(Debug)]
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
    /// The run setup, borrowing the input functions.
    pub fn setup<'a>(&self, inputs: &'a dyn Fn(f64, &mut [f64])) -> RunSetup<'a> {
        RunSetup {
            t_start: self.t_start,
            t_end: self.t_end,
            mode: self.mode,
            state: self.state.clone(),
            inputs,
            stop: self.stop.clone(),
            settings: self.settings,
        }
    }
}

/// Builds the plan of scenario `name` of `model` for `system`. `expression` turns an
/// input written as an expression into a function of time (the equations IR has a tape
/// for it; generated code has a function).
pub fn plan(
    model: &Model,
    name: &str,
    system: &dyn HybridSystem,
    expression: &dyn Fn(&str, &str) -> Option<TimeFunction>,
) -> Result<Plan, String> {
    let Some(scenario) = model.scenarios.iter().find(|s| s.name == name) else {
        let names: Vec<&str> = model.scenarios.iter().map(|s| s.name.as_str()).collect();
        return Err(format!(
            "model `{}` has no scenario `{name}`; its scenarios are: {}",
            model.name,
            if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            }
        ));
    };
    let inputs = input_plan(scenario, system, expression)?;
    let modes = system.modes();
    let first = modes.first().ok_or("the system has no modes")?;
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
    let mode = system.find_mode(&wanted).ok_or_else(|| {
        format!("scenario `{name}`: no mode has the initial element modes {wanted:?}")
    })?;
    let mut state = Vec::new();
    for st in &modes[mode].states {
        match scenario.initial.iter().find(|(n, _)| n == &st.name) {
            Some((_, v)) if v.is_finite() => state.push(*v),
            Some((_, v)) => {
                return Err(format!(
                    "scenario `{name}`: the initial value of {} is {v}",
                    st.name
                ));
            }
            None => {
                return Err(format!(
                    "scenario `{name}` gives no initial value for state {} (mode {})",
                    st.name, modes[mode].name
                ));
            }
        }
    }
    let stop = match &scenario.stop.when {
        Some(when) => Some(
            stop_rule(when, system)
                .map_err(|m| format!("scenario `{name}` stop condition `{when}`: {m}"))?,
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
        settings: Settings {
            method: scenario.solver.method,
            rtol: scenario.solver.rtol,
            atol: scenario.solver.atol,
            max_steps: scenario.solver.max_steps,
            output_step: scenario.solver.output_step,
        },
    })
}

fn input_plan(
    scenario: &Scenario,
    system: &dyn HybridSystem,
    expression: &dyn Fn(&str, &str) -> Option<TimeFunction>,
) -> Result<InputPlan, String> {
    let mut functions = Vec::new();
    for input in system.input_names() {
        let Some((_, function)) = scenario.inputs.iter().find(|(n, _)| n == input) else {
            return Err(format!(
                "scenario `{}` gives no function for input `{input}`",
                scenario.name
            ));
        };
        let f =
            time_function(function, |_| expression(&scenario.name, input)).ok_or_else(|| {
                format!(
                    "scenario `{}` input `{input}`: its expression has no compiled form",
                    scenario.name
                )
            })?;
        functions.push(f);
    }
    Ok(InputPlan { functions })
}

/// `output >= number` (or `<=`, or with the sides swapped) as a stop rule.
fn stop_rule(when: &str, system: &dyn HybridSystem) -> Result<StopRule, String> {
    let (cmp, _) = expr::comparison(when).map_err(|e| e.to_string())?;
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
        _ => {
            return Err(format!(
                "one side must be an output ({}) and the other a number",
                system.output_names().join(", ")
            ));
        }
    };
    Ok(StopRule {
        output: index,
        threshold,
        rising,
        description: when.to_owned(),
    })
}
