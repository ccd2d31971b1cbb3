//! `graphsim report` and `simulate --report`: one self-contained HTML file of a run, with
//! the model's summary, its graph, each mode's equations in MathML and an interactive plot
//! of every output. Nothing in it is fetched: uPlot (vendored, `vendor/uplot`), the page's
//! script and style, and the run's numbers are all inside.

use graphsim_core::Graph;
use graphsim_core::draw::escape;
use graphsim_core::equations::Equations;
use graphsim_core::sim::{EventKind, HybridSystem, Trajectory};
use std::fmt::Write as _;
use std::io::Write as _;

const UPLOT_JS: &str = include_str!("vendor/uplot/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("vendor/uplot/uPlot.min.css");
const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// `--report FILE.html`: an `.html` path that can be written.
pub fn check_path(path: &std::path::Path) -> Result<(), crate::output::Refused> {
    if path.extension().is_none_or(|e| e != "html") {
        return Err(crate::output::Refused::input(format!(
            "--report {}: a report is an .html file; name it so",
            path.display()
        )));
    }
    crate::output::check_file("--report", path)
}

/// The equations for a report: the interpreter's own when the run used it, else derived
/// now (symbolica, behind its lock); a failed derivation is reported.
pub fn equations_for(
    graph: &crate::input::ModelInput,
    source: &crate::input::SystemSource,
) -> Option<Equations> {
    if let crate::input::SystemSource::Interpreted(system) = source {
        return Some(system.equations().clone());
    }
    crate::symbolica_notice();
    let derived = graphsim_symbolic::derive(&graph.graph);
    graphsim_symbolic::release();
    match derived {
        Ok(equations) => Some(equations),
        Err(e) => {
            crate::input::derivation_failed(&e, &graph.source);
            None
        }
    }
}

/// `graphsim report`: a scenario's run as a report.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// The scenario to run, by name.
    #[arg(long)]
    pub scenario: String,
    /// Where to write the report.
    #[arg(short, long, default_value = "report.html")]
    pub out: std::path::PathBuf,
    #[command(flatten)]
    pub solver: crate::simulate::SolverArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
}

pub fn run(args: &ReportArgs) -> anyhow::Result<std::process::ExitCode> {
    crate::simulate::run(&crate::simulate::SimulateArgs {
        model: args.model.clone(),
        scenario: args.scenario.clone(),
        out: None,
        plot: None,
        solver: args.solver.clone(),
        interpreted: args.interpreted,
        check_power: false,
        repeat: 1,
        report: Some(args.out.clone()),
    })
}

/// What a run's report is made of.
pub struct RunReport<'a> {
    pub graph: &'a Graph,
    /// The derived equations, for the equations section (none: the section says so).
    pub equations: Option<&'a Equations>,
    pub scenario: &'a str,
    pub system: &'a dyn HybridSystem,
    pub trajectory: &'a Trajectory,
}

/// The whole page.
pub fn run_page(report: &RunReport<'_>) -> String {
    let model = report.graph.model();
    let description = model
        .scenarios
        .iter()
        .find(|s| s.name == report.scenario)
        .map(|s| s.description.as_str())
        .unwrap_or_default();
    let mut body = format!(
        "<header><h1>{} <span class=\"scenario\">scenario {}</span></h1><p>{}</p><p class=\"made\">{} — made by graphsim {}</p></header>\n",
        escape(&model.name),
        escape(report.scenario),
        escape(description),
        escape(&model.description),
        env!("CARGO_PKG_VERSION")
    );
    body.push_str("<nav><a href=\"#run\">Run</a> <a href=\"#graph\">Graph</a> <a href=\"#equations\">Equations</a> <a href=\"#summary\">Summary</a></nav>\n");
    body.push_str(&run_section(report));
    body.push_str(&graph_section(report.graph));
    body.push_str(&equations_section(report.equations));
    body.push_str(&summary_section(report.graph));
    page(&format!("{} — {}", model.name, report.scenario), &body)
}

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{UPLOT_CSS}\n{PAGE_CSS}</style>\n</head>\n<body>\n{body}<script>\n{UPLOT_JS}\n</script>\n<script>\n{PAGE_JS}</script>\n</body>\n</html>\n",
        escape(title)
    )
}

