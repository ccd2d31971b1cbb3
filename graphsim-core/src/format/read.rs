//! From the schema to a [`Model`], one table at a time, every entry's span marked in the
//! [`SourceMap`] so that diagnostics can point at it.

use super::Reading;
use super::schema::*;
use crate::diagnostic::{Diagnostic, EdgeField, Place, SourceMap, TransducerField};
use crate::domain::{Domain, Variable, VariableKind};
use crate::model::*;
use indexmap::IndexMap;
use std::ops::Range;
use std::path::PathBuf;
use toml::{Spanned, Table, Value};

pub(super) struct Reader<'a> {
    pub(super) source: SourceMap,
    pub(super) diagnostics: Vec<Diagnostic>,
    pub(super) reading: &'a Reading<'a>,
    pub(super) depth: usize,
    /// Every file an `[[include]]` read, nested ones too.
    pub(super) included: Vec<PathBuf>,
    /// Each component array of this file, by name, with its number of instances.
    pub(super) arrays: std::collections::HashMap<String, u64>,
}

pub(super) fn span_of<T>(s: &Spanned<T>) -> Range<usize> {
    s.span()
}

impl<'a> Reader<'a> {
    pub(super) fn new(source: SourceMap, reading: &'a Reading<'a>, depth: usize) -> Reader<'a> {
        Reader {
            source,
            diagnostics: Vec::new(),
            reading,
            depth,
            included: Vec::new(),
            arrays: std::collections::HashMap::new(),
        }
    }
}

