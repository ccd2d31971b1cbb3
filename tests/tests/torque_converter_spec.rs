//! The torque converter's model file against the spec's restoration of the paper
//! (shared/spec/torque-converter.md, sections 1 and 4): edges, transducer pairs,
//! tree, parameters and initial state.

use graphsim_core::{EdgeKind, TransducerKind, check, read_model_file};
use std::path::Path;

fn graph() -> graphsim_core::Graph {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/torque_converter.toml");
    let loaded = read_model_file(&path);
    assert!(loaded.diagnostics.is_empty(), "{:?}", loaded.diagnostics);
    let report = check(loaded.model.as_ref().unwrap());
    assert!(report.is_ok(), "{}", report.diagnostics_text());
    report.graph.unwrap()
}

#[test]
fn edges_have_the_paper_numbers_and_roles() {
    let g = graph();
    let kind = |id: &str| g.kinds()[g.edge_index(id).unwrap_or_else(|| panic!("edge {id}"))];
    let domain = |id: &str| g.domain_of_edge(g.edge_index(id).unwrap()).name.clone();
    // Spec section 1, row by row.
    let table: &[(&str, EdgeKind, &str)] = &[
        ("3", EdgeKind::Port, "rotational"),
        ("4", EdgeKind::ThroughDriver, "rotational"),
        ("5", EdgeKind::AcrossStorage, "rotational"),
        ("6", EdgeKind::Joint, "rotational"),
        ("7", EdgeKind::Port, "rotational"),
        ("1", EdgeKind::ThroughStorage, "hydraulic"),
        ("2", EdgeKind::Port, "hydraulic"),
        ("8", EdgeKind::Loss, "hydraulic"),
        ("9", EdgeKind::Loss, "hydraulic"),
        ("10", EdgeKind::Port, "hydraulic"),
        ("13", EdgeKind::Port, "rotational"),
        ("14", EdgeKind::ThroughDriver, "rotational"),
        ("15", EdgeKind::AcrossStorage, "rotational"),
        ("16", EdgeKind::Joint, "rotational"),
        ("17", EdgeKind::Port, "rotational"),
        ("11", EdgeKind::ThroughStorage, "hydraulic"),
        ("12", EdgeKind::Port, "hydraulic"),
        ("18", EdgeKind::Loss, "hydraulic"),
        ("19", EdgeKind::Loss, "hydraulic"),
        ("20", EdgeKind::Port, "hydraulic"),
        ("21", EdgeKind::Port, "rotational"),
        ("22", EdgeKind::OneWayClutch, "rotational"),
        ("23", EdgeKind::AcrossStorage, "rotational"),
        ("24", EdgeKind::Port, "rotational"),
        ("25", EdgeKind::ThroughStorage, "hydraulic"),
        ("26", EdgeKind::Port, "hydraulic"),
        ("27", EdgeKind::Loss, "hydraulic"),
        ("28", EdgeKind::Loss, "hydraulic"),
        ("29", EdgeKind::Port, "hydraulic"),
    ];
    assert_eq!(g.model().edges.len(), table.len());
    for (id, k, d) in table {
        assert_eq!(kind(id), *k, "edge {id}");
        assert_eq!(&domain(id), d, "edge {id}");
    }
    assert_eq!(g.components().len(), 2, "two disconnected subgraphs");
}

#[test]
fn transducer_pairs_are_the_papers() {
    let g = graph();
    let mut pairs: Vec<(String, String, TransducerKind)> = g
        .model()
        .transducers
        .iter()
        .map(|t| (t.edges[0].clone(), t.edges[1].clone(), t.kind().unwrap()))
        .collect();
    pairs.sort();
    let mut expected: Vec<(String, String, TransducerKind)> = [
        ("3", "2", TransducerKind::ModulatedTransformer),
        ("7", "10", TransducerKind::InertialCoupling),
        ("13", "12", TransducerKind::ModulatedTransformer),
        ("17", "20", TransducerKind::InertialCoupling),
        ("21", "26", TransducerKind::ModulatedTransformer),
        ("24", "29", TransducerKind::InertialCoupling),
    ]
    .iter()
    .map(|(a, b, k)| ((*a).to_owned(), (*b).to_owned(), *k))
    .collect();
    expected.sort();
    assert_eq!(pairs, expected);
}

#[test]
fn parameters_and_initial_state_are_appendix_a() {
    let g = graph();
    let p = |name: &str| {
        g.model()
            .parameters
            .iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .value
    };
    let expected = [
        ("rho", 840.0),
        ("Ip", 0.106),
        ("It", 0.89),
        ("Is", 0.05),
        ("Rp", 0.115),
        ("Rt", 0.068),
        ("Rs", 0.088),
        ("Sp", 0.0003),
        ("St", 0.001),
        ("Ss", 0.001),
        ("Cf", 0.2),
        ("Csh", 1.0),
        ("L", 0.8),
        ("A", 0.01),
    ];
    for (name, value) in expected {
        assert_eq!(p(name), value, "{name}");
    }
    for (name, degrees) in [
        ("alpha_p", 0.0),
        ("alpha_t", -58.0),
        ("alpha_s", 65.0),
        ("beta_p", -16.0),
        ("beta_t", 48.0),
        ("beta_s", -30.0),
    ] {
        assert!((p(name) - f64::to_radians(degrees)).abs() < 1e-15, "{name}");
    }
    let forward = g
        .model()
        .scenarios
        .iter()
        .find(|s| s.name == "paper-forward")
        .unwrap();
    let initial: Vec<(&str, f64)> = forward
        .initial
        .iter()
        .map(|(n, v)| (n.as_str(), *v))
        .collect();
    assert_eq!(
        initial,
        [
            ("omega_p", 280.0),
            ("omega_t", 0.0),
            ("omega_s", 0.0),
            ("Q", 0.13)
        ]
    );
}
