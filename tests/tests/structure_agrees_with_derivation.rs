//! Two paths to the same facts: the states and modes `graphsim check` reads off the tree
//! (graphsim-core, no algebra) and those the symbolic derivation ends with.

use graphsim_core::{check, read_model_file};
use std::path::Path;

#[test]
fn the_states_the_tree_implies_are_the_states_derived() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut count = 0;
    for entry in std::fs::read_dir(&models).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let loaded = read_model_file(&path);
        let graph = check(loaded.model.as_ref().unwrap()).graph.unwrap();
        let equations = graphsim_symbolic::derive(&graph).unwrap();
        let modes = graph.modes();
        assert_eq!(modes.len(), equations.modes.len(), "{}", path.display());
        for mode in &modes {
            let derived = equations
                .mode(&mode.name())
                .unwrap_or_else(|| panic!("{}: {}", path.display(), mode.name()));
            let structural: Vec<String> =
                graph.states_in(mode).into_iter().map(|s| s.name).collect();
            let symbolic: Vec<String> = derived.states.iter().map(|s| s.name.clone()).collect();
            // Ideal transformers can tie storage elements together, which the tree alone
            // does not see: the derivation holds those, and keeps the others in order.
            let held: Vec<String> = derived
                .fixed
                .iter()
                .map(|(s, _)| s.name.clone())
                .filter(|n| structural.contains(n))
                .collect();
            let kept: Vec<String> = structural
                .iter()
                .filter(|n| !held.contains(n))
                .cloned()
                .collect();
            assert_eq!(kept, symbolic, "{} mode {}", path.display(), mode.name());
            let has_transformer = graph
                .model()
                .transducers
                .iter()
                .any(|t| t.type_name == "transformer");
            assert!(
                held.is_empty() || has_transformer,
                "{} mode {}: held {held:?} without a transformer",
                path.display(),
                mode.name()
            );
        }
        count += 1;
    }
    assert!(count >= 3);
}
