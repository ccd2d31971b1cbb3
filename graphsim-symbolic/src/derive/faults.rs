//! Numeric faults the model's parameters make certain, found before any mode is derived:
//! a division by a parameter-only expression that is zero, the logarithm or square root
//! of a parameter-only expression out of their domain, an expression of the parameters
//! alone that is not finite. Each is reported at the edge, transducer, coefficient,
//! switch or output that wrote it, with the expression.

use super::Deriver;
use super::symbols::{error, internal_token, var};
use crate::print::Style;
use crate::tape;
use graphsim_core::CoefficientValue;
use graphsim_core::diagnostic::abbreviated;
use graphsim_core::diagnostic::{Diagnostic, EdgeField, Place, TransducerField};
use graphsim_core::expr::{self, TokenClass};
use std::collections::HashSet;
use symbolica::atom::{Atom, AtomCore, AtomView, Symbol};

impl Deriver<'_> {
    /// Every user expression checked for the faults above.
    pub(super) fn numeric_faults(&self) -> Vec<Diagnostic> {
        let model = self.graph.model();
        let mut found = Vec::new();
        let mut check = |what: String, source: &str, place: Place, edges: Vec<String>| {
            if let Some(problem) = self.fault_in(source) {
                found.push(
                    error(
                        "numeric-fault",
                        format!("{what}: `{}` {problem}", abbreviated(source)),
                    )
                    .edges(edges)
                    .at(place)
                    .help(
                        "change the parameters (or the expression) so that it is defined for them",
                    ),
                );
            }
        };
        for (e, edge) in model.edges.iter().enumerate() {
            if let Some(value) = &edge.value {
                check(
                    format!("edge {} value", edge.id),
                    value,
                    Place::Edge(e, EdgeField::Value),
                    vec![edge.id.clone()],
                );
            }
        }
        for (i, t) in model.transducers.iter().enumerate() {
            check(
                format!("transducer `{}` value", t.id),
                &t.value,
                Place::Transducer(i, TransducerField::Value),
                t.edges.clone(),
            );
        }
        for (i, c) in model.coefficients.iter().enumerate() {
            let expressions: Vec<(Option<&str>, &str)> = match &c.value {
                CoefficientValue::Fixed(text) => vec![(None, text.as_str())],
                CoefficientValue::PerMode { values, .. } => values
                    .iter()
                    .map(|(m, text)| (Some(m.as_str()), text.as_str()))
                    .collect(),
            };
            for (mode, text) in expressions {
                let place = Place::Coefficient(i, mode.map(str::to_owned));
                check(format!("coefficient `{}`", c.name), text, place, Vec::new());
            }
        }
        for (i, s) in model.switches.iter().enumerate() {
            check(
                format!("switch `{}` condition", s.name),
                &s.condition,
                Place::Switch(i),
                Vec::new(),
            );
        }
        for (i, o) in model.outputs.iter().enumerate() {
            check(
                format!("output `{}`", o.name),
                &o.expression,
                Place::Output(i),
                Vec::new(),
            );
        }
        found
    }

    /// What is wrong with an expression for the model's parameters, if anything. Names
    /// other than parameters stand for themselves: what depends on them is not judged.
    fn fault_in(&self, source: &str) -> Option<String> {
        let parameters: HashSet<Symbol> = self.symbols.parameters.iter().copied().collect();
        let text = expr::rewrite(source, |class, token| match class {
            TokenClass::Number | TokenClass::Function => internal_token(class, token),
            TokenClass::Name => match self.names.get(token) {
                Some(internal) if internal.starts_with("gs_p") => internal.clone(),
                _ => format!("gs_n_{token}"),
            },
        })
        .ok()?;
        let atom = self.parse(&text).ok()?;
        self.fault_at(atom.as_view(), &parameters)
    }

    /// A fault in `view` or below it.
    fn fault_at(&self, view: AtomView<'_>, parameters: &HashSet<Symbol>) -> Option<String> {
        let fixed = |v: AtomView<'_>| {
            v.to_owned()
                .get_all_symbols(false)
                .iter()
                .all(|s| parameters.contains(s))
        };
        match view {
            AtomView::Pow(p) => {
                let (base, exponent) = p.get_base_exp();
                let exponent = exponent.to_owned().to_string();
                let base_value = fixed(base).then(|| self.value_of(base)).flatten();
                if exponent.starts_with('-') && base_value == Some(0.0) {
                    return Some(format!(
                        "divides by `{}`, which is 0 with the model's parameters",
                        self.show(base)
                    ));
                }
                // A fractional power (sqrt is x^(1/2)) of a negative number is not real.
                if exponent.contains('/') && base_value.is_some_and(|v| v < 0.0) {
                    return Some(format!(
                        "takes a fractional power ({exponent}) of `{}`, which is {} with the model's parameters",
                        self.show(base),
                        base_value.unwrap_or(f64::NAN)
                    ));
                }
            }
            AtomView::Fun(f) => {
                let name = self.printer.name(f.get_symbol(), Style::Plain);
                let argument = f.iter().next()?;
                let value = fixed(argument).then(|| self.value_of(argument)).flatten();
                let outside = match name.as_str() {
                    "log" => value.is_some_and(|v| v <= 0.0),
                    "sqrt" => value.is_some_and(|v| v < 0.0),
                    _ => false,
                };
                if outside {
                    return Some(format!(
                        "takes the {name} of `{}`, which is {} with the model's parameters",
                        self.show(argument),
                        value.unwrap_or(f64::NAN)
                    ));
                }
            }
            AtomView::Num(_) | AtomView::Var(_) | AtomView::Mul(_) | AtomView::Add(_) => {}
        }
        for child in children(view) {
            if let Some(problem) = self.fault_at(child, parameters) {
                return Some(problem);
            }
        }
        if fixed(view) && self.value_of(view).is_some_and(|v| !v.is_finite()) {
            return Some(format!(
                "is {} with the model's parameters",
                self.value_of(view).unwrap_or(f64::NAN)
            ));
        }
        None
    }

    /// A parameter-only expression's value with the model's parameters.
    fn value_of(&self, view: AtomView<'_>) -> Option<f64> {
        let params: Vec<Atom> = self.symbols.parameters.iter().map(|&p| var(p)).collect();
        let values: Vec<f64> = self
            .graph
            .model()
            .parameters
            .iter()
            .map(|p| p.value)
            .collect();
        let tape = tape::build(&[view.to_owned()], &params, &values).ok()?;
        tape.evaluate_alloc(&values).first().copied()
    }

    fn show(&self, view: AtomView<'_>) -> String {
        self.printer.print(&view.to_owned(), Style::Plain)
    }
}

fn children(view: AtomView<'_>) -> Vec<AtomView<'_>> {
    match view {
        AtomView::Pow(p) => {
            let (base, exponent) = p.get_base_exp();
            vec![base, exponent]
        }
        AtomView::Fun(f) => f.iter().collect(),
        AtomView::Mul(m) => m.iter().collect(),
        AtomView::Add(a) => a.iter().collect(),
        AtomView::Num(_) | AtomView::Var(_) => Vec::new(),
    }
}
