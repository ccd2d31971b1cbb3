//! Mutations aimed at the bounds and the stages: huge and tiny numbers, deep nesting,
//! long expressions and chains, cycles (coefficients, includes, driver loops), too many
//! modes, broken structure, hostile names and numeric faults, and plain text damage.

use super::model::{Coefficient, DOMAINS, Edge, Model, Switch};
use super::rng::Rng;

/// How large the largest mutations may be: short runs (CI, debug builds) keep the long
/// chains and expressions modest; the long release run goes further.
#[derive(Debug, Clone, Copy)]
pub struct Scale {
    pub chain: usize,
    pub terms: usize,
}

/// Applies one mutation, and says which (for the report and the saved case).
pub fn mutate(rng: &mut Rng, m: &mut Model, scale: Scale) -> &'static str {
    match rng.below(15) {
        0 => huge_number(rng, m),
        1 => deep_nesting(rng, m),
        2 => long_expression(rng, m, scale),
        3 => long_chain(rng, m, scale),
        4 => coefficient_cycle(m),
        5 => driver_loop(m),
        6 => many_switches(rng, m),
        7 => broken_structure(rng, m),
        8 => hostile_name(rng, m),
        9 => numeric_fault(rng, m),
        10 => bad_include(rng, m),
        11 => huge_literal(rng, m),
        12 => mixed_domains(rng, m),
        13 => value_removed_or_added(rng, m),
        _ => "none",
    }
}

fn some_value(rng: &mut Rng, m: &mut Model) -> Option<usize> {
    let with: Vec<usize> = (0..m.edges.len())
        .filter(|&k| m.edges[k].value.is_some())
        .collect();
    (!with.is_empty()).then(|| *rng.pick(&with))
}

fn huge_number(rng: &mut Rng, m: &mut Model) -> &'static str {
    let k = rng.below(m.parameters.len());
    m.parameters[k].1 = *rng.pick(&[1e308, -1e308, 0.0, 1e-320, -1.0, f64::MAX, 1e-300]);
    "huge or tiny parameter"
}

fn deep_nesting(rng: &mut Rng, m: &mut Model) -> &'static str {
    let Some(k) = some_value(rng, m) else {
        return "none";
    };
    let depth = *rng.pick(&[10, 150, 199, 200, 201, 1000, 100_000]);
    let value = m.edges[k].value.take().unwrap_or_default();
    m.edges[k].value = Some(match rng.below(3) {
        0 => format!("{}{value}{}", "(".repeat(depth), ")".repeat(depth)),
        1 => format!("{}{value}", "-".repeat(depth)),
        _ => format!("{value}{}", "^1".repeat(depth)),
    });
    "deep nesting"
}

fn long_expression(rng: &mut Rng, m: &mut Model, scale: Scale) -> &'static str {
    let Some(k) = some_value(rng, m) else {
        return "none";
    };
    let p = m.parameters[0].0.clone();
    let op = *rng.pick(&[" + ", "*", " - "]);
    let terms = vec![p; 1 + rng.below(scale.terms)];
    m.edges[k].value = Some(terms.join(op));
    "long expression"
}

/// A chain of bodies, each tied to the last by a spring and to the ground by a damper.
fn long_chain(rng: &mut Rng, m: &mut Model, scale: Scale) -> &'static str {
    let d = rng.below(DOMAINS.len());
    let domain = DOMAINS[d].0;
    let ground = format!("chain_g_{domain}");
    m.nodes.push((ground.clone(), d, true));
    let p = m.parameters[0].0.clone();
    let mut last = ground.clone();
    for k in 0..1 + rng.below(scale.chain) {
        let node = format!("chain{k}");
        m.nodes.push((node.clone(), d, false));
        for (kind, to) in [
            ("across_storage", &ground),
            ("spring", &last),
            ("damper", &ground),
        ] {
            m.edges.push(Edge {
                id: format!("c{}", m.edges.len()),
                kind: kind.to_owned(),
                from: node.clone(),
                to: to.clone(),
                value: Some(p.clone()),
                domain: d,
            });
        }
        last = node;
    }
    "long chain"
}

fn coefficient_cycle(m: &mut Model) -> &'static str {
    m.coefficients.push(Coefficient {
        name: "cyc_a".to_owned(),
        switch: None,
        values: vec!["cyc_b + 1".to_owned()],
    });
    m.coefficients.push(Coefficient {
        name: "cyc_b".to_owned(),
        switch: None,
        values: vec!["2*cyc_a".to_owned()],
    });
    if let Some(e) = m.edges.iter_mut().find(|e| e.value.is_some()) {
        e.value = Some("cyc_a".to_owned());
    }
    "coefficient cycle"
}

/// Two across drivers in parallel (a loop of them), or a node fed by through drivers
/// alone (a cutset of them).
fn driver_loop(m: &mut Model) -> &'static str {
    let Some(e) = m.edges.first().cloned() else {
        return "none";
    };
    let p = m.parameters[0].0.clone();
    for kind in ["across_driver", "across_driver", "through_driver"] {
        m.edges.push(Edge {
            id: format!("drv{}", m.edges.len()),
            kind: kind.to_owned(),
            value: Some(p.clone()),
            ..e.clone()
        });
    }
    "driver loop"
}

