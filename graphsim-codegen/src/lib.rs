//! graphsim-codegen: from the equations IR to a specialised Rust simulator.
//!
//! [`generate`] turns a model file into Rust source (with `quote`, formatted by
//! `prettyplease`): a `Params` struct with the model's defaults, per-mode functions for
//! the mass matrix and right-hand side, the outputs and guards, the Jacobians and the
//! sensitivity forcing, written out statement by statement from the IR's tapes
//! (subexpressions shared as the tape shares them, parameter-only ones hoisted into a
//! table computed once per parameter set), a `Simulator` that implements
//! `graphsim_core::sim::HybridSystem` (with `ImplicitSystem` and
//! `ParameterSensitivities`), and `run`/`run_with`, which run one of the model's
//! scenarios in one call. The generated code depends on graphsim-core alone and
//! allocates nothing per call.
//!
//! In a build script, [`Builder`] does the same for a list of models (files, or models
//! built in Rust) into `OUT_DIR`, in the style of `prost-build`; the crate then includes
//! each with `graphsim_core::include_simulator!("name")`.

mod emit;
pub mod fmu;

pub use emit::{source, source_within};

use graphsim_core::diagnostic::render;
use graphsim_core::{CheckOptions, Diagnostic, Model, SourceMap};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CodegenError {
    /// The model is not valid: every diagnostic, and where they point.
    #[error("{path}:\n{}", render(.diagnostics, Some(.map)))]
    Model {
        path: PathBuf,
        diagnostics: Vec<Diagnostic>,
        /// Where the diagnostics point in the model's text.
        map: Box<SourceMap>,
    },
    #[error("{path}: {source}")]
    Derive {
        path: PathBuf,
        #[source]
        source: graphsim_symbolic::DeriveError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A name that cannot reach Rust source (equations or a model that did not come
    /// through `graphsim_core::check`, such as IR read back from JSON).
    #[error("{what} `{name}` cannot appear in generated code: {why}")]
    Name {
        what: &'static str,
        name: String,
        why: &'static str,
    },
    #[error(transparent)]
    Inconsistent(#[from] graphsim_core::equations::InconsistentEquations),
    /// The generated code would be larger than its limit.
    #[error("{0}")]
    OverLimit(#[from] graphsim_core::OverLimit),
    #[error("internal error: the generated source does not parse: {0}")]
    Syntax(String),
    /// A variable of the build's environment that cannot be read.
    #[error("{0}")]
    Environment(String),
}

impl CodegenError {
    /// The model's diagnostics, where the error is about the model.
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            CodegenError::Model { diagnostics, .. } => diagnostics.clone(),
            CodegenError::Derive { source, .. } => source.diagnostics(),
            CodegenError::Io { .. }
            | CodegenError::Name { .. }
            | CodegenError::Inconsistent(_)
            | CodegenError::OverLimit(_)
            | CodegenError::Syntax(_)
            | CodegenError::Environment(_) => Vec::new(),
        }
    }
}

/// Generates the simulator source of one model file.
pub fn generate(path: &Path) -> Result<String, CodegenError> {
    generate_with(path, graphsim_symbolic::Options::default())
}

/// [`generate`], reading, deriving and generating within `options`' limits and waiting
/// for symbolica's lock as they say.
pub fn generate_with(
    path: &Path,
    options: graphsim_symbolic::Options,
) -> Result<String, CodegenError> {
    ModelInput::File(path.to_owned()).derived(options)?.source()
}

/// Generates the simulator source of a model built in Rust (no file: its TOML, as
/// [`graphsim_core::write_model`] writes it, is the model source the module documents).
pub fn generate_model(model: &Model) -> Result<String, CodegenError> {
    ModelInput::Value(Box::new(model.clone()))
        .derived(graphsim_symbolic::Options::default())?
        .source()
}

/// The model of a file read without errors.
fn valid_model<'l>(
    path: &Path,
    loaded: &'l graphsim_core::Loaded,
) -> Result<&'l Model, CodegenError> {
    match &loaded.model {
        Some(model) if !loaded.diagnostics.iter().any(Diagnostic::is_error) => Ok(model),
        _ => Err(CodegenError::Model {
            path: path.to_owned(),
            diagnostics: loaded.diagnostics.clone(),
            map: Box::new(loaded.source.clone()),
        }),
    }
}

