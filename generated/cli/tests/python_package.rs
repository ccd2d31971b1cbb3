//! The Python package as a user gets it: `pip install ./python` (a release build by
//! maturin, offline, into the `.venv` that `.ci/run` makes), then its pytest suite,
//! which compares it with this build's `graphsim` CLI, runs a Dask LocalCluster on the
//! loopback interface, and runs the example script.

mod common;

use common::root;
use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_python_package_installs_and_passes_its_tests() {
    let python = common::python_with("pytest", "python/requirements-test.txt");
    let bin = python.parent().map(PathBuf::from).unwrap_or_default();
    let path = std::env::join_paths(std::iter::once(bin).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .unwrap();
    // A build directory of its own: this test's cargo cannot wait on the one running it.
    let target = root().join("target/python");
    let installed = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args([
            "--no-build-isolation",
            "--no-index",
            "--no-deps",
            "--force-reinstall",
        ])
        .arg(root().join("python"))
        .env("PATH", &path)
        .env("CARGO_TARGET_DIR", &target)
        .env("CARGO_NET_OFFLINE", "true")
        .status()
        .expect("pip runs");
    assert!(installed.success(), "pip install ./python failed");
    // Inside `unshare -n` the loopback interface is down; the Dask cluster needs it.
    // Outside a namespace of our own this fails harmlessly (it is up already).
    let _ = Command::new("ip")
        .args(["link", "set", "lo", "up"])
        .status();
    let tested = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root().join("python/tests"))
        .current_dir(root())
        .env("PATH", &path)
        .env("GRAPHSIM_BIN", env!("CARGO_BIN_EXE_graphsim"))
        .env("GRAPHSIM_PYTHON_OUT", root().join("target/python-tests"))
        .status()
        .expect("pytest runs");
    assert!(
        tested.success(),
        "the Python package's tests failed (pytest's report is above)"
    );
}
