//! Which code runs a model: a built-in model's generated simulator, or the equations IR
//! (derived by symbolica) through the interpreter or its machine code.

use crate::load::LoadedModel;
use graphsim_core::Diagnostic;
use graphsim_core::equations::InconsistentEquations;
use graphsim_core::sim::{Execution, HybridSystem, InterpretedSystem, UnknownExecution};
use graphsim_generated::BuiltinModel;
use std::sync::Arc;

/// Where a front end gets its simulators. Shared by threads, each making its own system.
#[derive(Debug, Clone)]
pub enum SystemSource {
    Generated(&'static BuiltinModel),
    /// The IR's system, run as its [`Execution`] says; every run clones it.
    Interpreted(Arc<InterpretedSystem>),
}

/// Why a model's equations could not be had.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// `GRAPHSIM_EXECUTION` names no execution (read by the front end, reported only
    /// where the IR is run).
    #[error(transparent)]
    Execution(#[from] UnknownExecution),
    #[error(transparent)]
    Derive(#[from] graphsim_symbolic::DeriveError),
    #[error("internal error: {0}")]
    Internal(#[from] InconsistentEquations),
}

impl SourceError {
    /// The error as diagnostics of the model (where a front end shows them so).
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            SourceError::Execution(e) => vec![Diagnostic::error("environment", e.to_string())],
            SourceError::Derive(e) => e.diagnostics(),
            SourceError::Internal(e) => vec![Diagnostic::error("internal", e.to_string())],
        }
    }
}

/// How a front end wants a model run.
#[derive(Debug, Clone)]
pub struct CodeChoice {
    /// Run the equations IR even for a built-in model, which has generated code.
    pub interpreted: bool,
    /// How the IR's tapes run, as the front end read it (`GRAPHSIM_EXECUTION`); an error
    /// stops only a run of the IR.
    pub execution: Result<Execution, UnknownExecution>,
    /// What the derivation derives, within which limits, and how it waits for
    /// symbolica's lock; the interpreted system keeps the limits.
    pub derive: graphsim_symbolic::Options,
}

impl SystemSource {
    /// Generated code for a built-in model unless `choice` asks for the IR; else the
    /// equations derived (symbolica) with `choice.derive`, `before_deriving` called first.
    pub fn choose(
        model: &LoadedModel,
        choice: &CodeChoice,
        before_deriving: impl FnOnce(),
    ) -> Result<SystemSource, SourceError> {
        match SystemSource::generated(model).filter(|_| !choice.interpreted) {
            Some(generated) => Ok(generated),
            None => SystemSource::derive(model, choice, before_deriving),
        }
    }

    /// The generated code of a built-in model (one read from the same text), if `model`
    /// is one.
    pub fn generated(model: &LoadedModel) -> Option<SystemSource> {
        graphsim_generated::builtin_for(model.model()).map(SystemSource::Generated)
    }

    /// The equations IR derived with `choice.derive` (symbolica), through the interpreter.
    pub fn derive(
        model: &LoadedModel,
        choice: &CodeChoice,
        before_deriving: impl FnOnce(),
    ) -> Result<SystemSource, SourceError> {
        // Before the derivation, which may take minutes.
        let execution = choice.execution.clone()?;
        before_deriving();
        let derived = graphsim_symbolic::derive_with(&model.graph, choice.derive.clone());
        // Running needs no symbolica: let another process derive meanwhile.
        graphsim_symbolic::release();
        let system = InterpretedSystem::new(derived?)?
            .with_execution(execution)
            .within(choice.derive.limits);
        Ok(SystemSource::Interpreted(Arc::new(system)))
    }

    /// A fresh system with the model's parameters.
    pub fn make(&self) -> Box<dyn HybridSystem + Send> {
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
