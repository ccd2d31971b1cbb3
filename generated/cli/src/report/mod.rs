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

/// A report's path: an `.html` file that can be written.
pub fn check_path(path: &std::path::Path) -> Result<(), crate::output::Refused> {
    if path.extension().is_none_or(|e| e != "html") {
        return Err(crate::output::Refused::input(format!(
            "{}: a report is an .html file; name it so",
            path.display()
        )));
    }
    crate::output::check_file("the report", path)
}

/// The equations for a report: the interpreter's own when the run used it, else derived
/// now as `context` says (symbolica, behind its lock); a failed derivation is reported.
pub fn equations_for(
    context: &crate::input::Context,
    graph: &crate::input::ModelInput,
    source: &crate::input::SystemSource,
) -> Option<Equations> {
    if let crate::input::SystemSource::Interpreted(system) = source {
        return Some(system.equations().clone());
    }
    crate::symbolica_notice();
    let options = context.derive(graphsim_symbolic::Options::default());
    let derived = graphsim_symbolic::derive_with(&graph.graph, options);
    graphsim_symbolic::release();
    match derived {
        Ok(equations) => Some(equations),
        Err(e) => {
            crate::input::derivation_failed(&e, &graph.source);
            None
        }
    }
}

/// Writes a run's report to `path`, its equations derived unless the run had them;
/// `false` when the run is too large to report or the derivation failed (either said why).
pub fn write_run_report(
    path: &std::path::Path,
    context: &crate::input::Context,
    graph: &crate::input::ModelInput,
    source: &crate::input::SystemSource,
    scenario: &str,
    system: &dyn HybridSystem,
    trajectory: &Trajectory,
) -> anyhow::Result<bool> {
    let values = trajectory.rows().len() as u64 * (system.output_names().len() as u64 + 2);
    let what = "the values the report would embed (samples times columns)";
    let limits = context.limits();
    if let Err(over) = limits.check("report_values", what, values) {
        crate::errln!("error: {over}; a coarser --output-step makes fewer samples");
        return Ok(false);
    }
    let Some(equations) = equations_for(context, graph, source) else {
        return Ok(false);
    };
    let page = run_page(&RunReport {
        graph,
        limits,
        equations: Some(&equations),
        scenario,
        system,
        trajectory,
    });
    crate::output::write_file(path, page.as_bytes())?;
    crate::outln!("wrote {}", path.display());
    Ok(true)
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
    #[command(flatten)]
    pub params: crate::simulate::ParamArgs,
    #[command(flatten)]
    pub changes: crate::simulate::ScenarioArgs,
    /// Run the equations IR through the interpreter even for a built-in model.
    #[arg(long)]
    pub interpreted: bool,
}

pub fn run(
    args: &ReportArgs,
    context: &crate::input::Context,
) -> anyhow::Result<std::process::ExitCode> {
    let simulate = crate::simulate::SimulateArgs {
        model: args.model.clone(),
        scenario: args.scenario.clone(),
        out: None,
        plot: None,
        solver: args.solver.clone(),
        params: args.params.clone(),
        changes: args.changes.clone(),
        interpreted: args.interpreted,
        check_power: false,
        repeat: 1,
        report: Some(args.out.clone()),
    };
    crate::simulate::run(&simulate, context)
}

/// What a run's report is made of.
pub struct RunReport<'a> {
    pub graph: &'a Graph,
    /// What bounds the expressions written out in MathML.
    pub limits: &'a graphsim_core::Limits,
    /// The derived equations, for the equations section (none: the section says so).
    pub equations: Option<&'a Equations>,
    pub scenario: &'a str,
    pub system: &'a dyn HybridSystem,
    pub trajectory: &'a Trajectory,
}

