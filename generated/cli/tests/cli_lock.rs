//! The symbolica lock held by another process: the wait is announced at once with the
//! holder, a timeout is honoured with its own exit code, and `graphsim equations` gives
//! the lock back before it prints.
//!
//! These hold the machine's own lock, not one of their own: graphsim processes that
//! derived under different locks would use symbolica at the same time, which unlicensed
//! symbolica does not allow. The tests take turns.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

static TURNS: Mutex<()> = Mutex::new(());

/// This test's turn, and the lock every graphsim on the machine agrees on.
fn turn() -> (MutexGuard<'static, ()>, std::path::PathBuf) {
    let guard = TURNS.lock().unwrap_or_else(PoisonError::into_inner);
    let lock = graphsim_symbolic::LockOptions::from_env().expect("a readable environment");
    (guard, lock.path)
}

/// A process that holds `lock` (flock(1), as any other graphsim would) for `seconds`,
/// having written its process id into it as graphsim does. `-o`: the lock is flock's
/// own, not inherited by `sleep`, so that killing flock frees it.
fn hold(lock: &Path, seconds: f64) -> Child {
    let child = Command::new("sh")
        .arg("-c")
        .arg("echo $$ > \"$0\"; exec flock -o \"$0\" sleep \"$1\"")
        .arg(lock)
        .arg(seconds.to_string())
        .spawn()
        .expect("sh and flock run");
    // Until flock has the lock: a try from here fails.
    let started = Instant::now();
    while Command::new("flock")
        .args(["-n"])
        .arg(lock)
        .arg("true")
        .status()
        .unwrap()
        .success()
    {
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "flock never took the lock"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn equations(extra: &[&str]) -> Command {
    let mut c = common::graphsim();
    c.args(extra).args(["equations", "rotational_msd"]);
    c
}

#[test]
fn a_timeout_gives_up_naming_the_holder() {
    let (_turn, lock) = turn();
    let mut holder = hold(&lock, 30.0);
    let started = Instant::now();
    let out = equations(&["--lock-timeout", "1"]).output().unwrap();
    let waited = started.elapsed();
    let _ = holder.kill();
    let _ = holder.wait();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{stderr}");
    let named = format!("held by process {}: flock", holder.id());
    assert!(
        stderr.contains(&format!(
            "waiting for the symbolica lock {}",
            lock.display()
        )),
        "{stderr}"
    );
    assert!(stderr.contains(&named), "`{named}` missing from:\n{stderr}");
    assert!(stderr.contains("gave up after 1 s"), "{stderr}");
    assert!(
        waited >= Duration::from_secs(1) && waited < Duration::from_secs(20),
        "{waited:?}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn without_a_timeout_it_waits_and_then_derives() {
    let (_turn, lock) = turn();
    let mut holder = hold(&lock, 1.0);
    let out = equations(&[]).output().unwrap();
    let _ = holder.wait();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("waiting for the symbolica lock"),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("model rotational_msd"));
}

#[test]
fn a_bad_timeout_is_refused() {
    let (_turn, _) = turn();
    let out = equations(&[])
        .env("GRAPHSIM_LOCK_TIMEOUT", "soon")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("GRAPHSIM_LOCK_TIMEOUT=soon is not a number of seconds"),
        "{stderr}"
    );
    let out = equations(&["--lock-timeout", "-1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Equations printed into a pager that is not reading: the process is blocked on its
/// output, and another process can derive meanwhile.
#[test]
fn printing_equations_does_not_hold_the_lock() {
    let (_turn, lock) = turn();
    let dir = common::scratch("lock-pager");
    let ladder = dir.join("ladder.toml");
    let made = common::graphsim()
        .args(["family", "rc-ladder", "--stages", "2000", "--out"])
        .arg(&ladder)
        .output()
        .unwrap();
    assert!(made.status.success());
    let mut printing = common::graphsim()
        .arg("equations")
        .arg(&ladder)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The first bytes say the derivation is done and printing has begun; the rest
    // (far more than a pipe holds) waits for a reader that does not come yet.
    let mut first = [0u8; 5];
    std::io::Read::read_exact(printing.stdout.as_mut().unwrap(), &mut first).unwrap();
    assert_eq!(&first, b"model");
    std::thread::sleep(Duration::from_millis(200));
    let free = Command::new("flock")
        .arg("-n")
        .arg(&lock)
        .arg("true")
        .status()
        .unwrap();
    let _ = printing.kill();
    let _ = printing.wait();
    assert!(
        free.success(),
        "the lock is free while the equations are printed"
    );
}
