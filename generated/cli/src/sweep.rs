//! `graphsim sweep`: one scenario over a grid of parameter values, run by the
//! application layer's sweep (`graphsim_app::sweep`), with a progress bar.

use crate::characteristic::grid;
use crate::input::{Context, ModelInput, SystemSource, load_checked, system_source};
use crate::output::{Refused, check_dir, check_file, write_file, write_or_print};
use crate::simulate::{ScenarioArgs, SolverArgs, csv, run_failed};
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL};
use graphsim_app::sweep::{Row, SweepPlan, SweepRun, combinations};
use graphsim_core::Limits;
use graphsim_core::sim::{HybridSystem, Overrides, Trajectory};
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
    /// grid over several parameters (every combination runs). NAME=VALUE holds a
    /// parameter at one value in every run.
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
    #[command(flatten)]
    pub changes: ScenarioArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
    /// Also write the summary as one self-contained HTML report here: a table that sorts
    /// and a scatter of any two columns. (`--report` names the outputs to summarise.)
    #[arg(long, value_name = "FILE.html")]
    pub report_html: Option<PathBuf>,
}

/// A `--param`: one value every run holds, or an axis of the grid.
enum ParamFlag {
    Fixed(String, f64),
    Axis(String, Vec<f64>),
}

/// `NAME=VALUE` or `NAME=FROM:TO:STEPS`.
fn parse_param(text: &str, limits: &Limits) -> Result<ParamFlag, String> {
    let Some((name, range)) = text.split_once('=') else {
        return Err(format!(
            "--param `{text}` must be NAME=FROM:TO:STEPS, e.g. Rp=0.11:0.12:5"
        ));
    };
    let name = name.trim().to_owned();
    if let Ok(value) = range.trim().parse::<f64>() {
        return if value.is_finite() {
            Ok(ParamFlag::Fixed(name, value))
        } else {
            Err(format!("--param `{text}` must be a finite number"))
        };
    }
    let values = grid(range, &format!("--param {name}"), "sweep_runs", limits)?;
    Ok(ParamFlag::Axis(name, values))
}

/// What every run of a sweep shares, checked once before any runs.
struct Sweep {
    source: SystemSource,
    base: Overrides,
    axes: Vec<(String, Vec<f64>)>,
    output_names: Vec<String>,
    report: Vec<usize>,
    jobs: usize,
    limits: Limits,
}

pub fn run(args: &SweepArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    let sweep = match prepare(args, context, &graph) {
        Ok(sweep) => sweep,
        Err(code) => return Ok(code),
    };
    let rows = combinations(&sweep.axes);
    let started = Instant::now();
    let outcomes = execute(args, &graph, &sweep, &rows)?;
    let wall = started.elapsed().as_secs_f64();
    let table = summary_csv(&sweep, &rows, &outcomes);
    write_or_print(args.out.as_deref(), &table)?;
    if let Some(path) = &args.report_html {
        let page = crate::report::sweep_page(&graph, &args.scenario, &table);
        crate::output::write_file(path, page.as_bytes())?;
        crate::errln!("wrote {}", path.display());
    }
    let failed = outcomes.iter().filter(|o| o.summary.is_err()).count();
    let workers: HashSet<usize> = outcomes.iter().filter_map(|o| o.worker).collect();
    let busy: f64 = outcomes.iter().map(|o| o.seconds).sum();
    crate::errln!(
        "{} runs ({failed} failed) in {wall:.2} s on {} threads ({} code): runs spread over {} threads, \
         {:.2} threads busy on average",
        outcomes.len(),
        sweep.jobs,
        sweep.source.label(),
        workers.len(),
        busy / wall
    );
    if failed == outcomes.len() {
        crate::errln!("error: every run of the sweep failed (the summary says why)");
        return Ok(ExitCode::from(EXIT_NUMERICAL));
    }
    Ok(ExitCode::SUCCESS)
}

