//! Each diagnostic the validator gives, on a small bad model, with the place it names.

use graphsim_core::{Diagnostic, Loaded, check, parse_model};
use std::path::Path;

/// A valid two-domain model: a motor-driven disk whose shaft drives a pump through a
/// transformer, the pump pushing fluid round a loop with an inertance and a resistance.
const BASE: &str = r#"
[model]
name = "small"

[parameters]
I = { value = 0.1, unit = "kg*m^2" }
b = { value = 0.01 }
n = { value = 2 }
L = { value = 1e5 }
R = { value = 3e6 }

[inputs]
T = { unit = "N*m" }

[nodes]
g = { domain = "rotational", datum = true }
a = "rotational"
h1 = { domain = "hydraulic", datum = true }
h2 = "hydraulic"
h3 = "hydraulic"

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
value = "T"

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
type = "hydraulic_resistance"
from = "h3"
to = "h1"
value = "R"

[[transducer]]
id = "pump"
type = "transformer"
edges = ["4", "5"]
value = "n"
domains = ["rotational", "hydraulic"]

[scenarios.run]
inputs = { T = 1 }
initial = { omega_1 = 0, Q_6 = 0 }
stop = { t_end = 1 }
"#;

fn load(text: &str) -> Loaded {
    parse_model(Path::new("small.toml"), text)
}

/// All diagnostics of a model text: reading and checking.
fn diagnostics(text: &str) -> (Loaded, Vec<Diagnostic>) {
    let loaded = load(text);
    let mut all = loaded.diagnostics.clone();
    if let Some(model) = &loaded.model {
        all.extend(check(model).diagnostics);
    }
    (loaded, all)
}

