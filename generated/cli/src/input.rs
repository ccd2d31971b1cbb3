//! The model a command names, loaded through the application layer, and how its
//! problems are shown.

pub use graphsim_app::{Checked, LoadedModel as ModelInput, SystemSource};
use graphsim_core::sim::{Execution, UnknownExecution};
use std::process::ExitCode;

/// What `main` read from the global flags and the environment, once, for every command.
#[derive(Debug, Clone)]
pub struct Context {
    /// How strictly models are checked, and the limits every stage is bounded by.
    pub check: graphsim_core::CheckOptions,
    /// How a derivation waits for symbolica's lock.
    pub lock: graphsim_symbolic::LockOptions,
    /// `GRAPHSIM_EXECUTION`'s choice; a bad value stops only a command that runs the IR.
    pub execution: Result<Execution, UnknownExecution>,
    /// `GRAPHSIM_INJECT_PANIC=derive`: every derivation panics inside the worker, for
    /// the test of its boundary.
    pub inject_panic: bool,
}

impl Context {
    /// How a command runs a model: generated code unless `interpreted`, the IR derived
    /// with `derive`.
    pub fn code(
        &self,
        interpreted: bool,
        derive: graphsim_symbolic::Options,
    ) -> graphsim_app::CodeChoice {
        graphsim_app::CodeChoice {
            interpreted,
            execution: self.execution.clone(),
            derive: self.derive(derive),
        }
    }

    /// The limits every stage is bounded by (`--limit`, `GRAPHSIM_LIMIT_*`).
    pub fn limits(&self) -> &graphsim_core::Limits {
        &self.check.limits
    }

    /// What a derivation derives: `options` within the limits, waiting for the lock as
    /// the flags say, with the injected panic where asked for.
    pub fn derive(&self, options: graphsim_symbolic::Options) -> graphsim_symbolic::Options {
        let options = options.within(*self.limits()).with_lock(self.lock.clone());
        if self.inject_panic {
            options.with_injected_panic()
        } else {
            options
        }
    }
}

/// Reads and checks a model (a file, or a built-in model's name). The files it was read
/// from are protected: no output may replace them.
pub fn read_and_check(context: &Context, name: &str) -> Checked {
    let checked = graphsim_app::load(name, &context.check);
    crate::output::protect(&checked.files);
    checked
}

/// What a command that only runs a model derives: no parameter sensitivities, which
/// take about a sixth of the derivation at 10,000 stages.
pub fn run_only() -> graphsim_symbolic::Options {
    graphsim_symbolic::Options::default().without_sensitivities()
}

/// The code `choice` asks for; a failed derivation is reported with the model's places.
pub fn system_source(
    model: &ModelInput,
    choice: &graphsim_app::CodeChoice,
) -> Result<SystemSource, ExitCode> {
    SystemSource::choose(model, choice, crate::symbolica_notice).map_err(|e| unavailable(model, &e))
}

/// The equations IR derived as `choice` says, whatever the model.
pub fn interpreted_source(
    model: &ModelInput,
    choice: &graphsim_app::CodeChoice,
) -> Result<SystemSource, ExitCode> {
    SystemSource::derive(model, choice, crate::symbolica_notice).map_err(|e| unavailable(model, &e))
}

/// Why a model's code could not be had: its diagnostics (exit 2), or a fault in graphsim
/// itself (exit 3).
fn unavailable(model: &ModelInput, error: &graphsim_app::SourceError) -> ExitCode {
    match error {
        graphsim_app::SourceError::Derive(e) if e.is_internal() => {
            crate::errln!("error: {e}");
            ExitCode::from(crate::EXIT_NUMERICAL)
        }
        _ => refuse(model, &error.diagnostics()),
    }
}

/// Says why a derivation failed and gives the exit code for it: the model's fault (2,
/// with its diagnostics placed in the file), the lock's timeout (5), a lock file that
/// cannot be opened (4), a fault in graphsim itself (3), or the worker not starting (1).
pub fn derivation_failed(
    error: &graphsim_symbolic::DeriveError,
    source: &graphsim_core::SourceMap,
) -> ExitCode {
    use graphsim_symbolic::{DeriveError, WorkerError};
    let code = match error {
        DeriveError::Model(diagnostics) => {
            crate::err!(
                "{}",
                graphsim_core::diagnostic::render(diagnostics, Some(source))
            );
            return ExitCode::from(crate::EXIT_BAD_INPUT);
        }
        DeriveError::Worker(WorkerError::LockTimeout { .. }) => crate::EXIT_LOCK_TIMEOUT,
        DeriveError::Worker(WorkerError::LockFile { .. } | WorkerError::Lock { .. }) => {
            crate::EXIT_IO
        }
        e if e.is_internal() => crate::EXIT_NUMERICAL,
        _ => 1,
    };
    crate::errln!("error: {error}");
    ExitCode::from(code)
}

/// Prints diagnostics found after checking (the derivation's) with their file, line
/// and column, and gives the bad-input exit code.
pub fn refuse(model: &ModelInput, diagnostics: &[graphsim_core::Diagnostic]) -> ExitCode {
    crate::err!(
        "{}",
        graphsim_core::diagnostic::render(diagnostics, Some(&model.source))
    );
    ExitCode::from(crate::EXIT_BAD_INPUT)
}

/// Loads and checks a model; prints every diagnostic, and returns the model if it is
/// valid.
pub fn load_checked(context: &Context, name: &str) -> Option<ModelInput> {
    let checked = read_and_check(context, name);
    let text = graphsim_core::diagnostic::render(&checked.diagnostics, Some(&checked.source));
    if !text.is_empty() {
        crate::err!("{text}");
    }
    match checked.into_valid() {
        Ok(model) => Some(model),
        Err(checked) => {
            crate::errln!(
                "{}: {} error(s); the model is not valid",
                checked.source.file.display(),
                checked.error_count()
            );
            None
        }
    }
}
