//! `graphsim equations` end to end, including two processes deriving at once.

use serde_json::Value;
mod common;

use common::{graphsim, run};
use std::path::Path;
use std::process::Stdio;

#[test]
fn torque_converter_json_has_four_modes_in_the_documented_form() {
    let out = run(&[
        "equations",
        "models/torque_converter.toml",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON object, no banner");
    assert_eq!(json["parameters"]["rho"], 840.0);
    assert!(
        (json["parameters"]["alpha_t"].as_f64().unwrap() - (-58f64).to_radians()).abs() < 1e-15,
        "SI values"
    );
    let inputs = json["inputs"].as_array().unwrap();
    assert_eq!(inputs.len(), 2);
    assert_eq!(
        (inputs[0]["name"].as_str(), inputs[0]["edge"].as_str()),
        (Some("pump_torque"), Some("4"))
    );
    assert_eq!(
        (inputs[1]["name"].as_str(), inputs[1]["edge"].as_str()),
        (Some("turbine_torque"), Some("14"))
    );
    let modes = json["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    let mut seen = Vec::new();
    for m in modes {
        let clutch = m["elements"]["22"].as_str().unwrap();
        let flow = m["elements"]["flow"].as_str().unwrap();
        seen.push(format!("{clutch}/{flow}"));
        let states: Vec<(&str, &str, &str)> = m["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["name"].as_str().unwrap(),
                    s["edge"].as_str().unwrap(),
                    s["variable"].as_str().unwrap(),
                )
            })
            .collect();
        let expected: Vec<(&str, &str, &str)> = if clutch == "free" {
            vec![
                ("omega_p", "5", "across"),
                ("omega_t", "15", "across"),
                ("omega_s", "23", "across"),
                ("Q", "29", "through"),
            ]
        } else {
            vec![
                ("omega_p", "5", "across"),
                ("omega_t", "15", "across"),
                ("Q", "29", "through"),
            ]
        };
        assert_eq!(states, expected);
        let n = expected.len();
        let mass = &m["mass_matrix"];
        assert_eq!(
            (mass["rows"].as_u64(), mass["columns"].as_u64()),
            (Some(n as u64), Some(n as u64))
        );
        let entries = mass["entries"].as_array().unwrap();
        // Every diagonal entry is there (M is positive definite), each with an expression.
        for i in 0..n as u64 {
            assert!(entries.iter().any(|e| e["row"].as_u64() == Some(i)
                && e["column"].as_u64() == Some(i)
                && e["expression"].is_string()));
        }
        assert_eq!(m["rhs"].as_array().unwrap().len(), n);
        for name in [
            "omega_p",
            "omega_t",
            "omega_s",
            "Q",
            "tau_p",
            "tau_t",
            "tau_s",
            "speed_ratio",
            "efficiency",
        ] {
            assert!(
                m["outputs"][name].is_string(),
                "output {name} in {}",
                m["name"]
            );
        }
        let guards = m["guards"].as_array().unwrap();
        assert_eq!(guards.len(), 2, "the clutch and the flow direction");
        for g in guards {
            assert!(g["expression"].is_string() && g["to"].is_string());
            assert!(g["direction"] == "rising" || g["direction"] == "falling");
        }
        // Plain infix text only: no internal symbol names, no unicode.
        let text = m.to_string();
        assert!(!text.contains("gs_") && text.is_ascii(), "{text}");
    }
    seen.sort();
    assert_eq!(
        seen,
        [
            "free/backward",
            "free/forward",
            "locked/backward",
            "locked/forward"
        ]
    );
}

#[test]
fn two_processes_deriving_at_once_both_succeed() {
    let spawn = || {
        graphsim()
            .args(["equations", "torque_converter", "--format", "json"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts")
    };
    // Drain both at once: the process holding the lock cannot finish while its stdout
    // pipe is full, and the other waits for the lock.
    let (a, b) = (spawn(), spawn());
    let b = std::thread::spawn(move || b.wait_with_output().unwrap());
    let a = a.wait_with_output().unwrap();
    let b = b.join().unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    assert_eq!(a.stdout, b.stdout, "both derive the same equations");
}

#[test]
fn one_mode_by_its_element_modes_in_text_and_latex() {
    let out = run(&["equations", "torque_converter", "--mode", "free,forward"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("mode 22=free,flow=forward"), "{text}");
    assert!(
        text.contains("[ rho*Sp | rho*St | rho*Ss | rho*L/A ]"),
        "{text}"
    );
    let out = run(&[
        "equations",
        "torque_converter",
        "--mode",
        "22=locked,flow=backward",
        "--format",
        "latex",
    ]);
    assert!(out.status.success());
    let latex = String::from_utf8(out.stdout).unwrap();
    assert!(
        latex.contains("\\begin{bmatrix}") && latex.contains("\\rho"),
        "{latex}"
    );
    let out = run(&["equations", "torque_converter", "--mode", "nonsense"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("22=free,flow=forward"));
}

/// In LaTeX an instance's name is set upright before its part, the state's dot on the
/// part: every dot of a dotted name follows a `\mathrm{..}`, none is left to read as
/// `f·i·r·s·t`, in the matrices and in the vector of rates alike.
#[test]
fn dotted_names_in_latex_are_the_instance_then_the_part() {
    let model = common::root().join("models/components/two_disks.toml");
    let out = run(&["equations", model.to_str().unwrap(), "--format", "latex"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let latex = String::from_utf8(out.stdout).unwrap();
    for wanted in [
        "\\mathrm{first}.\\dot{\\omega}",
        "\\mathrm{second}.\\tau",
        "\\mathrm{second}.I",
    ] {
        assert!(latex.contains(wanted), "{wanted} in {latex}");
    }
    for (k, _) in latex.match_indices('.') {
        assert!(latex[..k].ends_with('}'), "a bare dot at {k}: {latex}");
    }
}

#[test]
fn a_malformed_or_unknown_expression_names_the_edge_and_the_text() {
    let dir = common::scratch("equations");
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/rotational_msd.toml"),
    )
    .unwrap();
    for (name, from, to, wanted) in [
        (
            "syntax.toml",
            "value = \"k\"",
            "value = \"k*(1 +\"",
            "edge k1 value: `k*(1 +`",
        ),
        (
            "unknown.toml",
            "value = \"c\"",
            "value = \"c*zeta\"",
            "edge c4 value: `c*zeta` uses `zeta`",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, good.replacen(from, to, 1)).unwrap();
        let out = run(&["equations", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(wanted), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{}:", path.display())),
            "{name}: names the file: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}
