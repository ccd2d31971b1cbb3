//! Numeric faults the model's parameters make certain, found before any mode is derived:
//! a division by a parameter-only expression that is zero, the logarithm or square root
//! of a parameter-only expression out of their domain, an expression of the parameters
//! alone that is not finite. Each is reported at the edge, transducer, coefficient,
//! switch or output that wrote it, with the expression.

use super::Deriver;
use super::symbols::{children, error, internal_token, oversized};
use crate::print::Style;
use crate::tape;
use graphsim_core::CoefficientValue;
use graphsim_core::diagnostic::abbreviated;
use graphsim_core::diagnostic::{Diagnostic, EdgeField, Place, TransducerField};
use graphsim_core::expr::{self, TokenClass};
use std::collections::HashMap;
use symbolica::atom::{Atom, AtomView, Symbol};

impl Deriver<'_> {
    /// Every user expression checked for the faults above.
    pub(super) fn numeric_faults(&self) -> Vec<Diagnostic> {
        let model = self.graph.model();
        let values: HashMap<Symbol, f64> = self
            .symbols
            .parameters
            .iter()
            .zip(&model.parameters)
            .map(|(&s, p)| (s, p.value))
            .collect();
        let mut found = Vec::new();
        // A verdict depends on the text alone: a 10,000-stage ladder's 20,000 values are
        // three texts, read once each.
        let mut verdicts: HashMap<String, Option<String>> = HashMap::new();
        let mut check = |what: String, source: &str, place: Place, edges: Vec<String>| {
            let verdict = verdicts
                .entry(source.to_owned())
                .or_insert_with(|| self.fault_in(source, &values));
            if let Some(problem) = verdict.clone() {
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
    fn fault_in(&self, source: &str, values: &HashMap<Symbol, f64>) -> Option<String> {
        let text = expr::rewrite(source, &self.options.limits, |class, token| match class {
            TokenClass::Number | TokenClass::Function => internal_token(class, token),
            TokenClass::Name => match self.names.get(token) {
                Some(internal) if internal.starts_with("gs_p") => internal.clone(),
                _ => format!("gs_n_{token}"),
            },
        })
        .ok()?;
        let atom = self.parse(&text).ok()?;
        match self.judge(atom.as_view(), values) {
            Err(Fault { part, problem }) if part.as_view() == atom.as_view() => Some(problem),
            Err(Fault { part, problem }) => Some(format!(
                "has `{}`, which {problem}",
                self.show(part.as_view())
            )),
            Ok(value) => value
                .filter(|v| !v.is_finite())
                .map(|v| format!("is {v} with the model's parameters")),
        }
    }

    /// The value of `view` with the model's parameters where it depends on nothing
    /// else, or the first fault in it, innermost first. One pass from the leaves up, so
    /// that a large expression costs its size, not its size squared.
    fn judge(
        &self,
        view: AtomView<'_>,
        values: &HashMap<Symbol, f64>,
    ) -> Result<Option<f64>, Fault> {
        let fault = |part: AtomView<'_>, problem: String| Fault {
            part: part.to_owned(),
            problem,
        };
        let parts = children(view)
            .into_iter()
            .map(|child| {
                let value = self.judge(child, values)?;
                match value {
                    Some(v) if !v.is_finite() => {
                        Err(fault(child, format!("is {v} with the model's parameters")))
                    }
                    _ => Ok(value),
                }
            })
            .collect::<Result<Vec<Option<f64>>, Fault>>()?;
        let all: Option<Vec<f64>> = parts.iter().copied().collect();
        Ok(match view {
            AtomView::Num(_) => number(view),
            AtomView::Var(v) => values.get(&v.get_symbol()).copied(),
            AtomView::Add(_) => all.map(|a| a.iter().sum()),
            AtomView::Mul(_) => all.map(|a| a.iter().product()),
            AtomView::Pow(p) => {
                let (base_view, exponent_view) = p.get_base_exp();
                let shown = exponent_view.to_owned().to_string();
                let (base, exponent) = (parts[0], parts[1]);
                if oversized(base_view, &shown) {
                    return Err(fault(
                        view,
                        format!(
                            "raises `{}` to the power {shown} once its factors are gathered, more than {}, the most graphsim takes",
                            self.show(base_view),
                            expr::MAX_POWER
                        ),
                    ));
                }
                if shown.starts_with('-') && base == Some(0.0) {
                    return Err(fault(
                        view,
                        format!(
                            "divides by `{}`, which is 0 with the model's parameters",
                            self.show(base_view)
                        ),
                    ));
                }
                // A fractional power (sqrt is x^(1/2)) of a negative number is not real.
                if shown.contains('/') && base.is_some_and(|v| v < 0.0) {
                    return Err(fault(
                        view,
                        format!(
                            "takes a fractional power ({shown}) of `{}`, which is {} with the model's parameters",
                            self.show(base_view),
                            base.unwrap_or(f64::NAN)
                        ),
                    ));
                }
                base.zip(exponent).map(|(b, e)| b.powf(e))
            }
            AtomView::Fun(f) => {
                let name = self.printer.name(f.get_symbol(), Style::Plain);
                let argument = parts.first().copied().flatten();
                let outside = match name.as_str() {
                    "log" => argument.is_some_and(|v| v <= 0.0),
                    "sqrt" => argument.is_some_and(|v| v < 0.0),
                    _ => false,
                };
                if outside {
                    return Err(fault(
                        view,
                        format!(
                            "takes the {name} of `{}`, which is {} with the model's parameters",
                            f.iter().next().map(|a| self.show(a)).unwrap_or_default(),
                            argument.unwrap_or(f64::NAN)
                        ),
                    ));
                }
                let function = tape::function(f.get_symbol().get_stripped_name()).ok();
                argument
                    .zip(function)
                    .map(|(x, function)| function.apply(x))
            }
        })
    }

    fn show(&self, view: AtomView<'_>) -> String {
        self.printer.print(&view.to_owned(), Style::Plain)
    }
}

/// A fault and the part of the expression where it is.
struct Fault {
    part: Atom,
    problem: String,
}

/// A number's value (symbolica keeps them exact: integers and fractions).
fn number(view: AtomView<'_>) -> Option<f64> {
    let text = view.to_owned().to_string();
    match text.split_once('/') {
        Some((n, d)) => Some(n.parse::<f64>().ok()? / d.parse::<f64>().ok()?),
        None => text.parse().ok(),
    }
}
