//! Finding the model a command names: a file path, or the name of a built-in model.

use graphsim_generated::{BUILTIN_MODELS, builtin_model, load_model};
use std::path::Path;

/// A model read and checked: where it came from, its graph when valid, and every
/// diagnostic of reading and checking.
pub struct Checked {
    pub source: graphsim_core::SourceMap,
    pub graph: Option<graphsim_core::Graph>,
    pub diagnostics: Vec<graphsim_core::Diagnostic>,
}

impl Checked {
    pub fn is_valid(&self) -> bool {
        self.graph.is_some()
            && !self
                .diagnostics
                .iter()
                .any(graphsim_core::Diagnostic::is_error)
    }
}

/// Whether unit diagnostics are errors (`--strict-units`), set once from the flags.
static STRICT_UNITS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

pub fn set_strict_units(strict: bool) {
    STRICT_UNITS.store(strict, std::sync::atomic::Ordering::Relaxed);
}

/// Reads and checks a model (a file, or a built-in model's name). The files it was read
/// from are protected: no output may replace them (a built-in model's are the shipped
/// files in `models/`).
pub fn read_and_check(name: &str) -> Checked {
    let loaded = load_model(name);
    // A built-in model's files are named relative to the repository (`models/...`), not to
    // where the command runs: protect the shipped files themselves.
    let is_builtin = !Path::new(name).exists() && builtin_model(name).is_some();
    let files = match &loaded.model {
        Some(model) if is_builtin => shipped_files(model),
        _ => loaded.files.clone(),
    };
    crate::output::protect(&files);
    let (mut graph, mut diagnostics) = loaded.checked();
    if STRICT_UNITS.load(std::sync::atomic::Ordering::Relaxed) {
        graphsim_core::check::strict_units(&mut diagnostics);
        if diagnostics.iter().any(graphsim_core::Diagnostic::is_error) {
            graph = None;
        }
    }
    Checked {
        source: loaded.source,
        graph,
        diagnostics,
    }
}

/// The files in `models/` a built-in model (and what it includes) was written from.
fn shipped_files(model: &graphsim_core::Model) -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let Some(builtin) = builtin_model(&model.name) else {
        return Vec::new();
    };
    let mut files = vec![root.join(builtin.path)];
    for other in BUILTIN_MODELS {
        if builtin.source.contains(&format!("\"{}.toml\"", other.name)) {
            files.push(root.join(other.path));
        }
    }
    for (path, _) in graphsim_generated::BUILTIN_DATA {
        let name = Path::new(path).file_name().and_then(|n| n.to_str());
        if name.is_some_and(|n| builtin.source.contains(&format!("\"{n}\""))) {
            files.push(root.join(path));
        }
    }
    files
}

/// What a command that only runs a model derives: no parameter sensitivities, which
/// take about a sixth of the derivation at 10,000 stages.
pub fn run_only() -> graphsim_symbolic::Options {
    graphsim_symbolic::Options::default().without_sensitivities()
}

/// How the interpreted path runs its tapes: `GRAPHSIM_EXECUTION=interpreted` keeps the
/// register interpreter (the reference) instead of machine code compiled at run time.
fn execution_from_environment()
-> Result<graphsim_core::sim::Execution, Vec<graphsim_core::Diagnostic>> {
    graphsim_core::sim::Execution::from_environment().map_err(|e| {
        vec![graphsim_core::Diagnostic::error(
            "environment",
            e.to_string(),
        )]
    })
}

/// Where a command gets its simulator: generated code for a built-in model, else the
/// equations IR through the interpreter. Shared by threads, each making its own system.
pub enum SystemSource {
    Generated(&'static graphsim_generated::BuiltinModel),
    Interpreted(Box<graphsim_core::sim::InterpretedSystem>),
}

impl SystemSource {
    /// Derives the equations (symbolica, with `options`) only for a model that has no
    /// generated code, or when `interpreted` asks for the IR; a failed derivation is
    /// reported.
    pub fn for_graph(
        model: &ModelInput,
        interpreted: bool,
        options: graphsim_symbolic::Options,
    ) -> Result<SystemSource, std::process::ExitCode> {
        let graph = &model.graph;
        if !interpreted && let Some(builtin) = graphsim_generated::builtin_for(graph.model()) {
            return Ok(SystemSource::Generated(builtin));
        }
        SystemSource::interpreted_with(model, options)
    }

