//! Where outputs go, and how they are written so that they cannot do harm: never onto
//! a file the model was read from, never replacing a device, a pipe or a symlink (those
//! are written through, or to the symlink's target), never half written (a temporary
//! file beside the target, renamed over it), and every destination checked before
//! anything long runs. Standard output is written here too, where a closed pipe ends the
//! program quietly instead of a panic.

use crate::{EXIT_BAD_INPUT, EXIT_IO};
use std::fs::{self, FileType};
use std::io::Write as _;
use std::os::unix::fs::{FileTypeExt as _, MetadataExt as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

/// A destination that cannot be used, with the exit code it means.
#[derive(Debug)]
pub struct Refused {
    pub message: String,
    pub code: u8,
}

impl Refused {
    pub fn input(message: String) -> Refused {
        Refused {
            message,
            code: EXIT_BAD_INPUT,
        }
    }

    /// Says why on stderr and gives the exit code.
    pub fn report(self) -> ExitCode {
        crate::errln!("error: {}", self.message);
        ExitCode::from(self.code)
    }
}

/// The files the model was read from (the model file and every file it includes):
/// nothing the program writes may land on one of them.
static PROTECTED: Mutex<Vec<(PathBuf, Option<FileIdentity>)>> = Mutex::new(Vec::new());

/// A file's device and inode, which two paths to one file (hard links, symlinks,
/// `./x` and `x`) share.
type FileIdentity = (u64, u64);

/// Marks files as inputs that no output may replace.
pub fn protect(files: &[PathBuf]) {
    if let Ok(mut list) = PROTECTED.lock() {
        for f in files {
            list.push((f.clone(), identity(f)));
        }
    }
}

fn identity(path: &Path) -> Option<FileIdentity> {
    fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// The protected input `path` would overwrite, if any.
fn protected_input(path: &Path) -> Option<PathBuf> {
    let id = identity(path)?;
    PROTECTED
        .lock()
        .ok()?
        .iter()
        .find(|(_, input)| *input == Some(id))
        .map(|(p, _)| p.clone())
}

/// How a file is written.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Kind {
    /// A regular file (or none yet): a temporary file beside it, renamed over it.
    Replace(PathBuf),
    /// A character device or a pipe (`/dev/null`, a terminal, `>(gzip)`): written
    /// through, never replaced.
    Through(PathBuf),
}

/// Decides how `path` is written, or why it cannot be. A symlink to a regular file is
/// followed (the file is replaced, the link stays); a dangling one is refused.
fn kind_of(path: &Path, flag: &str) -> Result<Kind, Refused> {
    if let Some(input) = protected_input(path) {
        return Err(Refused::input(format!(
            "{flag} {} is {}, which the model was read from: the output would overwrite it",
            path.display(),
            input.display()
        )));
    }
    let Ok(meta) = fs::metadata(path) else {
        if fs::symlink_metadata(path).is_ok() {
            return Err(Refused::input(format!(
                "{flag} {} is a symlink to nothing; give the path itself",
                path.display()
            )));
        }
        return Ok(Kind::Replace(path.to_owned()));
    };
    let kind = meta.file_type();
    if kind.is_dir() {
        return Err(Refused::input(format!(
            "{flag} {} is a directory; give a file's path",
            path.display()
        )));
    }
    if kind.is_char_device() || kind.is_fifo() {
        return Ok(Kind::Through(path.to_owned()));
    }
    if !kind.is_file() {
        return Err(Refused::input(format!(
            "{flag} {} is {}, which graphsim does not write to",
            path.display(),
            describe(kind)
        )));
    }
    let resolved = fs::canonicalize(path).unwrap_or_else(|_| path.to_owned());
    Ok(Kind::Replace(resolved))
}

fn describe(kind: FileType) -> &'static str {
    if kind.is_block_device() {
        "a block device"
    } else if kind.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// The nearest directory at or above `path` that exists.
fn nearest_existing(path: &Path) -> PathBuf {
    let mut dir = path;
    loop {
        if dir.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
        if dir.exists() {
            return dir.to_owned();
        }
        match dir.parent() {
            Some(parent) => dir = parent,
            None => return PathBuf::from("."),
        }
    }
}

/// Whether a file can be created in `dir` (a directory that exists): tried, then removed.
fn writable_dir(dir: &Path) -> Result<(), String> {
    if !dir.is_dir() {
        return Err(format!("{} is not a directory", dir.display()));
    }
    let probe = dir.join(format!(".graphsim-probe-{}", std::process::id()));
    fs::File::create(&probe)
        .map(|_| {
            let _ = fs::remove_file(&probe);
        })
        .map_err(|e| format!("cannot write in {}: {e}", dir.display()))
}

/// Checks an output file's path before the work that fills it: not an input, not a
/// directory, in a place that can be written.
pub fn check_file(flag: &str, path: &Path) -> Result<(), Refused> {
    match kind_of(path, flag)? {
        Kind::Through(_) => Ok(()),
        Kind::Replace(target) => {
            let parent = target
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            writable_dir(&nearest_existing(parent)).map_err(|e| Refused {
                message: format!("{flag} {}: {e}", path.display()),
                code: EXIT_IO,
            })
        }
    }
}

/// Checks an output directory's path before the work that fills it: a directory if it
/// exists, else somewhere it can be made.
pub fn check_dir(flag: &str, path: &Path) -> Result<(), Refused> {
    if path.exists() && !path.is_dir() {
        return Err(Refused::input(format!(
            "{flag} {} is a file, not a directory",
            path.display()
        )));
    }
    writable_dir(&nearest_existing(path)).map_err(|e| Refused {
        message: format!("{flag} {}: {e}", path.display()),
        code: EXIT_IO,
    })
}

/// Checks a command's `--out` file and `--plot` directory, where given.
pub fn check_out_and_plot(out: Option<&Path>, plot: Option<&Path>) -> Result<(), Refused> {
    out.map_or(Ok(()), |p| check_file("--out", p))?;
    plot.map_or(Ok(()), |p| check_dir("--plot", p))
}

/// An output that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {reason}")]
pub struct WriteError {
    pub path: PathBuf,
    pub reason: String,
}

/// Writes a file so that it is never seen half-written and never lands where it must
/// not: a regular file (or a new one) through a temporary file beside it, renamed over
/// it; a device or a pipe written through; an input, a directory or a block device
/// refused.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let error = |reason: String| WriteError {
        path: path.to_owned(),
        reason,
    };
    match kind_of(path, "the output").map_err(|r| error(r.message))? {
        Kind::Through(target) => fs::OpenOptions::new()
            .write(true)
            .open(&target)
            .and_then(|mut f| f.write_all(bytes))
            .map_err(|e| error(e.to_string())),
        Kind::Replace(target) => replace(&target, bytes).map_err(error),
    }
}

