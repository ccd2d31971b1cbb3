//! Where each node of a linear graph goes on the page.
//!
//! A force-directed layout (Fruchterman–Reingold): nodes repel, the nodes of an edge
//! attract, and so do the two port edges of each transducer, so that a shaft's spoke comes
//! to lie beside the stretch of fluid loop it drives. It starts from every connected
//! subgraph on a circle of its own and cools on a fixed schedule, so a model is drawn the
//! same on every run. Above [`FORCE_NODES`] nodes the quadratic repulsion is too slow and
//! the nodes go on a grid in their subgraphs' order instead.

use super::collapse::Collapsed;
use crate::graph::Graph;

/// The most nodes the force-directed layout takes.
pub const FORCE_NODES: usize = 400;

/// The distance the layout aims at between neighbours, in drawing units.
const SPACING: f64 = 90.0;

const ITERATIONS: usize = 400;

/// How many nodes' room a collapsed group's box takes.
const GROUP_SIZE: f64 = 2.0;

/// A position on the page.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    fn minus(self, other: Point) -> Point {
        Point {
            x: self.x - other.x,
            y: self.y - other.y,
        }
    }

    fn length(self) -> f64 {
        self.x.hypot(self.y)
    }
}

/// Node positions, by node index, all at least `margin` inside `width` × `height`.
#[derive(Debug, Clone)]
pub struct Layout {
    pub positions: Vec<Point>,
    pub width: f64,
    pub height: f64,
}

/// Two nodes that pull together, at a strength, towards a rest length.
struct Spring {
    a: usize,
    b: usize,
    strength: f64,
    rest: f64,
}

/// Pairs of nodes that pull together: the two ends of edges (once per pair of nodes, a
/// bundle of parallel edges resting longer so its arcs have room), and each transducer's
/// two port edges, end to end, at half the strength.
fn springs(graph: &Graph, slot: &[usize], size: &[f64]) -> Vec<Spring> {
    let model = graph.model();
    let ends = |e: usize| {
        let edge = graph.edge(e);
        (
            slot[graph.node_index(&edge.from).unwrap_or(0)],
            slot[graph.node_index(&edge.to).unwrap_or(0)],
        )
    };
    let mut bundles: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
    for e in 0..model.edges.len() {
        let (a, b) = ends(e);
        *bundles.entry((a.min(b), a.max(b))).or_default() += 1;
    }
    let mut out: Vec<Spring> = bundles
        .into_iter()
        .map(|((a, b), count)| Spring {
            a,
            b,
            strength: 1.0,
            rest: SPACING * (1.0 + 0.4 * (count as f64 - 1.0)) * size[a].max(size[b]),
        })
        .collect();
    for t in &model.transducers {
        let ports: Vec<usize> = t
            .edges
            .iter()
            .filter_map(|id| graph.edge_index(id))
            .collect();
        if let [p, q] = ports[..] {
            let ((a, b), (c, d)) = (ends(p), ends(q));
            for (a, b) in [(a, c), (b, d)] {
                out.push(Spring {
                    a,
                    b,
                    strength: 0.5,
                    rest: SPACING,
                });
            }
        }
    }
    out
}

/// Each connected subgraph's slots, each once, in the order of its nodes.
fn subgraph_slots(graph: &Graph, collapsed: &Collapsed) -> Vec<Vec<usize>> {
    let mut seen = vec![false; collapsed.slots];
    (graph.components().iter())
        .map(|component| {
            (component.nodes.iter())
                .map(|&n| collapsed.slot[n])
                .filter(|&s| !std::mem::replace(&mut seen[s], true))
                .collect()
        })
        .collect()
}

/// The starting positions of the slots: each connected subgraph on a circle, side by side.
fn start(subgraphs: &[Vec<usize>], n: usize) -> Vec<Point> {
    let mut positions = vec![Point { x: 0.0, y: 0.0 }; n];
    let mut left = 0.0;
    for slots in subgraphs {
        let count = slots.len().max(1) as f64;
        let radius = SPACING * count / std::f64::consts::TAU + SPACING / 2.0;
        for (k, &node) in slots.iter().enumerate() {
            let angle = std::f64::consts::TAU * k as f64 / count;
            positions[node] = Point {
                x: left + radius * (1.0 + angle.cos()),
                y: radius * (1.0 + angle.sin()),
            };
        }
        left += 2.0 * radius + SPACING;
    }
    positions
}

