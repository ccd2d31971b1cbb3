//! [`ModelBuilder`]: a model built in Rust, with the model file's vocabulary.

use super::*;
use crate::domain::Domain;

/// Builds a [`Model`] in Rust, with the same vocabulary as the model file.
///
/// ```
/// use graphsim_core::{Edge, ModelBuilder};
/// let model = ModelBuilder::new("fig2")
///     .parameter("I", 0.5, "kg*m^2", "disk inertia")
///     .parameter("k", 20.0, "N*m/rad", "spring stiffness")
///     .input("F", "N*m", "applied torque")
///     .node("g", "rotational")
///     .datum("g")
///     .node("a", "rotational")
///     .edge(Edge::new("1", "spring", "a", "g").value("k"))
///     .edge(Edge::new("3", "inertia", "a", "g").value("I"))
///     .edge(Edge::new("5", "torque_driver", "g", "a").value("F"))
///     .build();
/// let report = graphsim_core::check(&model);
/// assert!(report.is_ok(), "{}", report.diagnostics_text());
/// ```
#[derive(Debug, Clone, Default)]
pub struct ModelBuilder {
    model: Model,
}

impl ModelBuilder {
    pub fn new(name: &str) -> ModelBuilder {
        ModelBuilder {
            model: Model {
                name: name.to_owned(),
                ..Model::default()
            },
        }
    }

    pub fn description(mut self, text: &str) -> Self {
        self.model.description = text.to_owned();
        self
    }

    pub fn domain(mut self, domain: Domain) -> Self {
        self.model.domains.push(domain);
        self
    }

    /// A parameter in SI units; for degrees use [`ModelBuilder::parameter_deg`].
    pub fn parameter(mut self, name: &str, value: f64, unit: &str, description: &str) -> Self {
        self.model.parameters.push(Parameter {
            name: name.to_owned(),
            value,
            unit: unit.to_owned(),
            description: description.to_owned(),
        });
        self
    }

    /// An angle given in degrees, held in radians.
    pub fn parameter_deg(self, name: &str, degrees: f64, description: &str) -> Self {
        self.parameter(name, degrees.to_radians(), "rad", description)
    }

    pub fn input(mut self, name: &str, unit: &str, description: &str) -> Self {
        self.model.inputs.push(Input {
            name: name.to_owned(),
            unit: unit.to_owned(),
            description: description.to_owned(),
        });
        self
    }

    pub fn node(mut self, name: &str, domain: &str) -> Self {
        self.model.nodes.push(Node {
            name: name.to_owned(),
            domain: domain.to_owned(),
            datum: false,
            port: false,
            description: String::new(),
        });
        self
    }

    /// Marks an already added node as the datum of its subgraph.
    pub fn datum(mut self, name: &str) -> Self {
        for node in self.model.nodes.iter_mut().filter(|n| n.name == name) {
            node.datum = true;
        }
        self
    }

    pub fn edge(mut self, edge: Edge) -> Self {
        self.model.edges.push(edge);
        self
    }

    pub fn transducer(
        mut self,
        id: &str,
        kind: TransducerKind,
        a: &str,
        b: &str,
        value: &str,
    ) -> Self {
        self.model.transducers.push(Transducer {
            id: id.to_owned(),
            name: String::new(),
            type_name: kind.as_str().to_owned(),
            edges: vec![a.to_owned(), b.to_owned()],
            value: value.to_owned(),
            domains: None,
        });
        self
    }

    pub fn switch(mut self, name: &str, condition: &str, modes: [&str; 2]) -> Self {
        self.model.switches.push(Switch {
            name: name.to_owned(),
            condition: condition.to_owned(),
            modes: modes.iter().map(|m| (*m).to_owned()).collect(),
            description: String::new(),
        });
        self
    }

    pub fn coefficient(mut self, name: &str, value: CoefficientValue) -> Self {
        self.model.coefficients.push(Coefficient {
            name: name.to_owned(),
            description: String::new(),
            value,
        });
        self
    }

    pub fn variable(mut self, name: &str, edge: &str, variable: VariableKind) -> Self {
        self.model.variables.push(NamedVariable {
            name: name.to_owned(),
            edge: edge.to_owned(),
            variable,
            description: String::new(),
        });
        self
    }

    pub fn output(mut self, name: &str, expression: &str) -> Self {
        self.model.outputs.push(Output {
            name: name.to_owned(),
            expression: expression.to_owned(),
            unit: String::new(),
            description: String::new(),
        });
        self
    }

    pub fn tree<'a>(mut self, branches: impl IntoIterator<Item = &'a str>) -> Self {
        self.model.tree = Some(branches.into_iter().map(str::to_owned).collect());
        self
    }

    pub fn scenario(mut self, scenario: Scenario) -> Self {
        self.model.scenarios.push(scenario);
        self
    }

    pub fn characteristic(mut self, characteristic: Characteristic) -> Self {
        self.model.characteristic = Some(characteristic);
        self
    }

    pub fn build(self) -> Model {
        self.model
    }
}
