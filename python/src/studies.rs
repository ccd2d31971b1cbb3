//! Studies of many runs or steady states: the characteristic map and the sweep's
//! chunks (which `graphsim.sweep` runs here on threads or on Dask workers).

use crate::errors::{self, setting_error};
use crate::model::NativeModel;
use crate::runs::{overrides_of, state_names};
use graphsim_app::study::{self, StudyError};
use graphsim_app::sweep::{Row, SweepPlan};
use graphsim_core::Limits;
use graphsim_core::sim::{Overrides, RunSummary};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Where each name is in `known`, or the error naming the valid ones.
fn positions(kind: &str, names: &[String], known: &[String]) -> PyResult<Vec<usize>> {
    let mut found: Vec<usize> = Vec::with_capacity(names.len());
    for name in names {
        let Some(k) = known.iter().position(|n| n == name) else {
            let message = format!(
                "the model has no {kind} `{name}`; it has {}",
                known.join(", ")
            );
            return Err(errors::unknown_name(kind, name, known, &message));
        };
        if found.contains(&k) {
            return Err(setting_error(&format!("{kind} `{name}` is given twice")));
        }
        found.push(k);
    }
    Ok(found)
}

fn limit(limits: &Limits, name: &'static str, what: String, size: u64) -> PyResult<()> {
    limits
        .check(name, what, size)
        .map_err(|e| setting_error(&e.to_string()))
}

/// The columns of a sweep's summary, one entry per run.
struct SweepColumns {
    status: Vec<String>,
    t_final: Vec<f64>,
    final_mode: Vec<Option<String>>,
    switches: Vec<i64>,
    switch_times: Vec<String>,
    steps: Vec<i64>,
    /// One column per reported output.
    finals: Vec<Vec<f64>>,
}

impl SweepColumns {
    fn new(runs: usize, reported: usize) -> SweepColumns {
        SweepColumns {
            status: Vec::with_capacity(runs),
            t_final: Vec::with_capacity(runs),
            final_mode: Vec::with_capacity(runs),
            switches: Vec::with_capacity(runs),
            switch_times: Vec::with_capacity(runs),
            steps: Vec::with_capacity(runs),
            finals: vec![Vec::with_capacity(runs); reported],
        }
    }

    fn push(&mut self, outcome: Result<RunSummary, String>, report: &[usize]) {
        match outcome {
            Ok(r) => {
                self.status.push("ok".to_owned());
                self.t_final.push(r.t_final);
                self.switches.push(r.switches.len() as i64);
                self.switch_times.push(r.switch_times());
                self.steps.push(r.steps as i64);
                for (column, &i) in self.finals.iter_mut().zip(report) {
                    column.push(r.outputs[i]);
                }
                self.final_mode.push(Some(r.final_mode));
            }
            Err(message) => {
                self.status.push(format!("failed: {message}"));
                self.t_final.push(f64::NAN);
                self.final_mode.push(None);
                self.switches.push(0);
                self.switch_times.push(String::new());
                self.steps.push(0);
                for column in &mut self.finals {
                    column.push(f64::NAN);
                }
            }
        }
    }

    fn into_dict<'py>(self, py: Python<'py>, reported: &[String]) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        out.set_item("status", self.status)?;
        out.set_item("t_final", self.t_final.into_pyarray(py))?;
        out.set_item("final_mode", self.final_mode)?;
        out.set_item("switches", self.switches.into_pyarray(py))?;
        out.set_item("switch_times", self.switch_times)?;
        out.set_item("steps", self.steps.into_pyarray(py))?;
        let finals = PyList::empty(py);
        for column in self.finals {
            finals.append(column.into_pyarray(py))?;
        }
        out.set_item("report", reported)?;
        out.set_item("finals", finals)?;
        Ok(out)
    }
}

