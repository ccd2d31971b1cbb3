//! `graphsim check`: validation and the structure the tree implies.

use crate::EXIT_BAD_INPUT;
use crate::input::{Context, read_and_check};
use graphsim_core::diagnostic::render;
use graphsim_core::{Graph, VariableKind};
use std::fmt::Write as _;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// A model file, or the name of a built-in model (torque_converter, rotational_msd, rlc_network).
    pub model: String,
    /// Print one JSON object instead of the readable summary.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &CheckArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let checked = read_and_check(context, &args.model);
    let valid = checked.is_valid();
    let (graph, diagnostics, loaded_source) = (checked.graph, checked.diagnostics, checked.source);
    if args.json {
        let out = graphsim_core::check::report_json(
            graph.as_ref().filter(|_| valid),
            &diagnostics,
            &loaded_source,
        );
        crate::outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        if let Some(graph) = graph.as_ref().filter(|_| valid) {
            crate::out!("{}", summary(graph));
        }
        let text = render(&diagnostics, Some(&loaded_source));
        if !text.is_empty() {
            crate::err!("{text}");
        }
        let errors = diagnostics.iter().filter(|d| d.is_error()).count();
        let warnings = diagnostics.len() - errors;
        if errors > 0 {
            crate::errln!(
                "{}: {errors} error(s), {warnings} warning(s); the model is not valid",
                loaded_source.file.display()
            );
        }
    }
    Ok(if valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

fn summary(graph: &Graph) -> String {
    let mut s = String::new();
    let model = graph.model();
    let _ = writeln!(s, "model {}: {}", model.name, model.description);
    for section in [domains, nodes, edges, tree, states, modes, matrices] {
        section(&mut s, graph);
    }
    s
}

/// The domains the graph uses, with their variables.
fn domains(s: &mut String, graph: &Graph) {
    let mut used: Vec<&str> = graph
        .components()
        .iter()
        .map(|c| c.domain.as_str())
        .collect();
    used.dedup();
    let _ = writeln!(s, "\ndomains:");
    for name in used {
        let d = graph.domains().get(name).expect("checked");
        let _ = writeln!(
            s,
            "  {:<14} through {} {} [{}], across {} {} [{}]",
            d.name,
            d.through.name,
            d.through.symbol,
            d.through.unit,
            d.across.name,
            d.across.symbol,
            d.across.unit
        );
    }
}

/// The nodes by connected subgraph, with each one's datum.
fn nodes(s: &mut String, graph: &Graph) {
    let model = graph.model();
    let _ = writeln!(
        s,
        "\nnodes: {} in {} connected subgraph(s)",
        model.nodes.len(),
        graph.components().len()
    );
    for c in graph.components() {
        let names: Vec<&str> = c
            .nodes
            .iter()
            .map(|&n| model.nodes[n].name.as_str())
            .collect();
        let _ = writeln!(
            s,
            "  {:<14} datum {:<4} {}",
            c.domain,
            model.nodes[c.datum].name,
            names.join(" ")
        );
    }
}

/// Every edge with its type, domain, ends and place in the tree.
fn edges(s: &mut String, graph: &Graph) {
    let model = graph.model();
    let _ = writeln!(s, "\nedges: {}", model.edges.len());
    let ends = |edge: &graphsim_core::model::Edge| format!("{}->{}", edge.from, edge.to);
    // Columns as wide as their longest entry (an instance's `stage[10].R` and
    // `stage[9].right->stage[10].right` too), at least as wide as their heading.
    let width = |longest: Option<usize>, least: usize| longest.unwrap_or(0).max(least);
    let id = width(model.edges.iter().map(|e| e.id.chars().count()).max(), 6);
    let kind = width(
        model
            .edges
            .iter()
            .map(|e| e.type_name.chars().count())
            .max(),
        22,
    );
    let between = width(
        model.edges.iter().map(|e| ends(e).chars().count()).max(),
        10,
    );
    let domains = (0..model.edges.len()).map(|e| graph.domain_of_edge(e).name.chars().count());
    let domain = width(domains.max(), 14);
    let _ = writeln!(
        s,
        "  {:<id$} {:<kind$} {:<domain$} {:<between$} {:<6} name",
        "id", "type", "domain", "from->to", "tree"
    );
    for (e, edge) in model.edges.iter().enumerate() {
        let place = if graph.tree().contains(e) {
            "branch"
        } else {
            "chord"
        };
        let _ = writeln!(
            s,
            "  {:<id$} {:<kind$} {:<domain$} {:<between$} {:<6} {}",
            edge.id,
            edge.type_name,
            graph.domain_of_edge(e).name,
            ends(edge),
            place,
            edge.name
        );
    }
}

/// The tree's branches and the cotree's chords.
fn tree(s: &mut String, graph: &Graph) {
    let model = graph.model();
    let ids = |edges: &[usize]| {
        edges
            .iter()
            .map(|&e| model.edges[e].id.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let origin = if graph.tree().pinned {
        "pinned in the model file"
    } else {
        "normal tree, chosen automatically"
    };
    let _ = writeln!(
        s,
        "\ntree ({origin}), {} branches: {}",
        graph.tree().branches.len(),
        ids(&graph.tree().branches)
    );
    let _ = writeln!(
        s,
        "cotree, {} chords: {}",
        graph.tree().chords.len(),
        ids(&graph.tree().chords)
    );
}

/// The states the tree implies.
fn states(s: &mut String, graph: &Graph) {
    let model = graph.model();
    let states = graph.states();
    let _ = writeln!(s, "\nstates the tree implies ({}):", states.len());
    for st in &states {
        let _ = writeln!(
            s,
            "  {:<10} {} variable of {} {}",
            st.name,
            st.variable.as_str(),
            if st.variable == VariableKind::Across {
                "branch"
            } else {
                "chord"
            },
            model.edges[st.edge].id
        );
    }
    // The tree alone cannot see that an ideal transformer ties two storage elements'
    // variables together (a vehicle's mass seen through the gears on the turbine): the
    // derivation then holds one of them, as `graphsim equations` shows.
    if model
        .transducers
        .iter()
        .any(|t| t.kind().is_some_and(|k| !k.value_may_vary()))
    {
        let _ = writeln!(
            s,
            "  (an ideal transformer between two of these makes one of them follow the other:              `graphsim equations` lists it as held)"
        );
    }
}

/// Each mode with its states.
fn modes(s: &mut String, graph: &Graph) {
    let modes = graph.modes();
    if modes.len() > 1 {
        let _ = writeln!(s, "\nmodes ({}):", modes.len());
        for mode in &modes {
            let names: Vec<String> = graph
                .states_in(mode)
                .into_iter()
                .map(|st| st.name)
                .collect();
            let _ = writeln!(
                s,
                "  {:<30} {} states: {}",
                mode.name(),
                names.len(),
                names.join(", ")
            );
        }
    }
}

/// The sizes of the fundamental matrices.
fn matrices(s: &mut String, graph: &Graph) {
    let _ = writeln!(
        s,
        "\ncutset matrix {}x{} and circuit matrix {}x{} ({} and {} nonzeros)",
        graph.matrices().cutset.rows.len(),
        graph.matrices().cutset.columns,
        graph.matrices().circuit.rows.len(),
        graph.matrices().circuit.columns,
        graph.matrices().cutset.nonzeros(),
        graph.matrices().circuit.nonzeros()
    );
}