impl Reader<'_> {
    pub(super) fn mark(&mut self, place: Place, span: Range<usize>) {
        self.source.insert(place, span);
    }

    /// The span of a string value `text` written inside `outer` (a table's span), so that
    /// an expression inside a flexible table can still be pointed at exactly.
    fn string_inside(&self, outer: &Range<usize>, text: &str) -> Range<usize> {
        // A table written under its own `[header]` spans only the header: its entries
        // follow it, so the first match after the header's start is the entry's.
        let regions = [
            self.source.text.get(outer.clone()),
            self.source.text.get(outer.start..),
        ];
        for region in regions.into_iter().flatten() {
            for quote in ['"', '\''] {
                let needle = format!("{quote}{text}{quote}");
                if let Some(at) = region.find(&needle) {
                    let start = outer.start + at;
                    return start..start + needle.len();
                }
            }
        }
        outer.clone()
    }

    pub(super) fn problem(&mut self, place: Place, code: &'static str, message: String) {
        self.diagnostics
            .push(Diagnostic::error(code, message).at(place));
    }

    pub(super) fn model(&mut self, file: FileModel) -> Model {
        let mut model = Model::default();
        self.header(&mut model, file.model);
        model.domains = self.domains(file.domain);
        model.parameters = self.parameters(file.parameters);
        model.inputs = self.inputs(file.inputs);
        model.nodes = self.nodes(file.nodes);
        model.edges = self.edges(file.edge);
        model.transducers = self.transducers(file.transducer);
        model.switches = self.switches(file.switch);
        model.coefficients = self.coefficients(file.coefficients);
        model.variables = self.variables(file.variables);
        model.outputs = self.outputs(file.outputs);
        if let Some(tree) = file.tree {
            self.tree(&mut model, tree);
        }
        model.scenarios = self.scenarios(file.scenarios);
        model.characteristic = file.characteristic.map(|c| self.characteristic(c));
        model.figures = self.figures(file.figures);
        for (k, include) in file.include.into_iter().enumerate() {
            self.include(&mut model, k, include);
        }
        for (k, component) in file.component.into_iter().enumerate() {
            self.component(&mut model, k, component);
        }
        for scenario in &mut model.scenarios {
            scenario.initial = self.every_instance(std::mem::take(&mut scenario.initial));
            scenario.modes = self.every_instance(std::mem::take(&mut scenario.modes));
        }
        model
    }

    fn header(&mut self, model: &mut Model, header: Option<Spanned<HeaderFile>>) {
        match header {
            Some(header) => {
                let span = span_of(&header);
                let header = header.into_inner();
                model.name = header.name;
                model.description = header.description;
                self.mark(Place::File, span);
            }
            None => self.diagnostics.push(
                Diagnostic::error("no-model-table", "the file has no [model] table")
                    .help("start the file with [model] and name = \"...\""),
            ),
        }
    }

    fn domains(&mut self, domains: Vec<Spanned<DomainFile>>) -> Vec<Domain> {
        let var = |v: VariableFileDef| Variable {
            name: v.name,
            symbol: v.symbol,
            unit: v.unit,
        };
        let mut out = Vec::with_capacity(domains.len());
        for (i, d) in domains.into_iter().enumerate() {
            self.mark(Place::Domain(i), span_of(&d));
            let d = d.into_inner();
            out.push(Domain {
                name: d.name,
                through: var(d.through),
                across: var(d.across),
            });
        }
        out
    }

    fn parameters(
        &mut self,
        parameters: IndexMap<String, Spanned<ParameterFile>>,
    ) -> Vec<Parameter> {
        let mut out = Vec::with_capacity(parameters.len());
        for (i, (name, p)) in parameters.into_iter().enumerate() {
            self.mark(Place::Parameter(i), span_of(&p));
            let p = p.into_inner();
            let (value, unit) = if is_degrees(&p.unit) {
                (p.value.to_radians(), "rad".to_owned())
            } else {
                (p.value, p.unit)
            };
            out.push(Parameter {
                name,
                value,
                unit,
                description: p.description,
            });
        }
        out
    }

    fn inputs(&mut self, inputs: IndexMap<String, Spanned<InputFile>>) -> Vec<Input> {
        let mut out = Vec::with_capacity(inputs.len());
        for (i, (name, input)) in inputs.into_iter().enumerate() {
            self.mark(Place::Input(i), span_of(&input));
            let input = input.into_inner();
            out.push(Input {
                name,
                unit: input.unit,
                description: input.description,
            });
        }
        out
    }

    fn nodes(&mut self, nodes: IndexMap<String, Spanned<Value>>) -> Vec<Node> {
        let mut out = Vec::with_capacity(nodes.len());
        for (i, (name, node)) in nodes.into_iter().enumerate() {
            self.mark(Place::Node(i), span_of(&node));
            if let Some(node) = self.node(name, node.into_inner(), i) {
                out.push(node);
            }
        }
        out
    }

    fn edges(&mut self, edges: Vec<Spanned<EdgeFile>>) -> Vec<Edge> {
        let mut out = Vec::with_capacity(edges.len());
        for (i, e) in edges.into_iter().enumerate() {
            self.mark(Place::Edge(i, EdgeField::Whole), span_of(&e));
            let e = e.into_inner();
            self.mark(Place::Edge(i, EdgeField::Id), span_of(&e.id));
            self.mark(Place::Edge(i, EdgeField::Type), span_of(&e.type_name));
            self.mark(Place::Edge(i, EdgeField::From), span_of(&e.from));
            self.mark(Place::Edge(i, EdgeField::To), span_of(&e.to));
            if let Some(v) = &e.value {
                self.mark(Place::Edge(i, EdgeField::Value), span_of(v));
            }
            let gives = e.gives.and_then(|g| {
                let named = VariableKind::named(g.get_ref());
                if named.is_none() {
                    self.problem(
                        Place::Edge(i, EdgeField::Whole),
                        "bad-gives",
                        format!(
                            "`gives = \"{}\"` must be \"across\" or \"through\"",
                            g.get_ref()
                        ),
                    );
                }
                named
            });
            out.push(Edge {
                id: e.id.into_inner().0,
                name: e.name,
                type_name: e.type_name.into_inner(),
                from: e.from.into_inner().0,
                to: e.to.into_inner().0,
                value: e.value.map(|v| v.into_inner().0),
                gives,
            });
        }
        out
    }

    fn transducers(&mut self, transducers: Vec<Spanned<TransducerFile>>) -> Vec<Transducer> {
        let mut out = Vec::with_capacity(transducers.len());
        for (i, t) in transducers.into_iter().enumerate() {
            let at = |field| Place::Transducer(i, field);
            self.mark(at(TransducerField::Whole), span_of(&t));
            let t = t.into_inner();
            self.mark(at(TransducerField::Type), span_of(&t.type_name));
            self.mark(at(TransducerField::Edges), span_of(&t.edges));
            self.mark(at(TransducerField::Value), span_of(&t.value));
            if let Some(d) = &t.domains {
                self.mark(at(TransducerField::Domains), span_of(d));
            }
            out.push(Transducer {
                id: t.id.into_inner().0,
                name: t.name,
                type_name: t.type_name.into_inner(),
                edges: t.edges.into_inner().into_iter().map(|id| id.0).collect(),
                value: t.value.into_inner().0,
                domains: t.domains.map(Spanned::into_inner),
            });
        }
        out
    }

    fn switches(&mut self, switches: Vec<Spanned<SwitchFile>>) -> Vec<Switch> {
        let mut out = Vec::with_capacity(switches.len());
        for (i, s) in switches.into_iter().enumerate() {
            let s = s.into_inner();
            self.mark(Place::Switch(i), span_of(&s.condition));
            out.push(Switch {
                name: s.name,
                condition: s.condition.into_inner().0,
                modes: s.modes,
                description: s.description,
            });
        }
        out
    }

    fn coefficients(&mut self, coefficients: IndexMap<String, Spanned<Value>>) -> Vec<Coefficient> {
        let mut out = Vec::with_capacity(coefficients.len());
        for (i, (name, c)) in coefficients.into_iter().enumerate() {
            let span = span_of(&c);
            self.mark(Place::Coefficient(i, None), span.clone());
            if let Some(c) = self.coefficient(name, c.into_inner(), i, &span) {
                out.push(c);
            }
        }
        out
    }

    fn variables(
        &mut self,
        variables: IndexMap<String, Spanned<VariableFile>>,
    ) -> Vec<NamedVariable> {
        let mut out = Vec::with_capacity(variables.len());
        for (i, (name, v)) in variables.into_iter().enumerate() {
            self.mark(Place::Variable(i), span_of(&v));
            let v = v.into_inner();
            let Some(variable) = VariableKind::named(v.variable.get_ref()) else {
                self.problem(
                    Place::Variable(i),
                    "bad-variable-kind",
                    format!(
                        "variable `{name}`: `variable = \"{}\"` must be \"across\" or \"through\"",
                        v.variable.get_ref()
                    ),
                );
                continue;
            };
            out.push(NamedVariable {
                name,
                edge: v.edge.0,
                variable,
                description: v.description,
            });
        }
        out
    }

    fn outputs(&mut self, outputs: IndexMap<String, Spanned<Value>>) -> Vec<Output> {
        let mut out = Vec::with_capacity(outputs.len());
        for (i, (name, o)) in outputs.into_iter().enumerate() {
            let span = span_of(&o);
            if let Some(o) = self.output(name, o.into_inner(), i, &span) {
                out.push(o);
            }
        }
        out
    }

    fn tree(&mut self, model: &mut Model, tree: Spanned<TreeFile>) {
        self.mark(Place::Tree, span_of(&tree));
        let tree = tree.into_inner();
        if let Some(branches) = tree.branches {
            let mut ids = Vec::with_capacity(branches.len());
            for (i, b) in branches.into_iter().enumerate() {
                self.mark(Place::TreeBranch(i), span_of(&b));
                ids.push(b.into_inner().0);
            }
            model.tree = Some(ids);
        }
        model.tree_preference = tree.prefer.into_iter().map(|b| b.into_inner().0).collect();
    }

    fn scenarios(&mut self, scenarios: IndexMap<String, Spanned<ScenarioFile>>) -> Vec<Scenario> {
        let mut out = Vec::with_capacity(scenarios.len());
        for (i, (name, s)) in scenarios.into_iter().enumerate() {
            self.mark(Place::Scenario(i, String::new()), span_of(&s));
            out.push(self.scenario(name, s.into_inner(), i));
        }
        out
    }

    fn characteristic(&mut self, c: Spanned<CharacteristicFile>) -> Characteristic {
        let at = |field: &str| Place::Characteristic(field.to_owned());
        self.mark(at(""), span_of(&c));
        let c = c.into_inner();
        let mut shaft = |name: &str, s: Spanned<ShaftFile>| {
            self.mark(at(name), span_of(&s));
            let s = s.into_inner();
            self.mark(at(&format!("{name}.speed")), span_of(&s.speed));
            self.mark(at(&format!("{name}.torque")), span_of(&s.torque));
            Shaft {
                speed: s.speed.into_inner(),
                torque: s.torque.into_inner(),
            }
        };
        let input = shaft("input", c.input);
        let output = shaft("output", c.output);
        self.mark(at("input_speed"), span_of(&c.input_speed));
        let mut guess = Vec::with_capacity(c.guess.len());
        for (name, value) in c.guess {
            self.mark(at(&format!("guess.{name}")), span_of(&value));
            guess.push((name, value.into_inner()));
        }
        Characteristic {
            input,
            output,
            input_speed: c.input_speed.into_inner(),
            guess,
        }
    }

    fn figures(&mut self, figures: IndexMap<String, Spanned<FigureFile>>) -> Vec<Figure> {
        let mut out = Vec::with_capacity(figures.len());
        for (i, (name, f)) in figures.into_iter().enumerate() {
            self.mark(Place::Figure(i), span_of(&f));
            let f = f.into_inner();
            let figure = Figure::new(&name, &f.title, (&f.x, &f.x_label), &f.y_label);
            out.push(
                f.curves
                    .into_iter()
                    .fold(figure, |figure, c| figure.curve(&c.output, &c.label)),
            );
        }
        out
    }

    fn node(&mut self, name: String, value: Value, i: usize) -> Option<Node> {
        let mut node = Node {
            name,
            domain: String::new(),
            datum: false,
            port: false,
            description: String::new(),
        };
        match value {
            Value::String(domain) => node.domain = domain,
            Value::Table(mut table) => {
                match table.remove("domain") {
                    Some(Value::String(d)) => node.domain = d,
                    _ => {
                        self.problem(
                            Place::Node(i),
                            "bad-node",
                            format!("node `{}` needs `domain = \"...\"`", node.name),
                        );
                        return None;
                    }
                }
                match table.remove("datum") {
                    None => {}
                    Some(Value::Boolean(b)) => node.datum = b,
                    Some(_) => self.problem(
                        Place::Node(i),
                        "bad-node",
                        format!("node `{}`: `datum` must be true or false", node.name),
                    ),
                }
                match table.remove("port") {
                    None => {}
                    Some(Value::Boolean(b)) => node.port = b,
                    Some(_) => self.problem(
                        Place::Node(i),
                        "bad-node",
                        format!("node `{}`: `port` must be true or false", node.name),
                    ),
                }
                match table.remove("description") {
                    None => {}
                    Some(Value::String(d)) => node.description = d,
                    Some(_) => self.problem(
                        Place::Node(i),
                        "bad-node",
                        format!("node `{}`: `description` must be a string", node.name),
                    ),
                }
                if let Some(key) = table.keys().next() {
                    self.problem(
                        Place::Node(i),
                        "bad-node",
                        format!("node `{}` has an unknown key `{key}` (known: domain, datum, port, description)", node.name),
                    );
                }
            }
            _ => {
                self.problem(
                    Place::Node(i),
                    "bad-node",
                    format!(
                        "node `{}` must be a domain name or a table {{ domain = \"...\" }}",
                        node.name
                    ),
                );
                return None;
            }
        }
        Some(node)
    }

    fn coefficient(
        &mut self,
        name: String,
        value: Value,
        i: usize,
        span: &Range<usize>,
    ) -> Option<Coefficient> {
        let description;
        let value = match value {
            Value::String(text) => {
                description = String::new();
                CoefficientValue::Fixed(text)
            }
            Value::Table(mut table) => {
                description = match table.remove("description") {
                    Some(Value::String(d)) => d,
                    _ => String::new(),
                };
                match table.remove("switch") {
                    Some(Value::String(switch)) => {
                        let mut values = Vec::new();
                        for (mode, text) in table {
                            match text {
                                Value::String(text) => {
                                    let at = self.string_inside(span, &text);
                                    self.mark(Place::Coefficient(i, Some(mode.clone())), at);
                                    values.push((mode, text));
                                }
                                _ => self.problem(
                                    Place::Coefficient(i, None),
                                    "bad-coefficient",
                                    format!("coefficient `{name}`, mode `{mode}`: the value must be an expression string"),
                                ),
                            }
                        }
                        CoefficientValue::PerMode { switch, values }
                    }
                    None => match table.remove("value") {
                        Some(Value::String(text)) => {
                            let at = self.string_inside(span, &text);
                            self.mark(Place::Coefficient(i, None), at);
                            CoefficientValue::Fixed(text)
                        }
                        _ => {
                            self.problem(
                                Place::Coefficient(i, None),
                                "bad-coefficient",
                                format!(
                                    "coefficient `{name}` needs `value = \"...\"`, or `switch = \"...\"` and one expression per mode"
                                ),
                            );
                            return None;
                        }
                    },
                    Some(_) => {
                        self.problem(
                            Place::Coefficient(i, None),
                            "bad-coefficient",
                            format!("coefficient `{name}`: `switch` must name a switch"),
                        );
                        return None;
                    }
                }
            }
            _ => {
                self.problem(
                    Place::Coefficient(i, None),
                    "bad-coefficient",
                    format!("coefficient `{name}` must be an expression string or a table"),
                );
                return None;
            }
        };
        Some(Coefficient {
            name,
            description,
            value,
        })
    }

    fn output(
        &mut self,
        name: String,
        value: Value,
        i: usize,
        span: &Range<usize>,
    ) -> Option<Output> {
        let mut output = Output {
            name,
            expression: String::new(),
            unit: String::new(),
            description: String::new(),
        };
        match value {
            Value::String(text) => {
                self.mark(Place::Output(i), span.clone());
                output.expression = text;
            }
            Value::Table(table) => {
                for (key, v) in table {
                    match (key.as_str(), v) {
                        ("value", Value::String(s)) => {
                            let at = self.string_inside(span, &s);
                            self.mark(Place::Output(i), at);
                            output.expression = s;
                        }
                        ("unit", Value::String(s)) => output.unit = s,
                        ("description", Value::String(s)) => output.description = s,
                        (key, _) => {
                            self.mark(Place::Output(i), span.clone());
                            self.problem(
                                Place::Output(i),
                                "bad-output",
                                format!("output `{}`: unknown or mistyped key `{key}` (known: value, unit, description)", output.name),
                            );
                        }
                    }
                }
                if output.expression.is_empty() {
                    self.mark(Place::Output(i), span.clone());
                    self.problem(
                        Place::Output(i),
                        "bad-output",
                        format!("output `{}` needs `value = \"...\"`", output.name),
                    );
                    return None;
                }
            }
            _ => {
                self.mark(Place::Output(i), span.clone());
                self.problem(
                    Place::Output(i),
                    "bad-output",
                    format!("output `{}` must be an expression string", output.name),
                );
                return None;
            }
        }
        Some(output)
    }

    fn scenario(&mut self, name: String, s: ScenarioFile, i: usize) -> Scenario {
        let mut inputs = Vec::new();
        for (input, f) in s.inputs {
            let span = span_of(&f);
            self.mark(Place::Scenario(i, format!("inputs.{input}")), span.clone());
            match self.input_function(f.into_inner()) {
                Ok(function) => {
                    if let InputFunction::Expression(text) = &function {
                        let at = self.string_inside(&span, text);
                        self.source
                            .insert(Place::Scenario(i, format!("inputs.{input}.expr")), at);
                    }
                    inputs.push((input, function));
                }
                Err(message) => self.problem(
                    Place::Scenario(i, format!("inputs.{input}")),
                    "bad-input-function",
                    format!("scenario `{name}`, input `{input}`: {message}"),
                ),
            }
        }
        let mut initial = Vec::new();
        for (var, v) in s.initial {
            self.mark(Place::Scenario(i, format!("initial.{var}")), span_of(&v));
            initial.push((var, v.into_inner()));
        }
        let mut modes = Vec::new();
        for (element, m) in s.modes {
            self.mark(Place::Scenario(i, format!("modes.{element}")), span_of(&m));
            modes.push((element, m.into_inner()));
        }
        self.mark(Place::Scenario(i, "stop".to_owned()), span_of(&s.stop));
        let stop = s.stop.into_inner();
        if let Some(when) = &stop.when {
            self.mark(Place::Scenario(i, "stop.when".to_owned()), span_of(when));
        }
        let defaults = Solver::default();
        let solver = match s.solver {
            Some(f) => Solver {
                method: f.method.unwrap_or(defaults.method),
                rtol: f.rtol.unwrap_or(defaults.rtol),
                atol: f.atol.unwrap_or(defaults.atol),
                max_steps: f.max_steps.unwrap_or(defaults.max_steps),
                output_step: f.output_step,
            },
            None => defaults,
        };
        Scenario {
            name,
            description: s.description,
            inputs,
            initial,
            modes,
            t_start: s.t_start,
            stop: Stop {
                t_end: stop.t_end,
                when: stop.when.map(Spanned::into_inner),
            },
            solver,
        }
    }
}

