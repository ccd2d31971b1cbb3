//! What each kind of edge and transducer means, stated once.
//!
//! Validation, tree selection, the states, the derivation and the energy balance all
//! ask an [`EdgeKind`] (or a [`TransducerKind`]) the question they need answered: its
//! terminal equation as data ([`Law`]), the variable it stores, its part in the energy
//! balance, its place in a normal tree, what its `value` means and, for a two-mode
//! element, its modes ([`ElementMode`]). Each answer is one exhaustive `match` here, so
//! a new kind is one enum arm whose missing answers the compiler lists.

use crate::domain::VariableKind;
use crate::vocabulary::Direction;
use serde::{Deserialize, Serialize};

/// Declares [`EdgeKind`] and [`EdgeKind::ALL`] from one list of variants, so that the list
/// cannot leave a kind out: a new variant is in `ALL` by being written here.
macro_rules! edge_kinds {
    ($($(#[$doc:meta])* $kind:ident,)*) => {
        /// The terminal-equation kind behind an edge type. Each edge type the user can write
        /// names one of these, optionally limited to one domain (see [`EDGE_TYPES`]).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        #[non_exhaustive]
        pub enum EdgeKind {
            $($(#[$doc])* $kind,)*
        }

        impl EdgeKind {
            /// Every kind, in the order they are declared.
            pub const ALL: &'static [EdgeKind] = &[$(EdgeKind::$kind,)*];
        }
    };
}

edge_kinds! {
    /// through = value · d(across)/dt (inertia, mass, capacitor).
    AcrossStorage,
    /// across = value · d(through)/dt (fluid inertia, inductor).
    ThroughStorage,
    /// d(through)/dt = value · across (spring: value is the stiffness).
    Spring,
    /// through = value · across (damper: value is the damping coefficient).
    Damper,
    /// across = value · through (resistor, hydraulic resistance).
    Resistor,
    /// across = value, or through = value with `gives = "through"`, for any expression.
    Loss,
    /// through = value, a given function of time, inputs and state.
    ThroughDriver,
    /// across = value, a given function of time, inputs and state.
    AcrossDriver,
    /// through = 0 (a revolute or prismatic joint between a body and the ground).
    Joint,
    /// One side of a transducer; its terminal equation is the transducer's.
    Port,
    /// Two modes. Locked: across = 0 and the through variable is a reaction, which must stay
    /// at or above the tolerance. Free: through = 0 while across ≤ 0. It frees when the
    /// reaction falls below the tolerance, and locks again when across rises back to 0.
    OneWayClutch,
}

/// One of an edge's two variables, or its rate of change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Quantity {
    pub variable: VariableKind,
    /// The time derivative of the variable rather than the variable.
    pub rate: bool,
}

impl Quantity {
    pub const fn of(variable: VariableKind) -> Quantity {
        Quantity {
            variable,
            rate: false,
        }
    }

    pub const fn rate_of(variable: VariableKind) -> Quantity {
        Quantity {
            variable,
            rate: true,
        }
    }

    fn describe(self) -> String {
        if self.rate {
            format!("d({})/dt", self.variable.as_str())
        } else {
            self.variable.as_str().to_owned()
        }
    }
}

/// A terminal equation as data, in terms of the edge's own variables and its `value`.
/// Deliberately exhaustive: a new kind of law is something every stage that reads laws
/// must learn, and the compiler should list them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// `left = value · right`.
    Scaled { left: Quantity, right: Quantity },
    /// `variable = value`.
    Given(VariableKind),
    /// `variable = 0`.
    Zero(VariableKind),
    /// A port: the equations are its transducer's ([`TransducerKind::laws`]).
    Transducer,
    /// A two-mode element: the law of the mode it is in ([`ElementMode::law`]).
    PerMode,
}

/// What an element stores, as a function of its `value` and the variable it keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoredEnergy {
    /// `value · x² / 2` (an inertia's ½Iω², an inductor's ½Li²).
    Capacitive(VariableKind),
    /// `x² / (2 · value)` (a spring's ½τ²/k, stiffness given).
    Compliant(VariableKind),
}

impl Law {
    /// The variable whose rate the law reads: what the element stores.
    pub fn differentiates(self) -> Option<VariableKind> {
        match self {
            Law::Scaled { left, right } => [left, right]
                .into_iter()
                .find(|q| q.rate)
                .map(|q| q.variable),
            Law::Given(_) | Law::Zero(_) | Law::Transducer | Law::PerMode => None,
        }
    }

    /// The energy a storage law keeps.
    pub fn stored_energy(self) -> Option<StoredEnergy> {
        match self {
            Law::Scaled { right, .. } if right.rate => {
                Some(StoredEnergy::Capacitive(right.variable))
            }
            Law::Scaled { left, .. } if left.rate => Some(StoredEnergy::Compliant(left.variable)),
            Law::Scaled { .. } | Law::Given(_) | Law::Zero(_) | Law::Transducer | Law::PerMode => {
                None
            }
        }
    }

    /// The law written out for people, e.g. `through = value * d(across)/dt`.
    pub fn describe(self) -> String {
        match self {
            Law::Scaled { left, right } => {
                format!("{} = value * {}", left.describe(), right.describe())
            }
            Law::Given(v) => format!("{} = value", v.as_str()),
            Law::Zero(v) => format!("{} = 0", v.as_str()),
            Law::Transducer => "given by its transducer".to_owned(),
            Law::PerMode => "the law of the mode it is in".to_owned(),
        }
    }
}

/// An element's part in the power balance dE/dt = P_in − P_lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnergyRole {
    /// Keeps energy ([`Law::stored_energy`] says how much).
    Stores,
    /// Delivers power into the graph (a driver): −across · through.
    Delivers,
    /// Takes power out of it for good: across · through.
    Dissipates,
    /// Neither (a joint, a port, a clutch whose across or through variable is zero).
    Conserves,
}

