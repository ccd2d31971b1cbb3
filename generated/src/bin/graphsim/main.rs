//! `graphsim`: check, derive, generate and simulate linear-graph models.

mod check;
mod equations;
mod input;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Exit code for a model, scenario or flag that is wrong (the user's input).
pub const EXIT_BAD_INPUT: u8 = 2;

#[derive(Debug, Parser)]
#[command(
    name = "graphsim",
    version,
    about = "Linear-graph modelling of multi-domain physical systems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a model; show its domains, nodes, edges, tree, states and modes.
    Check(check::CheckArgs),
    /// Derive the governing equations of every mode (symbolica): text, LaTeX or JSON.
    Equations(equations::EquationsArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Equations(args) => equations::run(&args),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
