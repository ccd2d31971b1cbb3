//! `graphsim sweep`: one scenario over a grid of parameter values, in parallel on a
//! thread pool of its own (the generated simulators need no symbolica, and a pool of
//! our own is not the global one symbolica narrows), with a progress bar.

use crate::EXIT_BAD_INPUT;
use crate::characteristic::grid;
use crate::input::{SystemSource, load_checked, write_atomically, write_or_print};
use crate::simulate::{SolverArgs, csv};
use graphsim_core::sim::{EventKind, HybridSystem, Trajectory, plan, simulate};
use rayon::prelude::*;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// A model file, or the name of a built-in model (those run their generated code).
    pub model: String,
    /// The scenario every run follows.
    #[arg(long)]
    pub scenario: String,
    /// A parameter and its values, NAME=FROM:TO:STEPS (SI units); repeat the flag for a
    /// grid over several parameters (every combination runs).
    #[arg(long = "param", required = true)]
    pub params: Vec<String>,
    /// The outputs to report at the end of each run (default: every output).
    #[arg(long, value_delimiter = ',')]
    pub report: Vec<String>,
    /// Write the summary (one row per run) as CSV here; printed on stdout otherwise.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write every run's trajectory as CSV into this directory.
    #[arg(long)]
    pub trajectories: Option<PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
}

/// One run's result: the final outputs, its switches, or what went wrong.
struct Outcome {
    values: Vec<f64>,
    result: Result<RunSummary, String>,
    worker: Option<usize>,
    seconds: f64,
}

struct RunSummary {
    t_final: f64,
    final_mode: String,
    outputs: Vec<f64>,
    switches: Vec<(String, f64)>,
    steps: u64,
}

/// `NAME=FROM:TO:STEPS` as the name and its values.
fn parse_param(text: &str) -> Result<(String, Vec<f64>), String> {
    let Some((name, range)) = text.split_once('=') else {
        return Err(format!(
            "--param `{text}` must be NAME=FROM:TO:STEPS, e.g. Rp=0.11:0.12:5"
        ));
    };
    Ok((
        name.trim().to_owned(),
        grid(range, &format!("--param {name}"))?,
    ))
}

/// Every combination of the parameters' values, the last parameter varying fastest.
fn combinations(axes: &[(usize, Vec<f64>)]) -> Vec<Vec<(usize, f64)>> {
    let mut all = vec![Vec::new()];
    for (index, values) in axes {
        all = all
            .into_iter()
            .flat_map(|prefix: Vec<(usize, f64)>| {
                values.iter().map(move |v| {
                    let mut next = prefix.clone();
                    next.push((*index, *v));
                    next
                })
            })
            .collect();
    }
    all
}

