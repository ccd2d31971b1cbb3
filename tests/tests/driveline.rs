//! The driveline: the torque converter's graph included whole into a vehicle model,
//! derived, generated and run.

use crate::common;

use common::{model, output};

use graphsim_core::check;
use graphsim_core::sim::{
    EventKind, HybridSystem, InterpretedSystem, Plan, Trajectory, plan, simulate,
};
use graphsim_generated::driveline;

#[test]
fn the_converter_comes_in_whole_and_joins_at_the_named_nodes() {
    let converter = model("torque_converter");
    let driveline = model("driveline");
    let joined = [("a", "crank"), ("c", "gearbox_input"), ("g", "g")];
    let renamed = |n: &str| {
        joined
            .iter()
            .find(|(theirs, _)| *theirs == n)
            .map_or(n.to_owned(), |(_, ours)| (*ours).to_owned())
    };
    for edge in &converter.edges {
        let there = driveline
            .edges
            .iter()
            .find(|e| e.id == edge.id)
            .unwrap_or_else(|| panic!("edge {} is in the driveline", edge.id));
        assert_eq!(there.type_name, edge.type_name);
        assert_eq!(there.value, edge.value);
        assert_eq!(there.from, renamed(&edge.from));
        assert_eq!(there.to, renamed(&edge.to));
    }
    for t in &converter.transducers {
        assert!(driveline.transducers.contains(t), "transducer {}", t.id);
    }
    for c in &converter.coefficients {
        assert!(driveline.coefficients.contains(c), "coefficient {}", c.name);
    }
    for p in &converter.parameters {
        assert!(driveline.parameters.contains(p), "parameter {}", p.name);
    }
    // The converter keeps its paper tree: its states keep their names.
    let graph = check(&driveline).graph.expect("the driveline checks");
    for branch in converter.tree.as_ref().unwrap() {
        let e = graph.edge_index(branch).unwrap();
        assert!(graph.tree().contains(e), "branch {branch}");
    }
    assert!(
        !driveline
            .nodes
            .iter()
            .any(|n| n.name == "a" || n.name == "c")
    );
}

#[test]
fn the_vehicle_reflects_through_gear_final_drive_and_wheel_onto_the_turbine() {
    let graph = check(&model("driveline")).graph.unwrap();
    let equations = graphsim_symbolic::derive(&graph).unwrap();
    let locked = equations
        .mode_with(&[("22", "locked"), ("flow", "forward")])
        .unwrap();
    let names: Vec<&str> = locked.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["omega_p", "omega_t", "Q"]);
    let reflected = "It + (Jw + r_w^2*m_v)/(i_g*i_fd)^2";
    assert!(
        graphsim_symbolic::identical(locked.mass_matrix.get(1, 1).unwrap(), reflected).unwrap(),
        "{}",
        locked.mass_matrix.get(1, 1).unwrap()
    );
    assert!(
        graphsim_symbolic::identical(locked.mass_matrix.get(0, 0).unwrap(), "Je + Ip").unwrap()
    );
}

fn launch_plan(system: &dyn HybridSystem) -> Plan {
    let mut plan = plan(&model("driveline"), "launch", system).unwrap();
    plan.settings.output_step = Some(0.05);
    plan
}

fn launch(system: &mut dyn HybridSystem) -> Trajectory {
    let plan = launch_plan(system);
    let inputs = |t: f64, u: &mut [f64]| plan.inputs.evaluate(t, u);
    simulate(system, &plan.setup(&inputs)).unwrap()
}