    /// The equations IR derived with `options` (symbolica), through the interpreter.
    pub fn interpreted_with(
        model: &ModelInput,
        options: graphsim_symbolic::Options,
    ) -> Result<SystemSource, std::process::ExitCode> {
        // Before the derivation, which may take minutes.
        let execution = execution_from_environment().map_err(|d| model.refuse(&d))?;
        crate::symbolica_notice();
        let derived = graphsim_symbolic::derive_with(&model.graph, options);
        graphsim_symbolic::release();
        let system = derived.map_err(|e| e.diagnostics()).and_then(|equations| {
            graphsim_core::sim::InterpretedSystem::new(equations)
                .map(|system| system.with_execution(execution))
                .map_err(|e| vec![graphsim_core::Diagnostic::error("internal", e.to_string())])
        });
        match system {
            Ok(system) => Ok(SystemSource::Interpreted(Box::new(system))),
            Err(diagnostics) => Err(model.refuse(&diagnostics)),
        }
    }

    /// A fresh system with the model's parameters.
    pub fn make(&self) -> Box<dyn graphsim_core::sim::HybridSystem + Send> {
        match self {
            SystemSource::Generated(builtin) => (builtin.simulator)(),
            SystemSource::Interpreted(system) => Box::new(system.as_ref().clone()),
        }
    }

    /// "generated" or "interpreted", for summaries.
    pub fn label(&self) -> &'static str {
        match self {
            SystemSource::Generated(_) => "generated",
            SystemSource::Interpreted(_) => "interpreted",
        }
    }
}

/// A valid model: its graph, and where its diagnostics point. (The files it was read
/// from are already protected from outputs by `read_and_check`.)
pub struct ModelInput {
    pub graph: graphsim_core::Graph,
    pub source: graphsim_core::SourceMap,
}

impl std::ops::Deref for ModelInput {
    type Target = graphsim_core::Graph;
    fn deref(&self) -> &graphsim_core::Graph {
        &self.graph
    }
}

/// Says why a derivation failed and gives the exit code for it: the model's fault (2,
/// with its diagnostics placed in the file), the lock's timeout (5), a lock file that
/// cannot be opened (4), or a fault in graphsim itself (1).
pub fn derivation_failed(
    error: &graphsim_symbolic::DeriveError,
    source: &graphsim_core::SourceMap,
) -> std::process::ExitCode {
    use graphsim_symbolic::{DeriveError, WorkerError};
    let code = match error {
        DeriveError::Model(diagnostics) => {
            crate::err!(
                "{}",
                graphsim_core::diagnostic::render(diagnostics, Some(source))
            );
            return std::process::ExitCode::from(crate::EXIT_BAD_INPUT);
        }
        DeriveError::Worker(WorkerError::LockTimeout { .. }) => crate::EXIT_LOCK_TIMEOUT,
        DeriveError::Worker(WorkerError::LockFile { .. } | WorkerError::Lock { .. }) => {
            crate::EXIT_IO
        }
        _ => 1,
    };
    crate::errln!("error: {error}");
    std::process::ExitCode::from(code)
}

impl ModelInput {
    /// Prints diagnostics found after checking (the derivation's) with their file, line
    /// and column, and gives the bad-input exit code.
    pub fn refuse(&self, diagnostics: &[graphsim_core::Diagnostic]) -> std::process::ExitCode {
        crate::err!(
            "{}",
            graphsim_core::diagnostic::render(diagnostics, Some(&self.source))
        );
        std::process::ExitCode::from(crate::EXIT_BAD_INPUT)
    }
}

/// Loads and checks a model; prints every diagnostic, and returns the model if it is
/// valid.
pub fn load_checked(name: &str) -> Option<ModelInput> {
    let checked = read_and_check(name);
    let text = graphsim_core::diagnostic::render(&checked.diagnostics, Some(&checked.source));
    if !text.is_empty() {
        crate::err!("{text}");
    }
    if !checked.is_valid() {
        let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        crate::errln!(
            "{}: {errors} error(s); the model is not valid",
            checked.source.file.display()
        );
        return None;
    }
    Some(ModelInput {
        graph: checked.graph?,
        source: checked.source,
    })
}
