//! Finding and checking the model a user names: a file path, or a built-in model's name.

use graphsim_core::{CheckOptions, Diagnostic, Graph, Limits, Loaded, SourceMap};
use graphsim_generated::{BUILTIN_MODELS, builtin_model, parse_builtin, shipped_path};
use std::path::{Path, PathBuf};

/// A model read and checked: where it came from, its graph when valid, every diagnostic
/// of reading and checking, and the files it was read from.
#[derive(Debug)]
pub struct Checked {
    pub source: SourceMap,
    pub graph: Option<Graph>,
    pub diagnostics: Vec<Diagnostic>,
    /// Every file the model was read from, as it is on this machine (a built-in model's
    /// are its shipped files): what no output may replace.
    pub files: Vec<PathBuf>,
}

impl Checked {
    pub fn is_valid(&self) -> bool {
        self.graph.is_some() && !self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// The errors among the diagnostics.
    pub fn error_count(&self) -> usize {
        self.diagnostics.iter().filter(|d| d.is_error()).count()
    }

    /// The valid model, or the whole report where it has an error.
    pub fn into_valid(self) -> Result<LoadedModel, Box<Checked>> {
        match self {
            Checked {
                graph: Some(graph),
                source,
                diagnostics,
                ..
            } if !diagnostics.iter().any(Diagnostic::is_error) => Ok(LoadedModel { graph, source }),
            invalid => Err(Box::new(invalid)),
        }
    }
}

/// A valid model: its graph, and where its diagnostics point.
#[derive(Debug, Clone)]
pub struct LoadedModel {
    pub graph: Graph,
    pub source: SourceMap,
}

impl std::ops::Deref for LoadedModel {
    type Target = Graph;
    fn deref(&self) -> &Graph {
        &self.graph
    }
}

/// Reads `name` as a file if one exists there, else as a built-in model's name; the
/// error of neither says which built-in models there are, and the nearest. Also gives
/// the files read, as they are on this machine. `limits` bound what is read.
pub fn read(name: &str, limits: &Limits) -> (Loaded, Vec<PathBuf>) {
    let path = Path::new(name);
    if path.exists() {
        let loaded = graphsim_core::read_model_file_within(path, limits);
        let files = loaded.files.clone();
        return (loaded, files);
    }
    if let Some(builtin) = builtin_model(name) {
        let loaded = parse_builtin(builtin, limits);
        // A built-in model's files are named relative to the repository (`models/...`),
        // not to where the command runs: these are the shipped files themselves.
        let files = std::iter::once(Path::new(builtin.path))
            .chain(loaded.files.iter().map(PathBuf::as_path))
            .map(shipped_path)
            .collect();
        return (loaded, files);
    }
    let mut loaded = graphsim_core::read_model_file_within(path, limits);
    if let Some(d) = loaded.diagnostics.first_mut() {
        let names: Vec<&str> = BUILTIN_MODELS.iter().map(|m| m.name).collect();
        let nearest =
            graphsim_core::check::did_you_mean(graphsim_core::closest(name, names.iter().copied()));
        d.help = Some(format!(
            "give a model file's path, or a built-in model: {}{nearest}",
            names.join(", ")
        ));
    }
    let files = loaded.files.clone();
    (loaded, files)
}

/// Reads and checks a model (a file, or a built-in model's name) as strictly as
/// `options` say, within their limits.
pub fn load(name: &str, options: &CheckOptions) -> Checked {
    let (loaded, files) = read(name, &options.limits);
    let (graph, diagnostics) = loaded.checked_with(options);
    Checked {
        source: loaded.source,
        graph,
        diagnostics,
        files,
    }
}

/// The file a model's name stands for: the path itself, or a built-in model's shipped
/// file.
pub fn model_file(name: &str) -> PathBuf {
    match builtin_model(name) {
        Some(builtin) if !Path::new(name).exists() => shipped_path(Path::new(builtin.path)),
        _ => PathBuf::from(name),
    }
}