#[test]
fn the_launch_runs_through_the_coupling_point_to_eighty_kilometres_an_hour() {
    let mut generated = driveline::Simulator::default();
    let run = launch(&mut generated);
    let unlock = run
        .events
        .iter()
        .find(|e| matches!(&e.kind, EventKind::Switch { element, .. } if element == "22"))
        .expect("the stator frees");
    // The converter's coupling point, as in its steady characteristic (0.745).
    let ratio = output(&generated, &unlock.outputs, "speed_ratio");
    assert!(
        (ratio - 0.745).abs() < 0.005,
        "coupling at speed ratio {ratio}"
    );
    let stop = run.events.last().unwrap();
    assert_eq!(stop.kind, EventKind::Stop);
    assert!((output(&generated, &stop.outputs, "speed_kmh") - 80.0).abs() < 1e-6);
    assert!(stop.t > 2.0 && stop.t < 20.0, "0-80 km/h in {} s", stop.t);
    let p = generated.params();
    for s in &run.grid {
        let v = output(&generated, s.outputs, "v_car");
        let omega_t = output(&generated, s.outputs, "omega_t");
        // The wheel rolls: v = r_w ω_t / (i_g i_fd), exactly as the transformers say.
        assert!((v - p.r_w * omega_t / (p.i_g * p.i_fd)).abs() <= 1e-12 * v.abs().max(1.0));
        // The engine stays where it still makes torque.
        assert!(output(&generated, s.outputs, "T_engine") >= 0.0);
    }
    // The same equations through the interpreter.
    let graph = check(&model("driveline")).graph.unwrap();
    let mut interpreted = InterpretedSystem::new(graphsim_symbolic::derive(&graph).unwrap())
        .expect("consistent equations");
    let again = launch(&mut interpreted);
    let (a, b) = (run.last(), again.last());
    assert!((a.t - b.t).abs() < 1e-9);
    for (x, y) in a.outputs.iter().zip(b.outputs) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}");
    }
}

/// The converter's own applied torques (edges 4 and 14) are zero here: the engine and the
/// vehicle load its shafts through edges of their own. Its efficiency must still be the
/// power through the turbine shaft over the power through the pump shaft, each shaft's
/// torque worked out here from the other side: the crankshaft's combustion torque less
/// the engine's inertia and friction, and the wheels' and the body's load reflected
/// through the gear and the final drive.
#[test]
fn the_converter_efficiency_is_the_power_through_its_shafts() {
    let mut system = driveline::Simulator::default();
    let run = launch(&mut system);
    let inputs = launch_plan(&system).inputs;
    let p = *system.params();
    let modes = system.modes();
    let reduction = p.i_g * p.i_fd;
    let mut u = vec![0.0; system.input_names().len()];
    let mut rates = driveline::Simulator::default();
    let mut checked = 0;
    for s in run.grid.iter().filter(|s| s.t > 0.0) {
        let value = |name: &str| output(&system, s.outputs, name);
        let states = &modes[s.mode].states;
        let q: Vec<f64> = states.iter().map(|st| value(&st.name)).collect();
        let mut qdot = vec![0.0; q.len()];
        inputs.evaluate(s.t, &mut u);
        rates.rate(s.mode, s.t, &q, &u, &mut qdot).unwrap();
        let rate_of = |name: &str| qdot[states.iter().position(|st| st.name == name).unwrap()];
        let (omega_p, omega_t, v) = (value("omega_p"), value("omega_t"), value("v_car"));
        let pump_shaft = value("T_engine") - p.Je * rate_of("omega_p") - p.c_e * omega_p;
        let road = p.C_rr * p.m_v * p.g_n * v.signum() + 0.5 * p.rho_air * p.CdA * v * v;
        let turbine_shaft = (p.Jw + p.r_w * p.r_w * p.m_v) * rate_of("omega_t")
            / (reduction * reduction)
            + p.r_w * road / reduction;
        let expected = turbine_shaft * omega_t / (pump_shaft * omega_p);
        let efficiency = value("efficiency");
        assert!(
            (efficiency - expected).abs() <= 1e-9 * expected.abs().max(1e-3),
            "t = {}: efficiency {efficiency}, shafts' power ratio {expected}",
            s.t
        );
        checked += 1;
    }
    assert!(checked > 20, "{checked} samples");
}
