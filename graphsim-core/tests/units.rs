//! Unit checking: each kind of dimensional error gets its diagnostic at the entry that
//! holds it, and every shipped model is clean.

use graphsim_core::check::{UNIT_CODES, strict_units};
use graphsim_core::{Diagnostic, Loaded, Severity, check, parse_model};
use std::path::Path;

/// A motor-driven disk whose shaft drives a pump through a transformer, the pump pushing
/// fluid round a loop with an inertance and a loss, every unit written out.
///
/// The transformer's law is across_b = n · across_a (pressure from angular velocity) and
/// through_a = −n · through_b (torque from flow): n is in Pa/(rad/s) = N·m/(m³/s) =
/// kg/(m·s), and both equations agree on it because each domain's across × through is a
/// power in W.
const BASE: &str = r#"
[model]
name = "small"

[[domain]]
name = "thermal"
through = { name = "heat flow", symbol = "qdot", unit = "W" }
across = { name = "temperature", symbol = "T", unit = "K" }

[parameters]
I = { value = 0.1, unit = "kg*m^2" }
b = { value = 0.01, unit = "N*m*s/rad" }
n = { value = 2, unit = "kg/(m*s)" }
L = { value = 1e5, unit = "kg/m^4" }
R = { value = 3e6, unit = "Pa*s^2/m^6" }
Cth = { value = 400, unit = "J/K" }
Gth = { value = 2, unit = "W/K" }

[inputs]
T = { unit = "N*m" }
heat = { unit = "W" }

[nodes]
g = { domain = "rotational", datum = true }
a = "rotational"
h1 = { domain = "hydraulic", datum = true }
h2 = "hydraulic"
h3 = "hydraulic"
ambient = { domain = "thermal", datum = true }
body = "thermal"

[[edge]]
id = "1"
type = "inertia"
from = "a"
to = "g"
value = "I"

[[edge]]
id = "2"
type = "damper"
from = "a"
to = "g"
value = "b"

[[edge]]
id = "3"
type = "torque_driver"
from = "g"
to = "a"
value = "T*(1 + 0.1*sin(omega_1*t))"

[[edge]]
id = "4"
type = "port"
from = "g"
to = "a"

[[edge]]
id = "5"
type = "port"
from = "h1"
to = "h2"

[[edge]]
id = "6"
type = "fluid_inertia"
from = "h2"
to = "h3"
value = "L"

[[edge]]
id = "7"
type = "loss"
from = "h3"
to = "h1"
value = "R*Q_6*abs(Q_6)"

[[edge]]
id = "8"
type = "across_storage"
from = "body"
to = "ambient"
value = "Cth"

[[edge]]
id = "9"
type = "damper"
from = "body"
to = "ambient"
value = "Gth"

[[edge]]
id = "10"
type = "through_driver"
from = "ambient"
to = "body"
value = "heat"

[[transducer]]
id = "pump"
type = "transformer"
edges = ["4", "5"]
value = "n"
domains = ["rotational", "hydraulic"]

[outputs]
power = { value = "T*omega_1", unit = "W" }
rpm = { value = "omega_1*30/3.141592653589793", unit = "rpm" }

[scenarios.run]
inputs = { T = { expr = "2*sin(t/0.5)" }, heat = 10 }
initial = { omega_1 = 0, Q_6 = 0, T_8 = 0 }
stop = { t_end = 1, when = "omega_1 >= 80" }
"#;

fn diagnostics(text: &str) -> (Loaded, Vec<Diagnostic>) {
    let loaded = parse_model(Path::new("small.toml"), text);
    let mut all = loaded.diagnostics.clone();
    if let Some(model) = &loaded.model {
        all.extend(check(model).diagnostics);
    }
    (loaded, all)
}

