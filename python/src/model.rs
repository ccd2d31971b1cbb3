//! A loaded model: its description, and where its simulators come from (the generated
//! code compiled into this module for a built-in model, the equations IR through the
//! interpreter for any other), both through the application layer (`graphsim_app`).

use crate::errors::{self, model_error};
use graphsim_app::{LoadedModel, SourceError, SystemSource};
use graphsim_core::equations::Equations;
use graphsim_core::sim::{Execution, HybridSystem, InterpretedSystem};
use graphsim_core::{CheckOptions, Limits, Model, SourceMap};
use graphsim_generated::builtin_model;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

#[pyclass(module = "graphsim._graphsim", name = "NativeModel", frozen)]
pub struct NativeModel {
    pub model: Arc<Model>,
    pub source: SystemSource,
    /// The file or built-in name it was loaded from, for messages.
    pub origin: String,
    pub source_map: Arc<SourceMap>,
    /// The limits read from the environment when it was loaded, bounding its runs.
    pub limits: Limits,
}

impl NativeModel {
    /// A fresh system with the model's parameters.
    pub fn system(&self) -> Box<dyn HybridSystem + Send> {
        self.source.make()
    }

    fn interpreted(
        model: Model,
        equations: Equations,
        origin: String,
        source_map: SourceMap,
        limits: Limits,
    ) -> PyResult<NativeModel> {
        let execution = execution_from_environment()?;
        let system = InterpretedSystem::new(equations)
            .map_err(|e| model_error(&format!("{origin}: {e}"), &[], None))?
            .with_execution(execution)
            .within(limits);
        Ok(NativeModel {
            model: Arc::new(model),
            source: SystemSource::Interpreted(Arc::new(system)),
            origin,
            source_map: Arc::new(source_map),
            limits,
        })
    }

    /// The saved equations file's text (a model that runs its generated code has no IR).
    fn saved(&self) -> Option<String> {
        match &self.source {
            SystemSource::Interpreted(system) => Some(graphsim_core::saved_equations(
                &self.model,
                system.equations(),
            )),
            SystemSource::Generated(_) => None,
        }
    }
}

/// `GRAPHSIM_EXECUTION`'s choice, or a `SettingError` naming the variable.
fn execution_from_environment() -> PyResult<Execution> {
    Execution::from_environment().map_err(|e| errors::setting_error(&e.to_string()))
}

/// The limits `GRAPHSIM_LIMIT_*` set, or a `SettingError` naming the variable.
fn limits_from_environment() -> PyResult<Limits> {
    Limits::from_env().map_err(|e| errors::setting_error(&e.to_string()))
}

/// Models derived in this process, by file text, so each is derived once.
static DERIVED: Mutex<Option<HashMap<String, Arc<InterpretedSystem>>>> = Mutex::new(None);

/// The text a model file's derivation is cached under: the model written back whole,
/// includes joined, so that an edited include is a different model.
fn cache_key(model: &Model) -> String {
    graphsim_core::write_model(model)
}

/// Reads and checks a model the way the CLI does (the application layer's `load`);
/// `strict_units` makes unit findings errors.
fn read_checked(name: &str, strict_units: bool, limits: Limits) -> PyResult<LoadedModel> {
    let options = CheckOptions::default()
        .strict_units(strict_units)
        .within(limits);
    let checked = graphsim_app::load(name, &options);
    let checked = match checked.into_valid() {
        Ok(model) => return Ok(model),
        Err(checked) => checked,
    };
    let message = format!(
        "{}: {} error(s); the model is not valid",
        checked.source.file.display(),
        checked.error_count()
    );
    Err(model_error(
        &message,
        &checked.diagnostics,
        Some(&checked.source),
    ))
}

/// A failed derivation as the exception that says why.
fn source_error(error: &SourceError, source: &SourceMap) -> PyErr {
    match error {
        SourceError::Derive(e) => errors::derive_error(e, source),
        SourceError::Execution(e) => errors::setting_error(&e.to_string()),
        SourceError::Internal(e) => model_error(&format!("internal error: {e}"), &[], None),
    }
}

