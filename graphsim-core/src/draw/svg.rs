//! The SVG drawing: nodes as circles, edges as arrows (parallel ones fanned out as arcs),
//! transducers as dotted links between their ports, a legend, and a `<title>` on every
//! part for the hover text.

use super::collapse::{Collapsed, Group};
use super::layout::layout_collapsed;
use super::{Point, domain_colour, edge_tooltip, element_mode, escape, port_names};
use crate::graph::Graph;
use crate::model::ElementMode;
use crate::states::Mode;
use std::collections::HashMap;
use std::fmt::Write as _;

const NODE_RADIUS: f64 = 15.0;
/// How far apart parallel edges bow, at their middle.
const FAN: f64 = 28.0;
const MARGIN: f64 = 60.0;
/// Room above the drawing for the model's name.
const TITLE_HEIGHT: f64 = 60.0;
const LEGEND_HEIGHT: f64 = 70.0;

/// One edge's curve: from `start` to `end` through the quadratic Bézier control `bend`.
#[derive(Clone, Copy)]
struct Curve {
    start: Point,
    bend: Point,
    end: Point,
    /// Where along the curve its label goes: staggered within a bundle of parallel edges
    /// so that their labels do not sit on one another.
    label_at: f64,
}

impl Curve {
    /// The point of the label, on the curve.
    fn label_point(&self) -> Point {
        let t = self.label_at;
        let (a, b, c) = ((1.0 - t) * (1.0 - t), 2.0 * t * (1.0 - t), t * t);
        Point {
            x: a * self.start.x + b * self.bend.x + c * self.end.x,
            y: a * self.start.y + b * self.bend.y + c * self.end.y,
        }
    }
}

/// A label with a white halo under it, so it reads over the lines it crosses (drawn as
/// two texts: not every renderer knows `paint-order`).
fn label(x: f64, y: f64, style: &str, colour: &str, text: &str) -> String {
    let at = format!(
        "x=\"{x:.1}\" y=\"{y:.1}\" {style} text-anchor=\"middle\" dominant-baseline=\"middle\""
    );
    format!(
        "<text {at} fill=\"white\" stroke=\"white\" stroke-width=\"3.5\" stroke-linejoin=\"round\">{text}</text><text {at} fill=\"{colour}\">{text}</text>"
    )
}

/// `from` moved `by` towards `to`.
fn toward(from: Point, to: Point, by: f64) -> Point {
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let length = dx.hypot(dy).max(1e-9);
    Point {
        x: from.x + dx / length * by,
        y: from.y + dy / length * by,
    }
}

/// Each edge's curve: edges between the same two nodes bow apart symmetrically, and every
/// curve stops at the circles of its nodes.
fn curves(graph: &Graph, at: &[Point], view: &View) -> Vec<Curve> {
    let model = graph.model();
    let ends: Vec<(usize, usize)> = model
        .edges
        .iter()
        .map(|e| {
            (
                graph.node_index(&e.from).unwrap_or(0),
                graph.node_index(&e.to).unwrap_or(0),
            )
        })
        .collect();
    let mut bundles: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (e, &(a, b)) in ends.iter().enumerate() {
        if view.drawn[e] > 0 {
            let (a, b) = (view.collapsed.slot[a], view.collapsed.slot[b]);
            bundles.entry((a.min(b), a.max(b))).or_default().push(e);
        }
    }
    let mut offset = vec![(0.0, 0.5); ends.len()];
    for members in bundles.values() {
        let middle = (members.len() as f64 - 1.0) / 2.0;
        for (k, &e) in members.iter().enumerate() {
            let step = k as f64 - middle;
            offset[e] = (step * FAN, (0.5 + 0.1 * step).clamp(0.2, 0.8));
        }
    }
    ends.iter()
        .zip(&offset)
        .map(|(&(a, b), &(bow, label_at))| {
            let (low, high) = (at[a.min(b)], at[a.max(b)]);
            let (dx, dy) = (high.x - low.x, high.y - low.y);
            let length = dx.hypot(dy).max(1e-9);
            // Twice the bow at the control point puts the curve's middle at the bow.
            let bend = Point {
                x: (low.x + high.x) / 2.0 - dy / length * 2.0 * bow,
                y: (low.y + high.y) / 2.0 + dx / length * 2.0 * bow,
            };
            Curve {
                start: toward(at[a], bend, NODE_RADIUS),
                bend,
                end: toward(at[b], bend, NODE_RADIUS + 3.0),
                label_at,
            }
        })
        .collect()
}

