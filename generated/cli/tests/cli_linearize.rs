//! `graphsim linearize` end to end: the operating point in each of its forms, the JSON
//! and CSV forms, the Bode diagram, and the flags it refuses.

mod common;

use common::{run, scratch};
use serde_json::Value;

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn json_of(args: &[&str]) -> Value {
    // A folder per call: tests run in parallel, and two calls with as many arguments once
    // shared one, the first to finish deleting the other's output.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = scratch(&format!("linearize-json-{call}"));
    let file = dir.join("linear.json");
    let mut all = vec!["linearize"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", file.to_str().unwrap()]);
    let out = run(&all);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap()
}

fn matrix(value: &Value, name: &str) -> Vec<Vec<f64>> {
    serde_json::from_value(value[name].clone()).unwrap()
}

#[test]
fn explicit_states_give_the_disks_closed_form() {
    let linear = json_of(&["rotational_msd", "--state", "omega=0", "--state", "tau_k=0"]);
    // I = 0.5, k = 20, c = 0.8 (models/rotational_msd.toml).
    assert_eq!(matrix(&linear, "A"), [[-1.6, -2.0], [20.0, 0.0]]);
    assert_eq!(matrix(&linear, "B"), [[2.0], [0.0]]);
    // The spring's row is τ_k' = k ω: its entry of E is 1.
    assert_eq!(matrix(&linear, "E"), [[0.5, 0.0], [0.0, 1.0]]);
    let eigen = &linear["eigenvalues"][0];
    assert!((eigen["natural_frequency"].as_f64().unwrap() - 40f64.sqrt()).abs() < 1e-12);
    assert!((eigen["damping_ratio"].as_f64().unwrap() - 0.8 / (2.0 * 10f64.sqrt())).abs() < 1e-12);
    assert_eq!(linear["states"], serde_json::json!(["omega", "tau_k"]));
}

#[test]
fn a_point_of_a_run_and_a_steady_state_are_linearized_in_their_mode() {
    let at_run = json_of(&[
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--time",
        "12",
    ]);
    assert_eq!(at_run["mode"], "22=free,flow=forward");
    assert_eq!(at_run["t"], 12.0);
    assert_eq!(at_run["states"].as_array().unwrap().len(), 4);
    let input = &at_run["operating_point"]["inputs"];
    assert_eq!(
        (
            input["pump_torque"].as_f64(),
            input["turbine_torque"].as_f64()
        ),
        (Some(510.0), Some(-500.0))
    );
    let steady = json_of(&["torque_converter", "--steady", "0.5"]);
    assert_eq!(steady["mode"], "22=locked,flow=forward");
    let point = &steady["operating_point"]["outputs"];
    let ratio = point["omega_t"].as_f64().unwrap() / point["omega_p"].as_f64().unwrap();
    assert!((ratio - 0.5).abs() < 1e-12, "{ratio}");
    // Every eigenvalue of a steady converter decays.
    for e in steady["eigenvalues"].as_array().unwrap() {
        assert!(e["re"].as_f64().unwrap() < 0.0, "{e}");
    }
    let forced = json_of(&[
        "torque_converter",
        "--steady",
        "0.5",
        "--mode",
        "22=free,flow=forward",
    ]);
    assert_eq!(forced["mode"], "22=free,flow=forward");
    assert_eq!(forced["states"].as_array().unwrap().len(), 4);
}

#[test]
fn csv_lists_every_entry_by_name() {
    let dir = scratch("linearize-csv");
    let file = dir.join("linear.csv");
    let out = run(&[
        "linearize",
        "rlc_network",
        "--state",
        "u_C=0",
        "--state",
        "i_L=0",
        "--format",
        "csv",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with("matrix,row,column,value\n"));
    // L = 0.01 H: ∂i_L'/∂Vs = 1/L.
    assert!(text.lines().any(|l| l == "B,i_L,Vs,100.0"), "{text}");
}

#[test]
fn bode_writes_its_csv_and_diagrams() {
    let dir = scratch("linearize-bode");
    let out = run(&[
        "linearize",
        "rotational_msd",
        "--state",
        "omega=0",
        "--state",
        "tau_k=0",
        "--bode",
        "F:tau_k",
        "--freq",
        "0.1:1000:81",
        "--plot",
        dir.to_str().unwrap(),
        "--out",
        dir.join("linear.json").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("rotational_msd_bode_F_tau_k.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 81);
    let (i, k, c) = (0.5, 20.0, 0.8);
    for row in &rows {
        let w = row[0];
        // τ_k/F = k/(k − Iω² + icω).
        let (re, im) = (k - i * w * w, c * w);
        let magnitude = k / (re * re + im * im).sqrt();
        assert!((row[2] - magnitude).abs() <= 1e-10 * magnitude, "ω = {w}");
    }
    // The phase falls from 0 through −90° at resonance to −180°, unwrapped.
    assert!(rows[0][4].abs() < 1.0 && (rows[80][4] + 180.0).abs() < 1.0);
    for name in ["magnitude", "phase"] {
        let svg =
            std::fs::read_to_string(dir.join(format!("rotational_msd_bode_F_tau_k_{name}.svg")))
                .unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("Bode diagram"),
            "{name}"
        );
    }
}

#[test]
fn linearize_refuses_what_it_cannot_use() {
    for (args, wanted) in [
        (
            vec!["linearize", "rotational_msd"],
            "give the operating point",
        ),
        (
            vec!["linearize", "rotational_msd", "--state", "omega=0"],
            "no mode has exactly the states given",
        ),
        (
            vec!["linearize", "rotational_msd", "--state", "omega=x"],
            "must be NAME=VALUE",
        ),
        (
            vec![
                "linearize",
                "rotational_msd",
                "--state",
                "omega=0",
                "--state",
                "tau_k=0",
                "--input",
                "G=1",
            ],
            "no input `G`",
        ),
        (
            vec!["linearize", "rotational_msd", "--steady", "0.5"],
            "no [characteristic] table",
        ),
        (
            vec![
                "linearize",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--time",
                "30",
            ],
            "stops at t = 17.21",
        ),
        (
            vec![
                "linearize",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--time=-1",
            ],
            "must be after the scenario's start",
        ),
        (
            vec![
                "linearize",
                "torque_converter",
                "--steady",
                "0.5",
                "--mode",
                "nope",
            ],
            "no mode `nope`",
        ),
        (
            vec![
                "linearize",
                "rotational_msd",
                "--state",
                "omega=0",
                "--state",
                "tau_k=0",
                "--bode",
                "F:nope",
                "--freq",
                "1:10:3",
                "--out",
                "/dev/null",
            ],
            "no output `nope`",
        ),
        (
            vec![
                "linearize",
                "rotational_msd",
                "--state",
                "omega=0",
                "--state",
                "tau_k=0",
                "--bode",
                "F:tau_k",
                "--freq",
                "0:10:3",
                "--out",
                "/dev/null",
            ],
            "must be positive",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(wanted), "{args:?}: {}", stderr(&out));
    }
}
