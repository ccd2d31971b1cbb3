//! `graphsim linearize`: a mode's exact linear model at an operating point (a steady
//! state, a point of a scenario's run, or states and inputs given), its eigenvalues, and
//! a frequency response from it.

use crate::characteristic::grid;
use crate::input::{Context, ModelInput, interpreted_source, load_checked};
use crate::output::{check_out_and_plot, write_file, write_or_print};
use crate::simulate::{ParamArgs, ScenarioArgs, assignment, run_failed};
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL, out};
use graphsim_app::linearize::{self, Point, PointError};
use graphsim_app::study::StudyError;
use graphsim_core::Limits;
use graphsim_core::sim::{HybridSystem, LinearModel, Overrides, RunError};
use nalgebra::{Complex, DMatrix};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Json,
    Csv,
}

#[derive(Debug, clap::Args)]
pub struct LinearizeArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// Linearize at a point of this scenario's run (with --time).
    #[arg(long, requires = "time")]
    pub scenario: Option<String>,
    /// The time of the scenario's run to linearize at, in s.
    #[arg(long, requires = "scenario")]
    pub time: Option<f64>,
    /// Linearize at the steady state of the model's [characteristic] at this speed ratio.
    #[arg(long, conflicts_with = "scenario")]
    pub steady: Option<f64>,
    /// The input shaft's speed of the steady state, rad/s (default: the model's).
    #[arg(long, requires = "steady")]
    pub speed: Option<f64>,
    /// A state's value, NAME=VALUE (SI units); repeat for each state of the mode.
    #[arg(long = "state", conflicts_with_all = ["scenario", "steady"])]
    pub states: Vec<String>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// With --state, `--input NAME=VALUE` is an input's value at the point (inputs not
    /// given are 0); with --scenario, it changes the scenario's run.
    #[command(flatten)]
    pub changes: ScenarioArgs,
    /// The mode to linearize in (by default the one that holds at the point).
    #[arg(long)]
    pub mode: Option<String>,
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write the linear model here (printed otherwise).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A frequency response, INPUT:OUTPUT (names of the model's input and output).
    #[arg(long, requires = "freq")]
    pub bode: Option<String>,
    /// Its angular frequencies FROM:TO:N in rad/s, logarithmically spaced.
    #[arg(long, requires = "bode")]
    pub freq: Option<String>,
    /// Write the frequency response as CSV and SVG Bode diagrams into this directory.
    #[arg(long, requires = "bode")]
    pub plot: Option<PathBuf>,
}

fn bad(message: String) -> ExitCode {
    crate::errln!("error: {message}");
    ExitCode::from(EXIT_BAD_INPUT)
}

pub fn run(args: &LinearizeArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    if let Err(refused) = check_out_and_plot(args.out.as_deref(), args.plot.as_deref()) {
        return Ok(refused.report());
    }
    if args.bode.is_some() && args.plot.is_none() && args.out.is_none() {
        return Ok(bad(
            "--bode without --plot prints its frequency response on standard output, where the linear model goes \
             without --out: give --out FILE for the linear model, or --plot DIR for the response"
                .to_owned(),
        ));
    }
    let limits = context.limits();
    let overrides = match point_overrides(args, limits) {
        Ok(overrides) => overrides,
        Err(message) => return Ok(bad(message)),
    };
    let options = graphsim_symbolic::Options::default().with_io_jacobians();
    let mut system = match interpreted_source(&graph, &context.code(true, options)) {
        Ok(source) => source.make(),
        Err(code) => return Ok(code),
    };
    if let Err(e) = overrides.set_parameters(system.as_mut()) {
        return Ok(run_failed(&e));
    }
    let point = match operating_point(args, &graph, system.as_mut(), limits) {
        Ok(point) => point,
        Err(code) => return Ok(code),
    };
    let model = match graphsim_core::sim::linearize(
        system.as_mut(),
        point.mode,
        point.t,
        &point.state,
        &point.inputs,
        limits,
    ) {
        Ok(model) => model,
        Err(e) => {
            crate::errln!("error: {e}");
            return Ok(ExitCode::from(EXIT_NUMERICAL));
        }
    };
    let text = match args.format {
        Format::Json => {
            serde_json::to_string_pretty(&json_form(&graph.model().name, &model))? + "\n"
        }
        Format::Csv => csv_form(&model),
    };
    // Standard output carries the data alone where data goes there (the linear model
    // without --out, the frequency response without --plot: `| jq`, `| pandas`); the
    // summary is then said on stderr.
    let data_on_stdout = args.out.is_none() || (args.bode.is_some() && args.plot.is_none());
    if data_on_stdout {
        crate::err!("{}", summary(&model));
    } else {
        out!("{}", summary(&model));
    }
    match &args.out {
        Some(path) if data_on_stdout => {
            write_file(path, text.as_bytes())?;
            crate::errln!("wrote {}", path.display());
        }
        Some(_) => write_or_print(args.out.as_deref(), &text)?,
        None => out!("{text}"),
    }
    if let (Some(pair), Some(freq)) = (&args.bode, &args.freq) {
        return bode(args, &graph.model().name, &model, pair, freq, limits);
    }
    Ok(ExitCode::SUCCESS)
}