/// The rows a run's CSV has: its output grid when it has one, else every sample.
fn rows(trajectory: &Trajectory) -> &[graphsim_core::sim::Sample] {
    if trajectory.grid.is_empty() {
        &trajectory.samples
    } else {
        &trajectory.grid
    }
}

fn run_section(report: &RunReport<'_>) -> String {
    let system = report.system;
    let names = system.output_names();
    let units: Vec<String> = names
        .iter()
        .map(|n| crate::plots::unit_of(report.graph, n).unwrap_or_default())
        .collect();
    let samples = rows(report.trajectory);
    let mut columns: Vec<Vec<f64>> = vec![samples.iter().map(|s| s.t).collect()];
    for k in 0..names.len() {
        columns.push(samples.iter().map(|s| s.outputs[k]).collect());
    }
    columns.push(samples.iter().map(|s| s.mode as f64).collect());
    let states: Vec<String> = system.modes()[0]
        .states
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let shown: Vec<&String> = names.iter().filter(|n| states.contains(n)).collect();
    // The axes take the units of the shown series in the order they come.
    let mut shown_units: Vec<&str> = Vec::new();
    for i in shown
        .iter()
        .filter_map(|n| names.iter().position(|x| x == *n))
    {
        if !shown_units.contains(&units[i].as_str()) {
            shown_units.push(&units[i]);
        }
    }
    let unit_of_shown = |k: usize| shown_units.get(k).map(|u| (*u).to_owned());
    let left = unit_of_shown(0).unwrap_or_default();
    let right = unit_of_shown(1).unwrap_or_else(|| left.clone());
    let modes = system.modes();
    let events: Vec<serde_json::Value> = report
        .trajectory
        .events
        .iter()
        .map(|e| match &e.kind {
            EventKind::Switch { element, from, to } => serde_json::json!({
                "t": e.t, "kind": "switch", "element": element,
                "from": modes[*from].name, "to": modes[*to].name,
            }),
            _ => serde_json::json!({"t": e.t, "kind": "stop", "element": "", "from": "", "to": ""}),
        })
        .collect();
    let meta = serde_json::json!({
        "names": names, "units": units, "shown": shown, "left_unit": left, "right_unit": right,
        "modes": modes.iter().map(|m| m.name.clone()).collect::<Vec<_>>(),
        "events": events, "columns": columns.len(), "rows": samples.len(),
    });
    let mut out = String::from("<section id=\"run\"><h2>Run</h2>\n");
    out.push_str("<p class=\"help\">Drag across the plot to zoom in on a time span, turn the wheel to zoom about the cursor, drag with Shift held to pan, double-click or <button id=\"reset-zoom\" type=\"button\">reset</button> to see it all. Click a series in the legend to show or hide it; the legend reads the values at the cursor.</p>\n");
    out.push_str("<p class=\"axes\">left axis <select id=\"left-axis\"></select> right axis <select id=\"right-axis\"></select></p>\n<div id=\"run-plot\"></div>\n");
    out.push_str(&events_table(report));
    // `</` cannot appear inside a script element; JSON escapes it as `<\/`.
    let meta = serde_json::to_string(&meta)
        .unwrap_or_default()
        .replace("</", "<\\/");
    let _ = writeln!(
        out,
        "<script type=\"application/json\" id=\"run-meta\">{meta}</script>\n<script type=\"application/octet-stream\" id=\"run-data\">{}</script>\n</section>",
        encode_columns(&columns)
    );
    out
}

fn events_table(report: &RunReport<'_>) -> String {
    let modes = report.system.modes();
    let mut out = String::from(
        "<table class=\"events\"><caption>Mode switches and the stop</caption><tr><th>t [s]</th><th>event</th><th>from</th><th>to</th></tr>\n",
    );
    for e in &report.trajectory.events {
        let (what, from, to) = match &e.kind {
            EventKind::Switch { element, from, to } => (
                format!("{element} switches"),
                modes[*from].name.clone(),
                modes[*to].name.clone(),
            ),
            _ => (
                "the stop condition holds".to_owned(),
                String::new(),
                String::new(),
            ),
        };
        let _ = writeln!(
            out,
            "<tr><td>{:.6}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            e.t,
            escape(&what),
            escape(&from),
            escape(&to)
        );
    }
    out.push_str("</table>\n");
    out
}

