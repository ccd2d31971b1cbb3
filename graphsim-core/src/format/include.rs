//! `[[include]]`: another model file read, checked on its own and joined in.

use super::read::{Reader, span_of};
use super::schema::IncludeFile;
use super::{MAX_INCLUDE_DEPTH, parse_at_depth};
use crate::diagnostic::{EdgeField, Place, TransducerField};
use crate::model::Model;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

impl Reader<'_> {
    /// Reads an included model and joins it in. Its own problems are reported at the
    /// `[[include]]` entry with their place in the included file; what comes in from it
    /// points at the entry too.
    pub(super) fn include(&mut self, model: &mut Model, k: usize, include: Spanned<IncludeFile>) {
        let span = span_of(&include);
        self.mark(Place::Include(k), span.clone());
        let include = include.into_inner();
        let name = include.file.into_inner();
        if self.depth >= MAX_INCLUDE_DEPTH {
            self.problem(
                Place::Include(k),
                "include-depth",
                format!("`{name}`: includes nest more than {MAX_INCLUDE_DEPTH} deep (does a file include itself?)"),
            );
            return;
        }
        let files_left = &self.reading.files_left;
        if files_left.get() == 0 {
            let limit = self.reading.limits.include_files;
            self.problem(
                Place::Include(k),
                "include-count",
                format!("`{name}`: the includes read more than {limit} files in all (raise it with --limit include_files=N)"),
            );
            return;
        }
        files_left.set(files_left.get() - 1);
        let path = self
            .source
            .file
            .parent()
            .unwrap_or(Path::new(""))
            .join(&name);
        let text = match (self.reading.resolve)(&path) {
            Ok(text) => text,
            Err(e) => {
                self.problem(
                    Place::Include(k),
                    "unreadable-include",
                    format!("cannot read {}: {e}", path.display()),
                );
                return;
            }
        };
        self.included.push(path.clone());
        let loaded = parse_at_depth(&path, &text, self.reading, self.depth + 1);
        let Some(other) = self.inner_model(loaded, &path, Place::Include(k), |at| {
            format!("in included {at}")
        }) else {
            return;
        };
        let before = Counts::of(model);
        let nodes: Vec<(String, String)> = include.nodes.into_iter().collect();
        if let Err(e) = model.join(other, &nodes) {
            for p in e.problems {
                self.problem(Place::Include(k), "include-clash", format!("`{name}`: {p}"));
            }
            return;
        }
        self.mark_joined(before, Counts::of(model), &span);
    }

    /// The model of a file read inside this one (an include, a component) when it read
    /// without errors. Its files count as read; its diagnostics are reported at `place`,
    /// each message led by `within` of where in that file it is.
    pub(super) fn inner_model(
        &mut self,
        loaded: super::Loaded,
        path: &Path,
        place: Place,
        within: impl Fn(&str) -> String,
    ) -> Option<Model> {
        self.included.extend(loaded.files);
        let mut failed = false;
        for mut d in loaded.diagnostics {
            failed |= d.is_error();
            let at = loaded
                .source
                .locate(&d)
                .map_or_else(|| path.display().to_string(), |l| l.to_string());
            d.message = format!("{}: {}", within(&at), d.message);
            d.place = Some(place.clone());
            (d.span, d.offset) = (None, None);
            self.diagnostics.push(d);
        }
        loaded.model.filter(|_| !failed)
    }

    /// Everything that came in points at the `[[include]]` entry.
    pub(super) fn mark_joined(&mut self, before: Counts, after: Counts, span: &Range<usize>) {
        type Mark = (usize, usize, fn(usize) -> Place);
        let marks: [Mark; 9] = [
            (before.edges, after.edges, |i| {
                Place::Edge(i, EdgeField::Whole)
            }),
            (before.transducers, after.transducers, |i| {
                Place::Transducer(i, TransducerField::Whole)
            }),
            (before.coefficients, after.coefficients, |i| {
                Place::Coefficient(i, None)
            }),
            (before.parameters, after.parameters, Place::Parameter),
            (before.variables, after.variables, Place::Variable),
            (before.outputs, after.outputs, Place::Output),
            (before.switches, after.switches, Place::Switch),
            (before.nodes, after.nodes, Place::Node),
            (before.figures, after.figures, Place::Figure),
        ];
        for (from, to, place) in marks {
            for i in from..to {
                self.mark(place(i), span.clone());
            }
        }
    }
}

/// How many entries of each kind a model has.
#[derive(Clone, Copy)]
pub(super) struct Counts {
    edges: usize,
    transducers: usize,
    coefficients: usize,
    parameters: usize,
    variables: usize,
    outputs: usize,
    switches: usize,
    nodes: usize,
    figures: usize,
}

impl Counts {
    pub(super) fn of(model: &Model) -> Counts {
        Counts {
            edges: model.edges.len(),
            transducers: model.transducers.len(),
            coefficients: model.coefficients.len(),
            parameters: model.parameters.len(),
            variables: model.variables.len(),
            outputs: model.outputs.len(),
            switches: model.switches.len(),
            nodes: model.nodes.len(),
            figures: model.figures.len(),
        }
    }
}
