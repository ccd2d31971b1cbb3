//! graphsim-symbolic: from a checked linear graph to the per-mode governing equations.
//!
//! [`derive`] takes a [`Graph`] and returns the symbolica-free equations IR
//! ([`graphsim_core::equations::Equations`]) that code generation and the interpreted
//! simulator consume. Symbolica does the algebra (substitution, elimination,
//! differentiation, common-subexpression elimination); it never appears in this
//! crate's public API, and every call into it runs on one worker thread per process,
//! behind a machine-wide lock (see [`LockOptions`]), so callers on any thread and in any
//! number of processes simply queue.

mod derive;
mod print;
mod tape;
mod worker;

pub use derive::Options;
pub use print::latex_name;
pub use worker::{LockHolder, LockOptions, WORKER_THREAD, WorkerError, release};

use graphsim_core::equations::Equations;
use graphsim_core::sim::{InterpretedSystem, Simulation};
use graphsim_core::{Diagnostic, Graph, Model};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DeriveError {
    /// The model is not valid, or cannot be reduced to `M q̇ = f` (each diagnostic
    /// names the mode and edges).
    #[error("the equations cannot be derived: {}", .0.iter().map(|d| d.message.as_str()).collect::<Vec<_>>().join("; "))]
    Model(Vec<Diagnostic>),
    /// The symbolica worker could not run the derivation.
    #[error(transparent)]
    Worker(#[from] WorkerError),
    /// The derivation made equations that do not fit together: a bug in graphsim.
    #[error("internal error: {0}")]
    Internal(#[from] graphsim_core::equations::InconsistentEquations),
    /// A stage of the derivation panicked: a bug in graphsim, caught at the worker's
    /// boundary, naming what was being derived.
    #[error(
        "internal error while deriving {during}: {message} (a bug in graphsim; please report it with the model)"
    )]
    Panicked { during: String, message: String },
}

impl DeriveError {
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            DeriveError::Model(d) => d.clone(),
            DeriveError::Worker(e) => vec![Diagnostic::error("symbolica", e.to_string())],
            DeriveError::Internal(e) => vec![Diagnostic::error("internal", e.to_string())],
            DeriveError::Panicked { .. } => vec![Diagnostic::error("internal", self.to_string())],
        }
    }

    /// Whether the fault is graphsim's own (a bug), not the model's or the machine's.
    pub fn is_internal(&self) -> bool {
        matches!(
            self,
            DeriveError::Internal(_)
                | DeriveError::Panicked { .. }
                | DeriveError::Worker(WorkerError::Panicked(_))
        )
    }
}

/// A model's scenarios on the interpreted path: the model checked, its equations
/// derived (symbolica, once) and run through the IR's tapes, with no code generated.
/// The interpreted twin of a generated module's `simulation()`.
pub fn interpreted(model: &Model) -> Result<Simulation<InterpretedSystem>, DeriveError> {
    let report = graphsim_core::check(model);
    let Some(graph) = report.graph.as_ref().filter(|_| report.is_ok()) else {
        return Err(DeriveError::Model(report.diagnostics));
    };
    let equations = derive(graph)?;
    Ok(Simulation::new(
        InterpretedSystem::new(equations)?,
        graph.model().clone(),
    ))
}

/// Derives every mode's equations with the default options.
pub fn derive(graph: &Graph) -> Result<Equations, DeriveError> {
    derive_with(graph, Options::default())
}

/// Derives every mode's equations.
pub fn derive_with(graph: &Graph, options: Options) -> Result<Equations, DeriveError> {
    let graph = graph.clone();
    let lock = options.lock.clone();
    let equations =
        worker::run(&lock, move || derive::derive(&graph, &options))?.map_err(|f| match f {
            derive::Failure::Model(diagnostics) => DeriveError::Model(diagnostics),
            derive::Failure::Panicked { during, message } => {
                DeriveError::Panicked { during, message }
            }
        })?;
    equations.check_consistency()?;
    Ok(equations)
}

/// Whether two expressions in graphsim's syntax are the same function of their names,
/// decided exactly (symbolically, after expansion), not by sampling.
///
/// ```
/// assert!(graphsim_symbolic::identical("(a + b)^2", "a^2 + 2*a*b + b^2").unwrap());
/// assert!(!graphsim_symbolic::identical("tan(x)", "sin(x)").unwrap());
/// ```
pub fn identical(a: &str, b: &str) -> Result<bool, DeriveError> {
    identical_with(a, b, &Options::default())
}

/// [`identical`], within `options`' limits and waiting for the lock as they say.
pub fn identical_with(a: &str, b: &str, options: &Options) -> Result<bool, DeriveError> {
    let (a, b, limits) = (a.to_owned(), b.to_owned(), options.limits);
    worker::run(&options.lock, move || derive::identical(&a, &b, &limits))?
        .map_err(|m| DeriveError::Model(vec![Diagnostic::error("expression", m)]))
}