/// The point the flags name, in the mode that holds there or the one `--mode` names.
fn operating_point(
    args: &LinearizeArgs,
    graph: &ModelInput,
    system: &mut dyn HybridSystem,
    limits: &Limits,
) -> Result<Point, ExitCode> {
    let found = if let (Some(scenario), Some(time)) = (&args.scenario, args.time) {
        let overrides = point_overrides(args, limits).map_err(bad)?;
        linearize::point_of_run(graph.model(), system, scenario, time, &overrides, limits)
    } else if let Some(ratio) = args.steady {
        linearize::steady_point(graph.model(), system, ratio, args.speed)
    } else {
        given_point(args, system)
    };
    let found = found.map_err(|e| point_failed(&e))?;
    match &args.mode {
        None => Ok(found),
        Some(name) => linearize::in_mode(system, found, name).map_err(|e| match e {
            PointError::State(message) => bad(format!("--mode {name}: {message}")),
            other => point_failed(&other),
        }),
    }
}

/// Why there is no operating point, in the flags' words; 3 where the numbers failed.
fn point_failed(error: &PointError) -> ExitCode {
    let message = match error {
        PointError::Overrides(e) => return run_failed(e),
        PointError::BeforeStart { time, t_start } => {
            format!("--time {time} must be after the scenario's start, t = {t_start}")
        }
        PointError::StopsEarly {
            scenario,
            stopped,
            time,
        } => format!(
            "scenario `{scenario}` stops at t = {stopped} (its stop condition), before --time {time}"
        ),
        PointError::Study(StudyError::NoCharacteristic(model)) => {
            format!("--steady: model `{model}` has no [characteristic] table naming its shafts")
        }
        PointError::SteadyPoint { ratio, speed } => format!(
            "--steady {ratio} --speed {speed}: a finite speed ratio and a positive speed are needed"
        ),
        PointError::UnknownMode { .. } => format!("--mode: {error}"),
        PointError::SeveralModesFit => {
            "several modes have the states given: choose one with --mode".to_owned()
        }
        PointError::MissingState { .. } => format!("--state: {error}"),
        other => other.to_string(),
    };
    crate::errln!("error: {message}");
    ExitCode::from(if error.is_numerical() {
        EXIT_NUMERICAL
    } else {
        EXIT_BAD_INPUT
    })
}

/// What the flags change: the parameters always; the inputs and initial values of a
/// scenario's run (with --state, the inputs are the point's, read by `given_point`).
fn point_overrides(args: &LinearizeArgs, limits: &Limits) -> Result<Overrides, String> {
    let mut overrides = Overrides::new();
    args.params.add_to(&mut overrides)?;
    if args.changes.t_end.is_some() {
        return Err("--t-end: linearize runs a scenario to --time; give that instead".to_owned());
    }
    let changes = !args.changes.inputs.is_empty() || !args.changes.initial.is_empty();
    if args.steady.is_some() && changes {
        return Err("--steady: the steady state sets the states and inputs; --input and --initial go with --scenario or --state".to_owned());
    }
    if args.scenario.is_some() {
        args.changes.add_to(&mut overrides, limits)?;
    } else if !args.changes.initial.is_empty() {
        return Err(
            "--initial goes with --scenario; at a point given by --state, give every state there"
                .to_owned(),
        );
    }
    Ok(overrides)
}

