//! The native module of the `graphsim` Python package (`graphsim._graphsim`). The
//! package's public API is in `graphsim/__init__.py`, which wraps these in Python
//! classes with docstrings; this module does the work: loading, deriving once,
//! running with the GIL released, and handing results to numpy without copying.

mod errors;
mod model;
mod runs;
mod studies;

use pyo3::prelude::*;

/// The name in `known` nearest to `name`, when one is near enough to be the one meant
/// (the rule graphsim's own messages use).
#[pyfunction]
fn closest(name: &str, known: Vec<String>) -> Option<String> {
    graphsim_core::closest(name, known.iter().map(String::as_str)).map(str::to_owned)
}

#[pymodule]
fn _graphsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A bug inside a derivation comes back as a GraphsimError naming the mode; Rust's
    // panic message is not printed into the notebook unless RUST_BACKTRACE asks.
    graphsim_app::quiet_worker_panics(std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0"));
    model::register(m)?;
    m.add_function(wrap_pyfunction!(closest, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "BUILTIN_MODELS",
        graphsim_generated::BUILTIN_MODELS
            .iter()
            .map(|b| b.name)
            .collect::<Vec<_>>(),
    )?;
    Ok(())
}
