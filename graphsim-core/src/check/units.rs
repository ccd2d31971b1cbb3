//! Units: every expression given a dimension and checked against what its equation needs.
//!
//! A parameter or input has the dimension of its declared unit; an edge variable that of
//! its domain's variable; time is in seconds; a coefficient and an output have the
//! dimension their expression works out to. Each edge's and transducer's value must have
//! the dimension its terminal equation gives it in its domains (an inertia's is
//! torque / angular acceleration, kg·m²), an output the dimension of its declared unit,
//! a scenario's input function that of its input. A sum adds like dimensions only, a
//! function (`sin`, `exp`, ...) takes a pure number. A number written in an expression
//! takes the dimension its place needs where it is added (`omega - 80`) and, in a
//! scenario's input function, also where it multiplies (`200 + 62*t`); in the model's
//! equations it is a pure number where it multiplies (`0.5*rho`), except that a number scaling a function's
//! argument carries the unit that makes it a pure number (`sin(6.28*t)`). Names without a declared unit have no
//! dimension to check and constrain nothing.
//!
//! Every finding is a warning (`unknown-unit`, `unit-mismatch`); [`strict_units`] makes
//! them errors.

use super::Checker;
use crate::diagnostic::{Diagnostic, EdgeField, Place, Severity, TransducerField, abbreviated};
use crate::domain::{Domain, VariableKind};
use crate::expr::{self, Form, Node};
use crate::graph::edge_variable_name;
use crate::model::{CoefficientValue, EdgeKind, InputFunction, Law, Quantity, TransducerKind};
use crate::units::{Dimension, parse_unit};
use std::collections::HashMap;

/// The codes of the unit diagnostics.
pub const UNIT_CODES: [&str; 2] = ["unknown-unit", "unit-mismatch"];

/// Makes every unit diagnostic an error (`--strict-units`).
pub fn strict_units(diagnostics: &mut [Diagnostic]) {
    for d in diagnostics {
        if UNIT_CODES.contains(&d.code) {
            d.severity = Severity::Error;
        }
    }
}

/// What an expression's dimension is known to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    Known(Dimension),
    /// A number written in the expression (or a combination of them only).
    Literal,
    /// Depends on a name with no declared unit, or on a part already found wrong.
    Unknown,
}

impl Ty {
    fn dimension(self) -> Option<Dimension> {
        match self {
            Ty::Known(d) => Some(d),
            Ty::Literal | Ty::Unknown => None,
        }
    }

    /// The dimension where it multiplies: a literal is a pure number there.
    fn factor(self) -> Option<Dimension> {
        match self {
            Ty::Known(d) => Some(d),
            Ty::Literal => Some(Dimension::NONE),
            Ty::Unknown => None,
        }
    }
}

/// A problem inside one expression, at a byte offset of its text.
struct Finding {
    offset: usize,
    message: String,
}

/// The dimension of every name an expression may use, and where it was declared.
struct Names {
    dimension: HashMap<String, (Ty, String)>,
    /// Whether a number that multiplies carries a unit of its own: so in a scenario's
    /// input function, `200 + 62*t`, whose numbers are in the input's unit per second.
    numbers_carry_units: bool,
}

impl Names {
    fn infer(&self, node: &Node, found: &mut Vec<Finding>) -> Ty {
        match &node.form {
            Form::Number => Ty::Literal,
            Form::Name(name) => self.dimension.get(name).map_or(Ty::Unknown, |(ty, _)| *ty),
            Form::Negate(inner) => self.infer(inner, found),
            Form::Sum(terms) => self.sum(terms, found),
            Form::Product(factors) => {
                let mut out = None;
                for (divide, factor) in factors {
                    let ty = self.infer(factor, found);
                    let Some(so_far) = out else {
                        out = Some(match ty {
                            Ty::Known(d) if *divide => Ty::Known(Dimension::NONE.over(d)),
                            other => other,
                        });
                        continue;
                    };
                    out = Some(match (so_far, ty) {
                        (Ty::Literal, Ty::Literal) => Ty::Literal,
                        (Ty::Literal, _) | (_, Ty::Literal) if self.numbers_carry_units => {
                            Ty::Unknown
                        }
                        _ => match (so_far.factor(), ty.factor()) {
                            (Some(a), Some(b)) if *divide => Ty::Known(a.over(b)),
                            (Some(a), Some(b)) => Ty::Known(a.times(b)),
                            _ => Ty::Unknown,
                        },
                    });
                }
                out.unwrap_or(Ty::Literal)
            }
            Form::Power(base, exponent) => self.power(base, exponent, found),
            Form::Call(function, argument) => self.call(function, argument, found),
        }
    }

