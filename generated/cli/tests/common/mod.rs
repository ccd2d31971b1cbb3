//! What the CLI tests share: the `graphsim` binary run from the repository root, and
//! scratch directories of their own.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root, where `models/` is.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `graphsim` binary, to run from the repository root.
pub fn graphsim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_graphsim"));
    c.current_dir(root());
    c
}

/// Runs `graphsim` with `args` and waits for it.
pub fn run(args: &[&str]) -> Output {
    graphsim().args(args).output().expect("graphsim runs")
}

/// A fresh directory for one test's files, removed when the test is done with it (some
/// hold trajectories of hundreds of megabytes).
pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("graphsim-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

#[derive(Debug)]
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The Python of the environment `.ci/run` makes (`.venv` at the repository root, or
/// `GRAPHSIM_PYTHON`), checked to have `module`, which `requirements` installs.
pub fn python_with(module: &str, requirements: &str) -> PathBuf {
    let python = std::env::var_os("GRAPHSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"));
    let has_it = Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_it,
        "this test needs the Python module {module}: `python3 -m venv .venv && .venv/bin/pip install -r {requirements}` \
         at the repository root (as .ci/run does), or GRAPHSIM_PYTHON naming a Python with it ({} has none)",
        python.display()
    );
    python
}
