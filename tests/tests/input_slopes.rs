//! Inputs followed along their slopes between breakpoints (what a scenario of constants,
//! steps, ramps and tables gives a run) make the run of inputs evaluated at every stage:
//! the same events at the same times and the same end, to far inside the tolerance.

use crate::common;
use common::model;
use graphsim_core::sim::{HybridSystem, Trajectory, plan, simulate};
use graphsim_generated::{driveline, torque_converter};

/// The run of `scenario` with the plan's slopes, and without them.
fn both_ways(system: &mut dyn HybridSystem, name: &str, scenario: &str) -> [Trajectory; 2] {
    let model = model(name);
    let plan = plan(&model, scenario, system).expect("plans");
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let followed = plan.setup(&inputs);
    assert!(
        followed.input_slopes.is_some(),
        "{scenario}'s inputs are affine"
    );
    let mut evaluated = plan.setup(&inputs);
    evaluated.input_slopes = None;
    [followed, evaluated].map(|setup| simulate(system, &setup).expect("runs"))
}

fn assert_same_run(followed: &Trajectory, evaluated: &Trajectory) {
    // The inputs differ by rounding alone, so the runs by far less than their tolerance.
    // An output undefined at the end (a speed ratio at rest) is so both ways.
    let close = |a: f64, b: f64| {
        (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    };
    assert_eq!(followed.events.len(), evaluated.events.len());
    for (a, b) in followed.events.iter().zip(&evaluated.events) {
        assert_eq!(a.kind, b.kind);
        assert!(close(a.t, b.t), "{:?} at {} and {}", a.kind, a.t, b.t);
    }
    let (a, b) = (followed.last(), evaluated.last());
    assert!(close(a.t, b.t), "ends at {} and {}", a.t, b.t);
    for (x, y) in a.outputs.iter().zip(b.outputs) {
        assert!(close(*x, *y), "an output ends at {x} and {y}");
    }
}

#[test]
fn the_paper_ramp_followed_along_its_slope_gives_the_evaluated_run() {
    let mut system = torque_converter::Simulator::default();
    let [followed, evaluated] = both_ways(&mut system, "torque_converter", "paper-forward");
    assert!(!followed.events.is_empty(), "the stator frees");
    assert_same_run(&followed, &evaluated);
}

#[test]
fn a_held_throttle_table_followed_gives_the_evaluated_run() {
    let mut system = driveline::Simulator::default();
    let [followed, evaluated] = both_ways(&mut system, "driveline", "throttle-trace");
    assert_same_run(&followed, &evaluated);
}
