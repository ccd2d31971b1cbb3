//! One run from Python: the scenario with its changes, run with the GIL released, and
//! its columns moved into numpy arrays.

use crate::errors::{self, setting_error};
use crate::model::NativeModel;
use graphsim_app::SensitivityFailure;
use graphsim_core::sim::{
    HybridSystem, InputOverride, Method, Overrides, Run, RunError, Simulation,
};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::sync::{Arc, Mutex};

/// The settings a Python call may change: what `graphsim._settings` puts in its dict.
const SETTINGS: [&str; 5] = ["t_end", "method", "rtol", "atol", "output_step"];

/// Overrides holding the solver settings and end time of a Python call's dict, each
/// checked when the run applies it.
pub fn overrides_of(given: Option<&Bound<'_, PyDict>>) -> PyResult<Overrides> {
    let mut overrides = Overrides::new();
    let Some(given) = given else {
        return Ok(overrides);
    };
    for key in given.keys() {
        let key: String = key.extract()?;
        if !SETTINGS.contains(&key.as_str()) {
            let known = SETTINGS.map(str::to_owned);
            let message = format!(
                "there is no setting `{key}`; the settings are {}",
                known.join(", ")
            );
            return Err(errors::unknown_name("setting", &key, &known, &message));
        }
    }
    let number = |key: &str| -> PyResult<Option<f64>> {
        match given.get_item(key)? {
            Some(v) if !v.is_none() => v
                .extract::<f64>()
                .map(Some)
                .map_err(|_| setting_error(&format!("{key} must be a number"))),
            _ => Ok(None),
        }
    };
    overrides.method = match given.get_item("method")? {
        Some(v) if !v.is_none() => {
            Some(method(&v.extract::<String>().map_err(|_| {
                setting_error("method must be a method's name")
            })?)?)
        }
        _ => None,
    };
    overrides.t_end = number("t_end")?;
    overrides.rtol = number("rtol")?;
    overrides.atol = number("atol")?;
    overrides.output_step = number("output_step")?;
    Ok(overrides)
}

fn method(name: &str) -> PyResult<Method> {
    Method::named(name).ok_or_else(|| {
        let known: Vec<String> = Method::ALL.iter().map(|m| m.name().to_owned()).collect();
        let message = format!(
            "there is no method `{name}`; the methods are {}",
            known.join(", ")
        );
        errors::unknown_name("method", name, &known, &message)
    })
}

/// The scenario a call names, or the model's first.
pub fn scenario_name(model: &NativeModel, scenario: Option<&str>) -> PyResult<String> {
    match scenario {
        Some(s) => Ok(s.to_owned()),
        None => model
            .model
            .scenarios
            .first()
            .map(|s| s.name.clone())
            .ok_or_else(|| {
                setting_error(&format!(
                    "model `{}` has no scenarios; add a [scenarios.NAME] table",
                    model.model.name
                ))
            }),
    }
}

/// The first error a Python input function raised during a run (the run is told NaN
/// and stops; the error is raised after it).
type Raised = Arc<Mutex<Option<PyErr>>>;

/// A table of an input over time: linear between its points, its end values held
/// outside them; the run steps onto each of its times.
fn table(
    name: &str,
    t: Vec<f64>,
    v: Vec<f64>,
    limits: &graphsim_core::Limits,
) -> PyResult<InputOverride> {
    let table = graphsim_core::InputTable::new(t, v, graphsim_core::Interpolation::Linear, true);
    match table.problem(limits) {
        Some(problem) => Err(setting_error(&format!("inputs['{name}']: {problem}"))),
        None => Ok(InputOverride::Table(Arc::new(table))),
    }
}

