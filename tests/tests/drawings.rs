//! The drawings of the linear graphs: every node, edge and transducer drawn and said as
//! the model has it, arrows from `from` to `to`, nodes apart, and `models/figures/` holding
//! every shipped model's drawing as `graphsim draw` makes it now.

use crate::common;

use common::model;
use graphsim_core::{Graph, check, draw};
use std::path::Path;

const SHIPPED: [&str; 4] = [
    "torque_converter",
    "rotational_msd",
    "rlc_network",
    "driveline",
];

fn graph(name: &str) -> Graph {
    check(&model(name)).graph.expect("a shipped model is valid")
}

/// The `<g class="{class}" id="{class}-{id}">…</g>` groups of a drawing, by id.
fn groups<'a>(svg: &'a str, class: &str) -> Vec<(String, &'a str)> {
    let opening = format!("<g class=\"{class}\" id=\"{class}-");
    svg.match_indices(&opening)
        .map(|(at, _)| {
            let rest = &svg[at + opening.len()..];
            let id = &rest[..rest.find('"').unwrap_or(0)];
            let body = &rest[..rest.find("</g>").unwrap_or(rest.len())];
            (id.to_owned(), body)
        })
        .collect()
}

fn attribute(fragment: &str, name: &str) -> Option<f64> {
    let key = format!(" {name}=\"");
    let at = fragment.find(&key)? + key.len();
    fragment[at..].split('"').next()?.parse().ok()
}

/// The numbers of a path's `d`, `M x,y Q bx,by ex,ey`.
fn path_points(fragment: &str) -> Vec<f64> {
    let at = fragment.find(" d=\"").map_or(0, |k| k + 4);
    fragment[at..]
        .split('"')
        .next()
        .unwrap_or("")
        .split([',', ' ', 'M', 'Q'])
        .filter_map(|s| s.parse().ok())
        .collect()
}

#[test]
fn every_part_is_drawn_and_said_as_the_model_has_it() {
    for name in SHIPPED {
        let g = graph(name);
        let svg = draw::svg(&g, None);
        let model = g.model();
        let nodes = groups(&svg, "node");
        let edges = groups(&svg, "edge");
        assert_eq!(nodes.len(), model.nodes.len(), "{name}: nodes");
        assert_eq!(edges.len(), model.edges.len(), "{name}: edges");
        assert_eq!(
            groups(&svg, "transducer").len(),
            model.transducers.len(),
            "{name}: transducers"
        );
        let centre = |node: &str| {
            let (_, body) = nodes
                .iter()
                .find(|(id, _)| id == node)
                .expect("the node is drawn");
            // The node's own circle is its last (a datum has a ring first).
            let circle = &body[body.rfind("<circle").expect("a circle")..];
            (
                attribute(circle, "cx").unwrap_or(f64::NAN),
                attribute(circle, "cy").unwrap_or(f64::NAN),
            )
        };
        for (e, edge) in model.edges.iter().enumerate() {
            let (id, body) = &edges[e];
            assert_eq!(id, &edge.id);
            let branch = g.tree().contains(e);
            assert_eq!(
                body.contains("stroke-dasharray"),
                !branch,
                "{name} edge {id}: a chord is dashed"
            );
            assert_eq!(
                body.contains("stroke-width=\"3\""),
                branch,
                "{name} edge {id}: a branch is heavy"
            );
            let title = if branch { "tree branch" } else { "chord" };
            assert!(
                body.contains(title) && body.contains(&edge.type_name),
                "{name} edge {id}: {body}"
            );
            // The arrow leaves `from` and ends, with its head, at `to`.
            let p = path_points(body);
            let ((fx, fy), (tx, ty)) = (centre(&edge.from), centre(&edge.to));
            let leaves = (p[0] - fx).hypot(p[1] - fy);
            let arrives = (p[4] - tx).hypot(p[5] - ty);
            assert!(
                (leaves - 15.0).abs() < 0.2,
                "{name} edge {id} starts {leaves} from {}",
                edge.from
            );
            assert!(
                (arrives - 18.0).abs() < 0.2,
                "{name} edge {id} ends {arrives} from {}",
                edge.to
            );
        }
        // A datum is ringed: one more circle than the nodes that are not.
        let datums: Vec<&str> = g
            .components()
            .iter()
            .map(|c| model.nodes[c.datum].name.as_str())
            .collect();
        for (id, body) in &nodes {
            let circles = body.matches("<circle").count();
            assert_eq!(
                circles,
                if datums.contains(&id.as_str()) { 2 } else { 1 },
                "{name} node {id}"
            );
        }
    }
}

