//! How the pipeline grows with the model: the RC ladder, the mass-spring-damper chain and
//! the rotational chain of N stages, N = 10 … 10,000, through every stage a user waits
//! for: tree selection, the cutset and circuit matrices, validation as a whole (`check`),
//! symbolic derivation, code generation, model file to Rust source (`pipeline`: check,
//! derivation and generation), rustc's release build of the generated source, one
//! right-hand side call (generated, and interpreted from the IR as a model file runs without
//! rustc), and the family's step scenario simulated.
//!
//! Criterion times every stage up to N = 1000 (ten samples at least); at N = 10,000 the
//! symbolic stages take seconds, so they are timed once, in the same run. The compiled
//! stages build a small crate per model under `target/scale-crates` that links the
//! generated simulator with graphsim-core and reports its own medians. At the end it
//! prints each stage's medians and growth exponent from N = 1000 to 10,000.
//!
//! `cargo fetch && unshare -n -- cargo bench -p graphsim-codegen --bench scale --offline`
//! (with `GRAPHSIM_SCALE_QUICK=1`, criterion's part alone; with
//! `GRAPHSIM_SCALE_LARGEST=1000`, sizes up to 1000 only; with
//! `GRAPHSIM_SCALE_FAMILIES=stiff-rc-ladder`, the listed families only, comma-separated).

use criterion::{BenchmarkId, Criterion};
use graphsim_core::families::{FAMILIES, family};
use graphsim_core::matrices::{Endpoints, fundamental_matrices};
use graphsim_core::tree::{TreeEdge, normal_tree};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[path = "../../benches/support.rs"]
mod support;
use support::median;

const ALL_SIZES: [usize; 4] = [10, 100, 1000, 10_000];

/// The sizes of this run: all, or up to `GRAPHSIM_SCALE_LARGEST`.
fn sizes() -> Vec<usize> {
    let largest = std::env::var("GRAPHSIM_SCALE_LARGEST")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    ALL_SIZES.into_iter().filter(|&n| n <= largest).collect()
}
/// The families of this run: all, or those `GRAPHSIM_SCALE_FAMILIES` lists.
fn families() -> Vec<&'static str> {
    let wanted = std::env::var("GRAPHSIM_SCALE_FAMILIES").ok();
    FAMILIES
        .iter()
        .copied()
        .filter(|name| {
            wanted
                .as_deref()
                .is_none_or(|list| list.split(',').any(|w| w.trim() == *name))
        })
        .collect()
}

/// The largest size criterion samples the symbolic stages at.
const SAMPLED: usize = 1000;
/// The symbolic and compiled stages, in the order of the report.
const STAGES: [&str; 12] = [
    "tree",
    "matrices",
    "check",
    "derive",
    "generate",
    "pipeline",
    "compile",
    "rhs",
    "interpreted rhs",
    "tape compile",
    "compiled rhs",
    "simulate",
];

/// The edges and endpoints tree selection and the matrix builder take, from a checked graph.
struct Structure {
    nodes: usize,
    ids: Vec<String>,
    kinds: Vec<graphsim_core::EdgeKind>,
    endpoints: Vec<Endpoints>,
}

impl Structure {
    fn of(graph: &graphsim_core::Graph) -> Structure {
        let endpoints = graph
            .topology()
            .edge_indices()
            .map(|e| {
                let (from, to) = graph.topology().edge_endpoints(e).expect("an edge");
                Endpoints {
                    from: graph.topology()[from],
                    to: graph.topology()[to],
                }
            })
            .collect();
        Structure {
            nodes: graph.model().nodes.len(),
            ids: graph.model().edges.iter().map(|e| e.id.clone()).collect(),
            kinds: graph.kinds().to_vec(),
            endpoints,
        }
    }

    fn tree_edges(&self) -> Vec<TreeEdge<'_>> {
        self.ids
            .iter()
            .zip(&self.kinds)
            .zip(&self.endpoints)
            .map(|((id, kind), ends)| TreeEdge {
                id,
                kind: *kind,
                from: ends.from,
                to: ends.to,
            })
            .collect()
    }
}

fn graph_of(name: &str, n: usize) -> graphsim_core::Graph {
    graphsim_core::check(&family(name, n).expect("a family"))
        .graph
        .expect("valid")
}

