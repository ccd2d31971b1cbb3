//! A model named in Rust keywords compiles (its parameters become raw-identifier fields)
//! and charges as an RC circuit does: v(t) = V (1 − e^(−t/RC)).

use graphsim_build_script_example::keywords;
use graphsim_core::sim::Simulation;

fn capacitor_voltage_at_the_end(params: keywords::Params) -> f64 {
    let model = keywords::model().unwrap().clone();
    let mut simulation = Simulation::new(keywords::Simulator::new(params), model);
    let run = simulation.run("charge").unwrap();
    run.final_value("async").unwrap()
}

#[test]
fn raw_identifier_fields_carry_the_parameters() {
    let p = keywords::Params::default();
    assert_eq!((p.r#type, p.r#fn, p.r#match, p.r#gen), (2.0, 0.5, 3.0, 1.0));
    assert_eq!((p.r, p.R, p.union), (1.0, 1.0, 0.0));
    let expected = p.r#match * (1.0 - (-3.0 / (p.r#type * p.r#fn)).exp());
    let v = capacitor_voltage_at_the_end(p);
    assert!((v - expected).abs() < 1e-8, "v = {v}, expected {expected}");
}

#[test]
fn names_that_differ_in_case_are_two_parameters() {
    let (mut p, mut q) = (keywords::Params::default(), keywords::Params::default());
    p.r = 2.0;
    q.R = 2.0;
    let (vp, vq) = (
        capacitor_voltage_at_the_end(p),
        capacitor_voltage_at_the_end(q),
    );
    // Either doubles the resistance: τ = 2 s.
    let expected = 3.0 * (1.0 - (-1.5_f64).exp());
    assert!(
        (vp - expected).abs() < 1e-8 && (vq - expected).abs() < 1e-8,
        "{vp} {vq}"
    );
}
