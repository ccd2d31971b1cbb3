//! Fuzzing the model reader and validator: mutated model files must never panic, only
//! return diagnostics. Short in CI; `GRAPHSIM_FUZZ_SECONDS=600 cargo test -p graphsim-core
//! --test fuzz --release -- --ignored` runs it for ten minutes.

use graphsim_core::{check, parse_model};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};

/// The shipped model files, each with its path: a component's file (`models/components`)
/// is found beside the mutated parent, so that `[[component]]` entries are fuzzed too.
fn seeds() -> Vec<(PathBuf, String)> {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut seeds: Vec<(PathBuf, String)> = [models.clone(), models.join("components")]
        .iter()
        .flat_map(|dir| std::fs::read_dir(dir).unwrap())
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "toml").then(|| {
                let text = std::fs::read_to_string(&p).unwrap();
                (p, text)
            })
        })
        .collect();
    seeds.sort();
    seeds
}

/// One mutation of a model file's text.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Truncate(usize),
    ReplaceByte(usize, u8),
    InsertText(usize, String),
    ReplaceToken(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let tokens = prop_oneof![
        Just("\"\"".to_owned()),
        Just("0".to_owned()),
        Just("-1e309".to_owned()),
        Just("nan".to_owned()),
        Just("[".to_owned()),
        Just("{ }".to_owned()),
        Just("\"g\"".to_owned()),
        Just("\"port\"".to_owned()),
        Just("\"one_way_clutch\"".to_owned()),
        Just("\"x/0\"".to_owned()),
        Just("\"sign(\"".to_owned()),
        Just("\"tau_5*omega_5^Q\"".to_owned()),
        "[a-z_]{1,8}",
        "\"[ -~]{0,12}\"",
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::ReplaceByte(a, b)),
        (any::<usize>(), "[ -~\n]{0,30}").prop_map(|(a, t)| Mutation::InsertText(a, t)),
        (any::<usize>(), tokens).prop_map(|(a, t)| Mutation::ReplaceToken(a, t)),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let n = lines.len().max(1);
    match m {
        Mutation::DeleteLine(i) => {
            if !lines.is_empty() {
                lines.remove(i % n);
            }
        }
        Mutation::DuplicateLine(i) => {
            if !lines.is_empty() {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
        }
        Mutation::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
        Mutation::Truncate(at) => {
            let mut s = lines.join("\n");
            let mut cut = at % (s.len() + 1);
            while !s.is_char_boundary(cut) {
                cut -= 1;
            }
            s.truncate(cut);
            return s;
        }
        Mutation::ReplaceByte(at, b) => {
            let mut bytes = lines.join("\n").into_bytes();
            if !bytes.is_empty() {
                let k = at % bytes.len();
                bytes[k] = *b;
            }
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Mutation::InsertText(at, t) => {
            let mut s = lines.join("\n");
            let mut k = at % (s.len() + 1);
            while !s.is_char_boundary(k) {
                k -= 1;
            }
            s.insert_str(k, t);
            return s;
        }
        Mutation::ReplaceToken(at, t) => {
            // Replace the value after an `=` on some line.
            if !lines.is_empty() {
                let i = at % n;
                if let Some((key, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{key}= {t}");
                }
            }
        }
    }
    lines.join("\n")
}

fn read_and_check(path: &Path, text: &str) {
    let loaded = parse_model(path, text);
    let rendered = graphsim_core::diagnostic::render(&loaded.diagnostics, Some(&loaded.source));
    let _ = rendered;
    if let Some(model) = &loaded.model {
        let report = check(model);
        let _ = report.render(&loaded.source);
        if let Some(graph) = &report.graph {
            let _ = (graph.states(), graph.modes());
            let _ = graphsim_core::write_model(model);
        }
    }
}

fn fuzz(cases: u32, seconds: Option<u64>) {
    let seeds = seeds();
    let deadline = seconds.map(|s| std::time::Instant::now() + std::time::Duration::from_secs(s));
    let mut rounds = 0u64;
    loop {
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        let strategy = (0..seeds.len(), proptest::collection::vec(mutation(), 1..6));
        runner
            .run(&strategy, |(seed, mutations)| {
                let (path, mut text) = seeds[seed].clone();
                for m in &mutations {
                    text = apply(&text, m);
                }
                read_and_check(&path, &text);
                Ok(())
            })
            .unwrap();
        rounds += 1;
        if deadline.is_none_or(|d| std::time::Instant::now() >= d) {
            break;
        }
    }
    eprintln!("fuzzed {} mutated model files", rounds * u64::from(cases));
}

#[test]
fn mutated_model_files_never_panic_the_reader_or_the_validator() {
    fuzz(1500, None);
}

#[test]
#[ignore = "long-running: set GRAPHSIM_FUZZ_SECONDS"]
fn fuzz_for_a_while() {
    let seconds = std::env::var("GRAPHSIM_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    fuzz(5000, Some(seconds));
}
