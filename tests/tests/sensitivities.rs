//! Forward sensitivities from the generated simulator, integrated with the states and
//! carried across mode switches by the jump conditions, against central finite
//! differences of whole runs with the parameter moved up and down.

use crate::common;

use common::model;

use graphsim_core::parse_model;
use graphsim_core::sim::{
    EventKind, HybridSystem, ParameterSensitivities, SensitivitySystem, Trajectory, plan,
    sensitivity_name, simulate,
};
use graphsim_generated::torque_converter;
use std::path::Path;

/// Runs a scenario tightly on a fixed grid; with `sensitivities` parameters the state
/// carries that many sensitivity blocks, all starting at zero.
fn run(
    system: &mut dyn HybridSystem,
    scenario: &str,
    step: f64,
    sensitivities: usize,
) -> Trajectory {
    let generated = torque_converter::Simulator::default();
    let mut plan = plan(&model("torque_converter"), scenario, &generated).unwrap();
    plan.settings.rtol = 1e-11;
    plan.settings.atol = 1e-11;
    plan.settings.output_step = Some(step);
    plan.settings.max_steps = 10_000_000;
    let n = plan.state.len();
    plan.state.resize(n * (1 + sensitivities), 0.0);
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    simulate(system, &plan.setup(&inputs)).unwrap()
}

fn column(system: &dyn HybridSystem, name: &str) -> usize {
    system
        .output_names()
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no output {name}"))
}

/// Checks every state's sensitivity to each parameter at every grid point at least
/// `clearance` seconds from a switch (a run with the parameter moved may sit on the
/// other side of it there), to `relative` of the finite difference plus `floor` of that
/// sensitivity's largest magnitude along the run (for where it passes through zero).
/// Returns the switch times and how many points after the first switch were checked.
fn check(
    scenario: &str,
    step: f64,
    clearance: f64,
    parameters: &[&str],
    [relative, floor]: [f64; 2],
) -> (Vec<f64>, usize) {
    let mut with_sensitivities = SensitivitySystem::new(
        Box::new(torque_converter::Simulator::default()),
        parameters,
        &graphsim_core::Limits::default(),
    )
    .unwrap();
    let derived = run(&mut with_sensitivities, scenario, step, parameters.len());
    let switches: Vec<f64> = derived
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Switch { .. }) && e.t > 0.0)
        .map(|e| e.t)
        .collect();
    assert!(!switches.is_empty(), "{scenario} switches mode");
    let plain = torque_converter::Simulator::default();
    let nominal = plain.parameters().to_vec();
    let mut after_first_switch = 0;
    for parameter in parameters {
        let p = column_of_parameter(&plain, parameter);
        let h = 1e-4 * nominal[p].abs();
        let shifted = |sign: f64| {
            let mut values = nominal.clone();
            values[p] += sign * h;
            let mut system = torque_converter::Simulator::default();
            system.set_parameters(&values).unwrap();
            run(&mut system, scenario, step, 0)
        };
        let (up, down) = (shifted(1.0), shifted(-1.0));
        // Grid points every run reached (a stop time moves with the parameter).
        let common = derived.grid.len().min(up.grid.len()).min(down.grid.len());
        for state in ["omega_p", "omega_t", "omega_s", "Q"] {
            let q = column(&plain, state);
            let s = column(&with_sensitivities, &sensitivity_name(state, parameter));
            let fd = |k: usize| {
                (up.grid.get(k).unwrap().outputs[q] - down.grid.get(k).unwrap().outputs[q])
                    / (2.0 * h)
            };
            let scale = (0..common).map(|k| fd(k).abs()).fold(0.0f64, f64::max);
            for k in 1..common {
                let t = derived.grid.get(k).unwrap().t;
                if switches.iter().any(|&ts| (t - ts).abs() < clearance) {
                    continue;
                }
                let value = derived.grid.get(k).unwrap().outputs[s];
                let tolerance = relative * fd(k).abs() + floor * scale;

                assert!(
                    (value - fd(k)).abs() <= tolerance,
                    "{scenario}: d({state})/d({parameter}) at t = {t}: derived {value}, finite differences {} (switches at {switches:?})",
                    fd(k)
                );
                if t > switches[0] {
                    after_first_switch += 1;
                }
            }
        }
    }
    (switches, after_first_switch)
}

fn column_of_parameter(system: &dyn HybridSystem, name: &str) -> usize {
    system
        .parameter_names()
        .iter()
        .position(|n| n == name)
        .unwrap()
}

#[test]
fn paper_forward_sensitivities_agree_with_finite_differences_across_the_coupling_point() {
    let (switches, after) = check(
        "paper-forward",
        0.5,
        0.05,
        &["Rp", "alpha_s", "It"],
        [1e-4, 1e-7],
    );
    assert!(
        (switches[0] - 7.86).abs() < 0.05,
        "the stator unlocks at {switches:?}"
    );
    assert!(after > 50, "{after} points after the coupling point");
}

/// Here the flow reverses again and again. The sensitivities swing through zero between
/// reversals, and the grid samples come from the steps' cubic dense output, so the floor
/// is a few millionths of each sensitivity's largest magnitude.
#[test]
fn engine_braking_sensitivities_agree_with_finite_differences_across_flow_reversals() {
    let (switches, after) = check(
        "engine-braking",
        0.02,
        0.005,
        &["Cf", "Csh", "Ip"],
        [1e-4, 3e-6],
    );
    assert!(switches.len() >= 5, "switches at {switches:?}");
    assert!(after > 100, "{after} points after the first reversal");
}

