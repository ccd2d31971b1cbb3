//! A model's generated source is a function of the model alone: deriving other models
//! first in the same process (as a build script generating several does) changes
//! nothing. Its own test binary, so that nothing else has run before it.

use std::path::Path;

#[test]
fn the_source_does_not_depend_on_what_was_derived_before() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    // Shapes unlike the torque converter's: more edges than it has parameters, and the
    // other way round.
    let ladder = graphsim_core::families::rc_ladder(12);
    graphsim_codegen::generate_model(&ladder).unwrap();
    graphsim_codegen::generate(&models.join("rotational_msd.toml")).unwrap();
    graphsim_codegen::generate(&models.join("rlc_network.toml")).unwrap();
    let source = graphsim_codegen::generate(&models.join("torque_converter.toml")).unwrap();
    let snapshot = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/torque_converter.rs"),
    )
    .unwrap();
    let first_difference = snapshot
        .lines()
        .zip(source.lines())
        .position(|(a, b)| a != b);
    assert!(
        source == snapshot,
        "the torque converter's source, generated after three other models, differs from the snapshot from line {:?}",
        first_difference.map(|l| l + 1)
    );
}
