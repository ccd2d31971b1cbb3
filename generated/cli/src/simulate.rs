//! `graphsim simulate`: a model and scenario to CSV, figures and a summary.

use crate::input::{Context, ModelInput, SystemSource, load_checked, system_source};
use crate::output::{check_out_and_plot, write_file};
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL, number, out, outln, six_places};
use graphsim_core::Limits;
use graphsim_core::equations::{POWER_IN, POWER_LOST, STORED_ENERGY};
use graphsim_core::sim::{
    EventKind, HybridSystem, InputOverride, Method, NameKind, Overrides, RunError, SimError,
    Trajectory,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The exit code a failed run means: 2 where what was asked cannot run at all (a
/// size over its limit, a method the system cannot take), 3 where the numbers failed.
pub fn exit_for(e: &SimError) -> u8 {
    match e {
        SimError::StepUnderflow { .. }
        | SimError::NonFinite { .. }
        | SimError::TooManySteps { .. }
        | SimError::SingularMass { .. }
        | SimError::Chattering { .. }
        | SimError::System { .. } => EXIT_NUMERICAL,
        _ => EXIT_BAD_INPUT,
    }
}

/// The solver flags `simulate`, `sensitivity` and `sweep` share; each overrides the scenario's.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SolverArgs {
    /// The integration method (default: the scenario's).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Relative tolerance (default: the scenario's).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (default: the scenario's).
    #[arg(long)]
    pub atol: Option<f64>,
    /// Sample the outputs on a fixed grid with this spacing; the CSV then holds the grid,
    /// and the run keeps no sample per step.
    #[arg(long)]
    pub output_step: Option<f64>,
}

/// `--param NAME=VALUE`: a parameter's value for the run, as Python's `params=` and an
/// FMU's start values set it.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ParamArgs {
    /// Set a parameter for this run, NAME=VALUE in SI units (radians for an angle);
    /// repeat the flag for several.
    #[arg(long = "param", id = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
}

/// The scenario's inputs, initial values and end time changed for one run.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ScenarioArgs {
    /// Hold an input at a value for this run, NAME=VALUE, or drive it from a CSV file,
    /// NAME=FILE.csv (its columns `t` and NAME, linear between rows, held at the ends);
    /// repeat the flag for several.
    #[arg(long = "input", id = "input", value_name = "NAME=VALUE|FILE.csv")]
    pub inputs: Vec<String>,
    /// Start a state of the scenario's initial mode at this value, STATE=VALUE; repeat the
    /// flag for several.
    #[arg(long = "initial", id = "initial", value_name = "STATE=VALUE")]
    pub initial: Vec<String>,
    /// End the run at this time [s] (the scenario's stop condition still holds).
    #[arg(long = "t-end", id = "t_end", value_name = "T")]
    pub t_end: Option<f64>,
}

/// `NAME=VALUE` as the name and its value, a finite number.
pub fn assignment(text: &str, flag: &str) -> Result<(String, f64), String> {
    let parsed = text.split_once('=').and_then(|(name, value)| {
        Some((name.trim().to_owned(), value.trim().parse::<f64>().ok()?))
    });
    match parsed {
        Some((name, value)) if value.is_finite() => Ok((name, value)),
        _ => Err(format!(
            "{flag} `{text}` must be NAME=VALUE with a finite number"
        )),
    }
}

impl SolverArgs {
    /// The flags given, as the overrides of one run.
    pub fn overrides(&self) -> Overrides {
        let mut overrides = Overrides::new();
        overrides.method = self.method;
        overrides.rtol = self.rtol;
        overrides.atol = self.atol;
        overrides.output_step = self.output_step;
        overrides
    }
}

impl ParamArgs {
    /// The parameters given, into `overrides`.
    pub fn add_to(&self, overrides: &mut Overrides) -> Result<(), String> {
        for text in &self.params {
            overrides.parameters.push(assignment(text, "--param")?);
        }
        Ok(())
    }
}

impl ScenarioArgs {
    /// The inputs, initial values and end time given, into `overrides`; a table file is
    /// read within `limits`.
    pub fn add_to(&self, overrides: &mut Overrides, limits: &Limits) -> Result<(), String> {
        for text in &self.inputs {
            overrides.inputs.push(input_override(text, limits)?);
        }
        for text in &self.initial {
            overrides.initial.push(assignment(text, "--initial")?);
        }
        overrides.t_end = self.t_end.or(overrides.t_end);
        Ok(())
    }
}

/// `--input NAME=VALUE` or `--input NAME=FILE.csv`.
fn input_override(text: &str, limits: &Limits) -> Result<(String, InputOverride), String> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(format!(
            "--input `{text}` must be NAME=VALUE or NAME=FILE.csv"
        ));
    };
    let name = name.trim().to_owned();
    match value.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok((name, InputOverride::Constant(v))),
        Ok(_) => Err(format!("--input `{text}` must be a finite number")),
        Err(_) => {
            let table = graphsim_core::format::table_file(Path::new(value.trim()), &name, limits)
                .map_err(|e| format!("--input {name}: {e}"))?;
            Ok((name, InputOverride::Table(std::sync::Arc::new(table))))
        }
    }
}