    fn sum(&self, terms: &[(bool, Node)], found: &mut Vec<Finding>) -> Ty {
        let mut out = Ty::Literal;
        for (_, term) in terms {
            let ty = self.infer(term, found);
            out = match (out, ty) {
                (Ty::Unknown, _) | (_, Ty::Unknown) => Ty::Unknown,
                (Ty::Literal, other) | (other, Ty::Literal) => other,
                (Ty::Known(a), Ty::Known(b)) if a == b => out,
                (Ty::Known(a), Ty::Known(b)) => {
                    found.push(Finding {
                        offset: term.offset,
                        message: format!("a sum of {a} and {b}: only like dimensions add"),
                    });
                    Ty::Unknown
                }
            };
        }
        out
    }

    fn power(&self, base: &Node, exponent: &Node, found: &mut Vec<Finding>) -> Ty {
        let base_ty = self.infer(base, found);
        let exponent_ty = self.infer(exponent, found);
        if let Some(d) = exponent_ty.dimension().filter(|d| !d.is_none()) {
            found.push(Finding {
                offset: exponent.offset,
                message: format!("an exponent must be a pure number; this one is in {d}"),
            });
            return Ty::Unknown;
        }
        let Ty::Known(d) = base_ty else {
            return base_ty;
        };
        if d.is_none() {
            return base_ty;
        }
        match exponent.constant {
            Some(e) => d.power(e).map_or_else(
                || {
                    found.push(Finding {
                        offset: exponent.offset,
                        message: format!("{d} to the power {e} is no dimension"),
                    });
                    Ty::Unknown
                },
                Ty::Known,
            ),
            None => {
                found.push(Finding {
                    offset: exponent.offset,
                    message: format!(
                        "a quantity in {d} raised to a power that is not a constant has no dimension"
                    ),
                });
                Ty::Unknown
            }
        }
    }

    fn call(&self, function: &str, argument: &Node, found: &mut Vec<Finding>) -> Ty {
        let ty = self.infer(argument, found);
        match function {
            "abs" => ty,
            "sqrt" => match ty {
                Ty::Known(d) => d.power(0.5).map_or(Ty::Unknown, Ty::Known),
                other => other,
            },
            "sign" => Ty::Known(Dimension::NONE),
            _ => {
                // `sin(6.28*t)`: a number scaling the argument carries its unit (1/s).
                let scaled = matches!(&argument.form, Form::Product(factors) if factors.iter().any(|(_, f)| f.constant.is_some()));
                if let Some(d) = ty.dimension().filter(|d| !d.is_none() && !scaled) {
                    found.push(Finding {
                        offset: argument.offset,
                        message: format!("`{function}` takes a pure number; this is in {d}"),
                    });
                }
                Ty::Known(Dimension::NONE)
            }
        }
    }
}

/// What an entry's value must be in, and why.
struct Expected {
    dimension: Dimension,
    because: String,
}

