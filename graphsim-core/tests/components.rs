//! `[[component]]`: every way an instance can be asked for wrongly is an error at the
//! entry, naming what is wrong; nothing of it is joined then.

use graphsim_core::{Diagnostic, Limits, check, parse_model_with};
use std::path::{Path, PathBuf};

const STAGE: &str = r#"
[model]
name = "stage"
[parameters]
I = { value = 0.5, unit = "kg*m^2" }
k = { value = 20, unit = "N*m/rad" }
[inputs]
tau = { unit = "N*m" }
[nodes]
ground = { domain = "rotational", datum = true, port = true }
left = { domain = "rotational", port = true }
disk = "rotational"
[[edge]]
id = "k"
type = "spring"
from = "disk"
to = "left"
value = "k"
[[edge]]
id = "I"
type = "inertia"
from = "disk"
to = "ground"
value = "I"
[[edge]]
id = "tau"
type = "torque_driver"
from = "ground"
to = "disk"
value = "tau"
[variables]
omega = { edge = "I", variable = "across" }
"#;

/// A component of a component whose disk is bound to its left port: its spring then
/// starts and ends at one node, which only the check of the flat model sees.
const RIG: &str = "[model]\nname = \"rig\"\n[nodes]\n\
                   base = { domain = \"rotational\", port = true }\n\
                   gnd = { domain = \"rotational\", datum = true, port = true }\n\
                   [[component]]\nname = \"inner\"\nfile = \"stage.toml\"\n\
                   nodes = { ground = \"gnd\", left = \"base\", disk = \"base\" }\n";

fn files(path: &Path) -> std::io::Result<String> {
    let text = |body: &str| Ok(format!("[model]\nname = \"x\"\n{body}"));
    match path.file_name().and_then(|n| n.to_str()) {
        Some("stage.toml") => Ok(STAGE.to_owned()),
        Some("a.toml") => text("[[component]]\nname = \"b\"\nfile = \"b.toml\"\n"),
        Some("b.toml") => text("[[component]]\nname = \"a\"\nfile = \"a.toml\"\n"),
        Some("broken.toml") => text("[[edge]]\nid = 3\n"),
        Some("rig.toml") => Ok(RIG.to_owned()),
        _ => Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "no such file",
        )),
    }
}

/// A parent of two stages, `entries` its `[[component]]` tables.
fn parent(entries: &str) -> String {
    format!(
        "[model]\nname = \"parent\"\n[inputs]\nT = {{ unit = \"N*m\" }}\n[nodes]\n\
         g = {{ domain = \"rotational\", datum = true }}\n{entries}"
    )
}

fn diagnostics(text: &str) -> Vec<Diagnostic> {
    let loaded = parse_model_with(
        &PathBuf::from("dir/parent.toml"),
        text,
        &files,
        &Limits::default(),
    );
    let mut all = loaded.diagnostics.clone();
    if let Some(model) = loaded.model.filter(|_| all.is_empty()) {
        all.extend(check(&model).diagnostics);
    }
    all
}

/// The errors `text` gets, which say each of `words` between them.
fn expect(text: &str, words: &[&str]) {
    let errors: Vec<String> = diagnostics(text)
        .into_iter()
        .filter(Diagnostic::is_error)
        .map(|d| d.message)
        .collect();
    assert!(!errors.is_empty(), "no error for:\n{text}");
    let message = errors.join("\n");
    for w in words {
        assert!(message.contains(w), "`{w}` not in:\n{message}");
    }
}

const GOOD: &str = "[[component]]\nname = \"one\"\nfile = \"stage.toml\"\ninputs = { tau = \"T\" }\n\
                    nodes = { ground = \"g\", left = \"g\" }\n";

#[test]
fn a_good_instance_checks() {
    let errors: Vec<Diagnostic> = diagnostics(&parent(GOOD));
    assert!(errors.iter().all(|d| !d.is_error()), "{errors:#?}");
}

#[test]
fn an_unknown_override_is_named_with_the_nearest() {
    expect(
        &parent(&GOOD.replace("inputs = {", "parameters = { kk = 3 }\ninputs = {")),
        &[
            "component `one`",
            "no parameter `kk`",
            "its parameters: I, k",
        ],
    );
    expect(
        &parent(&GOOD.replace("tau = \"T\"", "taux = \"T\"")),
        &["no input `taux`", "did you mean `tau`"],
    );
    expect(
        &parent(&GOOD.replace("left = \"g\"", "left = \"g\", lift = \"g\"")),
        &["no node `lift`", "did you mean `left`"],
    );
}

#[test]
fn an_unconnected_port_is_an_error() {
    expect(
        &parent(&GOOD.replace(", left = \"g\"", "")),
        &["port `left` of `one` is not connected"],
    );
}

#[test]
fn a_binding_to_a_node_of_another_domain_or_none() {
    let hydraulic = format!(
        "h = \"hydraulic\"\n{}",
        GOOD.replace("left = \"g\"", "left = \"h\"")
    );
    expect(&parent(&hydraulic), &["domain"]);
    expect(
        &parent(&GOOD.replace("left = \"g\"", "left = \"nowhere\"")),
        &["nowhere"],
    );
}

#[test]
fn a_component_that_instantiates_itself_is_an_error() {
    expect(
        &parent("[[component]]\nname = \"a\"\nfile = \"a.toml\"\n"),
        &["instantiates itself", "a.toml → ", "b.toml → ", "a.toml"],
    );
}