#[pymethods]
impl NativeModel {
    /// Runs `scenario` once per row of `values` (one column per name in `names`), on
    /// `threads` threads of a pool of its own, and returns each run's summary.
    #[pyo3(signature = (scenario, names, values, report=None, threads=None, settings=None))]
    #[allow(clippy::too_many_arguments)] // the Python call's arguments, as graphsim.sweep passes them
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        scenario: &str,
        names: Vec<String>,
        values: PyReadonlyArray2<'py, f64>,
        report: Option<Vec<String>>,
        threads: Option<usize>,
        settings: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = overrides_of(settings)?;
        let mut probe = self.system();
        if let Err(e) = settings.plan(&self.model, scenario, probe.as_mut(), &self.limits) {
            return Err(errors::run_error(e, &state_names(probe.as_ref())));
        }
        let parameters = positions("parameter", &names, probe.parameter_names())?;
        let outputs = probe.output_names().to_vec();
        let reported = report.unwrap_or_else(|| outputs.clone());
        let report = positions("output", &reported, &outputs)?;
        let table = values.as_array();
        let (runs, columns) = table.dim();
        if columns != parameters.len() {
            return Err(setting_error(&format!(
                "the sweep's values have {columns} columns for {} parameters",
                parameters.len()
            )));
        }
        limit(
            &self.limits,
            "sweep_runs",
            "the sweep's number of runs".to_owned(),
            runs as u64,
        )?;
        let threads = graphsim_app::sweep::threads(threads, "threads", &self.limits)
            .map_err(|e| setting_error(&e))?;
        if let Some((row, column)) = table
            .indexed_iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(i, _)| i)
        {
            return Err(setting_error(&format!(
                "run {row}'s value of `{}` is not a finite number",
                names[column]
            )));
        }
        let rows: Vec<Row> = table
            .outer_iter()
            .map(|row| names.iter().cloned().zip(row.iter().copied()).collect())
            .collect();
        let outcomes = py.detach(|| self.run_rows(scenario, &rows, &settings, threads))?;
        let mut columns = SweepColumns::new(runs, report.len());
        for outcome in outcomes {
            columns.push(outcome, &report);
        }
        columns.into_dict(py, &reported)
    }

    /// The steady characteristic at the speed ratios `ratios` and input speed `speed`
    /// (the model's `input_speed` by default).
    #[pyo3(signature = (ratios, speed=None))]
    fn characteristic<'py>(
        &self,
        py: Python<'py>,
        ratios: PyReadonlyArray1<'py, f64>,
        speed: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let spec = study::characteristic_spec(&self.model).map_err(study_error)?;
        let ratios = ratios.as_array().to_vec();
        if ratios.is_empty() || ratios.iter().any(|r| !r.is_finite()) {
            return Err(setting_error("ratios must be one or more finite numbers"));
        }
        limit(
            &self.limits,
            "characteristic_points",
            "the characteristic's number of speed ratios".to_owned(),
            ratios.len() as u64,
        )?;
        let speed = study::input_speed(&spec, speed).map_err(study_error)?;
        let (map, system) = py
            .detach(|| {
                study::characteristic(&spec, &self.source, speed, &ratios, &Overrides::new())
            })
            .map_err(study_error)?;
        let modes = system.modes();
        let out = PyDict::new(py);
        let column = |f: fn(&graphsim_core::sim::CharacteristicPoint) -> f64| -> Vec<f64> {
            map.points.iter().map(f).collect()
        };
        out.set_item("input_speed", map.input_speed)?;
        out.set_item("speed_ratio", column(|p| p.speed_ratio).into_pyarray(py))?;
        out.set_item("torque_ratio", column(|p| p.torque_ratio).into_pyarray(py))?;
        out.set_item(
            "capacity_factor",
            column(|p| p.capacity_factor).into_pyarray(py),
        )?;
        out.set_item("efficiency", column(|p| p.efficiency).into_pyarray(py))?;
        out.set_item("input_torque", column(|p| p.input_torque).into_pyarray(py))?;
        out.set_item(
            "output_torque",
            column(|p| p.output_torque).into_pyarray(py),
        )?;
        let mode: Vec<&str> = map
            .points
            .iter()
            .map(|p| modes[p.steady.mode].name.as_str())
            .collect();
        out.set_item("mode", mode)?;
        let names = system.output_names();
        let outputs = PyList::empty(py);
        for k in 0..names.len() {
            let values: Vec<f64> = map.points.iter().map(|p| p.steady.outputs[k]).collect();
            outputs.append(values.into_pyarray(py))?;
        }
        out.set_item("output_names", names)?;
        out.set_item("outputs", outputs)?;
        let transitions: Vec<(f64, &str, &str)> = map
            .transitions
            .iter()
            .map(|&(r, from, to)| (r, modes[from].name.as_str(), modes[to].name.as_str()))
            .collect();
        out.set_item("transitions", transitions)?;
        out.set_item("unresolved", &map.unresolved)?;
        out.set_item("no_torque_from", map.no_torque_from)?;
        Ok(out)
    }
}

impl NativeModel {
    /// Each row's run on a pool of `threads` (the application layer's sweep, as the
    /// CLI's).
    fn run_rows(
        &self,
        scenario: &str,
        rows: &[Row],
        settings: &Overrides,
        threads: usize,
    ) -> PyResult<Vec<Result<RunSummary, String>>> {
        let plan = SweepPlan {
            scenario,
            base: settings,
            rows,
            threads,
            keep_steps: false,
            limits: &self.limits,
        };
        let runs = graphsim_app::sweep::sweep(&self.model, &self.source, &plan, &|_, _, _| {})
            .map_err(|e| setting_error(&e.to_string()))?;
        Ok(runs.into_iter().map(|run| run.summary).collect())
    }
}

/// A study's error as the exception that says why.
fn study_error(error: StudyError) -> PyErr {
    match error {
        StudyError::Overrides(e) => errors::run_error(e, &|_| Vec::new()),
        other => setting_error(&other.to_string()),
    }
}
