//! What the workspace tests share: the shipped models as read from the texts compiled
//! into graphsim-generated, and outputs by name.
#![allow(dead_code)]

use graphsim_core::Model;
use graphsim_core::sim::HybridSystem;
use graphsim_generated::{builtin_model, parse_builtin};

/// A shipped model by name (`torque_converter`, `driveline`, ...).
pub fn model(name: &str) -> Model {
    parse_builtin(
        builtin_model(name).expect("a shipped model"),
        &graphsim_core::Limits::default(),
    )
    .model
    .expect("a shipped model reads")
}

/// The value of the output `name` among a system's outputs.
pub fn output(system: &dyn HybridSystem, values: &[f64], name: &str) -> f64 {
    values[system
        .output_names()
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no output {name}"))]
}
