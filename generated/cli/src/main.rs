//! `graphsim`: check, derive, generate and simulate linear-graph models.

mod characteristic;
mod check;
mod draw;
mod equations;
mod family;
mod fmu;
mod generate;
mod input;
mod linearize;
mod output;
mod plots;
mod report;
mod sensitivity;
mod simulate;
mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Exit code for a model, scenario or flag that is wrong (the user's input).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code for a run that failed numerically (step underflow, non-finite state,
/// chattering), or a derivation that failed inside graphsim (a bug caught at the
/// symbolica worker's boundary).
pub const EXIT_NUMERICAL: u8 = 3;

/// Exit code for a file that could not be read or written, or an output that could not
/// be delivered.
pub const EXIT_IO: u8 = 4;

/// Exit code when the symbolica lock, held by another process, was not had within
/// `--lock-timeout` (or `GRAPHSIM_LOCK_TIMEOUT`).
pub const EXIT_LOCK_TIMEOUT: u8 = 5;

/// Exit code when standard output's reader went away (`| head`): 128 + SIGPIPE.
pub const EXIT_PIPE: u8 = 141;

/// A number as a message shows it: plain where that is short, else in scientific form
/// (`1e-300`, not three hundred zeros).
pub fn number(x: f64) -> String {
    if is_extreme(x) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A value as a summary shows it: six decimals, in scientific form where those would
/// be hundreds of digits or all zeros.
pub fn six_places(x: f64) -> String {
    if is_extreme(x) {
        format!("{x:.6e}")
    } else {
        format!("{x:.6}")
    }
}

fn is_extreme(x: f64) -> bool {
    let magnitude = x.abs();
    magnitude != 0.0 && magnitude.is_finite() && !(1e-4..1e15).contains(&magnitude)
}

#[derive(Debug, Parser)]
#[command(
    name = "graphsim",
    version,
    about = "Linear-graph modelling of multi-domain physical systems"
)]
struct Cli {
    /// Raise (or lower) one of the bounds on what a model, scenario or flag may ask for,
    /// NAME=VALUE, e.g. modes=4096; repeat for several (the README lists them).
    #[arg(long = "limit", value_name = "NAME=VALUE", global = true)]
    limits: Vec<String>,
    /// Seconds to wait for the symbolica lock another process holds before giving up
    /// (default: GRAPHSIM_LOCK_TIMEOUT, else as long as it takes).
    #[arg(long, value_name = "SECONDS", global = true)]
    lock_timeout: Option<f64>,
    /// Make every unit diagnostic (an unknown unit, a dimension that does not match its
    /// equation) an error rather than a warning.
    #[arg(long, global = true)]
    strict_units: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a model; show its domains, nodes, edges, tree, states and modes.
    Check(check::CheckArgs),
    /// Derive the governing equations of every mode (symbolica): text, LaTeX or JSON.
    Equations(equations::EquationsArgs),
    /// Write the Rust source of a model's simulator (what a build script generates).
    Generate(generate::GenerateArgs),
    /// Simulate a scenario: CSV, SVG figures and a summary.
    Simulate(simulate::SimulateArgs),
    /// The steady characteristic: torque ratio, capacity factor and efficiency against speed ratio.
    Characteristic(characteristic::CharacteristicArgs),
    /// A scenario's run as one self-contained HTML report: summary, graph, equations, plots.
    Report(report::ReportArgs),
    /// Parameter sensitivities along a scenario: d(state)/d(parameter) over time.
    Sensitivity(sensitivity::SensitivityArgs),
    /// Run a scenario over a grid of parameter values in parallel: one summary row per run.
    Sweep(sweep::SweepArgs),
    /// A mode's exact linear model at an operating point: A, B, C, D, eigenvalues, Bode diagrams.
    Linearize(linearize::LinearizeArgs),
    /// Draw the linear graph with its tree: SVG, or DOT for Graphviz.
    Draw(draw::DrawArgs),
    /// Export a model as an FMI 3.0 FMU (model exchange and co-simulation) for other tools.
    Fmu(fmu::FmuArgs),
    /// Write a scalable model family (RC ladder, mass-spring-damper or rotational chain) of N stages.
    Family(family::FamilyArgs),
}

fn main() -> ExitCode {
    quiet_symbolica_banner();
    graphsim_app::quiet_worker_panics(std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0"));
    output::clean_up_on_signals();
    let cli = Cli::parse();
    let context = match configure(&cli) {
        Ok(context) => context,
        Err(message) => {
            crate::errln!("error: {message}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let context = &context;
    let outcome = match cli.command {
        Command::Check(args) => check::run(&args, context),
        Command::Draw(args) => draw::run(&args, context),
        Command::Equations(args) => equations::run(&args, context),
        Command::Generate(args) => generate::run(&args, context),
        Command::Simulate(args) => simulate::run(&args, context),
        Command::Characteristic(args) => characteristic::run(&args, context),
        Command::Report(args) => report::run(&args, context),
        Command::Sensitivity(args) => sensitivity::run(&args, context),
        Command::Sweep(args) => sweep::run(&args, context),
        Command::Linearize(args) => linearize::run(&args, context),
        Command::Family(args) => family::run(&args, context),
        Command::Fmu(args) => fmu::run(&args, context),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            crate::errln!("error: {e:#}");
            let io = e.downcast_ref::<output::WriteError>().is_some()
                || e.downcast_ref::<std::io::Error>().is_some();
            if io {
                ExitCode::from(EXIT_IO)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// What every command is told, read once from the environment and the flags: the
/// limits, how strictly to check, how to wait for symbolica's lock, how to run the IR.
fn configure(cli: &Cli) -> Result<input::Context, String> {
    let mut limits = graphsim_core::Limits::from_env().map_err(|e| e.to_string())?;
    for assignment in &cli.limits {
        limits
            .parse_assignment(assignment)
            .map_err(|e| format!("--limit {assignment}: {e}"))?;
    }
    let mut lock = graphsim_symbolic::LockOptions::from_env().map_err(|e| e.to_string())?;
    if let Some(seconds) = cli.lock_timeout {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(format!(
                "--lock-timeout {seconds} must be a number of seconds, 0 or more"
            ));
        }
        lock.timeout = Some(std::time::Duration::from_secs_f64(seconds));
    }
    Ok(input::Context {
        check: graphsim_core::CheckOptions::default()
            .strict_units(cli.strict_units)
            .within(limits),
        lock,
        execution: graphsim_core::sim::Execution::from_environment(),
        inject_panic: std::env::var_os("GRAPHSIM_INJECT_PANIC").is_some_and(|v| v == "derive"),
    })
}

/// Symbolica prints a license banner on stdout unless `SYMBOLICA_HIDE_BANNER` is set,
/// which would corrupt the JSON, CSV and Rust that graphsim writes there. The notice
/// goes to stderr instead (see [`symbolica_notice`]) and the README states the terms.
fn quiet_symbolica_banner() {
    if std::env::var_os("SYMBOLICA_HIDE_BANNER").is_none() {
        // SAFETY: called first thing in `main`, before any other thread exists, so no
        // thread can read the environment while it changes.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
        }
    }
}

/// Said once on stderr by every command that runs the symbolic derivation.
pub fn symbolica_notice() {
    crate::errln!(
        "note: the symbolic derivation uses Symbolica, unlicensed here: non-commercial use, one thread per machine \
         (graphsim queues for it); see the README"
    );
}
