//! The one thread per process that may use symbolica, behind a machine-wide lock.
//!
//! Unlicensed symbolica allows one thread on the whole machine at a time; a second
//! thread or process that uses it aborts. So every call into symbolica in this crate
//! is sent to a single worker thread, started on first use. Before starting it the
//! process takes an exclusive lock on a file shared by every graphsim process on the
//! machine, waiting while another holder is at work (and saying so, with the holder's
//! process id, which each holder writes into the file); the lock is held for as long as
//! the worker lives: until [`release`] ends it, or the process exits (the operating
//! system releases it then, also on a crash). Concurrent derivations inside a process
//! queue on the worker; concurrent processes (test binaries, doctests, build scripts,
//! two `graphsim` runs) queue on the lock. Nothing here works around symbolica's
//! limits: it only makes graphsim wait its turn.

use std::fs::File;
use std::io::{Read as _, Seek as _, Write as _};
use std::path::PathBuf;
use std::sync::mpsc::{Sender, channel};
use std::sync::{Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

type Job = Box<dyn FnOnce() + Send>;

/// The worker while it runs: its queue and its thread.
struct Worker {
    sender: Sender<Job>,
    thread: JoinHandle<()>,
}

static WORKER: Mutex<Option<Worker>> = Mutex::new(None);

/// Which file is the machine's lock, how long to wait for it, and whom to tell that we
/// wait. They matter to the derivation that starts the worker: the lock is then held
/// until [`release`].
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct LockOptions {
    /// The lock file every graphsim process on the machine agrees on.
    pub path: PathBuf,
    /// Give up after this long (`None`: wait as long as it takes).
    pub timeout: Option<Duration>,
    /// Called once when the lock is held elsewhere, with what the holder wrote.
    pub on_wait: fn(&LockHolder),
}

/// Who holds the lock, as far as the lock file tells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockHolder {
    pub path: PathBuf,
    /// The holder's process id and command line, where the file names a live process.
    pub process: Option<(u32, String)>,
}

impl std::fmt::Display for LockHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.process {
            Some((pid, command)) if command.is_empty() => {
                write!(f, "{} (held by process {pid})", self.path.display())
            }
            Some((pid, command)) => {
                write!(
                    f,
                    "{} (held by process {pid}: {command})",
                    self.path.display()
                )
            }
            None => write!(f, "{} (held by another process)", self.path.display()),
        }
    }
}

fn say_on_stderr(holder: &LockHolder) {
    // A closed stderr must not turn the wait into a panic.
    let _ = writeln!(
        std::io::stderr(),
        "graphsim: waiting for the symbolica lock {holder}; Symbolica runs one derivation per machine at a time"
    );
}

impl Default for LockOptions {
    /// `graphsim-symbolica.lock` in the temporary directory; waits as long as it takes,
    /// and says so on stderr.
    fn default() -> LockOptions {
        LockOptions {
            path: std::env::temp_dir().join("graphsim-symbolica.lock"),
            timeout: None,
            on_wait: say_on_stderr,
        }
    }
}

impl LockOptions {
    /// The default as the environment changes it, read once by a front end:
    /// `GRAPHSIM_SYMBOLICA_LOCK` names another lock file (for machines whose temporary
    /// directory is not shared), `GRAPHSIM_LOCK_TIMEOUT` a timeout in seconds.
    pub fn from_env() -> Result<LockOptions, WorkerError> {
        let mut options = LockOptions::default();
        if let Some(path) = std::env::var_os("GRAPHSIM_SYMBOLICA_LOCK") {
            options.path = PathBuf::from(path);
        }
        if let Some(text) = std::env::var_os("GRAPHSIM_LOCK_TIMEOUT") {
            let text = text.to_string_lossy();
            let seconds = text
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|s| s.is_finite() && *s >= 0.0)
                .ok_or_else(|| WorkerError::BadTimeout(text.clone().into_owned()))?;
            options.timeout = Some(Duration::from_secs_f64(seconds));
        }
        Ok(options)
    }

    /// Giving up after `timeout`.
    pub fn with_timeout(mut self, timeout: Duration) -> LockOptions {
        self.timeout = Some(timeout);
        self
    }

    /// `on_wait` told when the lock is held elsewhere.
    pub fn on_wait(mut self, on_wait: fn(&LockHolder)) -> LockOptions {
        self.on_wait = on_wait;
        self
    }

    /// The lock file at `path`.
    pub fn at(mut self, path: PathBuf) -> LockOptions {
        self.path = path;
        self
    }
}

