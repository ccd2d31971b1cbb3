//! The libraries' modules are layered: no module imports, directly or through others, a
//! module that imports it back. An import is a path through `crate::` or `super::` in a
//! module's code (comments and its `#[cfg(test)]` part aside); a module's own children,
//! declared with `mod` and reached by their names, are parts of it, not imports. The
//! check is made at every depth: between top-level modules (a module with everything
//! inside it), between their children, and so on.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every module of a crate's `src/` by its path (`["sim", "integrator"]`), with its code.
fn modules(src: &Path) -> BTreeMap<Vec<String>, String> {
    let mut found = BTreeMap::new();
    let mut folders = vec![src.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).expect("a source folder") {
            let path: PathBuf = entry.expect("an entry").path();
            if path.is_dir() {
                folders.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path
                .strip_prefix(src)
                .expect("inside src")
                .with_extension("");
            let mut name: Vec<String> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(name.last().map(String::as_str), Some("mod" | "lib")) {
                name.pop();
            }
            let text = std::fs::read_to_string(&path).expect("a source file");
            found.insert(name, code_of(&text));
        }
    }
    found
}

/// A file's code without its comments and its test module.
fn code_of(text: &str) -> String {
    let before_tests = text.split("#[cfg(test)]").next().unwrap_or("");
    before_tests
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules `module`'s code names through `crate::` and `super::`, each cut to the
/// longest path that is a module.
fn imports(
    module: &[String],
    code: &str,
    known: &BTreeMap<Vec<String>, String>,
) -> BTreeSet<Vec<String>> {
    let mut found = BTreeSet::new();
    for (start, root) in [("crate::", None), ("super::", Some(()))] {
        for (at, _) in code.match_indices(start) {
            let preceded = code[..at]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$');
            if preceded {
                continue;
            }
            let rest = &code[at + start.len()..];
            let mut path: Vec<String> = match root {
                None => Vec::new(),
                Some(()) => module[..module.len().saturating_sub(1)].to_vec(),
            };
            path.extend(
                rest.split("::")
                    .map(|part| {
                        part.chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect::<String>()
                    })
                    .take_while(|part| !part.is_empty()),
            );
            while !path.is_empty() && !known.contains_key(&path) {
                path.pop();
            }
            found.insert(path);
        }
    }
    found
}

/// Modules cut to `depth` path parts, and the imports between them (a module's parts
/// are one with it).
fn graph_at(
    known: &BTreeMap<Vec<String>, String>,
    depth: usize,
) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let cut = |path: &[String]| path[..path.len().min(depth)].to_vec();
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (module, code) in known {
        if module.is_empty() {
            continue;
        }
        let from = cut(module);
        for target in imports(module, code, known) {
            let to = cut(&target);
            let nested = to.starts_with(&from) || from.starts_with(&to);
            if !to.is_empty() && !nested {
                graph.entry(from.clone()).or_default().insert(to);
            }
        }
    }
    graph
}

/// A cycle of `graph` as the modules on it, if it has one.
fn a_cycle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    // Depth-first, keeping the path: a module met again on the path closes a cycle.
    fn visit(
        at: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        path: &mut Vec<Vec<String>>,
        done: &mut BTreeSet<Vec<String>>,
    ) -> Option<Vec<String>> {
        if let Some(k) = path.iter().position(|p| p == at) {
            let mut cycle: Vec<String> = path[k..].iter().map(|m| m.join("::")).collect();
            cycle.push(at.join("::"));
            return Some(cycle);
        }
        if !done.insert(at.clone()) {
            return None;
        }
        path.push(at.clone());
        for next in graph.get(at).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, path, done) {
                return Some(cycle);
            }
        }
        path.pop();
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|start| visit(start, graph, &mut Vec::new(), &mut done))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    for krate in [
        "graphsim-core",
        "graphsim-symbolic",
        "graphsim-codegen",
        "generated/app",
    ] {
        let known = modules(&root().join(krate).join("src"));
        assert!(known.len() > 3, "{krate}: its modules are read");
        let deepest = known.keys().map(Vec::len).max().unwrap_or(1);
        for depth in 1..=deepest {
            if let Some(cycle) = a_cycle(&graph_at(&known, depth)) {
                panic!(
                    "{krate}: modules import each other round a cycle: {}",
                    cycle.join(" -> ")
                );
            }
        }
    }
}

/// The check finds a cycle where there is one: two modules that name each other, and
/// one through a third.
#[test]
fn the_check_finds_a_cycle() {
    let known: BTreeMap<Vec<String>, String> = [
        (vec!["a".to_owned()], "use crate::b::Thing;".to_owned()),
        (vec!["b".to_owned()], "use crate::c::Other;".to_owned()),
        (vec!["c".to_owned()], "fn f() { super::a::g() }".to_owned()),
        (
            vec!["d".to_owned()],
            "use crate::a::Thing; // crate::d".to_owned(),
        ),
    ]
    .into();
    let cycle = a_cycle(&graph_at(&known, 1)).expect("a -> b -> c -> a");
    assert_eq!(cycle.len(), 4, "{cycle:?}");
    let mut broken = known.clone();
    broken.insert(vec!["c".to_owned()], "fn f() {}".to_owned());
    assert_eq!(a_cycle(&graph_at(&broken, 1)), None);
}
