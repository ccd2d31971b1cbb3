//! Interrupting `graphsim simulate` while it writes never leaves a half-written file:
//! the output is either the earlier file, untouched, or the complete new one, and no
//! temporary file stays behind.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn killing_a_run_mid_write_leaves_no_partial_output() {
    let dir = common::scratch("interrupt");
    let out = dir.join("big.csv");
    let run = |out: &Path| {
        common::graphsim()
            .args([
                "simulate",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--output-step",
                "2e-5",
            ])
            .arg("--out")
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    // A complete run, for the size of a complete file.
    let complete = dir.join("complete.csv");
    assert!(run(&complete).wait().unwrap().success());
    let complete_lines = std::fs::read_to_string(&complete).unwrap().lines().count();
    assert!(
        complete_lines > 800_000,
        "a large file: {complete_lines} lines"
    );
    let mut interrupted = 0;
    for delay_ms in (0..20).map(|k| 40 * k) {
        std::fs::write(&out, "EARLIER\n").unwrap();
        let mut child = run(&out);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .arg("-TERM")
            .arg(child.id().to_string())
            .status();
        let status = child.wait().unwrap();
        if !status.success() {
            interrupted += 1;
        }
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text == "EARLIER\n" || text.lines().count() == complete_lines && text.ends_with('\n'),
            "after an interrupt at {delay_ms} ms the output is neither the earlier file nor complete ({} lines)",
            text.lines().count()
        );
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
            .collect();
        assert!(
            leftovers.is_empty(),
            "temporary files left after an interrupt at {delay_ms} ms: {leftovers:?}"
        );
    }
    assert!(interrupted > 0, "some runs were interrupted");
}

/// SIGHUP, SIGINT and SIGTERM end a run with 128 plus the signal's number, as shells
/// report them, whatever the run was doing.
#[test]
fn each_signal_exits_with_its_conventional_code() {
    for (signal, code) in [("HUP", 129), ("INT", 130), ("TERM", 143)] {
        let child = common::graphsim()
            .args([
                "simulate",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--repeat",
                "100000",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(300));
        let _ = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status();
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}
