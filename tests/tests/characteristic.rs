//! The torque converter's steady characteristic, from the dynamic model's steady states
//! (generated code), against the spec's stall reference and physical facts.

use crate::common;

use common::{model, output};

use graphsim_core::sim::{
    CharacteristicMap, HybridSystem, RunSetup, Settings, SteadyProblem, characteristic, simulate,
    solve_steady,
};
use graphsim_generated::torque_converter;

fn ratios() -> Vec<f64> {
    (0..=100).map(|k| k as f64 * 0.01).collect()
}

fn map(input_speed: f64) -> (torque_converter::Simulator, CharacteristicMap) {
    let model = model("torque_converter");
    let mut system = torque_converter::Simulator::default();
    let map = characteristic(
        &mut system,
        model.characteristic.as_ref().unwrap(),
        input_speed,
        &ratios(),
    )
    .unwrap();
    (system, map)
}

fn within(value: f64, reference: f64, relative: f64, what: &str) {
    assert!(
        (value - reference).abs() <= relative * reference.abs(),
        "{what}: {value} is not within {relative:e} of {reference}"
    );
}

#[test]
fn stall_matches_the_reference() {
    let (system, map) = map(280.0);
    let stall = &map.points[0];
    assert_eq!(stall.speed_ratio, 0.0);
    within(
        output(&system, &stall.steady.outputs, "Q"),
        0.1191,
        1e-3,
        "stall Q",
    );
    within(stall.input_torque, 145.6, 1e-3, "stall pump torque");
    within(-stall.output_torque, 500.0, 1e-3, "stall turbine torque");
    within(stall.torque_ratio, 3.43, 2e-3, "stall torque ratio");
    assert_eq!(
        system.modes()[stall.steady.mode].element_mode("22"),
        Some("locked")
    );
}

#[test]
fn efficiency_peaks_below_one_and_the_coupling_point_is_where_the_stator_torque_changes_sign() {
    let (mut system, map) = map(280.0);
    let peak = map
        .points
        .iter()
        .map(|p| p.efficiency)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(peak > 0.8 && peak < 1.0, "peak efficiency {peak}");
    // One change of mode before the flow stops: locked to free stator.
    let &(coupling, from, to) = map.transitions.first().expect("a coupling point");
    assert_eq!(system.modes()[from].element_mode("22"), Some("locked"));
    assert_eq!(system.modes()[to].element_mode("22"), Some("free"));
    assert!(map.no_torque_from.is_some_and(|r| r > coupling));
    // The coupling point of the dynamic run (spec: speed ratio 0.745 at the unlock).
    assert!((coupling - 0.745).abs() < 0.005, "coupling at {coupling}");
    for p in &map.points {
        let tau_s = output(&system, &p.steady.outputs, "tau_s");
        if p.speed_ratio < coupling {
            assert!(
                tau_s > 0.0,
                "locked below the coupling point: tau_s = {tau_s}"
            );
            assert!(p.torque_ratio > 1.0);
        } else {
            // A free stator takes no torque: the fluid passes the pump's torque to the
            // turbine whole (momentum balance), and efficiency equals speed ratio.
            assert_eq!(tau_s, 0.0);
            within(p.torque_ratio, 1.0, 1e-9, "torque ratio above coupling");
            assert!(output(&system, &p.steady.outputs, "omega_s") >= 0.0);
        }
    }
    // Just past the coupling point a locked stator would have to pull backwards.
    let locked = from;
    let beyond = map
        .points
        .iter()
        .find(|p| p.speed_ratio > coupling)
        .unwrap();
    let states = &system.modes()[locked].states;
    let q: Vec<f64> = states
        .iter()
        .map(|s| output(&system, &beyond.steady.outputs, &s.name))
        .collect();
    let held: Vec<usize> = ["omega_p", "omega_t"]
        .iter()
        .map(|n| states.iter().position(|s| s.name == *n).unwrap())
        .collect();
    let forced = solve_steady(
        &mut system,
        &SteadyProblem::new(locked, held, vec![0, 1]),
        &q,
        &beyond.steady.inputs,
    )
    .unwrap();
    assert!(!forced.holds);
    assert!(output(&system, &forced.outputs, "tau_s") < 0.0);
}

/// Every steady term is quadratic in the speeds and Q, so torque ratio and capacity
/// factor do not depend on the input speed (the similarity that lets one map serve).
#[test]
fn the_map_does_not_depend_on_the_input_speed() {
    let (_, slow) = map(280.0);
    let (_, fast) = map(520.0);
    assert_eq!(slow.points.len(), fast.points.len());
    for (a, b) in slow.points.iter().zip(&fast.points) {
        within(b.torque_ratio, a.torque_ratio, 1e-8, "torque ratio");
        within(
            b.capacity_factor,
            a.capacity_factor,
            1e-8,
            "capacity factor",
        );
    }
    within(
        fast.transitions[0].0,
        slow.transitions[0].0,
        1e-9,
        "coupling point",
    );
}

/// A steady point is one the dynamics keep: started there with its torques, the
/// simulator stays there.
#[test]
fn steady_points_are_steady_under_simulation() {
    let (mut system, map) = map(280.0);
    for p in [&map.points[0], &map.points[40], &map.points[80]] {
        let torques = p.steady.inputs.clone();
        let inputs = move |_: f64, u: &mut [f64]| u.copy_from_slice(&torques);
        let setup = RunSetup::new(0.0, 0.2, p.steady.mode, p.steady.state.clone(), &inputs)
            .with_settings(
                Settings::new(graphsim_core::sim::Method::Dopri5, 1e-10, 1e-12)
                    .with_max_steps(100_000),
            );
        let run = simulate(&mut system, &setup).unwrap();
        let last = run.last();
        assert_eq!(last.mode, p.steady.mode);
        for (name, start) in system.modes()[p.steady.mode]
            .states
            .iter()
            .map(|s| s.name.clone())
            .zip(&p.steady.state)
        {
            let end = output(&system, last.outputs, &name);
            assert!(
                (end - start).abs() <= 1e-7 * start.abs().max(1.0),
                "{name} drifted from {start} to {end} at speed ratio {}",
                p.speed_ratio
            );
        }
    }
}