/// The corners of the box that holds every node, every curve and every edge label.
fn bounds(graph: &Graph, at: &[Point], curves: &[Curve], view: &View) -> (Point, Point) {
    let mut low = Point {
        x: f64::INFINITY,
        y: f64::INFINITY,
    };
    let mut high = Point {
        x: f64::NEG_INFINITY,
        y: f64::NEG_INFINITY,
    };
    let mut take = |p: Point, reach_x: f64, reach_y: f64| {
        low.x = low.x.min(p.x - reach_x);
        low.y = low.y.min(p.y - reach_y);
        high.x = high.x.max(p.x + reach_x);
        high.y = high.y.max(p.y + reach_y);
    };
    for (n, p) in at.iter().enumerate() {
        let (across, down) = match view.collapsed.group_of(n) {
            Some(_) => (GROUP_WIDTH / 2.0 + 4.0, GROUP_HEIGHT / 2.0 + 4.0),
            None => node_reach(&graph.model().nodes[n].name),
        };
        take(*p, across, down);
    }
    for (e, c) in curves.iter().enumerate() {
        if view.drawn[e] == 0 {
            continue;
        }
        for k in 0..=8 {
            let on = Curve {
                label_at: f64::from(k) / 8.0,
                ..*c
            };
            take(on.label_point(), 0.0, 0.0);
        }
        let edge = graph.edge(e);
        let chars = edge.id.chars().count() + edge.type_name.chars().count() + 10;
        take(c.label_point(), 3.0 * chars as f64, 8.0);
    }
    (low, high)
}

/// The longest node name written inside its circle; longer ones go below it.
const NAME_INSIDE: usize = 3;

/// How far a node's drawing reaches from its centre, across and down: its circle, or the
/// name below it.
fn node_reach(name: &str) -> (f64, f64) {
    let chars = name.chars().count();
    if chars <= NAME_INSIDE {
        (NODE_RADIUS + 4.0, NODE_RADIUS + 4.0)
    } else {
        (
            (3.2 * chars as f64).max(NODE_RADIUS + 4.0),
            NODE_RADIUS + 18.0,
        )
    }
}

fn header(out: &mut String, graph: &Graph, width: f64, height: f64) {
    let name = escape(&graph.model().name);
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"Helvetica, Arial, sans-serif\">"
    );
    let _ = writeln!(out, "<title>The linear graph of {name}</title>");
    out.push_str("<defs>\n");
    for domain in graph.domains().iter() {
        let colour = domain_colour(graph, &domain.name);
        let _ = writeln!(
            out,
            "<marker id=\"arrow-{}\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerUnits=\"userSpaceOnUse\" markerWidth=\"11\" markerHeight=\"11\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\" fill=\"{colour}\"/></marker>",
            escape(&domain.name)
        );
    }
    out.push_str("</defs>\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    let _ = writeln!(
        out,
        "<text x=\"{:.0}\" y=\"28\" font-size=\"18\" font-weight=\"bold\">{name}</text>",
        MARGIN / 2.0
    );
}

