//! The torque converter, side by side in one run: the generated right-hand side against
//! the spec's equations written by hand and against the IR run by the interpreter and as
//! machine code compiled at run time; the whole paper-forward simulation, generated
//! against both and against the right-hand sides it calls; its first segment by graphsim
//! against the floor (`support/floor.rs`: RKF45 with nothing but the method); a sweep's
//! row as a whole run and as its summary; derivation plus code generation, and the
//! run-time compilation of the tapes. After criterion's own report it prints the ratios
//! of the medians.
//!
//! `cargo fetch && unshare -n -- cargo bench -p graphsim-generated --bench torque_converter --offline`

use criterion::{BenchmarkId, Criterion};
use graphsim_core::sim::{
    Execution, HybridSystem, InterpretedSystem, Overrides, Trajectory, plan, simulate,
};
use graphsim_generated::{builtin_model, parse_builtin, torque_converter};
use std::hint::black_box;

#[path = "../../benches/support.rs"]
mod support;
use support::median;

#[path = "support/hand_written.rs"]
mod hand_written;
use hand_written::HandWritten;

#[path = "support/floor.rs"]
mod floor;

fn equations() -> graphsim_core::equations::Equations {
    let builtin = builtin_model("torque_converter").expect("shipped");
    let model = parse_builtin(builtin, &graphsim_core::Limits::default())
        .model
        .expect("reads");
    let graph = graphsim_core::check(&model).graph.expect("checks");
    graphsim_symbolic::derive(&graph).expect("derives")
}

/// The IR run by the register interpreter alone.
fn interpreted() -> InterpretedSystem {
    InterpretedSystem::new(equations())
        .expect("consistent equations")
        .with_execution(Execution::Interpreted)
}

/// The IR compiled to machine code, every tape compiled before anything is timed.
fn compiled() -> InterpretedSystem {
    let system = InterpretedSystem::new(equations()).expect("consistent equations");
    system.compile().expect("compiles on this machine");
    system
}

const Q: [f64; 4] = [688.5, 512.9, 35.0, 0.0797];
const U: [f64; 2] = [510.0, -500.0];

fn right_hand_side(c: &mut Criterion) {
    let mut generated = torque_converter::Simulator::default();
    let hand = HandWritten::new(generated.params());
    let mut interpreted = interpreted();
    let mut compiled = compiled();
    let mode = generated
        .find_mode(&[
            ("22".to_owned(), "free".to_owned()),
            ("flow".to_owned(), "forward".to_owned()),
        ])
        .expect("the free-stator forward mode");
    // The three compute the same q̇ before any of them is timed.
    let (mut a, mut b, mut d, mut e) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
    assert!(generated.rate(mode, 0.0, &Q, &U, &mut a).is_ok());
    assert!(hand.rate(&Q, &U, &mut b));
    assert!(interpreted.rate(mode, 0.0, &Q, &U, &mut d).is_ok());
    assert!(compiled.rate(mode, 0.0, &Q, &U, &mut e).is_ok());
    assert_eq!(d.map(f64::to_bits), e.map(f64::to_bits), "the same bits");
    for k in 0..4 {
        assert!(
            (a[k] - b[k]).abs() <= 1e-9 * a[k].abs().max(1.0),
            "{a:?} vs {b:?}"
        );
        assert!(
            (a[k] - d[k]).abs() <= 1e-12 * a[k].abs().max(1.0),
            "{a:?} vs {d:?}"
        );
    }
    let mut group = c.benchmark_group("rate");
    group.bench_function("generated", |bench| {
        let mut out = [0.0; 4];
        bench.iter(|| {
            let _ = generated.rate(mode, 0.0, black_box(&Q), black_box(&U), &mut out);
            black_box(out)
        })
    });
    group.bench_function("hand_written", |bench| {
        let mut out = [0.0; 4];
        bench.iter(|| {
            hand.rate(black_box(&Q), black_box(&U), &mut out);
            black_box(out)
        })
    });
    for (name, system) in [
        ("interpreted", &mut interpreted),
        ("compiled", &mut compiled),
    ] {
        group.bench_function(name, |bench| {
            let mut out = [0.0; 4];
            bench.iter(|| {
                let _ = system.rate(mode, 0.0, black_box(&Q), black_box(&U), &mut out);
                black_box(out)
            })
        });
    }
    group.finish();
}