/// A sweep's report: its summary CSV, embedded whole (compressed), as a table that sorts
/// and a scatter of any two numeric columns.
pub fn sweep_page(graph: &Graph, scenario: &str, table: &str) -> String {
    let model = graph.model();
    let runs = table.lines().count().saturating_sub(1);
    let mut body = format!(
        "<header><h1>{} <span class=\"scenario\">sweep of scenario {}</span></h1><p>{runs} runs.</p><p class=\"made\">{} — made by graphsim {}</p></header>\n",
        escape(&model.name),
        escape(scenario),
        escape(&model.description),
        env!("CARGO_PKG_VERSION")
    );
    let _ = write!(
        body,
        "<section id=\"sweep\" data-sweep=\"sweep\"><h2>Runs</h2>\n<p class=\"help\">Click a column's heading to sort by it (again for the other way). The scatter plots any two numeric columns; drag to zoom, double-click to see it all.</p>\n<p class=\"axes\">x <select id=\"sweep-x\"></select> y <select id=\"sweep-y\"></select></p>\n<div id=\"sweep-plot\"></div>\n<div id=\"sweep-table\"></div>\n<script type=\"application/octet-stream\" id=\"sweep-data\">{}</script>\n</section>\n",
        packed(table.as_bytes())
    );
    body.push_str(&graph_section(graph));
    body.push_str(&summary_section(graph));
    page(&format!("{} — sweep of {scenario}", model.name), &body)
}

/// A steady characteristic's report: the map's curves with the mode changes marked, its
/// landmarks, the graph, the equations and the summary.
pub fn characteristic_page(
    graph: &Graph,
    equations: Option<&Equations>,
    system: &dyn HybridSystem,
    map: &graphsim_core::sim::CharacteristicMap,
    limits: &graphsim_core::Limits,
) -> String {
    let model = graph.model();
    let points = &map.points;
    let column =
        |f: fn(&graphsim_core::sim::CharacteristicPoint) -> f64| points.iter().map(f).collect();
    let curve = |name: &str, unit: &str, values: Vec<f64>| Curve {
        name: name.to_owned(),
        unit: unit.to_owned(),
        values,
    };
    let mut curves = vec![
        curve("torque_ratio", "1", column(|p| p.torque_ratio)),
        curve(
            "capacity_factor",
            "rpm/sqrt(N*m)",
            column(|p| p.capacity_factor),
        ),
        curve("efficiency", "1", column(|p| p.efficiency)),
        curve("input_torque", "N*m", column(|p| p.input_torque)),
        curve("output_torque", "N*m", column(|p| p.output_torque)),
    ];
    for (k, name) in system.output_names().iter().enumerate() {
        if curves.iter().all(|c| &c.name != name) && name != "speed_ratio" {
            let unit = crate::plots::unit_of(graph, name).unwrap_or_default();
            curves.push(curve(
                name,
                &unit,
                points.iter().map(|p| p.steady.outputs[k]).collect(),
            ));
        }
    }
    let modes = system.modes();
    let marks = map
        .transitions
        .iter()
        .map(|(ratio, from, to)| Mark {
            x: *ratio,
            kind: "switch",
            label: mode_change(&modes[*from], &modes[*to]),
        })
        .collect();
    let plot = Plot {
        id: "characteristic",
        x: curve("speed_ratio", "1", column(|p| p.speed_ratio)),
        curves,
        shown: vec![
            "torque_ratio".into(),
            "capacity_factor".into(),
            "efficiency".into(),
        ],
        marks,
        extra: vec![points.iter().map(|p| p.steady.mode as f64).collect()],
    };
    let mut body = format!(
        "<header><h1>{} <span class=\"scenario\">steady characteristic</span></h1><p>At input speed {} rad/s, {} speed ratios.</p><p class=\"made\">{} — made by graphsim {}</p></header>\n",
        escape(&model.name),
        map.input_speed,
        points.len(),
        escape(&model.description),
        env!("CARGO_PKG_VERSION")
    );
    body.push_str("<nav><a href=\"#characteristic\">Characteristic</a> <a href=\"#graph\">Graph</a> <a href=\"#equations\">Equations</a> <a href=\"#summary\">Summary</a></nav>\n");
    let _ = write!(
        body,
        "<section id=\"characteristic\" data-plot=\"characteristic\"><h2>Torque ratio, capacity factor and efficiency against speed ratio</h2>\n{}{}</section>\n",
        plot_section(&plot),
        landmarks_table(map, system)
    );
    body.push_str(&graph_section(graph));
    body.push_str(&equations_section(equations, limits));
    body.push_str(&summary_section(graph));
    page(&format!("{} — steady characteristic", model.name), &body)
}

/// What changes between two modes, element by element: `22 locked → free`.
fn mode_change(from: &graphsim_core::sim::ModeInfo, to: &graphsim_core::sim::ModeInfo) -> String {
    let changes: Vec<String> = from
        .elements
        .iter()
        .filter_map(|(element, before)| {
            let after = &to.elements.iter().find(|(e, _)| e == element)?.1;
            (after != before).then(|| format!("{element} {before} → {after}"))
        })
        .collect();
    changes.join(", ")
}

