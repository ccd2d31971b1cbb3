//! Physical domains: what flows through an edge and what is measured across it.
//!
//! Domains are data, not an enum, so that a model can bring a domain of its own
//! (thermal, pneumatic, magnetic, ...) without any code here changing. Everything
//! downstream asks a [`Domain`] for its variable names and units instead of
//! matching on which domain it is.

use serde::{Deserialize, Serialize};

/// One of the two complementary variables of a domain.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Variable {
    /// Long name, e.g. "torque".
    pub name: String,
    /// Short symbol used to name edge variables in expressions, e.g. `tau` gives `tau_5`.
    pub symbol: String,
    /// SI unit, e.g. "N*m".
    pub unit: String,
}

/// A physical domain with its through and across variable.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Domain {
    pub name: String,
    pub through: Variable,
    pub across: Variable,
}

/// Which of the two variables of an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VariableKind {
    Through,
    Across,
}

impl VariableKind {
    pub const ALL: [VariableKind; 2] = [VariableKind::Through, VariableKind::Across];

    /// `"through"` or `"across"` as the kind.
    pub fn named(name: &str) -> Option<VariableKind> {
        VariableKind::ALL.into_iter().find(|k| k.as_str() == name)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            VariableKind::Through => "through",
            VariableKind::Across => "across",
        }
    }
}

/// The sign convention every edge of every domain follows, stated once.
///
/// An edge points from its `from` node to its `to` node. Its through variable is
/// positive when it flows through the element in that direction; its across variable
/// is the drop `x(from) - x(to)`. The product across × through is the power the
/// element takes in, so passive elements absorb power, sources deliver it (negative
/// power), and Tellegen's theorem says these powers sum to zero over the graph.
pub const SIGN_CONVENTION: &str = "an edge points from `from` to `to`; its through variable flows through the \
element in that direction, its across variable is x(from) - x(to), and across x through is the power the \
element takes in";

impl Domain {
    pub fn new(name: &str, through: (&str, &str, &str), across: (&str, &str, &str)) -> Domain {
        let var = |(name, symbol, unit): (&str, &str, &str)| Variable {
            name: name.to_owned(),
            symbol: symbol.to_owned(),
            unit: unit.to_owned(),
        };
        Domain {
            name: name.to_owned(),
            through: var(through),
            across: var(across),
        }
    }

    pub fn variable(&self, kind: VariableKind) -> &Variable {
        match kind {
            VariableKind::Through => &self.through,
            VariableKind::Across => &self.across,
        }
    }
}

/// The domains graphsim knows without being told.
pub fn builtin_domains() -> Vec<Domain> {
    vec![
        Domain::new(
            "rotational",
            ("torque", "tau", "N*m"),
            ("angular velocity", "omega", "rad/s"),
        ),
        Domain::new(
            "translational",
            ("force", "F", "N"),
            ("velocity", "v", "m/s"),
        ),
        Domain::new(
            "hydraulic",
            ("volumetric flow", "Q", "m^3/s"),
            ("pressure", "p", "Pa"),
        ),
        Domain::new("electrical", ("current", "i", "A"), ("voltage", "u", "V")),
    ]
}

/// A domain name already in a registry.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("domain `{0}` is declared twice or is built in")]
pub struct DomainTaken(pub String);

/// The domains a model may use: the built-in ones plus those the model declares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DomainRegistry {
    domains: Vec<Domain>,
}

impl Default for DomainRegistry {
    fn default() -> Self {
        DomainRegistry {
            domains: builtin_domains(),
        }
    }
}

impl DomainRegistry {
    /// Adds a domain; an error (and no change) if the name is taken.
    pub fn add(&mut self, domain: Domain) -> Result<(), DomainTaken> {
        if self.get(&domain.name).is_some() {
            return Err(DomainTaken(domain.name));
        }
        self.domains.push(domain);
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&Domain> {
        self.domains.iter().find(|d| d.name == name)
    }

    pub fn iter(&self) -> impl Iterator<Item = &Domain> {
        self.domains.iter()
    }

    pub fn is_builtin(name: &str) -> bool {
        builtin_domains().iter().any(|d| d.name == name)
    }
}