fn paper_forward(c: &mut Criterion) {
    let model = parse_builtin(
        builtin_model("torque_converter").expect("shipped"),
        &graphsim_core::Limits::default(),
    )
    .model
    .expect("reads");
    let (interpreted, compiled) = (interpreted(), compiled());
    for rtol in [1e-5, 1e-8] {
        let mut group = c.benchmark_group(format!("paper_forward_rtol_{rtol:e}"));
        group.sample_size(20);
        let systems: [(&str, Box<dyn HybridSystem>); 3] = [
            (
                "generated",
                Box::new(torque_converter::Simulator::default()),
            ),
            ("interpreted", Box::new(interpreted.clone())),
            ("compiled", Box::new(compiled.clone())),
        ];
        for (name, mut system) in systems {
            let mut plan = plan(&model, "paper-forward", system.as_ref()).expect("plans");
            plan.settings.method = graphsim_core::sim::Method::Rkf45;
            plan.settings.rtol = rtol;
            plan.settings.atol = rtol * 1e-3;
            let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
            let setup = plan.setup(&inputs);
            group.bench_with_input(BenchmarkId::from_parameter(name), &setup, |bench, setup| {
                bench.iter(|| simulate(system.as_mut(), setup).expect("runs"))
            });
        }
        group.finish();
    }
}

/// A system that passes every call to the one inside and records the right-hand sides
/// and output evaluations a run asks for, so that exactly those calls can be replayed.
struct Recorder<S> {
    inner: S,
    rates: Vec<Call>,
    outputs: Vec<Call>,
}

/// One call's arguments (q̇ for an outputs call).
struct Call {
    mode: usize,
    t: f64,
    q: Vec<f64>,
    u: Vec<f64>,
    qdot: Vec<f64>,
}

impl<S: HybridSystem> HybridSystem for Recorder<S> {
    fn modes(&self) -> &[graphsim_core::sim::ModeInfo] {
        self.inner.modes()
    }
    fn parameter_names(&self) -> &[String] {
        self.inner.parameter_names()
    }
    fn parameters(&self) -> &[f64] {
        self.inner.parameters()
    }
    fn set_parameters(&mut self, values: &[f64]) -> Result<(), graphsim_core::sim::SystemError> {
        self.inner.set_parameters(values)
    }
    fn output_names(&self) -> &[String] {
        self.inner.output_names()
    }
    fn input_names(&self) -> &[String] {
        self.inner.input_names()
    }
    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), graphsim_core::sim::SystemError> {
        let (q, u) = (q.to_vec(), u.to_vec());
        self.rates.push(Call {
            mode,
            t,
            q: q.clone(),
            u: u.clone(),
            qdot: Vec::new(),
        });
        self.inner.rate(mode, t, &q, &u, qdot)
    }
    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), graphsim_core::sim::SystemError> {
        self.outputs.push(Call {
            mode,
            t,
            q: q.to_vec(),
            u: u.to_vec(),
            qdot: qdot.to_vec(),
        });
        self.inner.outputs(mode, t, q, qdot, u, out)
    }
}