#[test]
fn nodes_stand_apart() {
    for name in SHIPPED {
        let g = graph(name);
        let at = draw::layout(&g, 0.0).positions;
        for i in 0..at.len() {
            for j in i + 1..at.len() {
                let d = (at[i].x - at[j].x).hypot(at[i].y - at[j].y);
                // Two circles of radius 15 and room for a label between them.
                assert!(d > 45.0, "{name}: nodes {i} and {j} are {d:.1} apart");
            }
        }
    }
}

#[test]
fn a_mode_draws_the_clutch_in_it() {
    let g = graph("torque_converter");
    let modes = g.modes();
    let locked = modes
        .iter()
        .find(|m| m.element_mode("22") == Some("locked"))
        .expect("a locked mode");
    let free = modes
        .iter()
        .find(|m| m.element_mode("22") == Some("free"))
        .expect("a free mode");
    let clutch = |svg: &str| {
        groups(svg, "edge")
            .into_iter()
            .find(|(id, _)| id == "22")
            .map(|(_, body)| body.to_owned())
            .expect("edge 22")
    };
    let (plain, barred, faded) = (
        clutch(&draw::svg(&g, None)),
        clutch(&draw::svg(&g, Some(locked))),
        clutch(&draw::svg(&g, Some(free))),
    );
    assert_eq!(
        barred.matches("<line").count(),
        2,
        "two bars across a locked clutch"
    );
    assert!(barred.contains("(locked)") && barred.contains("opacity=\"1\""));
    assert!(
        faded.contains("(free)") && faded.contains("opacity=\"0.45\"") && !faded.contains("<line")
    );
    assert!(!plain.contains("(locked)") && !plain.contains("(free)"));
}

#[test]
fn the_dot_text_has_every_edge_with_its_tree_style() {
    for name in SHIPPED {
        let g = graph(name);
        let dot = draw::dot(&g, None);
        assert!(dot.starts_with("// The linear graph of") && dot.trim_end().ends_with('}'));
        for (e, edge) in g.model().edges.iter().enumerate() {
            let line = dot
                .lines()
                .find(|l| {
                    l.contains(&format!(
                        "\"{}\" -> \"{}\" [label=\"{} {}",
                        edge.from, edge.to, edge.id, edge.type_name
                    ))
                })
                .unwrap_or_else(|| panic!("{name}: no line for edge {}", edge.id));
            let style = if g.tree().contains(e) {
                "style=bold"
            } else {
                "style=dashed"
            };
            assert!(line.contains(style), "{name}: {line}");
        }
    }
}

