//! From a [`Model`] back to TOML that reads to the same model, one table at a time, in
//! the order the reader takes them.

use crate::domain::Variable;
use crate::model::*;
use toml::{Table, Value};

/// Writes a model as TOML that [`super::parse_model`] reads back to an equal model.
pub fn write_model(model: &Model) -> String {
    let mut doc = Table::new();
    for section in [
        header,
        domains,
        parameters,
        inputs,
        nodes,
        edges,
        transducers,
        switches,
        coefficients,
        variables,
        outputs,
        tree,
        scenarios,
        characteristic,
        figures,
    ] {
        section(&mut doc, model);
    }
    toml::to_string(&doc).expect("a TOML table always serializes")
}

/// `[model]`.
fn header(doc: &mut Table, model: &Model) {
    let mut header = Table::new();
    header.insert("name".into(), model.name.clone().into());
    if !model.description.is_empty() {
        header.insert("description".into(), model.description.clone().into());
    }
    doc.insert("model".into(), header.into());
}

/// `[[domain]]`, the model's own.
fn domains(doc: &mut Table, model: &Model) {
    if !model.domains.is_empty() {
        let domains = model.domains.iter().map(|d| {
            let var = |v: &Variable| {
                let mut t = Table::new();
                t.insert("name".into(), v.name.clone().into());
                t.insert("symbol".into(), v.symbol.clone().into());
                t.insert("unit".into(), v.unit.clone().into());
                Value::Table(t)
            };
            let mut t = Table::new();
            t.insert("name".into(), d.name.clone().into());
            t.insert("through".into(), var(&d.through));
            t.insert("across".into(), var(&d.across));
            Value::Table(t)
        });
        doc.insert("domain".into(), Value::Array(domains.collect()));
    }
}

/// `[parameters]`.
fn parameters(doc: &mut Table, model: &Model) {
    let mut parameters = Table::new();
    for p in &model.parameters {
        let mut t = Table::new();
        t.insert("value".into(), p.value.into());
        insert_nonempty(&mut t, "unit", &p.unit);
        insert_nonempty(&mut t, "description", &p.description);
        parameters.insert(p.name.clone(), t.into());
    }
    insert_table(doc, "parameters", parameters);
}

/// `[inputs]`.
fn inputs(doc: &mut Table, model: &Model) {
    let mut inputs = Table::new();
    for input in &model.inputs {
        let mut t = Table::new();
        insert_nonempty(&mut t, "unit", &input.unit);
        insert_nonempty(&mut t, "description", &input.description);
        inputs.insert(input.name.clone(), t.into());
    }
    insert_table(doc, "inputs", inputs);
}

/// `[nodes]`.
fn nodes(doc: &mut Table, model: &Model) {
    let mut nodes = Table::new();
    for n in &model.nodes {
        let mut t = Table::new();
        t.insert("domain".into(), n.domain.clone().into());
        if n.datum {
            t.insert("datum".into(), true.into());
        }
        if n.port {
            t.insert("port".into(), true.into());
        }
        insert_nonempty(&mut t, "description", &n.description);
        nodes.insert(n.name.clone(), t.into());
    }
    insert_table(doc, "nodes", nodes);
}

/// `[[edge]]`.
fn edges(doc: &mut Table, model: &Model) {
    let edges: Vec<Value> = model
        .edges
        .iter()
        .map(|e| {
            let mut t = Table::new();
            t.insert("id".into(), e.id.clone().into());
            insert_nonempty(&mut t, "name", &e.name);
            t.insert("type".into(), e.type_name.clone().into());
            t.insert("from".into(), e.from.clone().into());
            t.insert("to".into(), e.to.clone().into());
            if let Some(v) = &e.value {
                t.insert("value".into(), v.clone().into());
            }
            if let Some(g) = e.gives {
                t.insert("gives".into(), g.as_str().into());
            }
            Value::Table(t)
        })
        .collect();
    if !edges.is_empty() {
        doc.insert("edge".into(), Value::Array(edges));
    }
}