impl Checker<'_> {
    /// The dimensions of every expression, checked (after [`Checker::expressions`]: an
    /// expression that does not parse was reported there and is left out here).
    pub(super) fn units(&mut self, kinds: &[Option<EdgeKind>]) {
        let domains = self.domain_dimensions();
        let mut names = self.declared_dimensions(&domains, kinds);
        self.coefficient_dimensions(&mut names);
        self.edge_units(&names, &domains, kinds);
        self.transducer_units(&names, &domains);
        self.output_units(&mut names);
        self.scenario_units(&mut names);
        for (i, s) in self.model.switches.iter().enumerate() {
            self.infer_at(&names, &s.condition, Place::Switch(i));
        }
    }

    /// Each domain's through and across dimension, from its unit strings.
    fn domain_dimensions(&mut self) -> HashMap<String, [Option<Dimension>; 2]> {
        let mut out = HashMap::new();
        let registry: Vec<Domain> = self.domains.iter().cloned().collect();
        for domain in registry {
            let place = self
                .model
                .domains
                .iter()
                .position(|d| d.name == domain.name)
                .map(Place::Domain);
            let dims = VariableKind::ALL.map(|kind| {
                let variable = domain.variable(kind);
                let what = format!(
                    "domain `{}`'s {} ({})",
                    domain.name,
                    kind.as_str(),
                    variable.name
                );
                self.unit(&variable.unit, &what, place.clone())
            });
            out.insert(domain.name.clone(), dims);
        }
        out
    }

    /// A declared unit's dimension; an unknown unit is reported at `place`.
    fn unit(&mut self, text: &str, what: &str, place: Option<Place>) -> Option<Dimension> {
        if text.trim().is_empty() {
            return None;
        }
        match parse_unit(text) {
            Ok(d) => Some(d),
            Err(e) => {
                let mut d = Diagnostic::warning(
                    "unknown-unit",
                    format!("{what} has the unit `{text}`: {}", e.message),
                )
                .help("write units as products and quotients of known symbols, e.g. `N*m*s/rad`, `kg/m^3`, `m^3/s`");
                if let Some(place) = place {
                    d = d.at(place);
                }
                self.push(d);
                None
            }
        }
    }

    fn declared_dimensions(
        &mut self,
        domains: &HashMap<String, [Option<Dimension>; 2]>,
        kinds: &[Option<EdgeKind>],
    ) -> Names {
        let model = self.model;
        let mut dimension = HashMap::new();
        let known = |d: Option<Dimension>| d.map_or(Ty::Unknown, Ty::Known);
        dimension.insert(
            expr::TIME.to_owned(),
            (Ty::Known(Dimension::TIME), "time, in s".to_owned()),
        );
        for (i, p) in model.parameters.iter().enumerate() {
            let what = format!("parameter `{}`", p.name);
            let d = self.unit(&p.unit, &what, Some(Place::Parameter(i)));
            dimension.insert(
                p.name.clone(),
                (known(d), format!("{what} is in `{}`", p.unit)),
            );
        }
        for (i, input) in model.inputs.iter().enumerate() {
            let what = format!("input `{}`", input.name);
            let d = self.unit(&input.unit, &what, Some(Place::Input(i)));
            dimension.insert(
                input.name.clone(),
                (known(d), format!("{what} is in `{}`", input.unit)),
            );
        }
        for (e, edge) in model.edges.iter().enumerate() {
            let Some(domain) = self.edge_domain(e).filter(|_| kinds[e].is_some()) else {
                continue;
            };
            for kind in VariableKind::ALL {
                let d = domains
                    .get(&domain.name)
                    .and_then(|dims| quantity_dimension(dims, Quantity::of(kind)));
                let name = edge_variable_name(domain, &edge.id, kind);
                let origin = format!("`{name}` is in `{}`", domain.variable(kind).unit);
                dimension.insert(name, (known(d), origin));
            }
        }
        for v in &model.variables {
            let Some(&e) = self.edge_index.get(v.edge.as_str()) else {
                continue;
            };
            let Some(domain) = self.edge_domain(e) else {
                continue;
            };
            let d = domains
                .get(&domain.name)
                .and_then(|dims| quantity_dimension(dims, Quantity::of(v.variable)));
            let origin = format!("`{}` is in `{}`", v.name, domain.variable(v.variable).unit);
            dimension.insert(v.name.clone(), (known(d), origin));
        }
        Names {
            dimension,
            numbers_carry_units: false,
        }
    }

    fn edge_domain(&self, e: usize) -> Option<&Domain> {
        let node = self.node_index.get(self.model.edges[e].from.as_str())?;
        self.domains.get(&self.model.nodes[*node].domain)
    }

    /// Each coefficient's dimension, in an order where every coefficient comes after
    /// those it uses; a mode-dependent one must come out the same in every mode.
    fn coefficient_dimensions(&mut self, names: &mut Names) {
        let model = self.model;
        let index: HashMap<&str, usize> = model
            .coefficients
            .iter()
            .enumerate()
            .map(|(i, c)| (c.name.as_str(), i))
            .collect();
        let uses: Vec<Vec<usize>> = model
            .coefficients
            .iter()
            .map(|c| {
                c.value
                    .expressions()
                    .into_iter()
                    .filter_map(|(_, text)| expr::names(text, &self.limits).ok())
                    .flatten()
                    .filter_map(|n| index.get(n.name.as_str()).copied())
                    .collect()
            })
            .collect();
        for i in dependency_order(&uses) {
            let c = &model.coefficients[i];
            let mut ty = None;
            for (mode, text) in c.value.expressions() {
                let place = Place::Coefficient(i, mode.map(str::to_owned));
                let found = self.infer_at(names, text, place.clone());
                match (ty, found) {
                    (None, _) => ty = Some(found),
                    (Some(Ty::Known(a)), Ty::Known(b)) if a != b => {
                        self.push(
                            Diagnostic::warning(
                                "unit-mismatch",
                                format!(
                                    "coefficient `{}` is in {a} in one mode and in {b} in mode `{}`",
                                    c.name,
                                    mode.unwrap_or_default()
                                ),
                            )
                            .at(place),
                        );
                        ty = Some(Ty::Unknown);
                    }
                    _ => {}
                }
            }
            let origin = match &c.value {
                CoefficientValue::Fixed(text) => {
                    format!("coefficient `{}` = {}", c.name, abbreviated(text))
                }
                CoefficientValue::PerMode { .. } => format!("coefficient `{}` (per mode)", c.name),
            };
            names
                .dimension
                .insert(c.name.clone(), (ty.unwrap_or(Ty::Unknown), origin));
        }
    }

    /// The dimension of `text`, with what is wrong inside it reported at `place`.
    fn infer_at(&mut self, names: &Names, text: &str, place: Place) -> Ty {
        let Ok(parsed) = expr::parse(text, &self.limits) else {
            return Ty::Unknown;
        };
        let mut found = Vec::new();
        let ty = names.infer(&parsed.tree, &mut found);
        for f in found {
            self.push(
                Diagnostic::warning(
                    "unit-mismatch",
                    format!("`{}`: {}", abbreviated(text), f.message),
                )
                .at(place.clone())
                .at_offset(f.offset),
            );
        }
        ty
    }

    /// Checks that `text`, the value of `what`, has the dimension `expected` asks for.
    fn expect(
        &mut self,
        names: &Names,
        what: &str,
        text: &str,
        place: Place,
        expected: &Expected,
        edges: &[&str],
    ) {
        let ty = self.infer_at(names, text, place.clone());
        let Ty::Known(found) = ty else {
            return;
        };
        if found == expected.dimension {
            return;
        }
        let origins: Vec<&str> = expr::names(text, &self.limits)
            .unwrap_or_default()
            .iter()
            .filter_map(|n| names.dimension.get(&n.name).map(|(_, o)| o.as_str()))
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut d = Diagnostic::warning(
            "unit-mismatch",
            format!(
                "{what} `{}` is in {found}, but {} needs {}",
                abbreviated(text),
                expected.because,
                expected.dimension
            ),
        )
        .edges(edges.iter().copied())
        .at(place);
        if !origins.is_empty() {
            d = d.help(format!(
                "{}; a number written alone takes the unit its place needs",
                origins.join(", ")
            ));
        }
        self.push(d);
    }

    fn edge_units(
        &mut self,
        names: &Names,
        domains: &HashMap<String, [Option<Dimension>; 2]>,
        kinds: &[Option<EdgeKind>],
    ) {
        let model = self.model;
        for (e, edge) in model.edges.iter().enumerate() {
            let (Some(kind), Some(text)) = (kinds[e], edge.value.as_deref()) else {
                continue;
            };
            let Some(domain) = self.edge_domain(e) else {
                continue;
            };
            let Some(dims) = domains.get(&domain.name).copied() else {
                continue;
            };
            let of = |q: Quantity| quantity_dimension(&dims, q);
            let law = kind.law(edge.gives);
            let dimension = match law {
                Law::Scaled { left, right } => of(left).zip(of(right)).map(|(l, r)| l.over(r)),
                Law::Given(v) => of(Quantity::of(v)),
                // A two-mode element's value is the tolerance on its reaction.
                Law::PerMode => of(Quantity::of(VariableKind::Through)),
                Law::Zero(_) | Law::Transducer => None,
            };
            let Some(dimension) = dimension else {
                continue;
            };
            let law_text = match law {
                Law::PerMode => "its value bounds the through variable".to_owned(),
                other => other.describe(),
            };
            let expected = Expected {
                dimension,
                because: format!(
                    "an edge of type `{}` in the {} domain ({law_text}, through in {}, across in {})",
                    edge.type_name, domain.name, domain.through.unit, domain.across.unit
                ),
            };
            let what = format!("edge {}'s value", edge.id);
            self.expect(
                names,
                &what,
                text,
                Place::Edge(e, EdgeField::Value),
                &expected,
                &[edge.id.as_str()],
            );
        }
    }

    fn transducer_units(
        &mut self,
        names: &Names,
        domains: &HashMap<String, [Option<Dimension>; 2]>,
    ) {
        let model = self.model;
        for (i, t) in model.transducers.iter().enumerate() {
            let Some(kind) = TransducerKind::named(&t.type_name) else {
                continue;
            };
            let ports: Option<Vec<&Domain>> = t
                .edges
                .iter()
                .map(|id| {
                    self.edge_index
                        .get(id.as_str())
                        .and_then(|&e| self.edge_domain(e))
                })
                .collect();
            let Some(ports) = ports.filter(|p| p.len() == 2) else {
                continue;
            };
            let of = |(port, q): (crate::model::Port, Quantity)| {
                quantity_dimension(domains.get(&ports[port.index()].name)?, q)
            };
            let needs: Vec<Option<Dimension>> = kind
                .laws()
                .iter()
                .map(|law| of(law.left).zip(of(law.right)).map(|(l, r)| l.over(r)))
                .collect();
            let [Some(first), Some(second)] = [needs[0], needs[1]] else {
                continue;
            };
            let place = Place::Transducer(i, TransducerField::Value);
            let between = format!("{} → {}", ports[0].name, ports[1].name);
            if first != second {
                self.push(
                    Diagnostic::warning(
                        "unit-mismatch",
                        format!(
                            "transducer `{}` ({}, {between}): its two equations {} need a value in {first} and in {second}: the ports' domains do not carry power in the same unit",
                            t.id,
                            t.type_name,
                            kind.terminal_equations()
                        ),
                    )
                    .at(Place::Transducer(i, TransducerField::Domains)),
                );
                continue;
            }
            let expected = Expected {
                dimension: first,
                because: format!(
                    "a transducer of type `{}` from {between} ({})",
                    t.type_name,
                    kind.terminal_equations()
                ),
            };
            let what = format!("transducer `{}`'s value", t.id);
            let edges: Vec<&str> = t.edges.iter().map(String::as_str).collect();
            self.expect(names, &what, &t.value, place, &expected, &edges);
        }
    }

    fn output_units(&mut self, names: &mut Names) {
        let model = self.model;
        for (i, o) in model.outputs.iter().enumerate() {
            let what = format!("output `{}`", o.name);
            let declared = self.unit(&o.unit, &what, Some(Place::Output(i)));
            let ty = match declared {
                Some(dimension) => {
                    let expected = Expected {
                        dimension,
                        because: format!("its declared unit `{}`", o.unit),
                    };
                    self.expect(
                        names,
                        &what,
                        &o.expression,
                        Place::Output(i),
                        &expected,
                        &[],
                    );
                    Ty::Known(dimension)
                }
                None => self.infer_at(names, &o.expression, Place::Output(i)),
            };
            names
                .dimension
                .insert(o.name.clone(), (ty, format!("{what} is in `{}`", o.unit)));
        }
    }

    fn scenario_units(&mut self, names: &mut Names) {
        let model = self.model;
        for (i, s) in model.scenarios.iter().enumerate() {
            for (input, function) in &s.inputs {
                let InputFunction::Expression(text) = function else {
                    continue;
                };
                let Some(x) = model.inputs.iter().find(|x| &x.name == input) else {
                    continue;
                };
                let Ok(dimension) = parse_unit(&x.unit) else {
                    continue;
                };
                let expected = Expected {
                    dimension,
                    because: format!("input `{input}`, declared in `{}`,", x.unit),
                };
                let what = format!("scenario `{}` input `{input}`", s.name);
                let place = Place::Scenario(i, format!("inputs.{input}.expr"));
                names.numbers_carry_units = true;
                self.expect(names, &what, text, place, &expected, &[]);
                names.numbers_carry_units = false;
            }
            if let Some(when) = &s.stop.when {
                self.stop_units(names, i, when);
            }
        }
    }

    /// The two sides of a stop condition must be in one dimension.
    fn stop_units(&mut self, names: &Names, scenario: usize, when: &str) {
        let Ok((comparison, _)) = expr::comparison(when, &self.limits) else {
            return;
        };
        let place = Place::Scenario(scenario, "stop.when".to_owned());
        let left = self.infer_at(names, comparison.lhs, place.clone());
        let right = self.infer_at(names, comparison.rhs, place.clone());
        if let (Ty::Known(a), Ty::Known(b)) = (left, right)
            && a != b
        {
            self.push(
                Diagnostic::warning(
                    "unit-mismatch",
                    format!(
                        "scenario `{}` stop condition `{}` compares {a} with {b}",
                        self.model.scenarios[scenario].name,
                        abbreviated(when)
                    ),
                )
                .at(place),
            );
        }
    }
}

