//! The result of checking a model as plain data: the schema of `graphsim check --json`,
//! which the Python package's `Model.check()` reads too.

use crate::{Diagnostic, Graph, Severity, SourceMap, VariableKind};
use serde_json::{Value, json};

/// One diagnostic with its file (null where the text came from no file), line and column,
/// and, for an entry an instance brought in, `within`: each instance it is inside,
/// outermost first, with the file, line and column the component's file wrote it at.
pub fn diagnostic_json(d: &Diagnostic, source: &SourceMap) -> Value {
    let location = source.locate(d);
    let file = source.file.display().to_string();
    json!({
        "severity": if d.severity == Severity::Error { "error" } else { "warning" },
        "code": d.code,
        "message": d.message,
        "edges": d.edges,
        "file": (!file.is_empty()).then_some(file),
        "line": location.as_ref().map(|l| l.line),
        "column": location.as_ref().map(|l| l.column),
        "help": d.help,
        "within": source.within(d).iter().map(|w| json!({
            "instance": w.instance,
            "file": w.location.file.display().to_string(),
            "line": w.location.line,
            "column": w.location.column,
        })).collect::<Vec<_>>(),
    })
}

/// The diagnostics with their file, line and column, and, for a valid model (`graph`),
/// its nodes, edges, tree, matrices, states and modes.
pub fn report_json(graph: Option<&Graph>, diagnostics: &[Diagnostic], source: &SourceMap) -> Value {
    let diagnostics: Vec<Value> = diagnostics
        .iter()
        .map(|d| diagnostic_json(d, source))
        .collect();
    let Some(graph) = graph else {
        return json!({ "valid": false, "diagnostics": diagnostics });
    };
    let model = &graph.model();
    let edges: Vec<Value> = model
        .edges
        .iter()
        .enumerate()
        .map(|(e, edge)| {
            json!({
                "id": edge.id,
                "name": edge.name,
                "type": edge.type_name,
                "kind": graph.kinds()[e],
                "domain": graph.domain_of_edge(e).name,
                "from": edge.from,
                "to": edge.to,
                "through": graph.edge_variable_name(e, VariableKind::Through),
                "across": graph.edge_variable_name(e, VariableKind::Across),
            })
        })
        .collect();
    let ids = |edges: &[usize]| {
        edges
            .iter()
            .map(|&e| model.edges[e].id.clone())
            .collect::<Vec<_>>()
    };
    let rows = |m: &crate::SignedMatrix| {
        (0..m.rows.len())
            .map(|r| m.dense_row(r))
            .collect::<Vec<_>>()
    };
    let states = |list: Vec<crate::State>| {
        list.into_iter()
            .map(|st| json!({ "name": st.name, "edge": model.edges[st.edge].id, "variable": st.variable }))
            .collect::<Vec<_>>()
    };
    let modes: Vec<Value> = graph
        .modes()
        .iter()
        .map(|mode| {
            let elements: serde_json::Map<String, Value> =
                mode.elements.iter().map(|(e, m)| (e.clone(), Value::from(m.clone()))).collect();
            json!({ "name": mode.name(), "elements": elements, "states": states(graph.states_in(mode)) })
        })
        .collect();
    json!({
        "valid": true,
        "model": model.name,
        "nodes": model.nodes.iter().enumerate().map(|(n, node)| json!({
            "name": node.name,
            "domain": node.domain,
            "datum": graph.components().iter().any(|c| c.datum == n),
        })).collect::<Vec<_>>(),
        "edges": edges,
        "tree": ids(&graph.tree().branches),
        "cotree": ids(&graph.tree().chords),
        "tree_pinned": graph.tree().pinned,
        "cutset_matrix": rows(&graph.matrices().cutset),
        "circuit_matrix": rows(&graph.matrices().circuit),
        "states": states(graph.states()),
        "modes": modes,
        "diagnostics": diagnostics,
    })
}
