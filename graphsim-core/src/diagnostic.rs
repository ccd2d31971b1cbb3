//! Diagnostics in graph terms, and where in a model file they point.
//!
//! Validation names places in the model ([`Place`]), not byte offsets, so that the
//! same checks serve models from files and from the builder. A [`SourceMap`], made
//! while reading a file, turns a place into file, line and column.

use std::collections::HashMap;
use std::fmt::{self, Write as _};
use std::ops::Range;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum Severity {
    Warning,
    Error,
}

/// A part of a model that a diagnostic can point at.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Place {
    /// The file as a whole (syntax errors carry their own span).
    File,
    Domain(usize),
    Parameter(usize),
    Input(usize),
    Node(usize),
    Edge(usize, EdgeField),
    Transducer(usize, TransducerField),
    Switch(usize),
    /// A coefficient's expression; with a mode for a mode-dependent one.
    Coefficient(usize, Option<String>),
    Variable(usize),
    Output(usize),
    Tree,
    TreeBranch(usize),
    Scenario(usize, String),
    /// The `[characteristic]` table, or one field of it (`input.speed`, say).
    Characteristic(String),
    /// A `[figures.NAME]` table.
    Figure(usize),
    /// An `[[include]]` entry.
    Include(usize),
    /// A `[[component]]` entry.
    Component(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum EdgeField {
    Whole,
    Id,
    Type,
    From,
    To,
    Value,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum TransducerField {
    Whole,
    Type,
    Edges,
    Value,
    Domains,
}

/// One finding about a model.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Diagnostic {
    pub severity: Severity,
    /// A stable kebab-case name for the kind of problem, for tests and tools.
    pub code: &'static str,
    pub message: String,
    /// The edges involved, by id.
    pub edges: Vec<String>,
    pub place: Option<Place>,
    /// Byte offset inside the string value at `place` (an expression's bad token).
    pub offset: Option<usize>,
    /// An exact byte span in the file, when the reader knows it (TOML syntax errors).
    pub span: Option<Range<usize>>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            edges: Vec::new(),
            place: None,
            offset: None,
            span: None,
            help: None,
        }
    }

    pub fn warning(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }

    pub fn at(mut self, place: Place) -> Diagnostic {
        self.place = Some(place);
        self
    }

    pub fn at_offset(mut self, offset: usize) -> Diagnostic {
        self.offset = Some(offset);
        self
    }

    pub fn edges<I, S>(mut self, ids: I) -> Diagnostic
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.edges = ids.into_iter().map(Into::into).collect();
        self
    }

    pub fn help(mut self, text: impl Into<String>) -> Diagnostic {
        self.help = Some(text.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// The diagnostic as a compiler would print it without the file's text: severity,
/// code, message, edges and hint.
impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(render(std::slice::from_ref(self), None).trim_end())
    }
}

impl std::error::Error for Diagnostic {}

/// Line and column (both from 1) in a file.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct Location {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
}

/// `second (lib/disk.toml:19:1)`.
impl fmt::Display for Within {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.instance, self.location)
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
}

/// Where each place of a model stands in the file it was read from.
#[derive(Debug, Clone, Default)]
pub struct SourceMap {
    pub file: PathBuf,
    pub text: String,
    spans: HashMap<Place, Range<usize>>,
    /// For an entry a component brought in, the place it was written in the component's
    /// own file (its span here is the `[[component]]` entry's).
    origins: HashMap<Place, Origin>,
}

/// Where an entry of an instance was written: the instance, and the entry's place in the
/// component file's own map (which may say in turn where that file's components wrote it).
#[derive(Debug, Clone)]
pub struct Origin {
    pub instance: String,
    pub source: std::sync::Arc<SourceMap>,
    pub place: Place,
}

/// A level of [`SourceMap::within`] with the component file's map and the entry's span
/// there, to show its line.
type Level<'a> = (Within, Option<(&'a SourceMap, Range<usize>)>);

/// One level of where a diagnostic's entry was written inside components: which
/// instance, and where in its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Within {
    pub instance: String,
    pub location: Location,
}

impl SourceMap {
    pub fn new(file: &Path, text: &str) -> SourceMap {
        SourceMap {
            file: file.to_owned(),
            text: text.to_owned(),
            spans: HashMap::new(),
            origins: HashMap::new(),
        }
    }