/// The dimension of a quantity of a domain whose [through, across] dimensions are `dims`
/// (in [`VariableKind::ALL`]'s order): the variable's, per second for its rate.
fn quantity_dimension(dims: &[Option<Dimension>; 2], q: Quantity) -> Option<Dimension> {
    let k = VariableKind::ALL.iter().position(|&k| k == q.variable)?;
    let d = dims[k]?;
    Some(if q.rate { d.over(Dimension::TIME) } else { d })
}

/// The coefficients in an order where each follows those it uses (Kahn's algorithm); a
/// coefficient on a cycle (reported elsewhere) comes last.
fn dependency_order(uses: &[Vec<usize>]) -> Vec<usize> {
    let n = uses.len();
    let mut waiting: Vec<usize> = uses.iter().map(Vec::len).collect();
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, used) in uses.iter().enumerate() {
        for &u in used {
            users[u].push(i);
        }
    }
    let mut order: Vec<usize> = (0..n).filter(|&i| waiting[i] == 0).collect();
    let mut next = 0;
    while next < order.len() {
        let done = order[next];
        next += 1;
        for &user in &users[done] {
            waiting[user] -= 1;
            if waiting[user] == 0 {
                order.push(user);
            }
        }
    }
    let placed: std::collections::HashSet<usize> = order.iter().copied().collect();
    order.extend((0..n).filter(|i| !placed.contains(i)));
    order
}
