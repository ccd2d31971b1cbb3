//! `graphsim simulate` and `graphsim generate` end to end.

mod common;

use common::{run, scratch};
use std::path::Path;

#[test]
fn paper_forward_writes_the_csv_the_figures_and_a_summary() {
    let dir = scratch("forward");
    let csv = dir.join("paper-forward.csv");
    let figures = dir.join("figures");
    let out = run(&[
        "simulate",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        figures.to_str().unwrap(),
        "--repeat",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8(out.stdout).unwrap();
    assert!(summary.contains("(generated code)"), "{summary}");
    assert!(
        summary.contains("switch t = 7.8"),
        "the coupling point is reported: {summary}"
    );
    assert!(summary.contains("stop   t = 17.2"), "{summary}");
    assert!(summary.contains("ms per run"), "{summary}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for column in [
        "t",
        "omega_p",
        "omega_t",
        "omega_s",
        "Q",
        "tau_p",
        "tau_t",
        "tau_s",
        "speed_ratio",
        "efficiency",
        "mode",
    ] {
        assert!(header.contains(&column), "column {column} in {header:?}");
    }
    assert!(text.lines().count() > 100);
    for figure in [
        "torque_converter_fig4_speeds.svg",
        "torque_converter_fig5_efficiency.svg",
        "torque_converter_omega_p.svg",
    ] {
        let svg = std::fs::read_to_string(figures.join(figure))
            .unwrap_or_else(|e| panic!("{figure}: {e}"));
        assert!(
            svg.starts_with("<svg") && svg.contains("speed ratio") || svg.contains("t [s]"),
            "{figure}"
        );
    }
}

/// The figures a run is drawn in are the model's to say, not guessed from its outputs'
/// names: the converter without its `[figures]` gets no Fig. 4 or 5 though it has every
/// output they draw, and a figure of its own under the name it gives.
#[test]
fn the_model_says_which_figures_a_run_gets() {
    let dir = scratch("declared-figures");
    let shipped =
        std::fs::read_to_string(common::root().join("models/torque_converter.toml")).unwrap();
    let without = &shipped[..shipped.find("[figures.").expect("the shipped figures")];
    let own = "[figures.flow]\ntitle = \"flow against pump speed\"\nx = \"omega_p\"\n\
               x_label = \"omega_p [rad/s]\"\ny_label = \"Q [m^3/s]\"\n\
               curves = [{ output = \"Q\", label = \"loop flow\" }]\n";
    let model = dir.join("converter.toml");
    std::fs::write(&model, format!("{without}\n{own}")).unwrap();
    let figures = dir.join("figures");
    let out = run(&[
        "simulate",
        model.to_str().unwrap(),
        "--scenario",
        "paper-forward",
        "--plot",
        figures.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: Vec<String> = std::fs::read_dir(&figures)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !written
            .iter()
            .any(|f| f.contains("fig4") || f.contains("fig5")),
        "{written:?}"
    );
    let svg = std::fs::read_to_string(figures.join("torque_converter_flow.svg")).unwrap();
    assert!(
        svg.contains("flow against pump speed") && svg.contains("loop flow"),
        "the declared title and legend"
    );
}

/// The time column of a run's CSV.
fn csv_times(csv: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_fixed_output_step_puts_the_grid_in_the_csv() {
    let dir = scratch("grid");
    let csv = dir.join("grid.csv");
    let out = run(&[
        "simulate",
        "rlc_network",
        "--scenario",
        "switch-on",
        "--output-step",
        "0.01",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let times = csv_times(&csv);
    assert_eq!(times.len(), 21, "0, 0.01, ..., 0.2");
    assert!(
        times
            .iter()
            .enumerate()
            .all(|(k, t)| (t - 0.01 * k as f64).abs() < 1e-12)
    );
}

#[test]
fn the_interpreted_path_and_the_method_flags_work() {
    let out = run(&[
        "simulate",
        "rotational_msd",
        "--scenario",
        "step",
        "--interpreted",
        "--method",
        "rkf45",
        "--rtol",
        "1e-9",
        "--atol",
        "1e-12",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8(out.stdout).unwrap();
    assert!(summary.contains("(interpreted code)"), "{summary}");
    // The step response of I θ'' + c θ' + k θ = F from rest, F = 1 from t = 0.1 s:
    // θ = F/k (1 − e^(−ζ ω t') (cos ω_d t' + ζ/√(1−ζ²) sin ω_d t')), and tau_k = k θ.
    let (i, k, c, f) = (0.5f64, 20.0f64, 0.8f64, 1.0f64);
    let (w, zeta) = ((k / i).sqrt(), c / (2.0 * (k * i).sqrt()));
    let (wd, t) = (w * (1.0 - zeta * zeta).sqrt(), 10.0 - 0.1);
    let theta = f / k
        * (1.0
            - (-zeta * w * t).exp()
                * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
    let last = summary.lines().find(|l| l.contains("final")).unwrap();
    let tau_k: f64 = last
        .split("tau_k = ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (tau_k - k * theta).abs() < 1e-6,
        "{last}: want tau_k = {}",
        k * theta
    );
}

/// `GRAPHSIM_EXECUTION` picks how the interpreted path runs its tapes: the register
/// interpreter or machine code (compiled once a tape has run 5000 times, which these
/// three runs at a tight tolerance pass); the CSVs are the same bytes. Any other value is
/// refused before the derivation.
#[test]
fn the_execution_variable_picks_the_interpreter_or_compiled_code() {
    let dir = scratch("execution");
    let simulate = |execution: &str| {
        let csv = dir.join(format!("{execution}.csv"));
        let out = common::graphsim()
            .env("GRAPHSIM_EXECUTION", execution)
            .args([
                "simulate",
                "rotational_msd",
                "--scenario",
                "step",
                "--interpreted",
            ])
            .args([
                "--rtol", "1e-12", "--atol", "1e-14", "--repeat", "3", "--out",
            ])
            .arg(&csv)
            .output()
            .expect("graphsim runs");
        (out, csv)
    };
    let (interpreted, a) = simulate("interpreted");
    let (compiled, b) = simulate("compiled");
    for out in [&interpreted, &compiled] {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let summary = String::from_utf8_lossy(&compiled.stdout);
    let evaluations: u64 = summary
        .split(" rate evaluations")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of rate evaluations in {summary}"));
    assert!(evaluations * 3 > 5000, "{evaluations} per run");
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    let (refused, _) = simulate("jit");
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains(
            "GRAPHSIM_EXECUTION is \"jit\": it may be `compiled` (the default) or `interpreted`"
        ),
        "{stderr}"
    );
}

#[test]
fn bad_flags_and_scenarios_are_clear_errors() {
    for (args, wanted) in [
        (
            vec!["simulate", "torque_converter", "--scenario", "nope"],
            "has no scenario `nope`; its scenarios are: paper-forward, engine-braking",
        ),
        (
            vec![
                "simulate",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--rtol=-1",
            ],
            "--rtol -1 must be a positive number",
        ),
        (
            vec![
                "simulate",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--repeat",
                "0",
            ],
            "--repeat must be at least 1",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(wanted), "{args:?}: {stderr}");
    }
}

#[test]
fn generate_writes_the_same_source_as_the_build_script() {
    let dir = scratch("generate");
    let file = dir.join("torque_converter.rs");
    let out = run(&["generate", "torque_converter", "-o", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written = std::fs::read_to_string(&file).unwrap();
    let built = std::fs::read_to_string(
        Path::new(graphsim_generated::GENERATED_SOURCES).join("torque_converter.rs"),
    )
    .unwrap();
    assert!(
        written == built,
        "graphsim generate and the build script agree"
    );
}

#[test]
fn the_power_balance_check_reports_a_small_residual() {
    let out = run(&[
        "simulate",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--check-power",
        "--output-step",
        "1e-3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8(out.stdout).unwrap();
    let line = summary
        .lines()
        .find(|l| l.contains("power balance"))
        .expect("reported");
    let residual: f64 = line
        .split(" is ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(residual < 1e-5, "{line}");
}

#[test]
fn a_model_file_reads_its_table_from_a_csv_beside_it() {
    let dir = scratch("table");
    let model = std::fs::read_to_string(common::root().join("models/rotational_msd.toml"))
        .unwrap()
        .replacen(
            "inputs = { F = { step = { before = 0, after = 1, at = 0.1 } } }",
            "inputs = { F = { table = { file = \"logs/torque.csv\", time = \"time\", value = \"F\", interpolation = \"previous\", extrapolation = \"hold\" } } }",
            1,
        );
    std::fs::create_dir_all(dir.join("logs")).unwrap();
    let trace = "time,F\n0,0\n0.35,1\n1.25,-0.5\n2.5,0\n";
    std::fs::write(dir.join("logs/torque.csv"), trace).unwrap();
    std::fs::write(dir.join("disk.toml"), model).unwrap();
    let (path, csv) = (dir.join("disk.toml"), dir.join("run.csv"));
    let out = run(&[
        "simulate",
        path.to_str().unwrap(),
        "--scenario",
        "step",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let times = csv_times(&csv);
    for jump in [0.35, 1.25, 2.5] {
        assert!(times.contains(&jump), "no sample at the jump t = {jump}");
    }
    // The table's file is one the model was read from: no output may replace it.
    let table = dir.join("logs/torque.csv");
    let refused = run(&[
        "simulate",
        path.to_str().unwrap(),
        "--scenario",
        "step",
        "--out",
        table.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("which the model was read from"));
    assert_eq!(std::fs::read_to_string(&table).unwrap(), trace);
}

/// A component's parts are named with dots on the command line as everywhere: a
/// parameter and an initial state of an instance set, a misspelt one suggested.
#[test]
fn dotted_names_reach_an_instance() {
    let dir = scratch("dotted");
    let model = common::root().join("models/components/two_disks.toml");
    let csv = dir.join("run.csv");
    let out = run(&[
        "simulate",
        model.to_str().unwrap(),
        "--scenario",
        "spin-up",
        "--param",
        "second.I=1.2",
        "--initial",
        "first.omega=0.5",
        "--t-end",
        "1",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "first.omega").unwrap();
    let first_row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first_row[column].parse::<f64>().unwrap(), 0.5);
    let misspelt = run(&[
        "simulate",
        model.to_str().unwrap(),
        "--scenario",
        "spin-up",
        "--param",
        "second.II=1",
    ]);
    assert_eq!(misspelt.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&misspelt.stderr);
    assert!(stderr.contains("did you mean `second.I`"), "{stderr}");
}
