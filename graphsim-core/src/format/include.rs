//! `[[include]]`: another model file read, checked on its own and joined in.

use super::read::{Reader, span_of};
use super::schema::IncludeFile;
use super::{MAX_INCLUDE_DEPTH, parse_at_depth};
use crate::diagnostic::{EdgeField, Origin, Place, SourceMap, TransducerField};
use crate::model::Model;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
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
        let Some((other, _)) = self.inner_model(loaded, &path, Place::Include(k), |at| {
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
    ) -> Option<(Model, SourceMap)> {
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
        loaded.model.filter(|_| !failed).map(|m| (m, loaded.source))
    }

    /// Everything that came in points at the `[[include]]` (or `[[component]]`) entry.
    pub(super) fn mark_joined(&mut self, before: Counts, after: Counts, span: &Range<usize>) {
        for (k, kind) in KINDS.iter().enumerate() {
            for i in before.0[k]..after.0[k] {
                self.mark((kind.place)(i), span.clone());
            }
        }
    }

    /// Each entry an instance of `component` brought in (named `instance.name` in
    /// `model`) remembers where the component's file wrote it, so that a problem the
    /// check finds with it names the instance and that line as well as the entry's.
    pub(super) fn mark_origins(
        &mut self,
        (before, after): (Counts, Counts),
        model: &Model,
        entry: &str,
        (component, source): (&Model, Arc<SourceMap>),
    ) {
        for (k, kind) in KINDS.iter().enumerate() {
            let index: HashMap<&str, usize> = (0..(kind.count)(component))
                .map(|j| ((kind.name)(component, j), j))
                .collect();
            for i in before.0[k]..after.0[k] {
                let Some((instance, inner)) = split_instance((kind.name)(model, i), entry) else {
                    continue;
                };
                if let Some(&j) = index.get(inner) {
                    let origin = Origin {
                        instance: instance.to_owned(),
                        source: Arc::clone(&source),
                        place: (kind.place)(j),
                    };
                    self.source.insert_origin((kind.place)(i), origin);
                }
            }
        }
    }
}

/// `stage[3].u_C` of the array `stage` as (`stage[3]`, `u_C`); `first.omega` of `first`
/// as (`first`, `omega`).
fn split_instance<'a>(name: &'a str, entry: &str) -> Option<(&'a str, &'a str)> {
    let rest = name.strip_prefix(entry)?;
    let end = if rest.starts_with('[') {
        rest.find("].")? + 1
    } else {
        0
    };
    let inner = rest[end..].strip_prefix('.')?;
    Some((&name[..entry.len() + end], inner))
}

/// A kind of entry a joined model brings in: how many a model has, the name of each, and
/// the place of each.
struct Kind {
    count: fn(&Model) -> usize,
    name: fn(&Model, usize) -> &str,
    place: fn(usize) -> Place,
}

const KINDS: [Kind; 10] = [
    Kind {
        count: |m| m.edges.len(),
        name: |m, i| &m.edges[i].id,
        place: |i| Place::Edge(i, EdgeField::Whole),
    },
    Kind {
        count: |m| m.transducers.len(),
        name: |m, i| &m.transducers[i].id,
        place: |i| Place::Transducer(i, TransducerField::Whole),
    },
    Kind {
        count: |m| m.coefficients.len(),
        name: |m, i| &m.coefficients[i].name,
        place: |i| Place::Coefficient(i, None),
    },
    Kind {
        count: |m| m.parameters.len(),
        name: |m, i| &m.parameters[i].name,
        place: Place::Parameter,
    },
    Kind {
        count: |m| m.inputs.len(),
        name: |m, i| &m.inputs[i].name,
        place: Place::Input,
    },
    Kind {
        count: |m| m.variables.len(),
        name: |m, i| &m.variables[i].name,
        place: Place::Variable,
    },
    Kind {
        count: |m| m.outputs.len(),
        name: |m, i| &m.outputs[i].name,
        place: Place::Output,
    },
    Kind {
        count: |m| m.switches.len(),
        name: |m, i| &m.switches[i].name,
        place: Place::Switch,
    },
    Kind {
        count: |m| m.nodes.len(),
        name: |m, i| &m.nodes[i].name,
        place: Place::Node,
    },
    Kind {
        count: |m| m.figures.len(),
        name: |m, i| &m.figures[i].name,
        place: Place::Figure,
    },
];

/// How many entries of each kind of [`KINDS`] a model has.
#[derive(Clone, Copy)]
pub(super) struct Counts([usize; KINDS.len()]);

impl Counts {
    pub(super) fn of(model: &Model) -> Counts {
        Counts(std::array::from_fn(|k| (KINDS[k].count)(model)))
    }
}
