//! The paper-forward run against scipy's: `tests/scipy/bench_paper_forward.py` writes the
//! torque converter's equations from the spec in numpy, integrates them with solve_ivp's
//! RK45 and its event location (the stator locked until its reaction falls to zero, then
//! free until it reaches 80 rad/s), and checks that graphsim's CLI finds the unlock and
//! the stop at the same times. The same script, without `--check`, is the benchmark.

mod common;

#[test]
fn scipy_finds_the_unlock_and_the_stop_where_graphsim_does() {
    let python = common::python_with("scipy", "tests/scipy/requirements.txt");
    let output = std::process::Command::new(python)
        .arg(common::root().join("tests/scipy/bench_paper_forward.py"))
        .arg("--check")
        .arg(env!("CARGO_BIN_EXE_graphsim"))
        .output()
        .expect("python runs");
    assert!(
        output.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let printed = String::from_utf8_lossy(&output.stdout);
    assert!(printed.contains("scipy RK45: unlock 7.85"), "{printed}");
}