#[test]
fn a_component_file_outside_the_folder_or_broken() {
    expect(
        &parent("[[component]]\nname = \"up\"\nfile = \"../stage.toml\"\n"),
        &["inside the model's folder"],
    );
    expect(
        &parent("[[component]]\nname = \"bad\"\nfile = \"broken.toml\"\n"),
        &["in component `bad`", "broken.toml:"],
    );
    expect(
        &parent("[[component]]\nname = \"gone\"\nfile = \"missing.toml\"\n"),
        &["cannot read"],
    );
}

#[test]
fn an_index_out_of_range_is_an_error() {
    let array = "[[component]]\nname = \"s\"\nfile = \"stage.toml\"\ncount = 3\n\
                 inputs = { tau = \"0\" }\nnodes = { ground = \"g\", left = \"s[i+1].disk\" }\n";
    expect(&parent(array), &["`s[4].disk`", "`s[1]` to `s[3]`"]);
    expect(
        &parent(&array.replace("s[i+1]", "s[i-1]")),
        &["`[i-1]` is 0: instances are numbered from 1"],
    );
    expect(
        &parent(&array.replace("count = 3", "count = 0")),
        &["`count = 0` must be at least 1"],
    );
    let fine =
        array.replace("s[i+1].disk", "s[i-1].disk") + "at.1 = { nodes = { left = \"g\" } }\n";
    let errors = diagnostics(&parent(&fine));
    assert!(errors.iter().all(|d| !d.is_error()), "{errors:#?}");
}

#[test]
fn components_nest_within_their_limit() {
    let mut shallow = Limits::default();
    shallow.parse_assignment("component_depth=1").unwrap();
    // The parent is at depth 0, its components at 1: a component within a component
    // goes past a depth of 1.
    let loaded = parse_model_with(
        &PathBuf::from("dir/parent.toml"),
        &parent("[[component]]\nname = \"a\"\nfile = \"a.toml\"\n"),
        &files,
        &shallow,
    );
    let message: String = loaded
        .diagnostics
        .iter()
        .map(|d| d.message.clone())
        .collect();
    assert!(message.contains("--limit component_depth=N"), "{message}");
}

/// A problem the check finds with an entry an instance brought in is placed at the
/// `[[component]]` line of the parent, and says, instance by instance down the
/// hierarchy, where each component file wrote it.
#[test]
fn an_error_inside_an_instance_names_the_instances_and_their_lines() {
    let text = parent(
        "[[component]]\nname = \"outer\"\nfile = \"rig.toml\"\n\
         nodes = { gnd = \"g\", base = \"g\" }\ninputs = { \"inner.tau\" = \"T\" }\n",
    );
    let loaded = parse_model_with(
        &PathBuf::from("dir/parent.toml"),
        &text,
        &files,
        &Limits::default(),
    );
    assert!(loaded.diagnostics.is_empty(), "{:#?}", loaded.diagnostics);
    let report = check(loaded.model.as_ref().unwrap());
    let found = (report.diagnostics.iter())
        .find(|d| d.code == "self-loop")
        .expect("the spring's self-loop");
    assert!(found.message.contains("outer.inner.k"), "{}", found.message);
    let entry = text.lines().position(|l| l == "[[component]]").unwrap() + 1;
    assert_eq!(loaded.source.locate(found).map(|l| l.line), Some(entry));
    let line_of = |text: &str, wanted: &str| text.lines().position(|l| l == wanted).unwrap() + 1;
    let within: Vec<(String, String, usize)> = (loaded.source.within(found).into_iter())
        .map(|w| {
            (
                w.instance,
                w.location.file.display().to_string(),
                w.location.line,
            )
        })
        .collect();
    assert_eq!(
        within,
        [
            (
                "outer".to_owned(),
                "dir/rig.toml".to_owned(),
                line_of(RIG, "[[component]]")
            ),
            (
                "inner".to_owned(),
                "dir/stage.toml".to_owned(),
                line_of(STAGE, "[[edge]]")
            ),
        ]
    );
    let rendered =
        graphsim_core::diagnostic::render(std::slice::from_ref(found), Some(&loaded.source));
    assert!(
        rendered.contains("::: in outer (dir/rig.toml:")
            && rendered.contains("::: in inner (dir/stage.toml:"),
        "{rendered}"
    );
}

/// A component file is a model of its own: checked alone, a port touched by one edge is
/// open (a warning: nothing is bound to it yet), where any other such node is an error.
#[test]
fn a_component_file_checks_on_its_own_with_its_ports_open() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components/rc_stage.toml");
    let loaded = graphsim_core::read_model_file(&path);
    let report = check(loaded.model.as_ref().unwrap());
    assert!(report.is_ok(), "{:#?}", report.diagnostics);
    let open: Vec<&str> = (report.diagnostics.iter())
        .filter(|d| d.code == "open-port")
        .map(|d| d.message.split('`').nth(1).unwrap())
        .collect();
    assert_eq!(open, ["ground", "left"]);
    let text = std::fs::read_to_string(&path).unwrap();
    let unflagged = text.replace(
        "left = { domain = \"electrical\", port = true,",
        "left = { domain = \"electrical\",",
    );
    let loaded = parse_model_with(&path, &unflagged, &files, &Limits::default());
    let report = check(loaded.model.as_ref().unwrap());
    assert!(
        report
            .diagnostics
            .iter()
            .any(|d| d.is_error() && d.code == "dangling-node"),
        "{:#?}",
        report.diagnostics
    );
}
