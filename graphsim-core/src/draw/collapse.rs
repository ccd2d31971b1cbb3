//! Long component arrays drawn short: an array of more than [`EXPANDED`] instances shows
//! its first and last instances whole and the ones between as one box, so that the
//! drawing of a 10,000-stage ladder shows a stage and how the stages chain, not 10,000
//! circles. Every node keeps its index; a collapsed one is drawn at its box's place.

use crate::graph::Graph;
use std::collections::HashMap;

/// The most instances of an array drawn whole.
pub const EXPANDED: u64 = 3;

/// The instances of one array drawn as one box.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub array: String,
    pub first: u64,
    pub last: u64,
}

/// Where each node is drawn: at a place of its own or at its group's, a "slot".
#[derive(Debug, Clone)]
pub struct Collapsed {
    /// Each node's slot.
    pub slot: Vec<usize>,
    pub slots: usize,
    /// The groups, each with its slot.
    pub groups: Vec<(usize, Group)>,
}

/// `stage` and 3 of a node `stage[3].right`: the top-level array instance it is in.
fn array_instance(node: &str) -> Option<(&str, u64)> {
    let (instance, _) = node.split_once('.')?;
    let (array, index) = instance.strip_suffix(']')?.split_once('[')?;
    Some((array, index.parse().ok()?))
}

impl Collapsed {
    /// Every node drawn whole.
    pub fn none(graph: &Graph) -> Collapsed {
        let n = graph.model().nodes.len();
        Collapsed {
            slot: (0..n).collect(),
            slots: n,
            groups: Vec::new(),
        }
    }

    /// Every array of more than [`EXPANDED`] instances collapsed between its first and
    /// last.
    pub fn arrays(graph: &Graph) -> Collapsed {
        let nodes = &graph.model().nodes;
        let mut sizes: HashMap<&str, u64> = HashMap::new();
        for node in nodes {
            if let Some((array, index)) = array_instance(&node.name) {
                let size = sizes.entry(array).or_default();
                *size = (*size).max(index);
            }
        }
        let mut out = Collapsed {
            slot: Vec::with_capacity(nodes.len()),
            slots: 0,
            groups: Vec::new(),
        };
        let mut group_slot: HashMap<&str, usize> = HashMap::new();
        for node in nodes {
            let inside = array_instance(&node.name).filter(|(array, index)| {
                let size = sizes[array];
                size > EXPANDED && (2..size).contains(index)
            });
            let slot = match inside {
                Some((array, _)) => *group_slot.entry(array).or_insert_with(|| {
                    out.groups.push((
                        out.slots,
                        Group {
                            array: array.to_owned(),
                            first: 2,
                            last: sizes[array] - 1,
                        },
                    ));
                    out.slots += 1;
                    out.slots - 1
                }),
                None => {
                    out.slots += 1;
                    out.slots - 1
                }
            };
            out.slot.push(slot);
        }
        out
    }

    /// The group node `n` is drawn in, if any.
    pub fn group_of(&self, n: usize) -> Option<&Group> {
        let slot = self.slot[n];
        self.groups.iter().find(|(s, _)| *s == slot).map(|(_, g)| g)
    }

    /// For each edge, how many edges it stands for in the drawing: 0 for one not drawn
    /// (inside a group, or one of several between a group and the same slot, which the
    /// first of them stands for), else 1 or the count of those it stands for.
    pub fn drawn_edges(&self, graph: &Graph) -> Vec<usize> {
        let model = graph.model();
        let slot_of = |name: &str| graph.node_index(name).map_or(0, |n| self.slot[n]);
        let grouped = |slot: usize| self.groups.iter().any(|(s, _)| *s == slot);
        let mut drawn = vec![1; model.edges.len()];
        let mut first: HashMap<(usize, usize), usize> = HashMap::new();
        for (e, edge) in model.edges.iter().enumerate() {
            let (a, b) = (slot_of(&edge.from), slot_of(&edge.to));
            if a == b && grouped(a) {
                drawn[e] = 0;
            } else if grouped(a) || grouped(b) {
                match first.get(&(a.min(b), a.max(b))) {
                    Some(&k) => {
                        drawn[k] += 1;
                        drawn[e] = 0;
                    }
                    None => {
                        first.insert((a.min(b), a.max(b)), e);
                    }
                }
            }
        }
        drawn
    }
}

#[cfg(test)]
mod tests {
    use super::array_instance;

    #[test]
    fn only_a_top_level_array_instance_is_one() {
        assert_eq!(array_instance("stage[12].right"), Some(("stage", 12)));
        assert_eq!(array_instance("first.disk"), None);
        assert_eq!(array_instance("outer.stage[2].x"), None);
        assert_eq!(array_instance("n0"), None);
    }
}