/// Why the symbolica worker could not run a job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorkerError {
    #[error("cannot open the symbolica lock file {path}: {message}")]
    LockFile { path: PathBuf, message: String },
    #[error("cannot lock {path}: {message}")]
    Lock { path: PathBuf, message: String },
    #[error(
        "gave up after {seconds} s waiting for the symbolica lock {holder} (GRAPHSIM_LOCK_TIMEOUT or --lock-timeout sets how long)"
    )]
    LockTimeout { holder: LockHolder, seconds: f64 },
    #[error("GRAPHSIM_LOCK_TIMEOUT={0} is not a number of seconds, 0 or more")]
    BadTimeout(String),
    #[error("cannot start the symbolica worker thread: {0}")]
    Spawn(String),
    #[error("the symbolic derivation failed unexpectedly: {0}")]
    Panicked(String),
    #[error("the symbolica worker has stopped")]
    Stopped,
}

/// The holder as the lock file names it: a process id this process can see alive.
fn holder(file: &mut File, path: &std::path::Path) -> LockHolder {
    let mut text = String::new();
    let _ = file
        .rewind()
        .and_then(|()| file.take(64).read_to_string(&mut text));
    let process = text.trim().parse::<u32>().ok().and_then(|pid| {
        let command = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
        let command: String = String::from_utf8_lossy(&command)
            .split('\0')
            .filter(|part| !part.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        Some((pid, command.chars().take(200).collect()))
    });
    LockHolder {
        path: path.to_owned(),
        process,
    }
}

fn acquire_lock(options: &LockOptions) -> Result<File, WorkerError> {
    let path = options.path.clone();
    let mut file = File::options()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&path)
        .map_err(|e| WorkerError::LockFile {
            path: path.clone(),
            message: e.to_string(),
        })?;
    let started = Instant::now();
    let mut told = false;
    loop {
        match file.try_lock() {
            Ok(()) => break,
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = holder(&mut file, &path);
                if !told {
                    (options.on_wait)(&holder);
                    told = true;
                }
                if let Some(timeout) = options.timeout
                    && started.elapsed() >= timeout
                {
                    return Err(WorkerError::LockTimeout {
                        holder,
                        seconds: timeout.as_secs_f64(),
                    });
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(WorkerError::Lock {
                    path,
                    message: e.to_string(),
                });
            }
        }
    }
    // Who holds it, for whoever waits next.
    let _ = file
        .set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| write!(file, "{}", std::process::id()))
        .and_then(|()| file.flush());
    Ok(file)
}

const WORKER_STACK: usize = 512 << 20;

fn start(lock: &LockOptions) -> Result<Worker, WorkerError> {
    let lock = acquire_lock(lock)?;
    let (sender, receiver) = channel::<Job>();
    let thread = std::thread::Builder::new()
        .name(WORKER_THREAD.to_owned())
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
    Ok(Worker { sender, thread })
}

/// Runs `f` on the worker thread and returns its result, starting the worker (and taking
/// the lock as `lock` says) if it is not running. A panic inside `f` comes back as an
/// error; the worker itself carries on.
pub fn run<R: Send + 'static>(
    lock: &LockOptions,
    f: impl FnOnce() -> R + Send + 'static,
) -> Result<R, WorkerError> {
    let sender = {
        let mut worker = WORKER.lock().unwrap_or_else(PoisonError::into_inner);
        if worker.is_none() {
            *worker = Some(start(lock)?);
        }
        worker.as_ref().map(|w| w.sender.clone())
    }
    .ok_or(WorkerError::Stopped)?;
    let (reply, answer) = channel();
    let job: Job = Box::new(move || {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = reply.send(outcome);
    });
    sender.send(job).map_err(|_| WorkerError::Stopped)?;
    match answer.recv() {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(panic)) => Err(WorkerError::Panicked(panic_message(panic.as_ref()))),
        Err(_) => Err(WorkerError::Stopped),
    }
}

/// What a panic said, where it said it in words.
pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

/// The name of the worker thread, on which every symbolica call runs: a front end's
/// panic hook keeps quiet for a panic there, which comes back as a typed error.
pub const WORKER_THREAD: &str = "graphsim-symbolica";

/// Ends the worker once its queue is done and gives the lock back, so that another
/// process can derive while this one goes on with what it derived (a program that
/// prints equations into a pager, a sweep). A later derivation starts a worker again,
/// waiting for the lock as the first one did.
pub fn release() {
    let worker = WORKER.lock().unwrap_or_else(PoisonError::into_inner).take();
    if let Some(Worker { sender, thread }) = worker {
        drop(sender);
        let _ = thread.join();
    }
}
