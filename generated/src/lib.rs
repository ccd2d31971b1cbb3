//! The models that ship with graphsim, and (as the code generator lands) the
//! simulators generated from them at build time.
//!
//! This library links graphsim-core alone. The `graphsim` command-line tool lives in
//! the same package behind the default `cli` feature; a crate that embeds a model
//! turns it off with `default-features = false`.

// Statements keep the tape's order, which keeps generated and interpreted runs
// bit-identical; clippy's rewrites of `x = a + b + x` would reorder the sums.
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod torque_converter {
    //! The automotive torque converter (models/torque_converter.toml).
    graphsim_core::include_simulator!("torque_converter");
}

// Statements keep the tape's order, which keeps generated and interpreted runs
// bit-identical; clippy's rewrites of `x = a + b + x` would reorder the sums.
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod rotational_msd {
    //! The paper's Fig. 2 rotational system (models/rotational_msd.toml).
    graphsim_core::include_simulator!("rotational_msd");
}

// Statements keep the tape's order, which keeps generated and interpreted runs
// bit-identical; clippy's rewrites of `x = a + b + x` would reorder the sums.
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod rlc_network {
    //! An RLC network (models/rlc_network.toml).
    graphsim_core::include_simulator!("rlc_network");
}

// Statements keep the tape's order, which keeps generated and interpreted runs
// bit-identical; clippy's rewrites of `x = a + b + x` would reorder the sums.
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod driveline {
    //! A vehicle launch: engine, the torque converter, gear, final drive, wheels, vehicle
    //! (models/driveline.toml, which includes models/torque_converter.toml).
    graphsim_core::include_simulator!("driveline");
}

/// A model file shipped in `models/`, with its generated simulator.
#[derive(Debug, Clone, Copy)]
pub struct BuiltinModel {
    /// The name `graphsim` accepts in place of a path, e.g. `torque_converter`.
    pub name: &'static str,
    /// The path of the file in the repository, used in diagnostics.
    pub path: &'static str,
    pub source: &'static str,
    /// A fresh generated simulator with the model's parameters, with its scenario inputs.
    pub simulator: fn() -> (Box<dyn graphsim_core::sim::HybridSystem>, ScenarioInputs),
}

/// Scenario inputs written as expressions, as functions of time.
pub type ScenarioInputs = Box<dyn Fn(&str, &str) -> Option<graphsim_core::sim::TimeFunction>>;

macro_rules! builtin {
    ($name:ident) => {
        BuiltinModel {
            name: stringify!($name),
            path: concat!("models/", stringify!($name), ".toml"),
            source: $name::MODEL_SOURCE,
            simulator: || {
                let simulator = $name::Simulator::default();
                let inputs = simulator.clone();
                (
                    Box::new(simulator),
                    Box::new(move |s: &str, i: &str| inputs.scenario_input(s, i)),
                )
            },
        }
    };
}

/// Every model in `models/`.
pub const BUILTIN_MODELS: &[BuiltinModel] = &[
    builtin!(torque_converter),
    builtin!(rotational_msd),
    builtin!(rlc_network),
    builtin!(driveline),
];

pub fn builtin_model(name: &str) -> Option<&'static BuiltinModel> {
    BUILTIN_MODELS.iter().find(|m| m.name == name)
}

/// Reads a built-in model from the text compiled in, its `[[include]]`s from the other
/// built-in models' texts (so it needs no files at run time).
pub fn parse_builtin(builtin: &BuiltinModel) -> graphsim_core::Loaded {
    graphsim_core::parse_model_with(
        std::path::Path::new(builtin.path),
        builtin.source,
        &|path: &std::path::Path| {
            BUILTIN_MODELS
                .iter()
                .find(|b| std::path::Path::new(b.path) == path)
                .map(|b| b.source.to_owned())
                .ok_or_else(|| {
                    std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        format!("{} is not a built-in model", path.display()),
                    )
                })
        },
    )
}

/// The built-in model `model` is, if it is exactly one of them (read from the same text).
pub fn builtin_for(model: &graphsim_core::Model) -> Option<&'static BuiltinModel> {
    let builtin = BUILTIN_MODELS.iter().find(|b| b.name == model.name)?;
    let shipped = parse_builtin(builtin).model?;
    (&shipped == model).then_some(builtin)
}