fn edges(out: &mut String, graph: &Graph, mode: Option<&Mode>, curves: &[Curve], view: &View) {
    let model = graph.model();
    let ports = port_names(graph);
    for (e, edge) in model.edges.iter().enumerate() {
        if view.drawn[e] == 0 {
            continue;
        }
        let domain = &graph.domain_of_edge(e).name;
        let colour = domain_colour(graph, domain);
        let c = &curves[e];
        let (width, dash) = if graph.tree().contains(e) {
            (3.0, "")
        } else {
            (1.4, " stroke-dasharray=\"6 4\"")
        };
        let state = element_mode(graph, mode, e);
        let opacity = if state.is_some_and(ElementMode::carries_nothing) {
            0.45
        } else {
            1.0
        };
        let mut text = format!("{} {}", edge.id, edge.type_name);
        if let Some(m) = state {
            text.push_str(&format!(" ({})", m.name()));
        }
        if view.drawn[e] > 1 {
            text.push_str(&format!(" ×{}", view.drawn[e]));
        }
        let mut tip = edge_tooltip(graph, e);
        if let Some(port) = &ports[e] {
            tip.push_str(&format!("; {port}"));
        }
        let m = c.label_point();
        let _ = writeln!(
            out,
            "<g class=\"edge\" id=\"edge-{id}\" opacity=\"{opacity}\"><title>{tip}</title><path d=\"M{:.1},{:.1} Q{:.1},{:.1} {:.1},{:.1}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"{width}\"{dash} marker-end=\"url(#arrow-{domain})\"/>{lock}{text}</g>",
            c.start.x,
            c.start.y,
            c.bend.x,
            c.bend.y,
            c.end.x,
            c.end.y,
            id = escape(&edge.id),
            tip = escape(&tip),
            domain = escape(domain),
            text = label(m.x, m.y, "font-size=\"10\"", "#222", &escape(&text)),
            lock = if state.is_some_and(ElementMode::holds_across) {
                lock_bars(c, colour)
            } else {
                String::new()
            },
        );
    }
}

/// Two bars across a locked clutch's edge, a quarter of the way along it.
fn lock_bars(c: &Curve, colour: &str) -> String {
    let along = toward(c.start, c.end, 18.0);
    let (dx, dy) = (c.end.x - c.start.x, c.end.y - c.start.y);
    let length = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / length * 7.0, dx / length * 7.0);
    let (tx, ty) = (dx / length * 3.0, dy / length * 3.0);
    [-1.0, 1.0]
        .iter()
        .map(|s| {
            format!(
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{colour}\" stroke-width=\"2.5\"/>",
                along.x + s * tx - nx,
                along.y + s * ty - ny,
                along.x + s * tx + nx,
                along.y + s * ty + ny
            )
        })
        .collect()
}

/// Each transducer as a dotted link between the labels of its two port edges.
fn transducers(out: &mut String, graph: &Graph, curves: &[Curve], view: &View) {
    for t in &graph.model().transducers {
        let ports: Vec<usize> = t
            .edges
            .iter()
            .filter_map(|id| graph.edge_index(id))
            .filter(|&e| view.drawn[e] > 0)
            .collect();
        let [a, b] = ports[..] else {
            continue;
        };
        let (p, q) = (curves[a].label_point(), curves[b].label_point());
        let tip = format!(
            "transducer {} ({}): ports {} (a) and {} (b); {}; value = {}",
            t.id,
            t.type_name,
            t.edges[0],
            t.edges[1],
            t.kind().map(|k| k.terminal_equations()).unwrap_or_default(),
            t.value
        );
        let m = Point {
            x: (p.x + q.x) / 2.0,
            y: (p.y + q.y) / 2.0,
        };
        let _ = writeln!(
            out,
            "<g class=\"transducer\" id=\"transducer-{id}\"><title>{tip}</title><line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#8a2be2\" stroke-width=\"1.6\" stroke-dasharray=\"2 3\"/>{text}</g>",
            p.x,
            p.y,
            q.x,
            q.y,
            id = escape(&t.id),
            tip = escape(&tip),
            text = label(
                m.x,
                m.y,
                "font-size=\"10\" font-style=\"italic\"",
                "#8a2be2",
                &escape(&t.id)
            ),
        );
    }
}

