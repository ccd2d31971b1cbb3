//! Random models that mostly hold together: every domain, every edge kind, transducers
//! between domains, switches with per-mode coefficients, outputs, an included file and
//! components (`component.rs`).
//! Built as a structure (so that mutations can aim at its parts) and written as TOML.

use super::rng::Rng;

/// The built-in domains with their edge variables' symbols (through, across).
pub const DOMAINS: [(&str, &str, &str); 4] = [
    ("rotational", "tau", "omega"),
    ("translational", "F", "v"),
    ("hydraulic", "Q", "p"),
    ("electrical", "i", "u"),
];

/// Edge types with a value, by how often they are drawn; a domain's own names among them.
const KINDS: [&str; 13] = [
    "across_storage",
    "across_storage",
    "through_storage",
    "spring",
    "damper",
    "damper",
    "resistor",
    "loss",
    "through_driver",
    "across_driver",
    "joint",
    "inertia",
    "one_way_clutch",
];

const TRANSDUCERS: [&str; 4] = [
    "transformer",
    "modulated_transformer",
    "gyrator",
    "inertial_coupling",
];

#[derive(Debug, Clone)]
pub struct Edge {
    pub id: String,
    pub kind: String,
    pub from: String,
    pub to: String,
    pub value: Option<String>,
    /// The domain's index in [`DOMAINS`].
    pub domain: usize,
}

#[derive(Debug, Clone)]
pub struct Transducer {
    pub id: String,
    pub kind: String,
    pub edges: [String; 2],
    pub value: String,
}

#[derive(Debug, Clone)]
pub struct Switch {
    pub name: String,
    pub condition: String,
    pub modes: [String; 2],
}

/// A coefficient: one expression, or one per mode of a switch.
#[derive(Debug, Clone)]
pub struct Coefficient {
    pub name: String,
    pub switch: Option<usize>,
    pub values: Vec<String>,
}

#[derive(Debug, Clone, Default)]
pub struct Model {
    pub name: String,
    pub parameters: Vec<(String, f64)>,
    pub inputs: Vec<String>,
    /// Node name, domain index, datum.
    pub nodes: Vec<(String, usize, bool)>,
    pub edges: Vec<Edge>,
    pub transducers: Vec<Transducer>,
    pub switches: Vec<Switch>,
    pub coefficients: Vec<Coefficient>,
    pub outputs: Vec<(String, String)>,
    /// An included file's name and its node map (its node → ours).
    pub includes: Vec<(String, Vec<(String, String)>)>,
    /// The nodes a component's user must bind.
    pub ports: Vec<String>,
    pub components: Vec<super::component::Use>,
    /// Extra TOML appended as it is (mutations put syntax here).
    pub extra: String,
}

impl Model {
    /// The name of an edge variable in expressions: the domain's symbol and the id.
    pub fn variable(&self, edge: &Edge, across: bool) -> String {
        let (_, through, across_symbol) = DOMAINS[edge.domain];
        format!(
            "{}_{}",
            if across { across_symbol } else { through },
            edge.id
        )
    }

    /// Every name an expression may read: parameters, inputs, coefficients, edge variables.
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.parameters.iter().map(|(n, _)| n.clone()).collect();
        names.extend(self.inputs.iter().cloned());
        names.extend(self.coefficients.iter().map(|c| c.name.clone()));
        for e in &self.edges {
            names.push(self.variable(e, true));
            names.push(self.variable(e, false));
        }
        names
    }
}

/// A random expression over `names` (parameters first) at most `depth` deep.
pub fn expression(rng: &mut Rng, names: &[String], parameters: usize, depth: usize) -> String {
    let leaf = |rng: &mut Rng| -> String {
        if names.is_empty() || rng.chance(0.3) {
            number(rng)
        } else if parameters > 0 && rng.chance(0.6) {
            names[rng.below(parameters)].clone()
        } else if rng.chance(0.1) {
            "t".to_owned()
        } else {
            rng.pick(names).clone()
        }
    };
    if depth == 0 || rng.chance(0.35) {
        return leaf(rng);
    }
    let sub = |rng: &mut Rng| expression(rng, names, parameters, depth - 1);
    match rng.below(8) {
        0 | 1 => format!("{} + {}", sub(rng), sub(rng)),
        2 => format!("{} - {}", sub(rng), sub(rng)),
        3 | 4 => format!("{}*{}", sub(rng), sub(rng)),
        5 => format!("({})/({} + 2)", sub(rng), leaf(rng)),
        6 => format!(
            "{}({})",
            rng.pick(&["sin", "cos", "exp", "abs", "sign", "sqrt", "log", "tan"]),
            sub(rng)
        ),
        _ => format!("({})^{}", sub(rng), rng.below(4)),
    }
}

/// A number in one of the forms the model files use.
pub fn number(rng: &mut Rng) -> String {
    match rng.below(6) {
        0 => format!("{}", rng.below(10)),
        1 => format!("{:.3}", rng.uniform(0.01, 10.0)),
        2 => format!("{:e}", rng.uniform(1e-6, 1e6)),
        3 => "0.5".to_owned(),
        4 => format!("{}", 1 + rng.below(3)),
        _ => format!("{:.2}", rng.uniform(0.1, 3.0)),
    }
}