fn structure(c: &mut Criterion) {
    for name in families() {
        let mut tree = c.benchmark_group(format!("tree_{name}"));
        tree.sample_size(10);
        let graphs: Vec<(usize, graphsim_core::Graph, Structure)> = sizes()
            .iter()
            .map(|&n| {
                let graph = graph_of(name, n);
                let structure = Structure::of(&graph);
                (n, graph, structure)
            })
            .collect();
        for (n, _, s) in &graphs {
            let edges = s.tree_edges();
            tree.bench_with_input(BenchmarkId::from_parameter(n), &edges, |b, edges| {
                b.iter(|| black_box(normal_tree(s.nodes, edges, &[])))
            });
        }
        tree.finish();
        let mut matrices = c.benchmark_group(format!("matrices_{name}"));
        matrices.sample_size(10);
        for (n, graph, s) in &graphs {
            matrices.bench_with_input(BenchmarkId::from_parameter(n), graph, |b, graph| {
                b.iter(|| {
                    black_box(fundamental_matrices(
                        s.nodes,
                        &s.endpoints,
                        &graph.tree().branches,
                        &graph.tree().chords,
                    ))
                })
            });
        }
        matrices.finish();
        let mut check = c.benchmark_group(format!("check_{name}"));
        check.sample_size(10);
        for n in sizes() {
            let model = family(name, n).expect("a family");
            check.bench_with_input(BenchmarkId::from_parameter(n), &model, |b, model| {
                b.iter(|| black_box(graphsim_core::check(model).graph.expect("valid")))
            });
        }
        check.finish();
    }
}

fn source_of(model: &graphsim_core::Model) -> String {
    let graph = graphsim_core::check(model).graph.expect("valid");
    let equations = graphsim_symbolic::derive(&graph).expect("derives");
    let text = graphsim_core::write_model(model);
    graphsim_codegen::source(&equations, graph.model(), &text, "bench").expect("generates")
}

fn symbolic(c: &mut Criterion) {
    let sampled: Vec<usize> = sizes().into_iter().filter(|&n| n <= SAMPLED).collect();
    for name in families() {
        let mut derive = c.benchmark_group(format!("derive_{name}"));
        derive.sample_size(10);
        let mut derived = Vec::new();
        for &n in &sampled {
            let graph = graph_of(name, n);
            derive.bench_with_input(BenchmarkId::from_parameter(n), &graph, |b, graph| {
                b.iter(|| black_box(graphsim_symbolic::derive(graph).expect("derives")))
            });
            derived.push((
                n,
                graphsim_symbolic::derive(&graph).expect("derives"),
                graph,
            ));
        }
        derive.finish();
        let mut generate = c.benchmark_group(format!("generate_{name}"));
        generate.sample_size(10);
        for (n, equations, graph) in &derived {
            generate.bench_with_input(BenchmarkId::from_parameter(n), equations, |b, eq| {
                b.iter(|| {
                    black_box(
                        graphsim_codegen::source(eq, graph.model(), "", "bench")
                            .expect("generates"),
                    )
                })
            });
        }
        generate.finish();
        let mut pipeline = c.benchmark_group(format!("pipeline_{name}"));
        pipeline.sample_size(10);
        for &n in &sampled {
            let model = family(name, n).expect("a family");
            pipeline.bench_with_input(BenchmarkId::from_parameter(n), &model, |b, model| {
                b.iter(|| black_box(source_of(model)))
            });
        }
        pipeline.finish();
    }
}

/// Every figure of the run: (stage, family) → N → seconds.
type Figures = BTreeMap<(String, String), BTreeMap<usize, f64>>;

fn record(figures: &mut Figures, stage: &str, family: &str, n: usize, seconds: f64) {
    figures
        .entry((stage.to_owned(), family.to_owned()))
        .or_default()
        .insert(n, seconds);
}

fn timed<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let start = Instant::now();
    let out = f();
    (out, start.elapsed().as_secs_f64())
}

/// The symbolic stages at the sizes criterion does not sample: one timed run each.
fn symbolic_once(figures: &mut Figures) {
    for name in families() {
        for n in sizes().into_iter().filter(|&n| n > SAMPLED) {
            let model = family(name, n).expect("a family");
            let (graph, _) = timed(|| graphsim_core::check(&model).graph.expect("valid"));
            let (equations, derive) = timed(|| graphsim_symbolic::derive(&graph).expect("derives"));
            let (_, generate) = timed(|| {
                graphsim_codegen::source(&equations, graph.model(), "", "bench").expect("generates")
            });
            let (_, pipeline) = timed(|| source_of(&model));
            record(figures, "derive", name, n, derive);
            record(figures, "generate", name, n, generate);
            record(figures, "pipeline", name, n, pipeline);
            eprintln!(
                "{name} N={n}: derive {derive:.2} s, generate {generate:.2} s, pipeline {pipeline:.2} s (one run each)"
            );
        }
    }
}