/// `[[transducer]]`.
fn transducers(doc: &mut Table, model: &Model) {
    let transducers: Vec<Value> = model
        .transducers
        .iter()
        .map(|tr| {
            let mut t = Table::new();
            t.insert("id".into(), tr.id.clone().into());
            insert_nonempty(&mut t, "name", &tr.name);
            t.insert("type".into(), tr.type_name.clone().into());
            t.insert("edges".into(), strings(&tr.edges));
            t.insert("value".into(), tr.value.clone().into());
            if let Some(d) = &tr.domains {
                t.insert("domains".into(), strings(d));
            }
            Value::Table(t)
        })
        .collect();
    if !transducers.is_empty() {
        doc.insert("transducer".into(), Value::Array(transducers));
    }
}

/// `[[switch]]`.
fn switches(doc: &mut Table, model: &Model) {
    let switches: Vec<Value> = model
        .switches
        .iter()
        .map(|s| {
            let mut t = Table::new();
            t.insert("name".into(), s.name.clone().into());
            t.insert("condition".into(), s.condition.clone().into());
            t.insert("modes".into(), strings(&s.modes));
            insert_nonempty(&mut t, "description", &s.description);
            Value::Table(t)
        })
        .collect();
    if !switches.is_empty() {
        doc.insert("switch".into(), Value::Array(switches));
    }
}

/// `[coefficients]`.
fn coefficients(doc: &mut Table, model: &Model) {
    let mut coefficients = Table::new();
    for c in &model.coefficients {
        let mut t = Table::new();
        insert_nonempty(&mut t, "description", &c.description);
        match &c.value {
            CoefficientValue::Fixed(text) => {
                t.insert("value".into(), text.clone().into());
            }
            CoefficientValue::PerMode { switch, values } => {
                t.insert("switch".into(), switch.clone().into());
                for (mode, text) in values {
                    t.insert(mode.clone(), text.clone().into());
                }
            }
        }
        coefficients.insert(c.name.clone(), t.into());
    }
    insert_table(doc, "coefficients", coefficients);
}

/// `[variables]`.
fn variables(doc: &mut Table, model: &Model) {
    let mut variables = Table::new();
    for v in &model.variables {
        let mut t = Table::new();
        t.insert("edge".into(), v.edge.clone().into());
        t.insert("variable".into(), v.variable.as_str().into());
        insert_nonempty(&mut t, "description", &v.description);
        variables.insert(v.name.clone(), t.into());
    }
    insert_table(doc, "variables", variables);
}

/// `[outputs]`.
fn outputs(doc: &mut Table, model: &Model) {
    let mut outputs = Table::new();
    for o in &model.outputs {
        let mut t = Table::new();
        t.insert("value".into(), o.expression.clone().into());
        insert_nonempty(&mut t, "unit", &o.unit);
        insert_nonempty(&mut t, "description", &o.description);
        outputs.insert(o.name.clone(), t.into());
    }
    insert_table(doc, "outputs", outputs);
}

/// `[tree]`: the pinned branches or the preference.
fn tree(doc: &mut Table, model: &Model) {
    let mut tree = Table::new();
    if let Some(branches) = &model.tree {
        tree.insert("branches".into(), strings(branches));
    }
    if !model.tree_preference.is_empty() {
        tree.insert("prefer".into(), strings(&model.tree_preference));
    }
    insert_table(doc, "tree", tree);
}

/// `[scenarios.*]`.
fn scenarios(doc: &mut Table, model: &Model) {
    let mut scenarios = Table::new();
    for s in &model.scenarios {
        scenarios.insert(s.name.clone(), scenario_table(s).into());
    }
    insert_table(doc, "scenarios", scenarios);
}

/// `[characteristic]`.
fn characteristic(doc: &mut Table, model: &Model) {
    if let Some(c) = &model.characteristic {
        let shaft = |s: &Shaft| {
            let mut t = Table::new();
            t.insert("speed".into(), s.speed.clone().into());
            t.insert("torque".into(), s.torque.clone().into());
            Value::from(t)
        };
        let mut t = Table::new();
        t.insert("input".into(), shaft(&c.input));
        t.insert("output".into(), shaft(&c.output));
        t.insert("input_speed".into(), c.input_speed.into());
        let mut guess = Table::new();
        for (name, value) in &c.guess {
            guess.insert(name.clone(), (*value).into());
        }
        insert_table(&mut t, "guess", guess);
        doc.insert("characteristic".into(), t.into());
    }
}