/// Parameters `p0..`, inputs `u0..`, and per domain used a datum and a few nodes joined
/// into one subgraph by a random tree of edges, with extra edges across it.
pub fn random_model(rng: &mut Rng, name: &str, prefix: &str) -> Model {
    let mut m = Model {
        name: name.to_owned(),
        ..Model::default()
    };
    m.parameters = (0..1 + rng.below(6))
        .map(|i| (format!("{prefix}p{i}"), rng.uniform(0.1, 10.0)))
        .collect();
    m.inputs = (0..rng.below(3)).map(|i| format!("{prefix}u{i}")).collect();
    let domains: Vec<usize> = (0..DOMAINS.len()).filter(|_| rng.chance(0.45)).collect();
    let domains = if domains.is_empty() {
        vec![rng.below(DOMAINS.len())]
    } else {
        domains
    };
    for &d in &domains {
        subgraph(rng, &mut m, d, prefix);
    }
    if domains.len() >= 2 && rng.chance(0.7) {
        transducer(rng, &mut m, domains[0], domains[1], prefix);
    }
    if rng.chance(0.3) {
        switch(rng, &mut m, prefix);
    }
    values(rng, &mut m);
    if rng.chance(0.5) {
        let names = m.names();
        let value = expression(rng, &names, m.parameters.len(), 3);
        m.outputs.push((format!("{prefix}out0"), value));
    }
    m
}

fn subgraph(rng: &mut Rng, m: &mut Model, d: usize, prefix: &str) {
    let domain = DOMAINS[d].0;
    let ground = format!("{prefix}g_{domain}");
    m.nodes.push((ground.clone(), d, true));
    let mut nodes = vec![ground];
    // Each body: an element to the ground and one to a body before it (or the ground),
    // so that no node is touched by one edge alone.
    for k in 0..1 + rng.below(4) {
        let node = format!("{prefix}{domain}{k}");
        m.nodes.push((node.clone(), d, false));
        add_edge(rng, m, d, node.clone(), nodes[0].clone(), prefix);
        let to = rng.pick(&nodes).clone();
        add_edge(rng, m, d, node.clone(), to, prefix);
        nodes.push(node);
    }
    for _ in 0..rng.below(3) {
        let (a, b) = (rng.pick(&nodes).clone(), rng.pick(&nodes).clone());
        if a != b {
            add_edge(rng, m, d, a, b, prefix);
        }
    }
}

fn add_edge(rng: &mut Rng, m: &mut Model, d: usize, from: String, to: String, prefix: &str) {
    let kind = rng.pick(&KINDS).to_string();
    // The physical names belong to one domain; elsewhere their generic kind.
    let kind = match (kind.as_str(), DOMAINS[d].0) {
        ("inertia" | "one_way_clutch", "rotational") => kind,
        ("inertia", _) => "across_storage".to_owned(),
        ("one_way_clutch", _) => "damper".to_owned(),
        _ => kind,
    };
    let id = format!("{prefix}e{}", m.edges.len());
    let (from, to) = if rng.chance(0.5) {
        (from, to)
    } else {
        (to, from)
    };
    m.edges.push(Edge {
        id,
        kind,
        from,
        to,
        value: None,
        domain: d,
    });
}

fn transducer(rng: &mut Rng, m: &mut Model, a: usize, b: usize, prefix: &str) {
    let mut ports = Vec::new();
    for d in [a, b] {
        let node = m
            .nodes
            .iter()
            .rev()
            .find(|(_, nd, datum)| *nd == d && !datum)
            .map(|n| n.0.clone());
        let ground = m
            .nodes
            .iter()
            .find(|(_, nd, datum)| *nd == d && *datum)
            .map(|n| n.0.clone());
        let (Some(node), Some(ground)) = (node, ground) else {
            return;
        };
        let id = format!("{prefix}port{}", m.edges.len());
        m.edges.push(Edge {
            id: id.clone(),
            kind: "port".to_owned(),
            from: node,
            to: ground,
            value: None,
            domain: d,
        });
        ports.push(id);
    }
    let kind = rng.pick(&TRANSDUCERS).to_string();
    let parameters: Vec<String> = m.parameters.iter().map(|(n, _)| n.clone()).collect();
    let value = if kind == "modulated_transformer" {
        let names = m.names();
        format!("1 + 0.1*({})", expression(rng, &names, parameters.len(), 2))
    } else {
        rng.pick(&parameters).clone()
    };
    m.transducers.push(Transducer {
        id: format!("{prefix}tr0"),
        kind,
        edges: [ports[0].clone(), ports[1].clone()],
        value,
    });
}