    pub fn insert(&mut self, place: Place, span: Range<usize>) {
        self.spans.entry(place).or_insert(span);
    }

    /// Records that the entry at `place` (a whole entry) came from a component.
    pub fn insert_origin(&mut self, place: Place, origin: Origin) {
        self.origins.insert(place, origin);
    }

    /// The instances, outermost first, inside which the entry of `diagnostic` was
    /// written, each with where in its component file; empty for an entry of this file.
    pub fn within(&self, diagnostic: &Diagnostic) -> Vec<Within> {
        self.levels(diagnostic)
            .into_iter()
            .map(|(w, _)| w)
            .collect()
    }

    /// [`SourceMap::within`], each level with its file's map and the entry's span there.
    fn levels(&self, diagnostic: &Diagnostic) -> Vec<Level<'_>> {
        let mut levels = Vec::new();
        let (mut map, mut place) = (self, diagnostic.place.clone());
        while let Some(at) = place.take()
            && let Some(origin) = map.origins.get(&whole(&at))
        {
            let inner = moved(&at, &origin.place);
            let span = origin.source.place_span(&inner);
            let location = span.as_ref().map_or_else(
                || Location {
                    file: origin.source.file.clone(),
                    line: 0,
                    column: 0,
                },
                |s| origin.source.location(s.start),
            );
            let within = Within {
                instance: origin.instance.clone(),
                location,
            };
            levels.push((within, span.map(|s| (origin.source.as_ref(), s))));
            (map, place) = (origin.source.as_ref(), Some(inner));
        }
        levels
    }

    /// The byte span of the entry, or the field of it, at `place`.
    fn place_span(&self, place: &Place) -> Option<Range<usize>> {
        self.spans
            .get(place)
            .or_else(|| self.spans.get(&whole(place)))
            .cloned()
    }

    /// The byte span of a diagnostic: its own, its place's (narrowed to the bad token of
    /// an expression where that is known), or the place's whole entry.
    pub fn span_of(&self, diagnostic: &Diagnostic) -> Option<Range<usize>> {
        if let Some(span) = &diagnostic.span {
            return Some(span.clone());
        }
        let span = self.place_span(diagnostic.place.as_ref()?)?;
        match diagnostic.offset {
            Some(offset) => Some(self.inside_string(span, offset)),
            None => Some(span),
        }
    }

    /// A byte offset inside a TOML string value, mapped into the file where the value is a
    /// plain one-line string; otherwise the start of the value.
    fn inside_string(&self, span: Range<usize>, offset: usize) -> Range<usize> {
        let raw = self.text.get(span.clone()).unwrap_or("");
        let plain = raw.len() >= 2
            && (raw.starts_with('"') || raw.starts_with('\''))
            && !raw.starts_with("\"\"\"")
            && !raw.starts_with("'''")
            && !raw.contains('\\');
        if plain && offset < raw.len() - 1 {
            let start = span.start + 1 + offset;
            start..start + 1
        } else {
            span.start..span.start + 1
        }
    }

    pub fn location(&self, byte: usize) -> Location {
        let before = &self.text[..floor_boundary(&self.text, byte)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            file: self.file.clone(),
            line,
            column: before[line_start..].chars().count() + 1,
        }
    }

    pub fn locate(&self, diagnostic: &Diagnostic) -> Option<Location> {
        self.span_of(diagnostic).map(|s| self.location(s.start))
    }
}

/// The largest char boundary at or before `byte` (spans from a parser of a damaged file
/// can end inside a multi-byte character).
fn floor_boundary(text: &str, byte: usize) -> usize {
    let mut b = byte.min(text.len());
    while !text.is_char_boundary(b) {
        b -= 1;
    }
    b
}

/// `place`'s field at the entry `to` (the same kind of entry, at another index).
fn moved(place: &Place, to: &Place) -> Place {
    match (place, to) {
        (Place::Edge(_, field), Place::Edge(i, _)) => Place::Edge(*i, *field),
        (Place::Transducer(_, field), Place::Transducer(i, _)) => Place::Transducer(*i, *field),
        (Place::Coefficient(_, field), Place::Coefficient(i, _)) => {
            Place::Coefficient(*i, field.clone())
        }
        _ => to.clone(),
    }
}

