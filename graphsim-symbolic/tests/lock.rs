//! The lock through the API: a library user waiting for another process's derivation
//! hears about it once, with the holder, and gets a typed timeout; once the holder is
//! gone the same process derives. (Its own test binary: it holds the machine's lock.)

use graphsim_symbolic::{DeriveError, LockOptions, Options, WorkerError};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static WAITS_TOLD: AtomicUsize = AtomicUsize::new(0);

fn told(_: &graphsim_symbolic::LockHolder) {
    WAITS_TOLD.fetch_add(1, Ordering::SeqCst);
}

#[test]
fn a_held_lock_is_a_typed_timeout_then_a_derivation() {
    let lock = LockOptions::default().path;
    let mut holder = Command::new("sh")
        .arg("-c")
        .arg("echo $$ > \"$0\"; exec flock -o \"$0\" sleep 30")
        .arg(&lock)
        .spawn()
        .unwrap();
    let started = Instant::now();
    while Command::new("flock")
        .arg("-n")
        .arg(&lock)
        .arg("true")
        .status()
        .unwrap()
        .success()
    {
        assert!(started.elapsed() < Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(20));
    }
    let impatient = LockOptions::default()
        .with_timeout(Duration::from_millis(300))
        .on_wait(told);
    let options = Options::default().with_lock(impatient);
    let outcome = graphsim_symbolic::identical_with("a + b", "b + a", &options);
    let _ = holder.kill();
    let _ = holder.wait();
    let Err(DeriveError::Worker(WorkerError::LockTimeout {
        holder: named,
        seconds,
    })) = outcome
    else {
        panic!("{outcome:?}");
    };
    assert_eq!(named.path, lock);
    assert_eq!(named.process.map(|(pid, _)| pid), Some(holder.id()));
    assert!((seconds - 0.3).abs() < 1e-9);
    assert_eq!(WAITS_TOLD.load(Ordering::SeqCst), 1);
    assert!(graphsim_symbolic::identical("a + b", "b + a").unwrap());
}
