//! Property: the derived equations of a lossless network (capacitors and inductors, no
//! resistance, no sources) conserve the stored energy along a simulation, for random
//! connected graphs; and the energy the derivation reports is ½Σ C u² + ½Σ L i².

use graphsim_core::sim::{HybridSystem, InterpretedSystem, Method, RunSetup, Settings, simulate};
use graphsim_core::{Edge, ModelBuilder, check};
use proptest::prelude::*;

fn network() -> impl Strategy<Value = (usize, Vec<(usize, usize, bool, f64)>)> {
    (2usize..6).prop_flat_map(|n| {
        let spanning = proptest::collection::vec(
            (any::<prop::sample::Index>(), any::<bool>(), 0.5f64..2.0),
            n - 1,
        );
        let extra = proptest::collection::vec((0..n, 0..n, any::<bool>(), 0.5f64..2.0), 1..n + 2);
        (Just(n), spanning, extra).prop_map(|(n, spanning, extra)| {
            let mut edges: Vec<(usize, usize, bool, f64)> = spanning
                .into_iter()
                .enumerate()
                .map(|(k, (parent, capacitor, value))| {
                    (parent.index(k + 1), k + 1, capacitor, value)
                })
                .collect();
            edges.extend(extra.into_iter().filter(|(a, b, _, _)| a != b));
            let mut degree = vec![0; n];
            for &(a, b, _, _) in &edges {
                degree[a] += 1;
                degree[b] += 1;
            }
            for node in 0..n {
                if degree[node] < 2 {
                    edges.push((node, (node + 1) % n, node % 2 == 0, 1.0));
                    degree[(node + 1) % n] += 1;
                }
            }
            (n, edges)
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn lossless_networks_conserve_energy((n, edges) in network()) {
        let mut builder = ModelBuilder::new("lossless");
        for node in 0..n {
            builder = builder.node(&format!("n{node}"), "electrical");
        }
        for (k, &(a, b, capacitor, value)) in edges.iter().enumerate() {
            let name = format!("x{k}");
            builder = builder
                .parameter(&name, value * if capacitor { 1e-3 } else { 1e-2 }, "", "")
                .edge(Edge::new(&format!("e{k}"), if capacitor { "capacitor" } else { "inductor" }, &format!("n{a}"), &format!("n{b}")).value(&name));
        }
        let model = builder.build();
        let graph = check(&model).graph.expect("valid");
        let Ok(equations) = graphsim_symbolic::derive_with(&graph, graphsim_symbolic::Options::default().with_all_edge_variables()) else {
            // A graph whose storage is all dependent has no state of its own; skip it.
            return Ok(());
        };
        let mut system = InterpretedSystem::new(equations).expect("consistent equations");
        let states = system.modes()[0].states.len();
        prop_assume!(states > 0);
        let initial: Vec<f64> = (0..states).map(|i| 0.3 + 0.2 * i as f64).collect();
        let no_inputs = |_t: f64, _u: &mut [f64]| {};
        let setup = RunSetup::new(0.0, 0.5, 0, initial, &no_inputs)
            .with_settings(Settings::new(Method::Dopri5, 1e-10, 1e-13).with_max_steps(2_000_000));
        let trajectory = simulate(&mut system, &setup).expect("runs");
        let k = system.output_names().iter().position(|n| n == "stored_energy").expect("reported");
        let e0 = trajectory.samples.first().expect("a start sample").outputs[k];
        prop_assert!(e0 > 0.0);
        // The reported energy is the elements' own: ½ C u² for capacitors, ½ L i² for inductors.
        let names = system.output_names().to_vec();
        let at = |values: &[f64], n: &str| values[names.iter().position(|x| x == n).unwrap()];
        for s in trajectory.samples.iter().step_by(50) {
            let own: f64 = edges
                .iter()
                .enumerate()
                .map(|(k, &(_, _, capacitor, value))| {
                    if capacitor {
                        0.5 * value * 1e-3 * at(s.outputs, &format!("u_e{k}")).powi(2)
                    } else {
                        0.5 * value * 1e-2 * at(s.outputs, &format!("i_e{k}")).powi(2)
                    }
                })
                .sum();
            prop_assert!((own - s.outputs[k]).abs() <= 1e-12 * own.max(1e-300), "{} vs {}", own, s.outputs[k]);
        }
        for s in &trajectory.samples {
            prop_assert!((s.outputs[k] - e0).abs() <= 1e-7 * e0, "E drifts from {} to {} at t = {}", e0, s.outputs[k], s.t);
        }
    }
}