/// Each component instance's nodes in a labelled box, behind the graph: the instance a
/// node is in is its name's first part (`first` of `first.disk`, `stage[3]` of
/// `stage[3].right`).
fn instances(out: &mut String, graph: &Graph, at: &[Point], view: &View) {
    let mut boxes: Vec<(&str, Point, Point)> = Vec::new();
    for (n, node) in graph.model().nodes.iter().enumerate() {
        let Some((instance, _)) = node.name.split_once('.') else {
            continue;
        };
        if view.collapsed.group_of(n).is_some() {
            continue;
        }
        let (across, down) = node_reach(&node.name);
        let (low, high) = (
            Point {
                x: at[n].x - across - 6.0,
                y: at[n].y - NODE_RADIUS - 22.0,
            },
            Point {
                x: at[n].x + across + 6.0,
                y: at[n].y + down + 6.0,
            },
        );
        match boxes.iter_mut().find(|(name, ..)| *name == instance) {
            Some((_, l, h)) => {
                (l.x, l.y) = (l.x.min(low.x), l.y.min(low.y));
                (h.x, h.y) = (h.x.max(high.x), h.y.max(high.y));
            }
            None => boxes.push((instance, low, high)),
        }
    }
    for (name, low, high) in boxes {
        let name = escape(name);
        let _ = writeln!(
            out,
            "<g class=\"instance\" id=\"instance-{name}\"><title>component instance {name}</title><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"8\" fill=\"#f4f6f8\" stroke=\"#8a94a0\" stroke-dasharray=\"5 3\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" font-style=\"italic\" fill=\"#5a6470\">{name}</text></g>",
            low.x,
            low.y,
            high.x - low.x,
            high.y - low.y,
            low.x + 6.0,
            low.y + 13.0,
        );
    }
}

fn nodes(out: &mut String, graph: &Graph, at: &[Point], view: &View) {
    let model = graph.model();
    let datums: Vec<usize> = graph.components().iter().map(|c| c.datum).collect();
    let mut boxed = Vec::new();
    for (n, node) in model.nodes.iter().enumerate() {
        if let Some(group) = view.collapsed.group_of(n) {
            if !boxed.contains(&group) {
                boxed.push(group);
                collapsed_box(out, group, at[n]);
            }
            continue;
        }
        let colour = domain_colour(graph, &node.domain);
        let p = at[n];
        let datum = datums.contains(&n);
        let r = NODE_RADIUS;
        let ring = if datum {
            format!(
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{:.1}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\"/>",
                p.x,
                p.y,
                r + 4.0
            )
        } else {
            String::new()
        };
        let what = if datum { ", datum" } else { "" };
        let described = if node.description.is_empty() {
            String::new()
        } else {
            format!(": {}", node.description)
        };
        let name = escape(&node.name);
        // Inside its instance's box a node is shown by its own name (`disk`, not
        // `first.disk`); its title keeps the whole.
        let own = crate::expr::split_qualified(&node.name).1;
        let shown = escape(own);
        let text = if own.chars().count() <= NAME_INSIDE {
            format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" font-weight=\"bold\" text-anchor=\"middle\" dominant-baseline=\"central\" fill=\"{colour}\">{shown}</text>",
                p.x, p.y
            )
        } else {
            label(
                p.x,
                p.y + r + 10.0,
                "font-size=\"11\" font-weight=\"bold\"",
                colour,
                &shown,
            )
        };
        let _ = writeln!(
            out,
            "<g class=\"node\" id=\"node-{name}\"><title>node {name} ({domain}{what}){described}</title>{ring}<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{r:.1}\" fill=\"white\" stroke=\"{colour}\" stroke-width=\"2\"/>{text}</g>",
            p.x,
            p.y,
            domain = escape(&node.domain),
            described = escape(&described),
        );
    }
}

fn legend(out: &mut String, graph: &Graph, top: f64) {
    let mut x = MARGIN / 2.0;
    let y = top + 20.0;
    let used: Vec<&str> = graph
        .components()
        .iter()
        .map(|c| c.domain.as_str())
        .collect();
    for domain in graph
        .domains()
        .iter()
        .filter(|d| used.contains(&d.name.as_str()))
    {
        let colour = domain_colour(graph, &domain.name);
        let _ = writeln!(
            out,
            "<circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"white\" stroke=\"{colour}\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"{colour}\">{}</text>",
            x,
            x + 10.0,
            y + 4.0,
            escape(&domain.name)
        );
        x += 30.0 + 7.0 * domain.name.len() as f64;
    }
    let y = y + 24.0;
    let samples = [
        ("tree branch", "stroke-width=\"3\"", "#444"),
        (
            "chord",
            "stroke-width=\"1.4\" stroke-dasharray=\"6 4\"",
            "#444",
        ),
        (
            "transducer",
            "stroke-width=\"1.6\" stroke-dasharray=\"2 3\"",
            "#8a2be2",
        ),
    ];
    let mut x = MARGIN / 2.0;
    for (what, style, colour) in samples {
        let _ = writeln!(
            out,
            "<line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{colour}\" {style}/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">{what}</text>",
            x + 30.0,
            x + 36.0,
            y + 4.0
        );
        x += 120.0;
    }
    let _ = writeln!(
        out,
        "<circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"white\" stroke=\"#444\"/><circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"9\" fill=\"none\" stroke=\"#444\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">datum</text>",
        x + 8.0,
        x + 8.0,
        x + 22.0,
        y + 4.0
    );
}