/// Derives a model's equations (symbolica, behind graphsim's machine-wide lock), or takes
/// them from this process's earlier derivation of the same model; the system runs as
/// `execution` says.
fn derived(
    model: &LoadedModel,
    lock_timeout: Option<f64>,
    execution: Execution,
    limits: Limits,
    py: Python<'_>,
) -> PyResult<SystemSource> {
    let key = cache_key(model.model());
    let cached = DERIVED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(HashMap::new)
        .get(&key)
        .cloned();
    if let Some(found) = cached {
        let system = found
            .as_ref()
            .clone()
            .with_execution(execution)
            .within(limits);
        return Ok(SystemSource::Interpreted(Arc::new(system)));
    }
    errors::symbolica_notice(py)?;
    let mut lock = graphsim_symbolic::LockOptions::from_env()
        .map_err(|e| errors::setting_error(&e.to_string()))?
        .on_wait(errors::say_lock_wait);
    if let Some(seconds) = lock_timeout {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(errors::setting_error(&format!(
                "lock_timeout = {seconds} must be a number of seconds, 0 or more"
            )));
        }
        lock = lock.with_timeout(std::time::Duration::from_secs_f64(seconds));
    }
    let choice = graphsim_app::CodeChoice {
        interpreted: true,
        execution: Ok(execution),
        derive: graphsim_symbolic::Options::default()
            .within(limits)
            .with_lock(lock),
    };
    let derived = py.detach(|| SystemSource::derive(model, &choice, || {}));
    let source = derived.map_err(|e| source_error(&e, &model.source))?;
    if let SystemSource::Interpreted(system) = &source {
        DERIVED
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_or_insert_with(HashMap::new)
            .insert(key, system.clone());
    }
    Ok(source)
}

/// Loads a model file or a built-in model; `interpreted` runs a built-in model's IR
/// instead of its generated code; a derivation waits `lock_timeout` seconds at most for
/// symbolica's lock (`GRAPHSIM_LOCK_TIMEOUT`, else as long as it takes); `strict_units`
/// refuses a model with any unit finding.
#[pyfunction]
#[pyo3(signature = (name_or_path, interpreted = false, lock_timeout = None, strict_units = false))]
pub fn load(
    py: Python<'_>,
    name_or_path: &str,
    interpreted: bool,
    lock_timeout: Option<f64>,
    strict_units: bool,
) -> PyResult<NativeModel> {
    let limits = limits_from_environment()?;
    let loaded = read_checked(name_or_path, strict_units, limits)?;
    let source = match SystemSource::generated(&loaded).filter(|_| !interpreted) {
        Some(source) => source,
        // Before the derivation, which may take minutes.
        None => derived(
            &loaded,
            lock_timeout,
            execution_from_environment()?,
            limits,
            py,
        )?,
    };
    Ok(NativeModel {
        model: Arc::new(loaded.graph.model().clone()),
        source,
        origin: name_or_path.to_owned(),
        source_map: Arc::new(loaded.source),
        limits,
    })
}

/// Loads a saved equations file: no derivation, no symbolica.
#[pyfunction]
pub fn load_equations(py: Python<'_>, path: &str) -> PyResult<NativeModel> {
    let limits = limits_from_environment()?;
    let read = py.detach(|| graphsim_core::read_saved_equations(Path::new(path), &limits));
    from_saved(read, path, limits)
}

/// A model from the text a pickled model carries.
#[pyfunction]
fn restore_saved(py: Python<'_>, bytes: &[u8]) -> PyResult<NativeModel> {
    let limits = limits_from_environment()?;
    let read =
        py.detach(|| graphsim_core::parse_saved_equations("<pickled model>", bytes, &limits));
    from_saved(read, "<pickled model>", limits)
}

/// A built-in model from its name in a pickle.
#[pyfunction]
fn restore_builtin(name: &str) -> PyResult<NativeModel> {
    let builtin = builtin_model(name).ok_or_else(|| {
        model_error(
            &format!("no built-in model `{name}` in this graphsim"),
            &[],
            None,
        )
    })?;
    let limits = limits_from_environment()?;
    let loaded = graphsim_generated::parse_builtin(builtin, &limits);
    let model = loaded
        .model
        .ok_or_else(|| model_error(&format!("built-in model `{name}` does not read"), &[], None))?;
    Ok(NativeModel {
        model: Arc::new(model),
        source: SystemSource::Generated(builtin),
        origin: name.to_owned(),
        source_map: Arc::new(loaded.source),
        limits,
    })
}

fn from_saved(
    read: Result<(Model, Equations), graphsim_core::SavedEquationsError>,
    origin: &str,
    limits: Limits,
) -> PyResult<NativeModel> {
    match read {
        Ok((model, equations)) => {
            let source_map = SourceMap::new(Path::new(origin), &graphsim_core::write_model(&model));
            NativeModel::interpreted(model, equations, origin.to_owned(), source_map, limits)
        }
        Err(graphsim_core::SavedEquationsError::Model { diagnostics, .. }) => Err(model_error(
            &format!("{origin}: the model it holds is not valid"),
            &diagnostics,
            None,
        )),
        Err(e) => Err(model_error(&e.to_string(), &[], None)),
    }
}

