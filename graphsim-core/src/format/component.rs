//! `[[component]]`: another model file instanced under a name of its own, once or
//! `count` times, its parameters, inputs and nodes bound to the parent's, and joined in.
//!
//! Instancing happens here, while the file is read: the instance is an ordinary part
//! of the flat model the check sees, every name it declares under its prefix
//! (`front_axle.r_w`, `stage[3].u_C`), so that every later stage, and every front end,
//! meets components only as dotted names.

use super::include::Counts;
use super::parse_at_depth;
use super::read::{Reader, span_of};
use super::schema::{BindingsFile, ComponentFile};
use crate::diagnostic::{Place, SourceMap};
use crate::expr::{self, TokenClass};
use crate::model::{Bound, Model};
use crate::suggest::did_you_mean;
use std::collections::{HashMap, HashSet};
use std::sync::Arc;
use toml::{Spanned, Value};

/// One instance of a `[[component]]`: its prefix, its index in an array, and what the
/// parent binds.
struct Instance {
    prefix: String,
    index: Option<u64>,
    bindings: BindingsFile,
}

impl Reader<'_> {
    /// Instances the component entry `k` and joins them in; every problem is reported at
    /// the entry, and nothing of it is joined then.
    pub(super) fn component(&mut self, model: &mut Model, k: usize, entry: Spanned<ComponentFile>) {
        let span = span_of(&entry);
        self.mark(Place::Component(k), span.clone());
        let entry = entry.into_inner();
        let before = Counts::of(model);
        match self.instanced(model, &entry, k) {
            Ok((component, source)) => {
                let after = Counts::of(model);
                self.mark_joined(before, after, &span);
                self.mark_origins((before, after), model, &entry.name, (&component, source));
            }
            Err(problems) => {
                for problem in problems {
                    let message = format!("component `{}`: {problem}", entry.name);
                    self.problem(Place::Component(k), "component", message);
                }
            }
        }
    }

    fn instanced(
        &mut self,
        model: &mut Model,
        entry: &ComponentFile,
        k: usize,
    ) -> Result<(Model, Arc<SourceMap>), Vec<String>> {
        if !expr::is_identifier(&entry.name) {
            return Err(vec![
                "its name must be letters, digits and `_`, not starting with a digit".to_owned(),
            ]);
        }
        let instances = self.instances(entry)?;
        let (component, source) = self.read_component(entry, k)?;
        let built = (instances.iter())
            .map(|instance| self.instance(&component, instance))
            .collect::<Result<Vec<Model>, Vec<String>>>()?;
        let (joined, nodes) = connect(entry, &component, &instances, built)?;
        model.join(joined, &nodes).map_err(|e| {
            e.problems
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
        })?;
        if let Some(count) = entry.count {
            self.arrays.insert(entry.name.clone(), count as u64);
        }
        Ok((component, Arc::new(source)))
    }

    /// The instances `count` makes (one without it), each with its own bindings.
    fn instances(&self, entry: &ComponentFile) -> Result<Vec<Instance>, Vec<String>> {
        let base = BindingsFile {
            parameters: entry.parameters.clone(),
            inputs: entry.inputs.clone(),
            nodes: entry.nodes.clone(),
        };
        let Some(count) = entry.count else {
            if !entry.at.is_empty() {
                return Err(vec![
                    "`at` gives instances of an array their own bindings: it needs `count`"
                        .to_owned(),
                ]);
            }
            return Ok(vec![Instance {
                prefix: entry.name.clone(),
                index: None,
                bindings: base,
            }]);
        };
        let count = u64::try_from(count)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| vec![format!("`count = {count}` must be at least 1")])?;
        self.reading
            .limits
            .check("instances", "`count`", count)
            .map_err(|e| vec![e.to_string()])?;
        let mut own = HashMap::new();
        for (key, bindings) in &entry.at {
            match key.trim().parse::<u64>() {
                Ok(i) if (1..=count).contains(&i) => {
                    own.insert(i, bindings);
                }
                _ => {
                    return Err(vec![format!(
                        "`at.{key}` is not an instance: they are 1 to {count}"
                    )]);
                }
            }
        }
        Ok((1..=count)
            .map(|i| Instance {
                prefix: format!("{}[{i}]", entry.name),
                index: Some(i),
                bindings: match own.get(&i) {
                    Some(over) => over_base(&base, over),
                    None => base.clone(),
                },
            })
            .collect())
    }

    /// The component's model, read once for all its instances (its own components
    /// instanced inside it); its reading's problems are reported at the entry, with
    /// their place in its file.
    fn read_component(
        &mut self,
        entry: &ComponentFile,
        k: usize,
    ) -> Result<(Model, SourceMap), Vec<String>> {
        let limits = self.reading.limits;
        if self.depth >= limits.component_depth {
            return Err(vec![format!(
                "components nest more than {} deep (raise it with --limit component_depth=N)",
                limits.component_depth
            )]);
        }
        let path = self
            .inside_folder(&entry.file, "component file")
            .map_err(|e| vec![e])?;
        let key = path.canonicalize().unwrap_or_else(|_| path.clone());
        if let Some(at) = self
            .reading
            .components
            .borrow()
            .iter()
            .position(|p| *p == key)
        {
            let chain: Vec<String> = self.reading.components.borrow()[at..]
                .iter()
                .chain([&key])
                .map(|p| p.display().to_string())
                .collect();
            return Err(vec![format!(
                "`{}` instantiates itself: {}",
                entry.file,
                chain.join(" → ")
            )]);
        }
        let files_left = &self.reading.files_left;
        if files_left.get() == 0 {
            return Err(vec![format!(
                "the includes and components read more than {} files in all (raise it with --limit include_files=N)",
                limits.include_files
            )]);
        }
        files_left.set(files_left.get() - 1);
        let text = (self.reading.resolve)(&path)
            .map_err(|e| vec![format!("cannot read {}: {e}", path.display())])?;
        self.included.push(path.clone());
        self.reading.components.borrow_mut().push(key);
        let loaded = parse_at_depth(&path, &text, self.reading, self.depth + 1);
        self.reading.components.borrow_mut().pop();
        let within = |at: &str| format!("in component `{}` ({at})", entry.name);
        match self.inner_model(loaded, &path, Place::Component(k), within) {
            Some(read) => Ok(read),
            // Said above, each at its line in the component's file.
            None => Err(Vec::new()),
        }
    }

    /// One instance: the component renamed under its prefix, its bound parameters and
    /// inputs written as the parent's expressions, its parameters given numbers set.
    fn instance(&self, component: &Model, instance: &Instance) -> Result<Model, Vec<String>> {
        let mut problems = Vec::new();
        let mut bound = Bound::new();
        let mut values = Vec::new();
        let parameters: Vec<&str> = component
            .parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        let inputs: Vec<&str> = component.inputs.iter().map(|u| u.name.as_str()).collect();
        for (name, value) in &instance.bindings.parameters {
            if !parameters.contains(&name.as_str()) {
                problems.push(unknown("parameter", name, &parameters));
                continue;
            }
            match value {
                Value::Integer(n) => values.push((name, *n as f64)),
                Value::Float(x) => values.push((name, *x)),
                Value::String(text) => match self.indexed(text, instance.index) {
                    Ok(text) => {
                        bound.insert(name.clone(), text);
                    }
                    Err(e) => problems.push(format!("parameter `{name}` = `{text}`: {e}")),
                },
                _ => problems.push(format!(
                    "parameter `{name}` must be a number or an expression of this model's names"
                )),
            }
        }
        for (name, text) in &instance.bindings.inputs {
            if !inputs.contains(&name.as_str()) {
                problems.push(unknown("input", name, &inputs));
                continue;
            }
            match self.indexed(text, instance.index) {
                Ok(text) => {
                    bound.insert(name.clone(), text);
                }
                Err(e) => problems.push(format!("input `{name}` = `{text}`: {e}")),
            }
        }
        if !problems.is_empty() {
            return Err(problems);
        }
        let mut model = component
            .instance(&instance.prefix, &bound, self.reading.limits)
            .map_err(|e| vec![format!("instance `{}`: {}", instance.prefix, e.message)])?;
        for (name, value) in values {
            let named = format!("{}.{name}", instance.prefix);
            if let Some(p) = model.parameters.iter_mut().find(|p| p.name == named) {
                p.value = value;
            }
        }
        Ok(model)
    }

    /// An expression of the parent's names with an array's index `i` written as its
    /// number (outside an array, `i` is a name like any other).
    fn indexed(&self, text: &str, index: Option<u64>) -> Result<String, String> {
        let Some(index) = index else {
            expr::names(text, self.reading.limits).map_err(|e| e.message)?;
            return Ok(text.to_owned());
        };
        expr::rewrite(text, self.reading.limits, |class, token| match class {
            TokenClass::Name if token == INDEX => index.to_string(),
            _ => token.to_owned(),
        })
        .map_err(|e| e.message)
    }
}