fn landmarks_table(
    map: &graphsim_core::sim::CharacteristicMap,
    system: &dyn HybridSystem,
) -> String {
    let modes = system.modes();
    let mut out = String::from(
        "<table class=\"landmarks\"><caption>Landmarks</caption><tr><th>where</th><th>speed ratio</th><th>torque ratio</th><th>capacity factor [rpm/sqrt(N*m)]</th><th>efficiency</th></tr>\n",
    );
    let row = |what: &str, p: &graphsim_core::sim::CharacteristicPoint| {
        format!(
            "<tr><td>{}</td><td>{:.6}</td><td>{:.6}</td><td>{:.4}</td><td>{:.6}</td></tr>\n",
            escape(what),
            p.speed_ratio,
            p.torque_ratio,
            p.capacity_factor,
            p.efficiency
        )
    };
    if let Some(first) = map.points.first() {
        out.push_str(&row("the first point (stall at ratio 0)", first));
    }
    for (ratio, from, to) in &map.transitions {
        let _ = writeln!(
            out,
            "<tr><td>mode change {} → {} (a converter's coupling point)</td><td>{ratio:.6}</td><td></td><td></td><td></td></tr>",
            escape(&modes[*from].name),
            escape(&modes[*to].name)
        );
    }
    if let Some(best) = map
        .points
        .iter()
        .filter(|p| p.efficiency.is_finite())
        .max_by(|a, b| a.efficiency.total_cmp(&b.efficiency))
    {
        out.push_str(&row("peak efficiency", best));
    }
    out.push_str("</table>\n");
    out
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
    body.push_str(&equations_section(report.equations, report.limits));
    body.push_str(&summary_section(report.graph));
    page(&format!("{} — {}", model.name, report.scenario), &body)
}

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{UPLOT_CSS}\n{PAGE_CSS}</style>\n</head>\n<body>\n{body}<script>\n{UPLOT_JS}\n</script>\n<script>\n{PAGE_JS}</script>\n</body>\n</html>\n",
        escape(title)
    )
}

/// One curve of a plot.
pub struct Curve {
    pub name: String,
    pub unit: String,
    pub values: Vec<f64>,
}

/// A place along a plot's x axis worth marking: a mode switch, the stop, a coupling point.
pub struct Mark {
    pub x: f64,
    pub kind: &'static str,
    pub label: String,
}

/// A plot section's content: the x values, the curves, which are shown at first, marks,
/// and columns carried along for the record (a run's mode index).
pub struct Plot {
    pub id: &'static str,
    pub x: Curve,
    pub curves: Vec<Curve>,
    pub shown: Vec<String>,
    pub marks: Vec<Mark>,
    pub extra: Vec<Vec<f64>>,
}

const PLOT_HELP: &str = "Drag across the plot to zoom in on a span, turn the wheel to zoom about the cursor, drag with Shift held to pan, double-click or reset to see it all. Click a series in the legend to show or hide it; the legend reads the values at the cursor.";

/// The plot's section body: controls, the chart's place, its meta and its data.
fn plot_section(plot: &Plot) -> String {
    let id = plot.id;
    // The axes take the units of the shown curves in the order they come.
    let mut shown_units: Vec<&str> = Vec::new();
    for c in plot.curves.iter().filter(|c| plot.shown.contains(&c.name)) {
        if !shown_units.contains(&c.unit.as_str()) {
            shown_units.push(&c.unit);
        }
    }
    let left = shown_units.first().copied().unwrap_or_default();
    let right = shown_units.get(1).copied().unwrap_or(left);
    let marks: Vec<serde_json::Value> = plot
        .marks
        .iter()
        .map(|m| serde_json::json!({"x": m.x, "kind": m.kind, "label": m.label}))
        .collect();
    let mut columns: Vec<&[f64]> = vec![&plot.x.values];
    columns.extend(plot.curves.iter().map(|c| c.values.as_slice()));
    columns.extend(plot.extra.iter().map(Vec::as_slice));
    let x_label = if plot.x.unit.is_empty() {
        plot.x.name.clone()
    } else {
        format!("{} [{}]", plot.x.name, plot.x.unit)
    };
    let meta = serde_json::json!({
        "x_label": x_label,
        "names": plot.curves.iter().map(|c| &c.name).collect::<Vec<_>>(),
        "units": plot.curves.iter().map(|c| &c.unit).collect::<Vec<_>>(),
        "shown": plot.shown, "left_unit": left, "right_unit": right, "marks": marks,
        "columns": columns.len(), "rows": plot.x.values.len(),
    });
    // `</` cannot appear inside a script element; JSON escapes it as `<\/`.
    let meta = serde_json::to_string(&meta)
        .unwrap_or_default()
        .replace("</", "<\\/");
    format!(
        "<p class=\"help\">{PLOT_HELP} <button id=\"{id}-reset\" type=\"button\">reset</button></p>\n<p class=\"axes\">left axis <select id=\"{id}-left\"></select> right axis <select id=\"{id}-right\"></select></p>\n<div id=\"{id}-plot\"></div>\n<script type=\"application/json\" id=\"{id}-meta\">{meta}</script>\n<script type=\"application/octet-stream\" id=\"{id}-data\">{}</script>\n",
        encode_columns(&columns)
    )
}

