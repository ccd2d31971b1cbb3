//! The models that ship with graphsim, and the simulators generated from them at build
//! time.
//!
//! This library links graphsim-core alone: a crate that embeds a shipped model pulls in
//! no command-line, plotting, JIT or symbolica dependency. The `graphsim` tool is the
//! `graphsim-cli` package (`generated/cli`), over the application layer `graphsim-app`
//! (`generated/app`).

graphsim_core::include_simulator!(
    /// The automotive torque converter (models/torque_converter.toml).
    pub mod torque_converter
);

graphsim_core::include_simulator!(
    /// The paper's Fig. 2 rotational system (models/rotational_msd.toml).
    pub mod rotational_msd
);

graphsim_core::include_simulator!(
    /// An RLC network (models/rlc_network.toml).
    pub mod rlc_network
);

graphsim_core::include_simulator!(
    /// A vehicle launch: engine, the torque converter, gear, final drive, wheels, vehicle
    /// (models/driveline.toml, which includes models/torque_converter.toml).
    pub mod driveline
);

/// A model file shipped in `models/`, with its generated simulator.
#[derive(Debug, Clone, Copy)]
pub struct BuiltinModel {
    /// The name `graphsim` accepts in place of a path, e.g. `torque_converter`.
    pub name: &'static str,
    /// The path of the file in the repository, used in diagnostics.
    pub path: &'static str,
    pub source: &'static str,
    /// A fresh generated simulator with the model's parameters.
    pub simulator: fn() -> Box<dyn graphsim_core::sim::HybridSystem + Send>,
}

macro_rules! builtin {
    ($name:ident) => {
        BuiltinModel {
            name: stringify!($name),
            path: concat!("models/", stringify!($name), ".toml"),
            source: $name::MODEL_SOURCE,
            simulator: || Box::new($name::Simulator::default()),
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

/// The data files the shipped models' scenarios read (their tables), by their path in the
/// repository, compiled in like the models.
pub const BUILTIN_DATA: &[(&str, &str)] = &[(
    "models/driveline_throttle.csv",
    include_str!("../../models/driveline_throttle.csv"),
)];

/// Reads a built-in model from the text compiled in, its `[[include]]`s from the other
/// built-in models' texts and its tables' files from [`BUILTIN_DATA`] (so it needs no
/// files at run time), within `limits`.
pub fn parse_builtin(
    builtin: &BuiltinModel,
    limits: &graphsim_core::Limits,
) -> graphsim_core::Loaded {
    graphsim_core::parse_model_with(
        std::path::Path::new(builtin.path),
        builtin.source,
        &|path: &std::path::Path| {
            let models = BUILTIN_MODELS.iter().map(|b| (b.path, b.source));
            models
                .chain(BUILTIN_DATA.iter().copied())
                .find(|(known, _)| std::path::Path::new(known) == path)
                .map(|(_, text)| text.to_owned())
                .ok_or_else(|| {
                    std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        format!("{} is not a built-in model", path.display()),
                    )
                })
        },
        limits,
    )
}

/// Where the build script wrote the shipped models' generated sources (for the tests that
/// compare `graphsim generate` with them).
#[doc(hidden)]
pub const GENERATED_SOURCES: &str = env!("OUT_DIR");

/// Where a shipped file named relative to the repository (a [`BuiltinModel::path`], a
/// [`BUILTIN_DATA`] path, or a file a built-in model was read from) is in the source tree
/// this library was built from: the file an output must never replace.
pub fn shipped_path(relative: &std::path::Path) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(relative)
}

/// The built-in model `model` is, if it is exactly one of them (read from the same text).
pub fn builtin_for(model: &graphsim_core::Model) -> Option<&'static BuiltinModel> {
    let builtin = BUILTIN_MODELS.iter().find(|b| b.name == model.name)?;
    let shipped = parse_builtin(builtin, &graphsim_core::Limits::default()).model?;
    (&shipped == model).then_some(builtin)
}
