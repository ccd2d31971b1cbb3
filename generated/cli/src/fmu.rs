//! `graphsim fmu`: a model as an FMI 3.0 FMU (model exchange and co-simulation) for
//! Simulink, Dymola, OpenModelica, FMPy and the other FMI importers.

use crate::generate::{codegen_failed, model_path};
use crate::output::check_file;
use graphsim_codegen::fmu::{FmuBuilder, FmuError, Interfaces};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Interface {
    /// Model exchange: the importer integrates the states.
    Me,
    /// Co-simulation: graphsim's integrator runs inside each step.
    Cs,
    Both,
}

#[derive(Debug, clap::Args)]
pub struct FmuArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// Write the FMU here (default: `<model>.fmu` in the current directory).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// The FMI interfaces the FMU offers.
    #[arg(long, value_enum, default_value = "both")]
    pub interface: Interface,
    /// Start from this scenario: its initial state and modes are the FMU's start, its
    /// span and tolerance the default experiment, its solver co-simulation's.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Make the scenario's inputs functions of time inside the FMU, instead of FMI
    /// inputs the importer drives (needs --scenario).
    #[arg(long)]
    pub bake_inputs: bool,
    /// Where the FMU crates are built [default: $GRAPHSIM_FMU_BUILD_DIR, else
    /// ~/.cache/graphsim/fmu]; shared between exports.
    #[arg(long)]
    pub build_dir: Option<PathBuf>,
    /// The FMU's start values: `--param` sets a parameter's, and with --scenario,
    /// `--initial` a state's, `--input` an input's (or its table) and `--t-end` the
    /// default experiment's stop time, as they would change a run.
    #[command(flatten)]
    pub params: crate::simulate::ParamArgs,
    #[command(flatten)]
    pub changes: crate::simulate::ScenarioArgs,
}

pub fn run(args: &FmuArgs, context: &crate::input::Context) -> anyhow::Result<ExitCode> {
    let limits = context.limits();
    let path = model_path(&args.model, limits);
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = path
            .file_stem()
            .map_or_else(|| "model".to_owned(), |s| s.to_string_lossy().into_owned());
        PathBuf::from(format!("{stem}.fmu"))
    });
    if let Err(refused) = check_file("--out", &out) {
        return Ok(refused.report());
    }
    let interfaces = Interfaces {
        model_exchange: args.interface != Interface::Cs,
        co_simulation: args.interface != Interface::Me,
    };
    let builder = match start_values(args, &path, limits) {
        Ok(builder) => builder,
        Err(code) => return Ok(code),
    };
    let mut builder = builder
        .interfaces(interfaces)
        .bake_inputs(args.bake_inputs)
        .derive_options(context.derive(graphsim_symbolic::Options::default()));
    if let Some(scenario) = &args.scenario {
        builder = builder.scenario(scenario);
    }
    // The build's folders are the tool's to read from the environment, not the library's.
    let build_dir = args
        .build_dir
        .clone()
        .or_else(|| std::env::var_os("GRAPHSIM_FMU_BUILD_DIR").map(PathBuf::from));
    if let Some(dir) = build_dir {
        builder = builder.build_dir(dir);
    }
    if let Some(dir) = std::env::var_os("GRAPHSIM_CORE_DIR") {
        builder = builder.core_dir(dir);
    }
    crate::symbolica_notice();
    let started = Instant::now();
    let packaged = builder.package();
    graphsim_symbolic::release();
    let packaged = match packaged {
        Ok(packaged) => packaged,
        Err(FmuError::Codegen(e)) => return Ok(codegen_failed(e, limits)),
        Err(e) => {
            crate::errln!("error: {e}");
            let code = match e {
                FmuError::Options(_) => crate::EXIT_BAD_INPUT,
                FmuError::Io { .. } => crate::EXIT_IO,
                _ => 1,
            };
            return Ok(ExitCode::from(code));
        }
    };
    let offered = match args.interface {
        Interface::Me => "model exchange",
        Interface::Cs => "co-simulation",
        Interface::Both => "model exchange and co-simulation",
    };
    crate::output::write_file(&out, &packaged.bytes)?;
    crate::outln!(
        "wrote {} ({} bytes; FMI 3.0 {offered}; binaries/x86_64-linux/{}.so) in {:.1} s",
        out.display(),
        packaged.bytes.len(),
        packaged.identifier,
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// A builder of the model at `path`, with the start values the flags give written into it
/// (the same `Overrides` a run takes; each name checked).
fn start_values(
    args: &FmuArgs,
    path: &std::path::Path,
    limits: &graphsim_core::Limits,
) -> Result<FmuBuilder, ExitCode> {
    let overrides = crate::simulate::parsed_overrides(
        &crate::simulate::SolverArgs::default(),
        &args.params,
        &args.changes,
        limits,
    )?;
    let unchanged = overrides.parameters.is_empty()
        && overrides.inputs.is_empty()
        && overrides.initial.is_empty()
        && overrides.t_end.is_none();
    if unchanged {
        return Ok(FmuBuilder::new().model(path));
    }
    let loaded = graphsim_core::read_model_file_within(path, limits);
    let valid = !loaded
        .diagnostics
        .iter()
        .any(graphsim_core::Diagnostic::is_error);
    match loaded.model.filter(|_| valid) {
        // The model's own problems are the builder's to report, with their places.
        None => Ok(FmuBuilder::new().model(path)),
        Some(model) => overrides
            .written_into(&model, args.scenario.as_deref())
            .map(|model| FmuBuilder::new().model_value(model))
            .map_err(|e| crate::simulate::run_failed(&e)),
    }
}
