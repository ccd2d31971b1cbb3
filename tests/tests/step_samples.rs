//! A run that keeps its output grid alone (`Settings::without_step_samples`) takes the
//! same steps and gives the same grid, events and end to the bit as one that stores a
//! sample at every step; its samples are the start, the events' sides and the end. A
//! grid asked for by a scenario, an override or `--output-step` is such a run.

use crate::common;
use common::model;
use graphsim_core::check;
use graphsim_core::sim::{
    HybridSystem, InterpretedSystem, Overrides, RunSummary, Trajectory, plan, simulate,
};
use graphsim_generated::torque_converter;

fn both_ways(name: &str, scenario: &str, output_step: f64) -> [Trajectory; 2] {
    let model = model(name);
    let graph = check(&model).graph.expect("valid");
    let equations = graphsim_symbolic::derive(&graph).expect("derives");
    let mut system = InterpretedSystem::new(equations).expect("consistent");
    let plan = plan(&model, scenario, &system).expect("plans");
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let mut every = plan.setup(&inputs);
    every.settings = every.settings.with_output_step(output_step);
    let mut lean = plan.setup(&inputs);
    lean.settings = every.settings.without_step_samples();
    [every, lean].map(|setup| simulate(&mut system, &setup).expect("runs"))
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|x| x.to_bits()).collect()
}

fn assert_same_run(every: &Trajectory, lean: &Trajectory) {
    assert_eq!(
        (every.accepted_steps, every.rejected_steps),
        (lean.accepted_steps, lean.rejected_steps)
    );
    assert!(every.grid.len() > 10);
    assert_eq!(every.grid.len(), lean.grid.len());
    for (a, b) in every.grid.iter().zip(&lean.grid) {
        assert_eq!((a.t.to_bits(), a.mode), (b.t.to_bits(), b.mode));
        assert_eq!(bits(a.outputs), bits(b.outputs), "t = {}", a.t);
    }
    assert_eq!(every.events.len(), lean.events.len());
    for (a, b) in every.events.iter().zip(&lean.events) {
        assert_eq!((a.t.to_bits(), &a.kind), (b.t.to_bits(), &b.kind));
        assert_eq!(bits(&a.outputs), bits(&b.outputs));
    }
    let (a, b) = (every.last(), lean.last());
    assert_eq!((a.t.to_bits(), a.mode), (b.t.to_bits(), b.mode));
    assert_eq!(bits(a.outputs), bits(b.outputs));
    assert_eq!(
        bits(every.samples.first().unwrap().outputs),
        bits(lean.samples.first().unwrap().outputs)
    );
}

#[test]
fn a_run_without_guards_keeps_its_grid_and_end() {
    let [every, lean] = both_ways("rotational_msd", "step", 0.01);
    assert!(every.events.is_empty());
    assert_same_run(&every, &lean);
    assert!(every.samples.len() as u64 > every.accepted_steps);
    // The start and the end.
    assert_eq!(lean.samples.len(), 2);
}

#[test]
fn a_run_with_switches_and_a_stop_keeps_its_events() {
    let [every, lean] = both_ways("torque_converter", "paper-forward", 0.05);
    assert!(every.events.len() >= 2, "{:?}", every.events);
    assert_same_run(&every, &lean);
    // The start, and each event's sides (a switch's new mode enters with one more).
    assert!(
        lean.samples.len() <= 1 + 2 * lean.events.len(),
        "{}",
        lean.samples.len()
    );
    assert!(lean.samples.len() > lean.events.len());
}

/// The embedding API's `output_step` (Python's too) runs on the grid alone: the run that
/// also stores every step gives the same rows to the bit.
#[test]
fn a_grid_asked_for_by_an_override_keeps_no_sample_per_step() {
    let step = 0.05;
    let overridden =
        torque_converter::run_with("paper-forward", &Overrides::new().output_step(step))
            .expect("runs");
    let lean = overridden.trajectory();
    let model = torque_converter::model().expect("embedded");
    let mut system = torque_converter::Simulator::default();
    let plan = plan(model, "paper-forward", &system).expect("plans");
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let mut setup = plan.setup(&inputs);
    setup.settings = setup.settings.with_output_step(step);
    let every = simulate(&mut system, &setup).expect("runs");
    assert_same_run(&every, lean);
    assert!(every.samples.len() as u64 > every.accepted_steps);
    assert!(lean.samples.len() <= 1 + 2 * lean.events.len());
    assert_eq!(overridden.time().len(), every.grid.len());
}

/// A sweep's summary of a run (`Simulation::summary_with`, which keeps no sample per
/// step) is the summary of the whole run, and leaves the parameters as they were, also
/// when the run fails.
#[test]
fn a_summary_without_step_samples_is_the_whole_runs() {
    let mut simulation = torque_converter::simulation().expect("embedded");
    let nominal = simulation.system().parameters().to_vec();
    let changed = Overrides::new().parameter("Rp", 0.118);
    let summary = simulation
        .summary_with("paper-forward", &changed)
        .expect("runs");
    assert_eq!(simulation.system().parameters(), nominal.as_slice());
    let run = simulation
        .run_with("paper-forward", &changed)
        .expect("runs");
    assert_eq!(
        summary,
        RunSummary::of(simulation.system(), run.trajectory())
    );
    assert!(!summary.switches.is_empty(), "{summary:?}");
    let starved = changed.clone().max_steps(10);
    assert!(simulation.summary_with("paper-forward", &starved).is_err());
    assert_eq!(simulation.system().parameters(), nominal.as_slice());
}
