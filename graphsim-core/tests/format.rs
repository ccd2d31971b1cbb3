//! The model file format: reading, writing, and reading back.

mod common;

use common::*;
use graphsim_core::{InputFunction, parse_model, write_model};
use std::path::Path;

#[test]
fn every_shipped_model_round_trips() {
    for (path, _) in shipped_models() {
        let model = load_model(&path);
        let written = write_model(&model);
        let again = parse_model(Path::new("written.toml"), &written);
        assert!(
            again.diagnostics.is_empty(),
            "{}: {:?}\n{written}",
            path.display(),
            again.diagnostics
        );
        assert!(
            again.model.as_ref() == Some(&model),
            "{} reads back differently:\n{written}",
            path.display()
        );
        // And writing is a fixed point.
        assert_eq!(write_model(again.model.as_ref().unwrap()), written);
    }
}

#[test]
fn degrees_are_converted_to_radians() {
    let model = load_model(&models_dir().join("torque_converter.toml"));
    let alpha_t = model
        .parameters
        .iter()
        .find(|p| p.name == "alpha_t")
        .unwrap();
    assert_eq!(alpha_t.unit, "rad");
    assert!((alpha_t.value - (-58f64).to_radians()).abs() < 1e-15);
}

#[test]
fn scenario_inputs_are_read_as_functions_of_time() {
    let model = load_model(&models_dir().join("torque_converter.toml"));
    let forward = model
        .scenarios
        .iter()
        .find(|s| s.name == "paper-forward")
        .unwrap();
    assert_eq!(
        forward.inputs,
        [
            (
                "pump_torque".to_owned(),
                InputFunction::Ramp {
                    from: 200.0,
                    to: 510.0,
                    start: 0.0,
                    duration: 5.0
                }
            ),
            ("turbine_torque".to_owned(), InputFunction::Constant(-500.0)),
        ]
    );
    assert_eq!(forward.stop.when.as_deref(), Some("omega_s >= 80"));
    assert_eq!(forward.solver.rtol, 1e-5);
}

#[test]
fn integer_and_string_ids_are_the_same() {
    let text = "[model]\nname = \"m\"\n[parameters]\nR = { value = 1 }\n[nodes]\ng = \"electrical\"\na = \"electrical\"\n\
                [[edge]]\nid = 1\ntype = \"resistor\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"R\"\n\
                [[edge]]\nid = \"2\"\ntype = \"resistor\"\nfrom = \"a\"\nto = \"g\"\nvalue = 2.5\n";
    let loaded = parse_model(Path::new("m.toml"), text);
    assert!(loaded.diagnostics.is_empty(), "{:?}", loaded.diagnostics);
    let model = loaded.model.unwrap();
    assert_eq!(model.edges[0].id, "1");
    assert_eq!(model.edges[1].value.as_deref(), Some("2.5"));
}
