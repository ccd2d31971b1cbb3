//! graphsim's integrator against the Rust ODE crates on one right-hand side: the
//! torque converter's free-stator, forward-flow mode written by hand (the spec's
//! section 3), from the same state, over the same interval, at the same tolerances,
//! each giving the state at the same output times: `ode_solvers`' Dopri5 and `diffsol`'s
//! explicit method (Tsitouras 5(4), its only one). Before anything is timed the runs
//! are checked to agree with each other. After criterion's report it prints the ratios
//! of the medians of this run.
//!
//! `cargo fetch && unshare -n -- cargo bench -p graphsim-generated --features peers --bench peers --offline`

use criterion::Criterion;
use diffsol::{NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod, Op};
use graphsim_core::VariableKind;
use graphsim_core::equations::StateVariable;
use graphsim_core::sim::{
    HybridSystem, InputSlopes, Method, ModeInfo, RunSetup, Settings, SystemError, simulate,
};
use graphsim_generated::torque_converter;
use ode_solvers::{System, Vector4};

#[path = "support/hand_written.rs"]
mod hand_written;
use hand_written::HandWritten;

#[path = "../../benches/support.rs"]
mod support;
use support::median;

/// The free-stator, forward-flow state of the paper-forward run near its unlock, and the
/// torques then.
const Q0: [f64; 4] = [688.5, 512.9, 35.0, 0.0797];
const U: [f64; 2] = [510.0, -500.0];
const T_END: f64 = 2.0;
const OUTPUT_STEP: f64 = 0.01;
const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-9;

/// The hand-written right-hand side as a one-mode graphsim system.
struct HandSystem {
    hand: HandWritten,
    modes: Vec<ModeInfo>,
    inputs: Vec<String>,
    /// The states themselves, so that the output grid holds them as the others do.
    outputs: Vec<String>,
}

impl HandSystem {
    fn new() -> HandSystem {
        let state = |name: &str, kind| StateVariable::new(name, name, kind);
        let states = vec![
            state("omega_p", VariableKind::Across),
            state("omega_t", VariableKind::Across),
            state("omega_s", VariableKind::Across),
            state("Q", VariableKind::Through),
        ];
        HandSystem {
            hand: HandWritten::new(torque_converter::Simulator::default().params()),
            // Its outputs are the states: a sample between steps needs no rate.
            modes: vec![
                ModeInfo::new("free-forward", Vec::new(), states, Vec::new())
                    .without_rate_in_outputs(),
            ],
            inputs: vec!["T_pump".to_owned(), "T_turbine".to_owned()],
            outputs: ["omega_p", "omega_t", "omega_s", "Q"]
                .map(String::from)
                .to_vec(),
        }
    }
}

impl HybridSystem for HandSystem {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }
    fn parameter_names(&self) -> &[String] {
        &[]
    }
    fn parameters(&self) -> &[f64] {
        &[]
    }
    fn set_parameters(&mut self, _values: &[f64]) -> Result<(), SystemError> {
        Ok(())
    }
    fn output_names(&self) -> &[String] {
        &self.outputs
    }
    fn input_names(&self) -> &[String] {
        &self.inputs
    }
    fn rate(
        &mut self,
        _mode: usize,
        _t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        let (Ok(q), Ok(u), Ok(qdot)) = (
            <&[f64; 4]>::try_from(q),
            <&[f64; 2]>::try_from(u),
            <&mut [f64; 4]>::try_from(qdot),
        ) else {
            return Err(SystemError::SingularMass);
        };
        if self.hand.rate(q, u, qdot) {
            Ok(())
        } else {
            Err(SystemError::SingularMass)
        }
    }
    fn outputs(
        &mut self,
        _mode: usize,
        _t: f64,
        q: &[f64],
        _qdot: &[f64],
        _u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        // Fixed-size, as its rate's are.
        let (Ok(q), Ok(out)) = (
            <&[f64; 4]>::try_from(q),
            <&mut [f64; 4]>::try_from(&mut out[..4]),
        ) else {
            return Err(SystemError::SingularMass);
        };
        *out = *q;
        Ok(())
    }
}

/// graphsim's Dopri5: the states at the output times (its grid, from the method's own
/// dense output), and nothing at the steps between, as `ode_solvers` keeps. The torques
/// are constant, and graphsim is told so, as a scenario's constants tell it.
fn graphsim_run(system: &mut HandSystem) -> (Vec<[f64; 4]>, [u64; 3]) {
    let constant = |_t: f64, u: &mut [f64]| u.copy_from_slice(&U);
    let held = InputSlopes::held(U.len());
    let settings = Settings::new(Method::Dopri5, RTOL, ATOL)
        .with_output_step(OUTPUT_STEP)
        .without_step_samples();
    let setup = RunSetup::new(0.0, T_END, 0, Q0.to_vec(), &constant)
        .with_settings(settings)
        .with_input_slopes(&held);
    let run = simulate(system, &setup).expect("runs");
    let states = run
        .grid
        .values()
        .chunks_exact(4)
        .map(|s| [s[0], s[1], s[2], s[3]])
        .collect();
    let stats = [run.accepted_steps, run.rejected_steps, run.rate_evaluations];
    (states, stats)
}

/// ode_solvers' Dopri5 on the same right-hand side (its dense output at the same times).
struct OdeSolversSystem<'a>(&'a HandWritten);