/// A valid model, checked and derived: what a simulator's source and an FMU are made
/// from.
pub(crate) struct Derived {
    pub graph: graphsim_core::Graph,
    pub equations: graphsim_core::equations::Equations,
    /// The model's text (includes joined in) and the file name it is known by.
    pub text: String,
    pub origin: String,
    /// Every file the model was read from.
    pub read: Vec<PathBuf>,
    /// What bounded the check and the derivation, and bounds the code.
    pub limits: graphsim_core::Limits,
}

impl Derived {
    fn new(
        path: &Path,
        model: &Model,
        text: &str,
        origin: &str,
        read: Vec<PathBuf>,
        options: graphsim_symbolic::Options,
    ) -> Result<Derived, CodegenError> {
        let limits = options.limits;
        let report = graphsim_core::check_with(model, &CheckOptions::default().within(limits));
        let valid = report.is_ok();
        let Some(graph) = report.graph.filter(|_| valid) else {
            return Err(CodegenError::Model {
                path: path.to_owned(),
                diagnostics: report.diagnostics,
                map: Box::new(SourceMap::new(path, text)),
            });
        };
        let equations = graphsim_symbolic::derive_with(&graph, options).map_err(|source| {
            CodegenError::Derive {
                path: path.to_owned(),
                source,
            }
        })?;
        Ok(Derived {
            graph,
            equations,
            text: text.to_owned(),
            origin: origin.to_owned(),
            read,
            limits,
        })
    }

    /// A model file already read.
    fn loaded(
        path: &Path,
        loaded: &graphsim_core::Loaded,
        options: graphsim_symbolic::Options,
    ) -> Result<Derived, CodegenError> {
        let model = valid_model(path, loaded)?;
        let origin = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let files = loaded.files.clone();
        Derived::new(path, model, &loaded.source.text, &origin, files, options)
    }

    pub fn source(&self) -> Result<String, CodegenError> {
        source_within(
            &self.equations,
            self.graph.model(),
            &self.text,
            &self.origin,
            &self.limits,
        )
    }
}

/// A model to generate a simulator for: a file, or a model built in Rust.
#[derive(Debug, Clone)]
pub(crate) enum ModelInput {
    File(PathBuf),
    Value(Box<Model>),
}

impl ModelInput {
    pub(crate) fn derived(
        &self,
        options: graphsim_symbolic::Options,
    ) -> Result<Derived, CodegenError> {
        match self {
            ModelInput::File(path) => {
                let loaded = graphsim_core::read_model_file_within(path, &options.limits);
                Derived::loaded(path, &loaded, options)
            }
            ModelInput::Value(model) => {
                let origin = format!("{}.toml", model.name);
                let text = graphsim_core::write_model(model);
                Derived::new(
                    Path::new(&origin),
                    model,
                    &text,
                    &origin,
                    Vec::new(),
                    options,
                )
            }
        }
    }
}

/// Generates simulators at build time, like `prost-build` does for protobuf.
///
/// In `build.rs`:
///
/// ```no_run
/// graphsim_codegen::Builder::new()
///     .model("models/my_motor.toml")
///     .generate()
///     .unwrap_or_else(|e| panic!("{e}"));
/// ```
///
/// and in `src/lib.rs`: `graphsim_core::include_simulator!(my_motor);`.
/// `tests/build-script-example` in the graphsim repository is a complete crate doing this.
#[derive(Debug, Clone, Default)]
pub struct Builder {
    models: Vec<ModelInput>,
    out_dir: Option<PathBuf>,
    derive: Option<graphsim_symbolic::Options>,
}

/// What [`Builder::generate`] did: the sources it wrote, and every model file it read
/// (includes too), which cargo is told to watch.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct Generated {
    pub written: Vec<PathBuf>,
    pub read: Vec<PathBuf>,
}

impl Generated {
    /// The directives that make cargo rerun the build script when a file read changes.
    pub fn cargo_directives(&self) -> String {
        self.read
            .iter()
            .map(|p| format!("cargo:rerun-if-changed={}\n", p.display()))
            .collect()
    }
}

impl Builder {
    pub fn new() -> Builder {
        Builder::default()
    }

    /// Adds a model file; the output is `<model name>.rs` (the `[model] name`).
    pub fn model(mut self, path: impl AsRef<Path>) -> Builder {
        self.models.push(ModelInput::File(path.as_ref().to_owned()));
        self
    }