/// A Python function of time as an input; it runs with the GIL taken for each call.
fn callable(name: &str, f: Py<PyAny>, raised: &Raised) -> InputOverride {
    let raised = raised.clone();
    let name = name.to_owned();
    InputOverride::Function(Arc::new(move |t| {
        Python::attach(|py| {
            let value = f.call1(py, (t,)).and_then(|v| v.extract::<f64>(py));
            value.unwrap_or_else(|e| {
                let mut first = raised.lock().unwrap_or_else(|p| p.into_inner());
                if first.is_none() {
                    let note = format!("while evaluating inputs['{name}'] at t = {t}");
                    let _ = e.value(py).call_method1("add_note", (note,));
                    *first = Some(e);
                }
                f64::NAN
            })
        })
    }))
}

/// Python's inputs as overrides: a number, a function of t, or a (times, values) table.
fn input_overrides(
    inputs: Option<&Bound<'_, PyDict>>,
    raised: &Raised,
    limits: &graphsim_core::Limits,
) -> PyResult<Vec<(String, InputOverride)>> {
    let Some(inputs) = inputs else {
        return Ok(Vec::new());
    };
    let mut out = Vec::with_capacity(inputs.len());
    for (key, value) in inputs.iter() {
        let name: String = key.extract()?;
        let input = if let Ok(x) = value.extract::<f64>() {
            InputOverride::Constant(x)
        } else if let Ok(pair) = value.cast::<PyTuple>()
            && pair.len() == 2
        {
            let column = |k: usize| -> PyResult<Vec<f64>> {
                let array: PyReadonlyArray1<f64> = pair.get_item(k)?.extract().map_err(|_| {
                    setting_error(&format!(
                        "inputs['{name}']: a table's times and values must each be one-dimensional sequences of numbers"
                    ))
                })?;
                Ok(array.as_array().to_vec())
            };
            table(&name, column(0)?, column(1)?, limits)?
        } else if value.is_callable() {
            callable(&name, value.clone().unbind(), raised)
        } else {
            return Err(setting_error(&format!(
                "inputs['{name}'] must be a number, a function of t, or a (times, values) table; it is {}",
                value.get_type().name()?
            )));
        };
        out.push((name, input));
    }
    Ok(out)
}

fn named_values(values: Option<&Bound<'_, PyDict>>, what: &str) -> PyResult<Vec<(String, f64)>> {
    let Some(values) = values else {
        return Ok(Vec::new());
    };
    values
        .iter()
        .map(|(k, v)| {
            let name: String = k.extract()?;
            let value: f64 = v
                .extract()
                .map_err(|_| setting_error(&format!("{what}['{name}'] must be a number")))?;
            Ok((name, value))
        })
        .collect()
}

/// The state names of each mode, for a `SimulationError`'s `state`.
pub fn state_names(system: &dyn HybridSystem) -> impl Fn(&str) -> Vec<String> + '_ {
    move |mode: &str| {
        system
            .modes()
            .iter()
            .find(|m| m.name == mode)
            .map(|m| m.states.iter().map(|s| s.name.clone()).collect())
            .unwrap_or_default()
    }
}

/// A run as the dict `graphsim.Run` is made from; its columns become numpy arrays
/// without a copy.
pub fn run_dict<'py>(py: Python<'py>, run: Run) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("scenario", run.scenario())?;
    let parts = run.into_parts();
    out.set_item("t", parts.time.into_pyarray(py))?;
    let columns = PyList::empty(py);
    for column in parts.columns {
        columns.append(column.into_pyarray(py))?;
    }
    out.set_item("names", parts.output_names)?;
    out.set_item("columns", columns)?;
    let modes: Vec<i64> = parts.modes.iter().map(|&m| m as i64).collect();
    out.set_item("mode_index", modes.into_pyarray(py))?;
    out.set_item("mode_names", parts.mode_names)?;
    let events = PyList::empty(py);
    for e in parts.events {
        events.append((e.t, e.element, e.from, e.to))?;
    }
    out.set_item("events", events)?;
    let stats = PyDict::new(py);
    stats.set_item("accepted_steps", parts.stats.accepted_steps)?;
    stats.set_item("rejected_steps", parts.stats.rejected_steps)?;
    stats.set_item("rate_evaluations", parts.stats.rate_evaluations)?;
    stats.set_item("factorizations", parts.stats.factorizations)?;
    out.set_item("stats", stats)?;
    Ok(out)
}