/// The size of the box a collapsed array's middle instances are drawn as.
const GROUP_WIDTH: f64 = 150.0;
const GROUP_HEIGHT: f64 = 46.0;

/// A collapsed array's middle instances: a box naming them and how many they are.
fn collapsed_box(out: &mut String, group: &Group, p: Point) {
    let array = escape(&group.array);
    let (first, last) = (group.first, group.last);
    let count = last - first + 1;
    let _ = writeln!(
        out,
        "<g class=\"collapsed\" id=\"collapsed-{array}\"><title>instances {array}[{first}] to {array}[{last}] of the array {array}, collapsed (graphsim draw --expand draws every one)</title><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{GROUP_WIDTH}\" height=\"{GROUP_HEIGHT}\" rx=\"8\" fill=\"#eef1f4\" stroke=\"#5a6470\" stroke-width=\"1.5\"/><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{GROUP_WIDTH}\" height=\"{GROUP_HEIGHT}\" rx=\"8\" fill=\"#f4f6f8\" stroke=\"#5a6470\" stroke-width=\"1.5\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" font-weight=\"bold\" text-anchor=\"middle\" fill=\"#3a4450\">{array}[{first}] … {array}[{last}]</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" font-style=\"italic\" text-anchor=\"middle\" fill=\"#5a6470\">{count} instances, collapsed</text></g>",
        p.x - GROUP_WIDTH / 2.0 + 4.0,
        p.y - GROUP_HEIGHT / 2.0 + 4.0,
        p.x - GROUP_WIDTH / 2.0,
        p.y - GROUP_HEIGHT / 2.0,
        p.x,
        p.y - 3.0,
        p.x,
        p.y + 13.0,
    );
}

/// What a drawing shows: where each node goes, and how many edges each drawn edge
/// stands for.
struct View {
    collapsed: Collapsed,
    drawn: Vec<usize>,
}

/// The graph as a self-contained SVG document; with `mode`, its two-mode elements drawn in
/// that mode (a locked clutch barred, a free one faded). An array of more than
/// [`super::EXPANDED`] instances is drawn as its first and last instances with one box
/// between them for the rest.
pub fn svg(graph: &Graph, mode: Option<&Mode>) -> String {
    drawing(graph, mode, Collapsed::arrays(graph))
}

/// [`svg`] with every instance of every array drawn.
pub fn svg_whole(graph: &Graph, mode: Option<&Mode>) -> String {
    drawing(graph, mode, Collapsed::none(graph))
}

fn drawing(graph: &Graph, mode: Option<&Mode>, collapsed: Collapsed) -> String {
    let view = View {
        drawn: collapsed.drawn_edges(graph),
        collapsed,
    };
    let mut at = layout_collapsed(graph, &view.collapsed, 0.0).positions;
    // The arcs and labels reach beyond the nodes: the page is fitted to all of them.
    let (low, high) = bounds(graph, &at, &curves(graph, &at, &view), &view);
    for p in &mut at {
        p.x += MARGIN / 2.0 - low.x;
        p.y += TITLE_HEIGHT - low.y;
    }
    let curves = curves(graph, &at, &view);
    let drawing_height = TITLE_HEIGHT + high.y - low.y;
    let width = (MARGIN + high.x - low.x).max(480.0);
    let height = drawing_height + LEGEND_HEIGHT;
    let mut out = String::new();
    header(&mut out, graph, width, height);
    instances(&mut out, graph, &at, &view);
    edges(&mut out, graph, mode, &curves, &view);
    transducers(&mut out, graph, &curves, &view);
    nodes(&mut out, graph, &at, &view);
    legend(&mut out, graph, drawing_height);
    out.push_str("</svg>\n");
    out
}