/// `[figures.NAME]`.
fn figures(doc: &mut Table, model: &Model) {
    let mut figures = Table::new();
    for f in &model.figures {
        let curves = f.curves.iter().map(|c| {
            let mut t = Table::new();
            t.insert("output".into(), c.output.clone().into());
            t.insert("label".into(), c.label.clone().into());
            Value::Table(t)
        });
        let mut t = Table::new();
        t.insert("title".into(), f.title.clone().into());
        t.insert("x".into(), f.x.clone().into());
        t.insert("x_label".into(), f.x_label.clone().into());
        t.insert("y_label".into(), f.y_label.clone().into());
        t.insert("curves".into(), Value::Array(curves.collect()));
        figures.insert(f.name.clone(), t.into());
    }
    insert_table(doc, "figures", figures);
}

fn scenario_table(s: &Scenario) -> Table {
    let mut t = Table::new();
    insert_nonempty(&mut t, "description", &s.description);
    t.insert("t_start".into(), s.t_start.into());
    let mut inputs = Table::new();
    for (name, f) in &s.inputs {
        let mut pairs = Table::new();
        let value: Value = match f {
            // Always a table: TOML writes plain values before tables, so mixing the two
            // would reorder the inputs.
            InputFunction::Constant(x) => {
                pairs.insert("constant".into(), (*x).into());
                pairs.clone().into()
            }
            InputFunction::Ramp {
                from,
                to,
                start,
                duration,
            } => {
                let mut r = Table::new();
                r.insert("from".into(), (*from).into());
                r.insert("to".into(), (*to).into());
                r.insert("start".into(), (*start).into());
                r.insert("duration".into(), (*duration).into());
                pairs.insert("ramp".into(), r.into());
                pairs.clone().into()
            }
            InputFunction::Step { before, after, at } => {
                let mut r = Table::new();
                r.insert("before".into(), (*before).into());
                r.insert("after".into(), (*after).into());
                r.insert("at".into(), (*at).into());
                pairs.insert("step".into(), r.into());
                pairs.clone().into()
            }
            InputFunction::Expression(text) => {
                pairs.insert("expr".into(), text.clone().into());
                pairs.clone().into()
            }
            // A table read from a CSV file is written inline: the samples are the model.
            InputFunction::Table(table) => {
                let numbers = |xs: &[f64]| Value::Array(xs.iter().map(|&x| x.into()).collect());
                let mut r = Table::new();
                r.insert("t".into(), numbers(&table.times));
                r.insert("value".into(), numbers(&table.values));
                r.insert("interpolation".into(), table.interpolation.name().into());
                let extrapolation = if table.hold { "hold" } else { "error" };
                r.insert("extrapolation".into(), extrapolation.into());
                pairs.insert("table".into(), r.into());
                pairs.clone().into()
            }
        };
        inputs.insert(name.clone(), value);
    }
    insert_table(&mut t, "inputs", inputs);
    let mut initial = Table::new();
    for (name, x) in &s.initial {
        initial.insert(name.clone(), (*x).into());
    }
    insert_table(&mut t, "initial", initial);
    let mut modes = Table::new();
    for (element, mode) in &s.modes {
        modes.insert(element.clone(), mode.clone().into());
    }
    insert_table(&mut t, "modes", modes);
    let mut stop = Table::new();
    stop.insert("t_end".into(), s.stop.t_end.into());
    if let Some(when) = &s.stop.when {
        stop.insert("when".into(), when.clone().into());
    }
    t.insert("stop".into(), stop.into());
    let mut solver = Table::new();
    solver.insert("method".into(), s.solver.method.name().into());
    solver.insert("rtol".into(), s.solver.rtol.into());
    solver.insert("atol".into(), s.solver.atol.into());
    solver.insert(
        "max_steps".into(),
        (s.solver.max_steps.min(i64::MAX as u64) as i64).into(),
    );
    if let Some(step) = s.solver.output_step {
        solver.insert("output_step".into(), step.into());
    }
    t.insert("solver".into(), solver.into());
    t
}

fn insert_nonempty(t: &mut Table, key: &str, value: &str) {
    if !value.is_empty() {
        t.insert(key.into(), value.into());
    }
}

fn insert_table(doc: &mut Table, key: &str, table: Table) {
    if !table.is_empty() {
        doc.insert(key.into(), table.into());
    }
}

fn strings(items: &[String]) -> Value {
    Value::Array(items.iter().cloned().map(Value::String).collect())
}
