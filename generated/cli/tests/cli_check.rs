//! `graphsim check` end to end: the torque converter's JSON, and bad models.

use serde_json::Value;
mod common;

use common::{run, scratch};
use std::path::PathBuf;
use std::process::Command;

fn matrix(v: &Value) -> Vec<Vec<i64>> {
    v.as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_i64().expect("integer"))
                .collect()
        })
        .collect()
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_str().expect("string").to_owned())
        .collect()
}

#[test]
fn torque_converter_json_has_the_paper_tree_and_consistent_matrices() {
    let out = run(&["check", "models/torque_converter.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let tree = strings(&json["tree"]);
    assert_eq!(
        tree,
        [
            "5", "15", "23", "1", "2", "8", "9", "10", "11", "12", "18", "19", "20", "25", "26",
            "27", "28"
        ]
    );
    let edges = json["edges"].as_array().unwrap();
    assert_eq!(edges.len(), 29);
    let hydraulic_chords: Vec<String> = strings(&json["cotree"])
        .into_iter()
        .filter(|id| {
            edges
                .iter()
                .any(|e| e["id"] == id.as_str() && e["domain"] == "hydraulic")
        })
        .collect();
    assert_eq!(hydraulic_chords, ["29"]);
    for e in edges {
        for key in ["id", "type", "domain", "from", "to"] {
            assert!(e[key].is_string(), "edge field {key}: {e}");
        }
    }
    let q = matrix(&json["cutset_matrix"]);
    let b = matrix(&json["circuit_matrix"]);
    assert_eq!(q.len(), tree.len());
    assert_eq!(b.len(), json["cotree"].as_array().unwrap().len());
    // Q·Bᵀ = 0: every cutset meets every circuit in an even, sign-balanced way.
    for qr in &q {
        for br in &b {
            assert_eq!(qr.len(), 29);
            let dot: i64 = qr.iter().zip(br).map(|(x, y)| x * y).sum();
            assert_eq!(dot, 0);
        }
    }
    // Kirchhoff against the incidence matrix: node potentials give across variables
    // that satisfy every circuit row.
    let nodes: Vec<String> = json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap().to_owned())
        .collect();
    let potential =
        |name: &str| (nodes.iter().position(|n| n == name).unwrap() as i64 + 1) * 7 % 23;
    let across: Vec<i64> = edges
        .iter()
        .map(|e| potential(e["from"].as_str().unwrap()) - potential(e["to"].as_str().unwrap()))
        .collect();
    for br in &b {
        assert_eq!(br.iter().zip(&across).map(|(x, y)| x * y).sum::<i64>(), 0);
    }
    let states: Vec<&str> = json["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["omega_p", "omega_t", "omega_s", "Q"]);
    assert_eq!(json["modes"].as_array().unwrap().len(), 4);
}

#[test]
fn builtin_names_work_from_anywhere() {
    let out = Command::new(env!("CARGO_BIN_EXE_graphsim"))
        .args(["check", "rotational_msd"])
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("tree (normal tree, chosen automatically), 1 branches: I3"),
        "{text}"
    );
}

fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    text[..at].matches('\n').count() + 1
}

