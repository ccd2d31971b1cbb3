//! `graphsim characteristic`: the steady characteristic of a two-shaft machine (a torque
//! converter's torque ratio, capacity factor and efficiency against speed ratio), from
//! the dynamic model's steady states.

use crate::input::{Context, load_checked, system_source};
use crate::output::{check_out_and_plot, write_file};
use crate::simulate::ParamArgs;
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL, out, outln};
use graphsim_app::study::{self, StudyError};
use graphsim_core::sim::{CharacteristicMap, HybridSystem, Overrides};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CharacteristicArgs {
    /// A model file with a `[characteristic]` table, or a built-in model's name.
    pub model: String,
    /// The input shaft's speed in rad/s (default: the model's `input_speed`).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Speed ratios FROM:TO:STEPS (STEPS points, ends included). The map stops early
    /// where the input shaft no longer drives.
    #[arg(long, default_value = "0:1:101")]
    pub ratios: String,
    /// Write the map as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write SVG figures of the map into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Use the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
    /// Also write the map as one self-contained HTML report here (its equations are
    /// derived for it: symbolica).
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

/// `FROM:TO:STEPS` as the list of points, or what is wrong with it; `limit` names the
/// bound on STEPS among `limits`.
pub fn grid(
    text: &str,
    flag: &str,
    limit: &'static str,
    limits: &graphsim_core::Limits,
) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = text.split(':').collect();
    let bad = || format!("{flag} `{text}` must be FROM:TO:STEPS, e.g. 0:1:101");
    let [from, to, steps] = parts.as_slice() else {
        return Err(bad());
    };
    let (Ok(from), Ok(to), Ok(steps)) = (
        from.trim().parse::<f64>(),
        to.trim().parse::<f64>(),
        steps.trim().parse::<usize>(),
    ) else {
        return Err(bad());
    };
    if !(from.is_finite() && to.is_finite()) || steps == 0 || (steps == 1 && from != to) {
        return Err(format!(
            "{flag} `{text}`: FROM and TO must be numbers and STEPS at least 1 (1 only when FROM = TO)"
        ));
    }
    limits
        .check(
            limit,
            format!("{flag} `{text}`'s number of points"),
            steps as u64,
        )
        .map_err(|e| e.to_string())?;
    Ok((0..steps)
        .map(|k| {
            if steps == 1 {
                from
            } else {
                from + (to - from) * k as f64 / (steps - 1) as f64
            }
        })
        .collect())
}