/// Where an edge kind goes when a normal tree is chosen: lower classes first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TreeClass {
    AcrossDriver = 0,
    AcrossStorage = 1,
    Algebraic = 2,
    ThroughStorage = 3,
    /// Elements whose through variable is known in their usual state: in the tree only
    /// where nothing else spans.
    Constraint = 4,
    /// Never in the tree.
    ThroughDriver = 5,
}

/// Whether an edge kind takes a `value`, and what it means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueRule {
    Required(&'static str),
    /// May be left out: it is 0 then.
    Optional(&'static str),
    Forbidden,
}

impl EdgeKind {
    /// The terminal equation. `gives` is a loss's choice of the variable its value is
    /// (across unless it says through); other kinds ignore it.
    pub fn law(self, gives: Option<VariableKind>) -> Law {
        use VariableKind::{Across, Through};
        let scaled = |left, right| Law::Scaled { left, right };
        match self {
            EdgeKind::AcrossStorage => scaled(Quantity::of(Through), Quantity::rate_of(Across)),
            EdgeKind::ThroughStorage => scaled(Quantity::of(Across), Quantity::rate_of(Through)),
            EdgeKind::Spring => scaled(Quantity::rate_of(Through), Quantity::of(Across)),
            EdgeKind::Damper => scaled(Quantity::of(Through), Quantity::of(Across)),
            EdgeKind::Resistor => scaled(Quantity::of(Across), Quantity::of(Through)),
            EdgeKind::Loss => Law::Given(gives.unwrap_or(Across)),
            EdgeKind::ThroughDriver => Law::Given(Through),
            EdgeKind::AcrossDriver => Law::Given(Across),
            EdgeKind::Joint => Law::Zero(Through),
            EdgeKind::Port => Law::Transducer,
            EdgeKind::OneWayClutch => Law::PerMode,
        }
    }

    /// A port of a transducer: its law is the transducer's.
    pub fn is_port(self) -> bool {
        self.law(None) == Law::Transducer
    }

    /// Whether the edge's `gives` chooses which variable its value is (a loss's).
    pub fn has_choice_of_variable(self) -> bool {
        self.law(Some(VariableKind::Across)) != self.law(Some(VariableKind::Through))
    }

    /// The variable the kind differentiates, which makes it a storage element.
    pub fn stores(self) -> Option<VariableKind> {
        self.law(None).differentiates()
    }

    pub fn energy(self) -> EnergyRole {
        match self {
            EdgeKind::AcrossStorage | EdgeKind::ThroughStorage | EdgeKind::Spring => {
                EnergyRole::Stores
            }
            EdgeKind::Damper | EdgeKind::Resistor | EdgeKind::Loss => EnergyRole::Dissipates,
            EdgeKind::ThroughDriver | EdgeKind::AcrossDriver => EnergyRole::Delivers,
            EdgeKind::Joint | EdgeKind::Port | EdgeKind::OneWayClutch => EnergyRole::Conserves,
        }
    }

    pub fn tree_class(self) -> TreeClass {
        match self {
            EdgeKind::AcrossDriver => TreeClass::AcrossDriver,
            EdgeKind::AcrossStorage => TreeClass::AcrossStorage,
            EdgeKind::Damper | EdgeKind::Resistor | EdgeKind::Loss | EdgeKind::Port => {
                TreeClass::Algebraic
            }
            EdgeKind::ThroughStorage | EdgeKind::Spring => TreeClass::ThroughStorage,
            EdgeKind::Joint | EdgeKind::OneWayClutch => TreeClass::Constraint,
            EdgeKind::ThroughDriver => TreeClass::ThroughDriver,
        }
    }

    /// Whether the kind takes a `value` expression, and what it means.
    pub fn value(self) -> ValueRule {
        match self {
            EdgeKind::AcrossStorage => {
                ValueRule::Required("the capacitance (inertia, mass, capacitance)")
            }
            EdgeKind::ThroughStorage => {
                ValueRule::Required("the inertance (fluid inertance, inductance)")
            }
            EdgeKind::Spring => ValueRule::Required("the stiffness"),
            EdgeKind::Damper => ValueRule::Required("the damping coefficient"),
            EdgeKind::Resistor => ValueRule::Required("the resistance"),
            EdgeKind::Loss => {
                ValueRule::Required("the across (or through) variable as an expression")
            }
            EdgeKind::ThroughDriver => ValueRule::Required("the through variable it imposes"),
            EdgeKind::AcrossDriver => ValueRule::Required("the across variable it imposes"),
            EdgeKind::OneWayClutch => {
                ValueRule::Optional("the reaction below which it frees (tolerance)")
            }
            EdgeKind::Joint | EdgeKind::Port => ValueRule::Forbidden,
        }
    }

    /// The terminal equation, written out for people (with the alternative a kind's
    /// `gives` chooses, for a loss).
    pub fn terminal_equation(self) -> String {
        let (usual, through) = (
            self.describe_law(None),
            self.describe_law(Some(VariableKind::Through)),
        );
        if usual == through {
            usual
        } else {
            format!("{usual} (or {through})")
        }
    }

    /// The terminal equation with a loss's `gives`, written out for people; an element
    /// with modes gives each mode's.
    pub fn describe_law(self, gives: Option<VariableKind>) -> String {
        match self.law(gives) {
            Law::PerMode => self
                .modes()
                .iter()
                .map(|m| format!("{}: {}", m.name(), m.law().describe()))
                .collect::<Vec<_>>()
                .join("; "),
            law => law.describe(),
        }
    }

    /// The modes of an element with modes (none for the others), the first its default:
    /// data, one [`ElementMode`] each with its law and its exits, so that a kind with
    /// three modes is three rows.
    pub fn modes(self) -> &'static [ElementMode] {
        match self {
            EdgeKind::OneWayClutch => ONE_WAY_CLUTCH,
            EdgeKind::AcrossStorage
            | EdgeKind::ThroughStorage
            | EdgeKind::Spring
            | EdgeKind::Damper
            | EdgeKind::Resistor
            | EdgeKind::Loss
            | EdgeKind::ThroughDriver
            | EdgeKind::AcrossDriver
            | EdgeKind::Joint
            | EdgeKind::Port => &[],
        }
    }
}

