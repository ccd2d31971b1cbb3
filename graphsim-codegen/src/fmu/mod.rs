//! FMI 3.0 export: a model as an FMU (model exchange and co-simulation).
//!
//! [`FmuBuilder`] derives the model, generates its simulator, writes a `cdylib` crate
//! (the simulator, one `graphsim_core::fmi::Definition` and `export_fmu!`) with its
//! `modelDescription.xml`, builds it with cargo and zips the FMU. The binary links the
//! generated code and graphsim-core's runtime only: symbolica runs here, at export time,
//! never inside the FMU.
//!
//! ```no_run
//! let exported = graphsim_codegen::fmu::FmuBuilder::new()
//!     .model("models/my_motor.toml")
//!     .scenario("step")
//!     .export("target/my_motor.fmu")
//!     .unwrap_or_else(|e| panic!("{e}"));
//! println!("{} bytes", exported.bytes);
//! ```

mod description;
mod package;

use crate::{CodegenError, Derived, ModelInput};
use graphsim_core::Model;
pub use graphsim_core::fmi::Interfaces;
use graphsim_core::fmi::Layout;
use graphsim_core::sim::InterpretedSystem;
use std::path::{Path, PathBuf};

/// Stands for the instantiation token in the description until the token, a hash of
/// everything else, is known.
const TOKEN_PLACEHOLDER: &str = "{token}";

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FmuError {
    #[error(transparent)]
    Codegen(#[from] CodegenError),
    #[error("{0}")]
    Options(String),
    #[error("building the FMU's binary failed (cargo, in {dir}):\n{log}")]
    Build { dir: PathBuf, log: String },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl FmuError {
    fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FmuError + '_ {
        move |source| FmuError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// What an FMU is made with.
#[derive(Debug, Clone)]
struct Options {
    interfaces: Interfaces,
    scenario: Option<String>,
    bake_inputs: bool,
    /// graphsim-core's source, which the FMU's binary is built from.
    core_dir: Option<PathBuf>,
}

/// Makes FMUs of graphsim models, from the CLI (`graphsim fmu`) or from a user's own
/// build (a build script, an xtask, a test).
#[derive(Debug, Clone)]
pub struct FmuBuilder {
    model: Option<ModelInput>,
    options: Options,
    derive: graphsim_symbolic::Options,
    build_dir: Option<PathBuf>,
}

impl Default for FmuBuilder {
    fn default() -> FmuBuilder {
        FmuBuilder {
            model: None,
            options: Options {
                interfaces: Interfaces {
                    model_exchange: true,
                    co_simulation: true,
                },
                scenario: None,
                bake_inputs: false,
                core_dir: None,
            },
            derive: graphsim_symbolic::Options::default(),
            build_dir: None,
        }
    }
}

/// What [`FmuBuilder::export`] made.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Exported {
    pub path: PathBuf,
    /// The FMU's size.
    pub bytes: u64,
    /// The binary's name in the FMU (`binaries/x86_64-linux/<identifier>.so`).
    pub identifier: String,
    pub token: String,
    /// Every model file the model was read from.
    pub read: Vec<PathBuf>,
}

/// An FMU in memory ([`FmuBuilder::package`]).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Packaged {
    /// The FMU (a zip archive).
    pub bytes: Vec<u8>,
    pub identifier: String,
    pub token: String,
    pub read: Vec<PathBuf>,
}

/// The FMU crate [`FmuBuilder::write_crate`] wrote.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct FmuCrate {
    pub dir: PathBuf,
    pub identifier: String,
    pub token: String,
    pub description: String,
    pub read: Vec<PathBuf>,
}

impl FmuBuilder {
    pub fn new() -> FmuBuilder {
        FmuBuilder::default()
    }

    /// A model file.
    pub fn model(mut self, path: impl AsRef<Path>) -> FmuBuilder {
        self.model = Some(ModelInput::File(path.as_ref().to_owned()));
        self
    }

    /// A model built in Rust.
    pub fn model_value(mut self, model: Model) -> FmuBuilder {
        self.model = Some(ModelInput::Value(Box::new(model)));
        self
    }

    /// The interfaces to offer (default: both).
    pub fn interfaces(mut self, interfaces: Interfaces) -> FmuBuilder {
        self.options.interfaces = interfaces;
        self
    }

    /// Start from a scenario: its initial state and modes become the FMU's start values
    /// and initial modes, its span and tolerance the default experiment, its solver the
    /// co-simulation solver.
    pub fn scenario(mut self, name: &str) -> FmuBuilder {
        self.options.scenario = Some(name.to_owned());
        self
    }

