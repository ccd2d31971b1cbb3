//! Finding the model a command names: a file path, or the name of a built-in model.

use graphsim_core::{Loaded, read_model_file};
use graphsim_generated::{BUILTIN_MODELS, builtin_model};
use std::path::Path;

/// Reads `name` as a file if one exists there, else as a built-in model's name.
pub fn load_model(name: &str) -> Loaded {
    let path = Path::new(name);
    if path.exists() {
        return read_model_file(path);
    }
    if let Some(builtin) = builtin_model(name) {
        return graphsim_generated::parse_builtin(builtin);
    }
    let mut loaded = read_model_file(path);
    if let Some(d) = loaded.diagnostics.first_mut() {
        let names: Vec<&str> = BUILTIN_MODELS.iter().map(|m| m.name).collect();
        d.help = Some(format!(
            "give a model file's path, or a built-in model: {}",
            names.join(", ")
        ));
    }
    loaded
}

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

/// Reads and checks a model (a file, or a built-in model's name).
pub fn read_and_check(name: &str) -> Checked {
    let loaded = load_model(name);
    let mut diagnostics = loaded.diagnostics;
    let graph = match &loaded.model {
        Some(model) if !diagnostics.iter().any(graphsim_core::Diagnostic::is_error) => {
            let report = graphsim_core::check(model);
            diagnostics.extend(report.diagnostics);
            report.graph
        }
        _ => None,
    };
    Checked {
        source: loaded.source,
        graph,
        diagnostics,
    }
}

/// Where a command gets its simulator: generated code for a built-in model, else the
/// equations IR through the interpreter. Shared by threads, each making its own system.
pub enum SystemSource {
    Generated(&'static graphsim_generated::BuiltinModel),
    Interpreted(Box<graphsim_core::sim::InterpretedSystem>),
}

impl SystemSource {
    /// Derives the equations (symbolica) only for a model that has no generated code,
    /// or when `interpreted` asks for the IR; a failed derivation is reported.
    pub fn for_graph(
        graph: &graphsim_core::Graph,
        interpreted: bool,
    ) -> Result<SystemSource, std::process::ExitCode> {
        if !interpreted && let Some(builtin) = graphsim_generated::builtin_for(graph.model()) {
            return Ok(SystemSource::Generated(builtin));
        }
        crate::symbolica_notice();
        match graphsim_symbolic::derive(graph) {
            Ok(equations) => Ok(SystemSource::Interpreted(Box::new(
                graphsim_core::sim::InterpretedSystem::new(equations),
            ))),
            Err(e) => {
                eprint!(
                    "{}",
                    graphsim_core::diagnostic::render(&e.diagnostics(), None)
                );
                Err(std::process::ExitCode::from(crate::EXIT_BAD_INPUT))
            }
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

/// Loads and checks a model; prints every diagnostic, and returns the graph if it is valid.
pub fn load_checked(name: &str) -> Option<graphsim_core::Graph> {
    let checked = read_and_check(name);
    let text = graphsim_core::diagnostic::render(&checked.diagnostics, Some(&checked.source));
    if !text.is_empty() {
        eprint!("{text}");
    }
    if !checked.is_valid() {
        let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!(
            "{}: {errors} error(s); the model is not valid",
            checked.source.file.display()
        );
        return None;
    }
    checked.graph
}

/// Writes `text` to `out` (atomically, saying so) or, without a path, to standard output.
pub fn write_or_print(out: Option<&std::path::Path>, text: &str) -> anyhow::Result<()> {
    match out {
        Some(path) => {
            write_atomically(path, text.as_bytes())?;
            println!("wrote {}", path.display());
        }
        None => print!("{text}"),
    }
    Ok(())
}

/// Writes a file so that it is never seen half-written: into a temporary file beside it,
/// then renamed over it. An interrupted or failed write leaves any earlier file intact.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context as _;
    use std::io::Write as _;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let temporary = dir.join(format!(
        ".{}.{}.partial",
        name.to_string_lossy(),
        std::process::id()
    ));
    let _guard = InFlight::register(&temporary);
    let result = (|| -> std::io::Result<()> {
        let mut file = std::fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&temporary, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Temporary files being written right now, removed if the process is interrupted
/// (SIGINT, SIGTERM, SIGHUP), so that an interrupted run leaves nothing half-written.
static IN_FLIGHT: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

struct InFlight(std::path::PathBuf);

impl InFlight {
    fn register(path: &std::path::Path) -> InFlight {
        if let Ok(mut list) = IN_FLIGHT.lock() {
            list.push(path.to_owned());
        }
        InFlight(path.to_owned())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        if let Ok(mut list) = IN_FLIGHT.lock() {
            list.retain(|p| p != &self.0);
        }
    }
}

/// On an interrupt, removes the temporary files in flight and exits with 130.
pub fn clean_up_on_interrupt() {
    let _ = ctrlc::set_handler(|| {
        if let Ok(list) = IN_FLIGHT.lock() {
            for path in list.iter() {
                let _ = std::fs::remove_file(path);
            }
        }
        eprintln!("interrupted; no output file was left half-written");
        std::process::exit(130);
    });
}