/// States and inputs given one by one (`--state`, `--input`): every state of the mode.
fn given_point(args: &LinearizeArgs, system: &dyn HybridSystem) -> Result<Point, PointError> {
    let parsed = |texts: &[String], flag: &str| -> Result<Vec<(String, f64)>, String> {
        texts.iter().map(|t| assignment(t, flag)).collect()
    };
    let given = parsed(&args.states, "--state").and_then(|states| {
        if states.is_empty() {
            return Err(
                "give the operating point: --scenario S --time T, --steady RATIO, or --state NAME=VALUE for each state"
                    .to_owned(),
            );
        }
        Ok((states, parsed(&args.changes.inputs, "--input")?))
    });
    let (states, inputs) = given.map_err(PointError::State)?;
    // A point's inputs are named by --input, worded as the point's own flags are.
    linearize::given_point(system, &states, &inputs, args.mode.as_deref()).map_err(|e| match e {
        PointError::Overrides(unknown @ RunError::UnknownName { .. }) => {
            PointError::State(format!("--input: {unknown}"))
        }
        other => other,
    })
}

fn summary(model: &LinearModel) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "linear model in mode {} at t = {}", model.mode, model.t);
    for (name, value) in model.states.iter().zip(&model.state) {
        let _ = writeln!(s, "  state {name} = {value}");
    }
    for (name, value) in model.inputs.iter().zip(&model.input_values) {
        let _ = writeln!(s, "  input {name} = {value}");
    }
    let _ = writeln!(s, "eigenvalues of A:");
    for e in model.eigenvalues() {
        if e.value.im > 0.0 {
            let _ = writeln!(
                s,
                "  {:.6} ± {:.6}i: natural frequency {:.6} rad/s ({:.6} Hz), damping ratio {:.6}",
                e.value.re,
                e.value.im,
                e.natural_frequency,
                e.natural_frequency / (2.0 * std::f64::consts::PI),
                e.damping_ratio
            );
        } else if e.value.im == 0.0 {
            let _ = writeln!(
                s,
                "  {:.6} (time constant {:.6} s)",
                e.value.re,
                -1.0 / e.value.re
            );
        }
    }
    s
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::from(
        (0..m.nrows())
            .map(|r| m.row(r).iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

fn named(names: &[String], values: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.clone(), json!(v)))
            .collect::<Map<_, _>>(),
    )
}

/// The schema the README documents.
fn json_form(model_name: &str, model: &LinearModel) -> Value {
    let eigenvalues: Vec<Value> = model
        .eigenvalues()
        .iter()
        .map(|e| {
            json!({ "re": e.value.re, "im": e.value.im, "natural_frequency": e.natural_frequency, "damping_ratio": e.damping_ratio })
        })
        .collect();
    let mut form = json!({
        "model": model_name,
        "mode": model.mode,
        "t": model.t,
        "states": model.states,
        "inputs": model.inputs,
        "outputs": model.outputs,
        "operating_point": {
            "states": named(&model.states, &model.state),
            "inputs": named(&model.inputs, &model.input_values),
            "outputs": named(&model.outputs, &model.output_values),
        },
        "eigenvalues": eigenvalues,
    });
    for b in blocks(model) {
        form[b.name] = rows(b.matrix);
    }
    form
}

/// One matrix of the linear model with the names of its rows and columns.
struct Block<'a> {
    name: &'static str,
    matrix: &'a DMatrix<f64>,
    rows: &'a [String],
    columns: &'a [String],
}

/// The matrices in the order the formats write them.
fn blocks(model: &LinearModel) -> [Block<'_>; 7] {
    let block = |name, matrix, rows, columns| Block {
        name,
        matrix,
        rows,
        columns,
    };
    let (x, u, y) = (&model.states[..], &model.inputs[..], &model.outputs[..]);
    [
        block("E", &model.jacobians.mass, x, x),
        block("A_implicit", &model.jacobians.a_implicit, x, x),
        block("B_implicit", &model.io.b_implicit, x, u),
        block("A", &model.jacobians.a, x, x),
        block("B", &model.io.b, x, u),
        block("C", &model.io.c, y, x),
        block("D", &model.io.d, y, u),
    ]
}

/// Every entry of every matrix, one per line: `matrix,row,column,value` with the rows
/// and columns by name.
fn csv_form(model: &LinearModel) -> String {
    let mut s = String::from("matrix,row,column,value\n");
    for b in blocks(model) {
        for (r, row) in b.rows.iter().enumerate() {
            for (c, column) in b.columns.iter().enumerate() {
                let _ = writeln!(s, "{},{row},{column},{:?}", b.name, b.matrix[(r, c)]);
            }
        }
    }
    s
}