impl System<f64, Vector4<f64>> for OdeSolversSystem<'_> {
    fn system(&self, _t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        let mut out = [0.0; 4];
        self.0.rate(&[y[0], y[1], y[2], y[3]], &U, &mut out);
        dy.copy_from_slice(&out);
    }
}

/// (The right-hand side is built outside the run, as it is for graphsim and diffsol.)
fn ode_solvers_run(hand: &HandWritten) -> (Vec<[f64; 4]>, [u64; 3]) {
    let mut stepper = ode_solvers::Dopri5::new(
        OdeSolversSystem(hand),
        0.0,
        T_END,
        OUTPUT_STEP,
        Vector4::from_column_slice(&Q0),
        RTOL,
        ATOL,
    );
    let stats = stepper.integrate().expect("integrates");
    let states = stepper
        .y_out()
        .iter()
        .map(|y| [y[0], y[1], y[2], y[3]])
        .collect();
    let stats = [stats.accepted_steps, stats.rejected_steps, stats.num_eval].map(u64::from);
    (states, stats)
}

/// The output times graphsim and ode_solvers make of the output step, as the list
/// diffsol takes: 0, 0.01, …, 2.
fn output_times() -> Vec<f64> {
    let count = (T_END / OUTPUT_STEP).round() as usize;
    (0..=count).map(|k| k as f64 * OUTPUT_STEP).collect()
}

/// diffsol's Tsit45 on the same right-hand side, its dense output at the same times
/// (the problem built inside the run, as the others build theirs).
fn diffsol_run(hand: &HandWritten, times: &[f64]) -> (Vec<[f64; 4]>, [u64; 3]) {
    let problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .rtol(RTOL)
        .atol([ATOL])
        .rhs(|q: &[f64], _p: &[f64], _t: f64, qdot: &mut [f64]| {
            let (Ok(q), Ok(qdot)) = (<&[f64; 4]>::try_from(q), <&mut [f64; 4]>::try_from(qdot))
            else {
                panic!("diffsol passes four states");
            };
            hand.rate(q, &U, qdot);
        })
        .init(
            |_p: &[f64], _t: f64, q: &mut [f64]| q.copy_from_slice(&Q0),
            4,
        )
        .build()
        .expect("builds");
    let mut solver = problem.tsit45().expect("a solver");
    let (ys, _) = solver.solve_dense(times).expect("integrates");
    let states = (0..times.len())
        .map(|j| [ys[(0, j)], ys[(1, j)], ys[(2, j)], ys[(3, j)]])
        .collect();
    let statistics = solver.get_statistics();
    let stats = [
        statistics.number_of_steps,
        statistics.number_of_error_test_failures,
        problem.eqn.rhs().statistics().number_of_calls,
    ]
    .map(|count| count as u64);
    (states, stats)
}

/// The largest difference between two runs at any output time, in tolerances.
fn difference(ours: &[[f64; 4]], theirs: &[[f64; 4]]) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "the same output times");
    ours.iter()
        .zip(theirs)
        .flat_map(|(a, b)| (0..4).map(move |k| (a[k] - b[k]).abs() / (ATOL + RTOL * b[k].abs())))
        .fold(0.0, f64::max)
}

fn main() {
    let mut system = HandSystem::new();
    let hand = HandWritten::new(torque_converter::Simulator::default().params());
    let times = output_times();
    let (ours, our_stats) = graphsim_run(&mut system);
    let (theirs, their_stats) = ode_solvers_run(&hand);
    let (diffsol, diffsol_stats) = diffsol_run(&hand, &times);
    for (name, [accepted, rejected, evaluations]) in [
        ("graphsim", our_stats),
        ("ode_solvers", their_stats),
        ("diffsol", diffsol_stats),
    ] {
        println!(
            "{name}: {accepted} accepted, {rejected} rejected steps, {evaluations} right-hand sides"
        );
    }
    // Three fifth-order pairs at the same tolerances: they agree to a few times the
    // tolerance at every output time (their step sequences differ, so not to the last bit).
    for (name, run) in [("ode_solvers", &theirs), ("diffsol", &diffsol)] {
        let worst = difference(&ours, run);
        assert!(
            worst < 100.0,
            "graphsim and {name} differ by {worst} tolerances"
        );
        println!(
            "{} output points each; graphsim and {name} differ by at most {worst:.2} tolerances",
            ours.len()
        );
    }
    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("free_stator_fixed_interval");
    group.bench_function("graphsim_dopri5", |bench| {
        bench.iter(|| graphsim_run(&mut system))
    });
    group.bench_function("ode_solvers_dopri5", |bench| {
        bench.iter(|| ode_solvers_run(&hand))
    });
    group.bench_function("diffsol_tsit45", |bench| {
        bench.iter(|| diffsol_run(&hand, &times))
    });
    group.finish();
    c.final_summary();
    println!("\nratios of medians (this run):");
    let group = "free_stator_fixed_interval";
    let Some(ours) = median(group, "graphsim_dopri5") else {
        return;
    };
    for peer in ["ode_solvers_dopri5", "diffsol_tsit45"] {
        if let Some(theirs) = median(group, peer) {
            println!(
                "  {peer} {:.1} µs / graphsim {:.1} µs = {:.2}",
                theirs / 1e3,
                ours / 1e3,
                theirs / ours
            );
        }
    }
}
