//! Fuzzing the whole pipeline: random models of every edge kind, with transducers,
//! switches, includes and component hierarchies (instances, arrays, a part of parts), then mutated toward the bounds (huge numbers, deep nesting,
//! long chains, cycles, too many modes, broken structure, hostile names, numeric faults)
//! and run through check, derivation with a short interpreted simulation, code
//! generation and sensitivities, each a process under a time and memory budget.
//!
//! CI runs a short seeded sweep; the long run is
//! `GRAPHSIM_FUZZ_SECONDS=600 cargo test -p graphsim-cli --release --test fuzz_pipeline -- --ignored --nocapture`
//! (`GRAPHSIM_FUZZ_SEED` picks the first seed). A failing case is saved under
//! `generated/cli/tests/fuzz-regressions/`, which the regression test replays.

mod common;
mod pipeline;

use pipeline::component;
use pipeline::model::{self, Model};
use pipeline::mutate::{self, Scale};
use pipeline::rng::Rng;
use pipeline::run::{self, Args, Outcome};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Per command: far more than any case needs (the longest chains derive in seconds),
/// so that only a hang runs out.
fn budget() -> Duration {
    Duration::from_secs(if cfg!(debug_assertions) { 120 } else { 60 })
}

fn regressions() -> PathBuf {
    common::root().join("generated/cli/tests/fuzz-regressions")
}

/// What a sweep of cases saw, for the report.
#[derive(Debug, Default)]
struct Tally {
    cases: usize,
    valid: usize,
    simulated: usize,
    /// Cases with components, and those of them that checked.
    with_components: usize,
    valid_with_components: usize,
    by_mutation: BTreeMap<&'static str, usize>,
    by_exit: BTreeMap<i32, usize>,
    largest_edges: usize,
    failures: Vec<String>,
}

/// The model of one seed, with the other files it reads (an included file, a component's
/// part and its leaf), each by its name.
fn case(seed: u64, scale: Scale) -> (Model, Vec<(String, Model)>, Vec<&'static str>, Rng) {
    let mut rng = Rng::new(seed);
    let mut main = model::random_model(&mut rng, "fuzz", "");
    let mut files = Vec::new();
    if rng.chance(0.25) {
        let sub = model::random_model(&mut rng, "sub", "s_");
        let ours = main.nodes.iter().find(|n| n.2).cloned();
        let theirs = sub
            .nodes
            .iter()
            .find(|n| n.2 && Some(n.1) == ours.as_ref().map(|o| o.1));
        let map = match (theirs, ours) {
            (Some(t), Some(o)) => vec![(t.0.clone(), o.0.clone())],
            _ => Vec::new(),
        };
        main.includes.push(("sub.toml".to_owned(), map));
        files.push(("sub.toml".to_owned(), sub));
    }
    if rng.chance(0.3) {
        let mut part = component::part(&mut rng, "part", &main);
        let leaf = rng.chance(0.3).then(|| {
            let leaf = component::part(&mut rng, "leaf", &part);
            let inner = component::instance(&mut rng, &part, &leaf, "leaf.toml", "inner", false);
            part.components.push(inner);
            leaf
        });
        for k in 0..1 + rng.below(2) {
            let array = rng.chance(0.5);
            let used =
                component::instance(&mut rng, &main, &part, "part.toml", &format!("c{k}"), array);
            main.components.push(used);
        }
        files.push(("part.toml".to_owned(), part));
        files.extend(leaf.map(|l| ("leaf.toml".to_owned(), l)));
    }
    let mut mutations = Vec::new();
    for _ in 0..rng.below(3) {
        mutations.push(mutate::mutate(&mut rng, &mut main, scale));
    }
    (main, files, mutations, rng)
}