/// Writes a model into a scratch directory, which lives as long as the guard returned.
fn write_temp(name: &str, text: &str) -> (common::Scratch, PathBuf) {
    let dir = scratch(&format!("check-{name}"));
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

const GOOD: &str = "[model]\nname = \"m\"\n[parameters]\nR = { value = 1 }\nC = { value = 1 }\n\
[nodes]\ng = { domain = \"electrical\", datum = true }\na = \"electrical\"\n\
[[edge]]\nid = \"1\"\ntype = \"resistor\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"R\"\n\
[[edge]]\nid = \"2\"\ntype = \"capacitor\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"C\"\n";

/// Runs `check` on a bad model and returns stderr, asserting a clean failure.
fn rejected(name: &str, text: &str) -> (String, PathBuf) {
    let (_dir, path) = write_temp(name, text);
    let out = run(&["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "bad input exits with 2");
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "nothing on stdout for an invalid model"
    );
    (stderr, path)
}

#[test]
fn bad_models_get_a_clear_error_naming_the_place() {
    // (file, text, what the message says, where it points: the text the line starts with)
    let cases: &[(&str, String, &str, &str)] = &[
        (
            "syntax.toml",
            GOOD.replace("[[edge]]\nid = \"2\"", "[[edge\nid = \"2\""),
            "error[toml]",
            "[[edge\nid",
        ),
        (
            "node.toml",
            GOOD.replace("to = \"g\"\nvalue = \"C\"", "to = \"q\"\nvalue = \"C\""),
            "edge 2 ends at node `q`",
            "to = \"q\"",
        ),
        (
            "duplicate.toml",
            GOOD.replace("id = \"2\"", "id = \"1\""),
            "edge id `1` is used twice",
            "id = \"1\"\ntype = \"capacitor\"",
        ),
        (
            "loop.toml",
            format!(
                "{GOOD}[[edge]]\nid = \"3\"\ntype = \"voltage_source\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"1\"\n\
                 [[edge]]\nid = \"4\"\ntype = \"voltage_source\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"2\"\n"
            ),
            "across drivers 3, 4 form a loop",
            "[[edge]]\nid = \"4\"",
        ),
        (
            "parameter.toml",
            GOOD.replace("value = \"R\"", "value = \"R*Rx\""),
            "uses `Rx`",
            "value = \"R*Rx\"",
        ),
    ];
    for (name, text, message, needle) in cases {
        let line = line_of(text, needle);
        let (stderr, path) = rejected(name, text);
        assert!(stderr.contains(message), "{name}: {stderr}");
        let place = format!("{}:{line}:", path.display());
        assert!(
            stderr.contains(&place),
            "{name}: `{place}` missing from\n{stderr}"
        );
    }
}

#[test]
fn missing_file_is_a_clear_error() {
    let out = run(&["check", "no/such/model.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("cannot read no/such/model.toml"),
        "{stderr}"
    );
    assert!(
        stderr.contains("built-in model: torque_converter"),
        "{stderr}"
    );
}

#[test]
fn json_for_an_invalid_model_lists_the_diagnostics() {
    let (_dir, path) = write_temp(
        "invalid.toml",
        &GOOD.replace("type = \"resistor\"", "type = \"resistr\""),
    );
    let out = run(&["check", path.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["valid"], false);
    let d = &json["diagnostics"][0];
    assert_eq!(d["code"], "unknown-edge-type");
    assert_eq!(
        d["line"],
        line_of(
            &std::fs::read_to_string(&path).unwrap(),
            "type = \"resistr\""
        ) as u64
    );
    assert_eq!(d["edges"][0], "1");
}

#[test]
fn strict_units_turns_a_dimension_mismatch_into_an_error() {
    let text = std::fs::read_to_string(common::root().join("models/rotational_msd.toml"))
        .expect("the shipped model")
        .replacen(r#"unit = "kg*m^2""#, r#"unit = "kg""#, 1);
    let dir = scratch("strict-units");
    let path = dir.join("disk.toml");
    std::fs::write(&path, &text).expect("written");
    let path = path.to_str().expect("a UTF-8 path");
    let lenient = run(&["check", path]);
    let stderr = String::from_utf8_lossy(&lenient.stderr);
    assert!(lenient.status.success(), "{stderr}");
    assert!(stderr.contains("warning[unit-mismatch]"), "{stderr}");
    let strict = run(&["check", "--strict-units", path]);
    let stderr = String::from_utf8_lossy(&strict.stderr);
    assert_eq!(strict.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("error[unit-mismatch]"), "{stderr}");
    let line = text
        .lines()
        .position(|l| l == r#"value = "I""#)
        .map(|i| i + 1);
    assert!(
        stderr.contains(&format!("disk.toml:{}:", line.unwrap_or(0))),
        "{stderr}"
    );
    // A command that runs the model refuses it too, before anything is derived.
    let simulate = run(&["simulate", path, "--strict-units", "--scenario", "step"]);
    assert_eq!(simulate.status.code(), Some(2));
}

#[test]
fn every_shipped_model_passes_strict_units() {
    for name in [
        "torque_converter",
        "driveline",
        "rotational_msd",
        "rlc_network",
    ] {
        let out = run(&["check", name, "--strict-units"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {stderr}");
        assert!(!stderr.contains("warning"), "{name}: {stderr}");
    }
}

/// The edge table's columns are as wide as their longest entry: with an array's
/// `stage[10].R` and `stage[9].right->stage[10].right` every column still starts where its
/// heading does.
#[test]
fn the_edge_table_aligns_long_instance_names() {
    let model = common::root().join("models/components/stiff_rc_ladder.toml");
    let out = run(&["check", model.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut table = text
        .lines()
        .skip_while(|l| !l.starts_with("edges:"))
        .skip(1);
    let header = table.next().unwrap();
    let starts: Vec<usize> = ["type", "domain", "from->to", "tree"]
        .iter()
        .map(|h| header.find(h).unwrap())
        .collect();
    let rows: Vec<&str> = table.take_while(|l| !l.is_empty()).collect();
    assert_eq!(rows.len(), 25);
    for row in rows {
        for &at in &starts {
            assert!(
                row.as_bytes()[at - 1] == b' ' && row.as_bytes()[at] != b' ',
                "a column of `{row}` does not start at {at}"
            );
        }
    }
}