/// A mode of an element with modes (a one-way clutch's locked and free): one row of its
/// kind's [`EdgeKind::modes`], with its terminal equation and how the element leaves it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ElementMode {
    name: &'static str,
    law: Law,
    exits: &'static [Exit],
}

/// How an element leaves a mode: a guard on one of its variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exit {
    /// The mode it goes to, by name (a mode of the same kind).
    pub to: &'static str,
    /// The guard is this variable, less the element's `value` when `less_value` is set.
    pub watch: VariableKind,
    pub less_value: bool,
    pub direction: Direction,
    /// Why, for people: "unlocks when its reaction falls below the tolerance".
    pub reason: &'static str,
}

/// A one-way clutch: locked carries a reaction that must stay at or above the tolerance,
/// free carries nothing while its across variable is at or below zero.
const ONE_WAY_CLUTCH: &[ElementMode] = &[
    ElementMode {
        name: "locked",
        law: Law::Zero(VariableKind::Across),
        exits: &[Exit {
            to: "free",
            watch: VariableKind::Through,
            less_value: true,
            direction: Direction::Falling,
            reason: "unlocks when its reaction falls below the tolerance",
        }],
    },
    ElementMode {
        name: "free",
        law: Law::Zero(VariableKind::Through),
        exits: &[Exit {
            to: "locked",
            watch: VariableKind::Across,
            less_value: false,
            direction: Direction::Rising,
            reason: "locks again when its across variable rises back to zero",
        }],
    },
];