/// A disk driven by a constant torque whose damping changes when its speed passes a
/// threshold: ω̇ jumps at the switch, and the switch time moves with the parameters.
/// The derived sensitivities (interpreted path) against the closed-form solution,
/// differentiated by central differences.
const SWITCHED_DAMPER: &str = r#"
[model]
name = "switched_damper"

[parameters]
J = { value = 0.5, unit = "kg*m^2" }
b_low = { value = 0.2, unit = "N*m*s/rad" }
b_high = { value = 1.5, unit = "N*m*s/rad" }
w_c = { value = 4, unit = "rad/s" }

[inputs]
T = { unit = "N*m" }

[nodes]
g = { domain = "rotational", datum = true }
a = "rotational"

[[edge]]
id = "J1"
type = "inertia"
from = "a"
to = "g"
value = "J"

[[edge]]
id = "b2"
type = "damper"
from = "a"
to = "g"
value = "b"

[[edge]]
id = "T3"
type = "torque_driver"
from = "g"
to = "a"
value = "T"

[[switch]]
name = "regime"
condition = "omega - w_c"
modes = ["fast", "slow"]

[coefficients.b]
switch = "regime"
fast = "b_high"
slow = "b_low"

[variables]
omega = { edge = "J1", variable = "across" }

[scenarios.spin-up]
inputs = { T = 2 }
initial = { omega = 0 }
modes = { regime = "slow" }
stop = { t_end = 3 }
"#;

/// ω(t) of the switched damper in closed form.
fn switched_damper_speed(t: f64, [j, b_low, b_high, w_c, torque]: [f64; 5]) -> f64 {
    let switch_time = -(j / b_low) * (1.0 - b_low * w_c / torque).ln();
    if t < switch_time {
        (torque / b_low) * (1.0 - (-b_low * t / j).exp())
    } else {
        torque / b_high + (w_c - torque / b_high) * (-b_high * (t - switch_time) / j).exp()
    }
}

#[test]
fn sensitivities_jump_where_the_rate_jumps() {
    let path = Path::new("switched_damper.toml");
    let model = parse_model(path, SWITCHED_DAMPER).model.unwrap();
    let report = graphsim_core::check(&model);
    let graph = report.graph.expect("the model checks");
    let equations = graphsim_symbolic::derive(&graph).unwrap();
    let interpreted =
        graphsim_core::sim::InterpretedSystem::new(equations).expect("consistent equations");
    let parameters = ["J", "b_low", "b_high", "w_c"];
    let mut system = SensitivitySystem::new(
        Box::new(interpreted.clone()),
        &parameters,
        &graphsim_core::Limits::default(),
    )
    .unwrap();
    let mut plan = plan(&model, "spin-up", &interpreted).unwrap();
    plan.settings.rtol = 1e-10;
    plan.settings.atol = 1e-12;
    plan.settings.output_step = Some(0.05);
    plan.state = system.initial_state(&plan.state);
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let trajectory = simulate(&mut system, &plan.setup(&inputs)).unwrap();
    let nominal = [0.5, 0.2, 1.5, 4.0, 2.0];
    let switch_time = trajectory.events[0].t;
    assert!(
        (switch_time - -(0.5 / 0.2) * (1.0f64 - 0.2 * 4.0 / 2.0).ln()).abs() < 1e-8,
        "switch at {switch_time}"
    );
    let mut after = 0;
    for (k, parameter) in parameters.iter().enumerate() {
        let s = column(&system, &sensitivity_name("omega", parameter));
        for sample in &trajectory.grid {
            let h = 1e-6 * nominal[k];
            let (mut up, mut down) = (nominal, nominal);
            up[k] += h;
            down[k] -= h;
            let exact = (switched_damper_speed(sample.t, up)
                - switched_damper_speed(sample.t, down))
                / (2.0 * h);
            if (sample.t - switch_time).abs() < 1e-3 {
                continue;
            }
            let value = sample.outputs[s];
            assert!(
                (value - exact).abs() <= 1e-6 * exact.abs().max(1.0),
                "d(omega)/d({parameter}) at t = {}: derived {value}, exact {exact}",
                sample.t
            );
            if sample.t > switch_time {
                after += 1;
            }
        }
    }
    assert!(after > 40);
}

/// The generated forcing of the sensitivity equations is the interpreted one, in every mode.
#[test]
fn generated_and_interpreted_parameter_derivatives_agree() {
    let model = model("torque_converter");
    let graph = graphsim_core::check(&model).graph.unwrap();
    let mut interpreted =
        graphsim_core::sim::InterpretedSystem::new(graphsim_symbolic::derive(&graph).unwrap())
            .expect("consistent equations");
    let mut generated = torque_converter::Simulator::default();
    let np = generated.parameter_names().len();
    assert_eq!(interpreted.parameter_names(), generated.parameter_names());
    for mode in 0..generated.modes().len() {
        let n = generated.modes()[mode].states.len();
        let q: Vec<f64> = [420.0, 250.0, 35.0, 0.09][4 - n..].to_vec();
        let u = [310.0, -180.0];
        let mut qdot = vec![0.0; n];
        assert!(generated.rate(mode, 1.0, &q, &u, &mut qdot).is_ok());
        let (mut a, mut b) = (vec![0.0; n * np], vec![0.0; n * np]);
        assert!(
            generated
                .parameter_derivatives(mode, 1.0, &q, &qdot, &u, &mut a)
                .is_ok()
        );
        assert!(
            interpreted
                .parameter_derivatives(mode, 1.0, &q, &qdot, &u, &mut b)
                .is_ok()
        );
        assert!(a.iter().any(|x| *x != 0.0));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{x} vs {y}");
        }
    }
}