/// `--bode INPUT:OUTPUT --freq FROM:TO:N`: the response on a logarithmic grid, as CSV
/// and magnitude and phase diagrams.
fn bode(
    args: &LinearizeArgs,
    model_name: &str,
    model: &LinearModel,
    pair: &str,
    freq: &str,
    limits: &Limits,
) -> anyhow::Result<ExitCode> {
    let Some((input, output)) = pair.split_once(':') else {
        return Ok(bad(format!("--bode `{pair}` must be INPUT:OUTPUT")));
    };
    let Some(i) = model.inputs.iter().position(|n| n == input) else {
        return Ok(bad(format!(
            "--bode: no input `{input}`; the inputs are {}",
            model.inputs.join(", ")
        )));
    };
    let Some(o) = model.outputs.iter().position(|n| n == output) else {
        return Ok(bad(format!(
            "--bode: no output `{output}`; the outputs are {}",
            model.outputs.join(", ")
        )));
    };
    let exponents = match grid(freq, "--freq", "grid_points", limits) {
        Ok(points) if points.iter().all(|w| *w > 0.0) => {
            // FROM:TO:N in rad/s, spaced evenly in log10.
            let (from, to) = (points[0].log10(), points[points.len() - 1].log10());
            let n = points.len();
            (0..n)
                .map(|k| {
                    if n == 1 {
                        from
                    } else {
                        from + (to - from) * k as f64 / (n - 1) as f64
                    }
                })
                .collect::<Vec<f64>>()
        }
        Ok(_) => {
            return Ok(bad(format!(
                "--freq `{freq}`: frequencies must be positive"
            )));
        }
        Err(message) => return Ok(bad(message)),
    };
    let omegas: Vec<f64> = exponents.iter().map(|e| 10f64.powf(*e)).collect();
    let response = match model.frequency_response(i, o, &omegas) {
        Ok(r) => r,
        Err(e) => {
            crate::errln!("error: {e}");
            return Ok(ExitCode::from(EXIT_NUMERICAL));
        }
    };
    let (magnitude_db, phase) = bode_curves(&response);
    let mut csv =
        String::from("omega_rad_per_s,frequency_hz,magnitude,magnitude_db,phase_deg,re,im\n");
    for (k, h) in response.iter().enumerate() {
        let _ = writeln!(
            csv,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            omegas[k],
            omegas[k] / (2.0 * std::f64::consts::PI),
            h.norm(),
            magnitude_db[k],
            phase[k],
            h.re,
            h.im
        );
    }
    let Some(dir) = &args.plot else {
        out!("{csv}");
        return Ok(ExitCode::SUCCESS);
    };
    let stem = format!("{model_name}_bode_{input}_{output}");
    write_file(&dir.join(format!("{stem}.csv")), csv.as_bytes())?;
    let title = format!(
        "Bode diagram from {input} to {output} (mode {})",
        model.mode
    );
    let x_label = "log10 of angular frequency [rad/s]";
    crate::plots::figure(
        &dir.join(format!("{stem}_magnitude.svg")),
        &title,
        x_label,
        "magnitude [dB]",
        &exponents,
        &[("|H|", &magnitude_db)],
    )?;
    crate::plots::figure(
        &dir.join(format!("{stem}_phase.svg")),
        &title,
        x_label,
        "phase [deg]",
        &exponents,
        &[("arg H", &phase)],
    )?;
    crate::outln!(
        "wrote {stem}.csv, {stem}_magnitude.svg and {stem}_phase.svg in {}",
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Magnitude in dB and the phase in degrees, unwrapped along the frequencies.
fn bode_curves(response: &[Complex<f64>]) -> (Vec<f64>, Vec<f64>) {
    let magnitude = response.iter().map(|h| 20.0 * h.norm().log10()).collect();
    let mut phase = Vec::with_capacity(response.len());
    let mut previous: Option<f64> = None;
    for h in response {
        let mut p = h.arg().to_degrees();
        if let Some(before) = previous {
            p -= 360.0 * ((p - before) / 360.0).round();
        }
        phase.push(p);
        previous = Some(p);
    }
    (magnitude, phase)
}