fn switch(rng: &mut Rng, m: &mut Model, prefix: &str) {
    let Some(edge) = m.edges.iter().find(|e| e.kind != "port").cloned() else {
        return;
    };
    let condition = m.variable(&edge, rng.chance(0.5));
    m.switches.push(Switch {
        name: format!("{prefix}sw0"),
        condition,
        modes: ["up".to_owned(), "down".to_owned()],
    });
    let names: Vec<String> = m.parameters.iter().map(|(n, _)| n.clone()).collect();
    let values = (0..2)
        .map(|_| expression(rng, &names, names.len(), 2))
        .collect();
    m.coefficients.push(Coefficient {
        name: format!("{prefix}c0"),
        switch: Some(0),
        values,
    });
}

/// A value for every edge that takes one: storage and dissipators mostly a parameter
/// (positive, so the model is physical), drivers expressions of time and inputs.
fn values(rng: &mut Rng, m: &mut Model) {
    let parameters: Vec<String> = m.parameters.iter().map(|(n, _)| n.clone()).collect();
    let mut driving: Vec<String> = parameters.clone();
    driving.extend(m.inputs.iter().cloned());
    let coefficients: Vec<String> = m.coefficients.iter().map(|c| c.name.clone()).collect();
    let names = m.names();
    for k in 0..m.edges.len() {
        let kind = m.edges[k].kind.clone();
        let value = match kind.as_str() {
            "port" | "joint" => None,
            "one_way_clutch" => rng.chance(0.5).then(|| "0".to_owned()),
            "through_driver" | "across_driver" => {
                Some(expression(rng, &driving, parameters.len(), 3))
            }
            "loss" => Some(expression(rng, &names, parameters.len(), 2)),
            _ if !coefficients.is_empty() && rng.chance(0.3) => Some(format!(
                "{} + {}",
                rng.pick(&parameters),
                rng.pick(&coefficients)
            )),
            _ if rng.chance(0.15) => Some(expression(rng, &names, parameters.len(), 2)),
            _ => Some(rng.pick(&parameters).clone()),
        };
        m.edges[k].value = value;
    }
}

/// The model as a model file.
pub fn render(m: &Model) -> String {
    let mut s = format!("[model]\nname = \"{}\"\n\n[parameters]\n", m.name);
    for (name, value) in &m.parameters {
        // Debug form: 1e308 as `1e308`, not 309 digits TOML reads as an integer.
        s += &format!("{name} = {{ value = {value:?}, unit = \"1\" }}\n");
    }
    if !m.inputs.is_empty() {
        s += "\n[inputs]\n";
        for name in &m.inputs {
            s += &format!("{name} = {{ unit = \"1\" }}\n");
        }
    }
    s += "\n[nodes]\n";
    for (name, d, datum) in &m.nodes {
        let domain = DOMAINS[*d].0;
        let port = if m.ports.contains(name) {
            ", port = true"
        } else {
            ""
        };
        s += &if *datum || !port.is_empty() {
            format!("{name} = {{ domain = \"{domain}\", datum = {datum}{port} }}\n")
        } else {
            format!("{name} = \"{domain}\"\n")
        };
    }
    for (file, nodes) in &m.includes {
        let map: Vec<String> = nodes
            .iter()
            .map(|(a, b)| format!("{a} = \"{b}\""))
            .collect();
        s += &format!(
            "\n[[include]]\nfile = \"{file}\"\nnodes = {{ {} }}\n",
            map.join(", ")
        );
    }
    for used in &m.components {
        s += &super::component::render(used);
    }
    for e in &m.edges {
        s += &format!(
            "\n[[edge]]\nid = \"{}\"\ntype = \"{}\"\nfrom = \"{}\"\nto = \"{}\"\n",
            e.id, e.kind, e.from, e.to
        );
        if let Some(v) = &e.value {
            s += &format!("value = \"{v}\"\n");
        }
    }
    for t in &m.transducers {
        s += &format!(
            "\n[[transducer]]\nid = \"{}\"\ntype = \"{}\"\nedges = [\"{}\", \"{}\"]\nvalue = \"{}\"\n",
            t.id, t.kind, t.edges[0], t.edges[1], t.value
        );
    }
    for w in &m.switches {
        s += &format!(
            "\n[[switch]]\nname = \"{}\"\ncondition = \"{}\"\nmodes = [\"{}\", \"{}\"]\n",
            w.name, w.condition, w.modes[0], w.modes[1]
        );
    }
    if !m.coefficients.is_empty() {
        s += "\n[coefficients]\n";
        for c in &m.coefficients {
            s += &match c.switch.and_then(|k| m.switches.get(k)) {
                Some(w) => {
                    format!(
                        "{} = {{ switch = \"{}\", {} = \"{}\", {} = \"{}\" }}\n",
                        c.name, w.name, w.modes[0], c.values[0], w.modes[1], c.values[1]
                    )
                }
                None => format!("{} = \"{}\"\n", c.name, c.values[0]),
            };
        }
    }
    if !m.outputs.is_empty() {
        s += "\n[outputs]\n";
        for (name, value) in &m.outputs {
            s += &format!("{name} = {{ value = \"{value}\", unit = \"1\" }}\n");
        }
    }
    s + &m.extra
}
