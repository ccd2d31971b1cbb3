//! Component hierarchies for the fuzzer: a generated part used by the model once or as
//! an array chained through its nodes, the part sometimes made of a leaf of its own, with
//! bindings that are mostly right and sometimes wrong in each of the ways a user errs
//! (an unknown parameter, a node of another domain or none, an index out of range, a
//! count past the limit, a file that instances itself).

use super::model::{self, Model};
use super::rng::Rng;

/// One `[[component]]` entry.
#[derive(Debug, Clone, Default)]
pub struct Use {
    pub name: String,
    pub file: String,
    /// As written: a number, or a hostile one.
    pub count: Option<String>,
    pub parameters: Vec<(String, String)>,
    pub inputs: Vec<(String, String)>,
    pub nodes: Vec<(String, String)>,
    /// The first instance's own node bindings (`at.1`), where an array chains.
    pub first: Vec<(String, String)>,
    /// The inputs left unbound, as the whole model's inputs (every instance's).
    pub open_inputs: Vec<String>,
}

/// A part for `[[component]]` by a parent of `parent`'s domains: a random model whose
/// datums and first node in each domain the parent has are ports (the rest of its own).
pub fn part(rng: &mut Rng, name: &str, parent: &Model) -> Model {
    let mut m = model::random_model(rng, name, "");
    let mut seen = Vec::new();
    for (node, d, datum) in m.nodes.clone() {
        if parent.nodes.iter().any(|n| n.1 == d) && (datum || !seen.contains(&d)) {
            m.ports.push(node);
            seen.push(d);
        }
    }
    m
}

/// The parent's nodes of domain `d`.
fn nodes_of(parent: &Model, d: usize) -> Vec<String> {
    (parent.nodes.iter())
        .filter(|n| n.1 == d)
        .map(|n| n.0.clone())
        .collect()
}

/// `parent`'s use of `part` (written in `file`) under `name`, an array when `array`.
pub fn instance(
    rng: &mut Rng,
    parent: &Model,
    part: &Model,
    file: &str,
    name: &str,
    array: bool,
) -> Use {
    let count = array.then(|| 2 + rng.below(3));
    let mut used = Use {
        name: name.to_owned(),
        file: file.to_owned(),
        count: count.map(|n| n.to_string()),
        ..Use::default()
    };
    let ours: Vec<String> = parent.parameters.iter().map(|p| p.0.clone()).collect();
    for (p, _) in &part.parameters {
        if rng.chance(0.4) {
            let mut value = model::expression(rng, &ours, ours.len(), 2);
            if array && rng.chance(0.5) {
                value = format!("({value})*i");
            }
            used.parameters.push((p.clone(), value));
        }
    }
    for u in &part.inputs {
        if rng.chance(0.7) {
            used.inputs.push((u.clone(), rng.pick(&ours).clone()));
        } else {
            let instances: Vec<String> = match count {
                Some(n) => (1..=n).map(|k| format!("{name}[{k}].{u}")).collect(),
                None => vec![format!("{name}.{u}")],
            };
            used.open_inputs.extend(instances);
        }
    }
    for port in &part.ports {
        let d = part.nodes.iter().find(|n| &n.0 == port).map_or(0, |n| n.1);
        let theirs = nodes_of(parent, d);
        if !theirs.is_empty() {
            used.nodes.push((port.clone(), rng.pick(&theirs).clone()));
        }
    }
    if let Some(chain) = array.then(|| chain(part)).flatten() {
        let (port, own) = chain;
        if let Some(k) = used.nodes.iter().position(|(p, _)| *p == port) {
            let first = used.nodes[k].1.clone();
            used.nodes[k].1 = format!("{name}[i-1].{own}");
            used.first.push((port, first));
        }
    }
    if rng.chance(0.15) {
        wrong(rng, &mut used, parent);
    }
    used
}

/// A port of the part that is no datum, and a node of its domain that is no port: stage
/// i's port is stage i-1's node.
fn chain(part: &Model) -> Option<(String, String)> {
    let is_port = |n: &str| part.ports.iter().any(|p| p == n);
    part.nodes.iter().find_map(|(port, d, datum)| {
        (!datum && is_port(port))
            .then(|| {
                (part.nodes.iter())
                    .find(|(n, nd, dt)| nd == d && !dt && !is_port(n))
                    .map(|(n, _, _)| (port.clone(), n.clone()))
            })
            .flatten()
    })
}

/// One of the ways a binding goes wrong.
fn wrong(rng: &mut Rng, used: &mut Use, parent: &Model) {
    match rng.below(6) {
        0 => used.parameters.push(("nope".to_owned(), "1".to_owned())),
        1 => used
            .nodes
            .push(("nowhere".to_owned(), "g_nowhere".to_owned())),
        2 => {
            if let (Some(binding), Some(other)) = (used.nodes.first_mut(), parent.nodes.last()) {
                binding.1 = other.0.clone();
            }
        }
        3 => {
            used.count = Some(
                rng.pick(&["0", "-3", "2000000", "99999999999999999999"])
                    .to_string(),
            )
        }
        4 => {
            if let Some(binding) = used.nodes.first_mut() {
                binding.1 = format!("{}[i+1].x", used.name);
            }
        }
        _ => {
            used.file = rng
                .pick(&["model.toml", "../part.toml", "missing.toml"])
                .to_string()
        }
    }
}

/// The entry as TOML.
pub fn render(used: &Use) -> String {
    let table = |pairs: &[(String, String)]| -> String {
        let entries: Vec<String> = pairs
            .iter()
            .map(|(k, v)| format!("\"{k}\" = \"{v}\""))
            .collect();
        format!("{{ {} }}", entries.join(", "))
    };
    let mut s = format!(
        "\n[[component]]\nname = \"{}\"\nfile = \"{}\"\n",
        used.name, used.file
    );
    if let Some(count) = &used.count {
        s += &format!("count = {count}\n");
    }
    for (key, pairs) in [
        ("parameters", &used.parameters),
        ("inputs", &used.inputs),
        ("nodes", &used.nodes),
    ] {
        if !pairs.is_empty() {
            s += &format!("{key} = {}\n", table(pairs));
        }
    }
    if !used.first.is_empty() {
        s += &format!("at.1 = {{ nodes = {} }}\n", table(&used.first));
    }
    s
}