impl ElementMode {
    /// The spelling in model files, scenarios and mode names.
    pub fn name(self) -> &'static str {
        self.name
    }

    /// The terminal equation in this mode.
    pub fn law(self) -> Law {
        self.law
    }

    /// The guards that leave the mode, one each, in this order.
    pub fn exits(self) -> &'static [Exit] {
        self.exits
    }

    /// Whether the mode pins the element's across variable (and so takes away the state
    /// it is tied to): a locked clutch.
    pub fn holds_across(self) -> bool {
        self.law == Law::Zero(VariableKind::Across)
    }

    /// Whether the element carries nothing in this mode: a free clutch.
    pub fn carries_nothing(self) -> bool {
        self.law == Law::Zero(VariableKind::Through)
    }
}

impl EdgeKind {
    /// This kind's mode of that name.
    pub fn mode_named(self, name: &str) -> Option<ElementMode> {
        self.modes().iter().copied().find(|m| m.name == name)
    }
}

impl std::fmt::Display for ElementMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An edge type a user can write: its name, the kind of terminal equation, and the
/// domain it belongs to (`None`: any domain, including those a model declares).
#[derive(Debug, Clone, Copy)]
pub struct EdgeType {
    pub name: &'static str,
    pub kind: EdgeKind,
    pub domain: Option<&'static str>,
}

const fn edge_type(name: &'static str, kind: EdgeKind, domain: Option<&'static str>) -> EdgeType {
    EdgeType { name, kind, domain }
}

/// Every edge type name graphsim understands. The generic names work in every domain;
/// the physical names are the same kinds, limited to the domain where they make sense.
pub const EDGE_TYPES: &[EdgeType] = &[
    edge_type("across_storage", EdgeKind::AcrossStorage, None),
    edge_type("through_storage", EdgeKind::ThroughStorage, None),
    edge_type("spring", EdgeKind::Spring, None),
    edge_type("damper", EdgeKind::Damper, None),
    edge_type("resistor", EdgeKind::Resistor, None),
    edge_type("loss", EdgeKind::Loss, None),
    edge_type("through_driver", EdgeKind::ThroughDriver, None),
    edge_type("across_driver", EdgeKind::AcrossDriver, None),
    edge_type("joint", EdgeKind::Joint, None),
    edge_type("port", EdgeKind::Port, None),
    edge_type("one_way_clutch", EdgeKind::OneWayClutch, Some("rotational")),
    edge_type("inertia", EdgeKind::AcrossStorage, Some("rotational")),
    edge_type("mass", EdgeKind::AcrossStorage, Some("translational")),
    edge_type("capacitor", EdgeKind::AcrossStorage, Some("electrical")),
    edge_type(
        "fluid_capacitance",
        EdgeKind::AcrossStorage,
        Some("hydraulic"),
    ),
    edge_type("fluid_inertia", EdgeKind::ThroughStorage, Some("hydraulic")),
    edge_type("inductor", EdgeKind::ThroughStorage, Some("electrical")),
    edge_type(
        "hydraulic_resistance",
        EdgeKind::Resistor,
        Some("hydraulic"),
    ),
    edge_type("torque_driver", EdgeKind::ThroughDriver, Some("rotational")),
    edge_type(
        "force_driver",
        EdgeKind::ThroughDriver,
        Some("translational"),
    ),
    edge_type(
        "current_source",
        EdgeKind::ThroughDriver,
        Some("electrical"),
    ),
    edge_type("flow_source", EdgeKind::ThroughDriver, Some("hydraulic")),
    edge_type("velocity_driver", EdgeKind::AcrossDriver, None),
    edge_type("voltage_source", EdgeKind::AcrossDriver, Some("electrical")),
    edge_type("pressure_source", EdgeKind::AcrossDriver, Some("hydraulic")),
    edge_type("revolute_joint", EdgeKind::Joint, Some("rotational")),
    edge_type("prismatic_joint", EdgeKind::Joint, Some("translational")),
];