/// The paper-forward run (generated, RKF45 at rtol 1e-5) beside exactly the right-hand
/// sides and output evaluations it makes, replayed alone: what the run costs beyond them
/// is the integrator's own work.
fn run_against_its_calls(c: &mut Criterion) {
    let model = parse_builtin(
        builtin_model("torque_converter").expect("shipped"),
        &graphsim_core::Limits::default(),
    )
    .model
    .expect("reads");
    let mut system = torque_converter::Simulator::default();
    let mut plan = plan(&model, "paper-forward", &system).expect("plans");
    plan.settings.method = graphsim_core::sim::Method::Rkf45;
    plan.settings.rtol = 1e-5;
    plan.settings.atol = 1e-8;
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let setup = plan.setup(&inputs);
    let (run, recorder) = recorded(&setup);
    println!(
        "paper-forward, rkf45 rtol 1e-5: {} accepted, {} rejected steps, {} right-hand sides, {} output evaluations",
        run.accepted_steps,
        run.rejected_steps,
        recorder.rates.len(),
        recorder.outputs.len()
    );
    let width = recorder.rates.iter().map(|c| c.q.len()).max().unwrap_or(0);
    let out_width = system.output_names().len()
        + system
            .modes()
            .iter()
            .map(|m| m.guards.len())
            .max()
            .unwrap_or(0);
    let mut group = c.benchmark_group("paper_forward_parts");
    group.bench_function("whole_run", |bench| {
        bench.iter(|| simulate(&mut system, &setup).expect("runs"))
    });
    group.bench_function("its_rates", |bench| {
        bench.iter(|| replay_rates(&mut system, &recorder.rates, width))
    });
    group.bench_function("its_rates_chained", |bench| {
        bench.iter(|| replay_rates_chained(&mut system, &recorder.rates, width))
    });
    group.bench_function("its_outputs", |bench| {
        let mut out = vec![0.0; out_width];
        bench.iter(|| {
            for call in &recorder.outputs {
                let _ = system.outputs(
                    call.mode,
                    call.t,
                    black_box(&call.q),
                    &call.qdot,
                    &call.u,
                    &mut out,
                );
            }
            black_box(&out);
        })
    });
    on_the_floors_segment(&mut group, &plan, &inputs, &mut system);
    group.finish();
}

/// The run's first segment (the stator locked, up to the end of the engine torque's ramp)
/// five ways: graphsim's run, the floor, the stages alone over graphsim's steps, and that
/// run's right-hand-side calls replayed apart and each waiting for the last.
fn on_the_floors_segment(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    plan: &graphsim_core::sim::Plan,
    inputs: &dyn Fn(f64, &mut [f64]),
    system: &mut torque_converter::Simulator,
) {
    // graphsim's run of the segment, recorded with every step it takes: its calls to
    // replay, and its accepted steps for the stages alone to take. The run timed below
    // stores no sample and takes the same steps (tests/tests/step_samples.rs).
    let mut sampled = plan.setup(inputs);
    let segment = first_segment(plan, &sampled, system.input_names().len());
    sampled.t_end = segment.t_end;
    let (own, own_calls) = recorded(&sampled);
    let step_ends = own.samples.times()[1..].to_vec();
    let y0: [f64; FLOOR_STATES] = sampled
        .state
        .as_slice()
        .try_into()
        .expect("the locked mode");
    let counts = floor::rkf45(system, &segment, y0).expect("the floor runs");
    assert!(
        counts.crossings == 0 && own.events.is_empty(),
        "the segment stays in its mode"
    );
    println!(
        "over [{}, {}] s in mode {}: the floor {} accepted, {} rejected steps, {} right-hand sides; graphsim {}, {}, {}",
        segment.t_start,
        segment.t_end,
        segment.mode,
        counts.accepted,
        counts.rejected,
        counts.rates,
        own.accepted_steps,
        own.rejected_steps,
        own.rate_evaluations
    );
    let given = floor::given_steps(system, &segment, y0, &step_ends).expect("runs");
    // graphsim's own run of the segment, storing no sample, as the floor stores none: the
    // same problem, with everything a run does besides the method.
    let mut on_segment = plan.setup(inputs);
    on_segment.t_end = segment.t_end;
    on_segment.settings = on_segment.settings.without_step_samples();
    let timed = simulate(system, &on_segment).expect("runs");
    assert_eq!(
        timed.rate_evaluations, own.rate_evaluations,
        "the same steps"
    );
    SEGMENT_RATES
        .set(vec![
            (REPLAYED_APART, own.rate_evaluations),
            (
                "its_rates_on_the_floors_segment_chained",
                own.rate_evaluations,
            ),
            ("floor_stages_alone", given),
            ("floor", counts.rates),
            ("floor_segment_by_graphsim", own.rate_evaluations),
        ])
        .expect("set once");
    group.bench_function("floor", |bench| {
        bench.iter(|| floor::rkf45(system, black_box(&segment), y0))
    });
    group.bench_function("floor_stages_alone", |bench| {
        bench.iter(|| floor::given_steps(system, black_box(&segment), y0, &step_ends))
    });
    group.bench_function(REPLAYED_APART, |bench| {
        bench.iter(|| replay_rates(system, &own_calls.rates, FLOOR_STATES))
    });
    group.bench_function("its_rates_on_the_floors_segment_chained", |bench| {
        bench.iter(|| replay_rates_chained(system, &own_calls.rates, FLOOR_STATES))
    });
    group.bench_function("floor_segment_by_graphsim", |bench| {
        bench.iter(|| simulate(system, black_box(&on_segment)).expect("runs"))
    });
}

