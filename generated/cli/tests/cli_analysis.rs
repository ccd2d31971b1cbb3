//! `graphsim characteristic`, `graphsim sensitivity` and `graphsim sweep` end to end.

mod common;

use common::{run, scratch};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn characteristic_writes_a_table_a_converter_block_reads() {
    let dir = scratch("characteristic");
    let csv = dir.join("map.csv");
    let out = run(&[
        "characteristic",
        "torque_converter",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = String::from_utf8(out.stdout).unwrap();
    assert!(summary.contains("coupling point"), "{summary}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..3],
        &[
            "speed_ratio",
            "torque_ratio",
            "capacity_factor_rpm_per_sqrt_Nm"
        ]
    );
    let unique: std::collections::HashSet<&&str> = header.iter().collect();
    assert_eq!(unique.len(), header.len(), "no column twice: {header:?}");
    let stall: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .take(6)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(stall[0], 0.0);
    assert!(
        (stall[4] - 145.6).abs() < 0.15,
        "stall pump torque {}",
        stall[4]
    );
    assert!(
        (stall[5] + 500.0).abs() < 0.5,
        "stall turbine torque {}",
        stall[5]
    );
    // Speed ratios rise down the table, as a lookup table needs.
    let ratios: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(ratios.windows(2).all(|w| w[1] > w[0]) && ratios.len() > 50);
    for name in ["torque_ratio", "capacity_factor", "efficiency"] {
        let svg = dir.join(format!("torque_converter_characteristic_{name}.svg"));
        assert!(std::fs::read_to_string(svg).unwrap().contains("<svg"));
    }
}

#[test]
fn characteristic_rejects_what_it_cannot_use() {
    let out = run(&["characteristic", "torque_converter", "--ratios", "0:1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("FROM:TO:STEPS"), "{}", stderr(&out));
    let out = run(&["characteristic", "torque_converter", "--speed=-3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--speed"), "{}", stderr(&out));
    let out = run(&["characteristic", "rotational_msd"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("[characteristic]"),
        "{}",
        stderr(&out)
    );
    // A characteristic naming what the model does not have, with its line.
    let dir = scratch("characteristic-bad");
    let path = dir.join("tc.toml");
    let source = std::fs::read_to_string(common::root().join("models/torque_converter.toml"))
        .unwrap()
        .replace("torque = \"turbine_torque\"", "torque = \"turbine_torq\"");
    std::fs::write(&path, source).unwrap();
    let out = run(&["characteristic", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let message = stderr(&out);
    assert!(
        message.contains("turbine_torq") && message.contains("did you mean `turbine_torque`"),
        "{message}"
    );
    assert!(message.contains("tc.toml:"), "{message}");
}

#[test]
fn sensitivity_writes_every_state_over_every_parameter() {
    let dir = scratch("sensitivity");
    let csv = dir.join("sens.csv");
    let out = run(&[
        "sensitivity",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--params",
        "Rp,alpha_s,It",
        "--output-step",
        "0.1",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for p in ["Rp", "alpha_s", "It"] {
        for s in ["omega_p", "omega_t", "omega_s", "Q"] {
            let name = format!("d({s})/d({p})");
            assert!(header.contains(&name.as_str()), "{name} in {header:?}");
        }
        assert!(
            dir.join(format!("torque_converter_sensitivity_{p}.svg"))
                .exists()
        );
    }
    // The grid runs to the stop at t = 17.21 s.
    assert!(text.lines().count() > 170);
}

#[test]
fn sensitivity_names_an_unknown_parameter() {
    let out = run(&[
        "sensitivity",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--params",
        "Rp,R_p",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no parameter `R_p`"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_sweep_of_a_thousand_paper_forward_runs_uses_both_threads() {
    let dir = scratch("sweep");
    let summary = dir.join("sweep.csv");
    let out = run(&[
        "sweep",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--param",
        "Rp=0.11:0.12:40",
        "--param",
        "It=0.8:1.0:25",
        "--report",
        "omega_p,omega_t,speed_ratio",
        "--jobs",
        "2",
        "--out",
        summary.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let message = stderr(&out);
    assert!(
        message.contains("1000 runs (0 failed)") && message.contains("spread over 2 threads"),
        "{message}"
    );
    let text = std::fs::read_to_string(&summary).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 1001);
    assert!(rows[0].starts_with("run,Rp,It,status,t_final"));
    // Rows run with It fastest. At the same turbine inertia, a larger pump absorbs the
    // engine's torque at a lower speed, so the final pump speed falls as Rp grows.
    let final_omega_p = |row: &str| -> f64 {
        let fields: Vec<&str> = row.split(',').collect();
        fields[fields.len() - 3].parse().unwrap()
    };
    assert!(rows[1..].iter().all(|r| r.contains(",ok,")));
    assert!(rows[976].starts_with("976,0.12,0.8,"), "{}", rows[976]);
    assert!(final_omega_p(rows[1]) > final_omega_p(rows[976]));
}

/// A sweep asked for its trajectories writes every step of each run; one not asked runs
/// without them and gives the same summary to the byte.
#[test]
fn a_sweep_writes_trajectories_when_asked() {
    let dir = scratch("sweep-trajectories");
    let sweep = [
        "sweep",
        "rotational_msd",
        "--scenario",
        "step",
        "--param",
        "c=0.2:1.0:3",
    ];
    let with = run(&[&sweep[..], &["--trajectories", dir.to_str().unwrap()]].concat());
    assert!(with.status.success(), "{}", stderr(&with));
    for k in 1..=3 {
        let written = std::fs::read_to_string(dir.join(format!("run_{k:05}.csv"))).unwrap();
        assert!(written.lines().count() > 20, "{written}");
    }
    let summary = String::from_utf8(with.stdout).unwrap();
    assert_eq!(summary.lines().count(), 4, "{summary}");
    let without = run(&sweep);
    assert!(without.status.success(), "{}", stderr(&without));
    assert_eq!(String::from_utf8(without.stdout).unwrap(), summary);
}

#[test]
fn a_sweep_rejects_bad_parameters() {
    for (param, expected) in [
        ("Rpp=0.1:0.2:3", "no parameter `Rpp`"),
        ("Rp=0.1:0.2", "FROM:TO:STEPS"),
        ("Rp", "NAME=FROM:TO:STEPS"),
    ] {
        let out = run(&[
            "sweep",
            "torque_converter",
            "--scenario",
            "paper-forward",
            "--param",
            param,
        ]);
        assert_eq!(out.status.code(), Some(2), "{param}");
        assert!(stderr(&out).contains(expected), "{param}: {}", stderr(&out));
    }
}

#[test]
fn the_driveline_launch_runs_from_the_readme_command() {
    let dir = scratch("driveline");
    let out = run(&[
        "simulate",
        "driveline",
        "--scenario",
        "launch",
        "--check-power",
        "--output-step",
        "0.05",
        "--out",
        dir.join("launch.csv").to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).is_empty(), "no warnings: {}", stderr(&out));
    let summary = String::from_utf8(out.stdout).unwrap();
    assert!(summary.contains("(generated code)"), "{summary}");
    assert!(
        summary.contains("22=locked,flow=forward -> 22=free,flow=forward"),
        "{summary}"
    );
    assert!(summary.contains("speed_kmh = 80.000000"), "{summary}");
    let residual: f64 = summary
        .split("largest |E(t) - E(0) - integral of (P_in - P_lost)| is ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .expect("a power balance");
    assert!(residual < 1e-4, "power balance residual {residual}");
    for name in ["speed_kmh", "engine_rpm"] {
        assert!(dir.join(format!("driveline_{name}.svg")).exists());
    }
}

#[test]
fn family_writes_a_model_file_that_checks() {
    let dir = scratch("family");
    let path = dir.join("rc.toml");
    let out = run(&[
        "family",
        "rc-ladder",
        "--stages",
        "25",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = run(&["check", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = String::from_utf8(out.stdout).unwrap();
    assert!(
        summary.contains("states the tree implies (25)"),
        "{summary}"
    );
    // Past a dozen states M is shown entry by entry: one capacitance per node, nothing else.
    let out = run(&["equations", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("mass matrix M, its 25 entries that are not zero:"),
        "{text}"
    );
    for k in [1, 13, 25] {
        assert!(text.contains(&format!("M[u_C{k}, u_C{k}] = C\n")), "{text}");
    }
    let out = run(&["equations", path.to_str().unwrap(), "--format", "json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mode = &json["modes"][0];
    let entries = mode["mass_matrix"]["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 25);
    assert!(
        entries
            .iter()
            .all(|e| e["row"] == e["column"] && e["expression"] == "C")
    );
    assert_eq!(mode["constant_mass"], true);
    let out = run(&["family", "rc-ladder", "--stages", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("rc-ladder, msd-chain, rotational-chain"));
}

/// The analyses of a model of components, every name dotted: the exact sensitivity of
/// the second disk's final speed to the first disk's inertia is the slope a sweep over
/// that inertia measures (to 1e-6, where the central difference alone is off by 1e-4), and the second disk's own load drives it, at high frequency,
/// as a bare inertia does, |H| → 1/(I ω).
#[test]
fn the_analyses_take_dotted_names() {
    let dir = scratch("dotted-analyses");
    let model = common::root().join("models/components/two_disks.toml");
    let model = model.to_str().unwrap();
    let at = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let (sens, sweep, bode) = (
        dir.join("sens.csv"),
        dir.join("sweep.csv"),
        dir.join("bode"),
    );
    let (sens, sweep, bode) = (at(&sens), at(&sweep), at(&bode));
    let analyses: [&[&str]; 3] = [
        &[
            "sensitivity",
            model,
            "--params",
            "first.I,second.c",
            "--out",
            &sens,
        ],
        &[
            "sweep",
            model,
            "--param",
            "first.I=0.399:0.401:5",
            "--report",
            "second.omega",
            "--out",
            &sweep,
        ],
        &[
            "linearize",
            model,
            "--time",
            "3",
            "--param",
            "second.I=1.2",
            "--bode",
            "second.tau:second.omega",
            "--freq",
            "100:1000:2",
            "--plot",
            &bode,
        ],
    ];
    for analysis in analyses {
        let mut args = analysis.to_vec();
        args.extend(["--scenario", "spin-up", "--input", "second.tau=0.2"]);
        let out = run(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let last_row = |text: &str, column: &str| -> f64 {
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let k = header.iter().position(|h| *h == column).unwrap();
        let row = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap();
        row.split(',').nth(k).unwrap().parse().unwrap()
    };
    let exact = last_row(
        &std::fs::read_to_string(&sens).unwrap(),
        "d(second.omega)/d(first.I)",
    );
    let swept = std::fs::read_to_string(&sweep).unwrap();
    let finals: Vec<f64> = (swept.lines().skip(1))
        .map(|l| l.split(',').next_back().unwrap().parse().unwrap())
        .collect();
    // Central differences over 2h and h, Richardson-extrapolated: their h² errors cancel.
    let (wide, narrow) = (
        (finals[4] - finals[0]) / 0.002,
        (finals[3] - finals[1]) / 0.001,
    );
    let slope = (4.0 * narrow - wide) / 3.0;
    assert!(
        (exact - slope).abs() <= 1e-6 * exact.abs(),
        "sensitivity {exact} against the sweep's slope {slope}"
    );
    let response = std::fs::read_to_string(
        dir.join("bode")
            .join("two_disks_bode_second.tau_second.omega.csv"),
    )
    .unwrap();
    let magnitude = last_row(&response, "magnitude");
    let inertia = 1.0 / (1.2 * 1000.0);
    assert!(
        (magnitude - inertia).abs() <= 1e-3 * inertia,
        "|H(1000 rad/s)| = {magnitude} against 1/(I ω) = {inertia}"
    );
}