impl Reader<'_> {
    /// A scenario's entries with each `name[*].x` of an array of this file written out
    /// for every instance, `name[1].x` … `name[N].x`: a 10,000-stage array's initial
    /// values are one line.
    pub(super) fn every_instance<T: Clone>(&self, entries: Vec<(String, T)>) -> Vec<(String, T)> {
        let mut out = Vec::with_capacity(entries.len());
        for (name, value) in entries {
            let array = name.split_once("[*]").and_then(|(array, rest)| {
                self.arrays.get(array).map(|&count| (array, rest, count))
            });
            match array {
                Some((array, rest, count)) => {
                    out.extend((1..=count).map(|i| (format!("{array}[{i}]{rest}"), value.clone())))
                }
                None => out.push((name, value)),
            }
        }
        out
    }
}

/// The name of an array's index in its bindings.
const INDEX: &str = "i";

/// `base` with `over`'s bindings in place of its own.
fn over_base(base: &BindingsFile, over: &BindingsFile) -> BindingsFile {
    let mut merged = base.clone();
    merged.parameters.extend(over.parameters.clone());
    merged.inputs.extend(over.inputs.clone());
    merged.nodes.extend(over.nodes.clone());
    merged
}

fn unknown(kind: &str, name: &str, known: &[&str]) -> String {
    let hint = did_you_mean(crate::closest(name, known.iter().copied()));
    format!(
        "it has no {kind} `{name}`{hint} (its {kind}s: {})",
        if known.is_empty() {
            "none".to_owned()
        } else {
            known.join(", ")
        }
    )
}

