//! A command that writes data to standard output writes the data alone: every such
//! command's stdout goes through a parser of its format, and whatever it says besides
//! (summaries, notes, progress) is on stderr.

mod common;

use common::run;

/// Runs `args`, which must succeed, and returns its stdout.
fn stdout_of(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 on stdout")
}

fn json(args: &[&str]) -> serde_json::Value {
    let text = stdout_of(args);
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{args:?}: not JSON alone ({e}):\n{text}"))
}

/// The fields of a CSV line, quotes respected (the summaries quote mode names and switch
/// lists, which hold commas).
fn fields(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            _ => out.last_mut().expect("one field").push(c),
        }
    }
    assert!(!quoted, "an unclosed quote in `{line}`");
    out
}

/// A CSV table: a header, then rows of as many fields; numeric columns parse as numbers.
fn csv(args: &[&str], numeric: &[&str]) -> Vec<Vec<String>> {
    let text = stdout_of(args);
    let mut lines = text.lines();
    let header = fields(
        lines
            .next()
            .unwrap_or_else(|| panic!("{args:?}: no header")),
    );
    let rows: Vec<Vec<String>> = lines.map(fields).collect();
    assert!(!rows.is_empty(), "{args:?}: no rows");
    for row in &rows {
        assert_eq!(row.len(), header.len(), "{args:?}: a row of {row:?}");
        for name in numeric {
            let k = header.iter().position(|h| h == name).expect("a column");
            row[k]
                .parse::<f64>()
                .unwrap_or_else(|_| panic!("{args:?}: `{}` in {name}", row[k]));
        }
    }
    rows
}

/// `graphsim linearize` of the Fig. 2 disk at rest, then `more`.
fn linearize_at_rest<'a>(more: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "linearize",
        "rotational_msd",
        "--state",
        "omega=0",
        "--state",
        "tau_k=0",
    ];
    args.extend_from_slice(more);
    args
}

#[test]
fn json_on_stdout_is_json_alone() {
    let report = json(&["check", "torque_converter", "--json"]);
    assert_eq!(report["valid"], true, "{report}");
    let equations = json(&["equations", "rotational_msd", "--format", "json"]);
    assert!(equations["modes"].is_array());
    let linear = json(&linearize_at_rest(&["--format", "json"]));
    assert_eq!(linear["states"], serde_json::json!(["omega", "tau_k"]));
}

#[test]
fn csv_on_stdout_is_csv_alone() {
    let entries = csv(&linearize_at_rest(&["--format", "csv"]), &["value"]);
    assert!(entries.iter().any(|e| e[0] == "A"));
    let runs = csv(
        &[
            "sweep",
            "rotational_msd",
            "--scenario",
            "step",
            "--param",
            "k=10:30:3",
            "--jobs",
            "1",
        ],
        &["k", "t_final"],
    );
    assert_eq!(runs.len(), 3);
    let dir = common::scratch("stdout-bode");
    let linear = dir.join("linear.json");
    let bode = [
        "--bode",
        "F:tau_k",
        "--freq",
        "1:10:3",
        "--out",
        linear.to_str().unwrap(),
    ];
    let response = csv(
        &linearize_at_rest(&bode),
        &["omega_rad_per_s", "magnitude_db"],
    );
    assert_eq!(response.len(), 3);
}

#[test]
fn drawings_and_model_files_on_stdout_are_those_alone() {
    let svg = stdout_of(&["draw", "rotational_msd"]);
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{svg}"
    );
    let dot = stdout_of(&["draw", "rotational_msd", "--dot"]);
    let graph: Vec<&str> = dot.lines().filter(|l| !l.starts_with("//")).collect();
    assert!(
        graph[0].starts_with("digraph") && graph[graph.len() - 1] == "}",
        "{dot}"
    );
    let family = stdout_of(&["family", "rc-ladder", "--stages", "3"]);
    let loaded = graphsim_core::parse_model(std::path::Path::new("ladder.toml"), &family);
    assert!(
        loaded.diagnostics.iter().all(|d| !d.is_error()) && loaded.model.is_some(),
        "{family}"
    );
}

/// Two data documents would share stdout: refused, with what to do instead.
#[test]
fn a_bode_response_and_a_linear_model_do_not_share_stdout() {
    let out = run(&linearize_at_rest(&[
        "--bode", "F:tau_k", "--freq", "1:10:3",
    ]));
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("give --out FILE for the linear model"),
        "{stderr}"
    );
}