/// Every flag that changes a scenario for one run, as one [`Overrides`].
pub fn overrides(
    solver: &SolverArgs,
    params: &ParamArgs,
    scenario: &ScenarioArgs,
    limits: &Limits,
) -> Result<Overrides, String> {
    let mut overrides = solver.overrides();
    params.add_to(&mut overrides)?;
    scenario.add_to(&mut overrides, limits)?;
    Ok(overrides)
}

/// The message of a run that could not start or did not finish, the setting named as
/// the flag that set it.
pub fn run_error_message(error: &RunError) -> String {
    let flag = |setting: &str| match setting {
        "output_step" => "--output-step".to_owned(),
        other => format!("--{}", other.replace('_', "-")),
    };
    match error {
        RunError::BadSetting { setting, value } => {
            format!(
                "{} {} must be a positive number",
                flag(setting),
                number(*value)
            )
        }
        RunError::EndTime { t_end, t_start } => format!(
            "--t-end {} must be a finite time after the scenario's start, t = {}",
            number(*t_end),
            number(*t_start)
        ),
        RunError::GridPoints {
            step,
            points,
            span,
            limit,
        } => format!(
            "--output-step {} gives {points:.3e} grid points over the scenario's {} s, more than the limit of {limit} \
             (a larger step, or --limit grid_points=N)",
            number(*step),
            number(*span),
        ),
        RunError::UnknownName { kind, name, .. } => {
            let flag = match kind {
                NameKind::Parameter => "--param",
                NameKind::Input => "--input",
                NameKind::State => "--initial",
                _ => "--report",
            };
            format!("{flag} {name}: {error}")
        }
        RunError::NoScenario => {
            "--initial, --input and --t-end change a scenario: give --scenario".to_owned()
        }
        RunError::NotFinite { kind, name, .. } => {
            let flag = if *kind == NameKind::State {
                "--initial"
            } else {
                "--param"
            };
            format!("{flag} {name}: {error}")
        }
        other => other.to_string(),
    }
}