fn replace(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` not in BASE");
    BASE.replacen(from, to, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    text[..at].matches('\n').count() + 1
}

/// The one unit diagnostic of `text`: its code, a warning at `line` (and `column` when
/// given), whose rendered text has each of `words`.
fn expect(text: &str, code: &str, line: usize, column: Option<usize>, words: &[&str]) {
    let (loaded, all) = diagnostics(text);
    let units: Vec<&Diagnostic> = all
        .iter()
        .filter(|d| UNIT_CODES.contains(&d.code))
        .collect();
    assert_eq!(units.len(), 1, "{units:#?}");
    let found = units[0];
    assert_eq!(found.code, code, "{found:?}");
    assert_eq!(found.severity, Severity::Warning, "{found:?}");
    let location = loaded.source.locate(found).expect("a place in the file");
    let rendered =
        graphsim_core::diagnostic::render(std::slice::from_ref(found), Some(&loaded.source));
    assert_eq!(location.line, line, "{rendered}");
    if let Some(column) = column {
        assert_eq!(location.column, column, "{rendered}");
    }
    for w in words {
        assert!(rendered.contains(w), "`{w}` missing from:\n{rendered}");
    }
    assert!(
        all.iter().all(|d| !d.is_error()),
        "a unit finding is a warning only: {all:#?}"
    );
}

#[test]
fn a_model_with_consistent_units_is_clean() {
    let (_, all) = diagnostics(BASE);
    assert!(all.is_empty(), "{all:#?}");
}

#[test]
fn a_mass_given_as_a_rotational_inertia() {
    let text = replace(
        r#"I = { value = 0.1, unit = "kg*m^2" }"#,
        r#"I = { value = 0.1, unit = "kg" }"#,
    );
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, r#"value = "I""#),
        None,
        &[
            "edge 1's value `I` is in kg",
            "`inertia` in the rotational domain",
            "needs kg*m^2",
            "parameter `I` is in `kg`",
        ],
    );
}

#[test]
fn a_torque_where_a_pressure_belongs() {
    let text = replace(r#"value = "R*Q_6*abs(Q_6)""#, r#"value = "T""#);
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, r#"value = "T""#),
        None,
        &[
            "edge 7's value `T` is in kg*m^2/s^2",
            "`loss` in the hydraulic domain",
            "needs kg/(m*s^2)",
            "input `T` is in `N*m`",
        ],
    );
}

#[test]
fn a_transducer_ratio_inverted() {
    let text = replace(r#"unit = "kg/(m*s)""#, r#"unit = "m*s/kg""#);
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, r#"value = "n""#),
        None,
        &[
            "transducer `pump`'s value `n` is in m*s/kg",
            "rotational → hydraulic",
            "needs kg/(m*s)",
        ],
    );
}

#[test]
fn an_unknown_unit() {
    let text = replace(r#"unit = "N*m*s/rad""#, r#"unit = "N*m*s/furlong""#);
    expect(
        &text,
        "unknown-unit",
        line_of(&text, "b = {"),
        None,
        &[
            "parameter `b` has the unit `N*m*s/furlong`",
            "`furlong` is not a unit",
        ],
    );
}

#[test]
fn a_user_domain_with_an_unknown_unit() {
    let text = replace(r#"unit = "K" }"#, r#"unit = "kelvins" }"#);
    let (_, all) = diagnostics(&text);
    let found: Vec<&Diagnostic> = all.iter().filter(|d| d.code == "unknown-unit").collect();
    assert_eq!(found.len(), 1, "{all:#?}");
    assert!(
        found[0].message.contains("domain `thermal`'s across"),
        "{}",
        found[0]
    );
}

#[test]
fn unlike_terms_of_a_sum_are_found_at_the_term() {
    let text = replace(
        r#"value = "T*(1 + 0.1*sin(omega_1*t))""#,
        r#"value = "T*(1 + 0.1*sin(omega_1*t)) + b""#,
    );
    let line = line_of(&text, "value = \"T*(1");
    let column = text
        .lines()
        .nth(line - 1)
        .unwrap_or("")
        .find("b\"")
        .unwrap_or(0)
        + 1;
    expect(
        &text,
        "unit-mismatch",
        line,
        Some(column),
        &["a sum of kg*m^2/s^2 and kg*m^2/s"],
    );
}

#[test]
fn a_function_takes_a_pure_number() {
    let text = replace("sin(omega_1*t)", "sin(omega_1)");
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, "sin(omega_1)"),
        None,
        &["`sin` takes a pure number; this is in 1/s"],
    );
}

#[test]
fn an_output_scenario_input_and_stop_condition_are_checked() {
    let text = replace(
        r#"unit = "W" }
rpm"#,
        r#"unit = "N" }
rpm"#,
    );
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, "power = "),
        None,
        &[
            "output `power` `T*omega_1` is in kg*m^2/s^3",
            "declared unit `N`",
        ],
    );
    let text = replace(r#"expr = "2*sin(t/0.5)""#, r#"expr = "b*t""#);
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, "[scenarios.run]") + 1,
        None,
        &["scenario `run` input `T` `b*t` is in kg*m^2,"],
    );
    let text = replace("omega_1 >= 80", "omega_1 >= t");
    expect(
        &text,
        "unit-mismatch",
        line_of(&text, "stop = "),
        None,
        &["compares 1/s with s"],
    );
}

#[test]
fn strict_units_makes_the_findings_errors() {
    let text = replace(r#"unit = "kg*m^2""#, r#"unit = "kg""#);
    let (_, mut all) = diagnostics(&text);
    assert!(!all.iter().any(Diagnostic::is_error));
    strict_units(&mut all);
    let errors: Vec<&str> = all
        .iter()
        .filter(|d| d.is_error())
        .map(|d| d.code)
        .collect();
    assert_eq!(errors, ["unit-mismatch"]);
}

#[test]
fn every_shipped_model_is_clean() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("models/") {
        let path = entry.expect("an entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let loaded = graphsim_core::read_model_file(&path);
        let (_, diagnostics) = loaded.checked();
        assert!(
            diagnostics.is_empty(),
            "{}: {diagnostics:#?}",
            path.display()
        );
        checked += 1;
    }
    assert!(checked >= 4, "{checked} models");
}
