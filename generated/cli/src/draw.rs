//! `graphsim draw`: the linear graph as SVG (laid out by graphsim) or DOT (for Graphviz).

use crate::EXIT_BAD_INPUT;
use crate::input::{Context, read_and_check};
use crate::output::{Refused, check_file, write_or_print};
use graphsim_core::Graph;
use graphsim_core::diagnostic::render;
use graphsim_core::states::Mode;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct DrawArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// Where to write the drawing: `.svg` or `.dot` (default: SVG on standard output).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Draw two-mode elements in this mode: its full name (`22=locked,flow=forward`) or
    /// some of its elements (`22=locked`); the first mode that has them is drawn.
    #[arg(long)]
    pub mode: Option<String>,
    /// DOT rather than SVG on standard output (a `.dot` file name implies it).
    #[arg(long)]
    pub dot: bool,
    /// Draw every instance of a component array; by default an array of more than three
    /// is drawn as its first and last instances and one box for those between (DOT always
    /// has every one).
    #[arg(long)]
    pub expand: bool,
}

pub fn run(args: &DrawArgs, context: &Context) -> anyhow::Result<ExitCode> {
    let dot = args.dot
        || args
            .out
            .as_ref()
            .is_some_and(|p| p.extension().is_some_and(|e| e == "dot"));
    let checked = read_and_check(context, &args.model);
    if let Some(path) = &args.out {
        let known = path.extension().is_some_and(|e| e == "svg" || e == "dot");
        if !known {
            return Ok(Refused::input(format!(
                "--out {}: the drawing is written as .svg or .dot; name the file so",
                path.display()
            ))
            .report());
        }
        if let Err(refused) = check_file("--out", path) {
            return Ok(refused.report());
        }
    }
    let valid = checked.is_valid();
    let text = render(&checked.diagnostics, Some(&checked.source));
    if !text.is_empty() {
        crate::err!("{text}");
    }
    let Some(graph) = checked.graph.filter(|_| valid) else {
        crate::errln!(
            "{}: the model is not valid; nothing drawn",
            checked.source.file.display()
        );
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    };
    let limits = context.limits();
    let whole = dot || args.expand;
    let edges = graphsim_core::draw::edges_drawn(&graph, whole) as u64;
    if let Err(over) = limits.check("drawn_edges", "the edges to draw", edges) {
        return Ok(Refused::input(over.to_string()).report());
    }
    let mode = match &args.mode {
        Some(name) => match mode_named(&graph, name) {
            Ok(mode) => Some(mode),
            Err(message) => return Ok(Refused::input(message).report()),
        },
        None => None,
    };
    let drawing = if dot {
        graphsim_core::draw::dot(&graph, mode.as_ref())
    } else if whole {
        graphsim_core::draw::svg_whole(&graph, mode.as_ref())
    } else {
        graphsim_core::draw::svg(&graph, mode.as_ref())
    };
    if let Err(e) = write_or_print(args.out.as_deref(), &drawing) {
        crate::errln!("error: {e}");
        return Ok(ExitCode::from(crate::EXIT_IO));
    }
    Ok(ExitCode::SUCCESS)
}

/// The first mode `name` names ([`graphsim_core::states::mode_matches`]).
fn mode_named(graph: &Graph, name: &str) -> Result<Mode, String> {
    let modes = graph.modes();
    modes
        .iter()
        .find(|m| m.is_named(name))
        .cloned()
        .ok_or_else(|| {
            let names: Vec<String> = modes.iter().map(Mode::name).collect();
            format!(
                "--mode {name}: no mode has that; the model's modes are {}",
                names.join("; ")
            )
        })
}