/// Everything a run can get wrong in its setup, checked once: the scenario and the
/// flags, the parameters and outputs named, the number of runs and threads, and where
/// the results go.
fn prepare(args: &SweepArgs, context: &Context, graph: &ModelInput) -> Result<Sweep, ExitCode> {
    let bad = |message: String| {
        crate::errln!("error: {message}");
        ExitCode::from(EXIT_BAD_INPUT)
    };
    let limits = context.limits();
    outputs_ok(args).map_err(Refused::report)?;
    let source = system_source(
        graph,
        &context.code(args.interpreted, crate::input::run_only()),
    )?;
    let mut probe = source.make();
    let mut base = crate::simulate::overrides(
        &args.solver,
        &crate::simulate::ParamArgs::default(),
        &args.changes,
        limits,
    )
    .map_err(bad)?;
    let axes = axes(args, probe.parameter_names(), &mut base, limits).map_err(bad)?;
    base.plan(graph.model(), &args.scenario, probe.as_mut(), limits)
        .map_err(|e| run_failed(&e))?;
    let runs = axes
        .iter()
        .fold(1u64, |n, (_, values)| n.saturating_mul(values.len() as u64));
    limits
        .check(
            "sweep_runs",
            "the sweep's number of runs (the product of its --param steps)",
            runs,
        )
        .map_err(|e| bad(e.to_string()))?;
    let output_names = probe.output_names().to_vec();
    let report = report_columns(args, &output_names).map_err(bad)?;
    let jobs = graphsim_app::sweep::threads(args.jobs, "--jobs", limits).map_err(bad)?;
    if let Some(dir) = &args.trajectories {
        trajectory_dir(dir).map_err(Refused::report)?;
    }
    Ok(Sweep {
        source,
        base,
        axes,
        output_names,
        report,
        jobs,
        limits: *limits,
    })
}

fn outputs_ok(args: &SweepArgs) -> Result<(), Refused> {
    if let Some(out) = &args.out {
        check_file("--out", out)?;
    }
    if let Some(dir) = &args.trajectories {
        check_dir("--trajectories", dir)?;
    }
    if let Some(path) = &args.report_html {
        crate::report::check_path(path)?;
    }
    Ok(())
}

/// Each `--param` of the grid with its values; the fixed ones go into `base`.
fn axes(
    args: &SweepArgs,
    parameter_names: &[String],
    base: &mut Overrides,
    limits: &Limits,
) -> Result<Vec<(String, Vec<f64>)>, String> {
    let mut axes = Vec::new();
    let mut seen = HashSet::new();
    for text in &args.params {
        let flag = parse_param(text, limits)?;
        let name = match &flag {
            ParamFlag::Fixed(name, _) | ParamFlag::Axis(name, _) => name.clone(),
        };
        if !parameter_names.contains(&name) {
            return Err(format!(
                "--param: the model has no parameter `{name}`; it has {}{}",
                parameter_names.join(", "),
                graphsim_core::check::nearest_hint(&name, parameter_names)
            ));
        }
        if !seen.insert(name.clone()) {
            return Err(format!("--param: `{name}` is given twice"));
        }
        match flag {
            ParamFlag::Fixed(name, value) => base.parameters.push((name, value)),
            ParamFlag::Axis(name, values) => axes.push((name, values)),
        }
    }
    Ok(axes)
}

/// The outputs `--report` names (every output without it).
fn report_columns(args: &SweepArgs, output_names: &[String]) -> Result<Vec<usize>, String> {
    if args.report.is_empty() {
        return Ok((0..output_names.len()).collect());
    }
    args.report
        .iter()
        .map(|name| {
            output_names.iter().position(|n| n == name).ok_or_else(|| {
                format!(
                    "--report: `{name}` is not an output of the model; outputs are {}",
                    output_names.join(", ")
                )
            })
        })
        .collect()
}

/// The file in a trajectories directory that lists an earlier sweep's files.
const SWEEP_MARKER: &str = ".graphsim-sweep";