/// A run that failed: its message on stderr, and the exit code (2 for what cannot run
/// at all, 3 where the numbers failed).
pub fn run_failed(error: &RunError) -> ExitCode {
    crate::errln!("error: {}", run_error_message(error));
    ExitCode::from(match error {
        RunError::Simulation(e) => exit_for(e),
        _ => EXIT_BAD_INPUT,
    })
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// A model file, or the name of a built-in model (those run their generated code).
    pub model: String,
    /// The scenario to run, by name.
    #[arg(long)]
    pub scenario: String,
    /// Write the trajectory as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write SVG figures into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub solver: SolverArgs,
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub changes: ScenarioArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
    /// Check the power balance along the trajectory, dE/dt = P_in − P_lost, and report
    /// its largest residual relative to the power that flowed.
    #[arg(long)]
    pub check_power: bool,
    /// Run the simulation N times (for timing); the result is written once.
    #[arg(long, default_value_t = 1)]
    pub repeat: u64,
    /// Also write the run as one self-contained HTML report here (its equations are
    /// derived for it: symbolica).
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

/// Where the system came from (generated or interpreted, for the summary) and one of the
/// model's scenarios ready to run on it, with `overrides`, the equations derived where
/// needed as `code` says; problems are reported and become the exit code.
fn prepare(
    graph: &ModelInput,
    scenario: &str,
    code: &graphsim_app::CodeChoice,
    overrides: &Overrides,
    limits: &Limits,
) -> Result<(SystemSource, graphsim_app::Prepared), ExitCode> {
    let source = system_source(graph, code)?;
    let prepared = graphsim_app::prepare(graph.model(), &source, scenario, overrides, limits)
        .map_err(|e| run_failed(&e))?;
    Ok((source, prepared))
}

/// The overrides the flags give, or the exit code of a flag that does not parse.
pub fn parsed_overrides(
    solver: &SolverArgs,
    params: &ParamArgs,
    scenario: &ScenarioArgs,
    limits: &Limits,
) -> Result<Overrides, ExitCode> {
    overrides(solver, params, scenario, limits).map_err(|message| {
        crate::errln!("error: {message}");
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

/// `--repeat N` against its bounds.
pub fn check_repeat(repeat: u64, limits: &Limits) -> Result<(), String> {
    if repeat == 0 {
        return Err("--repeat must be at least 1".to_owned());
    }
    limits
        .check("repeats", "--repeat", repeat)
        .map_err(|e| e.to_string())
}

pub fn run(args: &SimulateArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    if let Err(message) = check_repeat(args.repeat, context.limits()) {
        crate::errln!("error: {message}");
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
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
    let prepared =
        parsed_overrides(&args.solver, &args.params, &args.changes, limits).and_then(|o| {
            prepare(
                &graph,
                &args.scenario,
                &context.code(args.interpreted, crate::input::run_only()),
                &o,
                limits,
            )
        });
    let (source, mut run) = match prepared {
        Ok(p) => p,
        Err(code) => return Ok(code),
    };
    let started = Instant::now();
    let result = run.run(args.repeat);
    let elapsed = started.elapsed();
    let system = run.system;
    let trajectory = match result {
        Ok(t) => t,
        Err(e) => {
            crate::errln!(
                "error: simulation of scenario `{}` failed: {e}",
                args.scenario
            );
            return Ok(ExitCode::from(exit_for(&e)));
        }
    };
    out!(
        "{}",
        summary(
            system.as_ref(),
            &trajectory,
            source.label(),
            elapsed.as_secs_f64() / args.repeat as f64,
            &args.scenario
        )
    );
    if args.check_power {
        match graphsim_app::power_balance(system.as_ref(), &trajectory) {
            Some(residual) => outln!(
                "  power balance: largest |E(t) - E(0) - integral of (P_in - P_lost)| is {residual:.3e} of the energy that flowed"
            ),
            None => outln!(
                "  power balance: the model's outputs have no {STORED_ENERGY}, {POWER_IN} and {POWER_LOST}"
            ),
        }
    }
    if let Some(out) = &args.out {
        write_file(out, csv(system.as_ref(), &trajectory).as_bytes())?;
        outln!("wrote {}", out.display());
    }
    if let Some(dir) = &args.plot {
        for written in crate::plots::write_figures(dir, &graph, system.output_names(), &trajectory)?
        {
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
            system.as_ref(),
            &trajectory,
        )?
    {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn summary(
    system: &dyn HybridSystem,
    trajectory: &Trajectory,
    path: &str,
    seconds: f64,
    scenario: &str,
) -> String {
    let names = system.output_names();
    let modes = system.modes();
    let mut s = String::new();
    // A 10,000-stage ladder's line would be 200 kB: the first and last few, the rest
    // said to be in the table.
    const SHOWN: usize = 8;
    let show = |values: &[f64]| -> String {
        let pairs: Vec<String> = (names.iter().zip(values))
            .map(|(n, v)| format!("{n} = {}", six_places(*v)))
            .collect();
        if pairs.len() <= 2 * SHOWN {
            return pairs.join(", ");
        }
        let hidden = pairs.len() - 2 * SHOWN;
        format!(
            "{}, … {hidden} more (every one in --out's table) …, {}",
            pairs[..SHOWN].join(", "),
            pairs[pairs.len() - SHOWN..].join(", ")
        )
    };
    let _ = writeln!(s, "scenario {scenario} ({path} code)");
    let first = trajectory.samples.first().expect("a run stores its start");
    let _ = writeln!(
        s,
        "  start  t = {} in mode {}: {}",
        six_places(first.t),
        modes[first.mode].name,
        show(first.outputs)
    );
    for e in &trajectory.events {
        match &e.kind {
            EventKind::Switch { element, from, to } => {
                let _ = writeln!(
                    s,
                    "  switch t = {}: {element} {} -> {}: {}",
                    six_places(e.t),
                    modes[*from].name,
                    modes[*to].name,
                    show(&e.outputs)
                );
            }
            EventKind::Stop => {
                let _ = writeln!(
                    s,
                    "  stop   t = {}: the stop condition holds",
                    six_places(e.t)
                );
            }
            other => {
                let _ = writeln!(s, "  event  t = {}: {other:?}", six_places(e.t));
            }
        }
    }
    let last = trajectory.last();
    let _ = writeln!(
        s,
        "  final  t = {} in mode {}: {}",
        six_places(last.t),
        modes[last.mode].name,
        show(last.outputs)
    );
    let _ = writeln!(
        s,
        "  {} steps accepted, {} rejected, {} rate evaluations{}; {:.3} ms per run",
        trajectory.accepted_steps,
        trajectory.rejected_steps,
        trajectory.rate_evaluations,
        match trajectory.factorizations {
            0 => String::new(),
            k => format!(", {k} Jacobians and factorizations"),
        },
        seconds * 1e3
    );
    s
}

pub fn csv(system: &dyn HybridSystem, trajectory: &Trajectory) -> String {
    let names = system.output_names();
    let modes = system.modes();
    let rows = trajectory.rows();
    let mut s = String::new();
    let _ = writeln!(s, "t,{},mode", names.join(","));
    for r in rows {
        let _ = write!(s, "{:?}", r.t);
        for v in r.outputs {
            let _ = write!(s, ",{v:?}");
        }
        let _ = writeln!(s, ",\"{}\"", modes[r.mode].name);
    }
    s
}