/// The run of `setup` with every call it makes to the system recorded.
fn recorded(
    setup: &graphsim_core::sim::RunSetup<'_>,
) -> (Trajectory, Recorder<torque_converter::Simulator>) {
    let mut recorder = Recorder {
        inner: torque_converter::Simulator::default(),
        rates: Vec::new(),
        outputs: Vec::new(),
    };
    let run = simulate(&mut recorder, setup).expect("runs");
    assert_eq!(
        recorder.rates.len() as u64,
        run.rate_evaluations,
        "every rate counted"
    );
    (run, recorder)
}

/// Exactly the right-hand-side calls recorded, one after another, each apart from the
/// last (no call reads another's result).
fn replay_rates(system: &mut torque_converter::Simulator, calls: &[Call], width: usize) {
    let mut qdot = vec![0.0; width];
    for call in calls {
        let n = call.q.len();
        let _ = system.rate(
            call.mode,
            call.t,
            black_box(&call.q),
            &call.u,
            &mut qdot[..n],
        );
    }
    black_box(&qdot);
}

/// The same calls, each made to wait for the one before it, as a method's stages wait:
/// each state takes zero times the last call's rate of it (a product the compiler must
/// keep, since it is NaN for an infinite rate), the least a stage's combination can be,
/// and nothing else of a method is done.
fn replay_rates_chained(system: &mut torque_converter::Simulator, calls: &[Call], width: usize) {
    let (mut q, mut qdot) = (vec![0.0; width], vec![0.0; width]);
    for call in calls {
        let n = call.q.len();
        for ((q, given), rate) in q[..n].iter_mut().zip(&call.q).zip(&qdot[..n]) {
            *q = given + 0.0 * rate;
        }
        let _ = system.rate(call.mode, call.t, &q[..n], &call.u, &mut qdot[..n]);
    }
    black_box(&qdot);
}

/// The states of paper-forward's first mode (the stator locked): the floor's arrays.
const FLOOR_STATES: usize = 3;

/// The benchmark of the floor's segment that times one right-hand side of its mode.
const REPLAYED_APART: &str = "its_rates_on_the_floors_segment";

/// The right-hand sides of each run of the floor's segment by its benchmark's id, for the
/// ratios printed after the report.
static SEGMENT_RATES: std::sync::OnceLock<Vec<(&str, u64)>> = std::sync::OnceLock::new();

/// The run's first mode up to its first breakpoint (the end of the engine torque's ramp),
/// its inputs affine there: where the floor runs.
fn first_segment(
    plan: &graphsim_core::sim::Plan,
    setup: &graphsim_core::sim::RunSetup<'_>,
    inputs: usize,
) -> floor::Segment {
    let t_end = setup.breakpoints.first().copied().unwrap_or(setup.t_end);
    let at = |t: f64| {
        let mut u = vec![0.0; inputs];
        plan.inputs.evaluate(t, &mut u);
        u
    };
    let (start, end) = (at(setup.t_start), at(t_end));
    let span = t_end - setup.t_start;
    floor::Segment {
        mode: setup.mode,
        t_start: setup.t_start,
        t_end,
        inputs_slope: start
            .iter()
            .zip(&end)
            .map(|(a, b)| (b - a) / span)
            .collect(),
        inputs_at_start: start,
        rtol: setup.settings.rtol,
        atol: setup.settings.atol,
    }
}

/// One row of a sweep: the run a caller gets (`run_with`, a sample at every step) against
/// the summary a sweep keeps of it (`summary_with`, which stores none).
fn sweep_row(c: &mut Criterion) {
    let mut simulation = torque_converter::simulation().expect("embedded");
    let row = Overrides::new().parameter("Rp", 0.118);
    let mut group = c.benchmark_group("sweep_row");
    group.bench_function("run_with", |bench| {
        bench.iter(|| simulation.run_with("paper-forward", &row).expect("runs"))
    });
    group.bench_function("summary_with", |bench| {
        bench.iter(|| {
            simulation
                .summary_with("paper-forward", &row)
                .expect("runs")
        })
    });
    group.finish();
}

