//! The paper's Section 4 from the generated simulator, checked against the reference
//! figures of the spec (section 5), against the interpreted path, and against the
//! power balance d/dt(½ qᵀMq) = τ_p ω_p + τ_t ω_t + τ_s ω_s − P_L Q.

use crate::common;

use common::{model, output};

use graphsim_core::check;
use graphsim_core::sim::{EventKind, HybridSystem, InterpretedSystem, Trajectory, plan, simulate};
use graphsim_generated::torque_converter;

fn run(
    system: &mut dyn HybridSystem,
    scenario: &str,
    tolerances: Option<(f64, f64)>,
    output_step: Option<f64>,
) -> Trajectory {
    let mut plan = plan(&model("torque_converter"), scenario, system).unwrap();
    if let Some((rtol, atol)) = tolerances {
        plan.settings.rtol = rtol;
        plan.settings.atol = atol;
    }
    plan.settings.output_step = output_step;
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    simulate(system, &plan.setup(&inputs)).unwrap()
}

fn within(value: f64, reference: f64, relative: f64, what: &str) {
    assert!(
        (value - reference).abs() <= relative * reference.abs(),
        "{what}: {value} is not within {}% of {reference}",
        relative * 100.0
    );
}

/// (coupling time, speed ratio there, stop time, final ω_p, final ω_t).
fn landmarks(system: &dyn HybridSystem, t: &Trajectory) -> (f64, f64, f64, f64, f64) {
    let unlock = t
        .events
        .iter()
        .find(|e| matches!(&e.kind, EventKind::Switch { element, .. } if element == "22"))
        .expect("the stator unlocks");
    let stop = t
        .events
        .iter()
        .find(|e| e.kind == EventKind::Stop)
        .expect("the run stops on omega_s = 80");
    (
        unlock.t,
        output(system, &unlock.outputs, "speed_ratio"),
        stop.t,
        output(system, &stop.outputs, "omega_p"),
        output(system, &stop.outputs, "omega_t"),
    )
}

#[test]
fn paper_forward_reaches_the_reference_landmarks() {
    let mut system = torque_converter::Simulator::default();
    for (tolerances, relative) in [(Some((1e-8, 1e-10)), 0.002), (None, 0.01)] {
        let t = run(&mut system, "paper-forward", tolerances, None);
        let (coupling, ratio, stop, wp, wt) = landmarks(&system, &t);
        within(coupling, 7.86, relative, "coupling point");
        within(ratio, 0.745, relative, "speed ratio at the coupling point");
        within(stop, 17.21, relative, "stop time");
        within(wp, 781.7, relative, "final omega_p");
        within(wt, 602.5, relative, "final omega_t");
        let stop_event = t.events.last().unwrap();
        // The stop is found on the step's cubic Hermite interpolant and the state there is
        // the method's own step to it: the two agree to the run's tolerance (rtol 1e-5 at
        // the least), not to the last digit.
        within(
            output(&system, &stop_event.outputs, "omega_s"),
            80.0,
            1e-5,
            "omega_s at the stop",
        );
    }
}

#[test]
fn generated_and_interpreted_runs_agree() {
    let graph = check(&model("torque_converter")).graph.unwrap();
    let equations = graphsim_symbolic::derive(&graph).unwrap();
    for scenario in ["paper-forward", "engine-braking"] {
        let mut generated = torque_converter::Simulator::default();
        let mut interpreted =
            InterpretedSystem::new(equations.clone()).expect("consistent equations");
        let a = run(&mut generated, scenario, Some((1e-8, 1e-10)), None);
        let b = run(&mut interpreted, scenario, Some((1e-8, 1e-10)), None);
        assert_eq!(a.events.len(), b.events.len(), "{scenario}: same events");
        for (x, y) in a.events.iter().zip(&b.events) {
            assert_eq!(x.kind, y.kind);
            assert!(
                (x.t - y.t).abs() <= 1e-9 * x.t.abs().max(1.0),
                "{scenario}: event at {} vs {}",
                x.t,
                y.t
            );
        }
        let (x, y) = (a.last(), b.last());
        for (k, (p, q)) in x.outputs.iter().zip(y.outputs).enumerate() {
            assert!(
                (p - q).abs() <= 1e-9 * p.abs().max(1.0),
                "{scenario}: output {} is {p} generated, {q} interpreted",
                generated.output_names()[k]
            );
        }
    }
}