/// The time of one call of `f`: the median of 11 batches of at least 10 ms, as the
/// probe crate times the generated right-hand side.
fn per_call(mut f: impl FnMut()) -> f64 {
    let mut batch = 1u32;
    loop {
        let (_, seconds) = timed(|| (0..batch).for_each(|_| f()));
        if seconds > 0.01 {
            break;
        }
        batch *= 2;
    }
    let mut times: Vec<f64> = (0..11)
        .map(|_| timed(|| (0..batch).for_each(|_| f())).1 / f64::from(batch))
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The model file's path without rustc, at the probe's state and inputs: the right-hand
/// side (`rate` in mode 0 of the IR) by the register interpreter and as machine code
/// compiled at run time, and that compilation (every tape of the model, once).
fn interpreted(figures: &mut Figures) {
    use graphsim_core::sim::{Execution, HybridSystem, InterpretedSystem};
    for name in families() {
        for n in sizes() {
            let graph = graph_of(name, n);
            let equations = graphsim_symbolic::derive(&graph).expect("derives");
            let system = InterpretedSystem::new(equations).expect("consistent");
            let started = Instant::now();
            system.compile().expect("compiles on this machine");
            record(
                figures,
                "tape compile",
                name,
                n,
                started.elapsed().as_secs_f64(),
            );
            let states = system.modes()[0].states.len();
            let q: Vec<f64> = (0..states).map(|i| 0.5 + 0.25 * (i as f64).sin()).collect();
            let u = vec![1.0; system.input_names().len()];
            let runs = [
                (
                    "interpreted rhs",
                    system.clone().with_execution(Execution::Interpreted),
                ),
                ("compiled rhs", system),
            ];
            for (stage, mut system) in runs {
                let mut rate = vec![0.0; states];
                let seconds = per_call(|| {
                    let _ = system.rate(0, 0.0, black_box(&q), &u, &mut rate);
                    black_box(&rate);
                });
                record(figures, stage, name, n, seconds);
            }
        }
    }
}

/// The crate that compiles one generated simulator and times it: one right-hand side
/// call (median of batches of ~10 ms) and the step scenario (median of five runs).
const PROBE_MAIN: &str = r#"
#[allow(clippy::all, unused)]
mod model {
    include!("model.rs");
}
use graphsim_core::sim::{HybridSystem, plan, simulate};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut sim = model::Simulator::default();
    let n = sim.modes()[0].states.len();
    let q: Vec<f64> = (0..n).map(|i| 0.5 + 0.25 * (i as f64).sin()).collect();
    let u = vec![1.0; sim.input_names().len()];
    let mut rate = vec![0.0; n];
    let mut batch = 1u32;
    loop {
        let start = Instant::now();
        for _ in 0..batch {
            assert!(sim.rate(0, 0.0, black_box(&q), &u, &mut rate).is_ok());
            black_box(&rate);
        }
        if start.elapsed().as_secs_f64() > 0.01 {
            break;
        }
        batch *= 2;
    }
    let rhs = median((0..11).map(|_| {
        let start = Instant::now();
        for _ in 0..batch {
            let _ = sim.rate(0, 0.0, black_box(&q), &u, &mut rate);
            black_box(&rate);
        }
        start.elapsed().as_secs_f64() / batch as f64
    }).collect());
    let model = model::model().expect("the model reads back");
    let plan = plan(model, "step", &sim).expect("a plan");
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    let (mut steps, mut factorizations) = (0, 0);
    let simulation = median((0..5).map(|_| {
        let start = Instant::now();
        let run = simulate(&mut sim, &plan.setup(&inputs)).expect("it runs");
        (steps, factorizations) = (run.accepted_steps, run.factorizations);
        start.elapsed().as_secs_f64()
    }).collect());
    println!("rhs {rhs:e} simulate {simulation:e} steps {steps} factorizations {factorizations}");
}
"#;

fn probe_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/scale-crates")
}

/// Writes the probe crate for `source` into `dir`.
fn write_probe(dir: &Path, crate_name: &str, source: &str) {
    std::fs::create_dir_all(dir.join("src")).expect("a probe directory");
    let core = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../graphsim-core")
        .canonicalize()
        .expect("graphsim-core is beside graphsim-codegen");
    let manifest = format!(
        "[package]\nname = \"{crate_name}\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n\
         [dependencies]\ngraphsim-core = {{ path = {:?} }}\n\n[workspace]\n",
        core.display().to_string()
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).expect("a manifest");
    std::fs::write(dir.join("src/main.rs"), PROBE_MAIN).expect("a main");
    std::fs::write(dir.join("src/model.rs"), source).expect("the generated source");
}

