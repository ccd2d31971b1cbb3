//! Scalable model families for benchmarks and tests: the same structure repeated N times,
//! built through [`ModelBuilder`] (and written as model files by `graphsim family`).

use crate::model::{Edge, InputFunction, Model, ModelBuilder, Scenario, Solver, Stop};

/// The families, by the name `graphsim family` takes.
pub const FAMILIES: &[&str] = &[
    "rc-ladder",
    "stiff-rc-ladder",
    "msd-chain",
    "rotational-chain",
];

/// Why a family cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FamilyError {
    #[error("`{0}` is not a family graphsim builds; the families are {families}", families = FAMILIES.join(", "))]
    Unknown(String),
    #[error("a family needs at least one stage")]
    NoStages,
}

/// A family by name with `stages` stages.
pub fn family(name: &str, stages: usize) -> Result<Model, FamilyError> {
    if stages == 0 {
        return Err(FamilyError::NoStages);
    }
    match name {
        "rc-ladder" => Ok(rc_ladder(stages)),
        "stiff-rc-ladder" => Ok(stiff_rc_ladder(stages)),
        "msd-chain" => Ok(chain(stages, &TRANSLATIONAL)),
        "rotational-chain" => Ok(chain(stages, &ROTATIONAL)),
        _ => Err(FamilyError::Unknown(name.to_owned())),
    }
}

/// A voltage source feeding N stages of series resistor and shunt capacitor, the
/// SciMLBenchmarks / ScalableTestSuite RC ladder. States: the N capacitor voltages.
pub fn rc_ladder(stages: usize) -> Model {
    let builder = ModelBuilder::new(&format!("rc_ladder_{stages}"))
        .description(&format!(
            "RC ladder of {stages} stages driven by a voltage step"
        ))
        .parameter("R", 1.0, "ohm", "resistance of every stage")
        .parameter("C", 1e-3, "F", "capacitance of every stage");
    ladder(builder, stages, |_| "C")
        .scenario(ladder_step(stages, crate::vocabulary::Method::Dopri5))
        .build()
}

/// The RC ladder with four stages (the first, and three spread along it) whose
/// capacitors are a millionth of the others: time constants from about a microsecond to
/// well beyond the scenario's second, the stiffness of a large physical model with a
/// few fast parts. Its scenario uses the third-order implicit method (at its tolerance of
/// 1e-6 a twentieth of the steps ROS2 takes, BENCHMARKS.md).
pub fn stiff_rc_ladder(stages: usize) -> Model {
    let fast: Vec<usize> = (0..4).map(|j| 1 + j * stages / 4).collect();
    let builder = ModelBuilder::new(&format!("stiff_rc_ladder_{stages}"))
        .description(&format!(
            "RC ladder of {stages} stages, four of them a million times faster than the rest, driven by a voltage step"
        ))
        .parameter("R", 1.0, "ohm", "resistance of every stage")
        .parameter("C", 1.0, "F", "capacitance of the slow stages")
        .parameter("C_fast", 1e-6, "F", "capacitance of the fast stages");
    let capacitor = |k: usize| if fast.contains(&k) { "C_fast" } else { "C" };
    ladder(builder, stages, capacitor)
        .scenario(ladder_step(stages, crate::vocabulary::Method::Ros34pw2))
        .build()
}

/// The source and the stages of a ladder, stage k's capacitor valued by `capacitor(k)`.
fn ladder(
    builder: ModelBuilder,
    stages: usize,
    capacitor: impl Fn(usize) -> &'static str,
) -> ModelBuilder {
    let mut b = builder
        .input("Vs", "V", "source voltage")
        .node("g", "electrical")
        .datum("g")
        .node("n0", "electrical")
        .edge(Edge::new("Vs", "voltage_source", "n0", "g").value("Vs"));
    for k in 1..=stages {
        let (before, here) = (format!("n{}", k - 1), format!("n{k}"));
        b = b
            .node(&here, "electrical")
            .edge(Edge::new(&format!("R{k}"), "resistor", &before, &here).value("R"))
            .edge(Edge::new(&format!("C{k}"), "capacitor", &here, "g").value(capacitor(k)));
    }
    b
}