fn whole(place: &Place) -> Place {
    match place {
        Place::Edge(i, _) => Place::Edge(*i, EdgeField::Whole),
        Place::Transducer(i, _) => Place::Transducer(*i, TransducerField::Whole),
        Place::Coefficient(i, Some(_)) => Place::Coefficient(*i, None),
        Place::TreeBranch(_) => Place::Tree,
        other => other.clone(),
    }
}

/// Renders diagnostics the way a compiler does: severity, code and message, then the
/// file, line and column with the source line and a caret, then the edges and a hint.
/// The most characters of a source line a diagnostic shows.
const SHOWN_LINE: usize = 100;

/// The part of `line` to show for a span from character `column` of `width`
/// characters, with the caret's offset and width in what is shown: all of a short line,
/// else a window that starts a little before the span, marked `…` where it cuts.
fn window(line: &str, column: usize, width: usize) -> (String, usize, usize) {
    let length = line.chars().count();
    if length <= SHOWN_LINE {
        return (line.to_owned(), column, width);
    }
    let start = column.saturating_sub(20).min(length - SHOWN_LINE);
    let mut shown: String = line.chars().skip(start).take(SHOWN_LINE).collect();
    let mut offset = column - start;
    if start > 0 {
        shown.insert(0, '…');
        offset += 1;
    }
    if start + SHOWN_LINE < length {
        shown.push('…');
    }
    (
        shown,
        offset,
        width
            .min((SHOWN_LINE + start).saturating_sub(column))
            .max(1),
    )
}

/// `text` to quote in a message: whole if short, else its start and end around `…`, so
/// that a 100,000-character expression does not become a 100,000-character message.
pub fn abbreviated(text: &str) -> std::borrow::Cow<'_, str> {
    const HEAD: usize = 50;
    const TAIL: usize = 20;
    let length = text.chars().count();
    if length <= HEAD + TAIL + 1 {
        return std::borrow::Cow::Borrowed(text);
    }
    let head: String = text.chars().take(HEAD).collect();
    let tail: String = text.chars().skip(length - TAIL).collect();
    std::borrow::Cow::Owned(format!("{head}…{tail} ({length} characters)"))
}

/// The source line of `span` in `map`'s file with a caret under the span.
fn snippet(out: &mut String, map: &SourceMap, span: &Range<usize>) {
    let loc = map.location(span.start);
    let Some(line) = map.text.lines().nth(loc.line - 1) else {
        return;
    };
    let gutter = loc.line.to_string();
    let width = map
        .text
        .get(floor_boundary(&map.text, span.start)..floor_boundary(&map.text, span.end))
        .unwrap_or("")
        .lines()
        .next()
        .map_or(1, |l| l.chars().count().max(1))
        .min(line.chars().count().saturating_sub(loc.column - 1).max(1));
    let (shown, offset, width) = window(line, loc.column - 1, width);
    let margin = " ".repeat(gutter.len());
    let _ = writeln!(out, "{margin} |");
    let _ = writeln!(out, "{gutter} | {shown}");
    let _ = writeln!(
        out,
        "{margin} | {}{}",
        " ".repeat(offset),
        "^".repeat(width)
    );
}

pub fn render(diagnostics: &[Diagnostic], source: Option<&SourceMap>) -> String {
    let mut out = String::new();
    for d in diagnostics {
        let label = match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let _ = writeln!(out, "{label}[{}]: {}", d.code, d.message);
        if let Some(map) = source
            && let Some(span) = map.span_of(d)
        {
            let _ = writeln!(out, "  --> {}", map.location(span.start));
            snippet(&mut out, map, &span);
            for (within, at) in map.levels(d) {
                let _ = writeln!(out, "  ::: in {within}");
                if let Some((inner, span)) = at {
                    snippet(&mut out, inner, &span);
                }
            }
        }
        if !d.edges.is_empty() {
            let _ = writeln!(out, "  = edges: {}", d.edges.join(", "));
        }
        if let Some(help) = &d.help {
            let _ = writeln!(out, "  = help: {help}");
        }
    }
    out
}