fn cargo_build(dir: &Path) -> f64 {
    let target = probe_root().join("target");
    let (status, seconds) = timed(|| {
        Command::new(env!("CARGO"))
            .args(["build", "--release", "--offline", "--quiet"])
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(dir)
            .status()
            .expect("cargo runs")
    });
    assert!(status.success(), "the probe in {} builds", dir.display());
    seconds
}

/// rustc's release build of each generated source, then the probe's own timings.
fn compiled(figures: &mut Figures) {
    // graphsim-core is built once, first, so that each figure is the generated code's.
    let warm = probe_root().join("warm-up");
    write_probe(
        &warm,
        "warm-up",
        &source_of(&family("rc-ladder", 1).expect("a family")),
    );
    cargo_build(&warm);
    for name in families() {
        for n in sizes() {
            let crate_name = format!("{name}-{n}");
            let dir = probe_root().join(&crate_name);
            write_probe(
                &dir,
                &crate_name,
                &source_of(&family(name, n).expect("a family")),
            );
            let compile = cargo_build(&dir);
            let binary = probe_root().join("target/release").join(&crate_name);
            let output = Command::new(&binary)
                .current_dir(&dir)
                .output()
                .expect("the probe runs");
            assert!(
                output.status.success(),
                "{crate_name}: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            let text = String::from_utf8_lossy(&output.stdout);
            let words: Vec<&str> = text.split_whitespace().collect();
            let value = |key: &str| -> f64 {
                let at = words
                    .iter()
                    .position(|w| *w == key)
                    .expect("the probe reports it");
                words[at + 1].parse().expect("a number")
            };
            record(figures, "compile", name, n, compile);
            record(figures, "rhs", name, n, value("rhs"));
            record(figures, "simulate", name, n, value("simulate"));
            eprintln!(
                "{crate_name}: compile {compile:.1} s, rhs {:.3} us, simulate {:.4} s ({} steps, {} factorizations)",
                value("rhs") * 1e6,
                value("simulate"),
                value("steps"),
                value("factorizations")
            );
        }
    }
}

fn shown(seconds: f64) -> String {
    if seconds >= 1.0 {
        format!("{seconds:.2} s")
    } else if seconds >= 1e-3 {
        format!("{:.2} ms", seconds * 1e3)
    } else {
        format!("{:.2} us", seconds * 1e6)
    }
}

fn report(mut figures: Figures) {
    for stage in [
        "tree", "matrices", "check", "derive", "generate", "pipeline",
    ] {
        for name in families() {
            for n in sizes() {
                if let Some(ns) = median(&format!("{stage}_{name}"), &n.to_string()) {
                    record(&mut figures, stage, name, n, ns * 1e-9);
                }
            }
        }
    }
    println!("\nmedians and growth exponents from N = 1000 to 10,000 (markdown):\n");
    println!("| stage | family | N = 10 | 100 | 1000 | 10,000 | exponent |");
    println!("|---|---|---|---|---|---|---|");
    for stage in STAGES {
        for name in families() {
            let Some(times) = figures.get(&(stage.to_string(), name.to_string())) else {
                continue;
            };
            let cells: Vec<String> = ALL_SIZES
                .iter()
                .map(|n| times.get(n).map_or("—".to_owned(), |&t| shown(t)))
                .collect();
            let exponent = match (times.get(&1000), times.get(&10_000)) {
                (Some(a), Some(b)) => format!("{:.2}", (b / a).log10()),
                _ => "—".to_owned(),
            };
            println!("| {stage} | {name} | {} | {exponent} |", cells.join(" | "));
        }
    }
    println!("\nright-hand side against the generated one, per N (markdown):\n");
    println!("| path | family | N = 10 | 100 | 1000 | 10,000 |");
    println!("|---|---|---|---|---|---|");
    for path in ["interpreted rhs", "compiled rhs"] {
        for name in families() {
            let key = |stage: &str| figures.get(&(stage.to_owned(), name.to_owned()));
            let (Some(slower), Some(generated)) = (key(path), key("rhs")) else {
                continue;
            };
            let cells: Vec<String> = ALL_SIZES
                .iter()
                .map(|n| match (slower.get(n), generated.get(n)) {
                    (Some(i), Some(g)) => format!("{:.1}", i / g),
                    _ => "—".to_owned(),
                })
                .collect();
            println!("| {path} / rhs | {name} | {} |", cells.join(" | "));
        }
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    structure(&mut c);
    symbolic(&mut c);
    c.final_summary();
    let mut figures = Figures::new();
    // The one-off and compiled stages take minutes; GRAPHSIM_SCALE_QUICK skips them.
    if std::env::var_os("GRAPHSIM_SCALE_QUICK").is_none() {
        symbolic_once(&mut figures);
        compiled(&mut figures);
        interpreted(&mut figures);
    }
    report(figures);
}