pub fn run(args: &SweepArgs) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(&args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    let bad = |message: String| {
        eprintln!("error: {message}");
        Ok(ExitCode::from(EXIT_BAD_INPUT))
    };
    let source = match SystemSource::for_graph(&graph, args.interpreted) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    // Everything a run can get wrong in its setup is checked once, here.
    let probe = source.make();
    if let Err(message) = plan(graph.model(), &args.scenario, probe.as_ref())
        .map_err(|e| e.to_string())
        .and_then(|mut p| args.solver.apply(&mut p))
    {
        return bad(message);
    }
    let parameter_names = probe.parameter_names().to_vec();
    let mut axes = Vec::new();
    let mut seen = HashSet::new();
    for text in &args.params {
        let (name, values) = match parse_param(text) {
            Ok(p) => p,
            Err(message) => return bad(message),
        };
        let Some(index) = parameter_names.iter().position(|p| *p == name) else {
            return bad(format!(
                "--param: the model has no parameter `{name}`; it has {}",
                parameter_names.join(", ")
            ));
        };
        if !seen.insert(index) {
            return bad(format!("--param: `{name}` is given twice"));
        }
        axes.push((index, values));
    }
    let output_names = probe.output_names().to_vec();
    let report: Vec<usize> = if args.report.is_empty() {
        (0..output_names.len()).collect()
    } else {
        let mut columns = Vec::new();
        for name in &args.report {
            match output_names.iter().position(|n| n == name) {
                Some(i) => columns.push(i),
                None => {
                    return bad(format!(
                        "--report: `{name}` is not an output of the model; outputs are {}",
                        output_names.join(", ")
                    ));
                }
            }
        }
        columns
    };
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return bad("--jobs must be at least 1".to_owned());
    }
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir)?;
    }
    let nominal = probe.parameters().to_vec();
    let runs = combinations(&axes);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("graphsim-sweep-{i}"))
        .build()?;
    let bar = indicatif::ProgressBar::new(runs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs, {eta} left",
        )
        .expect("a valid template"),
    );
    let trajectory_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let started = Instant::now();
    let outcomes: Vec<Outcome> = pool.install(|| {
        runs.par_iter()
            .enumerate()
            .map(|(k, assignment)| {
                let run_started = Instant::now();
                let mut values = nominal.clone();
                for &(index, value) in assignment {
                    values[index] = value;
                }
                let mut system = source.make();
                let result = system
                    .set_parameters(&values)
                    .map_err(|e| e.to_string())
                    .and_then(|()| run_one(system.as_mut(), graph.model(), args));
                if let (Some(dir), Ok((trajectory, _))) = (&args.trajectories, &result) {
                    let path = dir.join(format!("run_{:05}.csv", k + 1));
                    if let Err(e) =
                        write_atomically(&path, csv(system.as_ref(), trajectory).as_bytes())
                    {
                        trajectory_error
                            .lock()
                            .expect("not poisoned")
                            .get_or_insert(e);
                    }
                }
                bar.inc(1);
                Outcome {
                    values: assignment.iter().map(|(_, v)| *v).collect(),
                    result: result.map(|(_, summary)| summary),
                    worker: rayon::current_thread_index(),
                    seconds: run_started.elapsed().as_secs_f64(),
                }
            })
            .collect()
    });
    bar.finish();
    let wall = started.elapsed().as_secs_f64();
    if let Some(e) = trajectory_error.into_inner().expect("not poisoned") {
        return Err(e);
    }
    let table = summary_csv(&axes, &parameter_names, &output_names, &report, &outcomes);
    write_or_print(args.out.as_deref(), &table)?;
    let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
    let workers: HashSet<usize> = outcomes.iter().filter_map(|o| o.worker).collect();
    let busy: f64 = outcomes.iter().map(|o| o.seconds).sum();
    eprintln!(
        "{} runs ({failed} failed) in {wall:.2} s on {jobs} threads ({} code): runs spread over {} threads, \
         {:.2} threads busy on average",
        outcomes.len(),
        source.label(),
        workers.len(),
        busy / wall
    );
    Ok(ExitCode::SUCCESS)
}

fn run_one(
    system: &mut dyn HybridSystem,
    model: &graphsim_core::Model,
    args: &SweepArgs,
) -> Result<(Trajectory, RunSummary), String> {
    let mut plan = plan(model, &args.scenario, system).map_err(|e| e.to_string())?;
    args.solver.apply(&mut plan)?;
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let trajectory = simulate(system, &plan.setup(&inputs)).map_err(|e| e.to_string())?;
    let last = trajectory.last();
    let modes = system.modes();
    let switches = trajectory
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Switch { element, .. } => Some((element.clone(), e.t)),
            _ => None,
        })
        .collect();
    let summary = RunSummary {
        t_final: last.t,
        final_mode: modes[last.mode].name.clone(),
        outputs: last.outputs.clone(),
        switches,
        steps: trajectory.accepted_steps,
    };
    Ok((trajectory, summary))
}

/// One row per run: its parameters, whether it finished, when it ended and in which
/// mode, its switches, its steps, and the reported outputs at the end.
fn summary_csv(
    axes: &[(usize, Vec<f64>)],
    parameter_names: &[String],
    output_names: &[String],
    report: &[usize],
    outcomes: &[Outcome],
) -> String {
    let mut s = String::new();
    let mut header: Vec<String> = vec!["run".to_owned()];
    header.extend(axes.iter().map(|(i, _)| parameter_names[*i].clone()));
    header.extend(
        [
            "status",
            "t_final",
            "final_mode",
            "switches",
            "switch_times",
            "steps",
        ]
        .map(str::to_owned),
    );
    header.extend(report.iter().map(|&i| format!("final_{}", output_names[i])));
    let _ = writeln!(s, "{}", header.join(","));
    for (k, o) in outcomes.iter().enumerate() {
        let _ = write!(s, "{}", k + 1);
        for v in &o.values {
            let _ = write!(s, ",{v:?}");
        }
        match &o.result {
            Ok(r) => {
                let times: Vec<String> = r
                    .switches
                    .iter()
                    .map(|(element, t)| format!("{element}@{t:?}"))
                    .collect();
                let _ = write!(
                    s,
                    ",ok,{:?},\"{}\",{},\"{}\",{}",
                    r.t_final,
                    r.final_mode,
                    r.switches.len(),
                    times.join(" "),
                    r.steps
                );
                for &i in report {
                    let _ = write!(s, ",{:?}", r.outputs[i]);
                }
            }
            Err(message) => {
                let _ = write!(s, ",\"failed: {}\",,,,,", message.replace('"', "'"));
                for _ in report {
                    s.push(',');
                }
            }
        }
        s.push('\n');
    }
    s
}
