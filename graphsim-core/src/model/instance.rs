//! A model made an instance of a component: every name it declares moved under the
//! instance's prefix (`front_axle.r_w`, `stage[3].5`), and the parameters and inputs the
//! parent binds written, as the parent's expressions, where they were used.

use super::*;
use crate::Limits;
use crate::expr::{self, SyntaxError, TokenClass};
use std::collections::HashMap;

/// Parameters and inputs of a component that its parent gives an expression of its own
/// names for, by name.
pub type Bound = HashMap<String, String>;

impl Model {
    /// This model as the instance `prefix` of a parent: each name it declares prefixed,
    /// its expressions rewritten to the prefixed names, and each name `bound` gives an
    /// expression for written as that expression (in parentheses) and no longer declared.
    /// Its scenarios, characteristic and figures stay behind: they describe it alone. The
    /// error is an expression that does not read within `limits`.
    pub fn instance(
        &self,
        prefix: &str,
        bound: &Bound,
        limits: &Limits,
    ) -> Result<Model, SyntaxError> {
        let renamer = Renamer {
            prefix,
            bound,
            limits,
        };
        let named = |name: &str| renamer.name(name);
        let unbound = |name: &String| !bound.contains_key(name);
        Ok(Model {
            name: self.name.clone(),
            description: self.description.clone(),
            domains: self.domains.clone(),
            parameters: (self.parameters.iter())
                .filter(|p| unbound(&p.name))
                .map(|p| Parameter {
                    name: named(&p.name),
                    ..p.clone()
                })
                .collect(),
            inputs: (self.inputs.iter())
                .filter(|u| unbound(&u.name))
                .map(|u| Input {
                    name: named(&u.name),
                    ..u.clone()
                })
                .collect(),
            nodes: (self.nodes.iter())
                .map(|n| Node {
                    name: named(&n.name),
                    ..n.clone()
                })
                .collect(),
            edges: self
                .edges
                .iter()
                .map(|e| renamer.edge(e))
                .collect::<Result<_, _>>()?,
            transducers: (self.transducers.iter())
                .map(|t| renamer.transducer(t))
                .collect::<Result<_, _>>()?,
            switches: (self.switches.iter())
                .map(|s| {
                    Ok(Switch {
                        name: named(&s.name),
                        condition: renamer.text(&s.condition)?,
                        ..s.clone()
                    })
                })
                .collect::<Result<_, SyntaxError>>()?,
            coefficients: (self.coefficients.iter())
                .map(|c| renamer.coefficient(c))
                .collect::<Result<_, _>>()?,
            variables: (self.variables.iter())
                .map(|v| NamedVariable {
                    name: named(&v.name),
                    edge: named(&v.edge),
                    ..v.clone()
                })
                .collect(),
            outputs: (self.outputs.iter())
                .map(|o| {
                    Ok(Output {
                        name: named(&o.name),
                        expression: renamer.text(&o.expression)?,
                        ..o.clone()
                    })
                })
                .collect::<Result<_, SyntaxError>>()?,
            tree: (self.tree.as_ref()).map(|ids| ids.iter().map(|id| named(id)).collect()),
            tree_preference: self.tree_preference.iter().map(|id| named(id)).collect(),
            scenarios: Vec::new(),
            characteristic: None,
            figures: Vec::new(),
        })
    }
}

/// How one instance's names are written.
struct Renamer<'a> {
    prefix: &'a str,
    bound: &'a Bound,
    limits: &'a Limits,
}

impl Renamer<'_> {
    fn name(&self, name: &str) -> String {
        format!("{}.{name}", self.prefix)
    }

    /// An expression of the component in the parent's names. Every name in it is the
    /// component's own (it was checked as a model of its own), time excepted.
    fn text(&self, text: &str) -> Result<String, SyntaxError> {
        expr::rewrite(text, self.limits, |class, token| match class {
            TokenClass::Name if token == expr::TIME => token.to_owned(),
            TokenClass::Name => match self.bound.get(token) {
                Some(expression) => format!("({expression})"),
                None => self.name(token),
            },
            TokenClass::Number | TokenClass::Function => token.to_owned(),
        })
    }

    fn edge(&self, e: &Edge) -> Result<Edge, SyntaxError> {
        Ok(Edge {
            id: self.name(&e.id),
            from: self.name(&e.from),
            to: self.name(&e.to),
            value: e.value.as_deref().map(|v| self.text(v)).transpose()?,
            ..e.clone()
        })
    }

    fn transducer(&self, t: &Transducer) -> Result<Transducer, SyntaxError> {
        Ok(Transducer {
            id: self.name(&t.id),
            edges: t.edges.iter().map(|e| self.name(e)).collect(),
            value: self.text(&t.value)?,
            ..t.clone()
        })
    }

    fn coefficient(&self, c: &Coefficient) -> Result<Coefficient, SyntaxError> {
        let value = match &c.value {
            CoefficientValue::Fixed(text) => CoefficientValue::Fixed(self.text(text)?),
            CoefficientValue::PerMode { switch, values } => CoefficientValue::PerMode {
                switch: self.name(switch),
                values: (values.iter())
                    .map(|(mode, text)| Ok((mode.clone(), self.text(text)?)))
                    .collect::<Result<_, SyntaxError>>()?,
            },
        };
        Ok(Coefficient {
            name: self.name(&c.name),
            value,
            ..c.clone()
        })
    }
}