/// Fruchterman–Reingold from `positions`, cooling linearly; a slot of `size` s pushes
/// as s nodes would.
fn relax(positions: &mut [Point], springs: &[Spring], size: &[f64]) {
    let n = positions.len();
    let mut shift = vec![Point { x: 0.0, y: 0.0 }; n];
    for step in 0..ITERATIONS {
        let temperature = SPACING * (1.0 - step as f64 / ITERATIONS as f64) + 1.0;
        shift.iter_mut().for_each(|s| *s = Point { x: 0.0, y: 0.0 });
        for i in 0..n {
            for j in i + 1..n {
                let d = positions[i].minus(positions[j]);
                let distance = d.length().max(1.0);
                let push = SPACING * SPACING / distance / distance * size[i] * size[j];
                shift[i].x += d.x * push;
                shift[i].y += d.y * push;
                shift[j].x -= d.x * push;
                shift[j].y -= d.y * push;
            }
        }
        for &Spring {
            a,
            b,
            strength,
            rest,
        } in springs
        {
            if a == b {
                continue;
            }
            let d = positions[a].minus(positions[b]);
            // Fruchterman–Reingold's d²/k, with k the spring's rest length.
            let pull = strength * d.length() * SPACING / (rest * rest);
            shift[a].x -= d.x * pull;
            shift[a].y -= d.y * pull;
            shift[b].x += d.x * pull;
            shift[b].y += d.y * pull;
        }
        for (p, s) in positions.iter_mut().zip(&shift) {
            let length = s.length();
            if length > 0.0 {
                let moved = length.min(temperature);
                p.x += s.x / length * moved;
                p.y += s.y / length * moved;
            }
        }
    }
}

/// Large graphs: each subgraph's nodes in rows of a square grid, subgraphs one below the
/// other.
fn grid(subgraphs: &[Vec<usize>], n: usize) -> Vec<Point> {
    let mut positions = vec![Point { x: 0.0, y: 0.0 }; n];
    let mut top = 0.0;
    for slots in subgraphs {
        let columns = (slots.len() as f64).sqrt().ceil().max(1.0) as usize;
        for (k, &node) in slots.iter().enumerate() {
            positions[node] = Point {
                x: (k % columns) as f64 * SPACING,
                y: top + (k / columns) as f64 * SPACING,
            };
        }
        top += (slots.len().div_ceil(columns) as f64 + 1.0) * SPACING;
    }
    positions
}

/// The layout of `graph`'s nodes with `margin` around them.
pub fn layout(graph: &Graph, margin: f64) -> Layout {
    layout_collapsed(graph, &Collapsed::none(graph), margin)
}

/// The layout with each collapsed group of nodes at one place, its group's.
pub(crate) fn layout_collapsed(graph: &Graph, collapsed: &Collapsed, margin: f64) -> Layout {
    let n = collapsed.slots;
    let subgraphs = subgraph_slots(graph, collapsed);
    // A collapsed group's box is wider than a node: it keeps its neighbours further off.
    let mut size = vec![1.0; n];
    for (slot, _) in &collapsed.groups {
        size[*slot] = GROUP_SIZE;
    }
    let mut at = if n <= FORCE_NODES {
        let mut positions = start(&subgraphs, n);
        relax(
            &mut positions,
            &springs(graph, &collapsed.slot, &size),
            &size,
        );
        positions
    } else {
        grid(&subgraphs, n)
    };
    let min_x = at.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let min_y = at.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    for p in &mut at {
        p.x += margin - min_x;
        p.y += margin - min_y;
    }
    let width = at.iter().map(|p| p.x).fold(0.0, f64::max) + margin;
    let height = at.iter().map(|p| p.y).fold(0.0, f64::max) + margin;
    Layout {
        positions: collapsed.slot.iter().map(|&s| at[s]).collect(),
        width,
        height,
    }
}
