//! graphsim-codegen: from the equations IR to a specialised Rust simulator.
//!
//! [`generate`] turns a model file into Rust source (with `quote`, formatted by
//! `prettyplease`): a `Params` struct with the model's defaults, per-mode functions for
//! the mass matrix and right-hand side, the outputs and guards and the Jacobian, written
//! out statement by statement from the IR's tapes (subexpressions shared as the tape
//! shares them, parameter-only ones hoisted into a table computed once per parameter
//! set), and a `Simulator` that implements `graphsim_core::sim::HybridSystem`. The
//! generated code depends on graphsim-core alone and allocates nothing per call.
//!
//! In a build script, [`Builder`] does the same for a list of models into `OUT_DIR`,
//! in the style of `prost-build`; the crate then includes each with
//! `graphsim_core::include_simulator!("name")`.

mod emit;

pub use emit::source;

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    #[error("{path}:\n{text}")]
    Model { path: PathBuf, text: String },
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
    #[error("internal error: the generated source does not parse: {0}")]
    Syntax(String),
}

/// Generates the simulator source of one model file.
pub fn generate(path: &Path) -> Result<String, CodegenError> {
    let loaded = graphsim_core::read_model_file(path);
    let fail = |diagnostics: &[graphsim_core::Diagnostic]| CodegenError::Model {
        path: path.to_owned(),
        text: graphsim_core::diagnostic::render(diagnostics, Some(&loaded.source)),
    };
    if loaded
        .diagnostics
        .iter()
        .any(graphsim_core::Diagnostic::is_error)
    {
        return Err(fail(&loaded.diagnostics));
    }
    let model = loaded.model.as_ref().expect("read without errors");
    let report = graphsim_core::check(model);
    let Some(graph) = report.graph.as_ref().filter(|_| report.is_ok()) else {
        return Err(fail(&report.diagnostics));
    };
    let equations = graphsim_symbolic::derive(graph).map_err(|source| CodegenError::Derive {
        path: path.to_owned(),
        source,
    })?;
    let origin = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    source(&equations, &loaded.source.text, &origin)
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
/// and in `src/lib.rs`: `pub mod my_motor { graphsim_core::include_simulator!("my_motor"); }`.
/// `tests/build-script-example` in the graphsim repository is a complete crate doing this.
#[derive(Debug, Clone, Default)]
pub struct Builder {
    models: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
}

impl Builder {
    pub fn new() -> Builder {
        Builder::default()
    }

    /// Adds a model file; the output is `<model name>.rs` (the `[model] name`).
    pub fn model(mut self, path: impl AsRef<Path>) -> Builder {
        self.models.push(path.as_ref().to_owned());
        self
    }

    /// Where to write (default: `OUT_DIR`, as a build script has it).
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Builder {
        self.out_dir = Some(dir.as_ref().to_owned());
        self
    }

    /// Writes every model's simulator and tells cargo to rerun when a model changes.
    /// Returns the files written.
    pub fn generate(self) -> Result<Vec<PathBuf>, CodegenError> {
        let out_dir = self
            .out_dir
            .or_else(|| std::env::var_os("OUT_DIR").map(PathBuf::from))
            .ok_or_else(|| CodegenError::Io {
                path: PathBuf::from("OUT_DIR"),
                source: std::io::Error::other(
                    "OUT_DIR is not set: call out_dir() outside a build script",
                ),
            })?;
        let mut written = Vec::new();
        for path in &self.models {
            println!("cargo:rerun-if-changed={}", path.display());
            let text = generate(path)?;
            let name = model_name(path)?;
            let target = out_dir.join(format!("{name}.rs"));
            let temporary = out_dir.join(format!(".{name}.rs.partial"));
            std::fs::write(&temporary, text)
                .and_then(|()| std::fs::rename(&temporary, &target))
                .map_err(|source| CodegenError::Io {
                    path: target.clone(),
                    source,
                })?;
            written.push(target);
        }
        Ok(written)
    }
}

fn model_name(path: &Path) -> Result<String, CodegenError> {
    let loaded = graphsim_core::read_model_file(path);
    loaded
        .model
        .map(|m| m.name)
        .ok_or_else(|| CodegenError::Model {
            path: path.to_owned(),
            text: graphsim_core::diagnostic::render(&loaded.diagnostics, Some(&loaded.source)),
        })
}
