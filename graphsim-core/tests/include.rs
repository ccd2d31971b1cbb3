//! `[[include]]`: one model's graph joined into another's.

use graphsim_core::{check, parse_model_with};
use std::path::{Path, PathBuf};

const SHAFT: &str = r#"
[model]
name = "shaft"
[parameters]
J = { value = 0.5, unit = "kg*m^2" }
[nodes]
g = { domain = "rotational", datum = true }
s = "rotational"
[[edge]]
id = "J1"
type = "inertia"
from = "s"
to = "g"
value = "J"
[variables]
omega = { edge = "J1", variable = "across" }
[tree]
branches = ["J1"]
"#;

fn host(include: &str, extra: &str) -> String {
    format!(
        r#"
[model]
name = "host"
{include}
[parameters]
{extra}
b = {{ value = 0.1, unit = "N*m*s/rad" }}
[inputs]
T = {{ unit = "N*m" }}
[nodes]
ground = {{ domain = "rotational", datum = true }}
hub = "rotational"
[[edge]]
id = "drive"
type = "torque_driver"
from = "ground"
to = "hub"
value = "T"
[[edge]]
id = "damping"
type = "damper"
from = "hub"
to = "ground"
value = "b"
"#
    )
}

fn files(path: &Path) -> std::io::Result<String> {
    match path.file_name().and_then(|n| n.to_str()) {
        Some("shaft.toml") => Ok(SHAFT.to_owned()),
        Some("self.toml") => {
            Ok("[model]\nname = \"loop\"\n[[include]]\nfile = \"self.toml\"\n".to_owned())
        }
        Some("broken.toml") => Ok("[model]\nname = \"broken\"\n[[edge]]\nid = 3\n".to_owned()),
        _ => Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "no such file",
        )),
    }
}

fn load(text: &str) -> graphsim_core::Loaded {
    parse_model_with(
        &PathBuf::from("dir/host.toml"),
        text,
        &files,
        &graphsim_core::Limits::default(),
    )
}

#[test]
fn an_included_graph_joins_at_the_named_nodes() {
    let text = host(
        "[[include]]\nfile = \"shaft.toml\"\nnodes = { g = \"ground\", s = \"hub\" }",
        "",
    );
    let loaded = load(&text);
    assert!(loaded.diagnostics.is_empty(), "{:?}", loaded.diagnostics);
    let model = loaded.model.unwrap();
    let inertia = model.edges.iter().find(|e| e.id == "J1").unwrap();
    assert_eq!(
        (inertia.from.as_str(), inertia.to.as_str()),
        ("hub", "ground")
    );
    assert_eq!(model.nodes.len(), 2, "joined nodes are not repeated");
    assert_eq!(model.tree, None, "the host has no pinned tree");
    assert_eq!(model.tree_preference, ["J1"]);
    let graph = check(&model).graph.expect("checks");
    assert_eq!(graph.tree().branches.len(), 1);
    // Written out, the joined model reads back the same (the include expanded).
    let written = graphsim_core::write_model(&model);
    let again = graphsim_core::parse_model(Path::new("w.toml"), &written)
        .model
        .unwrap();
    assert_eq!(again, model);
}

#[test]
fn what_goes_wrong_in_an_include_points_at_it() {
    let line_of_include = |text: &str, loaded: &graphsim_core::Loaded| {
        let d = &loaded.diagnostics[0];
        let at = loaded.source.locate(d).expect("located");
        assert_eq!(
            text.lines().nth(at.line - 1).unwrap().trim(),
            "[[include]]",
            "{d:?}"
        );
        d.message.clone()
    };
    let cases = [
        ("[[include]]\nfile = \"nowhere.toml\"", "", "no such file"),
        (
            "[[include]]\nfile = \"shaft.toml\"\nnodes = { s = \"axle\" }",
            "",
            "`axle`, which this model does not have",
        ),
        (
            "[[include]]\nfile = \"shaft.toml\"\nnodes = { g = \"ground\", s = \"hub\" }",
            "J = { value = 1, unit = \"kg*m^2\" }",
            "parameter `J` is declared by both",
        ),
        ("[[include]]\nfile = \"self.toml\"", "", "nest more than"),
        (
            "[[include]]\nfile = \"broken.toml\"",
            "",
            "in included dir/broken.toml:3:1: missing field `type`",
        ),
    ];
    for (include, extra, expected) in cases {
        let text = host(include, extra);
        let loaded = load(&text);
        assert!(
            loaded.diagnostics.iter().any(|d| d.is_error()),
            "{include}: an error"
        );
        let message = line_of_include(&text, &loaded);
        assert!(
            loaded
                .diagnostics
                .iter()
                .any(|d| d.message.contains(expected)),
            "{include}: {message}"
        );
    }
}
