//! The symbolica worker's boundary: the lock it holds while it lives, given back by
//! `release`, and a panic inside a derivation returned as a typed error. These tests are
//! a binary of their own so that no other test starts the worker meanwhile, and they
//! take turns.

use graphsim_core::{Edge, ModelBuilder, check};
use graphsim_symbolic::{DeriveError, Options};
use std::fs::{File, TryLockError};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// One test at a time: each starts and releases the worker.
fn turn() -> MutexGuard<'static, ()> {
    static TURN: Mutex<()> = Mutex::new(());
    TURN.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The lock file as another process would open it.
fn another_holder() -> File {
    File::options()
        .read(true)
        .write(true)
        .open(graphsim_symbolic::LockOptions::default().path)
        .expect("the worker made the lock file")
}

/// While the worker lives nobody else can take the lock; `release` ends it and gives the
/// lock back; a later derivation starts it again and holds the lock again.
#[test]
fn a_released_worker_gives_the_lock_back_and_starts_again() {
    let _turn = turn();
    assert!(graphsim_symbolic::identical("(a + b)^2", "a^2 + 2*a*b + b^2").unwrap());
    let probe = another_holder();
    assert!(
        matches!(probe.try_lock(), Err(TryLockError::WouldBlock)),
        "the running worker holds the lock"
    );
    graphsim_symbolic::release();
    probe
        .try_lock()
        .expect("the released worker gave the lock back");
    probe.unlock().unwrap();
    assert!(!graphsim_symbolic::identical("a*b", "b*a + 1").unwrap());
    assert!(
        matches!(probe.try_lock(), Err(TryLockError::WouldBlock)),
        "the restarted worker holds the lock again"
    );
    graphsim_symbolic::release();
}

/// A panic in a mode's derivation comes back as `DeriveError::Panicked` naming the mode
/// and the model, and the worker derives the next model as if nothing had happened.
#[test]
fn a_panic_in_a_derivation_is_a_typed_error_and_the_worker_carries_on() {
    let _turn = turn();
    let model = ModelBuilder::new("spring_mass")
        .parameter("m", 2.0, "kg", "")
        .parameter("k", 8.0, "N/m", "")
        .node("g", "translational")
        .datum("g")
        .node("a", "translational")
        .edge(Edge::new("M", "mass", "a", "g").value("m"))
        .edge(Edge::new("K", "spring", "a", "g").value("k"))
        .build();
    let graph = check(&model).graph.expect("a valid model");
    let failed = graphsim_symbolic::derive_with(&graph, Options::default().with_injected_panic());
    match failed {
        Err(e @ DeriveError::Panicked { .. }) => {
            assert!(e.is_internal());
            let message = e.to_string();
            assert!(
                message.contains("while deriving mode default of model `spring_mass`")
                    && message.contains("a panic injected"),
                "{message}"
            );
        }
        other => panic!("expected a panic's typed error, got {other:?}"),
    }
    let equations = graphsim_symbolic::derive(&graph).expect("the worker carries on");
    // m x'' = -k x: the mass and the spring each store energy, two states.
    assert_eq!(equations.modes[0].states.len(), 2);
    graphsim_symbolic::release();
}