/// Columns of float64 as the page reads them: each value's bits XORed with the previous
/// value's in its column (neighbouring samples share their sign, exponent and leading
/// digits, which then become zeros), little-endian bytes shuffled into planes of like
/// bytes, zlib-compressed, base64. Lossless: the page shows the run's own numbers.
pub fn encode_columns(columns: &[Vec<f64>]) -> String {
    let words: Vec<u64> = columns
        .iter()
        .flat_map(|column| {
            let bits = column.iter().map(|v| v.to_bits());
            let previous = std::iter::once(0).chain(column.iter().map(|v| v.to_bits()));
            bits.zip(previous).map(|(b, p)| b ^ p)
        })
        .collect();
    let count = words.len();
    let mut shuffled = vec![0u8; count * 8];
    for (i, w) in words.iter().enumerate() {
        for (b, byte) in w.to_le_bytes().iter().enumerate() {
            shuffled[b * count + i] = *byte;
        }
    }
    let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let packed = encoder
        .write_all(&shuffled)
        .and_then(|()| encoder.finish())
        .unwrap_or_default();
    base64(&packed)
}

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (k, &b)| n | u32::from(b) << (16 - 8 * k));
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * k) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn graph_section(graph: &Graph) -> String {
    format!(
        "<section id=\"graph\"><h2>Linear graph</h2>\n<p class=\"help\">Tree branches solid and heavy, chords dashed, transducers dotted; hover over a part for its details.</p>\n<div class=\"drawing\">{}</div></section>\n",
        graphsim_core::draw::svg(graph, None)
    )
}

fn equations_section(equations: Option<&Equations>) -> String {
    let mut out =
        String::from("<section id=\"equations\"><h2>Equations of each mode, M q̇ = f</h2>\n");
    let Some(equations) = equations else {
        out.push_str("<p>The equations were not derived for this report.</p></section>\n");
        return out;
    };
    for (k, mode) in equations.modes.iter().enumerate() {
        let open = if k == 0 { " open" } else { "" };
        let body = graphsim_core::mathml::mode_equations(mode).unwrap_or_else(|| {
            format!(
                "<p>{} states: more than {} are not written out here (`graphsim equations` prints them).</p>",
                mode.states.len(),
                graphsim_core::mathml::MAX_STATES
            )
        });
        let _ = writeln!(
            out,
            "<details class=\"mode\" data-mode=\"{name}\"{open}><summary>mode {name}</summary>{body}</details>",
            name = escape(&mode.name)
        );
    }
    out.push_str("</section>\n");
    out
}

fn summary_section(graph: &Graph) -> String {
    let model = graph.model();
    let mut out = String::from("<section id=\"summary\"><h2>Summary</h2>\n<ul>\n");
    for c in graph.components() {
        let _ = writeln!(
            out,
            "<li>{} subgraph: {} nodes, datum {}</li>",
            escape(&c.domain),
            c.nodes.len(),
            escape(&model.nodes[c.datum].name)
        );
    }
    let states: Vec<String> = graph.states().iter().map(|s| escape(&s.name)).collect();
    let _ = writeln!(out, "<li>states: {}</li>", states.join(", "));
    let modes: Vec<String> = graph.modes().iter().map(|m| escape(&m.name())).collect();
    let _ = writeln!(out, "<li>modes: {}</li>\n</ul>", modes.join("; "));
    out.push_str("<table class=\"edges\"><tr><th>edge</th><th>type</th><th>domain</th><th>from → to</th><th>tree</th><th>value</th></tr>\n");
    for (e, edge) in model.edges.iter().enumerate() {
        let place = if graph.tree().contains(e) {
            "branch"
        } else {
            "chord"
        };
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{} → {}</td><td>{place}</td><td><code>{}</code></td></tr>",
            escape(&edge.id),
            escape(&edge.type_name),
            escape(&graph.domain_of_edge(e).name),
            escape(&edge.from),
            escape(&edge.to),
            escape(edge.value.as_deref().unwrap_or(""))
        );
    }
    out.push_str("</table></section>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::base64;

    #[test]
    fn base64_as_the_standard_has_it() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }
}