fn run_section(report: &RunReport<'_>) -> String {
    let system = report.system;
    let names = system.output_names();
    let samples = report.trajectory.rows();
    let curves: Vec<Curve> = names
        .iter()
        .enumerate()
        .map(|(k, name)| Curve {
            name: name.clone(),
            unit: crate::plots::unit_of(report.graph, name).unwrap_or_default(),
            values: samples.iter().map(|s| s.outputs[k]).collect(),
        })
        .collect();
    let states: Vec<String> = system.modes()[0]
        .states
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let marks = report
        .trajectory
        .events
        .iter()
        .map(|e| match &e.kind {
            EventKind::Switch { element, .. } => Mark {
                x: e.t,
                kind: "switch",
                label: element.clone(),
            },
            _ => Mark {
                x: e.t,
                kind: "stop",
                label: "stop".to_owned(),
            },
        })
        .collect();
    let plot = Plot {
        id: "run",
        x: Curve {
            name: "t".to_owned(),
            unit: "s".to_owned(),
            values: samples.iter().map(|s| s.t).collect(),
        },
        shown: names
            .iter()
            .filter(|n| states.contains(n))
            .cloned()
            .collect(),
        curves,
        marks,
        extra: vec![samples.iter().map(|s| s.mode as f64).collect()],
    };
    format!(
        "<section id=\"run\" data-plot=\"run\"><h2>Run</h2>\n{}{}</section>\n",
        plot_section(&plot),
        events_table(report)
    )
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
pub fn encode_columns(columns: &[&[f64]]) -> String {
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
    packed(&shuffled)
}

/// Bytes as the page reads them: zlib-compressed (best), base64.
fn packed(bytes: &[u8]) -> String {
    let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let compressed = encoder
        .write_all(bytes)
        .and_then(|()| encoder.finish())
        .unwrap_or_default();
    base64(&compressed)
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

fn equations_section(equations: Option<&Equations>, limits: &graphsim_core::Limits) -> String {
    let mut out =
        String::from("<section id=\"equations\"><h2>Equations of each mode, M q̇ = f</h2>\n");
    let Some(equations) = equations else {
        out.push_str("<p>The equations were not derived for this report.</p></section>\n");
        return out;
    };
    for (k, mode) in equations.modes.iter().enumerate() {
        let open = if k == 0 { " open" } else { "" };
        let body = graphsim_core::mathml::mode_equations(mode, limits).unwrap_or_else(|| {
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
    let used: Vec<&str> = graph
        .components()
        .iter()
        .map(|c| c.domain.as_str())
        .collect();
    for d in graph
        .domains()
        .iter()
        .filter(|d| used.contains(&d.name.as_str()))
    {
        let _ = writeln!(
            out,
            "<li>domain {}: through {} <code>{}</code> [{}], across {} <code>{}</code> [{}]</li>",
            escape(&d.name),
            escape(&d.through.name),
            escape(&d.through.symbol),
            escape(&d.through.unit),
            escape(&d.across.name),
            escape(&d.across.symbol),
            escape(&d.across.unit)
        );
    }
    let branches: Vec<String> = (0..model.edges.len())
        .filter(|&e| graph.tree().contains(e))
        .map(|e| escape(&model.edges[e].id))
        .collect();
    let _ = writeln!(out, "<li>tree branches: {}</li>", branches.join(", "));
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