/// Makes `dir` ready for this sweep's trajectories: new or empty, or holding an earlier
/// sweep's (listed in its marker file), which are removed so that none is left mixed
/// with this one's. A directory holding anything else is refused.
fn trajectory_dir(dir: &std::path::Path) -> Result<(), Refused> {
    let refused = |message: String, code| Refused { message, code };
    std::fs::create_dir_all(dir).map_err(|e| {
        refused(
            format!("--trajectories {}: {e}", dir.display()),
            crate::EXIT_IO,
        )
    })?;
    let marker = dir.join(SWEEP_MARKER);
    let earlier: Vec<String> = std::fs::read_to_string(&marker)
        .map(|text| text.lines().map(str::to_owned).collect())
        .unwrap_or_default();
    let entries = std::fs::read_dir(dir).map_err(|e| {
        refused(
            format!("--trajectories {}: {e}", dir.display()),
            crate::EXIT_IO,
        )
    })?;
    let mut foreign = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name != SWEEP_MARKER && !earlier.contains(&name) {
            foreign.push(name);
        }
    }
    if !foreign.is_empty() {
        foreign.sort();
        return Err(refused(
            format!(
                "--trajectories {} holds files that are not an earlier graphsim sweep's ({}); give an empty or new directory",
                dir.display(),
                foreign
                    .iter()
                    .take(3)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            EXIT_BAD_INPUT,
        ));
    }
    for name in &earlier {
        let _ = std::fs::remove_file(dir.join(name));
    }
    let _ = std::fs::remove_file(&marker);
    Ok(())
}

/// Every run, in parallel on a pool of the sweep's own, each trajectory written as it
/// ends when asked; then the marker listing them.
fn execute(
    args: &SweepArgs,
    graph: &ModelInput,
    sweep: &Sweep,
    rows: &[Row],
) -> anyhow::Result<Vec<SweepRun>> {
    let bar = indicatif::ProgressBar::new(rows.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs, {eta} left",
        )
        .expect("a valid template"),
    );
    let trajectory_error: Mutex<Option<crate::output::WriteError>> = Mutex::new(None);
    let written: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let finished = |k: usize, system: &dyn HybridSystem, trajectory: &Trajectory| {
        if let Some(dir) = &args.trajectories {
            let name = format!("run_{:05}.csv", k + 1);
            match write_file(&dir.join(&name), csv(system, trajectory).as_bytes()) {
                Ok(()) => written.lock().unwrap_or_else(|e| e.into_inner()).push(name),
                Err(e) => {
                    trajectory_error
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(e);
                }
            }
        }
        bar.inc(1);
    };
    let plan = SweepPlan {
        scenario: &args.scenario,
        base: &sweep.base,
        rows,
        threads: sweep.jobs,
        keep_steps: args.trajectories.is_some(),
        limits: &sweep.limits,
    };
    let outcomes = graphsim_app::sweep::sweep(graph.model(), &sweep.source, &plan, &finished)?;
    bar.finish();
    if let Some(dir) = &args.trajectories {
        let mut names = written.into_inner().unwrap_or_else(|e| e.into_inner());
        names.sort();
        write_file(
            &dir.join(SWEEP_MARKER),
            (names.join("\n") + "\n").as_bytes(),
        )?;
    }
    if let Some(e) = trajectory_error
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
    {
        return Err(e.into());
    }
    Ok(outcomes)
}

/// One row per run: its parameters, whether it finished, when it ended and in which
/// mode, its switches, its steps, and the reported outputs at the end.
fn summary_csv(sweep: &Sweep, rows: &[Row], outcomes: &[SweepRun]) -> String {
    let (output_names, report) = (&sweep.output_names, &sweep.report);
    let mut s = String::new();
    let mut header: Vec<String> = vec!["run".to_owned()];
    header.extend(sweep.axes.iter().map(|(name, _)| name.clone()));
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
    for (k, (o, row)) in outcomes.iter().zip(rows).enumerate() {
        let _ = write!(s, "{}", k + 1);
        for (_, v) in row {
            let _ = write!(s, ",{v:?}");
        }
        match &o.summary {
            Ok(r) => {
                let _ = write!(
                    s,
                    ",ok,{:?},\"{}\",{},\"{}\",{}",
                    r.t_final,
                    r.final_mode,
                    r.switches.len(),
                    r.switch_times(),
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
