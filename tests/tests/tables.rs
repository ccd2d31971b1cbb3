//! Scenario inputs from tables: a table of the paper's ramp reproduces the ramp's run, a
//! step table's jumps are sample times and its response is the closed form's, a run
//! beyond a table that does not hold is refused, and the driveline runs its throttle trace.

use crate::common;

use common::model;
use graphsim_core::sim::{Overrides, Simulation};
use graphsim_core::{InputFunction, InputTable, Interpolation, Model};
use graphsim_generated::{driveline, rotational_msd, torque_converter};

/// `model` with scenario `scenario`'s input `input` replaced by `function`.
fn with_input(mut model: Model, scenario: &str, input: &str, function: InputFunction) -> Model {
    let s = model
        .scenarios
        .iter_mut()
        .find(|s| s.name == scenario)
        .expect("the scenario");
    let (_, f) = s
        .inputs
        .iter_mut()
        .find(|(name, _)| name == input)
        .expect("the input");
    *f = function;
    model
}

fn table(times: &[f64], values: &[f64], interpolation: Interpolation, hold: bool) -> InputFunction {
    InputFunction::Table(InputTable::new(
        times.to_vec(),
        values.to_vec(),
        interpolation,
        hold,
    ))
}

#[test]
fn a_table_of_the_paper_ramp_reproduces_the_scenario_run() {
    let tc = model("torque_converter");
    let mut ramp = Simulation::new(torque_converter::Simulator::default(), tc.clone());
    let expected = ramp.run("paper-forward").expect("the scenario runs");
    // The scenario's pump torque: 200 N*m ramped to 510 N*m over 5 s, then held.
    let corners = table(
        &[0.0, 5.0, 60.0],
        &[200.0, 510.0, 510.0],
        Interpolation::Linear,
        false,
    );
    let tabled = with_input(tc, "paper-forward", "pump_torque", corners);
    let mut from_table = Simulation::new(torque_converter::Simulator::default(), tabled);
    let found = from_table.run("paper-forward").expect("the table runs");
    assert_eq!(found.time().len(), expected.time().len());
    for (a, b) in found.time().iter().zip(expected.time()) {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "t {a} against {b}"
        );
    }
    for name in expected.output_names() {
        let (a, b) = (
            found.output(name).unwrap_or(&[]),
            expected.output(name).unwrap_or(&[]),
        );
        let scale = b.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        let gap = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            gap <= 1e-9 * scale,
            "{name}: largest gap {gap:e} of {scale:e}"
        );
    }
    // Both runs step onto the ramp's corner at t = 5 s.
    assert!(found.time().contains(&5.0));
}

/// The disk of Fig. 2 from rest under a torque F(t): I θ'' + c θ' + k θ = F. Its response
/// to a unit step at t₀ is (1/k)(1 − e^{−ζω₀τ}(cos ω_d τ + ζω₀/ω_d sin ω_d τ)), τ = t − t₀,
/// and a piecewise constant F is the sum of its jumps' responses.
fn disk_twist(t: f64, jumps: &[(f64, f64)], i: f64, k: f64, c: f64) -> f64 {
    let w0 = (k / i).sqrt();
    let zeta = c / (2.0 * (k * i).sqrt());
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    jumps
        .iter()
        .filter(|(t0, _)| t >= *t0)
        .map(|(t0, size)| {
            let tau = t - t0;
            size / k
                * (1.0
                    - (-zeta * w0 * tau).exp()
                        * ((wd * tau).cos() + zeta * w0 / wd * (wd * tau).sin()))
        })
        .sum()
}

#[test]
fn a_step_table_jumps_at_sample_times_and_gives_the_closed_form_response() {
    let times = [0.0, 0.1, 2.0, 3.7];
    let values = [0.0, 1.0, -0.5, 0.25];
    let steps = table(&times, &values, Interpolation::Previous, true);
    let disk = with_input(model("rotational_msd"), "step", "F", steps);
    let (i, k, c) = (0.5, 20.0, 0.8);
    let mut simulation = Simulation::new(rotational_msd::Simulator::default(), disk);
    let run = simulation.run("step").expect("the table runs");
    for jump in &times[1..] {
        assert!(
            run.time().contains(jump),
            "no sample at the jump t = {jump}"
        );
    }
    let jumps: Vec<(f64, f64)> = (1..times.len())
        .map(|j| (times[j], values[j] - values[j - 1]))
        .collect();
    let theta = run.output("theta").expect("the twist");
    let mut worst = 0.0_f64;
    for (t, found) in run.time().iter().zip(theta) {
        worst = worst.max((found - disk_twist(*t, &jumps, i, k, c)).abs());
    }
    // rtol 1e-8, atol 1e-10 on a twist of about 0.05 rad: the closed form to 1e-7 rad.
    assert!(worst < 1e-7, "largest gap to the closed form {worst:e} rad");
}

#[test]
fn a_run_beyond_a_table_that_does_not_hold_is_refused() {
    let short = table(
        &[0.0, 5.0, 20.0],
        &[200.0, 510.0, 510.0],
        Interpolation::Linear,
        false,
    );
    let tc = with_input(
        model("torque_converter"),
        "paper-forward",
        "pump_torque",
        short,
    );
    let mut simulation = Simulation::new(torque_converter::Simulator::default(), tc);
    let refused = simulation
        .run_with("paper-forward", &Overrides::new().t_end(30.0))
        .expect_err("t = 30 is beyond the table");
    let message = refused.to_string();
    assert!(
        message.contains("`pump_torque`'s table covers t = 0 to 20"),
        "{message}"
    );
    assert!(message.contains("extrapolation = \"hold\""), "{message}");
    let within = simulation.run_with("paper-forward", &Overrides::new().t_end(15.0));
    assert!(within.is_ok(), "{within:?}");
}

#[test]
fn the_driveline_follows_its_throttle_trace() {
    let model = model("driveline");
    let scenario = model
        .scenarios
        .iter()
        .find(|s| s.name == "throttle-trace")
        .expect("the scenario");
    let Some((_, InputFunction::Table(trace))) =
        scenario.inputs.iter().find(|(n, _)| n == "throttle")
    else {
        panic!("the throttle is a table");
    };
    assert_eq!(trace.times.len(), 301);
    assert_eq!(trace.interpolation, Interpolation::Previous);
    let jumps: Vec<f64> = (1..trace.times.len())
        .filter(|&k| trace.values[k] != trace.values[k - 1])
        .map(|k| trace.times[k])
        .filter(|&t| t < 28.0)
        .collect();
    let trace = trace.clone();
    let mut simulation = Simulation::new(driveline::Simulator::default(), model);
    let run = simulation.run("throttle-trace").expect("the trace runs");
    for t in &jumps {
        assert!(
            run.time().contains(t),
            "no sample at the pedal's change at t = {t}"
        );
    }
    // Speed rises while the pedal is down and falls after the lift to coast at 22–23 s.
    let speed = run.output("speed_kmh").expect("speed");
    let at = |t: f64| speed[run.time().partition_point(|&x| x < t).min(speed.len() - 1)];
    assert!(
        at(8.0) > at(2.0) && at(22.0) > at(14.0),
        "{} {} {} {}",
        at(2.0),
        at(8.0),
        at(14.0),
        at(22.0)
    );
    assert!(
        at(28.0) < at(23.0),
        "coasting slows the car: {} then {}",
        at(23.0),
        at(28.0)
    );
    assert_eq!(run.time().last().copied(), Some(28.0));
    assert_eq!(trace.value_at(27.9), 0.0, "the pedal is up while it coasts");
}