/// A scenario for every state the check found, sometimes asking for too much.
fn scenario(rng: &mut Rng, inputs: &[String], states: &[String]) -> String {
    let inputs: Vec<String> = inputs
        .iter()
        .map(|u| {
            let form = match rng.below(4) {
                0 => model::number(rng),
                1 => "{ step = { before = 0, after = 1, at = 0.05 } }".to_owned(),
                2 => "{ ramp = { from = 0, to = 2, start = 0, duration = 0.2 } }".to_owned(),
                _ => "{ expr = \"sin(10*t)\" }".to_owned(),
            };
            format!("\"{u}\" = {form}")
        })
        .collect();
    let initial: Vec<String> = states
        .iter()
        .map(|s| format!("\"{s}\" = {}", model::number(rng)))
        .collect();
    let t_end = if rng.chance(0.1) {
        *rng.pick(&["1e300", "1e-300", "-1", "0"])
    } else {
        "0.2"
    };
    let tolerances = if rng.chance(0.1) {
        "rtol = 1e-300, atol = 1e-300"
    } else {
        "rtol = 1e-6, atol = 1e-9"
    };
    let methods: &[&str] = &["rkf45", "dopri5", "ros2", "ros34pw2"];
    let method = rng.pick(methods);
    format!(
        "\n[scenarios.fuzz]\ninputs = {{ {} }}\ninitial = {{ {} }}\nstop = {{ t_end = {t_end} }}\nsolver = {{ method = \"{method}\", {tolerances}, max_steps = 20000 }}\n",
        inputs.join(", "),
        initial.join(", ")
    )
}

/// The commands after the check: a short interpreted run (sometimes with flags that ask
/// for too much), the generated source, and sometimes sensitivities.
fn commands(rng: &mut Rng, m: &Model) -> Vec<Args> {
    let mut simulate: Args = [
        "simulate",
        "model.toml",
        "--scenario",
        "fuzz",
        "--interpreted",
        "--out",
        "run.csv",
    ]
    .map(String::from)
    .to_vec();
    if rng.chance(0.2) {
        simulate.extend([
            "--output-step".to_owned(),
            rng.pick(&["0.01", "1e-300", "1e300", "0"]).to_string(),
        ]);
    }
    let mut all = vec![
        simulate,
        ["generate", "model.toml", "--out", "gen.rs"]
            .map(String::from)
            .to_vec(),
    ];
    if rng.chance(0.2) {
        let parameter = m.parameters[0].0.clone();
        all.push(
            [
                "sensitivity",
                "model.toml",
                "--scenario",
                "fuzz",
                "--params",
                &parameter,
                "--out",
                "sens.csv",
            ]
            .map(String::from)
            .to_vec(),
        );
    }
    all
}

