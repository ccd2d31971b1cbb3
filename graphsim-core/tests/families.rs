//! The scalable families: valid at every size, with the states their structure implies,
//! and written as model files that read back the same.

use graphsim_core::families::{FAMILIES, family};
use graphsim_core::{check, parse_model, write_model};
use std::path::Path;

#[test]
fn every_family_checks_with_the_states_its_structure_implies() {
    for name in FAMILIES {
        for n in [1, 2, 7, 200] {
            let model = family(name, n).unwrap();
            let report = check(&model);
            let graph = report
                .graph
                .unwrap_or_else(|| panic!("{name} {n}: {:?}", report.diagnostics));
            assert!(report.diagnostics.is_empty(), "{name} {n}");
            let states = graph.states().len();
            let expected = if name.ends_with("rc-ladder") {
                n
            } else {
                2 * n
            };
            assert_eq!(states, expected, "{name} {n}");
            // A spanning tree: one branch fewer than the nodes.
            assert_eq!(graph.tree().branches.len(), model.nodes.len() - 1);
            let text = write_model(&model);
            let again = parse_model(Path::new("family.toml"), &text).model.unwrap();
            assert_eq!(again, model, "{name} {n} round trip");
        }
    }
    assert!(family("rc-ladder", 0).is_err());
    assert!(family("nope", 3).is_err());
}