#[pymethods]
impl NativeModel {
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }

    #[getter]
    fn description(&self) -> &str {
        &self.model.description
    }

    #[getter]
    fn origin(&self) -> &str {
        &self.origin
    }

    /// "generated" or "interpreted".
    #[getter]
    fn path(&self) -> &'static str {
        self.source.label()
    }

    /// How an interpreted model runs its tapes: "compiled" or "interpreted"; None for
    /// generated code.
    #[getter]
    fn execution(&self) -> Option<&'static str> {
        match &self.source {
            SystemSource::Generated(_) => None,
            SystemSource::Interpreted(system) => Some(system.execution().name()),
        }
    }

    /// Each parameter as (name, SI value, unit, description).
    fn parameters(&self) -> Vec<(String, f64, String, String)> {
        self.model
            .parameters
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    p.value,
                    p.unit.clone(),
                    p.description.clone(),
                )
            })
            .collect()
    }

    /// Each input as (name, unit, description).
    fn inputs(&self) -> Vec<(String, String, String)> {
        self.model
            .inputs
            .iter()
            .map(|u| (u.name.clone(), u.unit.clone(), u.description.clone()))
            .collect()
    }

    /// Each output as (name, unit, description); the simulator's order.
    fn outputs(&self) -> Vec<(String, String, String)> {
        let system = self.system();
        system
            .output_names()
            .iter()
            .map(|name| {
                let declared = self.model.outputs.iter().find(|o| o.name == *name);
                (
                    name.clone(),
                    declared.map(|o| o.unit.clone()).unwrap_or_default(),
                    declared.map(|o| o.description.clone()).unwrap_or_default(),
                )
            })
            .collect()
    }

    /// Each scenario as (name, t_end, method, rtol, atol).
    fn scenarios(&self) -> Vec<(String, f64, String, f64, f64)> {
        let system = self.system();
        self.model
            .scenarios
            .iter()
            .filter_map(|s| {
                let plan = graphsim_core::sim::plan(&self.model, &s.name, system.as_ref()).ok()?;
                Some((
                    s.name.clone(),
                    plan.t_end,
                    plan.settings.method.name().to_owned(),
                    plan.settings.rtol,
                    plan.settings.atol,
                ))
            })
            .collect()
    }

    /// The mode names of the simulator, in its order.
    fn modes(&self) -> Vec<String> {
        self.system()
            .modes()
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// `graphsim check --json`'s report, as JSON text.
    fn check(&self) -> String {
        let options = CheckOptions::default().within(self.limits);
        let report = graphsim_core::check_with(&self.model, &options);
        let valid = report.graph.is_some() && report.is_ok();
        graphsim_core::check::report_json(
            report.graph.as_ref().filter(|_| valid),
            &report.diagnostics,
            &self.source_map,
        )
        .to_string()
    }

    /// The model as TOML, includes joined.
    fn to_toml(&self) -> String {
        graphsim_core::write_model(&self.model)
    }

    /// Writes the model and its equations IR to `path` (through a temporary file, so a
    /// failure leaves nothing half-written).
    fn save_equations(&self, py: Python<'_>, path: &str) -> PyResult<()> {
        let Some(text) = self.saved() else {
            return Err(errors::setting_error(&format!(
                "`{}` runs its generated code and has no equations IR in this process; \
                 load it with interpreted=True to save its equations",
                self.model.name
            )));
        };
        py.detach(|| graphsim_core::write_atomically(Path::new(path), text.as_bytes()))
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{path}: {e}")))
    }

    /// Pickles a built-in model by name, any other with its equations (so that whoever
    /// unpickles it, a Dask worker say, needs no derivation and no symbolica).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let module = py.import("graphsim._graphsim")?;
        match &self.source {
            SystemSource::Generated(builtin) => Ok((
                module.getattr("restore_builtin")?,
                (builtin.name,).into_pyobject(py)?.into_any(),
            )),
            SystemSource::Interpreted(system) => {
                let text = graphsim_core::saved_equations(&self.model, system.equations());
                Ok((
                    module.getattr("restore_saved")?,
                    (PyBytes::new(py, text.as_bytes()),)
                        .into_pyobject(py)?
                        .into_any(),
                ))
            }
        }
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeModel>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(load_equations, m)?)?;
    m.add_function(wrap_pyfunction!(restore_saved, m)?)?;
    m.add_function(wrap_pyfunction!(restore_builtin, m)?)?;
    Ok(())
}
