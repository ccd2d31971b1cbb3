//! The model file format: TOML read with serde, every entry's place in the file kept.
//!
//! Reading gives a [`Model`] and a [`SourceMap`]; writing turns a [`Model`] back into
//! TOML that reads to the same model. The stages are modules: the file's schema (what
//! serde reads), the reader (schema to [`Model`], one table at a time), the joining of
//! `[[include]]`d files, and the writer. See `models/` for complete examples and the
//! README for the reference of every table.

mod component;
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

use crate::Limits;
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
pub fn read_bounded(path: &Path, limits: &Limits) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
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
fn read_text(path: &Path, limits: &Limits) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limits)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the file is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads a model file from disk within the default limits. An unreadable file is a
/// diagnostic like any other.
pub fn read_model_file(path: &Path) -> Loaded {
    read_model_file_within(path, &Limits::default())
}

/// [`read_model_file`] within `limits`.
pub fn read_model_file_within(path: &Path, limits: &Limits) -> Loaded {
    let mut loaded = match read_bounded(path, limits) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => parse_model_with(path, &text, &|p| read_text(p, limits), limits),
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

/// Reads a model from TOML text within the default limits; `path` names the file in
/// diagnostics and locates the files its `[[include]]`s name, read from disk.
pub fn parse_model(path: &Path, text: &str) -> Loaded {
    let limits = Limits::default();
    parse_model_with(path, text, &|p| read_text(p, &limits), &limits)
}

/// [`parse_model`] within `limits`, with included files found by `resolve` (models
/// embedded in a binary).
pub fn parse_model_with(path: &Path, text: &str, resolve: Resolver<'_>, limits: &Limits) -> Loaded {
    let reading = Reading {
        resolve,
        limits,
        files_left: std::cell::Cell::new(limits.include_files),
        components: std::cell::RefCell::new(Vec::new()),
    };
    let mut loaded = parse_at_depth(path, text, &reading, 0);
    if let Some(model) = &loaded.model
        && let Err(over) = limits.check(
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

/// What the whole tree of a model's includes shares while it is read.
pub(super) struct Reading<'a> {
    pub(super) resolve: Resolver<'a>,
    pub(super) limits: &'a Limits,
    /// Files the includes and components may still read, shared by the whole tree (so
    /// that neither depth nor breadth can multiply it).
    pub(super) files_left: std::cell::Cell<usize>,
    /// The component files being read, outermost first: one read again inside itself
    /// would never end.
    pub(super) components: std::cell::RefCell<Vec<PathBuf>>,
}

fn parse_at_depth(path: &Path, text: &str, reading: &Reading<'_>, depth: usize) -> Loaded {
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
    let mut reader = Reader::new(SourceMap::new(path, text), reading, depth);
    let model = reader.model(file);
    Loaded {
        model: Some(model),
        source: reader.source,
        diagnostics: reader.diagnostics,
        files: reader.included,
    }
}
