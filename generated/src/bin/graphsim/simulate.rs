//! `graphsim simulate`: a model and scenario to CSV, figures and a summary.

use crate::input::{ModelInput, SystemSource, load_checked};
use crate::output::{check_out_and_plot, write_file};
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL, number, out, outln, six_places};
use graphsim_core::sim::{
    EventKind, HybridSystem, Method, Plan, Sample, SimError, Trajectory, plan, simulate,
};
use std::fmt::Write as _;
use std::path::PathBuf;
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
#[derive(Debug, Clone, clap::Args)]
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

impl SolverArgs {
    /// Applies the flags given to a scenario's plan; an error names the bad flag.
    pub fn apply(&self, plan: &mut Plan) -> Result<(), String> {
        if let Some(m) = self.method {
            plan.settings.method = m;
        }
        for (flag, value, slot) in [
            ("--rtol", self.rtol, &mut plan.settings.rtol),
            ("--atol", self.atol, &mut plan.settings.atol),
        ] {
            if let Some(v) = value {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{flag} {} must be a positive number", number(v)));
                }
                *slot = v;
            }
        }
        if let Some(step) = self.output_step {
            if !(step.is_finite() && step > 0.0) {
                return Err(format!(
                    "--output-step {} must be a positive number",
                    number(step)
                ));
            }
            let points = (plan.t_end - plan.t_start) / step + 1.0;
            let limits = graphsim_core::Limits::current();
            if points > limits.grid_points as f64 {
                return Err(format!(
                    "--output-step {} gives {points:.3e} grid points over the scenario's {} s, more than the limit of {} \
                     (a larger step, or --limit grid_points=N)",
                    number(step),
                    number(plan.t_end - plan.t_start),
                    limits.grid_points
                ));
            }
            // Everything a command shows of a run with a grid comes from the grid, the
            // events and the two ends, which the run keeps without a sample per step.
            plan.settings = plan.settings.on_grid(step);
        }
        Ok(())
    }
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

/// A scenario ready to run on a model's system.
pub struct Prepared {
    pub source: SystemSource,
    pub system: Box<dyn HybridSystem + Send>,
    pub plan: Plan,
}

/// The system for a checked model (its equations, where derived, with `options`) and
/// the plan of one of its scenarios, with the solver flags applied; problems are
/// reported and become the exit code.
pub fn prepare(
    graph: &ModelInput,
    scenario: &str,
    interpreted: bool,
    solver: &SolverArgs,
    options: graphsim_symbolic::Options,
) -> Result<Prepared, ExitCode> {
    let source = SystemSource::for_graph(graph, interpreted, options)?;
    let system = source.make();
    let bad = |message: String| {
        crate::errln!("error: {message}");
        ExitCode::from(EXIT_BAD_INPUT)
    };
    let mut plan =
        plan(graph.model(), scenario, system.as_ref()).map_err(|e| bad(e.to_string()))?;
    solver.apply(&mut plan).map_err(bad)?;
    Ok(Prepared {
        source,
        system,
        plan,
    })
}

/// `--repeat N` against its bounds.
pub fn check_repeat(repeat: u64) -> Result<(), String> {
    if repeat == 0 {
        return Err("--repeat must be at least 1".to_owned());
    }
    graphsim_core::Limits::current()
        .check("repeats", "--repeat", repeat)
        .map_err(|e| e.to_string())
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(&args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    if let Err(message) = check_repeat(args.repeat) {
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
    let Prepared {
        source,
        mut system,
        plan,
    } = match prepare(
        &graph,
        &args.scenario,
        args.interpreted,
        &args.solver,
        crate::input::run_only(),
    ) {
        Ok(p) => p,
        Err(code) => return Ok(code),
    };
    let path = source.label();
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let setup = plan.setup(&inputs);
    let started = Instant::now();
    // As `dyn HybridSystem`, the type the other commands' runs are compiled for.
    let stepped: &mut dyn HybridSystem = system.as_mut();
    let mut result = simulate(stepped, &setup);
    for _ in 1..args.repeat {
        result = simulate(stepped, &setup);
    }
    let elapsed = started.elapsed();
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
            path,
            elapsed.as_secs_f64() / args.repeat as f64,
            &args.scenario
        )
    );
    if args.check_power {
        match power_balance(system.as_ref(), &trajectory) {
            Some(residual) => outln!(
                "  power balance: largest |E(t) - E(0) - integral of (P_in - P_lost)| is {residual:.3e} of the energy that flowed"
            ),
            None => outln!(
                "  power balance: the model's outputs have no stored_energy, power_in and power_lost"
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
    let show = |values: &[f64]| -> String {
        names
            .iter()
            .zip(values)
            .map(|(n, v)| format!("{n} = {}", six_places(*v)))
            .collect::<Vec<_>>()
            .join(", ")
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

/// max_t |E(t) − E(0) − ∫₀ᵗ (P_in − P_lost)| / ∫(|P_in| + |P_lost|), by the trapezoid rule
/// over the samples (the grid when there is one).
pub fn power_balance(system: &dyn HybridSystem, trajectory: &Trajectory) -> Option<f64> {
    let names = system.output_names();
    let index = |n: &str| names.iter().position(|x| x == n);
    let (e, pin, plost) = (
        index("stored_energy")?,
        index("power_in")?,
        index("power_lost")?,
    );
    let rows = trajectory.rows();
    let net = |r: Sample<'_>| r.outputs[pin] - r.outputs[plost];
    let gross = |r: Sample<'_>| r.outputs[pin].abs() + r.outputs[plost].abs();
    let start = rows.first()?.outputs[e];
    let (mut integral, mut flowed, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in rows.iter().zip(rows.iter().skip(1)) {
        let dt = b.t - a.t;
        integral += 0.5 * (net(a) + net(b)) * dt;
        flowed += 0.5 * (gross(a) + gross(b)) * dt;
        let residual = b.outputs[e] - start - integral;
        worst = worst.max(residual.abs());
    }
    Some(if flowed > 0.0 { worst / flowed } else { worst })
}