fn replace(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let name = path
        .file_name()
        .ok_or_else(|| "it is not a file's path".to_owned())?;
    let temporary = dir.join(format!(
        ".{}.{}.partial",
        name.to_string_lossy(),
        std::process::id()
    ));
    let _guard = InFlight::register(&temporary);
    let result = (|| -> std::io::Result<()> {
        let mut file = fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&temporary, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temporary);
    }
    result.map_err(|e| e.to_string())
}

/// Writes `text` to `out` (saying so) or, without a path, to standard output.
pub fn write_or_print(out: Option<&Path>, text: &str) -> Result<(), WriteError> {
    match out {
        Some(path) => {
            write_file(path, text.as_bytes())?;
            crate::outln!("wrote {}", path.display());
        }
        None => crate::output::stdout(format_args!("{text}")),
    }
    Ok(())
}

/// Writes to standard output; a reader that went away (a closed pipe, `| head`) ends the
/// program with 141, the shell's code for a pipe's end, instead of a panic.
pub fn stdout(text: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(text).and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(i32::from(crate::EXIT_PIPE));
        }
        crate::errln!("error: cannot write to standard output: {e}");
        std::process::exit(i32::from(EXIT_IO));
    }
}

/// Writes to standard error; a reader that went away (`2>&1 | head`) ends the program
/// with 141 as for standard output (there is nowhere left to say anything), and no
/// other failure to report a problem becomes a panic.
pub fn stderr(text: std::fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    if let Err(e) = err.write_fmt(text)
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        std::process::exit(i32::from(crate::EXIT_PIPE));
    }
}

/// `eprintln!` through [`stderr`].
#[macro_export]
macro_rules! errln {
    () => { $crate::output::stderr(format_args!("\n")) };
    ($($arg:tt)*) => {
        $crate::output::stderr(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprint!` through [`stderr`].
#[macro_export]
macro_rules! err {
    ($($arg:tt)*) => { $crate::output::stderr(format_args!($($arg)*)) };
}

/// `println!` through [`stdout`].
#[macro_export]
macro_rules! outln {
    () => { $crate::output::stdout(format_args!("\n")) };
    ($($arg:tt)*) => {
        $crate::output::stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` through [`stdout`].
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::output::stdout(format_args!($($arg)*)) };
}

/// Temporary files being written right now, removed if the process is interrupted, so
/// that an interrupted run leaves nothing half-written.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

struct InFlight(PathBuf);

impl InFlight {
    fn register(path: &Path) -> InFlight {
        if let Ok(mut list) = IN_FLIGHT.lock() {
            list.push(path.to_owned());
        }
        InFlight(path.to_owned())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        if let Ok(mut list) = IN_FLIGHT.lock() {
            list.retain(|p| p != &self.0);
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP: removes the temporary files in flight and exits with
/// 128 plus the signal's number (130, 143, 129), as shells do.
pub fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    let _ = std::thread::Builder::new()
        .name("graphsim-signals".to_owned())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                if let Ok(list) = IN_FLIGHT.lock() {
                    for path in list.iter() {
                        let _ = fs::remove_file(path);
                    }
                }
                crate::errln!("interrupted; no output file was left half-written");
                std::process::exit(128 + signal);
            }
        });
}
