//! The generated DC motor reaches the speed the motor equations give in steady state:
//! V = R i + K ω and K i = b ω, so ω = K V / (R b + K²).

use graphsim_build_script_example::dc_motor;
use graphsim_core::sim::{plan, simulate};

#[test]
fn the_motor_spins_up_to_its_steady_speed() {
    let model = graphsim_core::parse_model(
        std::path::Path::new("dc_motor.toml"),
        dc_motor::MODEL_SOURCE,
    )
    .model
    .unwrap();
    let mut motor = dc_motor::Simulator::default();
    let plan = plan(&model, "spin-up", &motor).unwrap();
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let run = simulate(&mut motor, &plan.setup(&inputs)).unwrap();
    let p = dc_motor::Params::default();
    let expected = p.K * p.V0 / (p.R * p.b + p.K * p.K);
    let omega = run.last().outputs[dc_motor::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "omega")
        .unwrap()];
    let current = run.last().outputs[dc_motor::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "i")
        .unwrap()];
    assert!(
        (omega - expected).abs() <= 1e-6 * expected,
        "omega = {omega}, expected {expected}"
    );
    assert!(
        (current - p.b * expected / p.K).abs() <= 1e-6 * current.abs(),
        "i = {current}"
    );
}
