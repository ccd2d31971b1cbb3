//! Shared helpers for the core's integration tests.
#![allow(dead_code)]

use graphsim_core::{Graph, Model, check, parse_model};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// Every model file shipped in models/, read and checked.
pub fn shipped_models() -> Vec<(PathBuf, Graph)> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(models_dir())
        .expect("models/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    assert!(
        paths.len() >= 3,
        "models/ holds at least the three reference models"
    );
    paths
        .into_iter()
        .map(|p| {
            let graph = load_graph(&p);
            (p, graph)
        })
        .collect()
}

pub fn load_model(path: &Path) -> Model {
    let text = std::fs::read_to_string(path).expect("readable model");
    let loaded = parse_model(path, &text);
    assert!(loaded.diagnostics.is_empty(), "{:?}", loaded.diagnostics);
    loaded.model.expect("model")
}

pub fn load_graph(path: &Path) -> Graph {
    let report = check(&load_model(path));
    assert!(
        report.is_ok(),
        "{}: {}",
        path.display(),
        report.diagnostics_text()
    );
    report.graph.expect("valid")
}

pub fn to_f64(m: &DMatrix<i32>) -> DMatrix<f64> {
    m.map(f64::from)
}

/// Checks everything the fundamental matrices must satisfy for a graph:
/// Q·Bᵀ = 0, A·Bᵀ = 0, the cutset rows span the incidence rows' space, the ranks are
/// those of a spanning forest, and Kirchhoff's and Tellegen's laws hold for random
/// potentials and chord flows.
pub fn assert_fundamental_laws(graph: &Graph, seed: u64) {
    let q = to_f64(&graph.matrices().cutset.dense());
    let b = to_f64(&graph.matrices().circuit.dense());
    let a = to_f64(&graph.incidence());
    let a_reduced = to_f64(&graph.reduced_incidence());
    let n_edges = graph.model().edges.len();
    let n_branches = graph.tree().branches.len();
    assert_eq!(
        n_branches,
        graph.model().nodes.len() - graph.components().len(),
        "spanning forest size"
    );
    assert_eq!(n_branches + graph.tree().chords.len(), n_edges);
    assert_eq!((q.nrows(), q.ncols()), (n_branches, n_edges));
    assert_eq!((b.nrows(), b.ncols()), (n_edges - n_branches, n_edges));
    assert!((&q * b.transpose()).iter().all(|&x| x == 0.0), "Q Bᵀ = 0");
    assert!((&a * b.transpose()).iter().all(|&x| x == 0.0), "A Bᵀ = 0");
    assert!(
        q.iter()
            .chain(b.iter())
            .all(|&x| x == -1.0 || x == 0.0 || x == 1.0),
        "entries are -1, 0, 1"
    );
    // Each branch row of Q has its own +1; each chord row of B likewise.
    for (r, &br) in graph.tree().branches.iter().enumerate() {
        assert_eq!(q[(r, br)], 1.0);
        for (r2, &other) in graph.tree().branches.iter().enumerate() {
            if r2 != r {
                assert_eq!(q[(r, other)], 0.0, "Q is the identity on the branches");
            }
        }
    }
    for (r, &ch) in graph.tree().chords.iter().enumerate() {
        assert_eq!(b[(r, ch)], 1.0);
        for (r2, &other) in graph.tree().chords.iter().enumerate() {
            if r2 != r {
                assert_eq!(b[(r, other)], 0.0, "B is the identity on the chords");
            }
        }
    }
    let eps = 1e-9;
    assert_eq!(
        a_reduced.rank(eps),
        n_branches,
        "reduced incidence has full row rank"
    );
    assert_eq!(q.rank(eps), n_branches);
    assert_eq!(b.rank(eps), n_edges - n_branches);
    let stacked = DMatrix::from_fn(a_reduced.nrows() + q.nrows(), n_edges, |r, c| {
        if r < a_reduced.nrows() {
            a_reduced[(r, c)]
        } else {
            q[(r - a_reduced.nrows(), c)]
        }
    });
    assert_eq!(
        stacked.rank(eps),
        n_branches,
        "cutsets lie in the incidence row space"
    );

    // Random node potentials give across variables that satisfy every circuit; random
    // chord flows, extended by the cutsets, satisfy every node balance.
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut random = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let x = nalgebra::DVector::from_fn(graph.model().nodes.len(), |_, _| random());
    let across = a.transpose() * &x;
    assert!((&b * &across).amax() < 1e-12, "circuit law");
    let mut through = nalgebra::DVector::zeros(n_edges);
    for &c in &graph.tree().chords {
        through[c] = random();
    }
    for (r, &br) in graph.tree().branches.iter().enumerate() {
        let rest: f64 = graph
            .tree()
            .chords
            .iter()
            .map(|&c| q[(r, c)] * through[c])
            .sum();
        through[br] = -rest;
    }
    assert!((&a * &through).amax() < 1e-12, "node balances");
    assert!((&q * &through).amax() < 1e-12, "cutset law");
    assert!(across.dot(&through).abs() < 1e-12, "Tellegen");
}
