//! Modes that change the structure: a locked clutch joining two bodies, storage made
//! dependent, and a mode that cannot be reduced (it must name its edges).

use graphsim_core::{Edge, Model, ModelBuilder, check};

fn derive(
    model: &Model,
) -> Result<graphsim_core::equations::Equations, graphsim_symbolic::DeriveError> {
    let report = check(model);
    let text = report.diagnostics_text();
    let graph = report.graph.unwrap_or_else(|| panic!("{text}"));
    graphsim_symbolic::derive(&graph)
}

/// Two shafts, each with an inertia; an engine drives shaft a, a damper loads shaft b,
/// and a one-way clutch from a to b locks them together while a drives b.
fn two_shafts() -> Model {
    ModelBuilder::new("two_shafts")
        .parameter("Ia", 0.3, "kg*m^2", "")
        .parameter("Ib", 0.7, "kg*m^2", "")
        .parameter("c", 0.1, "N*m*s/rad", "")
        .input("T", "N*m", "")
        .node("g", "rotational")
        .datum("g")
        .node("a", "rotational")
        .node("b", "rotational")
        .edge(Edge::new("Ja", "inertia", "a", "g").value("Ia"))
        .edge(Edge::new("Jb", "inertia", "b", "g").value("Ib"))
        .edge(Edge::new("T", "torque_driver", "g", "a").value("T"))
        .edge(Edge::new("D", "damper", "b", "g").value("c"))
        .edge(Edge::new("K", "one_way_clutch", "a", "b"))
        .variable("omega_a", "Ja", graphsim_core::VariableKind::Across)
        .variable("omega_b", "Jb", graphsim_core::VariableKind::Across)
        .build()
}

#[test]
fn a_locked_clutch_makes_two_inertias_one_body() {
    let eq = derive(&two_shafts()).unwrap();
    let locked = eq.mode_with(&[("K", "locked")]).unwrap();
    assert_eq!(locked.states.len(), 1, "one body while locked");
    assert_eq!(locked.fixed.len(), 1);
    assert!(
        graphsim_symbolic::identical(locked.mass_matrix.get(0, 0).unwrap(), "Ia + Ib").unwrap(),
        "{:?}",
        locked.mass_matrix
    );
    assert!(
        graphsim_symbolic::identical(&locked.rhs[0], &format!("T - c*{}", locked.states[0].name))
            .unwrap(),
        "{:?}",
        locked.rhs
    );
    let free = eq.mode_with(&[("K", "free")]).unwrap();
    assert_eq!(free.states.len(), 2);
    assert_eq!(free.mass_matrix.dense(), [["Ia", "0"], ["0", "Ib"]]);
}

#[test]
fn two_inertias_on_one_body_add_up() {
    let model = ModelBuilder::new("one_body")
        .parameter("I1", 0.3, "kg*m^2", "")
        .parameter("I2", 0.2, "kg*m^2", "")
        .input("T", "N*m", "")
        .node("g", "rotational")
        .datum("g")
        .node("a", "rotational")
        .edge(Edge::new("1", "inertia", "a", "g").value("I1"))
        .edge(Edge::new("2", "inertia", "a", "g").value("I2"))
        .edge(Edge::new("3", "torque_driver", "g", "a").value("T"))
        .build();
    let report = check(&model);
    assert!(
        report.diagnostics.is_empty(),
        "storage side by side on one body adds up without a warning: {:?}",
        report.diagnostics
    );
    let eq = derive(&model).unwrap();
    let mode = &eq.modes[0];
    assert_eq!(mode.states.len(), 1);
    assert!(graphsim_symbolic::identical(mode.mass_matrix.get(0, 0).unwrap(), "I1 + I2").unwrap());
    assert!(graphsim_symbolic::identical(&mode.rhs[0], "T").unwrap());
}

#[test]
fn a_source_across_a_capacitor_is_reported_with_its_edges() {
    let model = ModelBuilder::new("stiff_source")
        .parameter("C", 1e-3, "F", "")
        .parameter("R", 10.0, "ohm", "")
        .input("V", "V", "")
        .node("gnd", "electrical")
        .datum("gnd")
        .node("n", "electrical")
        .edge(Edge::new("Vs", "voltage_source", "n", "gnd").value("V"))
        .edge(Edge::new("C1", "capacitor", "n", "gnd").value("C"))
        .edge(Edge::new("R1", "resistor", "n", "gnd").value("R"))
        .build();
    let err = derive(&model).unwrap_err();
    let diagnostics = err.diagnostics();
    let d = diagnostics
        .iter()
        .find(|d| d.code == "singular-mode")
        .unwrap_or_else(|| panic!("{diagnostics:?}"));
    let mut edges = d.edges.clone();
    edges.sort();
    assert_eq!(edges, ["C1", "Vs"]);
    assert!(d.message.contains("structurally singular"), "{}", d.message);
}

#[test]
fn an_explicit_function_of_time_may_drive_a_capacitor() {
    // Across a capacitor, a driver given as a function of t is fine: its rate is known.
    let model = ModelBuilder::new("driven_capacitor")
        .parameter("C", 1e-3, "F", "")
        .parameter("R", 10.0, "ohm", "")
        .node("gnd", "electrical")
        .datum("gnd")
        .node("n", "electrical")
        .edge(Edge::new("Vs", "voltage_source", "n", "gnd").value("5*sin(t)"))
        .edge(Edge::new("C1", "capacitor", "n", "gnd").value("C"))
        .edge(Edge::new("R1", "resistor", "n", "gnd").value("R"))
        .variable("i_source", "Vs", graphsim_core::VariableKind::Through)
        .build();
    let eq = derive(&model).unwrap();
    let mode = &eq.modes[0];
    assert!(
        mode.states.is_empty(),
        "the source fixes the only storage state"
    );
    // The source current: i = C dV/dt + V/R, with dV/dt = 5 cos t.
    let i = mode.outputs.iter().find(|o| o.name == "i_source").unwrap();
    assert!(
        graphsim_symbolic::identical(&i.expression, "-(C*5*cos(t) + 5*sin(t)/R)").unwrap(),
        "{}",
        i.expression
    );
}
