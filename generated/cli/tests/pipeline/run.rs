//! One fuzz case through the whole pipeline, each command a process of its own under a
//! time and memory budget: check, derivation with a short interpreted simulation, code
//! generation, and sometimes sensitivities. A case fails when a command panics, aborts,
//! is killed, hangs past its budget, reports an internal error, or exits with a code
//! the README does not give for what it met.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space one command may take: the symbolica worker's stack is reserved (512
/// MiB), the rest is what a small model may need many times over.
const MEMORY_BYTES: u64 = 4 << 30;

/// What a command did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Exited with a code graphsim documents (0 ok, 2 bad input, 3 numerical).
    Clean(i32),
    /// Anything else: the reason, for the report.
    Failed(String),
}

/// A command line of a case, relative to its directory.
pub type Args = Vec<String>;

/// Runs `graphsim args` in `dir` with the budget; stdout and stderr go to files (a
/// pipe nobody reads would stall a chatty command and look like a hang).
pub fn run(dir: &Path, args: &[String], budget: Duration) -> (Outcome, String) {
    let stdout = dir.join("stdout.txt");
    let stderr_path = dir.join("stderr.txt");
    let mut command = budgeted();
    command
        .arg(env!("CARGO_BIN_EXE_graphsim"))
        .args(args)
        .current_dir(dir)
        .env("SYMBOLICA_HIDE_BANNER", "1")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&stdout).expect("a file for stdout"))
        .stderr(std::fs::File::create(&stderr_path).expect("a file for stderr"));
    let mut child = command.spawn().expect("graphsim starts");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("the child can be waited for") {
            break Some(status);
        }
        if started.elapsed() > budget {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    let outcome = match status {
        None => Outcome::Failed(format!("no answer within {budget:?}")),
        Some(status) => classify(status.code(), &stderr),
    };
    (outcome, stderr)
}

/// `prlimit` caps the address space where util-linux has it.
fn budgeted() -> Command {
    let has_prlimit = Command::new("prlimit")
        .arg("--version")
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if has_prlimit {
        let mut c = Command::new("prlimit");
        c.arg(format!("--as={MEMORY_BYTES}")).arg("--");
        c
    } else {
        Command::new("env")
    }
}

fn classify(code: Option<i32>, stderr: &str) -> Outcome {
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        return Outcome::Failed("panic".to_owned());
    }
    if stderr.contains("internal error") {
        return Outcome::Failed("internal error".to_owned());
    }
    match code {
        Some(c @ (0 | 2 | 3)) => Outcome::Clean(c),
        Some(c) => Outcome::Failed(format!("exit code {c}")),
        None => {
            Outcome::Failed("killed by a signal (an abort, a stack overflow or memory)".to_owned())
        }
    }
}

/// The states a valid model's check reports, if it is valid.
pub fn states(dir: &Path, budget: Duration) -> (Outcome, Option<Vec<String>>) {
    let args: Args = vec!["check".into(), "model.toml".into(), "--json".into()];
    let (outcome, _) = run(dir, &args, budget);
    let text = std::fs::read_to_string(dir.join("stdout.txt")).unwrap_or_default();
    let json: Option<serde_json::Value> = serde_json::from_str(&text).ok();
    let states = json
        .filter(|j| j["valid"] == serde_json::Value::Bool(true))
        .map(|j| {
            j["states"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|s| s["name"].as_str().map(str::to_owned))
                        .collect()
                })
                .unwrap_or_default()
        });
    (outcome, states)
}

/// Keeps a failing case where the regression test replays it: its files, and each
/// command that failed as a line of `commands` (arguments and the reason, tab-separated).
pub fn save(dir: &Path, args: &[String], reason: &str, into: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let target = into.join(name);
    let _ = std::fs::create_dir_all(&target);
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        let keep = path.extension().is_some_and(|e| e == "toml");
        if keep {
            let _ = std::fs::copy(&path, target.join(entry.file_name()));
        }
    }
    // One line per failing command of the case, as the replay reads them.
    let line = format!("{}\t# {reason}\n", args.join("\t"));
    let _ = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(target.join("commands"))
        .and_then(|mut file| std::io::Write::write_all(&mut file, line.as_bytes()));
    target
}