/// Asserts that `text` gets an error `code` naming `edges`, placed at `line`, whose
/// rendered form mentions each of `words`.
fn expect(text: &str, code: &str, edges: &[&str], line: Option<usize>, words: &[&str]) {
    let (loaded, all) = diagnostics(text);
    let found = all
        .iter()
        .find(|d| d.code == code)
        .unwrap_or_else(|| panic!("no `{code}` among {all:#?}"));
    assert!(found.is_error(), "{found:?}");
    let mut named = found.edges.clone();
    named.sort();
    let mut wanted: Vec<String> = edges.iter().map(|s| (*s).to_owned()).collect();
    wanted.sort();
    assert_eq!(named, wanted, "edges named by {code}");
    let rendered =
        graphsim_core::diagnostic::render(std::slice::from_ref(found), Some(&loaded.source));
    if let Some(line) = line {
        assert_eq!(
            loaded.source.locate(found).map(|l| l.line),
            Some(line),
            "{rendered}"
        );
        assert!(
            rendered.contains(&format!("small.toml:{line}:")),
            "{rendered}"
        );
    }
    for w in words {
        assert!(rendered.contains(w), "`{w}` missing from:\n{rendered}");
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    text[..at].matches('\n').count() + 1
}

fn replace(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` not in BASE");
    BASE.replacen(from, to, 1)
}

#[test]
fn the_base_model_is_valid() {
    let (_, all) = diagnostics(BASE);
    assert!(all.is_empty(), "{all:#?}");
}

#[test]
fn toml_syntax_error_names_line_and_column() {
    let text = replace("[[transducer]]", "[[transducer]");
    expect(
        &text,
        "toml",
        &[],
        Some(line_of(&text, "[[transducer]")),
        &["small.toml"],
    );
}

#[test]
fn wrong_type_of_a_field() {
    let text = replace("I = { value = 0.1", "I = { value = \"big\"");
    expect(
        &text,
        "toml",
        &[],
        Some(line_of(&text, "\"big\"")),
        &["expected f64"],
    );
}

#[test]
fn misspelt_key_is_not_ignored() {
    let text = replace("value = \"b\"", "vaule = \"b\"");
    expect(
        &text,
        "toml",
        &[],
        Some(line_of(&text, "vaule")),
        &["vaule"],
    );
}

#[test]
fn empty_file() {
    expect("  \n", "empty-file", &[], None, &["empty"]);
}

#[test]
fn unknown_node() {
    let text = replace("from = \"h3\"\nto = \"h1\"", "from = \"h3\"\nto = \"h9\"");
    expect(
        &text,
        "unknown-node",
        &["7"],
        Some(line_of(&text, "to = \"h9\"")),
        &["h9", "edge 7"],
    );
}

#[test]
fn node_touched_by_no_edge() {
    let text = replace(
        "h3 = \"hydraulic\"",
        "h3 = \"hydraulic\"\nh4 = \"hydraulic\"",
    );
    expect(
        &text,
        "dangling-node",
        &[],
        Some(line_of(&text, "h4 =")),
        &["h4"],
    );
}

#[test]
fn node_touched_by_one_edge() {
    let text = replace(
        "[[transducer]]",
        "[[edge]]\nid = \"8\"\ntype = \"damper\"\nfrom = \"a\"\nto = \"x\"\nvalue = \"b\"\n\n[[transducer]]",
    )
    .replace("h3 = \"hydraulic\"", "h3 = \"hydraulic\"\nx = \"rotational\"");
    expect(
        &text,
        "dangling-node",
        &["8"],
        Some(line_of(&text, "x = \"rotational\"")),
        &["edge 8"],
    );
}

#[test]
fn duplicate_edge_id() {
    let text = replace("id = \"2\"", "id = \"1\"");
    expect(
        &text,
        "duplicate-edge-id",
        &["1"],
        Some(line_of(&text, "id = \"1\"\ntype = \"damper\"")),
        &["twice"],
    );
}

#[test]
fn edge_joining_two_domains() {
    let text = replace("from = \"h3\"\nto = \"h1\"", "from = \"h3\"\nto = \"a\"");
    expect(
        &text,
        "mixed-domains",
        &["7"],
        None,
        &["hydraulic", "rotational", "transducer"],
    );
}

#[test]
fn across_driver_loop() {
    let text = replace(
        "[[transducer]]",
        "[[edge]]\nid = \"8\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"1\"\n\n\
         [[edge]]\nid = \"9\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"2\"\n\n[[transducer]]",
    );
    expect(
        &text,
        "across-driver-loop",
        &["8", "9"],
        Some(line_of(&text, "[[edge]]\nid = \"9\"")),
        &["loop"],
    );
}

#[test]
fn storage_in_a_loop_of_drivers_is_a_warning() {
    let text = replace(
        "[[transducer]]",
        "[[edge]]\nid = \"8\"\ntype = \"velocity_driver\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"1\"\n\n[[transducer]]",
    );
    let (_, all) = diagnostics(&text);
    let d = all
        .iter()
        .find(|d| d.code == "dependent-storage")
        .expect("a warning");
    assert!(!d.is_error());
    assert_eq!(d.edges, ["8", "1"]);
}

#[test]
fn through_driver_cutset() {
    // Node `c` hangs off the pump shaft by two torque drivers only.
    let text = replace(
        "[[transducer]]",
        "[[edge]]\nid = \"8\"\ntype = \"torque_driver\"\nfrom = \"a\"\nto = \"c\"\nvalue = \"1\"\n\n\
         [[edge]]\nid = \"9\"\ntype = \"torque_driver\"\nfrom = \"c\"\nto = \"g\"\nvalue = \"1\"\n\n[[transducer]]",
    )
    .replace("h3 = \"hydraulic\"", "h3 = \"hydraulic\"\nc = \"rotational\"");
    expect(
        &text,
        "through-driver-cutset",
        &["8", "9"],
        None,
        &["cutset"],
    );
}

#[test]
fn transducer_with_a_missing_edge() {
    let text = replace("edges = [\"4\", \"5\"]", "edges = [\"4\", \"50\"]");
    expect(
        &text,
        "transducer-missing-edge",
        &["50"],
        Some(line_of(&text, "edges = [\"4\", \"50\"]")),
        &["50"],
    );
}

#[test]
fn transducer_edge_in_the_wrong_domain() {
    let text = replace(
        "domains = [\"rotational\", \"hydraulic\"]",
        "domains = [\"rotational\", \"electrical\"]",
    );
    expect(
        &text,
        "transducer-wrong-domain",
        &["5"],
        None,
        &["electrical", "hydraulic"],
    );
}

#[test]
fn transducer_naming_one_edge() {
    let text = replace("edges = [\"4\", \"5\"]", "edges = [\"4\"]");
    expect(&text, "transducer-edges", &["4"], None, &["exactly two"]);
}

#[test]
fn port_without_a_transducer() {
    let text = replace("edges = [\"4\", \"5\"]", "edges = [\"4\", \"6\"]");
    expect(&text, "orphan-port", &["5"], None, &["no transducer"]);
    expect(
        &text,
        "transducer-edge-not-port",
        &["6"],
        None,
        &["fluid_inertia"],
    );
}

#[test]
fn constant_transformer_ratio_may_not_depend_on_state() {
    let text = replace("value = \"n\"", "value = \"n*omega_1\"");
    expect(
        &text,
        "name-not-allowed",
        &["4", "5"],
        Some(line_of(&text, "n*omega_1")),
        &["omega_1", "modulated_transformer"],
    );
}

#[test]
fn pinned_tree_that_does_not_span() {
    let text = format!("{BASE}\n[tree]\nbranches = [\"1\", \"5\"]\n");
    expect(
        &text,
        "pinned-tree-not-spanning",
        &["6", "7"],
        Some(line_of(&text, "[tree]")),
        &["span"],
    );
}

#[test]
fn pinned_tree_with_a_through_driver() {
    let text = format!("{BASE}\n[tree]\nbranches = [\"3\", \"5\", \"6\"]\n");
    expect(
        &text,
        "pinned-tree-through-driver",
        &["3"],
        Some(line_of(&text, "branches")),
        &["through driver"],
    );
}

#[test]
fn pinned_tree_with_a_loop() {
    let text = format!("{BASE}\n[tree]\nbranches = [\"1\", \"2\", \"5\", \"6\"]\n");
    expect(&text, "pinned-tree-loop", &["1", "2"], None, &["loop"]);
}

#[test]
fn pinned_tree_with_an_unknown_edge() {
    let text = format!("{BASE}\n[tree]\nbranches = [\"1\", \"5\", \"66\"]\n");
    expect(&text, "pinned-tree-unknown-edge", &["66"], None, &["66"]);
}

#[test]
fn expression_naming_an_unknown_parameter() {
    let text = replace("value = \"b\"", "value = \"bb*2\"");
    let line = line_of(&text, "bb*2");
    expect(&text, "unknown-name", &["2"], Some(line), &["bb", "edge 2"]);
    // The caret stands under the unknown name itself.
    let (loaded, all) = diagnostics(&text);
    let d = all.iter().find(|d| d.code == "unknown-name").unwrap();
    let column = loaded.source.locate(d).unwrap().column;
    let line_text = text.lines().nth(line - 1).unwrap();
    assert_eq!(&line_text[column - 1..column + 1], "bb");
}

#[test]
fn expression_syntax_error() {
    let text = replace("value = \"b\"", "value = \"b*(2\"");
    expect(
        &text,
        "expression-syntax",
        &["2"],
        Some(line_of(&text, "b*(2")),
        &["`)`"],
    );
}

#[test]
fn unknown_edge_type_suggests_the_nearest() {
    let text = replace("type = \"damper\"", "type = \"dampr\"");
    expect(
        &text,
        "unknown-edge-type",
        &["2"],
        Some(line_of(&text, "dampr")),
        &["did you mean `damper`"],
    );
}

#[test]
fn edge_type_in_the_wrong_domain() {
    let text = replace("type = \"fluid_inertia\"", "type = \"inductor\"");
    expect(&text, "edge-type-domain", &["6"], None, &["electrical"]);
}

#[test]
fn unknown_domain() {
    let text = replace("h2 = \"hydraulic\"", "h2 = \"hydrualic\"");
    expect(
        &text,
        "unknown-domain",
        &[],
        Some(line_of(&text, "\"hydrualic\"")),
        &["did you mean `hydraulic`"],
    );
}

#[test]
fn scenario_without_a_function_for_an_input() {
    let text = replace("inputs = { T = 1 }", "inputs = { }");
    expect(&text, "missing-input", &[], None, &["`T`"]);
}

#[test]
fn scenario_ending_before_it_starts() {
    let text = replace("stop = { t_end = 1 }", "t_start = 2\nstop = { t_end = 1 }");
    expect(&text, "bad-time-span", &[], None, &["not after"]);
}

#[test]
fn coefficients_defined_in_a_circle() {
    let text = replace(
        "[scenarios.run]",
        "[coefficients]\nk1 = \"2*k2\"\nk2 = \"k1 + 1\"\n\n[scenarios.run]",
    );
    expect(&text, "coefficient-cycle", &[], None, &["k1 -> k2"]);
}

#[test]
fn every_problem_is_reported_not_just_the_first() {
    let text = replace("value = \"b\"", "value = \"bb\"")
        .replace("to = \"h1\"\nvalue = \"R\"", "to = \"h9\"\nvalue = \"R\"")
        .replace("type = \"inertia\"", "type = \"inertai\"");
    let (_, all) = diagnostics(&text);
    let codes: Vec<&str> = all.iter().map(|d| d.code).collect();
    for code in ["unknown-name", "unknown-node", "unknown-edge-type"] {
        assert!(codes.contains(&code), "{codes:?}");
    }
}

/// A figure of BASE's shaft speed against its flow, with `curves` as written.
fn with_figure(name: &str, x: &str, curves: &str) -> String {
    format!(
        "{BASE}\n[variables]\nomega = {{ edge = \"1\", variable = \"across\" }}\nflow = {{ edge = \"6\", variable = \"through\" }}\n\n\
         [figures.{name}]\ntitle = \"speed against flow\"\nx = \"{x}\"\nx_label = \"Q [m^3/s]\"\ny_label = \"omega [rad/s]\"\ncurves = {curves}\n"
    )
}

#[test]
fn a_figure_draws_outputs_the_run_has() {
    let good = with_figure(
        "speed",
        "flow",
        r#"[{ output = "omega", label = "shaft" }]"#,
    );
    let (loaded, all) = diagnostics(&good);
    assert!(all.is_empty(), "{all:#?}");
    let figure = &loaded.model.as_ref().unwrap().figures[0];
    assert_eq!((figure.name.as_str(), figure.x.as_str()), ("speed", "flow"));
    assert_eq!(figure.curves[0].label, "shaft");
    let unknown = with_figure(
        "speed",
        "flow",
        r#"[{ output = "omegaa", label = "shaft" }]"#,
    );
    let line = line_of(&unknown, "[figures.speed]");
    expect(
        &unknown,
        "bad-figure",
        &[],
        Some(line),
        &["figure `speed` draws `omegaa`", "did you mean `omega`"],
    );
    expect(
        &with_figure(
            "speed",
            "t_flow",
            r#"[{ output = "omega", label = "shaft" }]"#,
        ),
        "bad-figure",
        &[],
        None,
        &["draws `t_flow`"],
    );
    expect(
        &with_figure("speed", "flow", "[]"),
        "bad-figure",
        &[],
        None,
        &["figure `speed` has no curves"],
    );
    expect(
        &with_figure(
            "\"../up\"",
            "flow",
            r#"[{ output = "omega", label = "shaft" }]"#,
        ),
        "bad-figure",
        &[],
        None,
        &["part of a file's name"],
    );
}

#[test]
fn a_figure_reads_back_as_written() {
    let text = with_figure(
        "speed",
        "flow",
        r#"[{ output = "omega", label = "shaft" }]"#,
    );
    let model = load(&text).model.unwrap();
    let again = load(&graphsim_core::write_model(&model)).model.unwrap();
    assert_eq!(again.figures, model.figures);
}

/// Limits are values: two checks in one process, each within its own, do not see each
/// other's (a process-wide setting would make the second like the first).
#[test]
fn limits_are_passed_not_set() {
    let model = load(&replace("value = \"b\"", "value = \"2*b\""))
        .model
        .unwrap();
    let mut short = graphsim_core::Limits::default();
    short.parse_assignment("expression_bytes=1").unwrap();
    let tight = graphsim_core::CheckOptions::default().within(short);
    for _ in 0..2 {
        let refused = graphsim_core::check_with(&model, &tight);
        assert!(
            refused
                .diagnostics
                .iter()
                .any(|d| d.message.contains("--limit expression_bytes=N")),
            "{:#?}",
            refused.diagnostics
        );
        assert!(check(&model).is_ok(), "the defaults still hold");
    }
}