fn run_case(seed: u64, scale: Scale, work: &Path, tally: &mut Tally) {
    let dir = work.join(format!("case-{seed}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (main, files, mutations, mut rng) = case(seed, scale);
    tally.cases += 1;
    tally.with_components += usize::from(!main.components.is_empty());
    tally.largest_edges = tally.largest_edges.max(main.edges.len());
    for m in &mutations {
        *tally.by_mutation.entry(m).or_default() += 1;
    }
    let mut text = model::render(&main);
    if rng.chance(0.08) {
        mutate::damage_text(&mut rng, &mut text);
    }
    for (name, file) in &files {
        std::fs::write(dir.join(name), model::render(file)).unwrap();
    }
    std::fs::write(dir.join("model.toml"), &text).unwrap();
    let (outcome, states) = run::states(&dir, budget());
    let record = |args: &[String], outcome: Outcome, tally: &mut Tally| match outcome {
        Outcome::Clean(code) => *tally.by_exit.entry(code).or_default() += 1,
        Outcome::Failed(reason) => {
            let saved = run::save(&dir, args, &reason, &regressions());
            tally.failures.push(format!(
                "seed {seed} ({mutations:?}): `graphsim {}`: {reason}; saved in {}",
                args.join(" "),
                saved.display()
            ));
        }
    };
    record(
        &["check".into(), "model.toml".into(), "--json".into()],
        outcome,
        tally,
    );
    if let Some(states) = &states {
        tally.valid += 1;
        tally.valid_with_components += usize::from(!main.components.is_empty());
        let mut inputs = main.inputs.clone();
        let included = files.iter().filter(|(name, _)| name == "sub.toml");
        inputs.extend(included.flat_map(|(_, sub)| sub.inputs.iter().cloned()));
        inputs.extend(
            main.components
                .iter()
                .flat_map(|c| c.open_inputs.iter().cloned()),
        );
        text.push_str(&scenario(&mut rng, &inputs, states));
        std::fs::write(dir.join("model.toml"), &text).unwrap();
    }
    for args in commands(&mut rng, &main) {
        let (outcome, _) = run::run(&dir, &args, budget());
        if args[0] == "simulate" && outcome == Outcome::Clean(0) {
            tally.simulated += 1;
        }
        record(&args, outcome, tally);
    }
    if std::env::var_os("GRAPHSIM_FUZZ_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

fn sweep(first_seed: u64, until: impl Fn(usize) -> bool, scale: Scale) -> Tally {
    let work = std::env::temp_dir().join(format!("graphsim-fuzz-{}", std::process::id()));
    let mut tally = Tally::default();
    let mut seed = first_seed;
    while !until(tally.cases) {
        run_case(seed, scale, &work, &mut tally);
        seed += 1;
    }
    if std::env::var_os("GRAPHSIM_FUZZ_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&work);
    }
    tally
}

fn report(tally: &Tally, elapsed: Duration) {
    eprintln!(
        "{} cases in {:.0} s: {} valid, {} simulated; {} with components, {} of them valid; largest {} edges; exits {:?}; mutations {:?}",
        tally.cases,
        elapsed.as_secs_f64(),
        tally.valid,
        tally.simulated,
        tally.with_components,
        tally.valid_with_components,
        tally.largest_edges,
        tally.by_exit,
        tally.by_mutation
    );
    for f in &tally.failures {
        eprintln!("FAILED {f}");
    }
}

/// CI's short, seeded run: the same cases every time.
#[test]
fn the_pipeline_survives_generated_and_mutated_models() {
    let started = Instant::now();
    let tally = sweep(
        1,
        |cases| cases >= 30,
        Scale {
            chain: 40,
            terms: 2000,
        },
    );
    report(&tally, started.elapsed());
    assert!(tally.failures.is_empty(), "{:#?}", tally.failures);
    assert!(
        tally.valid >= 10 && tally.simulated >= 5 && tally.valid_with_components >= 1,
        "the generator makes models that run, of components too: {tally:?}"
    );
}

/// The long run, for as many seconds as `GRAPHSIM_FUZZ_SECONDS` says (default 600).
#[test]
#[ignore]
fn the_pipeline_survives_a_long_fuzz_run() {
    let seconds: u64 = std::env::var("GRAPHSIM_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let seed: u64 = std::env::var("GRAPHSIM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let started = Instant::now();
    let deadline = Duration::from_secs(seconds);
    let tally = sweep(
        seed,
        |_| started.elapsed() >= deadline,
        Scale {
            chain: 2000,
            terms: 200_000,
        },
    );
    report(&tally, started.elapsed());
    assert!(tally.failures.is_empty(), "{:#?}", tally.failures);
}

/// Every case a fuzz run saved, replayed: the command that failed must now end cleanly.
#[test]
fn saved_fuzz_cases_no_longer_fail() {
    let Ok(entries) = std::fs::read_dir(regressions()) else {
        return;
    };
    let work = std::env::temp_dir().join(format!("graphsim-fuzz-replay-{}", std::process::id()));
    for entry in entries.flatten() {
        let case = entry.path();
        let commands = std::fs::read_to_string(case.join("commands"))
            .unwrap_or_else(|e| panic!("{}: no commands to replay: {e}", case.display()));
        let dir = work.join(entry.file_name());
        std::fs::create_dir_all(&dir).unwrap();
        for file in std::fs::read_dir(&case).unwrap().flatten() {
            std::fs::copy(file.path(), dir.join(file.file_name())).unwrap();
        }
        for line in commands.lines() {
            let args: Args = line
                .split('\t')
                .take_while(|a| !a.starts_with('#'))
                .map(str::to_owned)
                .collect();
            let (outcome, stderr) = run::run(&dir, &args, budget());
            assert!(
                matches!(outcome, Outcome::Clean(_)),
                "{}: {line}: {outcome:?}\n{stderr}",
                case.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&work);
}