fn derivation(c: &mut Criterion) {
    let builtin = builtin_model("torque_converter").expect("shipped");
    let model = parse_builtin(builtin, &graphsim_core::Limits::default())
        .model
        .expect("reads");
    let graph = graphsim_core::check(&model).graph.expect("checks");
    let mut group = c.benchmark_group("derive_and_generate");
    group.sample_size(10);
    group.bench_function("torque_converter", |bench| {
        bench.iter(|| {
            let equations = graphsim_symbolic::derive(&graph).expect("derives");
            graphsim_codegen::source(&equations, graph.model(), builtin.source, builtin.path)
                .expect("generates")
        })
    });
    // Compiling every tape of all four modes (dynamics, outputs, Jacobians, parameter
    // sensitivities), what a model file pays at most before it runs compiled.
    let equations = graphsim_symbolic::derive(&graph).expect("derives");
    group.bench_function("compile_tapes", |bench| {
        bench.iter(|| {
            let system = InterpretedSystem::new(equations.clone()).expect("consistent");
            system.compile().expect("compiles");
            system
        })
    });
    group.finish();
}

fn report_ratios() {
    println!("\nratios of medians (the latest estimates of each benchmark):");
    let pairs = [
        ("rate", "generated", "hand_written"),
        ("rate", "interpreted", "generated"),
        ("rate", "compiled", "generated"),
        ("rate", "interpreted", "compiled"),
        ("paper_forward_rtol_1e-5", "interpreted", "generated"),
        ("paper_forward_rtol_1e-5", "compiled", "generated"),
        ("paper_forward_rtol_1e-8", "interpreted", "generated"),
        ("paper_forward_rtol_1e-8", "compiled", "generated"),
        ("sweep_row", "run_with", "summary_with"),
    ];
    for (group, slow, fast) in pairs {
        if let (Some(a), Some(b)) = (median(group, slow), median(group, fast)) {
            println!(
                "  {group}: {slow} {:.1} ns / {fast} {:.1} ns = {:.2}",
                a,
                b,
                a / b
            );
        }
    }
    let part = |id| median("paper_forward_parts", id);
    if let (Some(whole), Some(rates), Some(chained), Some(outputs)) = (
        part("whole_run"),
        part("its_rates"),
        part("its_rates_chained"),
        part("its_outputs"),
    ) {
        println!(
            "  paper_forward_parts: whole run {:.1} µs / its right-hand sides alone {:.1} µs = {:.2}; / the same each waiting for the last {:.1} µs = {:.2} (its outputs alone {:.1} µs)",
            whole / 1e3,
            rates / 1e3,
            whole / rates,
            chained / 1e3,
            whole / chained,
            outputs / 1e3
        );
        let segment_rates = SEGMENT_RATES.get().map(Vec::as_slice).unwrap_or_default();
        // One right-hand side of the segment's mode, from its own calls replayed apart.
        let one = segment_rates
            .iter()
            .find(|(id, _)| *id == REPLAYED_APART)
            .and_then(|&(id, count)| Some(part(id)? / count as f64));
        for (id, count) in segment_rates {
            if let (Some(time), Some(one)) = (part(id), one) {
                println!(
                    "  paper_forward_parts: on the floor's segment, {id} {:.1} µs / its {count} right-hand sides at {one:.1} ns each = {:.2}",
                    time / 1e3,
                    time / (*count as f64 * one)
                );
            }
        }
    }
    if let (Some(d), Some(c)) = (
        median("derive_and_generate", "torque_converter"),
        median("derive_and_generate", "compile_tapes"),
    ) {
        println!(
            "  derive_and_generate: torque_converter {:.1} ms; compiling its tapes {:.2} ms = {:.3} of it",
            d / 1e6,
            c / 1e6,
            c / d
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    right_hand_side(&mut c);
    paper_forward(&mut c);
    run_against_its_calls(&mut c);
    sweep_row(&mut c);
    derivation(&mut c);
    c.final_summary();
    report_ratios();
}