/// `models/figures/{model}_graph.svg` is what `graphsim draw` makes now; with
/// GRAPHSIM_UPDATE_FIGURES=1 the test writes it instead. The committed files were drawn by
/// another process (its own hash seeds, its own thread), so this is also the test that a
/// drawing is the same every time it is made.
#[test]
fn the_shipped_drawings_are_current() {
    let figures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/figures");
    let update = std::env::var_os("GRAPHSIM_UPDATE_FIGURES").is_some();
    let mut stale = Vec::new();
    for name in SHIPPED {
        let path = figures.join(format!("{name}_graph.svg"));
        let now = draw::svg(&graph(name), None);
        if update {
            std::fs::write(&path, &now).expect("written");
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(now.as_str()) {
            stale.push(path.display().to_string());
        }
    }
    assert!(
        stale.is_empty(),
        "stale drawings (GRAPHSIM_UPDATE_FIGURES=1 cargo test -p graphsim-tests --test drawings rewrites them): {stale:?}"
    );
}

/// Each component instance's nodes stand in a box labelled with its name, each node
/// inside its own instance's box and shown by its own name; a model without components
/// has no boxes.
#[test]
fn instances_are_boxed_with_their_nodes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components/rc_ladder.toml");
    let loaded = graphsim_core::read_model_file(&path);
    let graph = check(loaded.model.as_ref().unwrap()).graph.unwrap();
    let svg = draw::svg(&graph, None);
    let boxes = groups(&svg, "instance");
    let names: Vec<&str> = boxes.iter().map(|(id, _)| id.as_str()).collect();
    assert_eq!(names, ["stage[1]", "stage[2]", "stage[3]"]);
    for (id, body) in &boxes {
        let (x, y) = (attribute(body, "x").unwrap(), attribute(body, "y").unwrap());
        let (w, h) = (
            attribute(body, "width").unwrap(),
            attribute(body, "height").unwrap(),
        );
        let node = groups(&svg, "node")
            .into_iter()
            .find(|(n, _)| *n == format!("{id}.right"))
            .unwrap()
            .1;
        let (cx, cy) = (
            attribute(node, "cx").unwrap(),
            attribute(node, "cy").unwrap(),
        );
        assert!(
            x < cx && cx < x + w && y < cy && cy < y + h,
            "{id}.right in its box"
        );
        assert!(node.contains(">right</text>"), "shown by its own name");
        assert!(body.contains(&format!(">{id}</text>")), "labelled {id}");
    }
    for name in SHIPPED {
        assert!(groups(&draw::svg(&self::graph(name), None), "instance").is_empty());
    }
}

/// An array of more than `draw::EXPANDED` instances is drawn as its first and last
/// instances with one box between them; the box stands for the rest, every edge
/// between it and one node drawn once with their count, none inside it. `svg_whole`
/// draws all of them, and so does the default drawing of a short array.
#[test]
fn a_long_array_is_drawn_collapsed_between_its_ends() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components/stiff_rc_ladder.toml");
    let loaded = graphsim_core::read_model_file(&path);
    let graph = check(loaded.model.as_ref().unwrap()).graph.unwrap();
    let svg = draw::svg(&graph, None);
    let names = |svg: &str, class: &str| -> Vec<String> {
        groups(svg, class).into_iter().map(|(id, _)| id).collect()
    };
    assert_eq!(names(&svg, "instance"), ["stage[1]", "stage[12]"]);
    let collapsed = groups(&svg, "collapsed");
    assert_eq!(collapsed.len(), 1);
    assert_eq!(collapsed[0].0, "stage");
    assert!(
        collapsed[0].1.contains("stage[2] … stage[11]") && collapsed[0].1.contains("10 instances")
    );
    // Drawn: the source, stage 1's and stage 12's two edges each (stage 12's resistor
    // from the box), and from the box stage 2's resistor to stage 1 and the ten
    // capacitors to ground, drawn once.
    let edges = names(&svg, "edge");
    assert_eq!(edges.len(), 1 + 2 + 2 + 2, "{edges:?}");
    assert_eq!(draw::edges_drawn(&graph, false), edges.len());
    let capacitors = groups(&svg, "edge")
        .into_iter()
        .find(|(id, _)| id == "stage[2].C")
        .unwrap()
        .1;
    assert!(
        capacitors.contains("stage[2].C capacitor ×10"),
        "{capacitors}"
    );
    assert!(
        names(&svg, "node")
            .iter()
            .all(|n| !n.starts_with("stage[5]"))
    );
    let whole = draw::svg_whole(&graph, None);
    assert_eq!(names(&whole, "instance").len(), 12);
    assert_eq!(names(&whole, "edge").len(), 25);
    assert!(groups(&whole, "collapsed").is_empty());
    let short = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components/rc_ladder.toml");
    let short = check(
        graphsim_core::read_model_file(&short)
            .model
            .as_ref()
            .unwrap(),
    )
    .graph
    .unwrap();
    assert_eq!(draw::svg(&short, None), draw::svg_whole(&short, None));
}
