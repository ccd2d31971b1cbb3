//! `graphsim sensitivity`: ∂state/∂parameter along a scenario, from the forward
//! sensitivity equations integrated with the states across mode switches.

use crate::input::{Context, load_checked, system_source};
use crate::output::{check_out_and_plot, write_file};
use crate::simulate::{
    ParamArgs, ScenarioArgs, SolverArgs, csv, exit_for, parsed_overrides, summary,
};
use crate::{EXIT_BAD_INPUT, out, outln};
use graphsim_app::SensitivityFailure;
use graphsim_core::sim::{
    HybridSystem, RunError, SensitivityError, SensitivitySystem, Trajectory, sensitivity_name,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct SensitivityArgs {
    /// A model file, or the name of a built-in model (those run their generated code).
    pub model: String,
    /// The scenario to run, by name.
    #[arg(long)]
    pub scenario: String,
    /// The parameters, comma-separated (model names, e.g. Rp,alpha_s,It). Sensitivities
    /// are per SI unit of the parameter (per radian for an angle given in degrees).
    #[arg(long, value_delimiter = ',', required = true)]
    pub params: Vec<String>,
    /// Write time, the outputs and every ∂state/∂parameter as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write SVG figures (one per parameter) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub solver: SolverArgs,
    #[command(flatten)]
    pub values: ParamArgs,
    #[command(flatten)]
    pub changes: ScenarioArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
    /// Also write the run with its sensitivities as one self-contained HTML report here.
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

pub fn run(args: &SensitivityArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    if let Err(refused) =
        check_out_and_plot(args.out.as_deref(), args.plot.as_deref()).and_then(|()| {
            args.report
                .as_deref()
                .map_or(Ok(()), crate::report::check_path)
        })
    {
        return Ok(refused.report());
    }
    let limits = context.limits();
    let overrides = match parsed_overrides(&args.solver, &args.values, &args.changes, limits) {
        Ok(o) => o,
        Err(code) => return Ok(code),
    };
    let code = context.code(args.interpreted, graphsim_symbolic::Options::default());
    let source = match system_source(&graph, &code) {
        Ok(source) => source,
        Err(code) => return Ok(code),
    };
    let started = Instant::now();
    let outcome = graphsim_app::sensitivity(
        graph.model(),
        &source,
        &args.scenario,
        &args.params,
        &overrides,
        limits,
    );
    let (system, trajectory) = match outcome {
        Ok(run) => run,
        Err(failure) => return Ok(failed(&failure, &args.scenario)),
    };
    let seconds = started.elapsed().as_secs_f64();
    out!(
        "{}",
        summary(
            &system,
            &trajectory,
            source.label(),
            seconds,
            &args.scenario
        )
    );
    if let Some(out) = &args.out {
        write_file(out, csv(&system, &trajectory).as_bytes())?;
        outln!("wrote {}", out.display());
    }
    if let Some(dir) = &args.plot {
        for written in figures(dir, &graph.model().name, &system, &trajectory)? {
            outln!("wrote {}", written.display());
        }
    }
    if let Some(path) = &args.report
        && !crate::report::write_run_report(
            path,
            context,
            &graph,
            &source,
            &args.scenario,
            &system,
            &trajectory,
        )?
    {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
    Ok(ExitCode::SUCCESS)
}

/// Why a sensitivity run did not happen or did not finish, said with the flag at fault.
fn failed(failure: &SensitivityFailure, scenario: &str) -> ExitCode {
    match failure {
        SensitivityFailure::Run(RunError::Simulation(e)) => {
            crate::errln!("error: sensitivity run of scenario `{scenario}` failed: {e}");
            ExitCode::from(exit_for(e))
        }
        SensitivityFailure::Run(e) => crate::simulate::run_failed(e),
        SensitivityFailure::Sensitivity(problem) => {
            let flag = match problem {
                SensitivityError::OverLimit(_) => "",
                _ => "--params: ",
            };
            crate::errln!("error: {flag}{problem}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// One figure per parameter: each state's sensitivity scaled to a relative one,
/// (|p| / max|x|) ∂x/∂p (p taken as 1 where it is 0), so states of different units share
/// the axes.
fn figures(
    dir: &Path,
    model: &str,
    system: &SensitivitySystem,
    trajectory: &Trajectory,
) -> anyhow::Result<Vec<PathBuf>> {
    let rows = trajectory.rows();
    let names = system.output_names();
    let column = |name: &str| -> Option<Vec<f64>> {
        let i = names.iter().position(|n| n == name)?;
        Some(rows.iter().map(|r| r.outputs[i]).collect())
    };
    let time: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let values = system.inner().parameters();
    let mut written = Vec::new();
    for parameter in system.chosen_parameters() {
        let p = system
            .inner()
            .parameter_names()
            .iter()
            .position(|n| *n == parameter)
            .expect("a chosen parameter");
        let scale_p = if values[p] == 0.0 {
            1.0
        } else {
            values[p].abs()
        };
        let mut curves: Vec<(String, Vec<f64>)> = Vec::new();
        for state in system.all_states() {
            let (Some(x), Some(dx)) = (column(state), column(&sensitivity_name(state, &parameter)))
            else {
                continue;
            };
            let largest = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if largest == 0.0 {
                1.0
            } else {
                scale_p / largest
            };
            curves.push((
                format!("{state}: (|{parameter}|/max|{state}|) d({state})/d({parameter})"),
                dx.iter().map(|v| v * scale).collect(),
            ));
        }
        let borrowed: Vec<(&str, &Vec<f64>)> =
            curves.iter().map(|(l, v)| (l.as_str(), v)).collect();
        let path = dir.join(format!("{model}_sensitivity_{parameter}.svg"));
        crate::plots::figure(
            &path,
            &format!("Relative sensitivity of the states to {parameter}"),
            "t [s]",
            "relative sensitivity [1]",
            &time,
            &borrowed,
        )?;
        written.push(path);
    }
    Ok(written)
}
