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
//! environment comes in as values ([`CodeChoice`], `CheckOptions`, `Limits`).
//!
//! A run as `graphsim simulate torque_converter --scenario paper-forward --param
//! Sp=0.00033 --initial Q=0.12 --t-end 9 --check-power` makes it (the README's "From Rust"):
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use graphsim_core::sim::Overrides;
//!
//! let limits = graphsim_core::Limits::default(); // or Limits::from_env()?
//! let options = graphsim_core::CheckOptions::default().within(limits);
//! let model = graphsim_app::load("torque_converter", &options)
//!     .into_valid()
//!     .expect("a valid model");
//! let choice = graphsim_app::CodeChoice {
//!     interpreted: false, // the built-in model's generated code; a file's equations are derived
//!     execution: graphsim_core::sim::Execution::from_environment(),
//!     derive: graphsim_symbolic::Options::default().within(limits),
//! };
//! let source = graphsim_app::SystemSource::choose(&model, &choice, || {})?;
//! let overrides = Overrides::new().parameter("Sp", 0.00033).initial("Q", 0.12).t_end(9.0);
//! let mut run =
//!     graphsim_app::prepare(model.model(), &source, "paper-forward", &overrides, &limits)?;
//! let trajectory = run.run(1)?;
//! println!("{:.3}", graphsim_app::power_balance(run.system.as_ref(), &trajectory).unwrap());
//! # assert_eq!(trajectory.last().t, 9.0);
//! # Ok(()) }
//! ```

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