    /// The scenario's inputs become functions of time inside the FMU instead of FMI
    /// inputs.
    pub fn bake_inputs(mut self, bake: bool) -> FmuBuilder {
        self.options.bake_inputs = bake;
        self
    }

    /// How to derive: the limits and the symbolica lock (default: the defaults). The
    /// input and output Jacobians the FMU's directional derivatives are made of are
    /// always derived.
    pub fn derive_options(mut self, options: graphsim_symbolic::Options) -> FmuBuilder {
        self.derive = options;
        self
    }

    /// Where the FMU crates are built (default: graphsim's cache,
    /// `$XDG_CACHE_HOME/graphsim/fmu` or `~/.cache/graphsim/fmu`). Shared between
    /// exports, so that graphsim-core is compiled once.
    pub fn build_dir(mut self, dir: impl AsRef<Path>) -> FmuBuilder {
        self.build_dir = Some(dir.as_ref().to_owned());
        self
    }

    /// Where graphsim-core's source is, which the FMU's binary is built from (default:
    /// beside this crate's, as in graphsim's repository).
    pub fn core_dir(mut self, dir: impl AsRef<Path>) -> FmuBuilder {
        self.options.core_dir = Some(dir.as_ref().to_owned());
        self
    }

    /// Writes the FMU crate (`Cargo.toml`, `src/`, `modelDescription.xml`) into `dir`.
    pub fn write_crate(&self, dir: impl AsRef<Path>) -> Result<FmuCrate, FmuError> {
        package::write_crate(&self.derived()?, &self.options, dir.as_ref())
    }

    /// Writes, builds and zips the FMU into `fmu` (replaced whole, or left as it was).
    pub fn export(&self, fmu: impl AsRef<Path>) -> Result<Exported, FmuError> {
        package::write(self.package()?, fmu.as_ref())
    }

    /// Writes and builds the FMU crate and zips the FMU in memory, for a caller that
    /// writes the file itself.
    pub fn package(&self) -> Result<Packaged, FmuError> {
        let derived = self.derived()?;
        let build_dir = self.build_dir.clone().unwrap_or_else(default_build_dir);
        let dir = build_dir.join(package::identifier(&derived.graph.model().name));
        let written = package::write_crate(&derived, &self.options, &dir)?;
        let binary = package::build(&written, &build_dir.join("target"))?;
        package::zip(&written, &binary)
    }

    /// The model derived for an FMU, the options checked: those that need no model
    /// before the derivation (which waits for symbolica), the scenario after.
    fn derived(&self) -> Result<Derived, FmuError> {
        let Some(input) = &self.model else {
            return Err(FmuError::Options("no model given".to_owned()));
        };
        let interfaces = self.options.interfaces;
        if !(interfaces.model_exchange || interfaces.co_simulation) {
            return Err(FmuError::Options(
                "an FMU needs model exchange, co-simulation or both".to_owned(),
            ));
        }
        if self.options.bake_inputs && self.options.scenario.is_none() {
            return Err(FmuError::Options(
                "baking inputs in needs a scenario (--scenario) to take them from".to_owned(),
            ));
        }
        let derived = input.derived(self.derive.clone().with_io_jacobians())?;
        if let Some(name) = &self.options.scenario {
            graphsim_core::sim::find_scenario(derived.graph.model(), name)
                .map_err(|e| FmuError::Options(e.to_string()))?;
        }
        Ok(derived)
    }
}

/// The user's cache, where the platform's convention puts it.
fn default_build_dir() -> PathBuf {
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    cache.join("graphsim").join("fmu")
}

/// The system the description is written from, with its variables.
fn interpreted(derived: &Derived) -> Result<(InterpretedSystem, Layout), FmuError> {
    let system =
        InterpretedSystem::new(derived.equations.clone()).map_err(CodegenError::Inconsistent)?;
    let layout = Layout::of(&system);
    Ok((system, layout))
}

/// The continuous states' start values: the scenario's initial state, or zero.
fn start_values(
    derived: &Derived,
    system: &InterpretedSystem,
    layout: &Layout,
    options: &Options,
) -> Vec<f64> {
    let mut start = vec![0.0; layout.states.len()];
    let Some(scenario) = options.scenario.as_deref() else {
        return start;
    };
    if let Ok(plan) = graphsim_core::sim::plan(derived.graph.model(), scenario, system) {
        layout.scatter(plan.mode, &plan.state, &mut start);
    }
    start
}