#[test]
fn engine_braking_reverses_the_flow_early_and_keeps_the_clutch_law() {
    let mut system = torque_converter::Simulator::default();
    let t = run(&mut system, "engine-braking", Some((1e-8, 1e-10)), None);
    let reversals: Vec<f64> = t
        .events
        .iter()
        .filter(|e| matches!(&e.kind, EventKind::Switch { element, .. } if element == "flow"))
        .map(|e| e.t)
        .collect();
    assert!(
        !reversals.is_empty() && reversals[0] < 0.1,
        "the flow reverses early: {reversals:?}"
    );
    let modes = system.modes().to_vec();
    // The clutch law along the whole run: locked only while its reaction is at least
    // the tolerance (0), free only while the stator turns forward.
    for s in &t.samples {
        let locked = modes[s.mode]
            .elements
            .iter()
            .any(|(e, m)| e == "22" && m == "locked");
        let (tau_s, omega_s) = (
            output(&system, s.outputs, "tau_s"),
            output(&system, s.outputs, "omega_s"),
        );
        if locked {
            assert!(
                tau_s >= -1e-6,
                "t = {}: locked against a reaction of {tau_s}",
                s.t
            );
        } else {
            assert!(
                omega_s >= -1e-6,
                "t = {}: a free stator turning backward at {omega_s}",
                s.t
            );
        }
    }
    assert!(t.last().t == 3.0);
}

/// ΔE over the run against ∫ power dt, E = ½ qᵀMq with the paper's (constant) M.
fn assert_power_balance(scenario: &str) {
    let mut system = torque_converter::Simulator::default();
    let t = run(&mut system, scenario, Some((1e-9, 1e-12)), Some(1e-4));
    let p = torque_converter::Params::default();
    let m = [
        [p.Ip, 0.0, 0.0, p.rho * p.Sp],
        [0.0, p.It, 0.0, p.rho * p.St],
        [0.0, 0.0, p.Is, p.rho * p.Ss],
        [p.rho * p.Sp, p.rho * p.St, p.rho * p.Ss, p.rho * p.L / p.A],
    ];
    let get = |values: &[f64], n: &str| output(&system, values, n);
    let energy = |v: &[f64]| {
        let q = [
            get(v, "omega_p"),
            get(v, "omega_t"),
            get(v, "omega_s"),
            get(v, "Q"),
        ];
        0.5 * (0..4)
            .map(|i| (0..4).map(|j| q[i] * m[i][j] * q[j]).sum::<f64>())
            .sum::<f64>()
    };
    let power = |v: &[f64]| {
        get(v, "tau_p") * get(v, "omega_p")
            + get(v, "tau_t") * get(v, "omega_t")
            + get(v, "tau_s") * get(v, "omega_s")
            - get(v, "P_L") * get(v, "Q")
    };
    let grid = &t.grid;
    assert!(grid.len() > 1000);
    let (mut integral, mut scale) = (0.0, 0.0);
    for (w0, w1) in grid.iter().zip(grid.iter().skip(1)) {
        let dt = w1.t - w0.t;
        let (a, b) = (power(w0.outputs), power(w1.outputs));
        integral += 0.5 * (a + b) * dt;
        scale += 0.5 * (a.abs() + b.abs()) * dt;
    }
    let change = energy(grid.last().unwrap().outputs) - energy(grid.first().unwrap().outputs);
    assert!(
        (change - integral).abs() <= 1e-4 * scale,
        "{scenario}: ΔE = {change}, ∫P dt = {integral} (scale {scale})"
    );
}

#[test]
fn power_balance_holds_along_paper_forward() {
    assert_power_balance("paper-forward");
}

#[test]
fn power_balance_holds_along_engine_braking() {
    assert_power_balance("engine-braking");
}

/// The efficiency is read off the converter's shaft edges so that it survives being
/// included (tests/driveline.rs); on the converter alone it must be the paper's
/// −τ_t ω_t / (τ_p ω_p) on the applied torques, by each shaft node's cutset law.
#[test]
fn efficiency_is_the_papers_on_the_applied_torques() {
    let mut system = torque_converter::Simulator::default();
    let t = run(&mut system, "paper-forward", None, Some(0.01));
    assert!(t.grid.len() > 100);
    for s in t.grid.iter() {
        let get = |n: &str| output(&system, s.outputs, n);
        let papers = -get("tau_t") * get("omega_t") / (get("tau_p") * get("omega_p"));
        let efficiency = get("efficiency");
        assert!(
            (efficiency - papers).abs() <= 1e-12 * papers.abs().max(1.0),
            "t = {}: {efficiency} against the paper's {papers}",
            s.t
        );
    }
}
