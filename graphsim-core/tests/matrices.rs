//! The fundamental matrices: by hand for the paper's Fig. 2, by the laws for every
//! shipped model and for random connected graphs.

mod common;

use common::*;
use graphsim_core::{Edge, ModelBuilder, check};
use proptest::prelude::*;

#[test]
fn fig2_tree_and_matrices_by_hand() {
    let graph = load_graph(&models_dir().join("rotational_msd.toml"));
    let ids: Vec<&str> = graph.model().edges.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["k1", "r2", "I3", "c4", "F5"]);
    // The paper: "the edge marked I3 can be considered as a tree ... the cotree would
    // include the edges k1, r, c4 and F5".
    assert_eq!(graph.tree().branches, [2]);
    assert_eq!(graph.tree().chords, [0, 1, 3, 4]);
    // Torques on the disk node: k1, r2, I3, c4 leave it, F5 enters it.
    // τk + τr + τI + τc − τF = 0.
    assert_eq!(graph.matrices().cutset.dense_row(0), [1, 1, 1, 1, -1]);
    // Each passive chord is parallel to I3 with the same orientation (ω_chord = ω_I3);
    // the driver points the other way (ω_F = −ω_I3).
    let circuit: Vec<Vec<i8>> = (0..4)
        .map(|r| graph.matrices().circuit.dense_row(r))
        .collect();
    assert_eq!(
        circuit,
        [
            vec![1, 0, -1, 0, 0],
            vec![0, 1, -1, 0, 0],
            vec![0, 0, -1, 1, 0],
            vec![0, 0, 1, 0, 1],
        ]
    );
    let states: Vec<String> = graph.states().into_iter().map(|s| s.name).collect();
    assert_eq!(states, ["omega", "tau_k"]);
    assert_fundamental_laws(&graph, 1);
}

#[test]
fn every_shipped_model_obeys_the_laws() {
    for (i, (path, graph)) in shipped_models().into_iter().enumerate() {
        eprintln!("{}", path.display());
        assert_fundamental_laws(&graph, i as u64 + 7);
    }
}

#[test]
fn torque_converter_keeps_the_paper_tree() {
    let graph = load_graph(&models_dir().join("torque_converter.toml"));
    let id = |e: usize| graph.model().edges[e].id.as_str();
    let tree: Vec<&str> = graph.tree().branches.iter().map(|&e| id(e)).collect();
    assert_eq!(
        tree,
        [
            "5", "15", "23", "1", "2", "8", "9", "10", "11", "12", "18", "19", "20", "25", "26",
            "27", "28"
        ]
    );
    let hydraulic_chords: Vec<&str> = graph
        .tree()
        .chords
        .iter()
        .filter(|&&e| graph.domain_of_edge(e).name == "hydraulic")
        .map(|&e| id(e))
        .collect();
    assert_eq!(hydraulic_chords, ["29"]);
    // One flow through the whole loop: every hydraulic branch's cutset is {branch, 29},
    // with the same orientation, so Q_branch = Q_29.
    let chord29 = graph.edge_index("29").unwrap();
    for (r, &b) in graph.tree().branches.iter().enumerate() {
        if graph.domain_of_edge(b).name == "hydraulic" {
            let row = &graph.matrices().cutset.rows[r];
            assert_eq!(row, &{
                let mut expected = vec![(b, 1), (chord29, -1)];
                expected.sort();
                expected
            });
        }
    }
    // The single hydraulic circuit sums all fifteen pressure drops.
    let r29 = graph
        .tree()
        .chords
        .iter()
        .position(|&c| c == chord29)
        .unwrap();
    let row = &graph.matrices().circuit.rows[r29];
    assert_eq!(row.len(), 15);
    assert!(row.iter().all(|&(_, s)| s == 1));
    // The pump node balance (cutset of branch 5): τ5 + τ6 + τ7 + τ3 − τ4 = 0 in
    // graphsim's orientation, where ports 3 and driver 4 point into the pump.
    let r5 = graph
        .tree()
        .branches
        .iter()
        .position(|&b| id(b) == "5")
        .unwrap();
    let mut signs: Vec<(&str, i8)> = graph.matrices().cutset.rows[r5]
        .iter()
        .map(|&(e, s)| (id(e), s))
        .collect();
    signs.sort();
    assert_eq!(signs, [("3", -1), ("4", -1), ("5", 1), ("6", 1), ("7", 1)]);
    let states: Vec<String> = graph.states().into_iter().map(|s| s.name).collect();
    assert_eq!(states, ["omega_p", "omega_t", "omega_s", "Q"]);
}

/// A random connected electrical graph where every node has at least two edges.
fn random_graph() -> impl Strategy<Value = (usize, Vec<(usize, usize, u8)>)> {
    (2usize..14).prop_flat_map(|n| {
        let spanning =
            proptest::collection::vec((any::<prop::sample::Index>(), any::<bool>(), 0u8..6), n - 1);
        let extra = proptest::collection::vec((0..n, 0..n, 0u8..6), 0..(2 * n));
        (Just(n), spanning, extra).prop_map(|(n, spanning, extra)| {
            let mut edges = Vec::new();
            for (k, (parent, flip, kind)) in spanning.into_iter().enumerate() {
                let child = k + 1;
                let parent = parent.index(child);
                edges.push(if flip {
                    (child, parent, kind)
                } else {
                    (parent, child, kind)
                });
            }
            edges.extend(extra.into_iter().filter(|(a, b, _)| a != b));
            let mut degree = vec![0; n];
            for &(a, b, _) in &edges {
                degree[a] += 1;
                degree[b] += 1;
            }
            for node in 0..n {
                if degree[node] < 2 {
                    let other = (node + 1) % n;
                    edges.push((node, other, 1));
                    degree[node] += 1;
                    degree[other] += 1;
                }
            }
            (n, edges)
        })
    })
}

const KINDS: [&str; 6] = [
    "resistor",
    "capacitor",
    "inductor",
    "resistor",
    "current_source",
    "voltage_source",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn random_graphs_obey_the_laws((n, edges) in random_graph()) {
        let mut builder = ModelBuilder::new("random").parameter("x", 1.0, "", "");
        for node in 0..n {
            builder = builder.node(&format!("n{node}"), "electrical");
        }
        for (i, &(a, b, kind)) in edges.iter().enumerate() {
            builder = builder.edge(Edge::new(&format!("e{i}"), KINDS[kind as usize], &format!("n{a}"), &format!("n{b}")).value("x"));
        }
        let model = builder.build();
        let report = check(&model);
        match &report.graph {
            Some(graph) => {
                // A normal tree: every across driver is a branch, no through driver is.
                for (e, edge) in graph.model().edges.iter().enumerate() {
                    if edge.type_name == "voltage_source" { prop_assert!(graph.tree().contains(e)); }
                    if edge.type_name == "current_source" { prop_assert!(!graph.tree().contains(e)); }
                }
                assert_fundamental_laws(graph, edges.len() as u64);
            }
            None => {
                // Only driver loops and driver cutsets may make a random graph invalid.
                for d in report.errors() {
                    prop_assert!(
                        d.code == "across-driver-loop" || d.code == "through-driver-cutset",
                        "unexpected {}: {}", d.code, d.message
                    );
                }
            }
        }
    }
}