/// A ladder's scenario: the source steps to 1 V at t = 0 from every capacitor empty.
fn ladder_step(stages: usize, method: crate::vocabulary::Method) -> Scenario {
    let initial = (1..=stages).map(|k| (format!("u_C{k}"), 0.0)).collect();
    let mut scenario = step_scenario("step", "Vs", initial, "the source steps to 1 V at t = 0");
    scenario.solver.method = method;
    scenario
}

/// What differs between a translational and a rotational chain.
struct ChainDomain {
    name: &'static str,
    domain: &'static str,
    body: &'static str,
    driver: &'static str,
    across: &'static str,
    through: &'static str,
    units: [&'static str; 4],
}

const TRANSLATIONAL: ChainDomain = ChainDomain {
    name: "msd_chain",
    domain: "translational",
    body: "mass",
    driver: "force_driver",
    across: "v",
    through: "F",
    units: ["kg", "N/m", "N*s/m", "N"],
};

const ROTATIONAL: ChainDomain = ChainDomain {
    name: "rotational_chain",
    domain: "rotational",
    body: "inertia",
    driver: "torque_driver",
    across: "omega",
    through: "tau",
    units: ["kg*m^2", "N*m/rad", "N*m*s/rad", "N*m"],
};

/// N bodies in a line, each tied to the one before (the first to the ground) by a spring
/// and a damper, the last one driven. States: N body speeds and N spring forces.
fn chain(stages: usize, d: &ChainDomain) -> Model {
    let [inertia_unit, stiffness_unit, damping_unit, load_unit] = d.units;
    let mut b = ModelBuilder::new(&format!("{}_{stages}", d.name))
        .description(&format!(
            "{stages} {} bodies in a chain of springs and dampers, the last one driven",
            d.domain
        ))
        .parameter("m", 1.0, inertia_unit, "inertia of every body")
        .parameter("k", 100.0, stiffness_unit, "stiffness of every spring")
        .parameter("c", 0.5, damping_unit, "damping of every damper")
        .input("load", load_unit, "load on the last body")
        .node("g", d.domain)
        .datum("g");
    let mut initial = Vec::with_capacity(2 * stages);
    for k in 1..=stages {
        let before = if k == 1 {
            "g".to_owned()
        } else {
            format!("x{}", k - 1)
        };
        let here = format!("x{k}");
        b = b
            .node(&here, d.domain)
            .edge(Edge::new(&format!("m{k}"), d.body, &here, "g").value("m"))
            .edge(Edge::new(&format!("k{k}"), "spring", &here, &before).value("k"))
            .edge(Edge::new(&format!("c{k}"), "damper", &here, &before).value("c"));
        initial.push((format!("{}_m{k}", d.across), 0.0));
        initial.push((format!("{}_k{k}", d.through), 0.0));
    }
    b.edge(Edge::new("load", d.driver, "g", &format!("x{stages}")).value("load"))
        .scenario(step_scenario(
            "step",
            "load",
            initial,
            "a unit load on the last body from t = 0",
        ))
        .build()
}

fn step_scenario(
    name: &str,
    input: &str,
    initial: Vec<(String, f64)>,
    description: &str,
) -> Scenario {
    Scenario {
        name: name.to_owned(),
        description: description.to_owned(),
        inputs: vec![(input.to_owned(), InputFunction::Constant(1.0))],
        initial,
        modes: Vec::new(),
        t_start: 0.0,
        stop: Stop {
            t_end: 1.0,
            when: None,
        },
        solver: Solver {
            method: crate::vocabulary::Method::Dopri5,
            ..Solver::default()
        },
    }
}
