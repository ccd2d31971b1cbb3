//! The interpreted path's tapes compiled to machine code at run time give the register
//! interpreter's results to the bit: every tape of every mode of the shipped models
//! (dynamics, outputs, Jacobians, parameter sensitivities, input and output Jacobians),
//! at states spread over each mode and again after the parameters change, and a whole
//! simulation with its events.

use crate::common;
use common::model;
use graphsim_core::check;
use graphsim_core::sim::{
    Execution, HybridSystem, ImplicitSystem, InputOutputJacobians, InterpretedSystem,
    ParameterSensitivities, Pattern, plan, simulate,
};

const MODELS: [&str; 4] = [
    "torque_converter",
    "driveline",
    "rlc_network",
    "rotational_msd",
];

/// The model's equations (with the input and output Jacobians) as the interpreter runs
/// them and as compiled code.
fn both(name: &str) -> [InterpretedSystem; 2] {
    let graph = check(&model(name)).graph.expect("valid");
    let options = graphsim_symbolic::Options::default().with_io_jacobians();
    let equations = graphsim_symbolic::derive_with(&graph, options).expect("derives");
    let compiled = InterpretedSystem::new(equations).expect("consistent");
    assert_eq!(compiled.execution(), Execution::Compiled);
    compiled.compile().expect("compiles on this machine");
    let interpreted = compiled.clone().with_execution(Execution::Interpreted);
    [interpreted, compiled]
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|x| x.to_bits()).collect()
}

/// Everything a mode's tapes compute at one point, as the runtime asks for it.
fn everything(system: &mut InterpretedSystem, mode: usize, q: &[f64], u: &[f64]) -> Vec<f64> {
    let info = system.modes()[mode].clone();
    let (n, t) = (q.len(), 0.37);
    let mut rate = vec![0.0; n];
    // A singular mass matrix at an odd state is a result too: compare whatever it gives.
    let solved = system.rate(mode, t, q, u, &mut rate).is_ok();
    let mut all = vec![f64::from(u8::from(solved))];
    all.extend(&rate);
    let mut outputs = vec![0.0; system.output_names().len() + info.guards.len()];
    system
        .outputs(mode, t, q, &rate, u, &mut outputs)
        .expect("outputs");
    all.extend(&outputs);
    let (mut m, mut f) = (vec![0.0; info.mass.len()], vec![0.0; n]);
    system
        .mass_and_rhs(mode, t, q, u, &mut m, &mut f)
        .expect("M and f");
    let (mut df, mut dmv) = (
        vec![0.0; info.jacobian.len()],
        vec![0.0; info.mass_jacobian.len()],
    );
    system
        .jacobians(mode, t, q, &rate, u, &mut df, &mut dmv)
        .expect("Jacobians");
    let mut forcing = vec![0.0; n * system.parameters().len()];
    system
        .parameter_derivatives(mode, t, q, &rate, u, &mut forcing)
        .expect("sensitivities");
    let mut io = vec![0.0; info.io.iter().map(Pattern::len).sum()];
    InputOutputJacobians::io_jacobians(system, mode, t, q, &rate, u, &mut io)
        .expect("input and output Jacobians");
    for part in [m, f, df, dmv, forcing, io] {
        all.extend(part);
    }
    all
}

#[test]
fn every_tape_of_every_shipped_model_gives_the_interpreters_bits() {
    for name in MODELS {
        let [mut interpreted, mut compiled] = both(name);
        let inputs = interpreted.input_names().len();
        for round in 0..2 {
            if round == 1 {
                // New parameters: what depends on them alone is computed again.
                let scaled: Vec<f64> = interpreted.parameters().iter().map(|p| p * 1.1).collect();
                interpreted.set_parameters(&scaled).expect("same count");
                compiled.set_parameters(&scaled).expect("same count");
            }
            for mode in 0..interpreted.modes().len() {
                let n = interpreted.modes()[mode].states.len();
                for point in 0..4 {
                    let k = (point * 7 + mode) as f64;
                    let q: Vec<f64> = (0..n).map(|i| 50.0 * (k + i as f64).sin() + 1.0).collect();
                    let u: Vec<f64> = (0..inputs).map(|i| 20.0 * (k - i as f64).cos()).collect();
                    let want = everything(&mut interpreted, mode, &q, &u);
                    let got = everything(&mut compiled, mode, &q, &u);
                    assert!(
                        want.iter().any(|x| *x != 0.0),
                        "{name} mode {mode}: all zero"
                    );
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "{name}, mode {mode}, point {point}, round {round}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_whole_paper_forward_run_is_the_same_compiled() {
    let model = model("torque_converter");
    let [interpreted, compiled] = both("torque_converter");
    let runs = [interpreted, compiled].map(|mut system| {
        let plan = plan(&model, "paper-forward", &system).expect("plans");
        let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
        simulate(&mut system, &plan.setup(&inputs)).expect("runs")
    });
    let [a, b] = &runs;
    assert!(
        a.events.len() >= 2,
        "the unlock and the stop: {:?}",
        a.events
    );
    assert_eq!(a.samples.len(), b.samples.len());
    assert_eq!(
        (a.accepted_steps, a.rejected_steps),
        (b.accepted_steps, b.rejected_steps)
    );
    assert_eq!(a.grid.len(), b.grid.len());
    for (x, y) in a
        .samples
        .iter()
        .zip(&b.samples)
        .chain(a.grid.iter().zip(&b.grid))
    {
        assert_eq!((x.t.to_bits(), x.mode), (y.t.to_bits(), y.mode));
        assert_eq!(bits(x.outputs), bits(y.outputs), "t = {}", x.t);
    }
    for (x, y) in a.events.iter().zip(&b.events) {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
    }
}

/// Without compiling up front: the tapes are compiled in the background once they have
/// run 5000 times, and the run switches to the code wherever it is then; every step is
/// the same as the interpreter's all the same.
#[test]
fn a_run_that_compiles_its_tapes_on_the_way_is_the_interpreters() {
    let model = model("torque_converter");
    let graph = check(&model).graph.expect("valid");
    let equations = graphsim_symbolic::derive(&graph).expect("derives");
    let on_the_way = InterpretedSystem::new(equations).expect("consistent");
    let interpreted = on_the_way.clone().with_execution(Execution::Interpreted);
    let runs = [interpreted, on_the_way].map(|mut system| {
        let plan = plan(&model, "paper-forward", &system).expect("plans");
        let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
        let mut setup = plan.setup(&inputs);
        setup.settings.rtol = 1e-10;
        setup.settings.atol = 1e-13;
        simulate(&mut system, &setup).expect("runs")
    });
    let [a, b] = &runs;
    assert!(
        a.rate_evaluations > 10_000,
        "{} right-hand sides",
        a.rate_evaluations
    );
    assert_eq!(a.samples.len(), b.samples.len());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!((x.t.to_bits(), x.mode), (y.t.to_bits(), y.mode));
        assert_eq!(bits(x.outputs), bits(y.outputs), "t = {}", x.t);
    }
}
