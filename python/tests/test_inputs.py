"""Inputs given in Python: numbers, functions of time, tables."""

import numpy as np
import pytest

import graphsim

TC = graphsim.load("torque_converter")


def assert_close_runs(a, b, rtol):
    np.testing.assert_allclose(a.t, b.t, rtol=rtol, atol=0)
    for name in b.outputs:
        scale = max(1.0, float(np.max(np.abs(b[name]))))
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=rtol * scale, err_msg=name)


@pytest.fixture(scope="module")
def scenario_run():
    return TC.simulate("paper-forward", output_step=0.01)


def test_a_table_equal_to_the_ramp_reproduces_the_run(scenario_run):
    # The scenario's pump torque: 200 to 510 N*m over 5 s, then held.
    table = (np.array([0.0, 5.0, 60.0]), np.array([200.0, 510.0, 510.0]))
    run = TC.simulate("paper-forward", inputs={"pump_torque": table}, output_step=0.01)
    assert_close_runs(run, scenario_run, 1e-9)


def test_a_function_equal_to_the_ramp_reproduces_the_run(scenario_run):
    # To the solver's tolerance: the run steps onto the ramp's corner at t = 5 s, but a
    # function's corners are unknown to it.
    ramp = lambda t: 200.0 + 310.0 * min(max(t, 0.0), 5.0) / 5.0
    run = TC.simulate("paper-forward", inputs={"pump_torque": ramp}, output_step=0.01)
    np.testing.assert_allclose(run.t, scenario_run.t, rtol=1e-9, atol=0)
    for name in ("omega_p", "omega_t", "Q"):
        np.testing.assert_allclose(run[name], scenario_run[name], rtol=1e-4, err_msg=name)


def test_a_number_replaces_an_input(scenario_run):
    same = TC.simulate("paper-forward", inputs={"turbine_torque": -500}, output_step=0.01)
    np.testing.assert_array_equal(same["omega_t"], scenario_run["omega_t"])
    lighter = TC.simulate("paper-forward", inputs={"turbine_torque": -400}, output_step=0.01)
    assert lighter["omega_t"][100] > scenario_run["omega_t"][100]


def test_a_table_holds_its_end_values_outside_it(scenario_run):
    # Points from 1 s to 4 s only: 262 N*m held before, 448 after (the ramp's values
    # there), so the run differs from the scenario's only where the ramp is outside.
    table = ([1.0, 4.0], [262.0, 448.0])
    run = TC.simulate("paper-forward", inputs={"pump_torque": table}, output_step=0.01, t_end=6)
    # The same input written out over the whole run, its corners at the same times.
    held_before = TC.simulate(
        "paper-forward", inputs={"pump_torque": ([0.0, 1.0, 4.0, 6.0], [262.0, 262.0, 448.0, 448.0])},
        output_step=0.01, t_end=6,
    )
    assert_close_runs(run, held_before, 1e-9)


def test_a_python_function_error_is_raised_with_where_it_happened():
    def broken(t):
        if t > 1.0:
            raise RuntimeError("sensor dropped out")
        return 300.0

    with pytest.raises(RuntimeError, match="sensor dropped out") as caught:
        TC.simulate("paper-forward", inputs={"pump_torque": broken})
    assert any("inputs['pump_torque']" in note for note in getattr(caught.value, "__notes__", []))


def test_a_function_that_returns_nan_stops_the_run_with_its_place():
    with pytest.raises(graphsim.SimulationError) as caught:
        TC.simulate("paper-forward", inputs={"pump_torque": lambda t: float("nan") if t > 2 else 300.0})
    error = caught.value
    # The step that met the NaN began just before t = 2.
    assert error.t is not None and 1.5 < error.t <= 2.0
    assert error.mode.startswith("22=locked")
    assert set(error.state) == {"omega_p", "omega_t", "Q"}