pub fn edge_type_named(name: &str) -> Option<&'static EdgeType> {
    EDGE_TYPES.iter().find(|t| t.name == name)
}

/// The kinds of two-port transducer. Ports are `a` (first edge) and `b` (second edge).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum TransducerKind {
    /// across_b = n · across_a, through_a = −n · through_b, n built from parameters only.
    Transformer,
    /// As a transformer, with a ratio that may depend on the state (the torque converter's g).
    ModulatedTransformer,
    /// across_a = r · through_b, across_b = −r · through_a.
    Gyrator,
    /// through_a = c · d(through_b)/dt, across_b = c · d(across_a)/dt (the paper's ρS edges).
    InertialCoupling,
}

/// One of a transducer's two ports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Port {
    A,
    B,
}

impl Port {
    /// The port's place in the transducer's `edges`.
    pub fn index(self) -> usize {
        match self {
            Port::A => 0,
            Port::B => 1,
        }
    }
}

/// One of a transducer's two equations: `left = ±value · right`, counted as the
/// terminal equation of the `owner` port's edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortLaw {
    pub owner: Port,
    pub left: (Port, Quantity),
    /// `left = −value · right` rather than `left = value · right`.
    pub negated: bool,
    pub right: (Port, Quantity),
}

impl PortLaw {
    const fn new(
        owner: Port,
        left: (Port, Quantity),
        negated: bool,
        right: (Port, Quantity),
    ) -> PortLaw {
        PortLaw {
            owner,
            left,
            negated,
            right,
        }
    }

    fn describe(self) -> String {
        let side = |(port, q): (Port, Quantity)| {
            let name = match port {
                Port::A => "a",
                Port::B => "b",
            };
            if q.rate {
                format!("d({}_{name})/dt", q.variable.as_str())
            } else {
                format!("{}_{name}", q.variable.as_str())
            }
        };
        let sign = if self.negated { "-" } else { "" };
        format!("{} = {sign}value * {}", side(self.left), side(self.right))
    }
}