/// `(instance's node, parent's node)` pairs, as [`Model::join`] takes them.
type NodePairs = Vec<(String, String)>;

/// The instances as one model, each node bound to another instance's made that node,
/// and the nodes bound to the parent's, as `(instance's node, parent's node)` pairs for
/// [`Model::join`].
fn connect(
    entry: &ComponentFile,
    component: &Model,
    instances: &[Instance],
    built: Vec<Model>,
) -> Result<(Model, NodePairs), Vec<String>> {
    let domain: HashMap<String, String> = (built.iter())
        .flat_map(|m| m.nodes.iter().map(|n| (n.name.clone(), n.domain.clone())))
        .collect();
    let mut same = Merges::default();
    let mut external: Vec<(String, String)> = Vec::new();
    let mut problems = Vec::new();
    for instance in instances {
        let bindings = bindings_of(entry, component, instance, &domain);
        match bindings {
            Ok(pairs) => {
                for (own, target, inside) in pairs {
                    if inside {
                        same.merge(&own, &target);
                    } else {
                        external.push((own, target));
                    }
                }
            }
            Err(found) => problems.extend(found),
        }
    }
    let mut to_parent: HashMap<String, String> = HashMap::new();
    for (own, target) in external {
        let kept = same.find(&own);
        match to_parent.get(&kept) {
            Some(other) if *other != target => problems.push(format!(
                "node `{own}` is bound to both `{other}` and `{target}`, which would join them"
            )),
            _ => {
                to_parent.insert(kept, target);
            }
        }
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let mut joined = Model::default();
    for mut model in built {
        model.nodes.retain(|n| same.find(&n.name) == n.name);
        for edge in &mut model.edges {
            edge.from = same.find(&edge.from);
            edge.to = same.find(&edge.to);
        }
        joined.absorb(model, &[]);
    }
    let mut nodes: Vec<(String, String)> = to_parent.into_iter().collect();
    nodes.sort();
    Ok((joined, nodes))
}

/// One instance's node bindings, each `(its node, the node it is, whether that is a node
/// of another instance of the same array)`, every name and index checked.
fn bindings_of(
    entry: &ComponentFile,
    component: &Model,
    instance: &Instance,
    domain: &HashMap<String, String>,
) -> Result<Vec<(String, String, bool)>, Vec<String>> {
    let own_nodes: Vec<&str> = component.nodes.iter().map(|n| n.name.as_str()).collect();
    let mut problems = Vec::new();
    let mut pairs = Vec::new();
    for (own, target) in &instance.bindings.nodes {
        if !own_nodes.contains(&own.as_str()) {
            problems.push(unknown("node", own, &own_nodes));
            continue;
        }
        let target = match with_index(target, instance.index) {
            Ok(t) => t,
            Err(e) => {
                problems.push(format!("node `{own}` = `{target}`: {e}"));
                continue;
            }
        };
        let named = format!("{}.{own}", instance.prefix);
        let inside = target.starts_with(&format!("{}[", entry.name));
        if inside {
            match domain.get(&target) {
                None => problems.push(format!(
                    "node `{own}` of `{}` is bound to `{target}`, which is no node of an instance: they are `{}[1]` to `{}[{}]`, each with the nodes {}",
                    instance.prefix,
                    entry.name,
                    entry.name,
                    entry.count.unwrap_or(1),
                    own_nodes.join(", ")
                )),
                Some(d) if Some(d) != domain.get(&named) => problems.push(format!(
                    "node `{own}` of `{}` is {} and `{target}` is {d}: a binding joins nodes of one domain",
                    instance.prefix,
                    domain.get(&named).map_or("", String::as_str)
                )),
                Some(_) => pairs.push((named, target, true)),
            }
        } else {
            pairs.push((named, target, false));
        }
    }
    let bound: HashSet<&str> = instance.bindings.nodes.keys().map(String::as_str).collect();
    for port in component
        .nodes
        .iter()
        .filter(|n| n.port && !bound.contains(n.name.as_str()))
    {
        problems.push(format!(
            "port `{}` of `{}` is not connected: bind it in `nodes`",
            port.name, instance.prefix
        ));
    }
    if problems.is_empty() {
        Ok(pairs)
    } else {
        Err(problems)
    }
}

/// A node's name with each `[…]` index written as its number: `[i]`, `[i-1]`, `[i+2]` or
/// `[3]`, `i` the instance's index in its array.
fn with_index(name: &str, index: Option<u64>) -> Result<String, String> {
    let mut out = String::with_capacity(name.len());
    let mut rest = name;
    while let Some(open) = rest.find('[') {
        let close = rest[open..]
            .find(']')
            .map(|c| open + c)
            .ok_or_else(|| "a `[` without its `]`".to_owned())?;
        out.push_str(&rest[..=open]);
        let inside: String = rest[open + 1..close]
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let value = index_value(&inside, index)?;
        out.push_str(&value.to_string());
        out.push(']');
        rest = &rest[close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn index_value(text: &str, index: Option<u64>) -> Result<i64, String> {
    let relative = text.strip_prefix(INDEX);
    let number = |t: &str| {
        t.parse::<i64>().map_err(|_| {
            format!("`[{text}]` is not an index: write `[i]`, `[i-1]`, `[i+1]` or a number")
        })
    };
    let value = match relative {
        None => number(text)?,
        Some(offset) => {
            let i = index.ok_or_else(|| {
                format!("`[{text}]`: `i` is an instance's index, so only an array (`count`) has it")
            })?;
            let offset = if offset.is_empty() {
                0
            } else {
                number(offset)?
            };
            i as i64 + offset
        }
    };
    if value < 1 {
        return Err(format!(
            "`[{text}]` is {value}: instances are numbered from 1"
        ));
    }
    Ok(value)
}

/// Which nodes of an array's instances are one node, each class kept under its first
/// member's name.
#[derive(Default)]
struct Merges {
    parent: HashMap<String, String>,
}

impl Merges {
    fn find(&self, name: &str) -> String {
        let mut at = name;
        while let Some(next) = self.parent.get(at) {
            at = next;
        }
        at.to_owned()
    }

    /// `a` and `b` one node, under the name of whichever class came first (`b`'s: the
    /// node an instance is bound to).
    fn merge(&mut self, a: &str, b: &str) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.parent.insert(a, b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_are_written_as_numbers() {
        assert_eq!(
            with_index("stage[i-1].right", Some(3)).unwrap(),
            "stage[2].right"
        );
        assert_eq!(
            with_index("stage[ i + 1 ].left", Some(3)).unwrap(),
            "stage[4].left"
        );
        assert_eq!(with_index("a[2].b[i].c", Some(5)).unwrap(), "a[2].b[5].c");
        assert_eq!(with_index("ground", None).unwrap(), "ground");
        assert!(
            with_index("stage[i-1].right", Some(1))
                .unwrap_err()
                .contains("numbered from 1")
        );
        assert!(
            with_index("stage[i].x", None)
                .unwrap_err()
                .contains("only an array")
        );
        assert!(
            with_index("stage[j].x", Some(2))
                .unwrap_err()
                .contains("not an index")
        );
    }

    #[test]
    fn merged_nodes_are_one_under_the_first_name() {
        let mut m = Merges::default();
        m.merge("s[2].left", "s[1].right");
        m.merge("s[3].left", "s[2].right");
        m.merge("s[2].right", "x");
        assert_eq!(m.find("s[3].left"), "x");
        assert_eq!(m.find("s[2].left"), "s[1].right");
    }
}
