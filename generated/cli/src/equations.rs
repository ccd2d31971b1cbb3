//! `graphsim equations`: the derived equations of every mode, as text, LaTeX or JSON.

use crate::EXIT_BAD_INPUT;
use crate::input::{Context, load_checked};
use graphsim_core::equations::{Direction, Equations, ModeEquations};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Text,
    Latex,
    Json,
}

#[derive(Debug, clap::Args)]
pub struct EquationsArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// Show one mode only, by name (e.g. `22=free,flow=forward`) or by its element modes (`free,forward`).
    #[arg(long)]
    pub mode: Option<String>,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Every edge's through and across variable as an output too.
    #[arg(long)]
    pub all_variables: bool,
}

pub fn run(args: &EquationsArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let Some(graph) = load_checked(context, &args.model) else {
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    let mut options = context.derive(graphsim_symbolic::Options::default());
    if args.all_variables {
        options = options.with_all_edge_variables();
    }
    crate::symbolica_notice();
    let derived = graphsim_symbolic::derive_with(&graph, options);
    // Printed into a pager, the equations must not keep every other derivation waiting.
    graphsim_symbolic::release();
    let equations = match derived {
        Ok(e) => e,
        Err(e) => return Ok(crate::input::derivation_failed(&e, &graph.source)),
    };
    let modes: Vec<&ModeEquations> = match &args.mode {
        None => equations.modes.iter().collect(),
        Some(wanted) => {
            let found: Vec<&ModeEquations> = equations
                .modes
                .iter()
                .filter(|m| matches_mode(m, wanted))
                .collect();
            if found.is_empty() {
                let names: Vec<&str> = equations.modes.iter().map(|m| m.name.as_str()).collect();
                crate::errln!(
                    "error: the model has no mode `{wanted}`; its modes are: {}",
                    names.join("; ")
                );
                return Ok(ExitCode::from(EXIT_BAD_INPUT));
            }
            found
        }
    };
    let text = match args.format {
        Format::Json => serde_json::to_string_pretty(&json_form(&equations, &modes))? + "\n",
        Format::Text => text_form(&equations, &modes),
        Format::Latex => latex_form(&modes),
    };
    crate::out!("{text}");
    Ok(ExitCode::SUCCESS)
}

fn matches_mode(mode: &ModeEquations, wanted: &str) -> bool {
    graphsim_core::states::mode_matches(&mode.name, &mode.elements, wanted)
}

fn json_form(equations: &Equations, modes: &[&ModeEquations]) -> Value {
    let parameters: Map<String, Value> = equations
        .parameters
        .iter()
        .map(|p| (p.name.clone(), json!(p.value)))
        .collect();
    let inputs: Vec<Value> = equations
        .inputs
        .iter()
        .map(|u| json!({ "name": u.name, "edge": u.edges.first(), "edges": u.edges }))
        .collect();
    let modes: Vec<Value> = modes
        .iter()
        .map(|m| {
            let elements: Map<String, Value> = m
                .elements
                .iter()
                .map(|(e, v)| (e.clone(), json!(v)))
                .collect();
            let outputs: Map<String, Value> = m
                .outputs
                .iter()
                .map(|o| (o.name.clone(), json!(o.expression)))
                .collect();
            let fixed: Map<String, Value> = m
                .fixed
                .iter()
                .map(|(s, v)| (s.name.clone(), json!(v)))
                .collect();
            json!({
                "name": m.name,
                "elements": elements,
                "states": m.states,
                "fixed": fixed,
                "mass_matrix": m.mass_matrix,
                "constant_mass": m.constant_mass,
                "rhs": m.rhs,
                "outputs": outputs,
                "guards": m.guards,
                "jacobian": m.jacobian,
                "mass_jacobian": m.mass_jacobian,
                "sensitivities": m.sensitivities,
            })
        })
        .collect();
    json!({
        "model": equations.model,
        "parameters": parameters,
        "inputs": inputs,
        "modes": modes,
    })
}

/// Up to this many states a mass matrix is shown whole; beyond, entry by entry.
const DENSE_DISPLAY: usize = 12;

fn text_form(equations: &Equations, modes: &[&ModeEquations]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {}: M(q) q' = f(q, u, t) in {} mode(s)",
        equations.model,
        equations.modes.len()
    );
    for m in modes {
        let names: Vec<&str> = m.states.iter().map(|st| st.name.as_str()).collect();
        let _ = writeln!(s, "\nmode {}", m.name);
        let _ = writeln!(s, "  states q = ({})", names.join(", "));
        for (st, v) in &m.fixed {
            let _ = writeln!(s, "  held: {} = {v}", st.name);
        }
        if m.states.len() <= DENSE_DISPLAY {
            let _ = writeln!(s, "  mass matrix M:");
            for row in m.mass_matrix.dense() {
                let _ = writeln!(s, "    [ {} ]", row.join(" | "));
            }
        } else {
            let _ = writeln!(
                s,
                "  mass matrix M, its {} entries that are not zero:",
                m.mass_matrix.entries.len()
            );
            for e in &m.mass_matrix.entries {
                let _ = writeln!(
                    s,
                    "    M[{}, {}] = {}",
                    names[e.row], names[e.column], e.expression
                );
            }
        }
        let _ = writeln!(s, "  right-hand side f:");
        for (name, f) in names.iter().zip(&m.rhs) {
            let _ = writeln!(s, "    ({name}): {f}");
        }
        let _ = writeln!(s, "  guards:");
        for g in &m.guards {
            let dir = match g.direction {
                Direction::Rising => "rises through 0",
                Direction::Falling => "falls through 0",
            };
            let _ = writeln!(
                s,
                "    {} -> {} when {} {dir}",
                g.element, g.to, g.expression
            );
        }
        let _ = writeln!(s, "  outputs:");
        for o in &m.outputs {
            let _ = writeln!(s, "    {} = {}", o.name, o.expression);
        }
    }
    s
}

fn latex_form(modes: &[&ModeEquations]) -> String {
    let mut s = String::new();
    for m in modes {
        let _ = writeln!(s, "% mode {}", m.name);
        let n = m.states.len();
        if n > DENSE_DISPLAY {
            // Too large for one matrix on a page: M entry by entry, then f row by row.
            let latex_name = |i: usize| m.states[i].name.replace('_', "\\_");
            for e in &m.latex_mass_matrix.entries {
                let _ = writeln!(
                    s,
                    "M_{{{},{}}} = {} \\\\",
                    latex_name(e.row),
                    latex_name(e.column),
                    e.expression
                );
            }
            for (i, f) in m.latex_rhs.iter().enumerate() {
                let _ = writeln!(s, "f_{{{}}} = {f} \\\\", latex_name(i));
            }
            continue;
        }
        let _ = writeln!(s, "\\begin{{equation}}\n\\begin{{bmatrix}}");
        for row in m.latex_mass_matrix.dense() {
            let _ = writeln!(s, "  {} \\\\", row.join(" & "));
        }
        let _ = writeln!(s, "\\end{{bmatrix}}\n\\begin{{bmatrix}}");
        for st in &m.states {
            let rate = graphsim_symbolic::latex_name(&format!("dot_{}", st.name));
            let _ = writeln!(s, "  {rate} \\\\");
        }
        let _ = writeln!(s, "\\end{{bmatrix}}\n=\n\\begin{{bmatrix}}");
        for f in &m.latex_rhs {
            let _ = writeln!(s, "  {f} \\\\");
        }
        let _ = writeln!(s, "\\end{{bmatrix}}\n\\end{{equation}}");
        let _ = n;
    }
    s
}
