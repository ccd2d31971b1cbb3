//! What components cost: the RC ladder written as an array of `models/components/
//! rc_stage.toml` against the same ladder written flat (`graphsim family`'s file), read
//! and checked, and read, checked and derived. Criterion samples both at 1000 stages; at
//! 10,000 the derivation takes seconds, so each is timed once, in the same run. It prints
//! each pair's times and the array's ratio to the flat file.
//!
//! `cargo fetch && unshare -n -- cargo bench -p graphsim-codegen --bench components --offline`

use criterion::{BenchmarkId, Criterion};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[path = "../../benches/support.rs"]
mod support;
use support::median;

/// Where the two model files of `stages` stages are written: the array beside its stage.
fn files(stages: usize) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("graphsim-components-bench-{stages}"));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components");
    let stage = std::fs::read_to_string(shipped.join("rc_stage.toml")).expect("the stage");
    let ladder = std::fs::read_to_string(shipped.join("rc_ladder.toml")).expect("the ladder");
    let array = ladder.replace("count = 3", &format!("count = {stages}"));
    assert_ne!(array, ladder, "rc_ladder.toml's count is 3");
    std::fs::write(dir.join("rc_stage.toml"), stage).expect("writes");
    std::fs::write(dir.join("array.toml"), array).expect("writes");
    let flat = graphsim_core::write_model(&graphsim_core::families::rc_ladder(stages));
    std::fs::write(dir.join("flat.toml"), flat).expect("writes");
    (dir.join("array.toml"), dir.join("flat.toml"))
}

/// The model file read and checked: its graph.
fn checked(path: &Path) -> graphsim_core::Graph {
    let loaded = graphsim_core::read_model_file(path);
    loaded.checked().0.expect("a valid model")
}

/// Read, checked and derived (without the sensitivities a run does not need).
fn derived(path: &Path) -> usize {
    let options = graphsim_symbolic::Options::default().without_sensitivities();
    let equations = graphsim_symbolic::derive_with(&checked(path), options).expect("derives");
    equations.modes.len()
}

const SAMPLED: usize = 1000;
const TIMED_ONCE: usize = 10_000;

fn main() {
    let mut criterion = Criterion::default().sample_size(10).configure_from_args();
    let (array, flat) = files(SAMPLED);
    for (stage, run) in [
        (
            "check",
            (|p: &Path| checked(p).model().edges.len()) as fn(&Path) -> usize,
        ),
        ("check_and_derive", derived),
    ] {
        let mut group = criterion.benchmark_group(format!("components_{stage}"));
        for (label, path) in [("array", &array), ("flat", &flat)] {
            group.bench_with_input(BenchmarkId::new(label, SAMPLED), path, |b, p| {
                b.iter(|| black_box(run(p)))
            });
        }
        group.finish();
    }
    criterion.final_summary();
    println!("\nthe {SAMPLED}-stage ladder, medians (criterion):");
    for stage in ["check", "check_and_derive"] {
        let group = format!("components_{stage}");
        let of = |label: &str| median(&group, &format!("{label}/{SAMPLED}"));
        if let (Some(a), Some(f)) = (of("array"), of("flat")) {
            println!(
                "  {stage:<17} array {:>9.3} ms  flat {:>9.3} ms  array/flat {:.2}",
                a / 1e6,
                f / 1e6,
                a / f
            );
        }
    }
    let (array, flat) = files(TIMED_ONCE);
    println!("the {TIMED_ONCE}-stage ladder, timed once:");
    for (stage, run) in [
        (
            "check",
            (|p: &Path| checked(p).model().edges.len()) as fn(&Path) -> usize,
        ),
        ("check_and_derive", derived),
    ] {
        let time = |path: &Path| {
            let started = Instant::now();
            black_box(run(path));
            started.elapsed().as_secs_f64()
        };
        let (a, f) = (time(&array), time(&flat));
        println!(
            "  {stage:<17} array {a:>9.3} s   flat {f:>9.3} s   array/flat {:.2}",
            a / f
        );
    }
}