impl TransducerKind {
    pub const ALL: [TransducerKind; 4] = [
        TransducerKind::Transformer,
        TransducerKind::ModulatedTransformer,
        TransducerKind::Gyrator,
        TransducerKind::InertialCoupling,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            TransducerKind::Transformer => "transformer",
            TransducerKind::ModulatedTransformer => "modulated_transformer",
            TransducerKind::Gyrator => "gyrator",
            TransducerKind::InertialCoupling => "inertial_coupling",
        }
    }

    pub fn named(name: &str) -> Option<TransducerKind> {
        TransducerKind::ALL.into_iter().find(|k| k.as_str() == name)
    }

    /// The two terminal equations, in the order the derivation takes them.
    pub fn laws(self) -> [PortLaw; 2] {
        use Port::{A, B};
        use VariableKind::{Across, Through};
        let (across, through) = (Quantity::of(Across), Quantity::of(Through));
        match self {
            TransducerKind::Transformer | TransducerKind::ModulatedTransformer => [
                PortLaw::new(B, (B, across), false, (A, across)),
                PortLaw::new(A, (A, through), true, (B, through)),
            ],
            TransducerKind::Gyrator => [
                PortLaw::new(A, (A, across), false, (B, through)),
                PortLaw::new(B, (B, across), true, (A, through)),
            ],
            TransducerKind::InertialCoupling => [
                PortLaw::new(A, (A, through), false, (B, Quantity::rate_of(Through))),
                PortLaw::new(B, (B, across), false, (A, Quantity::rate_of(Across))),
            ],
        }
    }

    /// Whether the value may depend on the state (a plain transformer's ratio may not).
    pub fn value_may_vary(self) -> bool {
        match self {
            TransducerKind::Transformer => false,
            TransducerKind::ModulatedTransformer
            | TransducerKind::Gyrator
            | TransducerKind::InertialCoupling => true,
        }
    }

    /// Whether the transducer keeps energy: an inertial coupling's `value · across_a ·
    /// through_b` (the cross term of the kinetic energy it couples); the others pass power
    /// from one port to the other.
    pub fn stores_energy(self) -> bool {
        match self {
            TransducerKind::InertialCoupling => true,
            TransducerKind::Transformer
            | TransducerKind::ModulatedTransformer
            | TransducerKind::Gyrator => false,
        }
    }

    pub fn terminal_equations(self) -> String {
        self.laws().map(PortLaw::describe).join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::builtin_domains;

    #[test]
    fn every_domain_an_edge_type_names_exists() {
        let domains = builtin_domains();
        for t in EDGE_TYPES {
            if let Some(d) = t.domain {
                assert!(
                    domains.iter().any(|known| known.name == d),
                    "edge type `{}` names domain `{d}`, which is not built in",
                    t.name
                );
            }
        }
    }

    /// What adding an edge kind touches, checked for every kind: a type name to write it
    /// by, a law, a tree class that agrees with what it stores, an energy role that
    /// agrees with its law, and a value rule; a two-mode kind's modes each with a law and
    /// an exit into another of its modes.
    #[test]
    fn every_edge_kind_answers_every_stage() {
        for &kind in EdgeKind::ALL {
            assert!(
                EDGE_TYPES.iter().any(|t| t.kind == kind),
                "{kind:?} has no type name"
            );
            let law = kind.law(None);
            assert!(!kind.terminal_equation().is_empty());
            match kind.energy() {
                EnergyRole::Stores => assert!(law.stored_energy().is_some(), "{kind:?}"),
                _ => assert!(law.stored_energy().is_none(), "{kind:?}"),
            }
            match kind.stores() {
                Some(VariableKind::Across) => {
                    assert_eq!(kind.tree_class(), TreeClass::AcrossStorage)
                }
                Some(VariableKind::Through) => {
                    assert_eq!(kind.tree_class(), TreeClass::ThroughStorage)
                }
                None => assert!(
                    !matches!(
                        kind.tree_class(),
                        TreeClass::AcrossStorage | TreeClass::ThroughStorage
                    ),
                    "{kind:?}"
                ),
            }
            assert_eq!(law == Law::PerMode, !kind.modes().is_empty(), "{kind:?}");
            for mode in kind.modes() {
                assert!(!mode.exits().is_empty(), "{kind:?} {mode:?} has a way out");
                for exit in mode.exits() {
                    assert!(kind.mode_named(exit.to).is_some(), "{kind:?} {mode:?}");
                    assert_ne!(exit.to, mode.name());
                }
                assert!(!matches!(mode.law(), Law::PerMode | Law::Transducer));
                let named = kind.modes().iter().filter(|m| m.name() == mode.name());
                assert_eq!(named.count(), 1, "{kind:?}: one mode named {}", mode.name());
            }
            if kind == EdgeKind::Port {
                assert_eq!(law, Law::Transducer);
                assert_eq!(kind.value(), ValueRule::Forbidden);
            }
        }
        assert_eq!(
            EdgeKind::OneWayClutch.terminal_equation(),
            "locked: across = 0; free: through = 0"
        );
        assert_eq!(
            EdgeKind::AcrossStorage.terminal_equation(),
            "through = value * d(across)/dt"
        );
    }

    #[test]
    fn transducer_laws_read_as_their_documentation() {
        assert_eq!(
            TransducerKind::Transformer.terminal_equations(),
            "across_b = value * across_a, through_a = -value * through_b"
        );
        assert_eq!(
            TransducerKind::InertialCoupling.terminal_equations(),
            "through_a = value * d(through_b)/dt, across_b = value * d(across_a)/dt"
        );
        for kind in TransducerKind::ALL {
            let [first, second] = kind.laws();
            assert_ne!(first.owner, second.owner, "{kind:?}: one law per port");
        }
    }
}
