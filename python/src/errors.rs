//! graphsim's errors as the package's exceptions (defined in `graphsim/_errors.py`, with
//! their attributes), so that Python code catches `graphsim.ModelError` and reads
//! `.diagnostics`, never a Rust panic's text.

use graphsim_core::sim::{NameKind, PlanError, RunError, SimError};
use graphsim_core::{Diagnostic, SourceMap};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, Ordering};

/// An exception class of `graphsim._errors` called with a message and keyword
/// attributes.
fn raise(
    class: &str,
    message: &str,
    fill: impl FnOnce(&Bound<'_, PyDict>) -> PyResult<()>,
) -> PyErr {
    Python::attach(|py| {
        let made = (|| -> PyResult<PyErr> {
            let kwargs = PyDict::new(py);
            fill(&kwargs)?;
            let class = py.import("graphsim._errors")?.getattr(class)?;
            let instance = class.call((message,), Some(&kwargs))?;
            Ok(PyErr::from_value(instance))
        })();
        made.unwrap_or_else(|e| e)
    })
}

/// `graphsim.ModelError`: the model does not read, check or derive. The message lists
/// the diagnostics as the CLI renders them (file:line:column, the line, a caret).
pub fn model_error(message: &str, diagnostics: &[Diagnostic], source: Option<&SourceMap>) -> PyErr {
    let rendered = graphsim_core::diagnostic::render(diagnostics, source);
    let full = if rendered.trim().is_empty() {
        message.to_owned()
    } else {
        format!("{message}\n{}", rendered.trim_end())
    };
    // The same fields as `graphsim check --json` gives each diagnostic.
    let none = SourceMap::default();
    let listed: Vec<serde_json::Value> = diagnostics
        .iter()
        .map(|d| graphsim_core::check::diagnostic_json(d, source.unwrap_or(&none)))
        .collect();
    let text = serde_json::Value::Array(listed).to_string();
    raise("ModelError", &full, |kwargs| {
        let parsed = kwargs.py().import("json")?.call_method1("loads", (text,))?;
        kwargs.set_item("diagnostics", parsed)
    })
}

/// `graphsim.SettingError`: a value given to a call that cannot be used.
pub fn setting_error(message: &str) -> PyErr {
    raise("SettingError", message, |_| Ok(()))
}

/// `graphsim.UnknownNameError`: a name that is not the model's, with the ones it has
/// and the nearest of them.
pub fn unknown_name(kind: &str, name: &str, known: &[String], message: &str) -> PyErr {
    let suggestion = graphsim_core::closest(name, known.iter().map(String::as_str));
    raise("UnknownNameError", message, |kwargs| {
        kwargs.set_item("kind", kind)?;
        kwargs.set_item("name", name)?;
        kwargs.set_item("known", known)?;
        kwargs.set_item("suggestion", suggestion)
    })
}

/// `graphsim.SimulationError`: the run started but could not go on; where it stopped.
fn simulation_error(error: &SimError, state_names: &dyn Fn(&str) -> Vec<String>) -> PyErr {
    let at = match error {
        SimError::StepUnderflow { t, mode, state, .. }
        | SimError::NonFinite { t, mode, state }
        | SimError::TooManySteps { t, mode, state, .. }
        | SimError::SingularMass { t, mode, state }
        | SimError::Chattering { t, mode, state, .. } => Some((*t, mode.clone(), state.clone())),
        SimError::System { t, mode, .. } => Some((*t, mode.clone(), Vec::new())),
        _ => None,
    };
    raise("SimulationError", &error.to_string(), |kwargs| {
        let Some((t, mode, state)) = at else {
            return Ok(());
        };
        let names = state_names(&mode);
        let py = kwargs.py();
        let values = PyDict::new(py);
        for (name, value) in names.iter().zip(&state) {
            values.set_item(name, value)?;
        }
        kwargs.set_item("t", t)?;
        kwargs.set_item("mode", mode)?;
        kwargs.set_item("state", values)
    })
}

/// A run's error as the exception it is: a name (scenario, parameter, input, state)
/// the model does not have, a bad setting, or the run failing.
pub fn run_error(error: RunError, state_names: &dyn Fn(&str) -> Vec<String>) -> PyErr {
    match &error {
        RunError::UnknownName { kind, name, known } => {
            let kind = match kind {
                NameKind::Parameter => "parameter",
                NameKind::Input => "input",
                NameKind::State => "state",
                NameKind::Output => "output",
            };
            unknown_name(kind, name, known, &error.to_string())
        }
        RunError::Plan(PlanError::UnknownScenario {
            scenario, known, ..
        }) => unknown_name("scenario", scenario, known, &error.to_string()),
        RunError::Simulation(e) => simulation_error(e, state_names),
        RunError::BadSetting { .. }
        | RunError::EndTime { .. }
        | RunError::GridPoints { .. }
        | RunError::NotFinite { .. }
        | RunError::Plan(_)
        | RunError::System(_) => setting_error(&error.to_string()),
        _ => raise("GraphsimError", &error.to_string(), |_| Ok(())),
    }
}

/// A failed derivation: the model's fault (its diagnostics), or symbolica's lock.
pub fn derive_error(error: &graphsim_symbolic::DeriveError, source: &SourceMap) -> PyErr {
    match error {
        graphsim_symbolic::DeriveError::Model(diagnostics) => model_error(
            &format!("{}: the equations cannot be derived", source.file.display()),
            diagnostics,
            Some(source),
        ),
        graphsim_symbolic::DeriveError::Worker(graphsim_symbolic::WorkerError::LockTimeout {
            holder,
            ..
        }) => raise("LockTimeout", &error.to_string(), |kwargs| {
            kwargs.set_item("lock", holder.path.display().to_string())?;
            kwargs.set_item("holder", holder.process.as_ref().map(|(pid, _)| *pid))
        }),
        other => raise("GraphsimError", &other.to_string(), |_| Ok(())),
    }
}

/// Says on Python's stderr (a notebook's, where it shows) that a derivation waits for
/// symbolica's machine-wide lock, and for whom.
pub fn say_lock_wait(holder: &graphsim_symbolic::LockHolder) {
    Python::attach(|py| {
        let text = format!(
            "graphsim: waiting for the symbolica lock {holder}; symbolica runs one derivation \
             per machine at a time (graphsim.load(..., lock_timeout=SECONDS) gives up instead)\n"
        );
        let said = py
            .import("sys")
            .and_then(|sys| sys.getattr("stderr"))
            .and_then(|stderr| stderr.call_method1("write", (text,)));
        if said.is_err() {
            eprint!("graphsim: waiting for the symbolica lock {holder}");
        }
    });
}

static NOTICE_GIVEN: AtomicBool = AtomicBool::new(false);

/// The first derivation in a process says, once, on stderr, what symbolica's terms are
/// and that derivations queue machine-wide (as the CLI does).
pub fn symbolica_notice(py: Python<'_>) -> PyResult<()> {
    if NOTICE_GIVEN.swap(true, Ordering::Relaxed) {
        return Ok(());
    }
    let text = "graphsim: deriving equations with symbolica (source-available; unlicensed use is \
                non-commercial only, one process on the machine at a time: graphsim queues for \
                its lock and says whom it waits for; see graphsim's README, \"Symbolica's terms\")\n";
    py.import("sys")?
        .getattr("stderr")?
        .call_method1("write", (text,))?;
    Ok(())
}
