//! The model file format: TOML read with serde, every entry's place in the file kept.
//!
//! Reading gives a [`Model`] and a [`SourceMap`]; writing turns a [`Model`] back into
//! TOML that reads to the same model. The stages are modules: the file's schema (what
//! serde reads), the reader (schema to [`Model`], one table at a time), the joining of
//! `[[include]]`d files, and the writer. See `models/` for complete examples and the
//! README for the reference of every table.

mod include;
mod read;
mod saved;
mod schema;
mod table;
mod write;

pub use saved::{
    SavedEquationsError, parse_saved_equations, read_saved_equations, saved_equations,
};
pub use table::table_file;
pub use write::write_model;

use crate::diagnostic::{Diagnostic, Place, SourceMap};
use crate::model::Model;
use read::Reader;
use schema::FileModel;
use std::path::{Path, PathBuf};

/// A model read from text: the model (when the text could be read at all), where its
/// parts stand in the file, what went wrong while reading, and every file read.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Loaded {
    pub model: Option<Model>,
    pub source: SourceMap,
    pub diagnostics: Vec<Diagnostic>,
    /// The files the model was read from: its own (when it came from a file), then
    /// every file its `[[include]]`s pulled in, nested ones too. A build script reruns
    /// when any of them changes.
    pub files: Vec<PathBuf>,
}

impl Loaded {
    /// The model checked: its graph when it is valid, and every diagnostic of reading and
    /// checking (a model whose reading failed is not checked).
    pub fn checked(&self) -> (Option<crate::Graph>, Vec<Diagnostic>) {
        self.checked_with(&crate::CheckOptions::default())
    }

    /// [`Loaded::checked`], as strictly as `options` say.
    pub fn checked_with(
        &self,
        options: &crate::CheckOptions,
    ) -> (Option<crate::Graph>, Vec<Diagnostic>) {
        let mut diagnostics = self.diagnostics.clone();
        let Some(model) = self
            .model
            .as_ref()
            .filter(|_| !diagnostics.iter().any(Diagnostic::is_error))
        else {
            return (None, diagnostics);
        };
        let report = crate::check_with(model, options);
        diagnostics.extend(report.diagnostics);
        let valid = !diagnostics.iter().any(Diagnostic::is_error);
        (report.graph.filter(|_| valid), diagnostics)
    }
}

/// Reads a whole file, refusing one larger than the `file_bytes` limit before reading
/// more than that (a device or a growing file ends at the limit too).
pub fn read_bounded(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let limits = crate::Limits::current();
    let limit = limits.file_bytes;
    let over = |size: u64, what: String| {
        let over = limits.check("file_bytes", what, size).err();
        std::io::Error::other(over.map_or_else(String::new, |o| o.to_string()))
    };
    let file = std::fs::File::open(path)?;
    // A regular file says its size; a pipe or a device is read up to one byte past it.
    let size = file.metadata().map_or(0, |m| m.len());
    if size > limit {
        return Err(over(size, "its size in bytes".to_owned()));
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(over(
            bytes.len() as u64,
            "the number of bytes it gives".to_owned(),
        ));
    }
    Ok(bytes)
}

/// Writes a file through a temporary file beside it, renamed over it, so that a failure
/// (a full disk, a kill) never leaves it half-written.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file's path")
    })?;
    let temporary = path.with_file_name(format!(
        ".{}.{}.partial",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written =
        std::fs::write(&temporary, bytes).and_then(|()| std::fs::rename(&temporary, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    written
}

/// [`read_bounded`] as UTF-8 text.
fn read_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the file is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads a model file from disk. An unreadable file is a diagnostic like any other.
pub fn read_model_file(path: &Path) -> Loaded {
    let mut loaded = match read_bounded(path) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => parse_model(path, &text),
            Err(e) => failed(
                path,
                "",
                Diagnostic::error(
                    "not-utf8",
                    format!(
                        "the file is not UTF-8 text (invalid byte at offset {})",
                        e.utf8_error().valid_up_to()
                    ),
                ),
            ),
        },
        Err(e) => failed(
            path,
            "",
            Diagnostic::error(
                "unreadable-file",
                format!("cannot read {}: {e}", path.display()),
            ),
        ),
    };
    loaded.files.insert(0, path.to_owned());
    loaded
}

fn failed(path: &Path, text: &str, diagnostic: Diagnostic) -> Loaded {
    Loaded {
        model: None,
        source: SourceMap::new(path, text),
        diagnostics: vec![diagnostic],
        files: Vec::new(),
    }
}

/// Finds the text of the file an `[[include]]` names (the path is relative to the
/// including file's directory, joined).
pub type Resolver<'a> = &'a dyn Fn(&Path) -> std::io::Result<String>;

/// How deep `[[include]]`s may nest (a file including itself would never end).
const MAX_INCLUDE_DEPTH: usize = 8;

/// Reads a model from TOML text; `path` names the file in diagnostics and locates the
/// files its `[[include]]`s name, read from disk.
pub fn parse_model(path: &Path, text: &str) -> Loaded {
    parse_model_with(path, text, &read_text)
}

/// [`parse_model`] with included files found by `resolve` (models embedded in a binary).
pub fn parse_model_with(path: &Path, text: &str, resolve: Resolver<'_>) -> Loaded {
    let budget = std::cell::Cell::new(crate::Limits::current().include_files);
    let mut loaded = parse_at_depth(path, text, resolve, 0, &budget);
    if let Some(model) = &loaded.model
        && let Err(over) = crate::Limits::current().check(
            "edges",
            "the number of edges (includes joined)",
            model.edges.len() as u64,
        )
    {
        loaded.diagnostics.push(
            Diagnostic::error("too-large", over.to_string())
                .at(Place::File)
                .help("a model this large is likely a mistake (an include repeated); split it, or raise the limit"),
        );
    }
    loaded
}

/// `budget` is the number of files `[[include]]`s may still read, shared by the whole
/// tree of includes (so that neither depth nor breadth can multiply it).
fn parse_at_depth(
    path: &Path,
    text: &str,
    resolve: Resolver<'_>,
    depth: usize,
    budget: &std::cell::Cell<usize>,
) -> Loaded {
    if text.trim().is_empty() {
        return failed(
            path,
            text,
            Diagnostic::error("empty-file", "the model file is empty")
                .help("a model needs at least [model], [nodes] and [[edge]] entries; see models/ for examples"),
        );
    }
    let file: FileModel = match toml::from_str(text) {
        Ok(file) => file,
        Err(e) => {
            let mut d = Diagnostic::error("toml", e.message().trim_end().to_owned());
            d.span = e.span();
            d.place = Some(Place::File);
            return failed(path, text, d);
        }
    };
    let mut reader = Reader::new(SourceMap::new(path, text), resolve, depth, budget);
    let model = reader.model(file);
    Loaded {
        model: Some(model),
        source: reader.source,
        diagnostics: reader.diagnostics,
        files: reader.included,
    }
}
