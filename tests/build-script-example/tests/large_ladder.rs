//! The 300-stage RC ladder's generated simulator: the large-model form of the generated
//! code (sparse mass-matrix solve, functions split into parts) against Kirchhoff's
//! current law written by hand, and its step response against the exact solution of
//! the linear system.

use graphsim_build_script_example::rc_ladder;
use graphsim_core::sim::{HybridSystem, plan, simulate};

const N: usize = 300;

/// The source the build script generated.
const SOURCE: &str = include_str!(concat!(env!("OUT_DIR"), "/rc_ladder_300.rs"));

#[test]
fn the_generated_code_takes_the_large_model_form() {
    assert!(
        SOURCE.contains(&format!("SparseLu::new({N}")),
        "a sparse solve"
    );
    assert!(
        SOURCE.contains("fn dynamics_0_part1("),
        "the right-hand side in parts"
    );
    assert_eq!(rc_ladder::Simulator::default().modes()[0].states.len(), N);
}

/// C du_k/dt = (u_{k-1} − u_k)/R − (u_k − u_{k+1})/R with u_0 the source and no
/// current beyond the last stage.
fn kirchhoff(u: &[f64], source: f64, r: f64, c: f64) -> Vec<f64> {
    (0..u.len())
        .map(|k| {
            let before = if k == 0 { source } else { u[k - 1] };
            let inflow = (before - u[k]) / r;
            let outflow = u.get(k + 1).map_or(0.0, |next| (u[k] - next) / r);
            (inflow - outflow) / c
        })
        .collect()
}

#[test]
fn every_node_obeys_kirchhoffs_current_law() {
    let mut ladder = rc_ladder::Simulator::default();
    let p = *ladder.params();
    let index = |name: &str| {
        ladder.modes()[0]
            .states
            .iter()
            .position(|s| s.name == name)
            .unwrap()
    };
    let order: Vec<usize> = (1..=N).map(|k| index(&format!("u_C{k}"))).collect();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut random = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20 {
        let voltages: Vec<f64> = (0..N).map(|_| random()).collect();
        let source = random();
        let mut q = vec![0.0; N];
        for (k, &slot) in order.iter().enumerate() {
            q[slot] = voltages[k];
        }
        let mut rate = vec![0.0; N];
        assert!(ladder.rate(0, 0.0, &q, &[source], &mut rate).is_ok());
        let expected = kirchhoff(&voltages, source, p.R, p.C);
        for (k, &slot) in order.iter().enumerate() {
            let scale = expected.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            assert!(
                (rate[slot] - expected[k]).abs() <= 1e-12 * scale,
                "stage {}: {} vs {}",
                k + 1,
                rate[slot],
                expected[k]
            );
        }
    }
}

/// With the source stepped to 1 V from rest, u(t) = 1 − e^{At}·1, A the ladder's
/// (symmetric, negative definite) conductance matrix over C.
#[test]
fn the_step_response_is_the_exact_solution() {
    let model = graphsim_core::parse_model(
        std::path::Path::new("rc_ladder_300.toml"),
        rc_ladder::MODEL_SOURCE,
    )
    .model
    .unwrap();
    let mut ladder = rc_ladder::Simulator::default();
    let p = *ladder.params();
    let mut plan = plan(&model, "step", &ladder).unwrap();
    plan.settings.rtol = 1e-9;
    plan.settings.atol = 1e-12;
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let run = simulate(&mut ladder, &plan.setup(&inputs)).unwrap();
    let end = run.last();
    let a = nalgebra::DMatrix::from_fn(N, N, |i, j| {
        let g = 1.0 / (p.R * p.C);
        match (i, j) {
            _ if i == j && i == N - 1 => -g,
            _ if i == j => -2.0 * g,
            _ if i.abs_diff(j) == 1 => g,
            _ => 0.0,
        }
    });
    let decay = (a * end.t).exp() * nalgebra::DVector::from_element(N, 1.0);
    for k in 1..=N {
        let name = format!("u_C{k}");
        let column = rc_ladder::OUTPUT_NAMES
            .iter()
            .position(|n| *n == name)
            .unwrap();
        let exact = 1.0 - decay[k - 1];
        assert!(
            (end.outputs[column] - exact).abs() <= 1e-6,
            "{name} at t = {}: {} vs {exact}",
            end.t,
            end.outputs[column]
        );
    }
    // Charge flows down the ladder: the nodes near the source are charged further.
    let first = rc_ladder::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "u_C1")
        .unwrap();
    let last = rc_ladder::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "u_C300")
        .unwrap();
    assert!(end.outputs[first] > end.outputs[last]);
}

/// A mass matrix that depends on the state, in the large-model form: the rate the
/// sparse solve gives satisfies M q̇ = f with the M and f the generated code computes,
/// and the first body's rate is its force over its speed-dependent mass.
#[test]
fn a_state_dependent_mass_matrix_is_solved_at_every_call() {
    use graphsim_build_script_example::varying_mass_chain as chain;
    let source = include_str!(concat!(env!("OUT_DIR"), "/varying_mass_chain.rs"));
    assert!(source.contains("factor.solve(m, f)"), "refactored per call");
    let mut sim = chain::Simulator::default();
    let n = sim.modes()[0].states.len();
    assert_eq!(n, 20);
    let p = *sim.params();
    for speed in [0.0, 0.7, -2.5] {
        let mut q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.4).collect();
        let first = sim.modes()[0]
            .states
            .iter()
            .position(|s| s.name == "v_m1")
            .unwrap();
        q[first] = speed;
        let u = [0.8];
        let mut rate = vec![0.0; n];
        assert!(sim.rate(0, 0.0, &q, &u, &mut rate).is_ok());
        let pattern = sim.modes()[0].mass.clone();
        let (mut entries, mut f) = (vec![0.0; pattern.len()], vec![0.0; n]);
        assert!(
            sim.implicit()
                .expect("generated code has M")
                .mass_and_rhs(0, 0.0, &q, &u, &mut entries, &mut f)
                .is_ok()
        );
        let m = pattern.dense(&entries);
        for i in 0..n {
            let mv: f64 = (0..n).map(|j| m[i * n + j] * rate[j]).sum();
            assert!(
                (mv - f[i]).abs() <= 1e-12 * f[i].abs().max(1.0),
                "row {i}: {mv} vs {}",
                f[i]
            );
        }
        let mass = p.m * (1.0 + 0.5 * speed * speed);
        assert!((rate[first] - f[first] / mass).abs() <= 1e-12 * rate[first].abs().max(1.0));
    }
}