    /// Adds a model built in Rust (with `ModelBuilder`, or read and changed); the
    /// output is `<model name>.rs`.
    pub fn model_value(mut self, model: Model) -> Builder {
        self.models.push(ModelInput::Value(Box::new(model)));
        self
    }

    /// How to derive: the limits and the symbolica lock. By default a build script is
    /// its own front end and reads them from its environment once, as the `graphsim`
    /// binary does (`GRAPHSIM_LIMIT_*`, `GRAPHSIM_SYMBOLICA_LOCK`, `GRAPHSIM_LOCK_TIMEOUT`),
    /// so that it queues on the same lock as every other graphsim on the machine.
    pub fn derive_options(mut self, options: graphsim_symbolic::Options) -> Builder {
        self.derive = Some(options);
        self
    }

    /// Where to write (default: `OUT_DIR`, as a build script has it).
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Builder {
        self.out_dir = Some(dir.as_ref().to_owned());
        self
    }

    /// Writes every model's simulator and tells cargo to rerun when any file a model
    /// was read from changes, its includes too.
    pub fn generate(self) -> Result<Generated, CodegenError> {
        let mut printed = 0;
        self.generate_quietly(&mut |read: &[PathBuf]| {
            for p in &read[printed..] {
                println!("cargo:rerun-if-changed={}", p.display());
            }
            printed = read.len();
        })
    }

    /// [`Builder::generate`] without the cargo directives (`watch` hears the files read
    /// so far after each model).
    fn generate_quietly(
        self,
        watch: &mut dyn FnMut(&[PathBuf]),
    ) -> Result<Generated, CodegenError> {
        let out_dir = self
            .out_dir
            .or_else(|| std::env::var_os("OUT_DIR").map(PathBuf::from))
            .ok_or_else(|| CodegenError::Io {
                path: PathBuf::from("OUT_DIR"),
                source: std::io::Error::other(
                    "OUT_DIR is not set: call out_dir() outside a build script",
                ),
            })?;
        let options = match self.derive {
            Some(options) => options,
            None => options_from_environment()?,
        };
        let mut generated = Generated::default();
        let mut names = Vec::new();
        for input in &self.models {
            let options = options.clone();
            let derived = match input {
                ModelInput::File(path) => {
                    let loaded = graphsim_core::read_model_file_within(path, &options.limits);
                    // Watched before deriving, so that a model that fails is rebuilt once
                    // its files are fixed.
                    for file in &loaded.files {
                        if !generated.read.contains(file) {
                            generated.read.push(file.clone());
                        }
                    }
                    watch(&generated.read);
                    Derived::loaded(path, &loaded, options)?
                }
                ModelInput::Value(_) => input.derived(options)?,
            };
            let (name, text) = (derived.graph.model().name.clone(), derived.source()?);
            let file_name = name.to_lowercase();
            if names.contains(&file_name) {
                return Err(CodegenError::Name {
                    what: "the model name",
                    name,
                    why: "another model of this build has it (or has it in other letter case): both would write one file, on a case-insensitive file system too",
                });
            }
            names.push(file_name);
            generated
                .written
                .push(write_source(&out_dir, &name, &text)?);
        }
        Ok(generated)
    }

    /// Generates into `out_dir` without printing cargo's directives: for tests and tools
    /// that read [`Generated`] instead.
    pub fn generate_without_directives(self) -> Result<Generated, CodegenError> {
        self.generate_quietly(&mut |_| {})
    }
}

/// The derivation's limits and lock as the build's environment sets them.
fn options_from_environment() -> Result<graphsim_symbolic::Options, CodegenError> {
    let environment = |e: &dyn std::fmt::Display| CodegenError::Environment(e.to_string());
    let limits = graphsim_core::Limits::from_env().map_err(|e| environment(&e))?;
    let lock = graphsim_symbolic::LockOptions::from_env().map_err(|e| environment(&e))?;
    Ok(graphsim_symbolic::Options::default()
        .within(limits)
        .with_lock(lock))
}

/// Writes `<name>.rs` into `out_dir` through a temporary file, so that a failed build
/// never leaves half a source.
fn write_source(out_dir: &Path, name: &str, text: &str) -> Result<PathBuf, CodegenError> {
    let target = out_dir.join(format!("{name}.rs"));
    graphsim_core::write_atomically(&target, text.as_bytes()).map_err(|source| {
        CodegenError::Io {
            path: target.clone(),
            source,
        }
    })?;
    Ok(target)
}
