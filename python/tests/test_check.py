"""Model.check() and the model's description."""

import graphsim
import pytest
from conftest import ROOT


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


def test_a_unit_mismatch_is_a_warning_and_strict_units_refuses_it(tmp_path):
    text = (ROOT / "models" / "rotational_msd.toml").read_text()
    path = tmp_path / "disk.toml"
    path.write_text(text.replace('unit = "kg*m^2"', 'unit = "kg"', 1))
    report = graphsim.load(path).check()
    found = [d for d in report.diagnostics if d.code == "unit-mismatch"]
    assert report.valid and len(found) == 1 and found[0].severity == "warning"
    line = text.splitlines().index('value = "I"') + 1
    assert found[0].line == line and "needs kg*m^2" in found[0].message
    with pytest.raises(graphsim.ModelError) as refused:
        graphsim.load(path, strict_units=True)
    assert [d.code for d in refused.value.diagnostics if d.severity == "error"] == ["unit-mismatch"]
    assert graphsim.load("torque_converter", strict_units=True).check().valid