fn is_degrees(unit: &str) -> bool {
    matches!(unit, "deg" | "degree" | "degrees")
}

fn number(value: &Value) -> Option<f64> {
    match value {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl Reader<'_> {
    /// A scenario input's function: a table goes to [`Reader::table_input`], which may
    /// read a file.
    fn input_function(&mut self, value: Value) -> Result<InputFunction, String> {
        match value {
            Value::Table(mut table) if table.len() == 1 && table.contains_key("table") => {
                let body = table.remove("table").unwrap_or(Value::Boolean(false));
                self.table_input(body)
            }
            other => input_function(other),
        }
    }
}

fn input_function(value: Value) -> Result<InputFunction, String> {
    if let Some(x) = number(&value) {
        return Ok(InputFunction::Constant(x));
    }
    let Value::Table(table) = value else {
        return Err(
            "expected a number, or a table with one of `ramp`, `step`, `expr`, `table`".to_owned(),
        );
    };
    if table.len() != 1 {
        return Err("expected exactly one of `ramp`, `step`, `expr`, `table`".to_owned());
    }
    let (kind, body) = table.into_iter().next().expect("one entry");
    let field = |t: &Table, key: &str, default: Option<f64>| -> Result<f64, String> {
        match t.get(key) {
            Some(v) => number(v).ok_or_else(|| format!("`{kind}.{key}` must be a number")),
            None => default.ok_or_else(|| format!("`{kind}` needs `{key}`")),
        }
    };
    let known_keys = |t: &Table, keys: &[&str]| -> Result<(), String> {
        match t.keys().find(|k| !keys.contains(&k.as_str())) {
            Some(k) => Err(format!(
                "`{kind}` has an unknown key `{k}` (known: {})",
                keys.join(", ")
            )),
            None => Ok(()),
        }
    };
    match (kind.as_str(), body) {
        ("ramp", Value::Table(t)) => {
            known_keys(&t, &["from", "to", "start", "duration"])?;
            Ok(InputFunction::Ramp {
                from: field(&t, "from", None)?,
                to: field(&t, "to", None)?,
                start: field(&t, "start", Some(0.0))?,
                duration: field(&t, "duration", None)?,
            })
        }
        ("step", Value::Table(t)) => {
            known_keys(&t, &["before", "after", "at"])?;
            Ok(InputFunction::Step {
                before: field(&t, "before", None)?,
                after: field(&t, "after", None)?,
                at: field(&t, "at", None)?,
            })
        }
        ("expr", Value::String(text)) => Ok(InputFunction::Expression(text)),
        ("constant", v) => number(&v)
            .map(InputFunction::Constant)
            .ok_or_else(|| "`constant` must be a number".to_owned()),
        (other, _) => Err(format!(
            "`{other}` is not an input function (known: a number, constant, ramp, step, expr, table)"
        )),
    }
}
