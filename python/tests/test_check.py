"""Model.check() and the model's description."""

import graphsim


def test_the_torque_converter_graph_and_tree():
    report = graphsim.load("torque_converter").check()
    assert report.valid and not [d for d in report.diagnostics if d.severity == "error"]
    assert len(report.edges) == 29
    assert len(report.tree) + len(report.cotree) == 29
    # A tree of a graph with N nodes and C connected parts has N − C branches.
    parts = sum(1 for n in report.nodes if n["datum"])
    assert len(report.tree) == len(report.nodes) - parts
    assert report.states == ["omega_p", "omega_t", "omega_s", "Q"]
    assert len(report.modes) == 4
    locked = [m for m in report.modes if m.elements["22"] == "locked"]
    assert all("omega_s" not in m.states for m in locked)


def test_the_description_lists_names_units_and_scenarios():
    tc = graphsim.load("torque_converter")
    assert tc.inputs["pump_torque"].unit == "N*m"
    assert "omega_t" in tc.outputs
    scenario = tc.scenarios["paper-forward"]
    assert (scenario.t_end, scenario.method, scenario.rtol) == (60.0, "rkf45", 1e-5)
    assert len(tc.modes) == 4
    assert set(graphsim.BUILTIN_MODELS) >= {"torque_converter", "rotational_msd", "rlc_network", "driveline"}
