//! graphsim's application layer: every user-level operation, written once for the two
//! front ends (the `graphsim` tool in `generated/cli` and the Python package in
//! `python/`), which parse their arguments into its types and present its results.
//!
//! - [`load`]: a model file or a built-in model's name, read and checked
//!   ([`graphsim_core::CheckOptions`] says how strictly), with the files it was read from.
//! - [`code`]: which code runs it ([`SystemSource`]): a built-in model's generated
//!   simulator, or the equations IR derived by symbolica, interpreted or compiled.
//! - [`run`]: a scenario with [`graphsim_core::sim::Overrides`] applied, its
//!   sensitivities, and the power balance of a run.
//! - [`linearize`]: where a linear model is taken (a point of a run, a steady state, states
//!   given) and the mode a user names.
//! - [`study`]: the characteristic map; [`sweep`]: a scenario over rows of parameter
//!   values on a thread pool.
//!
//! It holds no configuration of its own: what a front end read from its flags and its
//! environment comes in as values ([`CodeChoice`], `CheckOptions`).

pub mod code;
pub mod linearize;
pub mod load;
pub mod panics;
pub mod run;
pub mod study;
pub mod sweep;

pub use code::{CodeChoice, SourceError, SystemSource};
pub use load::{Checked, LoadedModel, load, model_file, read};
pub use panics::quiet_worker_panics;
pub use run::{Prepared, SensitivityFailure, power_balance, prepare, sensitivity};
