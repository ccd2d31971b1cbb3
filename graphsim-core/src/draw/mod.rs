//! Drawing a linear graph: as SVG (laid out here, no system program needed) and as DOT
//! for users who have Graphviz.
//!
//! Both say the same things: every node labelled and coloured by its domain, the datum of
//! each connected subgraph marked, every edge an arrow from `from` to `to` with its id and
//! type, tree branches solid and heavy, chords dashed, each transducer's two port edges
//! paired, and, when a mode is given, each two-mode element in its mode there. The SVG
//! boxes each component instance, and draws a long array's middle instances as one box.

mod collapse;
mod layout;
mod svg;

pub use collapse::EXPANDED;
pub use layout::{FORCE_NODES, Layout, Point, layout};
pub use svg::{svg, svg_whole};

use crate::graph::Graph;
use crate::model::ElementMode;
use crate::states::Mode;

/// A domain's colour: the built-in domains have fixed ones, a model's own take the next of
/// a palette in the registry's order.
pub(crate) fn domain_colour(graph: &Graph, domain: &str) -> &'static str {
    const FIXED: [(&str, &str); 4] = [
        ("rotational", "#1f5fa8"),
        ("translational", "#2a8a3e"),
        ("hydraulic", "#0f8a8a"),
        ("electrical", "#b8420f"),
    ];
    const PALETTE: [&str; 4] = ["#7a3fa0", "#a0306a", "#6b6b1f", "#3f4fa0"];
    if let Some((_, colour)) = FIXED.iter().find(|(name, _)| *name == domain) {
        return colour;
    }
    let own = graph
        .domains()
        .iter()
        .filter(|d| !FIXED.iter().any(|(name, _)| *name == d.name))
        .position(|d| d.name == domain)
        .unwrap_or(0);
    PALETTE[own % PALETTE.len()]
}

/// What an edge is drawn as in `mode`: its mode's name for an element with modes.
pub(crate) fn element_mode(graph: &Graph, mode: Option<&Mode>, e: usize) -> Option<ElementMode> {
    let mode = mode?;
    (!graph.kind(e).modes().is_empty())
        .then(|| graph.element_mode(mode, e))
        .flatten()
}

/// How many edges a drawing draws: every one when `whole`, else those [`svg`] draws
/// with long arrays collapsed (each edge that stands for several counted once).
pub fn edges_drawn(graph: &Graph, whole: bool) -> usize {
    if whole {
        return graph.model().edges.len();
    }
    let collapsed = collapse::Collapsed::arrays(graph);
    collapsed
        .drawn_edges(graph)
        .iter()
        .filter(|&&k| k > 0)
        .count()
}

/// Text for XML, HTML and DOT: `&`, `<`, `>` and quotes escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// The graph in Graphviz's DOT language.
pub fn dot(graph: &Graph, mode: Option<&Mode>) -> String {
    let model = graph.model();
    let quoted = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
    let mut out = format!(
        "// The linear graph of {}: tree branches bold, chords dashed, each transducer's\n// port edges naming it.\ndigraph {} {{\n  node [shape=circle, style=filled, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=10];\n",
        model.name,
        quoted(&model.name)
    );
    let datums: Vec<usize> = graph.components().iter().map(|c| c.datum).collect();
    for (n, node) in model.nodes.iter().enumerate() {
        let colour = domain_colour(graph, &node.domain);
        let datum = if datums.contains(&n) {
            ", peripheries=2, xlabel=\"datum\""
        } else {
            ""
        };
        out.push_str(&format!(
            "  {} [color=\"{colour}\", fillcolor=\"{colour}22\", tooltip={}{datum}];\n",
            quoted(&node.name),
            quoted(&format!("{} ({})", node.name, node.domain))
        ));
    }
    let port_of = port_names(graph);
    for (e, edge) in model.edges.iter().enumerate() {
        let colour = domain_colour(graph, &graph.domain_of_edge(e).name);
        let style = if graph.tree().contains(e) {
            "bold"
        } else {
            "dashed"
        };
        let mut label = format!("{} {}", edge.id, edge.type_name);
        if let Some(m) = element_mode(graph, mode, e) {
            label.push_str(&format!(" ({})", m.name()));
        }
        if let Some(port) = &port_of[e] {
            label.push_str(&format!("\\n{port}"));
        }
        out.push_str(&format!(
            "  {} -> {} [label={}, style={style}, color=\"{colour}\", tooltip={}];\n",
            quoted(&edge.from),
            quoted(&edge.to),
            quoted(&label),
            quoted(&edge_tooltip(graph, e))
        ));
    }
    out.push_str("}\n");
    out
}

/// For each edge that is a port, `transducer (type), port a|b`.
pub(crate) fn port_names(graph: &Graph) -> Vec<Option<String>> {
    let model = graph.model();
    let mut out = vec![None; model.edges.len()];
    for t in &model.transducers {
        for (k, id) in t.edges.iter().enumerate() {
            if let Some(e) = graph.edge_index(id) {
                let side = if k == 0 { "a" } else { "b" };
                out[e] = Some(format!("{} ({}), port {side}", t.id, t.type_name));
            }
        }
    }
    out
}

/// What hovering over an edge shows: id, type, direction, tree or cotree, and its
/// terminal equation with its value.
pub(crate) fn edge_tooltip(graph: &Graph, e: usize) -> String {
    let edge = graph.edge(e);
    let place = if graph.tree().contains(e) {
        "tree branch"
    } else {
        "chord"
    };
    let law = graph.kind(e).describe_law(edge.gives);
    let value = edge
        .value
        .as_deref()
        .map(|v| format!(", value = {v}"))
        .unwrap_or_default();
    let name = if edge.name.is_empty() {
        String::new()
    } else {
        format!(" ({})", edge.name)
    };
    format!(
        "edge {}{name}: {} {} → {}, {place}; {law}{value}",
        edge.id, edge.type_name, edge.from, edge.to
    )
}
