//! The models that ship with graphsim, and (as the code generator lands) the
//! simulators generated from them at build time.
//!
//! This library links graphsim-core alone. The `graphsim` command-line tool lives in
//! the same package behind the default `cli` feature; a crate that embeds a model
//! turns it off with `default-features = false`.

/// A model file shipped in `models/`, embedded so the tool works from any directory.
#[derive(Debug, Clone, Copy)]
pub struct BuiltinModel {
    /// The name `graphsim` accepts in place of a path, e.g. `torque_converter`.
    pub name: &'static str,
    /// The path of the file in the repository, used in diagnostics.
    pub path: &'static str,
    pub source: &'static str,
}

macro_rules! builtin {
    ($name:literal) => {
        BuiltinModel {
            name: $name,
            path: concat!("models/", $name, ".toml"),
            source: include_str!(concat!("../../models/", $name, ".toml")),
        }
    };
}

/// Every model in `models/`.
pub const BUILTIN_MODELS: &[BuiltinModel] = &[
    builtin!("torque_converter"),
    builtin!("rotational_msd"),
    builtin!("rlc_network"),
];

pub fn builtin_model(name: &str) -> Option<&'static BuiltinModel> {
    BUILTIN_MODELS.iter().find(|m| m.name == name)
}
