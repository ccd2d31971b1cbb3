//! A stiff model (time constants 1e-6 s and 1 s): the implicit method through the
//! derived Jacobian takes a few hundred steps where an explicit pair, held to its
//! stability limit, needs tens of thousands; both agree on the result.

use graphsim_core::sim::{InterpretedSystem, Method, RunSetup, Settings, simulate};
use graphsim_core::{Edge, ModelBuilder, check};

fn stiff_ladder() -> InterpretedSystem {
    let model = ModelBuilder::new("stiff_ladder")
        .parameter("R1", 1.0, "ohm", "")
        .parameter("C1", 1e-6, "F", "")
        .parameter("R2", 1000.0, "ohm", "")
        .parameter("C2", 1e-3, "F", "")
        .input("V", "V", "")
        .node("gnd", "electrical")
        .datum("gnd")
        .node("n0", "electrical")
        .node("n1", "electrical")
        .node("n2", "electrical")
        .edge(Edge::new("Vs", "voltage_source", "n0", "gnd").value("V"))
        .edge(Edge::new("R1", "resistor", "n0", "n1").value("R1"))
        .edge(Edge::new("C1", "capacitor", "n1", "gnd").value("C1"))
        .edge(Edge::new("R2", "resistor", "n1", "n2").value("R2"))
        .edge(Edge::new("C2", "capacitor", "n2", "gnd").value("C2"))
        .build();
    let graph = check(&model).graph.expect("valid");
    InterpretedSystem::new(graphsim_symbolic::derive(&graph).expect("derives"))
        .expect("consistent equations")
}

fn run(method: Method, rtol: f64) -> (Vec<f64>, u64) {
    let mut system = stiff_ladder();
    let slow = graphsim_core::sim::HybridSystem::output_names(&system)
        .iter()
        .position(|n| n == "u_C2")
        .unwrap();
    let inputs = |_t: f64, u: &mut [f64]| u[0] = 10.0;
    let setup = RunSetup::new(0.0, 0.2, 0, vec![0.0, 0.0], &inputs)
        .with_settings(Settings::new(method, rtol, 1e-9).with_max_steps(10_000_000));
    let t = simulate(&mut system, &setup).unwrap();
    // Slow capacitor first.
    let mut outputs = t.last().outputs.to_vec();
    outputs.swap(0, slow);
    (outputs, t.accepted_steps + t.rejected_steps)
}

#[test]
fn the_implicit_method_steps_over_the_fast_time_constant() {
    let (implicit, implicit_steps) = run(Method::Ros2, 1e-4);
    let (explicit, explicit_steps) = run(Method::Dopri5, 1e-6);
    assert!(
        implicit_steps * 20 < explicit_steps,
        "ROS2 {implicit_steps} steps, Dopri5 {explicit_steps} steps"
    );
    // The slow capacitor charges as 10 (1 − e^(−t/τ)) with τ ≈ (R1 + R2) C2 (the fast
    // node follows the source); at t = 0.2 s both methods agree closely.
    for (a, b) in implicit.iter().zip(&explicit) {
        assert!(
            (a - b).abs() <= 1e-3 * b.abs().max(1e-3),
            "{implicit:?} vs {explicit:?}"
        );
    }
    let u_c2 = implicit[0];
    let tau = (1.0 + 1000.0) * 1e-3;
    let expected = 10.0 * (1.0 - (-0.2f64 / tau).exp());
    assert!(
        (u_c2 - expected).abs() <= 1e-3 * expected,
        "u_C2 = {u_c2}, expected about {expected}"
    );
}

/// The stiff RC ladder family: four stages a million times faster than the rest. ROS2
/// steps over the microsecond time constants once they have settled; Dopri5 at a tight
/// tolerance is held to its stability limit (a step of about 1.6 µs) throughout. Both
/// agree.
#[test]
fn the_stiff_ladder_family_runs_implicitly_and_agrees_with_dopri5() {
    let model = graphsim_core::families::family("stiff-rc-ladder", 12).expect("a family");
    let fast = model
        .edges
        .iter()
        .filter(|e| e.value.as_deref() == Some("C_fast"))
        .count();
    assert_eq!(fast, 4, "four fast stages");
    let graph = check(&model).graph.expect("valid");
    let run = |method: Method, rtol: f64| {
        let mut system =
            InterpretedSystem::new(graphsim_symbolic::derive(&graph).expect("derives"))
                .expect("consistent equations");
        let inputs = |_t: f64, u: &mut [f64]| u[0] = 1.0;
        let setup = RunSetup::new(0.0, 0.2, 0, vec![0.0; 12], &inputs)
            .with_settings(Settings::new(method, rtol, rtol * 1e-3).with_max_steps(10_000_000));
        let t = simulate(&mut system, &setup).expect("runs");
        let steps = t.accepted_steps + t.rejected_steps;
        if matches!(method, Method::Ros2 | Method::Ros34pw2) {
            // Runs of steps of one size share a factorization of W.
            assert!(
                0 < t.factorizations && t.factorizations * 2 < steps,
                "{method}: {} factorizations in {steps} steps",
                t.factorizations
            );
        }
        (t.last().outputs.to_vec(), steps)
    };
    let (explicit, explicit_steps) = run(Method::Dopri5, 1e-10);
    let (implicit, implicit_steps) = run(Method::Ros2, 1e-6);
    assert!(
        implicit_steps * 10 < explicit_steps,
        "ROS2 {implicit_steps} steps, Dopri5 {explicit_steps}"
    );
    for (a, b) in implicit.iter().zip(&explicit) {
        // ROS2 is of second order: at rtol 1e-6 its error is some 1e-6 of the 1 V step.
        assert!((a - b).abs() <= 1e-5, "{implicit:?} vs {explicit:?}");
    }
    // The third-order method reaches 1e-6 of the step at a tighter tolerance in fewer
    // steps than ROS2 needs at the looser one.
    let (third, third_steps) = run(Method::Ros34pw2, 1e-7);
    assert!(
        third_steps < implicit_steps,
        "ROS34PW2 {third_steps} steps, ROS2 {implicit_steps}"
    );
    for (a, b) in third.iter().zip(&explicit) {
        assert!((a - b).abs() <= 1e-6, "{third:?} vs {explicit:?}");
    }
}