fn many_switches(rng: &mut Rng, m: &mut Model) -> &'static str {
    let Some(e) = m.edges.first().cloned() else {
        return "none";
    };
    let condition = m.variable(&e, true);
    // Either a few (a model the budget derives) or past the mode limit (refused at
    // once); in between, each of a few hundred modes is derived in full, which is the
    // work asked for, not a hang, and would only measure the budget.
    let count = if rng.below(2) == 0 {
        2 + rng.below(3)
    } else {
        9 + rng.below(5)
    };
    for k in 0..count {
        m.switches.push(Switch {
            name: format!("many{k}"),
            condition: condition.clone(),
            modes: ["a".to_owned(), "b".to_owned()],
        });
    }
    "many switches"
}

fn broken_structure(rng: &mut Rng, m: &mut Model) -> &'static str {
    match rng.below(5) {
        0 => m.nodes.iter_mut().for_each(|n| n.2 = false),
        1 => {
            if let Some(e) = m.edges.first().cloned() {
                m.edges.push(e);
            }
        }
        2 => {
            if let Some(e) = m.edges.last_mut() {
                e.to = "nowhere".to_owned();
            }
        }
        3 => {
            if let Some(t) = m.transducers.first_mut() {
                t.edges[1] = t.edges[0].clone();
            } else if let Some(e) = m.edges.first_mut() {
                e.kind = "port".to_owned();
            }
        }
        _ => {
            let node = m.nodes.first().map(|n| n.0.clone()).unwrap_or_default();
            m.nodes.push(("lonely".to_owned(), 0, false));
            m.edges.push(Edge {
                id: "self_loop".to_owned(),
                kind: "damper".to_owned(),
                from: node.clone(),
                to: node,
                value: Some(m.parameters[0].0.clone()),
                domain: 0,
            });
        }
    }
    "broken structure"
}

fn hostile_name(rng: &mut Rng, m: &mut Model) -> &'static str {
    let long = "x".repeat(10_000);
    let names = [
        "self", "Self", "type", "fn", "r#x", "crate", "_", "t", "exp", &long, "ünï", "1abc", "a-b",
    ];
    let name = rng.pick(&names).to_string();
    match rng.below(3) {
        0 => {
            let old = std::mem::replace(&mut m.parameters[0].0, name.clone());
            for e in &mut m.edges {
                if e.value.as_deref() == Some(old.as_str()) {
                    e.value = Some(name.clone());
                }
            }
        }
        1 => {
            let long = "x".repeat(300);
            let names = ["../../escape", "a/b", "", "-x", "ok name", &long];
            m.name = rng.pick(&names).to_string();
        }
        _ => m.outputs.push((name, m.parameters[0].0.clone())),
    }
    "hostile name"
}

fn numeric_fault(rng: &mut Rng, m: &mut Model) -> &'static str {
    let Some(k) = some_value(rng, m) else {
        return "none";
    };
    let p = m.parameters[0].0.clone();
    let value = m.edges[k].value.clone().unwrap_or_default();
    let fault = match rng.below(6) {
        0 => format!("{value}/({p} - {p})"),
        1 => format!("{value} + log({p} - {p} - 1)"),
        2 => format!("{value} + sqrt(-{p})"),
        3 => format!("{value}*0^-1"),
        4 => format!("{value}/0"),
        _ => format!("{value}*exp(exp(exp({p}*100)))"),
    };
    m.edges[k].value = Some(fault);
    "numeric fault"
}

fn huge_literal(rng: &mut Rng, m: &mut Model) -> &'static str {
    let Some(k) = some_value(rng, m) else {
        return "none";
    };
    let literal = *rng.pick(&[
        "1e999",
        "1e308*1e308",
        "x^1000",
        "2^10000",
        "1e-400",
        "123456789012345678901234567890123456789012345678901234567890123456789",
        "0.0000000000000000000000000000000000000001",
    ]);
    m.edges[k].value = Some(literal.replace('x', &m.parameters[0].0));
    "huge literal"
}

fn bad_include(rng: &mut Rng, m: &mut Model) -> &'static str {
    let file = *rng.pick(&["self.toml", "missing.toml", "/dev/zero", "/", "sub.toml"]);
    let file = if file == "self.toml" {
        "model.toml"
    } else {
        file
    };
    m.includes.push((file.to_owned(), Vec::new()));
    "bad include"
}

fn mixed_domains(rng: &mut Rng, m: &mut Model) -> &'static str {
    let (Some(a), Some(b)) = (m.nodes.first().cloned(), m.nodes.last().cloned()) else {
        return "none";
    };
    let k = rng.below(m.edges.len().max(1));
    if let Some(e) = m.edges.get_mut(k) {
        e.from = a.0;
        e.to = b.0;
    }
    "edge across domains"
}

fn value_removed_or_added(rng: &mut Rng, m: &mut Model) -> &'static str {
    let k = rng.below(m.edges.len().max(1));
    if let Some(e) = m.edges.get_mut(k) {
        e.value = match e.value {
            Some(_) => None,
            None => Some("1".to_owned()),
        };
    }
    "value removed or added"
}

/// Damage to the text itself: a byte, a line, or the tail.
pub fn damage_text(rng: &mut Rng, text: &mut String) {
    let mut bytes = std::mem::take(text).into_bytes();
    if bytes.is_empty() {
        return;
    }
    match rng.below(3) {
        0 => {
            let at = rng.below(bytes.len());
            bytes[at] = *rng.pick(b"\"[]{}=#\n0a.-\\");
        }
        1 => bytes.truncate(rng.below(bytes.len())),
        _ => {
            let at = rng.below(bytes.len());
            bytes.splice(at..at, b"\n[[edge]]\nid = \"x\"\n".iter().copied());
        }
    }
    *text = String::from_utf8_lossy(&bytes).into_owned();
}