/// Runs a scenario with its changes on a fresh system.
pub fn run_scenario(
    model: &NativeModel,
    scenario: &str,
    overrides: &Overrides,
) -> Result<Run, RunError> {
    Simulation::new(model.system(), (*model.model).clone())
        .within(model.limits)
        .run_with(scenario, overrides)
}

#[pymethods]
impl NativeModel {
    #[pyo3(signature = (scenario=None, params=None, inputs=None, initial=None, settings=None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        scenario: Option<&str>,
        params: Option<&Bound<'py, PyDict>>,
        inputs: Option<&Bound<'py, PyDict>>,
        initial: Option<&Bound<'py, PyDict>>,
        settings: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let scenario = scenario_name(self, scenario)?;
        let mut overrides = overrides_of(settings)?;
        overrides.parameters = named_values(params, "params")?;
        overrides.initial = named_values(initial, "initial")?;
        let raised: Raised = Arc::default();
        overrides.inputs = input_overrides(inputs, &raised, &self.limits)?;
        let outcome = py.detach(|| run_scenario(self, &scenario, &overrides));
        drop(overrides);
        if let Some(e) = raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
            return Err(e);
        }
        match outcome {
            Ok(run) => run_dict(py, run),
            Err(e) => Err(errors::run_error(e, &state_names(self.system().as_ref()))),
        }
    }

    /// Each of `repeats` runs of `scenario` as it stands, timed inside Rust (seconds):
    /// the same work as `simulate` without Python's side of it, for the overhead
    /// benchmark (python/benchmarks/bench.py).
    fn time_native_runs(&self, py: Python<'_>, scenario: &str, repeats: u64) -> PyResult<Vec<f64>> {
        self.limits
            .check("repeats", "repeats", repeats)
            .map_err(|e| setting_error(&e.to_string()))?;
        let overrides = Overrides::new();
        py.detach(|| {
            (0..repeats)
                .map(|_| {
                    let started = std::time::Instant::now();
                    let run = run_scenario(self, scenario, &overrides)?;
                    std::hint::black_box(run);
                    Ok(started.elapsed().as_secs_f64())
                })
                .collect::<Result<Vec<f64>, RunError>>()
        })
        .map_err(|e| errors::run_error(e, &state_names(self.system().as_ref())))
    }

    /// The scenario with ∂state/∂parameter for the named parameters integrated along.
    #[pyo3(signature = (parameters, scenario=None, settings=None))]
    fn sensitivity<'py>(
        &self,
        py: Python<'py>,
        parameters: Vec<String>,
        scenario: Option<&str>,
        settings: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let scenario = scenario_name(self, scenario)?;
        let overrides = overrides_of(settings)?;
        let outcome = py.detach(|| {
            graphsim_app::sensitivity(
                &self.model,
                &self.source,
                &scenario,
                &parameters,
                &overrides,
                &self.limits,
            )
            .map(|(system, trajectory)| Run::new(&scenario, &system, trajectory))
        });
        match outcome {
            Ok(run) => run_dict(py, run),
            Err(SensitivityFailure::Run(e)) => {
                let system = self.system();
                Err(errors::run_error(e, &state_names(system.as_ref())))
            }
            Err(SensitivityFailure::Sensitivity(e)) => match e {
                graphsim_core::sim::SensitivityError::UnknownParameter { name, known } => {
                    let message = format!(
                        "the model has no parameter `{name}`; it has {}",
                        known.join(", ")
                    );
                    Err(errors::unknown_name("parameter", &name, &known, &message))
                }
                other => Err(setting_error(&other.to_string())),
            },
        }
    }
}