pub fn run(args: &CharacteristicArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    let bad = |message: String| {
        crate::errln!("error: {message}");
        Ok(ExitCode::from(EXIT_BAD_INPUT))
    };
    let spec = match study::characteristic_spec(graph.model()) {
        Ok(spec) => spec,
        Err(e) => return bad(e.to_string()),
    };
    let ratios = match grid(
        &args.ratios,
        "--ratios",
        "characteristic_points",
        context.limits(),
    ) {
        Ok(r) => r,
        Err(message) => return bad(message),
    };
    let speed = match study::input_speed(&spec, args.speed) {
        Ok(speed) => speed,
        Err(StudyError::Speed(speed)) => {
            return bad(format!("--speed {speed} must be a positive number (rad/s)"));
        }
        Err(other) => return bad(other.to_string()),
    };
    let mut overrides = Overrides::new();
    if let Err(message) = args.params.add_to(&mut overrides) {
        return bad(message);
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
    let code = context.code(args.interpreted, crate::input::run_only());
    let source = match system_source(&graph, &code) {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let outcome = study::characteristic(&spec, &source, speed, &ratios, &overrides);
    let (map, system) = match outcome {
        Ok(found) => found,
        Err(StudyError::Overrides(e)) => return Ok(crate::simulate::run_failed(&e)),
        Err(e) => return bad(e.to_string()),
    };
    if map.points.is_empty() {
        crate::errln!(
            "error: no steady state found at any of the speed ratios {}; try a `guess` in [characteristic]",
            args.ratios
        );
        return Ok(EXIT_NUMERICAL.into());
    }
    out!("{}", summary(system.as_ref(), &map, source.label()));
    if let Some(out) = &args.out {
        write_file(out, csv(system.as_ref(), &map).as_bytes())?;
        outln!("wrote {}", out.display());
    }
    if let Some(dir) = &args.plot {
        for written in figures(dir, &graph.model().name, &map)? {
            outln!("wrote {}", written.display());
        }
    }
    if let Some(path) = &args.report {
        let Some(equations) = crate::report::equations_for(context, &graph, &source) else {
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        };
        let page = crate::report::characteristic_page(
            &graph,
            Some(&equations),
            system.as_ref(),
            &map,
            context.limits(),
        );
        write_file(path, page.as_bytes())?;
        outln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn summary(system: &dyn HybridSystem, map: &CharacteristicMap, path: &str) -> String {
    let mut s = String::new();
    let modes = system.modes();
    let rpm = map.input_speed * 60.0 / (2.0 * std::f64::consts::PI);
    let _ = writeln!(
        s,
        "steady characteristic at input speed {} rad/s ({rpm:.1} rpm), {} points ({path} code)",
        map.input_speed,
        map.points.len()
    );
    let first = &map.points[0];
    let _ = writeln!(
        s,
        "  speed ratio {:.4}: torque ratio {:.4}, capacity factor {:.3} rpm/sqrt(N*m), input torque {:.4} N*m, output torque {:.4} N*m, in mode {}",
        first.speed_ratio,
        first.torque_ratio,
        first.capacity_factor,
        first.input_torque,
        first.output_torque,
        modes[first.steady.mode].name
    );
    for (ratio, from, to) in &map.transitions {
        let _ = writeln!(
            s,
            "  at speed ratio {ratio:.6} the operating mode changes from {} to {} (for a torque converter: the coupling point)",
            modes[*from].name, modes[*to].name
        );
    }
    if let Some(best) = map
        .points
        .iter()
        .filter(|p| p.efficiency.is_finite())
        .max_by(|a, b| a.efficiency.total_cmp(&b.efficiency))
    {
        let _ = writeln!(
            s,
            "  peak efficiency {:.4} at speed ratio {:.4}",
            best.efficiency, best.speed_ratio
        );
    }
    if let Some(r) = map.no_torque_from {
        let _ = writeln!(
            s,
            "  from speed ratio {r:.4} the input shaft no longer drives (no steady flow): the map ends there"
        );
    }
    if !map.unresolved.is_empty() {
        let _ = writeln!(
            s,
            "  no steady state that holds at speed ratios {:?}",
            map.unresolved
        );
    }
    s
}

/// The three columns a table-based torque-converter block reads first (speed ratio,
/// torque ratio, capacity factor in rpm/√(N·m)), then efficiency, the two torques,
/// every output of the model at the steady state, and the mode.
fn csv(system: &dyn HybridSystem, map: &CharacteristicMap) -> String {
    const LEADING: [&str; 6] = [
        "speed_ratio",
        "torque_ratio",
        "capacity_factor_rpm_per_sqrt_Nm",
        "efficiency",
        "input_torque",
        "output_torque",
    ];
    // A model output of the same name as a leading column (a converter model's own
    // `speed_ratio`, say) holds the same value there, so it is not repeated.
    let outputs: Vec<usize> = (0..system.output_names().len())
        .filter(|&i| !LEADING.contains(&system.output_names()[i].as_str()))
        .collect();
    let mut s = String::new();
    let names: Vec<&str> = outputs
        .iter()
        .map(|&i| system.output_names()[i].as_str())
        .collect();
    let _ = writeln!(s, "{},{},mode", LEADING.join(","), names.join(","));
    for p in &map.points {
        let _ = write!(
            s,
            "{:?},{:?},{:?},{:?},{:?},{:?}",
            p.speed_ratio,
            p.torque_ratio,
            p.capacity_factor,
            p.efficiency,
            p.input_torque,
            p.output_torque
        );
        for &i in &outputs {
            let _ = write!(s, ",{:?}", p.steady.outputs[i]);
        }
        let _ = writeln!(s, ",\"{}\"", system.modes()[p.steady.mode].name);
    }
    s
}

fn figures(
    dir: &std::path::Path,
    model: &str,
    map: &CharacteristicMap,
) -> anyhow::Result<Vec<PathBuf>> {
    let ratio: Vec<f64> = map.points.iter().map(|p| p.speed_ratio).collect();
    let column = |f: fn(&graphsim_core::sim::CharacteristicPoint) -> f64| -> Vec<f64> {
        map.points.iter().map(f).collect()
    };
    let curves: [(&str, &str, &str, Vec<f64>); 3] = [
        (
            "torque_ratio",
            "Torque ratio against speed ratio",
            "torque ratio -tau_out/tau_in [1]",
            column(|p| p.torque_ratio),
        ),
        (
            "capacity_factor",
            "Capacity factor against speed ratio",
            "capacity factor K [rpm/sqrt(N*m)]",
            column(|p| p.capacity_factor),
        ),
        (
            "efficiency",
            "Efficiency against speed ratio",
            "efficiency [1]",
            column(|p| p.efficiency),
        ),
    ];
    let mut written = Vec::new();
    for (name, title, label, values) in &curves {
        let path = dir.join(format!("{model}_characteristic_{name}.svg"));
        crate::plots::figure(
            &path,
            title,
            "speed ratio omega_out/omega_in [1]",
            label,
            &ratio,
            &[(*name, values)],
        )?;
        written.push(path);
    }
    Ok(written)
}
