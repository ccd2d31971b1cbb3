//! The one thread per process that may use symbolica, behind a machine-wide lock.
//!
//! Unlicensed symbolica allows one thread on the whole machine at a time; a second
//! thread or process that uses it aborts. So every call into symbolica in this crate
//! is sent to a single worker thread, started on first use. Before starting it the
//! process takes an exclusive lock on a file shared by every graphsim process on the
//! machine, blocking until any other holder is done; the lock is held for as long as
//! the worker lives, which is until the process exits (the operating system releases
//! it then, also on a crash). Concurrent derivations inside a process queue on the
//! worker; concurrent processes (test binaries, doctests, build scripts, two
//! `graphsim` runs) queue on the lock. Nothing here works around symbolica's limits:
//! it only makes graphsim wait its turn.

use std::fs::File;
use std::path::PathBuf;
use std::sync::mpsc::{Sender, channel};
use std::sync::{Mutex, OnceLock};

type Job = Box<dyn FnOnce() + Send>;

static WORKER: OnceLock<Result<Mutex<Sender<Job>>, WorkerError>> = OnceLock::new();

/// The lock file every graphsim process on this machine agrees on.
/// `GRAPHSIM_SYMBOLICA_LOCK` overrides it (for machines whose temporary directory is not shared).
pub fn lock_path() -> PathBuf {
    std::env::var_os("GRAPHSIM_SYMBOLICA_LOCK")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("graphsim-symbolica.lock"))
}

/// Why the symbolica worker could not run a job.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WorkerError {
    #[error("cannot open the symbolica lock file {path}: {message}")]
    LockFile { path: PathBuf, message: String },
    #[error("cannot lock {path}: {message}")]
    Lock { path: PathBuf, message: String },
    #[error("cannot start the symbolica worker thread: {0}")]
    Spawn(String),
    #[error("the symbolic derivation failed unexpectedly: {0}")]
    Panicked(String),
    #[error("the symbolica worker has stopped")]
    Stopped,
}

fn acquire_lock() -> Result<File, WorkerError> {
    let path = lock_path();
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| WorkerError::LockFile {
            path: path.clone(),
            message: e.to_string(),
        })?;
    file.lock().map_err(|e| WorkerError::Lock {
        path,
        message: e.to_string(),
    })?;
    Ok(file)
}

const WORKER_STACK: usize = 512 << 20;

fn start() -> Result<Mutex<Sender<Job>>, WorkerError> {
    let lock = acquire_lock()?;
    let (sender, receiver) = channel::<Job>();
    std::thread::Builder::new()
        .name("graphsim-symbolica".to_owned())
        // Symbolica recurses over an expression's depth; a large model's expressions
        // are deep. Address space only: pages are touched as the stack grows.
        .stack_size(WORKER_STACK)
        .spawn(move || {
            // Held, not used: the lock lives exactly as long as this thread.
            let _lock = lock;
            for job in receiver {
                job();
            }
        })
        .map_err(|e| WorkerError::Spawn(e.to_string()))?;
    Ok(Mutex::new(sender))
}

/// Runs `f` on the worker thread and returns its result. A panic inside `f` comes
/// back as an error; the worker itself carries on.
pub fn run<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> Result<R, WorkerError> {
    let sender = WORKER.get_or_init(start).as_ref().map_err(Clone::clone)?;
    let (reply, answer) = channel();
    let job: Job = Box::new(move || {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = reply.send(outcome);
    });
    sender
        .lock()
        .map_err(|_| WorkerError::Stopped)?
        .send(job)
        .map_err(|_| WorkerError::Stopped)?;
    match answer.recv() {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(panic)) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(WorkerError::Panicked(message))
        }
        Err(_) => Err(WorkerError::Stopped),
    }
}
