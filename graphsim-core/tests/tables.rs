//! Scenario tables as the model file gives them: inline or from a CSV file beside the
//! model, read into the model's samples, and each kind of bad table with its diagnostic
//! at the scenario's inputs.

use graphsim_core::{Diagnostic, InputFunction, Interpolation, check, read_model_file};
use std::path::{Path, PathBuf};

fn fig2() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rotational_msd.toml");
    std::fs::read_to_string(path).expect("the shipped model")
}

const STEP: &str = "inputs = { F = { step = { before = 0, after = 1, at = 0.1 } } }";

/// A folder of its own holding `model.toml` (Fig. 2 with the step input replaced by
/// `inputs`) and the CSV files given.
fn folder(name: &str, inputs: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("graphsim-tables-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let text = fig2();
    assert!(text.contains(STEP));
    std::fs::write(dir.join("model.toml"), text.replacen(STEP, inputs, 1)).expect("written");
    for (file, content) in files {
        let path = dir.join(file);
        std::fs::create_dir_all(path.parent().expect("a folder")).expect("a folder");
        std::fs::write(path, content).expect("written");
    }
    dir
}

fn read(dir: &Path) -> (graphsim_core::Loaded, Vec<Diagnostic>) {
    let loaded = read_model_file(&dir.join("model.toml"));
    let (_, diagnostics) = loaded.checked();
    (loaded, diagnostics)
}

/// The one error of a model whose scenario input is `inputs`: its code, at the inputs'
/// line, with `words` in its message.
fn refused(name: &str, inputs: &str, files: &[(&str, &str)], code: &str, words: &str) {
    let dir = folder(name, inputs, files);
    let (loaded, diagnostics) = read(&dir);
    let errors: Vec<&Diagnostic> = diagnostics.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errors.len(), 1, "{name}: {diagnostics:#?}");
    let error = errors[0];
    assert_eq!(error.code, code, "{name}: {error}");
    assert!(
        error.message.contains(words),
        "{name}: `{words}` missing from {error}"
    );
    let line = fig2().lines().position(|l| l == STEP).map(|k| k + 1);
    assert_eq!(
        loaded.source.locate(error).map(|l| l.line),
        line,
        "{name}: {error}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_inline_table_and_a_csv_table_read_into_the_same_samples() {
    let inline = folder(
        "inline",
        "inputs = { F = { table = { t = [0, 0.1, 10], value = [0, 1, 1], interpolation = \"previous\" } } }",
        &[],
    );
    let csv = folder(
        "csv",
        "inputs = { F = { table = { file = \"data/torque.csv\", time = \"time\", value = \"F\", interpolation = \"previous\" } } }",
        &[(
            "data/torque.csv",
            "# the applied torque\ntime,F,other\n0,0,9\n0.1,1,9\n10,1,9\n",
        )],
    );
    let models: Vec<graphsim_core::Model> = [&inline, &csv]
        .iter()
        .map(|dir| {
            let (loaded, diagnostics) = read(dir);
            assert!(diagnostics.is_empty(), "{diagnostics:#?}");
            loaded.model.expect("read")
        })
        .collect();
    assert_eq!(models[0].scenarios, models[1].scenarios);
    let InputFunction::Table(table) = &models[1].scenarios[0].inputs[0].1 else {
        panic!("a table");
    };
    assert_eq!(
        (table.times.as_slice(), table.values.as_slice()),
        (&[0.0, 0.1, 10.0][..], &[0.0, 1.0, 1.0][..])
    );
    assert_eq!(table.interpolation, Interpolation::Previous);
    assert!(!table.hold);
    assert!(
        read(&csv)
            .0
            .files
            .iter()
            .any(|f| f.ends_with("data/torque.csv")),
        "the CSV is among the files read"
    );
    // Written back, the model keeps the samples inline and reads to the same model.
    let text = graphsim_core::write_model(&models[1]);
    let again = graphsim_core::parse_model(Path::new("again.toml"), &text);
    assert_eq!(
        again.model.as_ref().map(|m| &m.scenarios),
        Some(&models[1].scenarios)
    );
    assert!(check(&models[1]).is_ok());
    for dir in [inline, csv] {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn each_bad_table_gets_its_diagnostic_at_the_input() {
    let table = |body: &str| format!("inputs = {{ F = {{ table = {{ {body} }} }} }}");
    refused(
        "lengths",
        &table("t = [0, 1, 10], value = [0, 1]"),
        &[],
        "bad-table",
        "times and values of one length",
    );
    refused(
        "order",
        &table("t = [0, 2, 1, 10], value = [0, 1, 2, 3]"),
        &[],
        "bad-table",
        "times must increase strictly: sample 3 is at t = 1, after t = 2",
    );
    refused(
        "nan",
        &table("t = [0, 1, 10], value = [0, nan, 1]"),
        &[],
        "bad-table",
        "sample 2 is (1, NaN)",
    );
    refused(
        "short",
        &table("t = [0, 1, 5], value = [0, 1, 1]"),
        &[],
        "table-too-short",
        "covers t = 0 to 5, but the scenario runs from t = 0 to 10",
    );
    refused(
        "interpolation",
        &table("t = [0, 10], value = [0, 1], interpolation = \"cubic\""),
        &[],
        "bad-input-function",
        "`table.interpolation` is `cubic`",
    );
    refused(
        "key",
        &table("t = [0, 10], values = [0, 1]"),
        &[],
        "bad-input-function",
        "unknown key `values`",
    );
    let csv = |file: &str, value: &str| {
        table(&format!(
            "file = \"{file}\", time = \"t\", value = \"{value}\", extrapolation = \"hold\""
        ))
    };
    let good = ("torque.csv", "t,torque\n0,0\n1,1\n");
    refused(
        "missing file",
        &csv("nope.csv", "torque"),
        &[good],
        "bad-input-function",
        "cannot read table file",
    );
    refused(
        "missing column",
        &csv("torque.csv", "torqe"),
        &[good],
        "bad-input-function",
        "no column `torqe` (its columns: t, torque); did you mean `torque`?",
    );
    refused(
        "outside",
        &csv("../torque.csv", "torque"),
        &[good],
        "bad-input-function",
        "must be a path inside the model's folder",
    );
    refused(
        "absolute",
        &csv("/etc/passwd", "torque"),
        &[good],
        "bad-input-function",
        "must be a path inside the model's folder",
    );
    refused(
        "not a number",
        &csv("torque.csv", "torque"),
        &[("torque.csv", "t,torque\n0,0\n1,one\n")],
        "bad-input-function",
        "line 3: `one` in column `torque` is not a number",
    );
}
